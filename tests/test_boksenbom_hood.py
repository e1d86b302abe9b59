"""Transfer-matrix non-interacting design (Boksenbom-Hood) against Darcy & Forbes (1958).

Reference numbers are the printed ones of Darcy & Forbes (1958), "The Theory, Error
Analysis and Practical Problems Encountered in the Design of Non-Interacting Control
Systems" (NPS thesis, seed 000), with the tolerance their printed precision allows, or the
errata's recomputation where the print is wrong (autopilots/data/errata.toml).  The F-86
plant is rebuilt here from Appendix II-D's equations in the shipped plant file
(autopilots/data/plants/f86_darcy.toml), independently of that file's transfer matrix.
"""

from __future__ import annotations

import argparse
import json
import tomllib
from pathlib import Path

import control as ct
import numpy as np
import pytest
from flightsim.autopilots.boksenbom_hood import design, lead_lag
from flightsim.autopilots.boksenbom_hood_command import add_arguments, run
from flightsim.autopilots.boksenbom_hood_result import (
    BoksenbomHoodError,
    CrossFeedEdit,
    ImproperControllerError,
)
from flightsim.autopilots.plant import plant_from_dict
from flightsim.autopilots.transfer_matrix import TransferMatrix
from flightsim.autopilots.zpk import TransferMatrixError, Zpk

F86_FILE = Path(__file__).parents[1] / "autopilots" / "data" / "plants" / "f86_darcy.toml"
DATA = tomllib.loads(F86_FILE.read_text())
P = DATA["printed"]
f = Zpk.from_coeffs


# ------------------------------------------------------------------ helpers
def f86_ss() -> ct.StateSpace:
    """Appendix II-D's equations B(D) x = F delta as x' = A x + B delta."""
    n = len(DATA["states"])
    B1, B0 = np.zeros((n, n)), np.zeros((n, n))
    for i, row in enumerate(DATA["b"]):
        for k, poly in enumerate(row):
            c = list(poly)
            B0[i, k] = c[-1]
            if len(c) == 2:
                B1[i, k] = c[0]
    F = np.array(DATA["f"], dtype=float)
    A = np.linalg.solve(B1, -B0)
    B = np.linalg.solve(B1, F)
    C = np.zeros((2, n))
    for r, name in enumerate(DATA["outputs"]):
        C[r, DATA["states"].index(name)] = 1.0
    return ct.ss(A, B, C, 0, states=DATA["states"], inputs=DATA["inputs"],
                 outputs=DATA["outputs"])


def servo_transducer() -> tuple[list[Zpk], list[Zpk]]:
    s = [f(DATA["servo"][u]["num"], DATA["servo"][u]["den"]) for u in DATA["inputs"]]
    t = [f(DATA["transducer"][y]["num"], DATA["transducer"][y]["den"]) for y in DATA["outputs"]]
    return s, t


def printed_edits() -> dict[tuple[int, int], CrossFeedEdit]:
    """Darcy & Forbes' q2 (on c21) and g1 (on c12), as root edits of the exact cross-feeds."""
    return {
        (1, 0): CrossFeedEdit(drop_zeros=tuple(P["q2_drop_zeros"]),
                              drop_poles=tuple(P["q2_drop_poles"])),
        (0, 1): CrossFeedEdit(drop_zeros=tuple(P["g1_drop_zeros"]),
                              drop_poles=tuple(P["g1_drop_poles"])),
    }


def f86_design(c22: Zpk, edits=None):
    s, t = servo_transducer()
    c11 = f(P["c11"]["num"], P["c11"]["den"])
    return design(f86_ss(), [c11, c22], servo=s, transducer=t,
                  edits=printed_edits() if edits is None else edits)


#: corrected elevator compensator: the printed lead 7.5(1.2p+1)/(.02p+1) with the sign
#: and gain ERRATA calls for (a negative gain between about -2 and 0); -0.5 chosen.
C22_CORRECTED = lead_lag(-0.5, 1.2, 0.02)


@pytest.fixture(scope="module")
def printed():
    return f86_design(f(P["c22"]["num"], P["c22"]["den"]))


