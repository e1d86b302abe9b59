"""The closed-loop runner and command profiles.

Real designs fly here: an LQI lateral law (python-control ``lqr`` on the exact
linearization of the X-15 at Parashar's Table 4.1 condition) flies the nonlinear
X-15 with its surface actuators; a small command must match the linear
prediction closely, the compiled and Python paths must fly the same flight,
and a classical plugin must equal its linear twin.
"""

from __future__ import annotations

import dataclasses
import json
import math

import control as ct
import numpy as np
import pytest
from flightsim.analysis.linearize import linearize
from flightsim.analysis.trim import trim
from flightsim.autopilots.base import Autopilot
from flightsim.autopilots.linear_autopilot import LinearAutopilot
from flightsim.autopilots.lqi import lqi_law
from flightsim.autopilots.roll_sideslip_hold import RollSideslipHold
from flightsim.closedloop import flight as fl
from flightsim.closedloop.flight import FlightError, fly
from flightsim.closedloop.profiles import (
    Constant,
    Doublet,
    ProfileError,
    Ramp,
    Step,
    Table,
    as_profile,
    sample,
    tables_from_csv,
)
from flightsim.core.model import load_aircraft
from flightsim.core.params import build

DEG = math.pi / 180.0
LAT = ["beta", "p", "r", "phi"]


# ------------------------------------------------------------------------------ fixtures
@pytest.fixture(scope="module")
def x15():
    params = build(load_aircraft("x15"))
    ref = params.aircraft.reference
    tp = trim(params, speed_ft_s=ref["speed"].value, altitude_ft=ref["altitude"].value,
              gamma_deg=0.0)
    return params, tp


def lqi(model, rate_hz=100.0, q=(10.0, 1.0, 1.0, 10.0), qi=(4.0, 4.0)) -> LinearAutopilot:
    """LQR with integral action on (phi, beta) from a lateral model with states LAT (any axes)."""
    law = lqi_law(model, ["phi", "beta"], q, qi)
    return LinearAutopilot(law, rate_hz=rate_hz, method="zoh")


@pytest.fixture(scope="module")
def body_design(x15):
    params, tp = x15
    lat = linearize(tp, states=LAT, inputs=["aileron", "rudder"])
    plant = linearize(tp, states=LAT + ["act_aileron", "act_rudder"], inputs=["aileron", "rudder"],
                      outputs=LAT)
    return lqi(lat), plant


# ------------------------------------------------------------------------------ closed loop
def test_small_phi_step_tracks_and_matches_the_linear_prediction(x15, body_design):
    params, tp = x15
    ap, plant = body_design
    amp = 0.1 * DEG
    f = fly(params, tp, ap, {"phi": Step(amp, 0.5)}, duration=20.0, linear=plant)
    assert f.completed and f.reason == "completed"
    assert f.meta["path"] == "compiled" and f.meta["discretization"] == "zoh"
    assert len(f.t) == 4001 and f.meta["dt"] == pytest.approx(0.005)
    phi, beta = f.response("phi"), f.response("beta")
    # closed-loop stable with integral action: settled on the command, sideslip back to 0
    late = f.t > 18.0
    assert np.max(np.abs(phi[late] - amp)) < 2e-3 * amp
    assert np.max(np.abs(beta[late])) < 2e-3 * amp
    # a 0.1 deg command stays linear: nonlinear and linear prediction agree to 1e-5 relative
    for name in ("phi", "beta", "p", "r"):
        d = f.response(name) - f.linear_response(name)
        assert np.max(np.abs(d)) < 1e-5 * amp, name
    # the commanded value is trim + profile, held per frame
    np.testing.assert_array_equal(f.command("phi")[f.t < 0.5], tp.output("phi"))
    assert f.command("phi")[-1] == pytest.approx(tp.output("phi") + amp)


