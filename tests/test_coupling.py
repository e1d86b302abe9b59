"""Coupling numerators, transmission zeros, effective plants and pairing (Hess, seed 001).

Printed numbers are compared in Hess's own shorthand, ``K (a)[zeta, w]`` with
``(a) = (s + a)``, at the precision they are printed with (half a unit of the
last printed digit), unless a test says why it departs (ERRATA.md, Hess section).
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

import control as ct
import numpy as np
import pytest
from flightsim.autopilots import coupling as cp
from flightsim.autopilots import pairing
from flightsim.autopilots import polynomial as poly
from flightsim.autopilots import pseudo_controls as pseudo
from flightsim.autopilots.plant import load_plant

DATA = Path(__file__).parent / "data"
PLANTS_DIR = Path(__file__).parents[1] / "autopilots" / "data" / "plants"
P_, AY, DA, DR = "p_deg_s", "a_y_ft_s2", "delta_a_deg", "delta_r_deg"

# Hess's AFTI model reproduces its own printed roots only to about 2e-4 relative
# (its transmission zeros 6.9014 / -6.8757 against 6.9007 / -6.8742 from the printed
# eqs 17-18, ERRATA), so roots that are sensitive to the data get this slack.
AFTI_REL = 3e-3


def _half_unit(text: str) -> float:
    digits = text.split(".")[1] if "." in text else ""
    return 0.5 * 10.0 ** (-len(digits))


def parse_shorthand(text: str) -> list[tuple[str, float, float, float, float]]:
    """Factors of Hess's shorthand: ('r', root, tol) or ('q', zeta, tol, w, tol)."""
    out = []
    for m in re.finditer(r"\(\s*([-+]?[\d.]+)\s*\)|\[\s*([-+]?[\d.]+)\s*,\s*([-+]?[\d.]+)\s*\]",
                         text):
        if m.group(1) is not None:
            out.append(("r", -float(m.group(1)), _half_unit(m.group(1)), 0.0, 0.0))
        else:
            out.append(("q", float(m.group(2)), _half_unit(m.group(2)), float(m.group(3)),
                        _half_unit(m.group(3))))
    return out


def assert_roots(roots: np.ndarray, text: str, rel: float = 0.0) -> None:
    """Every factor of ``text`` matches one root, and no root is left over."""
    left = list(np.asarray(roots, dtype=complex))
    want = parse_shorthand(text)
    assert len(left) == sum(1 if f[0] == "r" else 2 for f in want), (text, roots)
    for kind, a, ta, b, tb in want:
        if kind == "r":
            tol = max(ta, rel * abs(a)) + 1e-12
            hits = [z for z in left if abs(z.imag) < 1e-9 and abs(z.real - a) <= tol]
            assert hits, f"no root {a} +- {tol} in {left} ({text})"
            left.remove(hits[0])
        else:
            hits = [z for z in left if z.imag > 0
                    and abs(-z.real / abs(z) - a) <= max(ta, rel) + 1e-12
                    and abs(abs(z) - b) <= max(tb, rel * b) + 1e-12]
            assert hits, f"no pair [{a}, {b}] in {left} ({text})"
            left.remove(hits[0])
            left.remove(next(z for z in left if abs(z - hits[0].conjugate()) < 1e-9))
    assert not left


def assert_gain(value: float, printed: str, rel: float = 0.0) -> None:
    tol = max(_half_unit(printed), rel * abs(float(printed)))
    assert abs(value - float(printed)) <= tol + 1e-15, (value, printed)


@pytest.fixture(scope="module")
def afti():
    return load_plant(PLANTS_DIR / "afti_f16_hess.toml")


@pytest.fixture(scope="module")
def harv():
    return load_plant(PLANTS_DIR / "harv_hess.toml")


@pytest.fixture(scope="module")
def harv_k1(harv):
    return pseudo.parse_pseudo_control(PLANTS_DIR / "harv_hess.toml", 5)


@pytest.fixture(scope="module")
def harv_k2():
    data = load_plant(PLANTS_DIR / "harv_hess.toml").extra["pseudo_control_second"]
    return pseudo.parse_pseudo_control(data, 5)


