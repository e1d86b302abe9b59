"""Linearization: the seed documents' linear models, exactness, and named-signal bookkeeping."""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import control as ct
import numpy as np
import pytest
from flightsim.analysis.columns import evaluate_columns
from flightsim.analysis.coordinate_map import CoordinateMap, LinearizationError, resolve_states
from flightsim.analysis.linearize import linearize
from flightsim.analysis.trim import TrimError, trim
from flightsim.autopilots.plant import plant_from_dict
from flightsim.cli.main import main as cli_main
from flightsim.core.model import load_aircraft
from flightsim.core.params import Environment, build
from flightsim.core.simulate import simulate
from flightsim.core.state import make_state
from flightsim.core.units import DEG, G0_FT_S2
from scipy.linalg import expm

DATA = Path(__file__).parent / "data"
PLANTS_DIR = Path(__file__).parents[1] / "autopilots" / "data" / "plants"


@pytest.fixture(scope="module")
def f86():
    return build(load_aircraft("f86"))


@pytest.fixture(scope="module")
def f86_trim(f86):
    return trim(f86, speed_ft_s=275.0, altitude_ft=0.0, gamma_deg=-3.0)


@pytest.fixture(scope="module")
def x15_trim():
    p = build(load_aircraft("x15"))
    return trim(p, speed_ft_s=6000.0, altitude_ft=p.aircraft.reference["altitude"].value)


# ----------------------------------------------------------------------------- helpers
def _siso(lm, out, inp):
    i, j = lm.outputs.index(out), lm.inputs.index(inp)
    return ct.ss(lm.A, lm.B[:, [j]], lm.C[[i]], lm.D[[i]][:, [j]])


def _gain(sys) -> float:
    """First non-zero Markov parameter: the gain of Darcy's monic-factor form."""
    A, B, C, D = (np.asarray(m) for m in (sys.A, sys.B, sys.C, sys.D))
    if abs(D[0, 0]) > 0:
        return float(D[0, 0])
    v = B
    for _ in range(A.shape[0]):
        g = float((C @ v)[0, 0])
        if abs(g) > 1e-12:
            return g
        v = A @ v
    return 0.0


def _match(got, want, rel, what):
    """Each wanted root has a got root within rel (relative, as complex numbers)."""
    got = list(np.atleast_1d(got))
    assert len(got) == len(want), f"{what}: {len(got)} roots {got}, expected {len(want)} {want}"
    for w in sorted(want, key=abs, reverse=True):
        k = int(np.argmin([abs(g - w) for g in got]))
        err = abs(got[k] - w) / abs(w)
        assert err <= rel, f"{what}: root {got[k]:.6g} vs {w:.6g}, {100 * err:.2f} % > {100 * rel} %"
        got.pop(k)


def _factor_roots(factors) -> list[complex]:
    out: list[complex] = []
    for f in factors:
        out.extend(np.roots(f))
    return out


def _document_model(kz_alpha: float):
    """Darcy & Forbes eqs I-9..I-12 with Appendix II-D's coefficients (ERRATA-corrected, as in
    autopilots/data/plants/f86_darcy.toml), K_z_alpha given: E zdot = A z + B u in
    (v_p, alpha, theta_w, q)."""
    d = tomllib.loads((PLANTS_DIR / "f86_darcy.toml").read_text())
    b, f = d["b"], np.array(d["f"])
    n = 4
    E = np.zeros((n, n))
    A = np.zeros((n, n))
    for i in range(n):
        for k in range(n):
            c = b[i][k]
            if i == 1 and k == 1:
                c = [1.0, -kz_alpha]  # b22 = D - K_z_alpha
            if len(c) == 2:
                E[i, k] = c[0]
                A[i, k] = -c[1]
            else:
                A[i, k] = -c[0]
    return np.linalg.solve(E, A), np.linalg.solve(E, f)


def _document_tf(kz_alpha, out, inp):
    A, B = _document_model(kz_alpha)
    C = np.zeros((1, 4))
    C[0, {"v_p": 0, "theta_w": 2}[out]] = 1.0
    return ct.ss(A, B[:, [{"dT": 0, "de": 1}[inp]]], C, 0.0)


