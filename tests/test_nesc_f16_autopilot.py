"""NASA's F-16 control law as a plugin flying the native ``f16``: it holds its trim, and its
+100 ft altitude step (NESC case 13.1, flown here on the flat Earth at 100 Hz) lands inside the
participants' spread."""

from __future__ import annotations

import numpy as np
import pytest
from flightsim.analysis.trim import trim
from flightsim.autopilots.base import AutopilotError
from flightsim.autopilots.registry import create
from flightsim.closedloop.flight import fly
from flightsim.closedloop.profiles import Step
from flightsim.core.model import load_aircraft
from flightsim.core.params import build
from flightsim.nesc.cases import load_cases
from flightsim.nesc.comparison import load_reference


@pytest.fixture(scope="module")
def f16_case13():
    ic = load_cases()["13.1"].initial
    p = build(load_aircraft("f16"))
    tp = trim(p, speed_ft_s=float(np.linalg.norm(ic.v_ned_ft_s)), altitude_ft=ic.altitude_msl_ft,
              gamma_deg=0.0)
    return p, tp


def test_it_holds_the_trim_it_was_reset_to(f16_case13):
    p, tp = f16_case13
    ap = create("nesc-f16-autopilot")
    f = fly(p, tp, ap, {}, 10.0)
    assert f.completed
    for name in ("h", "psi"):
        assert np.max(np.abs(f.response(name))) < 1e-6
    np.testing.assert_allclose(f.controller_output, 0.0, atol=1e-9)
    throttle, stick = ap.to_dict()["trimmed_pilot_controls"]
    assert 0.0 < throttle < 1.0 and 0.0 < stick < 1.0


def test_altitude_step_lands_in_the_participants_spread(f16_case13):
    p, tp = f16_case13
    f = fly(p, tp, create("nesc-f16-autopilot"), {"h": Step(100.0, 5.0)}, 20.0)
    assert f.completed
    refs = load_reference("13.1")
    grid = np.arange(0.0, 20.01, 0.1)
    theirs = np.array([np.interp(grid, r["time"], r["altitudeMsl_ft"] - r["altitudeMsl_ft"][0])
                       for r in refs.values()])
    mean = theirs.mean(axis=0)
    n = theirs.shape[0]
    others = (theirs.sum(axis=0) - theirs) / (n - 1)
    band = np.max(np.abs(theirs - others))  # leave-one-out, as flightsim nesc judges
    ours = np.interp(grid, f.t, f.response("h"))
    assert band > 0.3  # the participants differ by tenths of a foot
    assert np.max(np.abs(ours - mean)) < band
    assert np.max(ours) == pytest.approx(np.max(mean), abs=1.0)  # the overshoot, about 8 ft


def test_it_needs_an_operating_point():
    ap = create("nesc-f16-autopilot")
    with pytest.raises(AutopilotError, match="trim point"):
        ap.reset(None)