# ------------------------------------------------------------------ AFTI F-16 (eqs 17-23)


def test_afti_transmission_zeros_recomputed(afti):
    # ERRATA: recomputed 0, -6.8742, +6.9007 (printed 6.9014, -6.8757).
    z = cp.transmission_zeros(afti)
    assert_roots(z, "(0)(6.8742)(-6.9007)")
    # det P has exactly these zeros: they are the zeros of the full coupling numerator.
    assert_roots(cp.CouplingNumerators(afti).full().roots, "(0)(6.8742)(-6.9007)")


def test_afti_eq19_elements(afti):
    cn = cp.CouplingNumerators(afti)
    den = "(2.697)(0.0272)[0.131, 2.987]"
    assert_roots(cn.delta.roots, den)
    # ERRATA: (a) and (b) omit the zero at s = 0.
    cases = {
        (P_, DA): ("-51.05", "(0)[0.12, 2.949]"),
        (P_, DR): ("10.395", "(0)(5.071)(-4.644)"),
        # ERRATA: the printed gain -0.2279 is a typo for the D entry -0.0227.
        (AY, DA): ("-0.0227", "(1199)(-0.01269)[0.108, 2.949]"),
        # ERRATA: the gain is 0.6075 (printed 0.6073); the slow zero, printed 0.002362,
        # is ill-conditioned (Hess's 20(a) prints the same root as 0.002366).
        (AY, DR): ("0.6075", "(13.2)(4.502)(-5.831)(0.002362)"),
    }
    for (y, u), (gain, zeros) in cases.items():
        el = cn.element(y, u)
        assert_gain(el.num.gain, gain)
        assert_roots(el.zeros, zeros, rel=AFTI_REL if (y, u) == (AY, DR) else 0.0)
        assert_roots(el.poles, den)


def test_afti_det_P(afti):
    cn = cp.CouplingNumerators(afti)
    det = cn.det_P()
    assert_roots(det.zeros, "(0)(6.8742)(-6.9007)")
    assert_roots(det.poles, "(2.697)(0.0272)[0.131, 2.987]")
    # gain of N^{p a_y}_{delta_a delta_r}: -50.66 (eq 20a) times the 0.6075 of eq 19d
    assert_gain(det.gain, "-30.78", rel=AFTI_REL)
    for s in (0.3 + 2j, -1.0 + 5j, 4.0 - 1j):
        P = cp.transfer_matrix_at(afti, s)
        assert det(s) == pytest.approx(np.linalg.det(P), rel=1e-10)


def test_afti_mcruer_identity(afti):
    # N11 N22 - N12 N21 = Delta N^{12}_{12}, as polynomials
    cn = cp.CouplingNumerators(afti)
    lhs = cn.numerator([P_], [DA]) * cn.numerator([AY], [DR]) - (
        cn.numerator([P_], [DR]) * cn.numerator([AY], [DA]))
    rhs = cn.delta * cn.numerator([P_, AY], [DA, DR])
    np.testing.assert_allclose(lhs.coeffs, rhs.coeffs, rtol=1e-9, atol=1e-9)
    # swapping the pairing order of one side flips the sign
    swapped = cn.numerator([AY, P_], [DA, DR])
    np.testing.assert_allclose(swapped.coeffs, -cn.full().coeffs, rtol=1e-12)


def test_afti_output_form_matches_state_form(afti):
    cn = cp.CouplingNumerators(afti)
    assert cn.check() < 1e-9
    s = 0.7 + 1.3j
    P = cp.transfer_matrix_at(afti, s)
    detP = np.linalg.det(P)
    # eq 6: order-1 numerator of the output form is 1; eqs 10-11: N^{y2}_{u2} = e11 = P22/det P
    assert cp.output_coupling_numerator_at(afti, [P_, AY], [DA, DR], s) == pytest.approx(1.0)
    assert cp.output_coupling_numerator_at(afti, [AY], [DR], s) == pytest.approx(P[1, 1] / detP)
    assert cn.output_numerator([AY], [DR])(s) == pytest.approx(P[1, 1] / detP, rel=1e-10)


