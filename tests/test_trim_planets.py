"""Trim and linearization on the round and the rotating WGS-84 Earth, against closed forms.

The references are written out here from the navigation equations (Stevens & Lewis, Aircraft
Control and Simulation, 3rd ed., ch. 1; Etkin, Dynamics of Atmospheric Flight, ch. 5),
not taken from the kernel: in a trim steady relative to local NED the aerodynamic and thrust
force per unit mass ``f`` balances gravitation, the centrifugal term of the Earth's rotation,
the Coriolis term and the transport rate's centripetal term,

    f_n = (omega_turn + omega_en + 2 omega_ie) x v_n - G_n + omega_ie x (omega_ie x r_n),

with gravitation ``G`` inverse-square plus the J2 zonal harmonic.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from flightsim.analysis.linearize import linearize
from flightsim.analysis.trim import trim
from flightsim.cli.main import main as cli_main
from flightsim.core import dynamics as dyn
from flightsim.core.earth import PLANETS, Planet
from flightsim.core.model import load_aircraft
from flightsim.core.params import Environment, build, evaluate
from flightsim.core.units import DEG, FT_PER_M, G0_FT_S2

#: WGS-84 and the NESC sphere, from their defining documents (not from flightsim.core.earth)
A_WGS84 = 6378137.0 * FT_PER_M
F_WGS84 = 1.0 / 298.257223563
GM = 3.986004418e14 * FT_PER_M**3
J2 = 1.08262982e-3
OMEGA = 7.292115e-5
R_NESC = 20902255.199


@pytest.fixture(scope="module")
def f86():
    return load_aircraft("f86")


@pytest.fixture(scope="module")
def x15():
    return load_aircraft("x15")


def _on(ac, planet):
    return build(ac, Environment(planet=planet))


def _c_bn(phi, theta, psi):
    """NED to body, 3-2-1 Euler angles (written out, the 3-2-1 rotation product)."""
    cf, sf, ct, st, cp, sp = (math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta),
                              math.cos(psi), math.sin(psi))
    return np.array([[ct * cp, ct * sp, -st],
                     [sf * st * cp - cf * sp, sf * st * sp + cf * cp, sf * ct],
                     [cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct]])


def _specific_force_ned(tp) -> np.ndarray:
    """The trim's aerodynamic + thrust force per unit mass, local NED (ft/s^2)."""
    y = tp.y
    f_b = np.array([y[dyn.Y_AX], y[dyn.Y_AY], y[dyn.Y_AZ]])
    f = tp.flight
    return _c_bn(f["phi"], f["theta"], f["psi"]).T @ f_b


def _closed_form_ned(a, flat, omega, gm, j2, lat, lon, h, v_n, psi_dot) -> np.ndarray:
    """The right-hand side above for an ellipsoid (a, flattening), in local NED."""
    e2 = flat * (2 - flat)
    sl, cl, so, co = math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon)
    rn = a / math.sqrt(1 - e2 * sl * sl)
    rm = a * (1 - e2) / (1 - e2 * sl * sl) ** 1.5
    r_e = np.array([(rn + h) * cl * co, (rn + h) * cl * so, (rn * (1 - e2) + h) * sl])
    c_ne = np.array([[-sl * co, -sl * so, cl], [-so, co, 0.0], [-cl * co, -cl * so, -sl]])
    r2 = r_e @ r_e
    k = 1.5 * j2 * a * a / r2
    z2 = r_e[2] ** 2 / r2
    g_e = -gm / r2**1.5 * r_e * np.array([1 + k * (1 - 5 * z2), 1 + k * (1 - 5 * z2),
                                          1 + k * (3 - 5 * z2)])
    w_ie = np.array([omega * cl, 0.0, -omega * sl])
    vn, ve = v_n[0], v_n[1]
    w_en = np.array([ve / (rn + h), -vn / (rm + h), -ve * math.tan(lat) / (rn + h)])
    w_turn = np.array([0.0, 0.0, psi_dot])
    r_n = c_ne @ r_e
    return (np.cross(w_turn + w_en + 2 * w_ie, v_n) - c_ne @ g_e
            + np.cross(w_ie, np.cross(w_ie, r_n)))