# ----------------------------------------------------------------------------- F-86
def test_f86_modes_match_darcy_forbes(f86_trim):
    lm = linearize(f86_trim, "darcy", inputs=["throttle", "elevator"], outputs=["v_p", "theta_w"])
    modes = {m.name: m for m in lm.modes()}
    sp, ph = modes["short period"], modes["phugoid"]
    # ch. V: T_s = 2 pi / omega_ns = 3.38 s, zeta_s = .382 (printed to 3 figures; the document's
    # K_z_alpha = -.709 is itself 3 % off its data, ERRATA, which moves zeta by about 1 %)
    assert sp.natural_period_s == pytest.approx(3.38, abs=0.01)
    assert sp.zeta == pytest.approx(0.382, abs=0.01)
    # T_p = 40 s (2 figures); zeta_p: ERRATA, about 0.05 from the data (.0842 printed is wrong)
    assert ph.natural_period_s == pytest.approx(40.0, abs=0.5)
    assert ph.zeta == pytest.approx(0.05, abs=0.002)
    # identified by content: the short period moves alpha and q, the phugoid airspeed and path
    assert sp.content["alpha"] + sp.content["q"] > 0.9
    assert ph.content["v_p"] + ph.content["theta_w"] > 0.9


PAIRS = {("v_p", "dT"): ("a11", "throttle"), ("v_p", "de"): ("a12", "elevator"),
         ("theta_w", "dT"): ("a21", "throttle"), ("theta_w", "de"): ("a22", "elevator")}


def test_f86_transfer_functions_match_a_bar(f86_trim):
    """Darcy & Forbes ch. V a-bar_ij: gains, zeros and poles within 2 %, with the document's
    approximations (eq I-4: its X force has no pitch-rate or elevator term)."""
    printed = tomllib.loads((PLANTS_DIR / "f86_darcy.toml").read_text())["printed"]
    lm = linearize(f86_trim, "darcy", inputs=["throttle", "elevator"], outputs=["v_p", "theta_w"],
                   thesis_approximations=True)
    assert lm.approximations == ["darcy"]
    poles = _factor_roots(printed["den_common"])
    _match(np.linalg.eigvals(lm.A), poles, 0.02, "poles")
    # ERRATA: K_z_alpha = -.709 does not follow from the data; about -0.73 does. The printed
    # zeros that hinge on it (a12's -1.1, a22's .00717) are compared with the document's own
    # equations at -0.73; all others with the print.
    corrected = {}
    for (out, inp), (key, ctrl) in PAIRS.items():
        sys = _siso(lm, out, ctrl)
        gain, zeros = _gain(sys), ct.zeros(sys)
        assert gain == pytest.approx(printed[key]["gain"], rel=0.02), key
        doc = _document_tf(-0.73, out, inp)
        corrected[key] = ct.zeros(doc)
        _match(zeros, list(corrected[key]), 0.02, f"{key} zeros vs the corrected document")
        want = _factor_roots(printed[key]["num"])
        if key == "a12":
            _match([z for z in zeros if abs(z) > 10], [150.0], 0.02, "a12 zero at 150")
            _match([z for z in zeros if abs(z) < 10], [-1.1], 0.045, "a12 zero at -1.1 (K_z_alpha)")
        elif key == "a22":
            _match(zeros, want, 0.15, "a22 zeros vs the print")
        else:
            _match(zeros, want, 0.02, f"{key} zeros vs the print")
    # the shift of those two zeros is the K_z_alpha correction, not this model: the document's
    # equations at the printed -.709 reproduce the print
    _match(ct.zeros(_document_tf(-0.709, "v_p", "de")), [150.0, -1.1], 0.01, "document a12")
    _match(ct.zeros(_document_tf(-0.709, "theta_w", "de")), [8.5, -7.65, 0.00717], 0.012,
           "document a22")