def test_afti_eq20_corrected(afti):
    cn = cp.CouplingNumerators(afti)
    tz = "(-6.9007)(6.8742)"
    # (a) p/da with a_y held by dr, printed
    #     -50.66 (0)(-6.9014)(6.8757) / (13.2)(4.502)(-5.831)(0.002366)
    a = cp.effective_plant(cn, P_, DA, [(AY, DR)])
    assert_gain(a.gain, "-50.66")
    assert_roots(a.zeros, "(0)" + tz)
    assert_roots(a.poles, "(13.2)(4.502)(-5.831)(0.002366)", rel=AFTI_REL)
    # (b) a_y/dr with p held by da: the zero at 0 cancels
    b = cp.effective_plant(cn, AY, DR, [(P_, DA)])
    assert_gain(b.gain, "0.6029")
    assert_roots(b.zeros, tz)
    assert_roots(b.poles, "[0.12, 2.949]")
    # ERRATA: the printed 20(c) and 20(d) are swapped relative to their labels.
    # a_y/da with p held by dr = -det P / P12: it is the printed 20(d), gain +2.960
    c = cp.effective_plant(cn, AY, DA, [(P_, DR)])
    assert_gain(c.gain, "2.960", rel=5e-4)  # 2.9607: the print truncates
    assert_roots(c.zeros, tz)
    assert_roots(c.poles, "(5.071)(-4.644)")
    # p/dr with a_y held by da = -det P / P21: the printed 20(c). Its printed gain
    # -1349.9 is 0.44 % below the recomputed -1355.8 (ERRATA is silent); it fits a
    # D21 of -0.02279 (the "-0.2279" of eq 19c) rather than the printed -0.0227.
    d = cp.effective_plant(cn, P_, DR, [(AY, DA)])
    assert d.gain == pytest.approx(-cn.full().gain / -0.0227, rel=1e-9)
    assert d.gain == pytest.approx(-1349.9, rel=5e-3)
    assert_roots(d.zeros, "(0)" + tz)
    assert_roots(d.poles, "(1199)(-0.01269)[0.108, 2.949]")


def test_afti_effective_plant_sign_against_high_gain_closure(afti):
    # ERRATA eq 16: y_i/u_j with y_j tightly held by u_i is -det P / P_ji; check the
    # sign independently by closing the other loop with a large finite gain.
    g = cp.as_statespace(afti)
    cn = cp.CouplingNumerators(afti)
    k = 1e7
    for y, u, hy, hu in [(AY, DA, P_, DR), (P_, DR, AY, DA), (P_, DA, AY, DR)]:
        fb = np.zeros((g.ninputs, g.noutputs))
        fb[g.input_labels.index(hu), g.output_labels.index(hy)] = k
        closed = ct.feedback(g, ct.ss([], [], [], fb))
        eff = cp.effective_plant(cn, y, u, [(hy, hu)])
        for s in (1.5j, 0.4 + 3j):
            val = cp.transfer_matrix_at(closed, s)[g.output_labels.index(y),
                                                   g.input_labels.index(u)]
            assert val == pytest.approx(eff(s), rel=1e-4)
        P = cp.transfer_matrix_at(afti, 2j)
        if y != P_ or u != DA:
            i, j = g.output_labels.index(y), g.input_labels.index(u)
            assert eff(2j) == pytest.approx(-np.linalg.det(P) / P[j, i], rel=1e-9)