def _v_ned(tp) -> np.ndarray:
    return np.array([tp.output("v_north"), tp.output("v_east"), tp.output("v_down")])


# ------------------------------------------------------------------------------ closed forms
def test_round_nonrotating_level_trim_needs_gravity_less_centrifugal_relief(x15):
    """Level flight over a sphere at rest: lift = m (GM / r^2 - V^2 / r), in any direction."""
    params = _on(x15, "round_nonrotating")
    ref = x15.reference
    V, h = ref["speed"].value, ref["altitude"].value
    r = R_NESC + h
    for lat, psi in ((0.0, 90.0), (40.0, 30.0), (-65.0, 200.0)):
        tp = trim(params, speed_ft_s=V, altitude_ft=h, latitude_deg=lat, heading_deg=psi)
        f_n = _specific_force_ned(tp)
        assert f_n[2] == pytest.approx(-(GM / r**2 - V**2 / r), abs=1e-9)
        # the rhumb line's side force (straight = constant true heading): v_e tan(lat) / r x v,
        # with the trim's own NED velocity (its track differs from the heading when banked)
        vn, ve, vd = _v_ned(tp)
        assert abs(vd) < 1e-9 and math.hypot(vn, ve) == pytest.approx(V, rel=1e-12)
        t = math.tan(lat * DEG)
        assert f_n[0] == pytest.approx(ve * ve * t / r, abs=1e-9)
        assert f_n[1] == pytest.approx(-ve * vn * t / r, abs=1e-9)


def test_x15_effective_gravity_is_0935_g(x15):
    """Issue 19: at 123,000 ft and 6,000 ft/s gravity is 1.2 % lower and the centrifugal relief
    5.3 %: the effective gravity is 0.935 of the surface value GM / R^2 (NESC sphere)."""
    params = _on(x15, "round_nonrotating")
    ref = x15.reference
    V, h = ref["speed"].value, ref["altitude"].value
    assert 122_500 < h < 124_000 and V == 6000.0
    g_surface = GM / R_NESC**2
    tp = trim(params, speed_ft_s=V, altitude_ft=h)
    g_eff = -_specific_force_ned(tp)[2]
    assert round(1 - (R_NESC / (R_NESC + h)) ** 2, 3) == 0.012
    assert round(V**2 / (R_NESC + h) / g_surface, 3) == 0.053
    assert round(g_eff / g_surface, 3) == 0.935
    assert tp.output("g_local") == pytest.approx(GM / (R_NESC + h) ** 2, rel=1e-12)
    # the flat trim carries the full standard gravity: its lift is 7 % larger, its alpha higher
    flat = trim(build(x15), speed_ft_s=V, altitude_ft=h)
    assert -_specific_force_ned(flat)[2] == pytest.approx(G0_FT_S2, rel=1e-12)
    assert flat.flight["alpha"] > tp.flight["alpha"] + 2 * DEG


@pytest.mark.parametrize("planet", ["round_rotating", "wgs84"])
def test_equator_east_and_west_differ_by_the_coriolis_term(f86, planet):
    """Along the equator the path is a circle of radius r = a + h turning with the Earth:
    f_down = -(G(r) - (V +- Omega r)^2 / r), so east and west differ by exactly 4 Omega V."""
    params = _on(f86, planet)
    V, h = 500.0, 10000.0
    a = A_WGS84 if planet == "wgs84" else R_NESC
    j2 = J2 if planet == "wgs84" else 0.0
    r = a + h
    grav = GM / r**2 * (1 + 1.5 * j2 * (a / r) ** 2)
    down = {}
    for psi, sign in ((90.0, 1.0), (270.0, -1.0)):
        tp = trim(params, speed_ft_s=V, altitude_ft=h, latitude_deg=0.0, heading_deg=psi)
        f_n = _specific_force_ned(tp)
        down[psi] = f_n[2]
        assert f_n[2] == pytest.approx(-(grav - (sign * V + OMEGA * r) ** 2 / r), abs=1e-9)
        assert abs(f_n[0]) < 1e-9 and abs(f_n[1]) < 1e-9
        assert abs(tp.flight["phi"]) < 1e-12
    assert down[90.0] - down[270.0] == pytest.approx(4 * OMEGA * V, abs=1e-9)