def test_effector_rate_and_position_limits_act_in_the_loop(x15, body_design):
    """A feed-forward aileron command beyond the surface's travel: the nonlinear flight
    meets x15.toml's 40 deg/s rate limit and 0.35 rad clip, the linear prediction does not."""
    params, tp = x15
    _, plant = body_design
    ff = LinearAutopilot.from_gains([[1.0]], ["phi"], [], ["aileron"], 100.0)
    f = fly(params, tp, ff, {"phi": Step(0.5, 0.1)}, duration=0.8, linear=plant)
    assert f.completed
    rate = np.diff(f["act_aileron"]) / np.diff(f.t)
    assert np.max(np.abs(rate)) == pytest.approx(40 * DEG, rel=1e-9)
    assert np.max(f["aileron"]) <= 0.35 and f["aileron"][-1] == pytest.approx(0.35, abs=1e-3)
    assert f.linear_response("act_aileron")[-1] == pytest.approx(0.5, abs=1e-3)
    assert np.max(np.abs(f.output("aileron") - 0.5 * (f.t >= 0.1))) == 0.0


def test_compiled_and_python_paths_fly_the_same_flight(x15, body_design):
    """Same linear law, both paths, through 2.7 s of actuator rate limiting."""
    params, tp = x15
    _, plant = body_design
    ap = lqi(linearize(tp, states=LAT, inputs=["aileron", "rudder"]), q=(300, 1, 1, 300),
             qi=(100, 100))
    cmds = {"phi": Step(10 * DEG, 0.3), "beta": Doublet(0.5 * DEG, 1.0, 0.5)}
    noise = {"p": 1e-4, "r": 1e-4}
    a = fly(params, tp, ap, cmds, 4.0, path="compiled", noise=noise, seed=11, linear=plant)
    b = fly(params, tp, ap, cmds, 4.0, path="python", noise=noise, seed=11, linear=plant)
    assert (a.meta["path"], b.meta["path"]) == ("compiled", "python")
    assert a.completed and b.completed
    scale = np.maximum(np.max(np.abs(a.log.X), axis=0), 1.0)
    assert np.max(np.abs(a.log.X - b.log.X) / scale) < 1e-12
    np.testing.assert_allclose(a.controller_output, b.controller_output, rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(a.measured, b.measured, rtol=1e-12, atol=1e-13)
    np.testing.assert_array_equal(a.linear.Y, b.linear.Y)
    # the rate limit was active: the paths agree through the nonlinearity too
    limited = np.abs(np.diff(a["act_aileron"])) > 40 * DEG * 0.005 * (1 - 1e-9)
    assert np.count_nonzero(limited) > 500


def test_classical_plugin_equals_its_linear_twin_on_the_other_path(x15):
    params, tp = x15
    hold = RollSideslipHold(k_phi=-4.0, k_p=0.3, k_beta=0.5, k_r=1.0, k_phi_i=-0.5, washout_s=2.0,
                            rate_hz=50.0)
    twin = hold.as_linear()
    cmds = {"phi": Step(1 * DEG, 0.2), "beta": Step(0.3 * DEG, 2.0)}
    a = fly(params, tp, hold, cmds, 20.0)
    b = fly(params, tp, twin, cmds, 20.0)
    assert (a.meta["path"], b.meta["path"]) == ("python", "compiled")
    assert a.meta["steps_per_frame"] == 4
    scale = np.maximum(np.max(np.abs(a.log.X), axis=0), 1.0)
    assert np.max(np.abs(a.log.X - b.log.X) / scale) < 1e-12
    # and it holds the commanded roll attitude (integral on phi), stably; the sideslip,
    # without integral, stays short of its command against the weathercock stability
    assert a.response("phi")[-1] == pytest.approx(1 * DEG, rel=1e-2)
    assert 0.2 < a.response("beta")[-1] / (0.3 * DEG) < 0.5


def test_stability_axis_design_measures_stability_axis_rates(x15):
    """Parashar's coordinates: a design in stability-axis p, r needs p_s, r_s from the runner."""
    params, tp = x15
    lat = linearize(tp, states="parashar", inputs=["aileron", "rudder"])
    ap = lqi(lat)
    plant = linearize(tp, states=["beta", "phi", "p", "r", "act_aileron", "act_rudder"],
                      axes="stability", inputs=["aileron", "rudder"], outputs=["beta", "phi", "p", "r"])
    amp = 0.1 * DEG
    f = fly(params, tp, ap, {"beta": Step(amp, 0.2)}, 6.0, linear=plant,
            signals={"p": "p_s", "r": "r_s"})
    assert f.signals == {"p": "p_s", "r": "r_s"}
    a = f.log["alpha"]
    np.testing.assert_allclose(f["p_s"], f.log["p"] * np.cos(a) + f.log["r"] * np.sin(a))
    for name in ("beta", "phi", "p", "r"):
        assert np.max(np.abs(f.response(name) - f.linear_response(name))) < 1e-5 * amp, name
    # fed body-axis rates instead (alpha = 20 deg), the same law flies a different flight
    g = fly(params, tp, ap, {"beta": Step(amp, 0.2)}, 6.0, linear=plant)
    assert np.max(np.abs(g.response("beta") - g.linear_response("beta"))) > 1e-2 * amp


def test_divergence_stops_with_the_reason_and_keeps_the_log(x15, body_design):
    params, tp = x15
    _, plant = body_design

    class Yawer(Autopilot):
        """Positive sideslip feedback on the rudder: the X-15 rolls over and pitches up."""

        def __init__(self):
            super().__init__(["beta"], [], ["rudder"], 100.0)

        def reset(self, op):
            pass

        def update(self, t, m, c):
            return [0.01 + 5.0 * m[0]]

    f = fly(params, tp, Yawer(), None, 30.0, linear=plant)
    assert f.status == "angle of attack above the envelope"
    assert not f.completed and f.t[-1] < 30.0
    assert f.reason.startswith(f"angle of attack above the envelope at t = {f.t[-1]:.6g} s: "
                               "alpha = 30.")
    assert f.reason.endswith("deg, limit 30 deg")
    assert f.log["alpha"][-1] > 30 * DEG >= np.max(f.log["alpha"][:-1])
    assert np.all(np.isfinite(f.log.X)) and np.all(np.isfinite(f.log.Y))
    assert len(f.linear.t) == len(f.t) and len(f.measured) == len(f.t)
    assert json.loads(f.to_json())["reason"] == f.reason


def test_non_finite_controller_output_stops_both_paths_at_the_same_frame(x15):
    params, tp = x15

    class Nan(Autopilot):
        def __init__(self):
            super().__init__(["phi"], [], ["aileron"], 100.0)

        def reset(self, op):
            pass

        def update(self, t, m, c):
            return [math.nan if t >= 0.5 - 1e-9 else 0.0]

    f = fly(params, tp, Nan(), None, 2.0)
    assert f.status == "non-finite controller output"
    assert f.t[-1] == pytest.approx(0.5) and "aileron = non-finite" in f.reason
    # a linear law whose hidden state overflows (2^k - 1 is inf at frame 1024, t = 1.024 s): 0 * inf
    d = ct.ss([[2.0]], [[1.0]], [[0.0]], [[0.0]], 1e-3, inputs=["phi_cmd"], outputs=["aileron"])
    ap = LinearAutopilot(d)
    with np.errstate(over="ignore", invalid="ignore"):
        a = fly(params, tp, ap, {"phi": 1.0}, 1.1, path="compiled")
        b = fly(params, tp, ap, {"phi": 1.0}, 1.1, path="python")
    assert a.status == b.status == "non-finite controller output"
    assert len(a.t) == len(b.t) == 1025 and a.t[-1] == pytest.approx(1.024)
    np.testing.assert_array_equal(a.log.X, b.log.X)


def test_measurement_noise_and_bias_are_seeded_and_as_asked(x15, body_design):
    params, tp = x15
    ap, _ = body_design
    kw = dict(noise={"p": 2e-4, "phi": 1e-4}, bias={"r": 3e-4}, seed=5)
    a = fly(params, tp, ap, None, 10.0, **kw)
    b = fly(params, tp, ap, None, 10.0, **kw)
    c = fly(params, tp, ap, None, 10.0, **{**kw, "seed": 6})
    np.testing.assert_array_equal(a.log.X, b.log.X)
    assert np.max(np.abs(a.log.X - c.log.X)) > 0
    frames = np.arange(0, len(a.t) - 1, a.meta["steps_per_frame"])
    err = {n: a.measured[frames, j] - a.response(n)[frames] for j, n in enumerate(a.measurements)}
    N = frames.size
    for name, std in (("p", 2e-4), ("phi", 1e-4)):
        assert abs(np.mean(err[name])) < 4 * std / math.sqrt(N)
        assert np.std(err[name]) == pytest.approx(std, rel=0.1)
    np.testing.assert_allclose(err["r"], 3e-4, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(err["beta"], 0.0)
    assert a.meta["noise_std"]["p"] == 2e-4 and a.meta["bias"]["r"] == 3e-4


def test_sensor_readings_lag_and_file_noise(tmp_path):
    """The F-86 airspeed transducer (0.2 s lag): an autopilot reads it by the sensor's name."""
    ac = load_aircraft("f86")
    noisy = dataclasses.replace(ac, sensors={**ac.sensors, "airspeed": dataclasses.replace(
        ac.sensors["airspeed"], noise_std=0.5, bias=1.0)})
    for aircraft, with_errors in ((ac, False), (noisy, True)):
        params = build(aircraft)
        tp = trim(params, speed_ft_s=275.0, altitude_ft=0.0, gamma_deg=-3.0)

        class Throttle(Autopilot):
            def __init__(self):
                super().__init__(["airspeed", "V"], ["V"], ["throttle"], 20.0)

            def reset(self, op):
                self.op = op

            def update(self, t, m, c):
                return [0.1]

        f = fly(params, tp, Throttle(), None, 8.0)
        frames = np.arange(0, len(f.t) - 1, f.meta["steps_per_frame"])
        ind, true = f.measured[frames, 0], f.log["airspeed"][frames] - f.trim["airspeed"]
        v = f.measured[frames, 1]
        if not with_errors:
            np.testing.assert_allclose(ind, true, rtol=0, atol=1e-12)
            assert f.trim["airspeed"] == pytest.approx(275.0, abs=1e-9)
            # the transducer lags the airspeed it measures by about its time constant
            k = np.argmin(np.abs(f.t[frames] - 6.0))
            assert v[k] > ind[k] > 0
            assert ind[k] == pytest.approx(v[np.argmin(np.abs(f.t[frames] - 5.8))], rel=0.05)
        else:
            e = ind - true
            assert np.mean(e) == pytest.approx(1.0, abs=4 * 0.5 / math.sqrt(e.size))
            assert np.std(e) == pytest.approx(0.5, rel=0.15)
            assert np.all(v == f.response("V")[frames])  # noise only where the sensor is
            assert f.meta["noise_std"] == {"airspeed": 0.5, "V": 0.0}
            g = fly(params, tp, Throttle(), None, 8.0, sensor_errors=False)
            assert f.meta["bias"]["airspeed"] == 1.0 and g.meta["bias"]["airspeed"] == 0.0


def test_flight_record_to_dict(x15, body_design):
    params, tp = x15
    ap, plant = body_design
    f = fly(params, tp, ap, {"beta": Ramp(0.2 * DEG, 0.0, 1.0)}, 1.0, linear=plant)
    d = json.loads(f.to_json())
    assert set(d) >= {"t", "status", "reason", "nonlinear", "commands", "measurements",
                      "controller_output", "trim", "linear", "meta"}
    n = len(d["t"])
    assert len(d["nonlinear"]["alpha"]) == len(d["commands"]["beta"]) == n
    assert len(d["linear"]["outputs"]["phi"]) == n and len(d["controller_output"]["rudder"]) == n
    # commands are sampled at frames (100 Hz) and held over the frame's two steps
    assert d["command_perturbations"]["beta"][:4] == pytest.approx(
        [0.0, 0.0, 0.002 * DEG, 0.002 * DEG], abs=1e-15)
    assert d["meta"]["autopilot"]["method"] == "zoh" and d["meta"]["seed"] == 0
    assert d["meta"]["commands"]["beta"] == {"kind": "Ramp", "amplitude": 0.2 * DEG,
                                             "t_start": 0.0, "t_end": 1.0}
    assert f.output("rudder").shape == (n,)


def test_runner_bad_input(x15, body_design):
    params, tp = x15
    ap, _ = body_design
    with pytest.raises(FlightError, match=r"whole number of simulation steps; 0.003 s gives 3.33333"):
        fly(params, tp, ap, None, 1.0, dt=0.003)
    with pytest.raises(FlightError, match="follows no command 'theta'"):
        fly(params, tp, ap, {"theta": 1.0}, 1.0)
    with pytest.raises(FlightError, match="has no discrete linear law"):
        fly(params, tp, RollSideslipHold(1, 1, 1, 1), None, 1.0, path="compiled")
    with pytest.raises(FlightError, match="path: expected"):
        fly(params, tp, ap, None, 1.0, path="jit")
    with pytest.raises(FlightError, match="noise: 'q' is not a measurement"):
        fly(params, tp, ap, None, 1.0, noise={"q": 1.0})
    with pytest.raises(FlightError, match="expected 17 states and 4 inputs"):
        fly(params, (np.zeros(3), np.zeros(4)), ap, None, 1.0)
    bad = LinearAutopilot.from_gains([[1.0]], [], ["nosuch"], ["aileron"], 10.0)
    with pytest.raises(FlightError, match="unknown signal 'nosuch': expected an output"):
        fly(params, tp, bad, None, 1.0)
    flap = LinearAutopilot.from_gains([[1.0]], [], ["p"], ["flap"], 10.0)
    with pytest.raises(FlightError, match="drives 'flap', which is not a control of X-15"):
        fly(params, tp, flap, None, 1.0)
    with pytest.raises(FlightError, match="the plant has no output or state 'p'"):
        fly(params, tp, LinearAutopilot.from_gains([[1.0]], [], ["p"], ["aileron"], 10.0), None,
            1.0, linear=ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]], inputs=["aileron"],
                              outputs=["phi"]))
    with pytest.raises(FlightError, match="signals: 'q' is neither"):
        fly(params, tp, ap, None, 1.0, signals={"q": "q"})