def test_afti_pairing_recommendation(afti):
    r = pairing.pairing_analysis(afti)
    # Hess: close p with the aileron first (arbitrarily large crossover), then a_y with
    # the rudder, limited by the RHP transmission zero near 6.9 rad/s.
    assert r.recommendation.order == [(P_, DA), (AY, DR)]
    first, second = r.recommendation.loops
    assert first.omega_crossover_max == r.omega_max
    assert second.omega_crossover_max == pytest.approx(6.9007 / 2, abs=1e-4)
    by_first = {s.loops[0].label: s for s in r.sequences}
    # p with the rudder first: NMP zero 4.644 -> crossover below 2.32 ("1-2 rad/s")
    assert by_first[f"{P_}/{DR}"].loops[0].omega_upper == pytest.approx(4.644 / 2, abs=1e-3)
    # a_y with the aileron first: only very small crossovers (zero at 0.01269)
    assert by_first[f"{AY}/{DA}"].loops[0].omega_upper == pytest.approx(0.01269 / 2, abs=1e-5)
    # a_y with the rudder first: NMP zero 5.831, and 20(a) then has that zero as an RHP pole
    ay_first = by_first[f"{AY}/{DR}"]
    assert ay_first.loops[0].omega_upper == pytest.approx(5.831 / 2, abs=1e-3)
    assert not ay_first.feasible
    assert sum(s.feasible for s in r.sequences) == 1


# ------------------------------------------------------------------ HARV (5 effectors, K)

# Printed [Pnum_j, Pden] = ss2tf(A, B, C, D, j): rows beta, p; leading 0 dropped.
HARV_PNUM = {
    "delta_DT": ([-1.0910e-002, 6.0556e-001, -1.3130e-001],
                 [9.9300e+000, 2.8670e+000, 2.5652e+001]),
    "delta_A": ([-5.6950e-003, 1.3643e+000, 7.1327e-001],
                [1.2120e+001, 3.1045e+000, 2.4908e+001]),
    "delta_R": ([1.5550e-002, 8.4803e-001, 1.0777e+000],
                [9.4160e-001, -2.9382e-001, -5.5474e+000]),
    # ERRATA: the printed -8.8818e-016 s^2 term is round-off; the element is 0.037105(s + 0.3265)
    "delta_RTV": ([0.0, 3.7105e-002, 1.2116e-002],
                  [3.9770e-001, 1.0403e-001, 9.0040e-001]),
    "delta_YTV": ([4.8900e-003, 3.9448e-001, 5.4810e-001],
                  [2.8170e-002, -2.4121e-001, -3.9463e+000]),
}


def test_harv_ss2tf_numerators(harv):
    cn = cp.CouplingNumerators(harv)
    # printed 5 significant digits
    np.testing.assert_allclose(cn.delta.coeffs, [1.0, 1.7321, 3.6258, 3.5385], rtol=5e-5)
    for u, rows in HARV_PNUM.items():
        for y, printed in zip(["beta", "p"], rows, strict=True):
            got = np.pad(cn.numerator([y], [u]).coeffs, (3, 0))[-3:]
            np.testing.assert_allclose(got, printed, rtol=5e-5, atol=1e-15)
    n14 = cn.numerator(["beta"], ["delta_RTV"])
    assert n14.degree == 1
    assert_gain(n14.gain, "0.037105")
    assert_roots(n14.roots, "(0.3265)")
    # and the zpk of p/delta_R: 0.9416 (s - 2.588)(s + 2.276)
    assert_roots(cn.numerator(["p"], ["delta_R"]).roots, "(-2.588)(2.276)")
    # no transmission zeros of the 2x5 plant ("Empty matrix: 0-by-1")
    assert cp.transmission_zeros(harv).size == 0


def test_harv_det_PE_first_K(harv, harv_k1):
    cn = cp.CouplingNumerators(harv_k1.apply(harv))
    det = cn.det_P()
    # printed (0.3503 s + 17.67) / (s^3 + 1.732 s^2 + 3.626 s + 3.538)
    assert det.num.coeffs == pytest.approx([0.3503, 17.67], rel=2e-4)
    np.testing.assert_allclose(det.den.coeffs, [1.0, 1.732, 3.626, 3.538], atol=5e-4)
    assert_roots(cp.transmission_zeros(cn.sys), "(50.44)")