@pytest.fixture(scope="module")
def corrected():
    return f86_design(C22_CORRECTED)


def nearest(roots: np.ndarray, target: complex) -> complex:
    return complex(roots[np.argmin(np.abs(roots - target))])


def assert_roots_match(got: np.ndarray, want: list[complex], rtol: float) -> None:
    got = np.asarray(got, dtype=complex)
    assert len(got) == len(want), f"{len(got)} roots {got}, expected {len(want)} {want}"
    for w in want:
        g = nearest(got, w)
        assert abs(g - w) <= rtol * abs(w), f"root {w}: nearest computed {g}"


def factor_roots(factors: list[list[float]]) -> list[complex]:
    return [complex(r) for fac in factors for r in np.roots(fac)]


# ------------------------------------------------------- rational algebra
def test_zpk_sum_product_and_exact_cancellation():
    a, b = f([1], [1, 1]), f([1], [1, 2])
    s = a + b
    np.testing.assert_allclose(s.num, [2, 3])
    np.testing.assert_allclose(s.den, [1, 3, 2])
    # (p+1)/(p+2) * (p+2)/(p+1) == 1 exactly, and a - a == 0
    one = f([1, 1], [1, 2]) * f([1, 2], [1, 1])
    assert one.zeros.size == 0 and one.poles.size == 0 and one.gain == pytest.approx(1.0)
    assert (s - s).is_zero
    # sum over the least common denominator: 1/(p+1)^2 - 1/(p+1)^2 ... keeps multiplicity
    sq = a * a
    assert (sq + sq).poles.size == 2
    assert (sq + a).poles.size == 2      # lcd (p+1)^2, not (p+1)^3


def test_zpk_drop_roots_keeps_dc_gain_and_formats_as_printed():
    g = f([0.0067 * 2, -1.0 * 2], [0.04 * 0.02, 0.06, 1.0])   # 2(.0067p-1)/((.04p+1)(.02p+1))
    h = g.drop_roots(zeros=[150.0], poles=[-25.0, -50.0])
    assert h.zeros.size == 0 and h.poles.size == 0
    assert h.dc_gain() == pytest.approx(g.dc_gain())
    assert g.drop_fast(20.0).dc_gain() == pytest.approx(g.dc_gain())
    assert "(0.0067p - 1)" in g.format("time")
    assert "(0.04p + 1)" in g.format("time") and "(0.02p + 1)" in g.format("time")
    with pytest.raises(TransferMatrixError, match="no zero near"):
        g.drop_roots(zeros=[3.0])


def test_transfer_matrix_from_state_space_matches_frequency_response():
    sys = f86_ss()
    tm = TransferMatrix.from_lti(sys)
    s = np.array([0.05j, 0.7 + 1.1j, 3j, -0.2 + 10j])
    for i in range(2):
        for j in range(2):
            for p in s:
                direct = (sys.C[i] @ np.linalg.solve(p * np.eye(4) - sys.A, sys.B[:, j]))
                assert tm[i, j](p) == pytest.approx(complex(direct), rel=1e-9)
    # a non-minimal element: the uncontrollable mode is cancelled exactly
    nm = ct.ss([[-1, 0], [0, -3]], [[1], [0]], [[1, 1]], 0)
    e = TransferMatrix.from_lti(nm)[0, 0]
    assert e.poles.size == 1 and e.poles[0] == pytest.approx(-1)


def test_typed_errors_for_bad_input():
    sq = TransferMatrix([[f([1], [1, 1]), 0.0], [0.0, f([1], [1, 2])]])
    assert issubclass(BoksenbomHoodError, ValueError)
    assert issubclass(ImproperControllerError, BoksenbomHoodError)
    with pytest.raises(BoksenbomHoodError, match="as many inputs as outputs"):
        design(TransferMatrix([[1.0, 2.0]]), [1.0])
    with pytest.raises(BoksenbomHoodError, match="expected 2 diagonal elements"):
        design(sq, [1.0])
    with pytest.raises(BoksenbomHoodError, match="off-diagonal"):
        design(sq, [1.0, 1.0], edits={(0, 0): CrossFeedEdit()})
    with pytest.raises(BoksenbomHoodError, match="identically zero"):
        design(TransferMatrix([[f([1], [1, 1]), f([2], [1, 1])],
                               [f([1], [1, 2]), f([2], [1, 2])]]), [1.0, 1.0])
    with pytest.raises(BoksenbomHoodError, match="permutation"):
        design(sq, [1.0, 1.0], input_order=[0, 0])
    with pytest.raises(TransferMatrixError, match="denominator"):
        f([1], [0, 0])


