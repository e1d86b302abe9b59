"""Physics of the rigid-body equations and the integrator: closed forms and invariants."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import Q, body_dict
from flightsim.core import dynamics as dyn
from flightsim.core.model import aircraft_from_dict, load_aircraft
from flightsim.core.params import Environment, build, evaluate
from flightsim.core.simulate import simulate
from flightsim.core.state import dcm_from_quaternion, euler_from_quaternion, make_state, quaternion_from_euler
from scipy.integrate import solve_ivp


def _angular_momentum_and_energy(params, X):
    J = params.aircraft.inertia
    H = []
    E = []
    for x in X:
        w = x[dyn.X_RATE:dyn.X_RATE + 3]
        c_bn = dcm_from_quaternion(x[dyn.X_QUAT:dyn.X_QUAT + 4])
        H.append(c_bn.T @ (J @ w))
        E.append(0.5 * w @ J @ w)
    return np.array(H), np.array(E)


def test_torque_free_tumble_conserves_momentum_and_energy():
    # intermediate-axis spin with a small perturbation: the body flips repeatedly
    ac = aircraft_from_dict(body_dict(), path="tumble")
    P = build(ac)
    x0 = make_state(P, V=100.0, altitude=10000.0, p=0.01, q=2.0, r=0.01)
    log = simulate(P, x0, None, 100.0, 1e-3)
    assert log.completed
    q_rate = log["q"]
    assert np.any(q_rate < -1.5), "an intermediate-axis spin must flip within 100 s"
    H, E = _angular_momentum_and_energy(P, log.X)
    h0 = np.linalg.norm(H[0])
    assert np.max(np.linalg.norm(H - H[0], axis=1)) / h0 < 1e-9
    assert np.max(np.abs(E - E[0])) / E[0] < 1e-9
    qn = np.linalg.norm(log.X[:, dyn.X_QUAT:dyn.X_QUAT + 4], axis=1)
    assert np.max(np.abs(qn - 1.0)) < 1e-12


def test_gravity_only_drop_matches_closed_form():
    ac = aircraft_from_dict(body_dict(), path="drop")
    env = Environment(g_ft_s2=32.174)
    P = build(ac, env)
    V0 = 50.0
    x0 = make_state(P, V=V0, altitude=20000.0, theta=0.3, alpha=0.0)
    T = 10.0
    log = simulate(P, x0, None, T, 0.01)
    t = log.t
    # body does not rotate; velocity in NED grows by g t downward
    c_bn = dcm_from_quaternion(x0[6:10])
    v0_n = c_bn.T @ x0[3:6]
    down = -20000.0 + v0_n[2] * t + 0.5 * 32.174 * t**2
    north = v0_n[0] * t
    np.testing.assert_allclose(log["down"], down, rtol=1e-12, atol=1e-8)
    np.testing.assert_allclose(log["north"], north, rtol=1e-12, atol=1e-8)
    np.testing.assert_allclose(log["theta"], 0.3, atol=1e-13)


def test_body_axis_force_and_moment_give_expected_accelerations():
    aero = {
        "axes": "body",
        "CX": {"const": Q(0.02)},
        "CY": {"const": Q(-0.01)},
        "CZ": {"const": Q(-0.3)},
        "Cl": {"const": Q(0.001)},
        "Cm": {"const": Q(-0.002)},
        "Cn": {"const": Q(0.0015)},
    }
    ac = aircraft_from_dict(body_dict(aero=aero), path="forces")
    P = build(ac)
    x = make_state(P, V=400.0, altitude=5000.0, alpha=0.0, theta=0.0)
    xd, y = evaluate(0.0, x, np.zeros(P.nu), P)
    qs = y[dyn.Y_QBAR] * ac.S
    F = qs * np.array([0.02, -0.01, -0.3])
    M = qs * np.array([0.001 * ac.b, -0.002 * ac.cbar, 0.0015 * ac.b])
    g = P.env.g_ft_s2
    np.testing.assert_allclose(xd[3:6], F / ac.mass + [0, 0, g], rtol=1e-13)
    np.testing.assert_allclose(xd[10:13], np.linalg.solve(ac.inertia, M), rtol=1e-13)
    np.testing.assert_allclose(y[dyn.Y_NZ], 0.3 * qs / ac.mass / 32.17404855643044, rtol=1e-13)


def test_stability_axis_coefficients_rotate_with_alpha():
    aero = {"axes": "stability", "CL": {"const": Q(0.5)}, "CD": {"const": Q(0.05)},
            "Cl": {"const": Q(0.01)}, "Cn": {"const": Q(0.02)}}
    ac = aircraft_from_dict(body_dict(aero=aero), path="stab")
    P = build(ac)
    a = 0.2
    x = make_state(P, V=300.0, altitude=0.0, alpha=a, theta=a)
    _, y = evaluate(0.0, x, np.zeros(P.nu), P)
    qs = y[dyn.Y_QBAR] * ac.S
    np.testing.assert_allclose(y[dyn.Y_FX], qs * (-0.05 * np.cos(a) + 0.5 * np.sin(a)), rtol=1e-13)
    np.testing.assert_allclose(y[dyn.Y_FZ], qs * (-0.05 * np.sin(a) - 0.5 * np.cos(a)), rtol=1e-13)
    np.testing.assert_allclose(y[dyn.Y_L], qs * ac.b * (0.01 * np.cos(a) - 0.02 * np.sin(a)), rtol=1e-13)
    np.testing.assert_allclose(y[dyn.Y_N], qs * ac.b * (0.01 * np.sin(a) + 0.02 * np.cos(a)), rtol=1e-13)


def test_alphadot_is_solved_exactly():
    # with strong CL_alphadot and CY_betadot the reported alpha-dot must equal the
    # kinematic one computed from the state derivative itself
    aero = {"axes": "stability",
            "CL": {"alpha": Q(5.0, "1/rad"), "alphadot_hat": Q(3.0), "q_hat": Q(4.0)},
            "CD": {"const": Q(0.03), "alphadot_hat": Q(0.4)},
            "CY": {"beta": Q(-1.0, "1/rad"), "betadot_hat": Q(-0.8)},
            "Cm": {"alpha": Q(-1.0, "1/rad"), "alphadot_hat": Q(-4.0)},
            "Cn": {"betadot_hat": Q(0.2)}}
    ac = aircraft_from_dict(body_dict(aero=aero), path="adot")
    P = build(ac, Environment(wind_ned_ft_s=(10.0, -5.0, 2.0)))
    x = make_state(P, V=250.0, altitude=3000.0, alpha=0.1, beta=0.05, theta=0.05, phi=0.2,
                   p=0.1, q=0.05, r=-0.03)
    xd, y = evaluate(0.0, x, np.zeros(P.nu), P)
    # air-relative velocity and its rate (steady wind: d/dt(C_bn w) = -omega x C_bn w)
    c_bn = dcm_from_quaternion(x[6:10])
    wb = c_bn @ np.array(P.env.wind_ned_ft_s)
    va = x[3:6] - wb
    omega = x[10:13]
    va_dot = xd[3:6] + np.cross(omega, wb)
    u, v, w = va
    ud, vd, wd = va_dot
    adot = (u * wd - w * ud) / (u * u + w * w)
    V = np.linalg.norm(va)
    vdot_V = va @ va_dot / V
    bdot = (V * vd - v * vdot_V) / (V * np.sqrt(u * u + w * w))
    np.testing.assert_allclose(y[dyn.Y_ADOT], adot, rtol=1e-12)
    np.testing.assert_allclose(y[dyn.Y_BDOT], bdot, rtol=1e-12)
    assert abs(adot) > 1e-3 and abs(bdot) > 1e-4


def test_quaternion_euler_round_trip_and_unit_norm():
    rng = np.random.default_rng(1)
    for _ in range(50):
        phi, psi = rng.uniform(-3.1, 3.1, 2)
        theta = rng.uniform(-1.5, 1.5)
        qv = quaternion_from_euler(phi, theta, psi)
        assert abs(np.linalg.norm(qv) - 1) < 1e-15
        np.testing.assert_allclose(euler_from_quaternion(qv), (phi, theta, psi), atol=1e-12)
        c = dcm_from_quaternion(qv)
        np.testing.assert_allclose(c @ c.T, np.eye(3), atol=1e-14)


def test_complex_step_matches_central_difference():
    ac = load_aircraft("f86")
    P = build(ac)
    x = make_state(P, V=275.0, altitude=100.0, alpha=0.16, beta=0.02, theta=0.11, p=0.02, q=0.01,
                   controls={"throttle": 0.1, "elevator": 0.01})
    u = P.input_vector({"throttle": 0.1, "elevator": 0.01})
    h = 1e-30
    for j in (3, 4, 5, 7, 10, 11):
        xc = x.astype(complex)
        xc[j] += 1j * h
        dcs = evaluate(0.0, xc, u, P)[0].imag / h
        e = 1e-6 * max(1.0, abs(x[j]))
        dfd = (evaluate(0.0, x + e * np.eye(P.nx)[j], u, P)[0]
               - evaluate(0.0, x - e * np.eye(P.nx)[j], u, P)[0]) / (2 * e)
        np.testing.assert_allclose(dcs, dfd, rtol=1e-5, atol=1e-7 * np.max(np.abs(dcs)))


def test_rk4_is_fourth_order_against_dop853():
    ac = load_aircraft("f86")
    P = build(ac)
    u = P.input_vector({"throttle": 0.07, "elevator": np.radians(-1.0), "aileron": np.radians(1.0)})
    x0 = make_state(P, V=275.0, altitude=0.0, alpha=0.17, theta=0.1, controls=u)
    T = 4.0

    def f(t, x):
        return evaluate(t, x, u, P)[0]

    ref = solve_ivp(f, (0, T), x0, method="DOP853", rtol=1e-13, atol=1e-12).y[:, -1]
    scale = np.maximum(np.abs(ref), 1.0)
    errs = []
    for dt in (0.04, 0.02, 0.01):
        xe = simulate(P, x0, u, T, dt).X[-1]
        # the integrator renormalises the quaternion; compare the physical states
        errs.append(np.max(np.abs(np.delete(xe - ref, range(6, 10)) / np.delete(scale, range(6, 10)))))
    r1 = errs[0] / errs[1]
    r2 = errs[1] / errs[2]
    assert 13.0 < r1 < 19.0 and 13.0 < r2 < 19.0, (errs, r1, r2)


def test_actuator_rate_limit_and_position_limit():
    ac = load_aircraft("f86")
    P = build(ac)
    x0 = make_state(P, V=275.0, altitude=0.0, alpha=0.166, theta=0.114, controls={"throttle": 0.07})
    cmd = P.input_vector({"throttle": 0.07, "elevator": np.radians(40.0)})  # beyond +15 deg
    log = simulate(P, x0, cmd, 1.0, 1 / 400)
    de = np.degrees(log["elevator"])
    rate = np.diff(de) / np.diff(log.t)
    assert np.max(rate) <= 40.0 + 1e-9  # the file's 40 deg/s limit
    assert np.max(de) <= 15.0 + 1e-12
    assert de[-1] == pytest.approx(15.0, abs=1e-6)


def test_divergence_stops_with_reason_and_keeps_log():
    aero = {"axes": "stability", "CL": {"alpha": Q(4.0, "1/rad")}, "Cm": {"alpha": Q(+2.0, "1/rad")}}
    d = body_dict(aero=aero)
    d["envelope"] = {"alpha_max": Q(30.0, "deg"), "alpha_min": Q(-30.0, "deg")}
    ac = aircraft_from_dict(d, path="unstable")
    P = build(ac)
    x0 = make_state(P, V=300.0, altitude=5000.0, alpha=0.01)
    log = simulate(P, x0, None, 60.0, 0.01)
    assert not log.completed
    assert "angle of attack" in log.status
    assert 1 < len(log) < 6001
    assert abs(np.degrees(log["alpha"][-1])) > 30.0


def test_tables_interpolate_and_clamp():
    aero = {"axes": "stability",
            "CL": {"tables": [{"inputs": ["alpha"], "input_units": ["deg"],
                               "breakpoints": [[0.0, 10.0, 20.0]], "values": [0.0, 1.0, 1.2],
                               "source": "test"}]},
            "Cm": {"tables": [{"inputs": ["alpha", "mach"], "input_units": ["deg", "1"],
                               "breakpoints": [[0.0, 10.0], [0.2, 0.4]],
                               "values": [[-1.0, -2.0], [-3.0, -5.0]],
                               "multiplier": "q_hat", "source": "test"}]}}
    ac = aircraft_from_dict(body_dict(aero=aero), path="tables")
    P = build(ac)
    for a_deg, cl in ((5.0, 0.5), (15.0, 1.1), (25.0, 1.2), (-3.0, 0.0)):
        x = make_state(P, V=300.0, altitude=0.0, alpha=np.radians(a_deg), q=0.1)
        _, y = evaluate(0.0, x, np.zeros(P.nu), P)
        assert y[dyn.Y_C + 2] == pytest.approx(cl, rel=1e-12, abs=1e-15)
    x = make_state(P, V=300.0, altitude=0.0, alpha=np.radians(5.0), q=0.1)
    _, y = evaluate(0.0, x, np.zeros(P.nu), P)
    m = y[dyn.Y_MACH]
    fm = (m - 0.2) / 0.2
    cm_q = 0.5 * ((-1.0 + fm * (-2.0 + 1.0)) + (-3.0 + fm * (-5.0 + 3.0)))
    assert y[dyn.Y_C + 4] == pytest.approx(cm_q * y[dyn.Y_QHAT], rel=1e-12)


def test_drag_and_roll_damping_against_their_closed_forms():
    """A body with drag and roll damping only, in (nearly) zero gravity, flying along its x axis at sea
    level: the speed and the roll rate against the two-equation point model solved here, whose
    density is the ISA sea-level value (1.225 kg/m^3 = 0.0023768924 slug/ft^3), not the model's.

    V' = -rho S C_D V^2 / (2 m) (so V = V0 / (1 + k V0 t)), and
    p' = rho V^2 S b (C_l0 + C_lp p b / (2 V)) / (2 Ixx), whose steady state at constant V is
    p_ss = -2 V C_l0 / (b C_lp). A sign error on the whole force or moment sum (or on the dynamic
    pressure) makes the body speed up or its roll diverge: this catches it without JSBSim.
    """
    cd, cl0, clp = 0.05, 0.002, -0.4
    aero = {"axes": "stability", "CD": {"const": Q(cd)}, "Cl": {"const": Q(cl0), "p_hat": Q(clp)}}
    d = body_dict(aero=aero)
    d["mass"]["Ixz"] = Q(0.0, "slug*ft^2")
    # g = 1e-9 ft/s^2: an environment needs a positive g; over 5 s it moves the body 1e-8 ft
    P = build(aircraft_from_dict(d, path="drag-roll"), Environment(g_ft_s2=1e-9))
    ac = P.aircraft
    rho, V0, T = 0.0023768924, 300.0, 5.0
    x0 = make_state(P, V=V0, altitude=0.0, alpha=0.0, theta=0.0)
    log = simulate(P, x0, None, T, 1e-3)
    assert log.completed

    def point(t, s):
        v, p = s
        return [-rho * ac.S * cd * v * v / (2 * ac.mass),
                rho * v * v * ac.S * ac.b * (cl0 + clp * p * ac.b / (2 * v)) / (2 * ac.inertia[0, 0])]

    ref = solve_ivp(point, (0.0, T), [V0, 0.0], t_eval=log.t, rtol=1e-12, atol=1e-12, method="DOP853")
    k = rho * ac.S * cd / (2 * ac.mass)
    np.testing.assert_allclose(ref.y[0], V0 / (1 + k * V0 * log.t), rtol=1e-10)  # the closed form
    np.testing.assert_allclose(log["V"], ref.y[0], rtol=1e-6)
    np.testing.assert_allclose(log["p"], ref.y[1], rtol=1e-6, atol=1e-9)
    # the roll rate settles near the steady state of the speed it has slowed to
    p_ss = -2 * log["V"][-1] * cl0 / (ac.b * clp)
    assert log["p"][-1] == pytest.approx(p_ss, rel=0.02)
    assert log["V"][-1] < V0 and log["p"][-1] > 0