def test_trim_point_forms(x15, body_design):
    params, tp = x15
    ap, _ = body_design
    x, u = fl.trim_vectors(params, tp)
    np.testing.assert_array_equal(x, tp.x)

    class Named:
        state = dict(zip(params.state_names, tp.x, strict=True))
        controls = tp.controls

    np.testing.assert_array_equal(fl.trim_vectors(params, Named())[1], tp.u)
    a = fly(params, (tp.x, tp.u), ap, {"phi": 0.01}, 0.5)
    b = fly(params.aircraft, tp, ap, {"phi": 0.01}, 0.5)
    np.testing.assert_array_equal(a.log.X, b.log.X)


# ------------------------------------------------------------------------------ profiles
def test_profiles_values():
    t = np.array([0.0, 0.99, 1.0, 1.5, 2.0, 2.49, 2.5, 3.0, 9.0])
    np.testing.assert_array_equal(Step(2.0, 1.0)(t), [0, 0, 2, 2, 2, 2, 2, 2, 2])
    np.testing.assert_array_equal(Doublet(1.0, 1.5, 0.5)(t), [0, 0, 0, 1, -1, -1, 0, 0, 0])
    np.testing.assert_allclose(Ramp(4.0, 1.0, 3.0)(t), [0, 0, 0, 1, 2, 2.98, 3, 4, 4])
    tab = Table([0.0, 1.0, 3.0], [0.0, 2.0, -2.0])
    np.testing.assert_allclose(tab(t), [0, 1.98, 2, 1, 0, -0.98, -1, -2, -2])
    np.testing.assert_array_equal(Table([0.0, 1.0, 3.0], [0.0, 2.0, -2.0], "previous")(t),
                                  [0, 0, 2, 2, 2, 2, 2, -2, -2])
    combo = 2 * Step(1.0, 1.0) + 0.5 - Constant(0.25) * 2
    assert combo(0.0) == 0.0 and combo(5.0) == 2.0 and isinstance(combo(5.0), float)
    assert as_profile(3)(1.0) == 3.0
    S = sample({"phi": Step(1.0, 1.0)}, ["beta", "phi"], t[:3])
    np.testing.assert_array_equal(S, [[0, 0], [0, 0], [0, 1]])
    assert Doublet(1, 0, 2).to_dict() == {"kind": "Doublet", "amplitude": 1.0, "t_start": 0.0,
                                          "width": 2.0}