def test_east_west_difference_off_the_equator_is_4_omega_v_cos_lat(f86):
    params = _on(f86, "wgs84")
    lat = 34.9
    kw = dict(speed_ft_s=500.0, altitude_ft=20000.0, latitude_deg=lat, longitude_deg=-117.9)
    east = _specific_force_ned(trim(params, heading_deg=90.0, **kw))
    west = _specific_force_ned(trim(params, heading_deg=270.0, **kw))
    assert east[2] - west[2] == pytest.approx(4 * OMEGA * 500.0 * math.cos(lat * DEG), abs=1e-9)


@pytest.mark.parametrize("planet, lat, lon, psi, turn", [
    ("wgs84", 34.9, -117.9, 45.0, None),
    ("wgs84", -50.0, 170.0, 300.0, {"bank_deg": 30.0}),
    ("wgs84", 70.0, 20.0, 135.0, {"turn_rate_deg_s": -3.0}),
    ("round_rotating", 20.0, 0.0, 10.0, {"bank_deg": -45.0}),
    ("round_nonrotating", 60.0, 45.0, 250.0, {"turn_rate_deg_s": 2.0}),
])
def test_level_and_turning_trims_match_the_navigation_equations(f86, planet, lat, lon, psi, turn):
    params = _on(f86, planet)
    pl = PLANETS[planet]
    flat, omega, j2 = ((F_WGS84, OMEGA, J2) if planet == "wgs84" else
                       (0.0, OMEGA if planet == "round_rotating" else 0.0, 0.0))
    a = A_WGS84 if planet == "wgs84" else R_NESC
    assert (pl.equatorial_radius_ft, pl.flattening, pl.rotation_rate_rad_s, pl.j2) == pytest.approx(
        (a, flat, omega, j2), rel=1e-12)
    tp = trim(params, speed_ft_s=500.0, altitude_ft=15000.0, latitude_deg=lat, longitude_deg=lon,
              heading_deg=psi, **(turn or {}))
    assert tp.max_acceleration_residual <= 1e-10
    expect = _closed_form_ned(a, flat, omega, GM, j2, lat * DEG, lon * DEG, 15000.0, _v_ned(tp),
                              tp.flight["turn_rate"])
    assert _specific_force_ned(tp) == pytest.approx(expect, abs=1e-8)
    assert tp.output("lat") == pytest.approx(lat * DEG, abs=1e-12)
    assert math.remainder(tp.flight["psi"] - psi * DEG, 2 * math.pi) == pytest.approx(0.0, abs=1e-12)
    if turn and "bank_deg" in turn:
        assert tp.flight["phi"] == pytest.approx(turn["bank_deg"] * DEG, abs=1e-12)


def test_residual_is_polished_to_the_round_off_of_the_ecef_state(x15):
    """The tolerance of the flat trim (1e-10), and below a few times what one unit in the last
    place of the ECEF position (2e7 ft) moves the accelerations by: the planet's floor."""
    ref = x15.reference
    for planet, kw in (("wgs84", dict(latitude_deg=34.9, longitude_deg=-117.9, heading_deg=45.0)),
                       ("wgs84", dict(latitude_deg=0.0, heading_deg=90.0)),
                       ("round_nonrotating", {})):
        params = _on(x15, planet)
        tp = trim(params, speed_ft_s=ref["speed"].value, altitude_ft=ref["altitude"].value, **kw)
        assert tp.max_acceleration_residual <= 1e-10
        xd0, _ = evaluate(0.0, tp.x, tp.u, params)
        floor = 0.0
        for i in range(3):
            x = tp.x.copy()
            x[dyn.X_POS + i] += np.spacing(abs(x[dyn.X_POS + i]))
            xd, _ = evaluate(0.0, x, tp.u, params)
            floor = max(floor, np.max(np.abs(xd[dyn.X_VEL:dyn.X_VEL + 3] - xd0[dyn.X_VEL:dyn.X_VEL + 3])))
        assert tp.max_acceleration_residual <= 8 * floor + 1e-14, (planet, kw, floor)