def test_f86_exact_model_and_what_the_document_leaves_out(f86_trim, f86):
    exact = linearize(f86_trim, "darcy", inputs=["throttle", "elevator"], outputs=["v_p", "theta_w"])
    printed = tomllib.loads((PLANTS_DIR / "f86_darcy.toml").read_text())["printed"]
    _match(np.linalg.eigvals(exact.A), _factor_roots(printed["den_common"]), 0.02, "exact poles")
    for key, out, ctrl in (("a11", "v_p", "throttle"), ("a21", "theta_w", "throttle")):
        sys = _siso(exact, out, ctrl)
        assert _gain(sys) == pytest.approx(printed[key]["gain"], rel=0.02)
        _match(ct.zeros(sys), _factor_roots(printed[key]["num"]), 0.02, key)
    # v_p/de differs: the drag polar gives C_D_de = 2 k CL C_L_de, which eq I-4 leaves out
    ac = f86.aircraft
    k = ac.polar[1]
    cl = f86_trim.output("CL")
    qs_m = f86_trim.output("qbar") * ac.S / ac.mass
    j = exact.inputs.index("elevator")
    i = exact.states.index("v_p")
    assert exact.B[i, j] == pytest.approx(-qs_m * 2 * k * cl * ac.terms["CL"]["elevator"], rel=1e-12)
    assert _gain(_siso(exact, "v_p", "elevator")) == pytest.approx(exact.B[i, j], rel=1e-12)
    # and C_D_q = 2 k CL C_L_q (0.495, the document lists .51) in the pitch-rate column
    iq = exact.states.index("q")
    cbar_2v = ac.cbar / (2 * 275.0)
    assert exact.A[i, iq] == pytest.approx(-qs_m * 2 * k * cl * ac.terms["CL"]["q_hat"] * cbar_2v,
                                           rel=1e-12)
    # the approximations touch only those entries and the gravity term
    approx = linearize(f86_trim, "darcy", inputs=["throttle", "elevator"],
                       outputs=["v_p", "theta_w"], thesis_approximations=True)
    diff = np.abs(approx.A - exact.A) > 1e-12
    assert {(int(a), int(b)) for a, b in zip(*np.nonzero(diff), strict=True)} == {
        (i, iq), (i, exact.states.index("theta_w"))}
    assert exact.A[i, exact.states.index("theta_w")] == pytest.approx(-G0_FT_S2 * math.cos(3 * DEG))


def test_servos_and_transducers_from_the_same_call(f86_trim):
    """Darcy's a_ij = t_ii a-bar_ij s_jj: with the actuator, engine and sensor states, throttle
    to airspeed reading is the bare v_p/dT times 1/(2s + 1) and 1/(.2s + 1) (App. III)."""
    bare = linearize(f86_trim, "darcy", inputs=["throttle", "elevator"], outputs=["v_p", "theta_w"])
    full = linearize(f86_trim, "darcy", inputs=["throttle", "elevator"],
                     outputs=["airspeed", "glide_path"], with_actuators=True)
    assert set(full.states) >= {"act_elevator", "eng_J47", "sens_airspeed"}
    for s in (0.05j, 0.3j, 1.7j, 6.0j):
        a11 = _siso(bare, "v_p", "throttle")(s)
        a12 = _siso(bare, "v_p", "elevator")(s)
        a22 = _siso(bare, "theta_w", "elevator")(s)
        t_v = 1 / (0.2 * s + 1)
        assert _siso(full, "airspeed", "throttle")(s) == pytest.approx(t_v * a11 / (2 * s + 1),
                                                                       rel=1e-9)
        assert _siso(full, "airspeed", "elevator")(s) == pytest.approx(t_v * a12 / (0.04 * s + 1),
                                                                       rel=1e-9)
        assert _siso(full, "glide_path", "elevator")(s) == pytest.approx(a22 / (0.04 * s + 1),
                                                                         rel=1e-9)
    names = {m.name for m in full.modes()}
    assert {"eng_J47 lag", "sens_airspeed lag", "act_elevator lag"} <= names


# -----------------------------------------------------------------------------
PARASHAR_A = np.array([[-0.0170765, 0.005367, 0.3490658, -1.0],  # A[0,0]: ERRATA's recomputation
                       [0.0, 0.0, 1.0, 0.0],
                       [2.6719776, 0.0, 0.0, 0.0],
                       [4.1260132, 0.0, 0.0, 0.0]])
PARASHAR_B = np.array([[0.0, 0.0], [0.0, 0.0],
                       [-13.359888, -26.719776],
                       [1.0647776, -1.4374497]])  # B[3,0]: ERRATA, +1.0648 (Cn_deltaA = +0.08)


def test_x15_thesis_approximations_reproduce_parashar(x15_trim):
    lm = linearize(x15_trim, "parashar", inputs=["aileron", "rudder"], thesis_approximations=True)
    assert lm.states == ["beta", "phi", "p", "r"] and lm.axes == "stability"
    np.testing.assert_allclose(lm.A, PARASHAR_A, rtol=0, atol=1e-4)
    np.testing.assert_allclose(lm.B, PARASHAR_B, rtol=0, atol=1e-4)
    # to the print's own precision in the aerodynamic entries
    np.testing.assert_allclose(lm.A[2:, 0], PARASHAR_A[2:, 0], rtol=1e-6)
    np.testing.assert_allclose(lm.B[2:], PARASHAR_B[2:], rtol=1e-6)