def test_harv_four_effective_plants_first_K(harv, harv_k1):
    cn = cp.CouplingNumerators(harv_k1.apply(harv))
    # Y1V1 = beta/v1 | p -> v2: 0.019125 (s + 50.44) / (s^2 + 0.2668 s + 2.23)
    y1v1 = cp.effective_plant(cn, "beta", "v1")
    assert y1v1.gain == pytest.approx(0.019125, abs=1e-6)
    assert_roots(y1v1.zeros, "(50.44)")
    np.testing.assert_allclose(y1v1.den.coeffs / y1v1.den.gain, [1, 0.2668, 2.23], atol=5e-4)
    # Y2V2 = p/v2 | beta -> v1: 18.9514 (s + 50.44) / ((s + 57.36)(s + 1.327))
    y2v2 = cp.effective_plant(cn, "p", "v2")
    assert_gain(y2v2.gain, "18.9514")
    assert_roots(y2v2.zeros, "(50.44)")
    assert_roots(y2v2.poles, "(57.36)(1.327)")
    # ERRATA eq 16 sign: Hess computed Y1V2 = det/PE21 and Y2V1 = det/PE12; the held
    # loop actually gives -det PE / PE_ji, so both printed gains change sign.
    y1v2 = cp.effective_plant(cn, "beta", "v2")
    assert_gain(y1v2.gain, "-0.36546")
    assert_roots(y1v2.zeros, "(50.44)")
    assert_roots(y1v2.poles, "(-3.112)(2.654)")
    y2v1 = cp.effective_plant(cn, "p", "v1")
    assert_gain(y2v1.gain, "28.6167")
    assert_roots(y2v1.zeros, "(50.44)")
    assert_roots(y2v1.poles, "(-143.3)(0.3658)")
    # PE elements of the first K that the text prints: PE11 and PE21 (same in both K)
    assert_gain(cn.element("beta", "v1").num.gain, "0.018484")
    assert_roots(cn.element("beta", "v1").zeros, "(57.36)(1.327)")
    assert_gain(cn.element("p", "v1").num.gain, "0.9585")
    assert_roots(cn.element("p", "v1").zeros, "(-3.112)(2.654)")


def test_harv_second_K_elements(harv, harv_k2):
    # ERRATA: the printed zpk(PE(1,2)) and zpk(PE(2,2)) come from the second K, and the
    # text's "(s - 293.2)" is the 292.3 of PE(1,2).
    cn = cp.CouplingNumerators(harv_k2.apply(harv))
    pe12 = cn.element("beta", "v2").reduced()
    assert_gain(pe12.num.gain, "-0.007351")
    assert_roots(pe12.zeros, "(-292.3)(0.5538)")
    pe22 = cn.element("p", "v2").reduced()
    assert_gain(pe22.num.gain, "18.3448")
    np.testing.assert_allclose(pe22.num.coeffs / pe22.num.gain, [1, 0.2533, 2.011], atol=5e-4)
    assert_roots(cp.effective_plant(cn, "p", "v1").poles, "(-292.3)(0.5538)")


def test_harv_pairing_recommendation(harv, harv_k1):
    r = pairing.pairing_analysis(harv, pseudo_control=harv_k1)
    # Hess: first close beta with v1, then p with v2 with the beta loop closed.
    assert r.recommendation.order == [("beta", "v1"), ("p", "v2")]
    seq = {tuple(s.order): s for s in r.sequences}
    # 3.) p with v1 first: NMP zero 3.112 bounds the crossover well below 3.112
    pv1 = seq[(("p", "v1"), ("beta", "v2"))]
    assert pv1.loops[0].omega_upper == pytest.approx(3.112 / 2, abs=1e-3)
    # 4.)-5.) beta with v2 first is fine, but p/v1 then has the RHP pole 143.3
    bv2 = seq[(("beta", "v2"), ("p", "v1"))]
    assert bv2.loops[0].feasible and not bv2.loops[1].feasible
    assert_roots(bv2.loops[1].rhp_poles, "(-143.3)")
    # 6.) p with v2 first: no RHP zero, but its lightly damped zeros (zeta 0.089)
    # rank it below beta first
    pv2 = seq[(("p", "v2"), ("beta", "v1"))]
    assert pv2.feasible
    assert pv2.min_zero_damping == pytest.approx(0.0893, abs=5e-4)
    assert r.sequences[1] is pv2
    assert seq[(("beta", "v1"), ("p", "v2"))].key() > pv2.key()
    # the ranking does not depend on the order the signals are listed in
    rev = pairing.pairing_analysis(harv, pseudo_control=harv_k1, outputs=["p", "beta"],
                              inputs=["v2", "v1"])
    assert rev.recommendation.order == [("beta", "v1"), ("p", "v2")]


