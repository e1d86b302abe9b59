"""Planet models and the planet branch of the dynamics: closed forms, invariants, poles, date line."""

from __future__ import annotations

import math

import numpy as np
import pytest
from flightsim.core import dynamics as dyn
from flightsim.core.aircraft import Aircraft
from flightsim.core.earth import (
    PLANETS,
    Planet,
    PlanetError,
    dcm_ecef_to_ned,
    ecef_from_geodetic,
    eci_from_ecef,
    geodetic_from_ecef,
    get_planet,
    gravitation_ecef,
    gravity_ecef,
)
from flightsim.core.params import Environment, build, evaluate
from flightsim.core.simulate import simulate
from flightsim.core.state import (
    dcm_from_quaternion,
    make_geodetic_state,
    make_state,
    quaternion_ecef_to_ned,
)
from flightsim.core.units import FT_PER_M

WGS84 = PLANETS["wgs84"]
D = math.pi / 180


def _ball(cd: float = 0.0, inertia=(3.6, 3.6, 3.6)) -> Aircraft:
    """A 1-slug sphere with constant drag along the air-relative velocity (NESC's cannonball)."""
    return Aircraft(name="ball", description="test ball", path="test", mass=1.0,
                    inertia=np.diag(inertia), cg=np.zeros(3), aero_ref=np.zeros(3), S=0.1963495,
                    b=1.0, cbar=1.0, controls={}, aero_axes="wind",
                    terms={"CD": {"const": cd}, "CY": {}, "CL": {}, "Cl": {}, "Cm": {}, "Cn": {}},
                    tables=[], polar=None, engines=[], sensors={}, envelope={"V_min": 0.0})


def _potential(r: np.ndarray, p: Planet) -> np.ndarray:
    """Gravitational potential with J2: -GM/r (1 - J2 (a/r)^2 P2(z/r))."""
    x, y, z = r[..., 0], r[..., 1], r[..., 2]
    rr = np.sqrt(x * x + y * y + z * z)
    return -p.gm_ft3_s2 / rr + p.gm_ft3_s2 * p.j2 * p.equatorial_radius_ft ** 2 * (
        3 * z * z - rr * rr) / (2 * rr ** 5)


def _ecef_velocity(X: np.ndarray) -> np.ndarray:
    c = np.array([dcm_from_quaternion(q) for q in X[:, dyn.X_QUAT:dyn.X_QUAT + 4]])
    return np.einsum("kji,kj->ki", c, X[:, dyn.X_VEL:dyn.X_VEL + 3])


def _jacobi(X: np.ndarray, p: Planet) -> np.ndarray:
    """Energy in the rotating frame: 1/2 |v_e|^2 + potential - 1/2 Omega^2 (x^2 + y^2)."""
    r = X[:, :3]
    v = _ecef_velocity(X)
    w = p.rotation_rate_rad_s
    return 0.5 * np.sum(v * v, axis=1) + _potential(r, p) - 0.5 * w * w * (r[:, 0] ** 2 + r[:, 1] ** 2)


def test_planets_and_errors():
    assert get_planet("wgs84") is WGS84
    assert WGS84.equatorial_radius_ft == pytest.approx(6378137.0 / 0.3048, rel=1e-15)
    assert WGS84.polar_radius_ft * 0.3048 == pytest.approx(6356752.314245, abs=1e-6)  # WGS-84 b
    assert PLANETS["round_nonrotating"].rotation_rate_rad_s == 0.0
    with pytest.raises(PlanetError, match="unknown planet 'mars'"):
        get_planet("mars")
    with pytest.raises(PlanetError, match="flattening"):
        Planet("bad", "", 1.0, 1.5, 0.0, 1.0)
    with pytest.raises(PlanetError, match="planet 'venus'"):
        Environment(planet="venus")
    with pytest.raises(ValueError, match="wind_shear_ned_1_s"):
        Environment(planet="wgs84", wind_shear_ned_1_s=(0.0, 1.0))


