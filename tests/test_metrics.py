"""Flight metrics against closed forms, and effector usage through the X-15's real actuator limits."""

from __future__ import annotations

import math

import numpy as np
import pytest
from flightsim.analysis.trim import trim
from flightsim.autopilots.linear_autopilot import LinearAutopilot
from flightsim.closedloop import metrics as mt
from flightsim.closedloop.flight import fly
from flightsim.closedloop.profiles import Step
from flightsim.core.model import load_aircraft
from flightsim.core.params import build

DEG = math.pi / 180.0


# ------------------------------------------------------------------------------ step metrics
def test_first_order_step_metrics_match_the_closed_form():
    tau, dt = 2.0, 1e-3
    t = np.arange(0.0, 40.0 + dt / 2, dt)
    amp = 0.3
    y = amp * (1.0 - np.exp(-t / tau))
    m = mt.step_metrics(t, y, amp)
    # 10-90 % rise: tau ln 9; 2 % settling: tau ln 50; no overshoot; on the command
    assert m.rise_time_s == pytest.approx(tau * math.log(9.0), abs=2 * dt)
    assert m.settling_time_s == pytest.approx(tau * math.log(50.0), abs=2 * dt)
    assert m.overshoot == 0.0
    assert abs(m.steady_state_error) < 1e-8
    assert m.final == pytest.approx(1.0, abs=1e-8) and m.peak == pytest.approx(1.0, abs=1e-8)


def test_second_order_overshoot_and_a_late_step_with_negative_amplitude():
    zeta, wn, dt, ts = 0.3, 2.0, 1e-3, 1.5
    t = np.arange(0.0, 30.0, dt)
    wd = wn * math.sqrt(1 - zeta ** 2)
    tt = np.clip(t - ts, 0.0, None)
    unit = 1 - np.exp(-zeta * wn * tt) * (np.cos(wd * tt) + zeta / math.sqrt(1 - zeta ** 2)
                                          * np.sin(wd * tt))
    amp = -0.02
    m = mt.step_metrics(t, amp * unit, amp, t_step=ts)
    # overshoot exp(-pi zeta / sqrt(1 - zeta^2)) at the first peak pi / wd after the step
    assert m.overshoot == pytest.approx(math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2)), rel=1e-4)
    assert m.peak_time_s == pytest.approx(math.pi / wd, abs=2 * dt)
    assert m.amplitude == amp and abs(m.steady_state_error) < 1e-6


def test_steady_state_error_is_against_the_command_and_a_dead_channel_gives_nan_times():
    t = np.linspace(0.0, 100.0, 10001)
    m = mt.step_metrics(t, 0.9 * (1 - np.exp(-t)), 1.0)
    assert m.steady_state_error == pytest.approx(-0.1, abs=1e-9)
    assert m.rise_time_s == pytest.approx(math.log(9.0), abs=0.02)  # against its own final value
    z = mt.step_metrics(t, np.zeros_like(t), 1.0)
    assert math.isnan(z.rise_time_s) and math.isnan(z.overshoot) and z.steady_state_error == -1.0
    assert set(m.to_dict()) >= {"rise_time_s", "settling_time_s", "overshoot", "steady_state_error"}


def test_bad_inputs_raise_typed_errors():
    t = np.linspace(0, 1, 11)
    with pytest.raises(mt.MetricsError, match="non-zero command amplitude"):
        mt.step_metrics(t, t, 0.0)
    with pytest.raises(mt.MetricsError, match="11 times and 10 values"):
        mt.step_metrics(t, t[:-1], 1.0)
    with pytest.raises(mt.MetricsError, match="no samples after the step"):
        mt.step_metrics(t, t, 1.0, t_step=5.0)
    with pytest.raises(mt.MetricsError, match="increase strictly"):
        mt.step_metrics(t[::-1], t, 1.0)
    with pytest.raises(mt.MetricsError, match="equally long"):
        mt.rms_difference([1, 2], [1], 1.0)
    assert issubclass(mt.MetricsError, ValueError)


# ------------------------------------------------------------------------------ interaction, RMS
def test_interaction_matrix_peaks_over_commanded_with_scales():
    t = np.linspace(0.0, 10.0, 1001)
    bump = np.exp(-((t - 3.0) ** 2))  # peak 1 at t = 3
    resp = {"phi": {"phi": 0.02 * (t > 1), "beta": -0.0003 * bump},
            "beta": {"phi": 0.004 * bump, "beta": 0.02 * (t > 1)}}
    m = mt.interaction_matrix(t, resp, {"phi": 0.02, "beta": 0.02}, t_from=1.0)
    assert m["beta", "phi"] == pytest.approx(0.015, rel=1e-6)
    assert m["phi", "beta"] == pytest.approx(0.2, rel=1e-6)
    assert m["phi", "phi"] == pytest.approx(1.0) and m.max_off_axis == pytest.approx(0.2, rel=1e-6)
    assert set(m.off_axis()) == {("beta", "phi"), ("phi", "beta")}
    # channels of different units compare in units of their own steps
    resp2 = {"V": {"V": 5.0 * (t > 1), "gamma": 0.001 * bump},
             "gamma": {"V": 0.5 * bump, "gamma": 0.01 * (t > 1)}}
    s = mt.interaction_matrix(t, resp2, {"V": 5.0, "gamma": 0.01}, scales={"V": 5.0, "gamma": 0.01})
    assert s["gamma", "V"] == pytest.approx((0.001 / 0.01) / 1.0, rel=1e-6)
    assert s["V", "gamma"] == pytest.approx((0.5 / 5.0) / 1.0, rel=1e-6)
    assert s.to_dict()["scales"] == [5.0, 0.01]
    with pytest.raises(mt.MetricsError, match="no amplitude"):
        mt.interaction_matrix(t, resp, {"phi": 1.0})