# ------------------------------------------------------ chapter III example
@pytest.fixture(scope="module")
def ch3():
    A = TransferMatrix([[f([1], [1, 0]), f([0.2], [1, 1, 0])],
                        [f([0.2], [1, 1]), f([1], [1, 1])]], ["d1", "d2"], ["y1", "y2"])
    return design(A, [1.0, f([1], [1, 0])])     # C11 = 1, C22 = 1/p


def test_chapter3_cofactors_and_cross_feeds(ch3):
    # 1/a11^-1 = |A|/a22 = (p+.96)/(p(p+1)); 1/a22^-1 = (p+.96)/(p+1)^2 (print: p(p+.96)/(p(p+1)^2))
    g1, g2 = ch3.channel_plant
    np.testing.assert_allclose(g1.num, [1, 0.96])
    np.testing.assert_allclose(g1.den, [1, 1, 0], atol=1e-12)
    np.testing.assert_allclose(g2.num, [1, 0.96])
    np.testing.assert_allclose(g2.den, [1, 2, 1])
    # C12 = -.2/(p(p+1)), C21 = -.2
    np.testing.assert_allclose(ch3.c[0, 1].num, [-0.2])
    np.testing.assert_allclose(ch3.c[0, 1].den, [1, 1, 0], atol=1e-12)
    assert ch3.c[1, 0].zeros.size == 0 and ch3.c[1, 0].poles.size == 0
    assert ch3.c[1, 0].gain == pytest.approx(-0.2)
    # AC is diagonal: the design is non-interacting, in D' and in the closed loop
    assert ch3.d[0, 1].is_zero and ch3.d[1, 0].is_zero
    assert ch3.interaction[0, 1].is_zero and ch3.interaction[1, 0].is_zero
    assert ch3.stable


def test_chapter3_disturbance_error_eq_3_3(ch3):
    # u1 into the input of c12 only: C* = (c12, 0)^T
    c_star = TransferMatrix([[ch3.c[0, 1]], [0.0]], ["u1"], ch3.inputs)
    e_u, e_v = ch3.disturbance_errors(c_star=c_star)
    e1 = e_u[0, 0]
    # exact: eps1/u1 = -a11 c12 / (1 + d11) = .2 / (p (p + .8)(p + 1.2))
    assert e1.gain == pytest.approx(0.2)
    np.testing.assert_allclose(np.sort(e1.poles.real), [-1.2, -0.8, 0.0], atol=1e-8)
    assert e1.zeros.size == 0
    # the document's form .2/(p (p+1)^2) follows from its approximation 1/a11^-1 ~ 1/p
    approx = -(ch3.A[0, 0] * ch3.c[0, 1]) / (1 + ch3.Y_o_simplified[0])
    np.testing.assert_allclose(approx.num, [0.2])
    np.testing.assert_allclose(approx.den, [1, 2, 1, 0], atol=1e-9)
    # eps2/u1 = -a21 c12/(1+d22); the pole at p = 0 makes y1 diverge for a step u1
    e2 = e_u[1, 0]
    ref = -(ch3.A[1, 0] * ch3.c[0, 1]) / (1 + ch3.d[1, 1])
    for p in (0.3j, 1 + 2j):
        assert e2(p) == pytest.approx(ref(p), rel=1e-7)
    assert e_v.shape == (2, 2)


# ------------------------------------------------------ chapter IV example
@pytest.fixture(scope="module")
def ch4_plant():
    return TransferMatrix([[f([1], [1, 1]), f([0.2], [1, 1])],
                           [f([0.2], [1, 1]), f([-0.01, 1], [1, 1])]], ["d1", "d2"], ["y1", "y2"])