def test_harv_effector_subset_needs_square(harv):
    with pytest.raises(cp.NotSquareError, match="square"):
        pairing.pairing_analysis(harv)
    r = pairing.pairing_analysis(harv, inputs=["delta_A", "delta_R"])
    assert r.inputs == ["delta_A", "delta_R"]
    assert r.check_error < 1e-9


# ------------------------------------------------------------------ general n x n


def _random_plant(n_states=5, n=3, seed=1):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n_states, n_states)) - 3 * np.eye(n_states)
    return ct.ss(A, rng.normal(size=(n_states, n)), rng.normal(size=(n, n_states)),
                 0.1 * rng.normal(size=(n, n)), inputs=["u1", "u2", "u3"],
                 outputs=["y1", "y2", "y3"])


def test_3x3_numerators_and_output_form():
    g = _random_plant()
    cn = cp.CouplingNumerators(g)
    assert len(cn.all_numerators()) == 9 + 9 + 1
    assert cn.check() < 1e-8
    s = 0.4 + 0.9j
    for ys, us in [(["y3", "y1"], ["u2", "u1"]), (["y2"], ["u3"]), (["y1", "y3", "y2"],
                                                                   ["u1", "u2", "u3"])]:
        I = [g.output_labels.index(y) for y in ys]
        J = [g.input_labels.index(u) for u in us]
        M = np.block([[s * np.eye(5) - g.A, -g.B[:, J]], [g.C[I, :], g.D[np.ix_(I, J)]]])
        assert cn.numerator(ys, us)(s) == pytest.approx(np.linalg.det(M), rel=1e-9)


def test_3x3_effective_plants_against_high_gain_closure():
    g = _random_plant(seed=4)
    cn = cp.CouplingNumerators(g)
    k = 1e7
    for y, u, held in [("y1", "u2", [("y2", "u3")]), ("y3", "u3", [("y1", "u2"), ("y2", "u1")])]:
        fb = np.zeros((3, 3))
        for hy, hu in held:
            fb[g.input_labels.index(hu), g.output_labels.index(hy)] = k
        closed = ct.feedback(g, ct.ss([], [], [], fb))
        eff = cp.effective_plant(cn, y, u, held)
        s = 0.3 + 1.1j
        val = cp.transfer_matrix_at(closed, s)[g.output_labels.index(y), g.input_labels.index(u)]
        assert val == pytest.approx(eff(s), rel=1e-4)
    # all other loops held: det P / cofactor
    P = cp.transfer_matrix_at(g, 0.5j)
    cof = np.linalg.inv(P).T * np.linalg.det(P)
    assert cp.effective_plant(cn, "y2", "u3")(0.5j) == pytest.approx(
        np.linalg.det(P) / cof[1, 2], rel=1e-8)
    r = pairing.pairing_analysis(g)
    assert len(r.sequences) == 36


def test_diagonal_plant_off_diagonal_pairings_are_infeasible(tmp_path):
    g = ct.ss(np.diag([-1.0, -2.0]), np.eye(2), np.eye(2), 0, inputs=["a", "b"],
              outputs=["x", "y"])
    r = pairing.pairing_analysis(g)
    assert [s.feasible for s in r.sequences] == [True, True, False, False]
    assert r.recommendation.order == [("x", "a"), ("y", "b")]
    # y/a with x held by b does not exist (its cofactor P_12 is identically zero)
    assert {(y, u) for y, u, _, _ in r.effective_plants} == {("x", "a"), ("y", "b")}
    assert "identically zero" in r.summary()
    assert len(pairing.write_pngs(r, tmp_path)) == 3