def test_x15_the_4e8_from_table_4_1_is_the_rounded_inputs_of_x15_toml(x15_trim):
    """Issue 17: the linearization agrees with Table 4.1 rebuilt by hand to 4.3e-8, not 1e-15.

    Table 4.1 by hand (eqs 2.47-2.48: qbar S .../(m U1), qbar S b .../Ixx, .../Izz) against the
    linearization, entry by entry; each relative difference is predicted, in closed form, by
    three numbers aircraft/x15.toml stores rounded (no unit-conversion constant is involved:
    g = 32.2, U1 = 6000, qbar = 200, S, b, m enter both exactly):
    * the inertias, stored as body axes to 0.001 slug ft^2 (12294.444, 59925.556, 19983.624):
      rotated back by alpha1 they give Ixx_s = 5020.99976 and Izz_s = 67199.00024 (their sum is
      exact), so the roll row is high by 4.73e-8 and the yaw row low by 3.5e-9;
    * the reference altitude, 123,248.204 ft to 0.001 ft: US76 density, hence qbar, is 4.7e-9
      low, in every aerodynamic entry;
    * CL const = -0.11423803 (8 decimals): the trim alpha1 is 1.35e-8 low (19.99999973 deg),
      in A[0,2] = alpha1.
    """
    from flightsim.core.atmosphere import us76

    lm = linearize(x15_trim, "parashar", inputs=["aileron", "rudder"], thesis_approximations=True)
    q, S, b, m, U, g = 200.0, 200.0, 22.36, 390.4, 6000.0, 32.2
    ac = x15_trim.params.aircraft
    a1 = 20 * DEG
    c, s = math.cos(a1), math.sin(a1)
    J = np.asarray(ac.inertia, float)
    R = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    Js = R @ J @ R.T
    ixx_s, izz_s = Js[0, 0], Js[2, 2]
    assert ixx_s == pytest.approx(5020.99976, abs=1e-5) and izz_s == pytest.approx(67199.00024, abs=1e-5)
    assert ixx_s + izz_s == pytest.approx(5021.0 + 67199.0, rel=1e-15)
    qbar_rel = 0.5 * us76(x15_trim.flight["altitude"])[2] * U**2 / q - 1
    assert qbar_rel == pytest.approx(-4.7e-9, abs=0.2e-9)
    hand_A = {(0, 0): q * S * -1.0 / (m * U), (0, 1): g / U, (0, 2): a1,
              (2, 0): q * S * b * 0.015 / 5021.0, (3, 0): q * S * b * 0.31 / 67199.0}
    predicted = {(0, 0): qbar_rel, (0, 1): 0.0, (0, 2): x15_trim.flight["alpha"] / a1 - 1,
                 (2, 0): (1 + qbar_rel) * 5021.0 / ixx_s - 1,
                 (3, 0): (1 + qbar_rel) * 67199.0 / izz_s - 1}
    for ij, h in hand_A.items():
        assert lm.A[ij] / h - 1 == pytest.approx(predicted[ij], abs=2e-12), ij
    assert predicted[(2, 0)] == pytest.approx(4.26e-8, abs=0.01e-8)        # the 4.3e-8
    assert predicted[(0, 2)] == pytest.approx(-1.35e-8, abs=0.01e-8)
    for j, (cl, cn) in enumerate(((-0.075, 0.08), (-0.15, -0.108))):
        assert lm.B[2, j] / (q * S * b * cl / 5021.0) - 1 == pytest.approx(predicted[(2, 0)], abs=2e-12)
        assert lm.B[3, j] / (q * S * b * cn / 67199.0) - 1 == pytest.approx(predicted[(3, 0)], abs=2e-12)


