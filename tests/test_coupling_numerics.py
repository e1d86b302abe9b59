"""Coupling numerators of transfer-function and state-space plants against closed forms.

Every plant here is a k x k transfer matrix whose elements ``g_ij = n_ij / d_ij`` have
pairwise distinct poles, so its McMillan degree is the sum of the element orders and
``Delta = prod d_ij`` (monic d_ij).  Then, by hand, with no state space involved:

* ``N^{y_i}_{u_j} = Delta g_ij = n_ij prod_{(a, b) != (i, j)} d_ab``;
* ``N^{y}_{u} = Delta det P = sum_sigma sgn(sigma) prod_i n_{i sigma(i)}
  prod_{(a, b): b != sigma(a)} d_ab`` (for a 2x2: ``n11 n22 d12 d21 - n12 n21 d11 d22``).

The polynomial products are written out here (:func:`pmul`), so that nothing of
:mod:`flightsim.autopilots.coupling` or numpy's polynomial code is trusted.

Many cases have a rank-deficient high-frequency gain (``CB`` singular, as in
``test_coupling.py::test_transfer_function_plant``): det P then has a zero at infinity
of higher order than its elements, which is where AB08ND's rank decisions at its
default tolerance can be fooled by the rounding of the realization.
"""

from __future__ import annotations

import itertools

import control as ct
import numpy as np
import pytest
from flightsim.autopilots import coupling as cp
from flightsim.autopilots import pairing
from flightsim.autopilots import polynomial as poly
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

# ------------------------------------------------------------------ hand-written algebra


def pmul(a: list[float], b: list[float]) -> list[float]:
    """Product of two polynomials (descending coefficients), by the schoolbook rule."""
    out = [0.0] * (len(a) + len(b) - 1)
    for i, x in enumerate(a):
        for j, y in enumerate(b):
            out[i + j] += x * y
    return out


def padd(a: list[float], b: list[float]) -> list[float]:
    """Sum of two polynomials (descending coefficients)."""
    n = max(len(a), len(b))
    a = [0.0] * (n - len(a)) + list(a)
    b = [0.0] * (n - len(b)) + list(b)
    return [x + y for x, y in zip(a, b, strict=True)]


def from_roots(roots: list[float], gain: float = 1.0) -> list[float]:
    """``gain * prod (s - r)``."""
    out = [gain]
    for r in roots:
        out = pmul(out, [1.0, -r])
    return out


def peval(c: list[float], s: complex) -> complex:
    """Horner."""
    out = 0j
    for x in c:
        out = out * s + x
    return out


def strip(c: list[float]) -> list[float]:
    """Drop leading coefficients that are exactly zero (kept: one zero for the zero poly)."""
    k = 0
    while k < len(c) - 1 and c[k] == 0.0:
        k += 1
    return c[k:]


def perm_sign(p: tuple[int, ...]) -> int:
    return (-1) ** sum(1 for i, j in itertools.combinations(range(len(p)), 2) if p[i] > p[j])


def full_numerator(num, den) -> list[float]:
    """``Delta det P`` for distinct element poles (module docstring)."""
    k = len(num)
    out = [0.0]
    for sigma in itertools.permutations(range(k)):
        term = [float(perm_sign(sigma))]
        for a in range(k):
            term = pmul(term, num[a][sigma[a]])
            for b in range(k):
                if b != sigma[a]:
                    term = pmul(term, den[a][b])
        out = padd(out, term)
    return out


def element_numerator(num, den, i: int, j: int) -> list[float]:
    """``Delta g_ij``."""
    out = list(num[i][j])
    for a, b in itertools.product(range(len(num)), repeat=2):
        if (a, b) != (i, j):
            out = pmul(out, den[a][b])
    return out


def names(k: int) -> tuple[list[str], list[str]]:
    return [f"y{i + 1}" for i in range(k)], [f"u{j + 1}" for j in range(k)]


def tf_plant(num, den) -> ct.TransferFunction:
    ys, us = names(len(num))
    return ct.tf(num, den, inputs=us, outputs=ys)