def test_tables_from_csv_with_units(tmp_path):
    p = tmp_path / "cmd.csv"
    p.write_text("t [s],phi_cmd [deg],V [kt],beta\n0,0,0,0.0\n1,10,10,0.01\n2,10,0,0.02\n")
    tabs = tables_from_csv(p)
    assert sorted(tabs) == ["V", "beta", "phi"]
    assert tabs["phi"](0.5) == pytest.approx(5 * DEG, rel=1e-14)
    assert tabs["V"](1.0) == pytest.approx(10 * 1852 / 3600 / 0.3048, rel=1e-14)
    assert tabs["beta"](1.5) == pytest.approx(0.015, rel=1e-14)


@pytest.mark.parametrize("text, match", [
    ("t [s],phi [furlong]\n0,1\n", "unknown unit 'furlong'"),
    ("time [s],phi\n0,1\n", "first column must be time"),
    ("t [s],phi\n0,1\n0,2\n", r"times must increase strictly; t\[1\] = 0.0 s"),
    ("t [s],phi\n0,x\n", "line 2: non-numeric"),
    ("t [s],phi\n0,1,2\n", "line 2: expected 2 cells"),
    ("t [s],phi\n", "at least one row"),
])
def test_tables_from_csv_bad_input(tmp_path, text, match):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(ProfileError, match=match):
        tables_from_csv(p)