def test_x15_exact_differs_only_where_the_approximations_act(x15_trim):
    approx = linearize(x15_trim, "parashar", inputs=["aileron", "rudder"], thesis_approximations=True)
    exact = linearize(x15_trim, "parashar", inputs=["aileron", "rudder"])
    alpha1 = 20 * DEG
    differ = np.abs(exact.A - approx.A) > 1e-6 * np.maximum(1.0, np.abs(approx.A))
    assert {(int(a), int(b)) for a, b in zip(*np.nonzero(differ), strict=True)} == {
        (0, 1), (0, 2), (1, 2)}
    # gravity: g cos(theta1) / U1 (theta1 = alpha1 in level flight, g0) instead of 32.2 / U1: -6.1 %
    th1 = x15_trim.flight["theta"]
    assert th1 == pytest.approx(alpha1, abs=1e-8)
    assert exact.A[0, 1] == pytest.approx(G0_FT_S2 * math.cos(th1) / 6000.0, rel=1e-12)
    assert exact.A[0, 1] / approx.A[0, 1] - 1 == pytest.approx(-0.061, abs=0.001)
    # the body-axis w p term the thesis keeps: 0 in exact stability axes, alpha1 = 0.349 printed
    assert abs(exact.A[0, 2]) < 1e-12
    assert approx.A[0, 2] == pytest.approx(x15_trim.flight["alpha"], rel=1e-14)
    assert approx.A[0, 2] == pytest.approx(alpha1, abs=1e-8)
    # phi_dot = p_s / cos(alpha1) exactly (body Euler angles, theta1 = alpha1): 1.0642, not 1
    assert exact.A[1, 2] == pytest.approx(1 / math.cos(th1), rel=1e-12)
    # everything else agrees: Ixz = 0 in stability axes by the file's construction (rotated by
    # 20 deg; the trim's alpha is 20 deg to 3e-7 deg, which leaves an Ixz_s of 0.3 slug ft^2)
    np.testing.assert_allclose(exact.B, approx.B, rtol=1e-7, atol=1e-12)


def test_stability_axes_are_a_rotation_of_body_axes(x15_trim):
    body = linearize(x15_trim, ["beta", "p", "r", "phi"], inputs=["aileron", "rudder"], axes="body")
    stab = linearize(x15_trim, ["beta", "p", "r", "phi"], inputs=["aileron", "rudder"],
                     axes="stability")
    a = x15_trim.flight["alpha"]
    T = np.eye(4)
    T[1:3, 1:3] = [[math.cos(a), math.sin(a)], [-math.sin(a), math.cos(a)]]
    np.testing.assert_allclose(stab.A, T @ body.A @ np.linalg.inv(T), atol=1e-10)
    np.testing.assert_allclose(stab.B, T @ body.B, atol=1e-10)


# ----------------------------------------------------------------------------- exactness
def _composition(tp, states, axes, inputs):
    """zdot(z, u) through the same coordinate map, for finite differences."""
    names, axes = resolve_states(tp.params, states, axes, False)
    canon = {"v_p": "V", "theta_w": "gamma"}
    cn = {canon.get(n, n) for n in names}
    cmap = CoordinateMap(tp.params, tp, names, axes, "body" if cn & {"u", "v", "w"} else "air",
                "gamma" if "gamma" in cn else "theta")
    u_idx = [tp.params.input_index(n) for n in inputs]

    def f(Z, Uc):
        U = np.tile(tp.u, (Z.shape[0], 1))
        U[:, u_idx] = Uc
        X = cmap.internal(Z, U)
        XD, Y = evaluate_columns(tp.params, X, U)
        _, rate = cmap.coordinates(X, XD, Y)
        return np.array([rate[canon.get(n, n)] for n in names]).T

    return f


@pytest.mark.parametrize("case", ["glide-full", "turn-full", "turn-uvw", "x15-parashar", "darcy",
                                  "wind-darcy", "wind-turn-uvw"])
def test_complex_step_agrees_with_swept_central_differences(case, f86, f86_trim, x15_trim):
    if case.startswith("wind"):
        windy = build(f86.aircraft, Environment(wind_ned_ft_s=(20.0, -10.0, 3.0)))
        if case == "wind-darcy":
            tp, states, axes = trim(windy, speed_ft_s=275.0, gamma_deg=-3.0), "darcy", "body"
        else:
            tp, states, axes = trim(windy, speed_ft_s=300.0, bank_deg=25.0), "full_uvw", "stability"
    elif case == "glide-full":
        tp, states, axes = f86_trim, "full", "body"
    elif case.startswith("turn"):
        tp = trim(f86, speed_ft_s=300.0, bank_deg=30.0, gamma_deg=2.0)
        states, axes = ("full" if case == "turn-full" else "full_uvw"), "stability"
    elif case == "darcy":
        tp, states, axes = f86_trim, "darcy", "body"
    else:
        tp, states, axes = x15_trim, "parashar", "stability"
    inputs = tp.params.input_names
    lm = linearize(tp, states, inputs=inputs, axes=axes)
    f = _composition(tp, states, axes, inputs)
    z0 = np.array([_z0(lm, s) for s in lm.states])
    u0 = tp.u[[tp.params.input_index(n) for n in inputs]]
    J = np.hstack([lm.A, lm.B])
    scale = np.concatenate([np.maximum(np.abs(z0), 1.0), np.ones(len(inputs))])
    best = np.full(J.shape, np.inf)
    for h in 10.0 ** -np.arange(2.0, 8.0, 0.5):
        n = J.shape[1]
        steps = h * scale
        P = np.zeros((2 * n, n))
        P[np.arange(n), np.arange(n)] = steps
        P[n + np.arange(n), np.arange(n)] = -steps
        Z = z0 + P[:, :len(z0)]
        Uc = u0 + P[:, len(z0):]
        out = f(Z, Uc).real
        fd = ((out[:n] - out[n:]) / (2 * steps[:, None])).T
        best = np.minimum(best, np.abs(fd - J))
    # 1e-7 relative: of each entry, or of the largest entry of its row where the entry is 0
    tol = 1e-7 * np.maximum(np.abs(J), np.max(np.abs(J), axis=1, keepdims=True) * 1e-3)
    assert np.all(best <= tol + 1e-13), f"worst {np.max(best - tol):.3g}"