def assert_polynomial(got: poly.Polynomial, want: list[float], radius: float, rel: float = 1e-8):
    """Same degree, same leading coefficient, same values on a circle around every root."""
    want = strip(want)
    scale = max(abs(x) for x in want)
    if scale == 0.0:
        assert got.degree == -1 and got.gain == 0.0
        return
    # the reference's own round-off: it is a sum of products of up to ~20 factors
    lead_tol = rel * scale / max(1.0, radius) ** (len(want) - 1)
    while len(want) > 1 and abs(want[0]) <= lead_tol:
        want = want[1:]
    assert got.degree == len(want) - 1, (got.degree, want, got.roots)
    assert got.gain == pytest.approx(want[0], rel=rel, abs=lead_tol)
    pts = radius * np.exp(2j * np.pi * (np.arange(12) + 0.3) / 12)
    ref = np.array([peval(want, s) for s in pts])
    val = np.array([got(s) for s in pts])
    assert np.max(np.abs(val - ref)) <= rel * np.max(np.abs(ref)), (val, ref)


def check_plant(sys, num, den, rel: float = 1e-8) -> cp.CouplingNumerators:
    """Every element numerator, the full numerator, Delta and det P against the closed forms."""
    k = len(num)
    ys, us = names(k)
    cn = cp.CouplingNumerators(sys)
    poles = [r for a in range(k) for b in range(k) for r in np.roots(den[a][b])]
    zeros = [r for a in range(k) for b in range(k) for r in np.roots(num[a][b])]
    radius = 1.0 + 2.0 * max([abs(r) for r in poles + zeros] + [1.0])
    delta = [1.0]
    for a, b in itertools.product(range(k), repeat=2):
        delta = pmul(delta, den[a][b])
    assert_polynomial(cn.delta, delta, radius, rel)
    for i, j in itertools.product(range(k), repeat=2):
        assert_polynomial(cn.numerator([ys[i]], [us[j]]), element_numerator(num, den, i, j),
                          radius, rel)
    full = full_numerator(num, den)
    assert_polynomial(cn.full(), full, radius, rel)
    # det P against the elements multiplied out at a few points, and the two forms agree
    det = cn.det_P()
    for s in (0.3 + 1.1j, -0.7 + 2.5j, 1.5 - 0.4j):
        g = np.array([[peval(num[a][b], s) / peval(den[a][b], s) for b in range(k)]
                      for a in range(k)])
        assert det(s) == pytest.approx(np.linalg.det(g), rel=1e-7)
    assert cn.check() < 1e-7
    return cn


# ------------------------------------------------------------------ explicit plants


def test_seed_plant_no_transmission_zeros():
    # the plant of test_coupling.py::test_transfer_function_plant: N^{y}_{u} = 2, while
    # AB08ND at its default tolerance finds a spurious "zero" near 1/eps in python-control's
    # realization (CB = [[1, 1], [1, 1]] is singular: infinite zeros of orders 1 and 3)
    num = [[[1.0], [1.0]], [[1.0], [1.0]]]
    den = [[[1.0, 1.0], [1.0, 2.0]], [[1.0, 3.0], [1.0, 4.0]]]
    cn = check_plant(tf_plant(num, den), num, den)
    assert full_numerator(num, den) == [0.0, 0.0, 2.0]
    assert cn.full().degree == 0 and cn.full().gain == pytest.approx(2.0, rel=1e-12)
    assert cn.det_P().zeros.size == 0
    # and the pairing analysis reports none (it printed "transmission zeros: 4.9237e+14")
    r = pairing.pairing_analysis(tf_plant(num, den))
    assert cp.transmission_zeros(tf_plant(num, den)).size == 0
    assert r.transmission_zeros.size == 0 and "transmission zeros: none" in r.summary()