def test_a_trim_on_the_rotating_earth_stays_steady_relative_to_local_ned(f86):
    """Flown open loop for 10 s from a trim heading east or west (gravity and the frame's rates
    do not change along a parallel), airspeed, alpha, the attitude to the local horizon and
    the altitude stay put: the rates the trim gives the body keep it there."""
    # lazy: the integrator is not needed by the other tests
    from flightsim.core.simulate import simulate

    params = _on(f86, "wgs84")
    for lat, psi in ((0.0, 90.0), (34.9, 270.0)):
        tp = trim(params, speed_ft_s=500.0, altitude_ft=20000.0, latitude_deg=lat, heading_deg=psi)
        log = simulate(params, tp.x, tp.u, 10.0, 0.01)
        for k, tol in (("V", 1e-6), ("alpha", 1e-8), ("theta", 1e-8), ("phi", 1e-8), ("beta", 1e-8),
                       ("psi", 1e-8), ("h", 1e-5)):
            drift = np.max(np.abs(log[k] - tp.output(k)))
            assert drift < tol, (lat, k, drift)
        # the track: off the equator the bank that holds the heading (Coriolis, rhumb line) also
        # turns the velocity off it by V sin(alpha) sin(phi) north: the latitude moves at
        # v_n / (R_M + h), the meridian's radius of curvature written out
        e2 = F_WGS84 * (2 - F_WGS84)
        r_m = A_WGS84 * (1 - e2) / (1 - e2 * math.sin(lat * DEG) ** 2) ** 1.5
        v_n = tp.output("v_north")
        if lat:
            a, f = tp.flight["alpha"], tp.flight["phi"]
            assert v_n == pytest.approx(500.0 * math.sin(a) * math.sin(f) * math.sin(psi * DEG),
                                        rel=1e-9)
        else:
            assert abs(v_n) < 1e-9
        assert log["lat"][-1] - tp.output("lat") == pytest.approx(v_n * 10.0 / (r_m + 20000.0),
                                                                   rel=1e-4, abs=1e-13)


# ------------------------------------------------------------------------------ linearization
def test_linearization_tends_to_the_flat_earth_model_as_the_radius_grows(f86):
    """A sphere at rest with surface gravity g0 at the trim's altitude: the full model's A
    differs from the flat one by terms of order V / R and g / R (the gravity gradient and the
    transport rate), which fall as 1 / R."""
    V, h = 400.0, 5000.0
    flat = linearize(trim(build(f86), speed_ft_s=V, altitude_ft=h, heading_deg=30.0), "full")
    diffs = []
    for R in (2.09e7, 2.09e9, 2.09e11):
        big = Planet("big", "sphere", R, 0.0, 0.0, G0_FT_S2 * (R + h) ** 2)
        tp = trim(build(f86, Environment(planet=big)), speed_ft_s=V, altitude_ft=h, latitude_deg=30.0,
                  heading_deg=30.0)
        lm = linearize(tp, "full")
        assert lm.states == flat.states
        diffs.append(np.max(np.abs(lm.A - flat.A) / (np.abs(flat.A) + 1e-3)))
    assert diffs[0] > 1e-4  # the round Earth is visibly different at the Earth's radius
    assert diffs[1] == pytest.approx(diffs[0] / 100, rel=0.05)
    assert diffs[2] == pytest.approx(diffs[0] / 10_000, rel=0.05)
    err = np.abs(lm.A - flat.A) - 1e-6 * np.abs(flat.A)
    assert np.max(err) < 1e-5, (np.max(err), np.unravel_index(np.argmax(err), err.shape))
    # the altitude rate's closed form on the planet too: d(h_dot)/d(theta) = V in level flight
    assert lm.A[lm.states.index("altitude"), lm.states.index("theta")] == pytest.approx(V, rel=1e-9)