def _z0(lm, name):
    f = lm.trim.flight
    base = {"v_p": f["V"], "theta_w": f["gamma"], "gamma": f["gamma"]}
    base.update({k: v for k, v in f.items() if k in ("V", "alpha", "beta", "q", "phi", "theta",
                                                     "psi", "north", "east", "altitude")})
    u, v, w = lm.trim.x[3:6]
    base.update(u=u, v=v, w=w)
    a = f["alpha"]
    if lm.axes == "stability":
        base["p"] = f["p"] * math.cos(a) + f["r"] * math.sin(a)
        base["r"] = f["r"] * math.cos(a) - f["p"] * math.sin(a)
    else:
        base["p"], base["r"] = f["p"], f["r"]
    return base[name]


@pytest.mark.parametrize("case", ["level", "turn"])
def test_linear_response_matches_the_nonlinear_flight(f86, case):
    """A 1e-3 perturbation, 10 s of RK4 on the nonlinear model vs exp(A t) z0.

    In a steady flight (level, or a level turn, whose attitude and body rates are constant):
    in a climb or glide the air density changes along the path, so the reference flight itself
    drifts and its linear model is only frozen-time. The comparison is (perturbed flight -
    reference flight) against the linear response.
    """
    tp = trim(f86, speed_ft_s=275.0, bank_deg=30.0 if case == "turn" else None)
    lm = linearize(tp, "full")
    f = tp.flight
    ref = simulate(f86, tp.x, tp.u, duration=10.0, dt=0.005)
    for dz in ({"alpha": 1e-3}, {"beta": 1e-3}, {"p": 1e-3}, {"V": 1e-3 * f["V"]}):
        c = {k: f[k] for k in ("V", "alpha", "beta", "phi", "theta", "psi", "p", "q", "r")}
        for k, v in dz.items():
            c[k] += v
        x0 = make_state(f86, c["V"], f["altitude"], c["alpha"], c["beta"], c["phi"], c["theta"],
                        c["psi"], c["p"], c["q"], c["r"], controls=tp.u)
        log = simulate(f86, x0, tp.u, duration=10.0, dt=0.005)
        assert log.completed
        z0 = np.zeros(len(lm.states))
        for k, v in dz.items():
            z0[lm.states.index(k)] = v
        rows = slice(None, None, 40)
        lin = np.array([expm(lm.A * t) @ z0 for t in log.t[rows]])
        # the response as one vector, airspeed over V (a ratio), angles in rad, rates in rad/s
        names = ("V", "alpha", "q", "theta", "beta", "p", "r", "phi")
        scale = np.array([1 / f["V"]] + [1.0] * 7)
        nl = np.array([log[n][rows] - ref[n][rows] for n in names]).T * scale
        ln = lin[:, [lm.states.index(n) for n in names]] * scale
        err = np.max(np.linalg.norm(nl - ln, axis=1)) / np.max(np.linalg.norm(ln, axis=1))
        assert err <= 1e-3, f"{case} {dz}: nonlinear vs linear {err:.2e} of the response"


def test_wind_changes_nothing_but_the_frame(f86):
    """A steady wind: air-data and body-velocity coordinates give the same dynamics."""
    windy = build(f86.aircraft, Environment(wind_ned_ft_s=(20.0, -10.0, 0.0)))
    tp = trim(windy, speed_ft_s=275.0, gamma_deg=-3.0)
    assert tp.max_acceleration_residual <= 1e-10
    assert tp.flight["gamma"] == pytest.approx(-3 * DEG, abs=1e-12)  # Earth-relative
    ev = np.sort_complex(np.linalg.eigvals(linearize(tp, "full").A))
    ev_uvw = np.sort_complex(np.linalg.eigvals(linearize(tp, "full_uvw").A))
    np.testing.assert_allclose(ev_uvw, ev, atol=1e-9)