def test_rms_difference_of_a_sine_is_its_amplitude_over_root_two():
    t = np.linspace(0.0, 2 * np.pi, 100001)
    assert mt.rms_difference(3.0 * np.sin(t), np.zeros_like(t), 2.0) == pytest.approx(
        1.5 / math.sqrt(2), rel=1e-4)


def test_effector_usage_times_at_rate_and_position_limits():
    dt = 1e-3
    t = np.arange(0.0, 2.0 + dt / 2, dt)
    rate, top = 0.5, 0.3
    # commanded beyond the travel from t = 0.2 to 1.5: a ramp at the rate limit up to the limit,
    # held there, then a command back inside (0.2) that the surface follows at the rate limit
    cmd = np.where((t >= 0.2) & (t < 1.5), 1.0, np.where(t >= 1.5, 0.2, 0.0))
    x = np.clip(rate * np.clip(t - 0.2, 0.0, None), None, top)
    x = np.where(t >= 1.5, np.maximum(top - rate * (t - 1.5), 0.2), x)
    u = mt.effector_usage(t, x, cmd, -0.5, top, rate, name="aileron")
    assert u.time_position_limited_s == pytest.approx(1.3, abs=2 * dt)
    assert u.time_rate_limited_s == pytest.approx(top / rate + 0.1 / rate, abs=3 * dt)
    # the union: 0.2 .. 1.5 clipped, then 0.2 s more at the rate limit
    assert u.time_saturated_s == pytest.approx(1.3 + 0.1 / rate, abs=3 * dt)
    assert u.travel_used == pytest.approx(1.0) and u.peak == pytest.approx(top)
    assert u.saturated_fraction == pytest.approx(1.5 / 2.0, abs=2e-3)
    # inside the limits: nothing
    v = mt.effector_usage(t, 0.1 * x, 0.1 * x, -0.5, top, rate)
    assert v.time_saturated_s == 0.0 and v.travel_used == pytest.approx(0.1)
    with pytest.raises(mt.MetricsError, match="lower < upper"):
        mt.effector_usage(t, x, cmd, 1.0, 0.0)


# ------------------------------------------------------------------------------ from a real flight
@pytest.fixture(scope="module")
def x15():
    params = build(load_aircraft("x15"))
    ref = params.aircraft.reference
    tp = trim(params, speed_ft_s=ref["speed"].value, altitude_ft=ref["altitude"].value, gamma_deg=0.0)
    return params, tp


def test_control_usage_of_a_flight_through_the_x15_aileron_limits(x15):
    """A 0.5 rad feed-forward aileron step: the kernel clips the command to the 0.35 rad travel;
    the x15.toml actuator (0.05 s) then runs at its 40 deg/s limit while (0.35 - x) / 0.05 exceeds
    it, i.e. up to x = 0.35 - 0.05 * 0.698 (0.451 s), and approaches the clip."""
    params, tp = x15
    ff = LinearAutopilot.from_gains([[1.0]], ["phi"], [], ["aileron"], 100.0)
    f = fly(params, tp, ff, {"phi": Step(0.5, 0.1)}, duration=1.0)
    u = mt.control_usage(f)["aileron"]
    lim = 40 * DEG
    assert u.time_rate_limited_s == pytest.approx((0.35 - 0.05 * lim) / lim, abs=0.006)
    assert u.time_position_limited_s == pytest.approx(0.9, abs=0.006)
    assert u.time_saturated_s == pytest.approx(0.9, abs=0.006)
    assert u.peak == pytest.approx(0.35, abs=1e-4) and u.travel_used == pytest.approx(1.0, abs=1e-3)
    assert u.unit == "rad" and u.duration_s == pytest.approx(1.0)


def test_flight_step_metrics_and_a_baseline_of_another_length(x15):
    params, tp = x15
    ff = LinearAutopilot.from_gains([[0.0]], ["phi"], [], ["aileron"], 100.0)
    a = fly(params, tp, ff, {}, duration=1.0)
    b = fly(params, tp, ff, {}, duration=0.5)
    # in trim with nothing commanded, the response minus itself is exactly zero
    assert np.all(mt.response(a, "phi", a) == 0.0)
    with pytest.raises(mt.MetricsError, match="same duration"):
        mt.response(a, "phi", b)


def test_effector_travel_is_measured_from_a_nonzero_trim():
    """Limits [-0.4, 0.3], trimmed at 0.1: 0.2 of travel up, 0.5 down. Up to 0.2 (0.1 up: half
    the travel up) and down to -0.2 (0.3 down: 0.6 of the travel down): travel_used = 0.6 by hand.
    Measured from 0 instead of the trim (the issue's surviving mutant) it would be 0.3 / 0.4 = 0.75."""
    t = np.linspace(0.0, 4.0, 401)
    x = 0.1 + 0.1 * np.sin(np.pi * t) * (t < 1.0) - 0.3 * np.sin(np.pi * (t - 2.0)) * ((t >= 2.0) & (t < 3.0))
    u = mt.effector_usage(t, x, x, -0.4, 0.3, name="elevator")
    assert u.trim == pytest.approx(0.1)
    assert u.peak == pytest.approx(0.3, abs=1e-12)
    assert u.travel_used == pytest.approx(0.6, abs=1e-12)
    # trimmed near the upper limit: 0.05 of travel up; reaching the limit uses all of it
    y = 0.25 + 0.05 * np.sin(np.pi * t / 2.0) * (t < 2.0)
    assert mt.effector_usage(t, y, y, -0.4, 0.3).travel_used == pytest.approx(1.0, abs=1e-12)
