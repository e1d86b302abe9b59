"""``flightsim fly NAME --planet ...``: the X-15 scenario on the rotating Earth, and refusals.

The numbers checked are closed forms of the navigation equations (tests/test_trim_planets.py
gives them): the X-15 scenario's comparison table must carry them, not only print.
"""

from __future__ import annotations

import json
import math

import pytest
from flightsim.cli import main as cli
from flightsim.core.units import FT_PER_M, G0_FT_S2
from flightsim.scenario import base as sc
from flightsim.scenarios import x15_lateral_decoupling as x15

GM = 3.986004418e14 * FT_PER_M**3
OMEGA = 7.292115e-5
R_NESC = 20902255.199


@pytest.mark.parametrize("args, message", [
    (["x15-lateral-decoupling", "--planet", "mars"], "unknown planet 'mars'"),
    (["x15-lateral-decoupling", "--planet", "wgs84", "--latitude-deg", "-91"],
     "--latitude-deg: expected a latitude within (-90, 90)"),
    (["x15-lateral-decoupling", "--latitude-deg", "30"], "--latitude-deg: has no effect on the flat"),
    (["x15-lateral-decoupling", "--heading-deg", "30"], "--heading-deg: has no effect on the flat"),
    (["f86-glidepath-airspeed", "--planet", "wgs84"], "flies on the flat Earth only"),
    (["x15-lateral-decoupling", "--planet", "wgs84", "--plant", "jsbsim"], "--plant jsbsim"),
])
def test_fly_bad_planet_options_exit_2_with_one_line(capsys, args, message):
    assert cli.main(["fly", *args, "--no-rrd"]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1, err


def test_fly_x15_on_wgs84_redoes_the_design_there(capsys):
    rc = cli.main(["fly", "x15-lateral-decoupling", "--quick", "--no-rrd", "--json", "--planet",
                   "wgs84", "--latitude-deg", "0", "--heading-deg", "90"])
    d = json.loads(capsys.readouterr().out)
    assert d["data"]["planet"] == {"planet": "wgs84", "latitude_deg": 0.0, "longitude_deg": 0.0,
                                   "heading_deg": 90.0}
    trim_alpha = d["data"]["trim"]["alpha_deg"]
    cmp = d["data"]["planet_comparison"]
    assert [c["planet"] for c in cmp["columns"]] == ["flat", "wgs84"]
    flat, here = cmp["values"]
    assert flat["alpha_deg"] == pytest.approx(20.0, abs=1e-6)  # Parashar's Table 4.1 condition
    assert here["alpha_deg"] == pytest.approx(trim_alpha, abs=1e-9)  # the run flew that trim
    # along the equator, eastward: up force / m = G (1 + 3/2 J2 (a/r)^2) - (V + Omega r)^2 / r
    a = 6378137.0 * FT_PER_M
    h, V = d["data"]["trim"]["altitude_ft"], d["data"]["trim"]["V_ft_s"]
    r = a + h
    g_up = GM / r**2 * (1 + 1.5 * 1.08262982e-3 * (a / r) ** 2) - (V + OMEGA * r) ** 2 / r
    assert here["effective_gravity_g0"] == pytest.approx(g_up / G0_FT_S2, abs=1e-11)
    assert here["phi_deg"] == pytest.approx(0.0, abs=1e-9)  # no side force along the equator
    for ch in ("phi", "beta"):
        assert here[f"here.{ch}_step.completed"]
    assert rc in (0, 1)  # the verdict is the scenario's own on this planet
    assert d["passed"] == (rc == 0)


def test_x15_comparison_on_the_default_run_carries_the_closed_forms():
    result = x15.SCENARIO.execute(sc.RunOptions(quick=True, extra={"sweep": "none"}))
    assert result.error is None
    cmp = result.data["planet_comparison"]
    labels = [c["label"] for c in cmp["columns"]]
    assert labels[0] == "flat Earth" and len(labels) == 4
    flat, rnd, east, west = cmp["values"]
    h, V = result.data["trim"]["altitude_ft"], result.data["trim"]["V_ft_s"]
    r = R_NESC + h
    assert rnd["effective_gravity_g0"] == pytest.approx((GM / r**2 - V**2 / r) / G0_FT_S2, abs=1e-11)
    assert rnd["effective_gravity_g0"] * G0_FT_S2 / (GM / R_NESC**2) == pytest.approx(0.935, abs=5e-4)
    lat = cmp["columns"][2]["latitude_deg"] * math.pi / 180
    # 2 Omega v_e cos(lat) each way; v_e is V to 1e-4 here (banked 1-3 deg at alpha 15-17 deg,
    # the track differs from the true heading by a few hundredths of a degree): rel 2e-4
    assert east["effective_gravity_g0"] - west["effective_gravity_g0"] == pytest.approx(
        -4 * OMEGA * V * math.cos(lat) / G0_FT_S2, rel=2e-4)
    # less lift needed: lower trim alpha on every planet, lowest eastward (Coriolis relief)
    assert flat["alpha_deg"] > west["alpha_deg"] > rnd["alpha_deg"] > east["alpha_deg"]
    assert "Flat Earth (the thesis's) against the round and rotating Earth" in result.report()