def test_coordinate_choices_preserve_the_dynamics(f86_trim):
    # (V, alpha, beta) vs (u, v, w), and theta vs gamma: changes of coordinates, same eigenvalues
    ev = np.sort_complex(np.linalg.eigvals(linearize(f86_trim, "full").A))
    ev_uvw = np.sort_complex(np.linalg.eigvals(linearize(f86_trim, "full_uvw").A))
    np.testing.assert_allclose(ev_uvw, ev, atol=1e-9)
    lon = np.sort_complex(np.linalg.eigvals(linearize(f86_trim, "longitudinal").A))
    darcy = np.sort_complex(np.linalg.eigvals(linearize(f86_trim, "darcy").A))
    np.testing.assert_allclose(darcy, lon, atol=1e-10)
    # outputs by name: gamma = theta - alpha (wings level), nz and ay from the dynamics
    lm = linearize(f86_trim, "longitudinal", outputs=["gamma", "nz", "alpha"])
    row = lm.C[0]
    expect = np.zeros(4)
    expect[lm.states.index("theta")] = 1.0
    expect[lm.states.index("alpha")] = -1.0
    np.testing.assert_allclose(row, expect, atol=1e-12)
    assert lm.D[1, lm.inputs.index("elevator")] != 0.0  # the elevator's lift is felt at once
    lat = linearize(f86_trim, "lateral", outputs=["ay"])
    assert lat.D[0, lat.inputs.index("rudder")] > 0.0  # rudder side force, CY_dr > 0


def test_full_model_modes_are_named_by_content(f86_trim):
    modes = linearize(f86_trim, "full").modes()
    names = [m.name for m in modes]
    assert names[:5] == ["short period", "phugoid", "Dutch roll", "roll", "spiral"]
    m = {x.name: x for x in modes}
    # the aircraft file's lateral data were chosen for a Dutch roll of 2.07 rad/s and damping
    # 0.09, a roll mode of 0.36 s and a spiral of 80 s (stability-axis model at this trim)
    assert m["Dutch roll"].wn == pytest.approx(2.07, abs=0.01)
    assert m["Dutch roll"].zeta == pytest.approx(0.09, abs=0.005)
    assert m["roll"].time_constant_s == pytest.approx(0.36, abs=0.01)
    assert m["spiral"].time_constant_s == pytest.approx(80.0, abs=1.0)
    assert m["roll"].content["p"] > m["roll"].content.get("r", 0.0)
    assert m["spiral"].content["r"] > m["spiral"].content["p"]
    assert "height mode" in names and any(n.startswith("neutral") for n in names)


def test_to_dict_is_a_plant_file(f86_trim):
    lm = linearize(f86_trim, "darcy", inputs=["throttle", "elevator"], outputs=["v_p", "theta_w"])
    d = json.loads(json.dumps(lm.to_dict()))
    assert {"A", "B", "C", "D", "states", "inputs", "outputs", "trim", "modes"} <= set(d)
    plant = plant_from_dict(d)
    np.testing.assert_allclose(plant.sys.A, lm.A)
    assert plant.inputs == ["throttle", "elevator"] and plant.outputs == ["v_p", "theta_w"]
    assert d["modes"][0]["name"] == "short period"
    assert d["units"]["v_p"] == "ft/s" and d["units"]["throttle"] == "1"


def test_bad_requests_fail_clearly(f86_trim, f86):
    with pytest.raises(LinearizationError, match="unknown state 'omega'"):
        linearize(f86_trim, ["V", "omega"])
    with pytest.raises(LinearizationError, match="unknown state set 'longitude'"):
        linearize(f86_trim, "longitude")
    with pytest.raises(LinearizationError, match="two coordinates for one degree of freedom"):
        linearize(f86_trim, ["V", "alpha", "theta", "gamma"])
    with pytest.raises(LinearizationError, match="mix air-data velocity"):
        linearize(f86_trim, ["V", "w", "q", "theta"])
    with pytest.raises(LinearizationError, match="unknown input 'flaps'"):
        linearize(f86_trim, "longitudinal", inputs=["flaps"])
    with pytest.raises(LinearizationError, match="unknown output 'gload'"):
        linearize(f86_trim, "longitudinal", outputs=["gload"])
    with pytest.raises(LinearizationError, match="thesis approximations are defined for"):
        linearize(f86_trim, "longitudinal", thesis_approximations=True)
    with pytest.raises(LinearizationError, match="axes 'wind'"):
        linearize(f86_trim, "lateral", axes="wind")
    turn = trim(f86, speed_ft_s=300.0, bank_deg=20.0)
    with pytest.raises(LinearizationError, match="straight, wings-level"):
        linearize(turn, "darcy", thesis_approximations=True)
    with pytest.raises(TrimError, match="'throttle' is at its maximum"):
        trim(f86, speed_ft_s=275.0, gamma_deg=25.0)