def test_chapter4_impossible_compensation_and_interchange(ch4_plant):
    r = design(ch4_plant, [1.0, 1.0])
    # 1/a11^-1 = (-.01p + .96)/((-.01p + 1)(p + 1)): one RHP pole at p = 100
    np.testing.assert_allclose(r.compensation_rhp_poles[0], [100.0])
    assert r.channel_plant[0].dc_gain() == pytest.approx(0.96)
    # no constant c11 stabilizes channel 1 (Nyquist needs one CCW encirclement)
    for k in np.concatenate([-np.logspace(-3, 4, 15), np.logspace(-3, 4, 15)]):
        roots = (k * r.channel_plant[0]).loop_roots()
        assert np.any(roots.real > 0), k
    # interchanging the inputs removes the RHP poles from both channels
    swap = next(o for o in r.interchange if o["order"] == [1, 0])
    assert [len(p) for p in swap["rhp_poles"]] == [0, 0]
    rs = design(ch4_plant, [-1.0, -1.0], input_order=[1, 0])
    # ERRATA: the factor printed "(.2)" is 5:  1/a'ii^-1 = -5 (-.01p + .96)/(p + 1)
    for g in rs.channel_plant:
        for p in (0.0, 1j, 3 + 4j):
            assert g(p) == pytest.approx(-5 * (-0.01 * p + 0.96) / (p + 1), rel=1e-9)
    assert rs.inputs == ["d2", "d1"]
    # constant c_ii make c21 = .05 (p - 100) c11 improper: a typed error, no realization
    assert rs.improper == [(1, 0, -1)]
    assert rs.characteristic_roots is None
    with pytest.raises(ImproperControllerError, match="c21"):
        rs.controller()
    # a fast lag on the c_ii makes it realizable and, with the right sign, stable
    lag = f([-1.0], [0.001, 1])
    ok = design(ch4_plant, [lag, lag], input_order=[1, 0])
    assert ok.stable
    np.testing.assert_allclose(np.sort(ok.characteristic_roots.real)[-1], -6.1385, rtol=1e-4)


# -------------------------------------------------------- F-86, chapter V
def test_f86_aircraft_matrix_from_appendix_ii(printed):
    ab = printed.a_bar
    den = factor_roots(P["den_common"])
    # print has 4-5 significant digits; the computed roots agree to 0.3 %
    for key, (i, j) in {"a11": (0, 0), "a12": (0, 1), "a21": (1, 0), "a22": (1, 1)}.items():
        e = ab[i, j]
        assert e.gain == pytest.approx(P[key]["gain"], rel=2e-3), key
        assert_roots_match(e.poles, den, 3e-3)
        # a12's "1.1" and a22's "7.65", "8.5" are 1.1 % off the recomputation
        # (ERRATA silent; |A|'s zeros carry a similar rounding): 1.5 % for those
        assert_roots_match(e.zeros, factor_roots(P[key]["num"]),
                           1.5e-2 if key in ("a12", "a22") else 3e-3)
    np.testing.assert_allclose(ab[1, 1].zeros.real, [-7.7362, 0.0071312, 8.4271], rtol=1e-4)


def test_f86_modes(printed):
    p = printed.a_bar[0, 0].poles
    sp = p[np.argmax(np.abs(p))]
    ph = p[np.argmin(np.abs(p))]
    assert 2 * np.pi / abs(sp) == pytest.approx(P["short_period"]["period_s"], abs=0.005)
    assert -sp.real / abs(sp) == pytest.approx(P["short_period"]["zeta"], abs=0.0015)
    assert 2 * np.pi / abs(ph) == pytest.approx(P["phugoid"]["period_s"], abs=0.5)
    # ERRATA: the printed phugoid damping .0842 does not follow from the data (about .05)
    assert -ph.real / abs(ph) == pytest.approx(0.0497, abs=5e-4)