# Orders 1 to 5 of the whole plant (sum of the element orders), with singular and
# regular high-frequency gains, non-minimum-phase zeros, unstable poles and feedthrough.
ORDER_CASES = {
    # 1st order: one dynamic element, the other three static
    "order1": ([[[2.0], [1.0]], [[0.5], [3.0]]],
               [[[1.0, 2.0], [1.0]], [[1.0], [1.0]]]),
    # 2nd order, diagonal: det P of relative degree 2
    "order2": ([[[1.0], [0.0]], [[0.0], [-3.0]]],
               [[[1.0, 1.0], [1.0]], [[1.0], [1.0, 5.0]]]),
    # 3rd order, an RHP pole, feedthrough in y2/u2
    "order3": ([[[1.0], [2.0]], [[0.5], [1.0]]],
               [[[1.0, -0.5], [1.0, 2.0]], [[1.0, 3.0], [1.0]]]),
    # 4th order, all four elements first order with CB = [[2, 1], [4, 2]] (rank 1)
    "order4": ([[[2.0], [1.0]], [[4.0], [2.0]]],
               [[[1.0, 0.5], [1.0, 1.5]], [[1.0, 2.5], [1.0, 6.0]]]),
    # 5th order, a non-minimum-phase element zero, a biproper element (feedthrough)
    "order5": ([[[1.0, -2.0], [1.0]], [[3.0, 1.0], [0.4]]],
               [[[1.0, 3.0, 2.0], [1.0, 4.0]], [[1.0, 5.0], [1.0, 7.0]]]),
}


# 2x2 plants of four first-order elements with a rank-1 residue matrix for which
# AB08ND at its default tolerance, on python-control's realization, found a "finite"
# zero of 2e14 to 5e14 (numpy 2.4.6 / scipy 1.17.1 / slycot 0.7.1 / control 0.10.2;
# 70 of the 1440 such plants with poles in -1..-6 and these residues did).
MISRANKED = [
    ((1, 2, 3, 4), (1, 1, 1, 1)), ((1, 2, 3, 4), (1, -1, -1, 1)), ((1, 2, 4, 5), (2, 1, 4, 2)),
    ((1, 3, 2, 4), (2, 1, 4, 2)), ((2, 1, 5, 4), (1, 2, 1, 2)), ((2, 3, 4, 5), (1, 1, 1, 1)),
    ((3, 1, 4, 2), (1, 2, 1, 2)), ((3, 4, 5, 6), (1, 2, 1, 2)),
]


@pytest.mark.parametrize(("poles", "res"), MISRANKED)
def test_first_order_plants_with_singular_cb(poles, res):
    num = [[[float(res[0])], [float(res[1])]], [[float(res[2])], [float(res[3])]]]
    den = [[[1.0, float(poles[0])], [1.0, float(poles[1])]],
           [[1.0, float(poles[2])], [1.0, float(poles[3])]]]
    cn = check_plant(tf_plant(num, den), num, den)
    # n11 n22 d12 d21 - n12 n21 d11 d22 with n11 n22 = n12 n21: degree 1 at most
    assert cn.full().degree <= 1


@pytest.mark.parametrize("name", sorted(ORDER_CASES))
def test_tf_plants_of_order_1_to_5(name):
    num, den = ORDER_CASES[name]
    cn = check_plant(tf_plant(num, den), num, den)
    n = sum(len(d) - 1 for row in den for d in row)
    assert cn.sys.nstates == n == int(name[-1])


@pytest.mark.parametrize("gap", [1e-2, 1e-3, 1e-4, 1e-5])
def test_near_pole_zero_cancellation(gap):
    # g11 has a zero at -1 and a pole at -(1 + gap): the mode is almost unobservable
    # from y1/u1, but it is a pole of g11 and the zero is not one of any other element.
    p = -(1.0 + gap)
    num = [[[1.0, 1.0], [1.0]], [[2.0], [1.0, 3.0]]]
    den = [[from_roots([p, -2.0]), from_roots([-4.0])],
           [from_roots([-5.0]), from_roots([-6.0, -0.5])]]
    cn = check_plant(tf_plant(num, den), num, den, rel=1e-7)
    n11 = cn.numerator(["y1"], ["u1"])
    # the zero at -1 stays distinct from the pole at -(1 + gap), to far better than gap
    assert np.min(np.abs(n11.roots + 1.0)) <= 1e-3 * gap
    assert np.min(np.abs(cn.delta.roots - p)) <= 1e-3 * gap
    el = cn.element("y1", "u1").reduced()
    # Delta's other poles cancel exactly; the near pair does not (gap > ROOT_TOL)
    assert el.zeros.size == 1 and el.poles.size == 2