def test_profiles_bad_input(tmp_path):
    with pytest.raises(ProfileError, match="width: expected a positive duration"):
        Doublet(1.0, 0.0, 0.0)
    with pytest.raises(ProfileError, match="t_end: expected a time after"):
        Ramp(1.0, 2.0, 1.0)
    with pytest.raises(ProfileError, match="finite"):
        Step(math.inf)
    with pytest.raises(ProfileError, match="expected a Profile or a number, got str"):
        as_profile("1")
    with pytest.raises(ProfileError, match="cannot read"):
        tables_from_csv(tmp_path / "missing.csv")


def test_compiled_linear_prediction_equals_the_frame_loop(x15, body_design):
    """A law with matrices predicts in the compiled loop; hiding them gives the per-frame Python loop."""
    params, tp = x15
    ap, plant = body_design

    class Hidden(LinearAutopilot):
        def discrete_law(self):
            return None

    twin = Hidden(ap.continuous if ap.continuous is not None else ap.law, rate_hz=ap.rate_hz,
                  method="zoh")
    cmds = {"phi": Step(2 * DEG, 0.3), "beta": Doublet(0.5 * DEG, 1.0, 0.5)}
    a = fly(params, tp, ap, cmds, 3.0, linear=plant, noise={"phi": 1e-4}, seed=3)
    b = fly(params, tp, twin, cmds, 3.0, linear=plant, noise={"phi": 1e-4}, seed=3)
    assert b.meta["path"] == "python" and a.meta["path"] == "compiled"
    scale = np.max(np.abs(b.linear.Y))
    assert scale > 1e-3
    np.testing.assert_allclose(a.linear.Y, b.linear.Y, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(a.linear.U, b.linear.U, rtol=0, atol=1e-12 * np.max(np.abs(b.linear.U)))