def test_f86_det_A(printed):
    d = printed.det_A
    # print: .71 (D+7.74)(D-8.587) x (two quadratics ~ the aircraft's)
    #        / ((2D+1)(.2D+1)(.04D+1) den^2)
    form_gain = d.gain * 2.0 * 0.2 * 0.04
    assert form_gain == pytest.approx(P["det_A"]["gain"], rel=1e-2)
    assert_roots_match(d.zeros, P["det_A"]["zeros"], 1e-2)
    # exactly, |A| keeps the aircraft's characteristic polynomial once: the printed numerator
    # quadratics are its round-off copies (.0187/.0214 is not even close to .0156/.0245)
    assert_roots_match(d.poles, [*factor_roots(P["den_common"]), -0.5, -5.0, -25.0], 3e-3)


def test_f86_channel_open_loops_eqs_5_8_5_9(printed):
    y1 = printed.channel_plant[0].approx_cancel(0.1)     # Y_o1 / C11
    assert y1.gain * 2 * 0.2 == pytest.approx(P["Y_o1"]["gain"], rel=5e-3)
    assert_roots_match(y1.zeros, P["Y_o1"]["zeros"], 1e-2)
    assert_roots_match(y1.poles, P["Y_o1"]["poles"], 1e-2)
    y2 = printed.channel_plant[1]                         # exact already
    q = P["Y_o2"]["quadratic"]
    assert_roots_match(y2.poles, [*P["Y_o2"]["poles"], *np.roots(q)], 2e-3)
    assert_roots_match(y2.zeros, P["Y_o2"]["zeros"], 1e-2)
    bode = y2.gain * np.prod(-y2.zeros.real) / np.prod(-y2.poles[np.abs(y2.poles) > 0.1])
    bode *= np.prod(np.abs(y2.poles[np.abs(y2.poles) > 0.1])) / (25 * (1 / q[0]))
    assert abs(bode) == pytest.approx(P["Y_o2"]["bode_gain"], rel=5e-3)
    # the simplified Y_o carry the chosen c_ii
    assert printed.Y_o_simplified[0](0.3j) == pytest.approx(
        (printed.c_diag[0] * y1)(0.3j), rel=1e-9)


def test_f86_compensation_problem_and_interchange(printed):
    # "There are two poles in the right half p plane of Y_o1/C11 K" (.00717, 8.5); Y_o2 has .012
    assert_roots_match(printed.compensation_rhp_poles[0], [0.00717, 8.5], 1e-2)
    assert_roots_match(printed.compensation_rhp_poles[1], [0.012], 1e-2)
    # interchanging throttle and elevator fixes channel 1 but channel 2 gets ā12's zero at 150
    swap = next(o for o in printed.interchange if o["order"] == [1, 0])
    assert len(swap["rhp_poles"][0]) == 0
    assert_roots_match(swap["rhp_poles"][1], [150.0], 2e-3)


def test_f86_cross_feeds_eqs_5_11_5_13(printed):
    # eq 5-11 in the printed form  K (.711p+1)(.04p+1)(...)/((.1p+1)(p-.00717)(.1309p+1)(.1178p-1))
    c21 = printed.c_exact[1, 0]
    slow = c21.poles[np.abs(c21.poles) < 0.1][0].real
    k21 = c21.dc_gain() * (-slow)        # gain with (p - .00717) kept in root form
    assert k21 * -1 == pytest.approx(P["c21_gain_printed"], rel=3e-2)   # (.1178p-1)(0) = -1
    # eq 5-13: ERRATA, c12 gain about +31 (printed -2.045) in the printed form
    c12 = printed.c_exact[0, 1]
    slow = c12.poles[np.abs(c12.poles) < 0.1][0].real
    k12 = c12.dc_gain() * (-slow) / -1.0            # (.0067p - 1)(0) = -1
    assert k12 == pytest.approx(P["c12_gain_errata"], rel=2e-2)
    assert k12 / P["c12_gain_printed"] < 0