def test_near_cancellation_across_elements_in_det_P():
    # det P = g11 g22 - g12 g21 with g11 = 1/(s+1.0001), g22 = (s+1)/(s+2) and a weak
    # coupling g12 g21 = 1e-4 / ((s+3)(s+4)): the zeros of N^{y}_{u} sit 1e-4 from the
    # poles -3 and -4 (and 2e-9 from -1, 1e-4 from the pole -1.0001); none cancels.
    num = [[[1.0], [1e-2]], [[1e-2], [1.0, 1.0]]]
    den = [[from_roots([-1.0001]), from_roots([-3.0])],
           [from_roots([-4.0]), from_roots([-2.0])]]
    cn = check_plant(tf_plant(num, den), num, den, rel=1e-7)
    z = cn.full().roots
    want = np.roots(full_numerator(num, den))
    assert np.sort_complex(z) == pytest.approx(np.sort_complex(want), rel=1e-6, abs=1e-9)


def test_3x3_tf_plant_with_singular_high_frequency_gain():
    # all nine elements first order; their residues form a rank-1 matrix.  AB08ND's
    # default finds a "finite" pair at -2 +- 5.0e6j (a mis-ranked infinite zero of
    # order 2) and even 1e-14 does; 1e-13 finds the exact structure, no finite zero.
    r = np.outer([1.0, 2.0, -1.0], [1.0, 0.5, 3.0])
    poles = [-0.5, -1.0, -1.5, -2.0, -2.5, -3.0, -3.5, -4.0, -4.5]
    num = [[[float(r[a, b])] for b in range(3)] for a in range(3)]
    den = [[from_roots([poles[3 * a + b]]) for b in range(3)] for a in range(3)]
    check_plant(tf_plant(num, den), num, den, rel=1e-7)


# ------------------------------------------------------------------ state-space plants


def ss_from_elements(poles, residues, feedthrough, rng=None):
    """A minimal realization of ``g_ij = r_ij / (s - p_ij) + d_ij``, one state per element.

    With ``rng``, a random orthogonal change of state coordinates is applied, which
    leaves rounding of a few eps where the exact entries are zero (as python-control's
    tf2ss does).
    """
    k = len(poles)
    n = k * k
    A = np.diag([float(poles[a][b]) for a in range(k) for b in range(k)])
    B = np.zeros((n, k))
    C = np.zeros((k, n))
    for a, b in itertools.product(range(k), repeat=2):
        x = a * k + b
        B[x, b] = 1.0
        C[a, x] = residues[a][b]
    if rng is not None:
        Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
        A, B, C = Q.T @ A @ Q, Q.T @ B, C @ Q
    ys, us = names(k)
    return ct.ss(A, B, C, np.asarray(feedthrough, dtype=float), inputs=us, outputs=ys)


def elements_as_polys(poles, residues, feedthrough):
    k = len(poles)
    den = [[[1.0, -float(poles[a][b])] for b in range(k)] for a in range(k)]
    num = [[padd([float(residues[a][b])], pmul([float(feedthrough[a][b])], den[a][b]))
            for b in range(k)] for a in range(k)]
    return num, den


@pytest.mark.parametrize("rotate", [False, True])
@pytest.mark.parametrize("case", ["singular_cb", "regular_cb", "feedthrough"])
def test_state_space_plants(case, rotate):
    poles = [[-1.0, -2.0], [-3.0, -4.0]]
    residues = {"singular_cb": [[1.0, 1.0], [1.0, 1.0]],
                "regular_cb": [[1.0, 2.0], [-1.0, 0.5]],
                "feedthrough": [[1.0, 1.0], [1.0, 1.0]]}[case]
    D = [[0.5, 0.0], [0.0, -0.25]] if case == "feedthrough" else [[0.0, 0.0], [0.0, 0.0]]
    sys = ss_from_elements(poles, residues, D, np.random.default_rng(7) if rotate else None)
    num, den = elements_as_polys(poles, residues, D)
    check_plant(sys, num, den)


# ------------------------------------------------------------------ generated plants

# Small integers: exact data is what makes the staircase meet exactly-zero pivots that
# the realization's rounding turns into eps-sized ones (about 5 % of the 2x2 first-order
# plants with poles in -1..-6 and a rank-1 residue matrix fail at AB08ND's default
# tolerance; see test_seed_plant_no_transmission_zeros).
_POLE_POOL = [-1.0, -2.0, -3.0, -4.0, -5.0, -6.0, -7.0, -8.0, 1.0, 2.0, -0.5, -2.5]
_LEADS = [1.0, 2.0, -1.0, 3.0, 0.5]