def test_geodetic_round_trip_everywhere_including_poles_and_date_line():
    rng = np.random.default_rng(8)
    lat = rng.uniform(-np.pi / 2, np.pi / 2, 20000)
    lon = rng.uniform(-np.pi, np.pi, 20000)
    h = rng.uniform(-3.0e4, 3.0e6, 20000)
    lat[:4] = [np.pi / 2, -np.pi / 2, 89.95 * D, 0.0]
    lon[:4] = [0.0, 0.0, -45 * D, np.pi]
    r = ecef_from_geodetic(lat, lon, h, WGS84)
    la, lo, hh = geodetic_from_ecef(r, WGS84)
    assert np.max(np.abs(la - lat)) < 1e-14
    assert np.max(np.abs(hh - h)) < 1e-7  # ft, at up to 3e6 ft
    dl = np.angle(np.exp(1j * (lo - lon)))
    assert np.max(np.abs(dl[2:])) < 1e-14  # the longitude of a pole is taken as 0
    np.testing.assert_array_equal(lo[:2], 0.0)
    # the sphere: r - R and the geocentric latitude
    s = PLANETS["round_rotating"]
    r = ecef_from_geodetic(0.3, 1.0, 1234.5, s)
    assert np.linalg.norm(r) == pytest.approx(s.equatorial_radius_ft + 1234.5, rel=1e-15)
    la, lo, hh = geodetic_from_ecef(r, s)
    assert (la, lo, hh) == pytest.approx((0.3, 1.0, 1234.5), abs=1e-8)  # r ~ 2e7 ft: round-off


def test_ned_frame_and_its_quaternion():
    for lat, lon in ((0.0, 0.0), (36 * D, -75 * D), (89.95 * D, -45 * D), (-0.4, 3.1)):
        c = dcm_ecef_to_ned(lat, lon)
        np.testing.assert_allclose(c @ c.T, np.eye(3), atol=1e-15)
        np.testing.assert_allclose(dcm_from_quaternion(quaternion_ecef_to_ned(lat, lon)), c,
                                   atol=1e-15)
        up = ecef_from_geodetic(lat, lon, 1.0, WGS84) - ecef_from_geodetic(lat, lon, 0.0, WGS84)
        np.testing.assert_allclose(c @ up, [0, 0, -1], atol=1e-8)  # down is along -normal


def test_gravitation_is_the_gradient_of_the_j2_potential_and_matches_known_values():
    r = np.array([[1.2e7, -9.0e6, 1.3e7], [2.1e7, 0.0, 0.0], [1.0, 2.0, 2.09e7]])
    g = gravitation_ecef(r, WGS84)
    h = 1.0  # ft; central differences of a smooth potential over 2e7 ft
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        fd = -(_potential(r + e, WGS84) - _potential(r - e, WGS84)) / (2 * h)
        np.testing.assert_allclose(g[:, k], fd, rtol=1e-7, atol=1e-7)  # fd round-off ~7e-8
    # NESC participants 3-6 print localGravity_ft_s2 = 32.1065359519 at latitude 0, longitude 0,
    # 30,000 ft (case 1, t = 0), and participants 4-5 32.1885754492 at case 11's start
    p0 = ecef_from_geodetic(0.0, 0.0, 30000.0, WGS84)
    assert np.linalg.norm(gravitation_ecef(p0, WGS84)) == pytest.approx(32.1065359519, rel=1e-10)
    p11 = ecef_from_geodetic(36.01916667 * D, -75.67444444 * D, 10013.0, WGS84)
    assert np.linalg.norm(gravitation_ecef(p11, WGS84)) == pytest.approx(32.1885754492, rel=1e-10)
    # WGS-84 normal gravity on the ellipsoid (NIMA TR8350.2 eq. 4-1 constants): 9.7803253359 m/s^2
    # at the equator, 9.8321849378 at the poles; J2-only gravitation reproduces them to the
    # size of the neglected harmonics (about 1e-5)
    for lat, gamma in ((0.0, 9.7803253359), (90.0, 9.8321849378)):
        r = ecef_from_geodetic(lat * D, 0.0, 0.0, WGS84)
        assert np.linalg.norm(gravity_ecef(r, WGS84)) == pytest.approx(gamma * FT_PER_M, rel=2e-5)