def test_f86_q2_channel_1_and_eq_5_18(printed):
    q2 = printed.q[(1, 0)]
    # q2 = -(.1178p - 1)/(.04p + 1) with the exact RHP zero of ā22
    assert q2.dc_gain() == pytest.approx(1.0)
    assert_roots_match(q2.zeros, [8.4271], 1e-4)
    assert_roots_match(q2.poles, [-25.0], 1e-9)
    # eq 5-12: c'21 = .00292 (...) / ((p - .00717)(.1p+1)(.1309p+1))
    c21 = printed.c[1, 0]
    assert c21.poles.size == 3 and c21.zeros.size == 3
    slow = c21.poles[np.abs(c21.poles) < 0.1][0].real
    assert c21.dc_gain() * (-slow) == pytest.approx(P["c21_edited_gain_printed"], rel=3e-2)
    # with q2, 1 + d'11 has no RHP zeros ("the velocity channel is now closed loop stable")
    assert np.all(printed.loop_roots[0].real < 0)
    # without q2 it has (Routh: "there are zeroes in the right half p plane")
    plain = f86_design(printed.c_diag[1], edits={})
    assert np.any(plain.loop_roots[0].real > 0)
    # eq 5-18: v_p/x2 = a12 c'21 / (1 + a11 c'11 + a12 c'21) (eq 5-17)
    one = 1 + printed.d[0, 0]
    den = np.real(np.poly(one.zeros))
    # print (with ERRATA's 49.1) was computed from rounded a_ij: 5 % on every coefficient
    np.testing.assert_allclose(den, P["eq_5_18_den"], rtol=5e-2)
    g = printed.A[0, 1] * printed.c[1, 0] / one
    assert g.dc_gain() == pytest.approx(1.0, abs=5e-3)      # "the static gain is unity"
    zeros = g.zeros
    # root-form numerator K (.711p+1)(p+1.1)(p-150)(.324p^2+.227p+1): K ~ -24.7 (ERRATA sign)
    t = [z for z in zeros if abs(z.imag) == 0 and abs(z) < 2 and abs(z + 1.41) > 0.1]
    big = [z for z in zeros if abs(z) > 100]
    K = g.dc_gain() * den[-1] / (np.real(t[0]) * -1 * np.real(big[0]) * -1)
    assert K == pytest.approx(P["eq_5_18_num_gain_errata"], rel=5e-2)


def test_f86_q2_reading_with_dot4_does_not_give_eq_5_18(printed):
    # ERRATA restores q2's "(4p + 1)" as (.4p + 1); then the p^8 coefficient of eq 5-18
    # would be about 26.6, not 49.1: eq 5-12 and 5-18 both need (.04p + 1) dropped instead.
    s, t = servo_transducer()
    edits = printed_edits()
    edits[(1, 0)] = CrossFeedEdit(drop_poles=(8.5,), factor=f([1], [0.4, 1]))
    r = design(f86_ss(), printed.c_diag, servo=s, transducer=t, edits=edits)
    den = np.real(np.poly((1 + r.d[0, 0]).zeros))
    assert den.size == 10
    assert den[1] == pytest.approx(26.6, abs=0.2)


def test_f86_printed_design_is_unstable(printed):
    # ERRATA: c22 = +7.5(1.2p+1)/(.02p+1) puts a root of 1 + Y_o2 near +4.4
    rhp = printed.Y_o_loop_roots[1][printed.Y_o_loop_roots[1].real > 0]
    assert rhp.size == 1 and rhp[0].real == pytest.approx(4.42, abs=0.05)
    assert printed.stable is False
    cl = printed.characteristic_roots
    rhp_cl = cl[cl.real > 0]
    assert rhp_cl.size == 1 and rhp_cl[0].real == pytest.approx(4.43, abs=0.05)
    # the characteristic equation (1+d'11)(1+d'22) - d'12 d'21 detects it
    d = printed.d
    ce = (1 + d[0, 0]) * (1 + d[1, 1]) - d[0, 1] * d[1, 0]
    for p in (0.1j, 1 + 1j, 5j):
        assert ce(p) == pytest.approx(printed.char_eq(p), rel=1e-6)
    assert np.any(printed.char_eq.zeros.real > 4)


