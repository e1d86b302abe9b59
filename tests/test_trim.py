"""Trim: the seed aircraft's reference conditions, every kind of steady flight, and typed failures."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import body_dict
from flightsim.analysis.flight_condition import FlightCondition
from flightsim.analysis.trim import ACCELERATIONS, TrimError, trim
from flightsim.cli.main import main as cli_main
from flightsim.core.atmosphere import RHO_SL_SLUG_FT3, atmosphere
from flightsim.core.model import aircraft_from_dict, load_aircraft
from flightsim.core.params import build, evaluate
from flightsim.core.units import DEG, G0_FT_S2, KT_TO_FT_S


@pytest.fixture(scope="module")
def f86():
    return build(load_aircraft("f86"))


@pytest.fixture(scope="module")
def x15():
    return build(load_aircraft("x15"))


@pytest.fixture(scope="module")
def f86_ref(f86):
    return trim(f86, speed_ft_s=275.0, altitude_ft=0.0, gamma_deg=-3.0)


def test_f86_reference_trim_matches_darcy_forbes(f86_ref, f86):
    tp = f86_ref
    assert tp.max_acceleration_residual <= 1e-10
    assert abs(tp.residual["gamma"]) <= 1e-12
    # Darcy & Forbes App. II-C.1: CL_trim = 2 W cos(gamma) / (rho V^2 S) = .597 (ERRATA: not .577).
    # That formula leaves out the lift of the thrust, T sin(alpha) = 56 lbf here, so the full trim
    # sits 0.2 % lower (the aircraft file's author found 0.5958); allow 0.3 %.
    cl = tp.output("CL")
    assert cl == pytest.approx(0.597, rel=3e-3)
    assert cl < 0.597
    # ...and it is exactly the document's balance once the thrust's lift is counted
    ac = f86.aircraft
    qs = tp.output("qbar") * ac.S
    alpha = tp.flight["alpha"]
    weight_normal = ac.mass * G0_FT_S2 * math.cos(-3 * DEG)
    assert cl * qs + tp.output("thrust") * math.sin(alpha) == pytest.approx(weight_normal, rel=1e-12)
    # the document's own numbers (W = 15,500 lb, rho = .002378) give 0.5977, printed .597
    doc_cl = 2 * 15500.0 * math.cos(-3 * DEG) / (0.002378 * 275.0**2 * ac.S)
    assert doc_cl == pytest.approx(0.597, abs=1e-3)
    # with US76's .0023769 the same formula says 0.5980: the 0.37 % gap to this trim is the thrust
    us76_cl = 2 * ac.mass * G0_FT_S2 * math.cos(-3 * DEG) / (RHO_SL_SLUG_FT3 * 275.0**2 * ac.S)
    assert us76_cl - cl == pytest.approx(tp.output("thrust") * math.sin(alpha) / qs, rel=1e-9)
    # alpha1 = 9.5 deg printed to 0.1 deg; CD_trim = .0445 printed to 3 figures
    assert math.degrees(alpha) == pytest.approx(9.5, abs=0.05)
    assert tp.output("CD") == pytest.approx(0.0445, abs=0.0005)
    # the file author's numbers: elevator +0.009 deg, throttle 0.0685, thrust 342 lbf
    assert math.degrees(tp.controls["elevator"]) == pytest.approx(0.009, abs=0.001)
    assert tp.controls["throttle"] == pytest.approx(0.0685, abs=1e-4)
    assert tp.output("thrust") == pytest.approx(342.0, abs=0.5)
    assert math.degrees(tp.flight["gamma"]) == pytest.approx(-3.0, abs=1e-10)


def test_auxiliary_states_in_equilibrium(f86_ref, f86):
    tp = f86_ref
    aux = tp.xdot[13:]
    assert np.max(np.abs(aux)) <= 1e-12
    assert tp.state_dict()["act_elevator"] == pytest.approx(tp.controls["elevator"], abs=1e-15)
    assert tp.state_dict()["eng_J47"] == pytest.approx(tp.controls["throttle"], abs=1e-15)
    assert tp.state_dict()["sens_airspeed"] == pytest.approx(275.0, abs=1e-9)
    # the stored vectors are what the dynamics function says
    xdot, y = evaluate(0.0, tp.x, tp.u, f86)
    np.testing.assert_array_equal(xdot, tp.xdot)


def test_x15_table_4_1_condition(x15):
    ref = x15.aircraft.reference
    tp = trim(x15, speed_ft_s=6000.0, altitude_ft=ref["altitude"].value)
    assert tp.max_acceleration_residual <= 1e-10
    # the file matches U1 = 6,000 ft/s, qbar = 200 psf, alpha1 = 20 deg with zero elevator
    assert tp.output("qbar") == pytest.approx(200.0, rel=1e-6)
    assert math.degrees(tp.flight["alpha"]) == pytest.approx(20.0, abs=1e-5)
    assert abs(tp.controls["elevator"]) < 1e-6
    assert tp.controls["throttle"] == pytest.approx(ref["throttle"].value, rel=1e-5)
    assert tp.output("CL") == pytest.approx(ref["CL"].value, rel=1e-5)


@pytest.mark.parametrize("kw", [
    {"gamma_deg": 0.0},
    {"gamma_deg": 4.0},
    {"gamma_deg": -3.0, "beta_deg": 4.0},
    {"bank_deg": 30.0},
    {"bank_deg": -20.0, "gamma_deg": 2.0},
    {"turn_rate_deg_s": 3.0},
    {"load_factor": 1.5},
])
def test_steady_conditions_converge(f86, kw):
    tp = trim(f86, speed_ft_s=300.0, altitude_ft=5000.0, **kw)
    assert tp.max_acceleration_residual <= 1e-10
    assert tp.flight["gamma"] == pytest.approx(kw.get("gamma_deg", 0.0) * DEG, abs=1e-12)
    assert tp.flight["beta"] == pytest.approx(kw.get("beta_deg", 0.0) * DEG, abs=1e-15)
    assert set(ACCELERATIONS) <= set(tp.residual)
    # what was fixed and what was free partition the problem
    assert {"V", "altitude", "gamma", "beta"} <= set(tp.fixed)
    assert {"alpha", "theta", "throttle", "elevator", "aileron", "rudder"} <= set(tp.free)
    assert not set(tp.fixed) & set(tp.free)
    json.dumps(tp.to_dict())


def test_turn_by_bank_and_by_rate_agree(f86):
    by_bank = trim(f86, speed_ft_s=300.0, bank_deg=30.0)
    omega = by_bank.flight["turn_rate"]
    by_rate = trim(f86, speed_ft_s=300.0, turn_rate_deg_s=math.degrees(omega))
    assert by_rate.flight["phi"] == pytest.approx(30.0 * DEG, abs=1e-9)
    np.testing.assert_allclose(by_rate.u, by_bank.u, atol=1e-9)
    # steady turn kinematics: body rates are the heading rate about the vertical
    f = by_bank.flight
    th, ph = f["theta"], f["phi"]
    assert f["p"] == pytest.approx(-omega * math.sin(th), abs=1e-15)
    assert f["q"] == pytest.approx(omega * math.sin(ph) * math.cos(th), abs=1e-15)
    assert f["r"] == pytest.approx(omega * math.cos(ph) * math.cos(th), abs=1e-15)
    # a steady level turn is a horizontal circle: the specific force balances gravity and the
    # centripetal acceleration V omega exactly
    f_sp = math.sqrt(sum(by_bank.output(k) ** 2 for k in ("ax", "ay", "az")))
    assert f_sp == pytest.approx(math.hypot(G0_FT_S2, 300.0 * omega), rel=1e-12)
    # and the turn rate is near g tan(mu) / V, mu the bank of the velocity (sin mu = sin phi cos
    # theta at zero sideslip); not exact, the rudder's side force (ay = -0.09 ft/s^2) tilts it
    mu = math.asin(math.sin(ph) * math.cos(th))
    assert omega == pytest.approx(G0_FT_S2 * math.tan(mu) / 300.0, rel=0.01)


def test_pull_up_reaches_the_load_factor(f86):
    tp = trim(f86, speed_ft_s=350.0, load_factor=1.8)
    assert tp.output("nz") == pytest.approx(1.8, abs=1e-12)
    assert tp.flight["q"] > 0
    assert tp.flight["p"] == 0.0 and tp.flight["r"] == 0.0
    # wdot = 0 at the instant (v = p = 0): Fz/m + g cos(theta) + q u = 0, and nz = -Fz / (m g0)
    u_b = tp.x[3]
    g0 = G0_FT_S2
    assert tp.flight["q"] * u_b == pytest.approx(g0 * 1.8 - g0 * math.cos(tp.flight["theta"]), rel=1e-12)


def test_speed_as_mach_and_eas(f86):
    tp = trim(f86, mach=0.3, altitude_ft=10000.0)
    assert tp.flight["V"] == pytest.approx(0.3 * atmosphere(10000.0).a_ft_s, rel=1e-14)
    assert tp.output("mach") == pytest.approx(0.3, rel=1e-12)
    tp = trim(f86, eas_kt=180.0, altitude_ft=10000.0)
    eas = tp.flight["V"] * math.sqrt(atmosphere(10000.0).rho_slug_ft3 / RHO_SL_SLUG_FT3)
    assert eas == pytest.approx(180.0 * KT_TO_FT_S, rel=1e-14)
    assert tp.max_acceleration_residual <= 1e-10


def test_throttle_limit_names_the_throttle(f86):
    with pytest.raises(TrimError) as err:
        trim(f86, speed_ft_s=275.0, gamma_deg=20.0)
    e = err.value
    assert isinstance(e, ValueError)
    assert e.limiting_control == "throttle" and e.value == 1.0
    assert "'throttle'" in str(e) and "maximum (1)" in str(e)
    assert abs(e.residual["udot"]) > 1.0


def test_rudder_limit_names_the_rudder(f86):
    with pytest.raises(TrimError) as err:
        trim(f86, speed_ft_s=275.0, beta_deg=20.0)
    assert err.value.limiting_control == "rudder"
    assert err.value.value == pytest.approx(20 * DEG)
    assert "'rudder'" in str(err.value) and "20 deg" in str(err.value)


def test_envelope_is_checked(f86):
    with pytest.raises(TrimError, match="alpha = .* beyond alpha_max = 18 deg"):
        trim(f86, speed_ft_s=200.0, bank_deg=60.0)
    tp = trim(f86, speed_ft_s=200.0, bank_deg=60.0, check_envelope=False)
    assert tp.flight["alpha"] > 18 * DEG and tp.max_acceleration_residual <= 1e-10


def test_no_thrust_no_level_trim():
    # a body with one elevator and no engine cannot hold a speed in level flight: no solution
    ac = aircraft_from_dict(body_dict(aero={"axes": "stability",
                                            "CL": {"alpha": {"value": 5.0, "unit": "1/rad",
                                                             "source": "test"}},
                                            "CD": {"const": {"value": 0.03, "unit": "1",
                                                             "source": "test"}},
                                            "Cm": {"alpha": {"value": -1.0, "unit": "1/rad",
                                                             "source": "test"},
                                                   "elevator": {"value": -1.0, "unit": "1/rad",
                                                                "source": "test"}}}),
                            path="glider.toml")
    with pytest.raises(TrimError, match="cannot trim") as err:
        trim(ac, speed_ft_s=300.0, gamma_deg=0.0)
    assert abs(err.value.residual["udot"]) > 0.1
    assert err.value.limiting_control is None


def test_fixed_controls_and_bad_requests(f86):
    tp = trim(f86, speed_ft_s=300.0, fixed_controls={"aileron": 0.0, "rudder": 0.0})
    assert "aileron" in tp.fixed and "aileron" not in tp.free
    assert tp.max_acceleration_residual <= 1e-10
    with pytest.raises(KeyError, match="unknown input 'flaps'"):
        trim(f86, speed_ft_s=300.0, fixed_controls={"flaps": 0.0})
    with pytest.raises(ValueError, match="exactly one of speed_ft_s, mach, eas_kt"):
        FlightCondition(speed_ft_s=300.0, mach=0.3)
    with pytest.raises(ValueError, match="exactly one"):
        FlightCondition()
    with pytest.raises(ValueError, match="bank_deg or turn_rate_deg_s, not both"):
        FlightCondition(speed_ft_s=300.0, bank_deg=10.0, turn_rate_deg_s=2.0)
    with pytest.raises(ValueError, match="load_factor is for a symmetric pull-up"):
        FlightCondition(speed_ft_s=300.0, bank_deg=10.0, load_factor=2.0)
    with pytest.raises(ValueError, match="must be positive"):
        FlightCondition(speed_ft_s=-1.0)
    with pytest.raises(ValueError, match="initial: unknown trim variables"):
        trim(f86, speed_ft_s=300.0, initial={"flaps": 0.1})


def test_latitude_is_refused_on_the_flat_earth(f86):
    # a planet's trims are tested in tests/test_trim_planets.py
    with pytest.raises(ValueError, match="latitude_deg and longitude_deg are for a planet"):
        trim(f86, speed_ft_s=275.0, latitude_deg=30.0)
    with pytest.raises(ValueError, match=r"latitude_deg must be within \(-90, 90\)"):
        FlightCondition(speed_ft_s=275.0, latitude_deg=90.0)


def test_initial_guess_from_a_neighbour(f86, f86_ref):
    tp = trim(f86, speed_ft_s=280.0, gamma_deg=-3.0, initial=f86_ref)
    assert tp.iterations <= 4
    assert tp.max_acceleration_residual <= 1e-10


def test_cli_trim_json(capsys):
    assert cli_main(["trim", "f86", "--speed-fps", "275", "--altitude-ft", "0", "--gamma-deg", "-3",
                     "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    # Darcy & Forbes (seed 000) App. II-C.1 prints CL_trim = .597 (ERRATA: the ".577" later is
    # .597); the printed formula leaves out the thrust's lift (see the test above): 0.3 %
    assert d["outputs"]["CL"] == pytest.approx(0.597, rel=3e-3)
    # regression value (our own output on 2026-12-23), not a reference
    assert d["outputs"]["CL"] == pytest.approx(0.5958, abs=1e-4)
    assert d["flight"]["alpha_deg"] == pytest.approx(9.481, abs=1e-3)
    assert max(abs(d["residual"][k]) for k in ACCELERATIONS) <= 1e-10
    assert set(d) >= {"condition", "flight", "controls", "state", "residual", "free", "fixed"}


def test_cli_trim_errors(capsys):
    assert cli_main(["trim", "f86", "--speed-fps", "275", "--gamma-deg", "20"]) == 2
    err = capsys.readouterr().err
    assert "throttle" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert cli_main(["trim", "f86", "--speed-fps", "275", "--fix", "flaps=1"]) == 2
    assert "unknown control" in capsys.readouterr().err
    with pytest.raises(SystemExit):  # argparse: the two are mutually exclusive
        cli_main(["trim", "f86", "--bank-deg", "20", "--turn-rate-dps", "3"])