def test_eci_conversion_turns_with_the_earth():
    r = ecef_from_geodetic(0.0, 0.0, 0.0, WGS84)
    ri, vi = eci_from_ecef(0.0, r, np.zeros(3), WGS84)
    assert vi[1] == pytest.approx(WGS84.rotation_rate_rad_s * r[0], rel=1e-15)  # 1525.9 ft/s east
    t = math.pi / 2 / WGS84.rotation_rate_rad_s  # a quarter turn
    ri, vi = eci_from_ecef(t, r, np.zeros(3), WGS84)
    np.testing.assert_allclose(ri, [0.0, r[0], 0.0], atol=1e-6)


def test_kernel_outputs_agree_with_the_earth_module():
    P = build(_ball(0.1), Environment(planet="wgs84", wind_ned_ft_s=(3.0, -4.0, 0.5)))
    x = make_geodetic_state(P, 36.0 * D, -75.0 * D, 12000.0, (400.0, 300.0, -20.0), 0.1, 0.05,
                            0.7, (0.01, -0.02, 0.03))
    _, y = evaluate(0.0, x, np.zeros(0), P)
    lat, lon, h = geodetic_from_ecef(x[:3], WGS84)
    assert y[dyn.Y_LAT] == pytest.approx(float(lat), abs=1e-15)
    assert y[dyn.Y_LON] == pytest.approx(float(lon), abs=1e-15)
    assert y[dyn.Y_H] == pytest.approx(12000.0, abs=1e-7)
    assert y[dyn.Y_GLOC] == pytest.approx(np.linalg.norm(gravitation_ecef(x[:3], WGS84)), rel=1e-14)
    np.testing.assert_allclose(y[[dyn.Y_VN, dyn.Y_VE, dyn.Y_VD]], [400.0, 300.0, -20.0], atol=1e-10)
    np.testing.assert_allclose(y[[dyn.Y_PHI, dyn.Y_THETA, dyn.Y_PSI]], [0.1, 0.05, 0.7], atol=1e-14)
    # air data use the velocity relative to the wind
    c_bn = dcm_from_quaternion(quaternion_ecef_to_ned(36 * D, -75 * D))
    c_b = dcm_from_quaternion(x[6:10]) @ c_bn.T
    va = c_b @ (np.array([400.0, 300.0, -20.0]) - [3.0, -4.0, 0.5])
    assert y[dyn.Y_V] == pytest.approx(np.linalg.norm(va), rel=1e-14)
    assert y[dyn.Y_ALPHA] == pytest.approx(math.atan2(va[2], va[0]), abs=1e-14)
    # body rates relative to the Earth: the state's minus the Earth rate in body axes
    w_e = c_b @ c_bn @ [0.0, 0.0, WGS84.rotation_rate_rad_s]
    np.testing.assert_allclose(y[[dyn.Y_PE, dyn.Y_QE, dyn.Y_RE]],
                               np.array([0.01, -0.02, 0.03]) - w_e, atol=1e-16)