def test_f86_corrected_design_is_stable(corrected):
    assert np.all(corrected.Y_o_loop_roots[1].real < 0)
    assert np.all(corrected.loop_roots[0].real < 0) and np.all(corrected.loop_roots[1].real < 0)
    assert np.all(corrected.char_eq.zeros.real < 0)
    assert corrected.stable is True
    cl = corrected.characteristic_roots
    assert np.max(cl.real) < -0.005
    # zeros of |I + D'| are closed-loop poles; the only extra one is the throttle servo's
    # -0.5, hidden by the (2p+1) of c'11
    zs = corrected.char_eq.zeros
    for z in zs:
        assert abs(nearest(cl, z) - z) <= 1e-5 * max(1, abs(z))
    extra = [r for r in cl if np.min(np.abs(zs - r)) > 1e-5 * max(1, abs(r))]
    assert len(extra) == 1 and extra[0] == pytest.approx(-0.5, abs=1e-6)
    # the lightly damped slow mode of Figs 12-13 (analog computer: .0244 cps, zeta .06-.07)
    slow = cl[(np.abs(cl) < 0.5) & (cl.imag > 0)]
    assert slow.size == 1
    assert abs(slow[0]) / (2 * np.pi) == pytest.approx(0.0244, rel=5e-2)
    assert 0.02 < -slow[0].real / abs(slow[0]) < 0.08


def test_f86_corrected_gain_range_matches_errata():
    # "only a negative gain (roughly between -2 and 0) stabilizes that loop"
    s, t = servo_transducer()
    base = design(f86_ss(), [1.0, 1.0], servo=s, transducer=t)
    g = base.channel_plant[1] * f([1.2, 1], [0.02, 1])
    def ok(k):
        return bool(np.all((k * g).loop_roots().real < 0))
    assert not ok(7.5) and not ok(0.5)
    assert ok(-0.1) and ok(-1.0) and ok(-1.9)
    assert not ok(-2.5)


def test_f86_realizations_and_interaction(corrected):
    C = corrected.controller()
    assert list(C.input_labels) == ["e_v_p", "e_theta_w"]
    assert list(C.output_labels) == ["dT", "de"]
    # minimal: column 1 (c'11, c'21) has McMillan degree 3, column 2 (c'12, c22) 4
    assert C.nstates == 7
    cl = corrected.closed_loop()
    assert list(cl.input_labels) == ["v_p_cmd", "theta_w_cmd"]
    assert list(cl.output_labels) == ["v_p", "theta_w"]
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(cl.A)),
                               np.sort_complex(corrected.characteristic_roots), rtol=1e-9)
    # 7 plant states (4 aircraft + 2 servos + 1 transducer) + 7 controller states
    assert cl.nstates == 14
    # interaction y1/x2 = d'12/|I+D'| (eq 4-20) vanishes at DC (q(0) = g1(0) = 1) and is
    # largest above the system's natural frequencies
    T = corrected.interaction
    ref = corrected.d[0, 1] / corrected.char_eq
    for p in (0.05j, 1j, 8j):
        assert T[0, 1](p) == pytest.approx(ref(p), rel=1e-5)
    assert abs(T[0, 1](1e-6j)) < 1e-3 * abs(T[0, 0](1e-6j))
    assert abs(T[1, 0](1e-6j)) < 1e-3 * abs(T[1, 1](1e-6j))
    assert abs(T[0, 1](0.01j)) < abs(T[0, 1](5j))


def test_f86_disturbance_errors(corrected):
    e_u, e_v = corrected.disturbance_errors()
    assert e_u.shape == (2, 4) and e_v.shape == (2, 2)
    assert e_u.inputs == ["u_c11", "u_c12", "u_c21", "u_c22"]
    cl = corrected.characteristic_roots
    for e in (e_u[0, 2], e_v[1, 0]):
        for r in e.poles:
            assert abs(nearest(cl, r) - r) <= 1e-4 * max(1, abs(r))
    # eq 3-3 at one frequency against direct matrix algebra
    p = 0.4j
    A = np.array([[corrected.A[i, j](p) for j in range(2)] for i in range(2)])
    C = np.array([[corrected.c[i, j](p) for j in range(2)] for i in range(2)])
    S = np.linalg.inv(np.eye(2) + A @ C)
    Cs = np.array([[0.0, 0.0], [corrected.c[1, 0](p), 0.0]])[:, [0]]
    want = -S @ A @ Cs
    assert e_u[0, 2](p) == pytest.approx(want[0, 0], rel=1e-6)
    assert e_u[1, 2](p) == pytest.approx(want[1, 0], rel=1e-6)


