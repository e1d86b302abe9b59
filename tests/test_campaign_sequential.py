"""The HARV and AFTI campaigns (Hess's sequential SCAS): the doublet measured against the same
sample's no-command flight.

A sensor bias is an input the law answers even with no command: its integral action drives the
measured signal to zero, so the true one settles at minus the bias. Measured from the trim, that
drift was scored as the law's response to the doublet; measured against the no-command flight of
the same aircraft it cancels (superposition: the loop is linear about the trim), and the metrics
are the undispersed sample's.
"""

from __future__ import annotations

import dataclasses

import pytest
from flightsim.campaign import dispersions as dp
from flightsim.campaign import sample as sp
from flightsim.closedloop import metrics as mt
from flightsim.closedloop.flight import fly
from flightsim.core.units import DEG

#: the biased measurement of each scenario's default file, its unit, and twice that file's sigma
BIAS = {"harv-beta-p": ("beta", "deg", 0.1), "afti-f16-scas": ("p", "deg/s", 0.1)}


@pytest.fixture(scope="module", params=sorted(BIAS))
def case(request):
    from flightsim.scenario.discovery import get

    return get(request.param).campaign_case()


def _disp(tmp_path, case, body=""):
    p = tmp_path / "d.toml"
    p.write_text(f'format = "flightsim-dispersions-1"\nscenario = "{case.scenario}"\n' + body)
    return dp.load(p, case)


def _bias(case) -> str:
    m, unit, value = BIAS[case.scenario]
    return (f'[[dispersion]]\ntarget = "sensor.{m}.bias"\ndistribution = "constant"\nvalue = {value}\n'
            f'unit = "{unit}"\nassumed = "test"\n')


def test_the_doublet_is_measured_against_a_no_command_flight(case):
    assert case.baseline == "no_command"
    base, doublet = case.legs
    assert base.name == "no_command" and base.commands == {}
    assert doublet.name == "doublet" and set(doublet.monitor) == set(base.monitor)


def test_an_undispersed_sample_gives_the_runners_metrics(tmp_path, case):
    """Nothing dispersed: the no-command flight stays at the trim, and the metrics are those of
    the doublet flown by the closed-loop runner (flight.fly), to the last digits (the RMS over
    the rows the campaign's statistics see: the start of each step flown)."""
    row, _ = sp.fly_sample(sp.prepare(case), _disp(tmp_path, case), 0, 0)
    doublet = case.legs[1]
    ((ch, prof),) = doublet.commands.items()
    f = fly(case.params, case.trim, case.autopilot, doublet.commands, case.duration, case.dt,
            signals=case.signals, sensor_errors=False)
    amp = prof.amplitude
    assert row["doublet.tracking_rms"] == pytest.approx(
        100 * mt.rms_difference(f.response(ch)[:-1], doublet.reference[ch][:-1], amp), rel=1e-9)
    for o, pred in case.evaluate.keywords["lin_peaks"].items():
        assert row[f"doublet.off_axis.{o}_vs_linear"] == pytest.approx(
            100 * abs(mt.peak_abs(f.t, f.response(o)) / pred - 1.0), rel=1e-9, abs=1e-9)
    assert row["completed"] and row["passed"]


def test_a_sensor_bias_is_the_no_command_flights_not_the_laws_response(tmp_path, case):
    """Twice the default file's sigma of bias on the measurement the first loop integrates: the
    no-command flight settles at minus the bias (integral action, the closed form), the doublet
    measured against it gives the undispersed sample's metrics (superposition; what is left is
    the nonlinearity), and measured from the trim (no baseline, as before) the same bias fails
    the limits it now meets."""
    m, unit, value = BIAS[case.scenario]
    bias = value * DEG  # deg or deg/s, internally rad or rad/s
    prep = sp.prepare(case)
    clean, _ = sp.fly_sample(prep, _disp(tmp_path, case), 0, 0)
    d = _disp(tmp_path, case, _bias(case))
    row, legs = sp.fly_sample(prep, d, 0, 0)
    stats = sp.leg_stats(prep, legs)
    # settled within a few percent after 20 s (AFTI: G1's pole at -0.2 1/s is the slowest)
    assert stats[f"no_command.{m}.final"] == pytest.approx(-bias, rel=0.05)
    names = [x.name for x in case.metrics if x.limit is not None]
    for name in names:
        assert row[name] == pytest.approx(clean[name], abs=0.02), name  # percentage points
    assert row["passed"]
    # the old measurement: the doublet alone, its perturbations from the trim
    alone = dataclasses.replace(case, legs=[case.legs[1]], baseline=None)
    old, _ = sp.fly_sample(sp.prepare(alone), dp.load(d.path, alone), 0, 0)
    assert not old["passed"]