# ------------------------------------------------------------------------------ command line
def test_cli_trim_and_linearize_on_wgs84(capsys):
    rc = cli_main(["trim", "f86", "--speed-fps", "500", "--altitude-ft", "10000", "--gamma-deg", "0",
                   "--planet", "wgs84",
                   "--latitude-deg", "0", "--heading-deg", "90", "--json"])
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    assert d["planet"] == "wgs84"
    assert d["flight"]["psi_deg"] == pytest.approx(90.0)
    assert max(abs(d["residual"][k]) for k in ("udot", "vdot", "wdot")) <= 1e-10
    # inertial q of east-bound level flight at the equator: the Earth rate and the transport rate
    # V / r both lie along north, which is the body's -y axis heading east: q = -cos(phi) (Omega + V/r)
    r = A_WGS84 + 10000.0
    assert d["flight"]["q"] == pytest.approx(-math.cos(d["flight"]["phi"]) * (OMEGA + 500.0 / r),
                                             rel=1e-9)
    rc = cli_main(["linearize", "f86", "--speed-fps", "500", "--altitude-ft", "10000", "--planet",
                   "round", "--states", "longitudinal", "--json"])
    assert rc == 0
    m = json.loads(capsys.readouterr().out)
    assert m["trim"]["planet"] == "round_nonrotating" and m["states"] == ["V", "alpha", "q", "theta"]


@pytest.mark.parametrize("args, message", [
    (["--planet", "mars"], "unknown planet 'mars'"),
    (["--planet", "wgs84", "--latitude-deg", "95"], "--latitude-deg: expected a latitude within"),
    (["--planet", "wgs84", "--latitude-deg", "-90"], "--latitude-deg: expected a latitude within"),
    (["--latitude-deg", "30"], "--latitude-deg: has no effect on the flat Earth"),
    (["--planet", "flat", "--longitude-deg", "30"], "--longitude-deg: has no effect on the flat Earth"),
    (["--planet", "wgs84", "--longitude-deg", "nan"], "--longitude-deg: expected a finite number"),
])
def test_cli_bad_planet_options_are_one_line_exit_2(capsys, args, message):
    """Unknown or out-of-range values, and options without effect (issue 16)."""
    for command in ("trim", "linearize"):
        rc = cli_main([command, "f86", *args])
        err = capsys.readouterr().err
        assert rc == 2
        assert message in err and len(err.strip().splitlines()) == 1, err


def test_cli_linearize_refuses_the_seed_forms_on_a_planet(capsys):
    for extra in (["--form", "parashar"], ["--states", "parashar", "--thesis-approximations"]):
        assert cli_main(["linearize", "x15", "--planet", "wgs84", *extra]) == 2
        err = capsys.readouterr().err
        assert "forms are of the flat Earth" in err and len(err.strip().splitlines()) == 1


def test_a_given_state_on_a_planet_turns_with_local_ned_as_the_trim_does(f86):
    """``initial_condition(trimmed=False)`` at the trim's own alpha, pitch and controls rebuilds
    the trim's state: the same ECEF position, attitude and inertial rates (Earth + transport)."""
    from flightsim.analysis.condition import initial_condition

    params = _on(f86, "wgs84")
    kw = dict(latitude_deg=0.0, longitude_deg=10.0, heading_deg=90.0)
    tp = trim(params, speed_ft_s=500.0, altitude_ft=10000.0, **kw)
    x0, u, how = initial_condition(params, speed_fps=500.0, altitude_ft=10000.0, gamma_deg=0.0,
                                   alpha_deg=math.degrees(tp.flight["alpha"]), controls=tp.controls,
                                   trimmed=False, **kw)
    assert how == "given"
    assert x0 == pytest.approx(tp.x, rel=1e-9, abs=1e-12)
    with pytest.raises(ValueError, match="latitude and longitude are for a planet"):
        initial_condition(build(f86), speed_fps=500.0, trimmed=False, latitude_deg=10.0)