def test_result_plain_data_and_summary(corrected):
    d = corrected.to_dict()
    for key in ("a_bar", "det_A", "a_inv", "c", "d", "Y_o", "characteristic_roots", "stable",
                "q", "char_eq", "interaction", "compensation_rhp_poles", "interchange"):
        assert key in d
    json.dumps(d)
    assert d["stable"] is True
    assert d["q"]["q21"]["zeros"][0][0] == pytest.approx(8.4271, rel=1e-4)
    np.testing.assert_allclose(d["a_bar"][1][1]["num"], np.poly([-7.73621, 0.00713119,
                                                                 8.42711]) * 0.07, rtol=1e-4)
    text = corrected.summary()
    assert "c21" in text and "stable: True" in text and "|A| =" in text


# ---------------------------------------------------------------------- CLI
def test_cli_run_on_plant_file(tmp_path):
    sys = f86_ss()
    plant = plant_from_dict({
        "A": np.asarray(sys.A).tolist(), "B": np.asarray(sys.B).tolist(),
        "C": np.asarray(sys.C).tolist(), "states": DATA["states"],
        "inputs": DATA["inputs"], "outputs": DATA["outputs"]})
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    args = parser.parse_args([
        "--cii", "1", "1,0.5", "0.1,1", "--cii-leadlag", "2", "-0.5", "1.2", "0.02",
        "--servo", "1", "1", "2,1", "--servo", "2", "1", "0.04,1",
        "--transducer", "1", "1", "0.2,1",
        "--drop", "2", "1", "pole", "8.5", "--drop", "2", "1", "zero", "-25",
        "--drop", "1", "2", "zero", "150", "--drop", "1", "2", "pole", "-25",
        "--drop", "1", "2", "pole", "-50", "--png", str(tmp_path)])
    r = run(plant, args)
    assert r.stable is True
    ref = f86_design(C22_CORRECTED)
    np.testing.assert_allclose(np.sort_complex(r.characteristic_roots),
                               np.sort_complex(ref.characteristic_roots), rtol=1e-7)
    # controller magnitudes, step responses, sigma(S) and sigma(T) at input and output
    assert [Path(p).name for p in r.png_files] == [
        "bh_controller_magnitude.png", "bh_closed_loop_step.png", "bh_sigma_plant_input.png",
        "bh_sigma_plant_output.png"]
    assert all(Path(p).stat().st_size > 1000 for p in r.png_files)
    with pytest.raises(BoksenbomHoodError, match="no diagonal controller for channel"):
        run(plant, parser.parse_args(["--cii", "1", "1", "1"]))
    with pytest.raises(BoksenbomHoodError, match="comma-separated"):
        run(plant, parser.parse_args(["--cii", "1", "a", "1", "--cii", "2", "1", "1"]))


def test_transfer_matrix_plant_file_gives_the_same_closed_loop(corrected):
    # the plant given as a transfer matrix ("tf" plant file) instead of the state space
    ab = corrected.a_bar
    plant = plant_from_dict({
        "tf": [[{"num": list(ab[i, j].num), "den": list(ab[i, j].den)} for j in range(2)]
               for i in range(2)],
        "inputs": DATA["inputs"], "outputs": DATA["outputs"]})
    s, t = servo_transducer()
    r = design(plant, corrected.c_diag, servo=s, transducer=t, edits=printed_edits())
    assert r.plant().nstates == 7          # minimal realization of T A-bar S
    np.testing.assert_allclose(np.sort_complex(r.characteristic_roots),
                               np.sort_complex(corrected.characteristic_roots), rtol=1e-6)
    assert r.stable is True