def test_make_state_on_a_planet_and_trimmed_rates():
    P = build(_ball(), Environment(planet="round_rotating"))
    x = make_state(P, V=500.0, altitude=1000.0, alpha=0.05, theta=0.05, psi=1.0, latitude=0.2,
                   longitude=-3.0)
    _, y = evaluate(0.0, x, np.zeros(0), P)
    assert (y[dyn.Y_V], y[dyn.Y_H], y[dyn.Y_LAT], y[dyn.Y_LON], y[dyn.Y_PSI]) == pytest.approx(
        (500.0, 1000.0, 0.2, -3.0, 1.0), abs=1e-9)
    with pytest.raises(ValueError, match="north/east"):
        make_state(P, V=500.0, north=10.0)
    with pytest.raises(ValueError, match="latitude/longitude"):
        make_state(build(_ball()), V=500.0, latitude=0.1)
    with pytest.raises(ValueError, match="rates_relative_to"):
        make_geodetic_state(P, 0.0, 0.0, 0.0, rates_relative_to="body")
    # rates relative to NED: zero body rates keep the attitude to the horizon at t = 0
    x = make_geodetic_state(P, 0.6, 0.3, 5000.0, (300.0, 400.0, 0.0), 0.0, 0.02, 0.9,
                            rates_relative_to="ned")
    xd, _ = evaluate(0.0, x, np.zeros(0), P)
    h = 1e-3
    x2 = x + h * xd
    x2[6:10] /= np.linalg.norm(x2[6:10])
    x1 = x - h * xd
    x1[6:10] /= np.linalg.norm(x1[6:10])
    e2 = evaluate(0.0, x2, np.zeros(0), P)[1][[dyn.Y_PHI, dyn.Y_THETA, dyn.Y_PSI]]
    e1 = evaluate(0.0, x1, np.zeros(0), P)[1][[dyn.Y_PHI, dyn.Y_THETA, dyn.Y_PSI]]
    # the attitude to NED changes only by the heading change of a great circle (psi) and the
    # sphere's curvature under a level flight path; the body itself does not turn
    np.testing.assert_allclose((e2 - e1)[:2] / (2 * h), [0.0, 0.0], atol=1e-9)


def test_planet_kernel_is_complex_step_safe():
    P = build(_ball(0.1, (2.0, 3.0, 4.0)), Environment(planet="wgs84", wind_ned_ft_s=(5.0, 2.0, 0.0),
                                                       wind_shear_ned_1_s=(1e-4, 0.0, 0.0)))
    x = make_geodetic_state(P, 0.5, 2.0, 20000.0, (300.0, -200.0, 50.0), 0.2, -0.1, 2.5,
                            (0.1, 0.2, -0.3))
    u = np.zeros(0)
    for k in range(13):
        step = 1e-30
        xc = x.astype(complex)
        xc[k] += 1j * step
        xd_c, y_c = evaluate(0.0, xc, u, P)
        hs = 1e-6 * max(1.0, abs(x[k]))
        xp, xm = x.copy(), x.copy()
        xp[k] += hs
        xm[k] -= hs
        fp, fm = evaluate(0.0, xp, u, P)[0], evaluate(0.0, xm, u, P)[0]
        fd = (fp - fm) / (2 * hs)
        scale = np.maximum(np.abs(fd), 1e-6 * np.max(np.abs(fd)) + 1e-12)
        assert np.max(np.abs(xd_c.imag / step - fd) / scale) < 2e-4, k
        assert np.all(np.isfinite(y_c.imag))


def _fly(planet: str, lat: float, lon: float, v_ned, T: float, cd: float = 0.0, alt=30000.0):
    P = build(_ball(cd, (1.0, 2.0, 3.0)), Environment(planet=planet))
    x0 = make_geodetic_state(P, lat * D, lon * D, alt, v_ned, 0.0, 0.0, 0.0, (0.3, -0.2, 0.5))
    log = simulate(P, x0, None, T, 0.001)
    assert log.completed, log.status
    return P, log