def test_cli_linearize(capsys):
    args = ["linearize", "x15", "--speed-fps", "6000", "--altitude-ft", "123248.204", "--states",
            "parashar", "--inputs", "aileron,rudder", "--thesis-approximations", "--json"]
    assert cli_main(args) == 0
    d = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(d["A"], PARASHAR_A, atol=1e-4)
    assert d["states"] == ["beta", "phi", "p", "r"]
    assert cli_main(["linearize", "f86", "--states", "V,omega"]) == 2
    err = capsys.readouterr().err
    assert "unknown state 'omega'" in err and len(err.strip().splitlines()) == 1
    assert cli_main(["linearize", "f86", "--states", "darcy"]) == 0
    out = capsys.readouterr().out
    assert "short period" in out and "phugoid" in out


def test_stability_axis_rates_in_a_steady_turn_against_time_differences(f86):
    """In a 30 deg banked turn (r_s != 0 at the trim) the stability-axis roll and yaw rate rows of
    A against a reference that never uses the rate formula: p_s = p cos(alpha) + r sin(alpha) and
    r_s = r cos(alpha) - p sin(alpha) are evaluated as plain functions of the internal state, their
    time derivative by a central difference along the nonlinear model's own xdot
    (d/dt g(x) = [g(x + h xdot) - g(x - h xdot)] / 2h), and A's column j by a central difference of
    that over coordinate j (the state built by make_state). Dropping the alpha_dot * r_s term of
    the p_s rate changes A[p, alpha] here by about 0.05 (issue 16's surviving mutant)."""
    from flightsim.core import dynamics as dyn
    from flightsim.core.params import evaluate

    tp = trim(f86, speed_ft_s=300.0, bank_deg=30.0)
    names = ["V", "alpha", "beta", "p", "q", "r", "phi", "theta"]
    lm = linearize(tp, names, axes="stability")
    assert lm.states == names and lm.axes == "stability"
    f = tp.flight
    a0 = f["alpha"]
    z0 = np.array([f["V"], a0, f["beta"], f["p"] * math.cos(a0) + f["r"] * math.sin(a0), f["q"],
                   f["r"] * math.cos(a0) - f["p"] * math.sin(a0), f["phi"], f["theta"]])
    assert abs(z0[5]) > 0.05  # a turn: the stability-axis yaw rate is not 0

    def state(z):
        V, al, be, ps, q, rs, ph, th = z
        p, r = ps * math.cos(al) - rs * math.sin(al), ps * math.sin(al) + rs * math.cos(al)
        return make_state(f86, V, f["altitude"], al, be, ph, th, f["psi"], p, q, r, f["north"], f["east"],
                          controls=tp.u)

    def ps_rs(x):
        u, w = x[dyn.X_VEL], x[dyn.X_VEL + 2]
        al = math.atan2(w, u)
        p, r = x[dyn.X_RATE], x[dyn.X_RATE + 2]
        return np.array([p * math.cos(al) + r * math.sin(al), r * math.cos(al) - p * math.sin(al)])

    def rates(z, h=1e-3):
        x = state(z)
        xd, _ = evaluate(0.0, x, tp.u, f86)
        return (ps_rs(x + h * xd) - ps_rs(x - h * xd)) / (2 * h)

    ref = np.zeros((2, len(names)))
    for j in range(len(names)):
        e = np.zeros(len(names))
        e[j] = 1e-5 * max(abs(z0[j]), 1.0)
        ref[:, j] = (rates(z0 + e) - rates(z0 - e)) / (2 * e[j])
    rows = [lm.states.index("p"), lm.states.index("r")]
    assert np.allclose(lm.A[rows], ref, rtol=1e-4, atol=1e-5), (lm.A[rows] - ref)
    # the term the mutant drops (r_s times the alpha row) is far beyond that tolerance
    assert np.max(np.abs(z0[5] * lm.A[lm.states.index("alpha")])) > 0.03