def _rank_one_or_full(draw):
    u = draw(st.lists(st.sampled_from(_LEADS), min_size=4, max_size=4))
    if draw(st.booleans()):
        return [[u[0] * u[2], u[0] * u[3]], [u[1] * u[2], u[1] * u[3]]]
    return [[u[0], u[1]], [u[2], u[3]]]


@st.composite
def tf_plants(draw):
    """2x2 plants of order 1 to 6 with distinct element poles, often a singular CB."""
    orders = draw(st.lists(st.sampled_from([1, 1, 1, 0, 2]), min_size=4, max_size=4)
                  .filter(lambda o: 1 <= sum(o) <= 6))
    pool = draw(st.permutations(_POLE_POOL))
    lead = _rank_one_or_full(draw)
    num, den, used = [[None, None], [None, None]], [[None, None], [None, None]], 0
    for x, (a, b) in enumerate(itertools.product(range(2), repeat=2)):
        p = pool[used:used + orders[x]]
        used += orders[x]
        den[a][b] = from_roots(p)
        if orders[x] == 0:
            num[a][b] = [lead[a][b]]
        else:  # relative degree 1: numerator lead * prod(s - z), z away from every pole
            nz = orders[x] - 1
            zs = draw(st.lists(st.sampled_from([-1.5, -3.5, 0.75, 3.0]), min_size=nz,
                               max_size=nz, unique=True))
            num[a][b] = from_roots(zs, lead[a][b])
    return num, den


@settings(derandomize=True, max_examples=150, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(tf_plants())
def test_generated_tf_plants(plant):
    num, den = plant
    check_plant(tf_plant(num, den), num, den, rel=1e-7)


@settings(derandomize=True, max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.permutations(_POLE_POOL), st.data(), st.integers(0, 2**16))
def test_generated_rotated_state_space_plants(pool, data, seed):
    res = _rank_one_or_full(data.draw)
    poles = [[pool[0], pool[1]], [pool[2], pool[3]]]
    D = np.zeros((2, 2))
    sys = ss_from_elements(poles, res, D, np.random.default_rng(seed))
    num, den = elements_as_polys(poles, res, D)
    check_plant(sys, num, den, rel=1e-7)


# ------------------------------------------------------------------ still refused


def test_genuinely_ill_conditioned_system_is_refused():
    # The seed plant with g11 = (1 + delta)/(s + 1): by hand N^{y}_{u} =
    # (1 + delta)(s + 2)(s + 3) - (s + 1)(s + 4) = delta s^2 + 5 delta s + 2 + 6 delta,
    # zeros near -2.5 +- j sqrt(2/delta) (2e5 rad/s for delta = 5e-11, the middle of the
    # range 1.5e-11 .. 1.5e-10 refused here on both realizations).  Checking them needs the
    # Rosenbrock determinant at twice that radius, where LU does not give it to 1e-6; and
    # delta is well above the coarsest rank tolerance (1e-12), so none may move them to
    # infinity.  The error type and message are those of before.  (At
    # delta <= 1e-11 the zeros come within RANK_TOLS and are taken as infinite: their
    # factors are 1 to 4e-10 on the circle where the determinant is checked.)
    delta = 5e-11
    poles = [[-1.0, -2.0], [-3.0, -4.0]]
    for rotate in (None, np.random.default_rng(5)):
        bad = ss_from_elements(poles, [[1.0 + delta, 1.0], [1.0, 1.0]], np.zeros((2, 2)),
                               rotate)
        with pytest.raises(cp.CouplingError, match="do not account for the Rosenbrock"):
            cp.CouplingNumerators(bad).full()
    # a larger delta puts the zeros where they can be checked: they are found
    res = [[1.0 + 1e-6, 1.0], [1.0, 1.0]]
    num, den = elements_as_polys(poles, res, np.zeros((2, 2)))
    assert strip(full_numerator(num, den)) == pytest.approx([1e-6, 5e-6, 2.0 + 6e-6], abs=1e-15)
    cn = check_plant(ss_from_elements(poles, res, np.zeros((2, 2))), num, den, rel=1e-7)
    assert cn.full().degree == 2