def test_transfer_function_plant():
    tf = ct.tf([[[1], [1]], [[1], [1]]], [[[1, 1], [1, 2]], [[1, 3], [1, 4]]],
               inputs=["a", "b"], outputs=["x", "y"])
    cn = cp.CouplingNumerators(tf)
    # det P = 2 / ((s+1)(s+2)(s+3)(s+4)): no transmission zeros
    det = cn.det_P()
    assert det.zeros.size == 0
    assert det(1j) == pytest.approx(2 / ((1j + 1) * (1j + 2) * (1j + 3) * (1j + 4)), rel=1e-9)


# ------------------------------------------------------------------ plumbing


def test_polynomial_algebra():
    p = poly.Polynomial.from_coeffs([0.0, 1e-20, 2.0, -4.0])
    assert p.degree == 1 and p.gain == 2.0 and p.roots == pytest.approx([2.0])
    q = p * poly.Polynomial(3.0, np.array([-1.0 + 0j]))
    np.testing.assert_allclose(q.coeffs, [6.0, -6.0, -12.0])
    assert (q - q).degree == -1
    r = poly.Rational(q, poly.Polynomial(1.0, np.array([-1.0 + 0j, -5.0 + 0j]))).reduced()
    assert r.poles == pytest.approx([-5.0]) and r.gain == 6.0


def test_bad_inputs(afti, harv):
    with pytest.raises(cp.SignalNameError, match="unknown output 'q'"):
        cp.coupling_numerator(afti, ["q"], [DA])
    with pytest.raises(cp.NotSquareError):
        cp.coupling_numerator(afti, [P_, AY], [DA])
    with pytest.raises(pseudo.PseudoControlError, match="rows"):
        pseudo.parse_pseudo_control("1, 0; 0, 1", 5)
    with pytest.raises(pseudo.PseudoControlError, match="neither a file nor a matrix"):
        pseudo.parse_pseudo_control("one, two")
    with pytest.raises(pseudo.PseudoControlError, match="no such"):
        pseudo.parse_pseudo_control("missing.toml")
    with pytest.raises(cp.CouplingError, match="omega_max"):
        pairing.pairing_analysis(afti, omega_max=-1.0)
    singular = ct.ss([[-1.0]], [[1.0, 2.0]], [[1.0], [1.0]], 0, inputs=["a", "b"],
                     outputs=["x", "y"])
    with pytest.raises(cp.SingularPlantError):
        pairing.pairing_analysis(singular)


def test_to_dict_summary_and_cli(afti, harv, tmp_path):
    r = pairing.pairing_analysis(afti)
    d = json.loads(json.dumps(r.to_dict()))
    for key in ("transmission_zeros", "coupling_numerators", "det_P", "effective_plants",
                "pairings", "recommendation"):
        assert key in d
    assert d["recommendation"]["order"] == [[P_, DA], [AY, DR]]
    assert len(d["coupling_numerators"]) == 5
    assert {"symbol": "N^{p_deg_s a_y_ft_s2}_{delta_a_deg delta_r_deg}"}.items() <= \
        d["coupling_numerators"][-1].items()
    assert sorted(round(z[0], 4) for z in d["transmission_zeros"]) == [-6.8742, 0.0, 6.9007]
    assert "recommendation: close p_deg_s with delta_a_deg first" in r.summary()

    parser = argparse.ArgumentParser()
    pairing.add_arguments(parser)
    args = parser.parse_args(["--pseudo-control", "0,0.6; 0,1; 1,0; 0,0.6; 0.6,0",
                              "--png", str(tmp_path)])
    res = pairing.run(harv, args)
    assert res.recommendation.order == [("beta", "v1"), ("p", "v2")]
    assert len(res.png_files) == 3 and all(Path(f).stat().st_size > 1000 for f in res.png_files)
    args = parser.parse_args(["--outputs", "p", "--inputs", "delta_A"])
    assert pairing.run(harv, args).recommendation.order == [("p", "delta_A")]