@pytest.mark.parametrize("planet", ["wgs84", "round_rotating", "round_nonrotating"])
def test_energy_in_the_rotating_frame_and_angular_momentum_are_conserved(planet):
    p = PLANETS[planet]
    P, log = _fly(planet, 20.0, 10.0, (500.0, -300.0, -800.0), 30.0)
    J = _jacobi(log.X, p)
    assert np.max(np.abs(J - J[0])) / abs(J[0]) < 1e-13  # about 2e-6 ft^2/s^2 of 2e8
    # torque-free tumble of an asymmetric body: inertial angular momentum and rotational energy
    t = log.t
    ang = p.rotation_rate_rad_s * t
    Jb = np.diag([1.0, 2.0, 3.0])
    H = []
    for k in range(0, len(t), 500):
        c_be = dcm_from_quaternion(log.X[k, 6:10])
        c, s = math.cos(ang[k]), math.sin(ang[k])
        c_ie = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        H.append(c_ie @ c_be.T @ (Jb @ log.X[k, 10:13]))
    H = np.array(H)
    assert np.max(np.linalg.norm(H - H[0], axis=1)) / np.linalg.norm(H[0]) < 1e-11
    w = log.X[:, 10:13]
    E = 0.5 * np.einsum("ki,ij,kj->k", w, Jb, w)
    assert np.max(np.abs(E - E[0])) / E[0] < 1e-11


def test_crossing_the_north_pole_is_smooth():
    # coast north over the pole: geodetic latitude peaks near 90 deg, the longitude turns by
    # about 180 deg within a few milliseconds, and nothing that is integrated (ECEF position,
    # Earth-relative velocity) jumps
    P, log = _fly("wgs84", 89.98, 30.0, (1500.0, 0.0, 0.0), 12.0, alt=40000.0)
    lat, lon = log["lat"] / D, log["lon"] / D
    assert lat.max() > 89.999
    turn = np.degrees(np.unwrap(np.radians(lon)))
    assert abs(abs(turn[-1] - turn[0]) - 180.0) < 2.0  # Coriolis moves the track off the pole
    dr = np.linalg.norm(np.diff(log.X[:, :3], axis=0), axis=1)
    v = np.linalg.norm(_ecef_velocity(log.X), axis=1)
    np.testing.assert_allclose(dr, 0.001 * 0.5 * (v[1:] + v[:-1]), rtol=1e-6)
    assert np.max(np.abs(np.diff(_ecef_velocity(log.X), axis=0))) < 0.05  # ft/s per ms
    assert np.all(np.isfinite(log.Y))
    J = _jacobi(log.X, WGS84)
    assert np.max(np.abs(J - J[0])) / abs(J[0]) < 1e-13


def test_crossing_the_date_line_is_smooth():
    P, log = _fly("wgs84", 0.0, 179.99, (0.0, 1500.0, 0.0), 10.0)
    lon = log["lon"] / D
    assert lon[0] > 179.98 and -179.99 < lon[-1] < -179.9
    assert np.count_nonzero(np.abs(np.diff(lon)) > 1.0) == 1  # one wrap, +180 to -180
    vn = np.column_stack([log["v_north"], log["v_east"], log["v_down"]])
    assert np.max(np.abs(np.diff(vn, axis=0))) < 0.05  # NED velocity continuous (ft/s per ms)
    np.testing.assert_allclose(log["chi"], math.pi / 2, atol=1e-3)  # the track stays east
    J = _jacobi(log.X, WGS84)
    assert np.max(np.abs(J - J[0])) / abs(J[0]) < 1e-13


def test_wind_shear_enters_the_air_data():
    env = Environment(planet="wgs84", wind_ned_ft_s=(0.0, -20.0, 0.0),
                      wind_shear_ned_1_s=(0.0, 90.0 / 30000.0, 0.0))
    P = build(_ball(0.1), env)
    for h, w in ((0.0, -20.0), (15000.0, 25.0), (30000.0, 70.0)):
        x = make_geodetic_state(P, 0.0, 0.0, h, (0.0, 0.0, 100.0))
        _, y = evaluate(0.0, x, np.zeros(0), P)
        assert y[dyn.Y_V] == pytest.approx(math.hypot(100.0, w), rel=1e-13)
        # drag along the air-relative velocity: body y is east at yaw 0, roll 0
        assert y[dyn.Y_FY] / y[dyn.Y_FZ] == pytest.approx(-w / 100.0, rel=1e-12)
