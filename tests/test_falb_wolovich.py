"""Decoupling by state feedback (Falb-Wolovich, Gilbert): X-15 of Parashar and property tests.

Reference numbers are Parashar (1981), "Synthesis of Decoupling and Stabilising
Controller for Aircraft Lateral Dynamics" (IIT Kanpur M.Tech thesis, seed 002), section 4.2,
as corrected by the errata the package ships (autopilots/data/errata.toml); each test says
which print it checks and why its tolerance is what it is.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import control as ct
import numpy as np
import pytest
from flightsim.autopilots.decouplability import DecouplingInputError, NotDecouplableError
from flightsim.autopilots.falb_wolovich import NotStablyDecouplableError, design
from flightsim.autopilots.falb_wolovich_command import add_arguments, parse_poles, run
from flightsim.autopilots.gilbert import gilbert_structure
from flightsim.autopilots.plant import load_plant
from hypothesis import assume, given, settings
from hypothesis import strategies as st

DATA = Path(__file__).parents[1] / "autopilots" / "data" / "plants" / "x15_parashar.toml"

# Section 4.2: the chosen roots. sigma_11 = -0.7276, sigma_12 = -0.0239778 (eq 4.3) are
# exactly (s + 0.0346)(s + 0.693); the "-0.0346226" eigenvalue printed later belongs to
# the thesis's perturbed F (ERRATA), not to the chosen roots.
X15_POLES = {"phi": [-0.0346, -0.693], "beta": [-0.346 + 3.14j, -0.346 - 3.14j]}
X15_SIGMA = {"phi": [-0.7276, -0.0239778], "beta": [-0.692, -9.979316]}
# Section 4.2, iv): the printed F and G (lambda_1 = lambda_2 = 1).
F_PRINT = np.array(
    [
        [3.3548126, -0.0019437, 0.0145368, -0.3781974],
        [-1.5779528, 0.0018741, 0.0199584, 0.1890622],
    ]
)
G_PRINT = np.array([[0.16556, -0.56069], [-0.12020, 0.28035]])


@pytest.fixture(scope="module")
def x15():
    return load_plant(DATA)


@pytest.fixture(scope="module")
def x15_design(x15):
    return design(x15, X15_POLES)


# ------------------------------------------------------------------------------ helpers


def freq_response(A, B, C, F, G, w):
    n = A.shape[0]
    Acl, Bcl = A + B @ F, B @ G
    return np.array([C @ np.linalg.solve(1j * wk * np.eye(n) - Acl, Bcl) for wk in w])


W_GRID = np.concatenate([[0.0], np.logspace(-2, 2, 41)])


def offdiag_ratio(H):
    """Peak off-diagonal gain over the smallest diagonal peak gain, on the grid."""
    m = H.shape[1]
    diag = min(np.max(np.abs(H[:, i, i])) for i in range(m))
    off = max((np.max(np.abs(H[:, i, j])) for i in range(m) for j in range(m) if i != j),
              default=0.0)
    return off / diag


def match_error(a, b):
    from scipy.optimize import linear_sum_assignment

    a, b = np.asarray(a, complex), np.asarray(b, complex)
    assert a.shape == b.shape
    if a.size == 0:
        return 0.0
    cost = np.abs(a[:, None] - b[None, :]) / np.maximum(1.0, np.abs(a[:, None]))
    r, c = linear_sum_assignment(cost)
    return cost[r, c].max()


def real_block(roots, rng):
    """A real matrix with exactly the given (conjugate-closed) eigenvalues."""
    roots = list(roots)
    k = len(roots)
    M = np.zeros((k, k))
    i = 0
    for z in roots:
        if z.imag < 0:
            continue
        if z.imag > 0:
            M[i : i + 2, i : i + 2] = [[z.real, z.imag], [-z.imag, z.real]]
            i += 2
        else:
            M[i, i] = z.real
            i += 1
    S = rng.normal(size=(k, k)) + 3 * np.eye(k)
    return np.linalg.solve(S, M @ S)


def cd_system(rng, d, zeros, coupled, unc):
    """A system built from a canonical decoupled form, then scrambled.

    The CD form (Parashar's Definition 4) has channel i with relative degree d[i] and
    zeros ``zeros[i]``, a coupled block with eigenvalues ``coupled`` and an
    uncontrollable block with eigenvalues ``unc``. It is scrambled by a random state
    feedback, input transformation and similarity, which leave all these invariant.
    """
    m = len(d)
    p = [d[i] + 1 + len(zeros[i]) for i in range(m)]
    pc, pu = len(coupled), len(unc)
    ps = sum(p)
    nc = ps + pc
    n = nc + pu
    A, B, C = np.zeros((n, n)), np.zeros((n, m)), np.zeros((m, n))
    s0 = 0
    for i in range(m):
        r = len(zeros[i])
        for k in range(d[i]):
            A[s0 + k, s0 + k + 1] = 1.0
        if r:
            A[s0 + d[i] + 1 : s0 + p[i], s0 : s0 + d[i] + 1] = rng.normal(size=(r, d[i] + 1))
            A[s0 + d[i] + 1 : s0 + p[i], s0 + d[i] + 1 : s0 + p[i]] = real_block(zeros[i], rng)
        A[s0 : s0 + p[i], nc:] = rng.normal(size=(p[i], pu))
        B[s0 + d[i], i] = 1.0
        B[s0 + d[i] + 1 : s0 + p[i], i] = rng.normal(size=r)
        C[i, s0] = 1.0
        C[i, nc:] = rng.normal(size=pu)
        s0 += p[i]
    A[ps:nc, :ps] = rng.normal(size=(pc, ps))
    A[ps:nc, ps:nc] = real_block(coupled, rng)
    A[ps:nc, nc:] = rng.normal(size=(pc, pu))
    B[ps:nc] = rng.normal(size=(pc, m))
    A[nc:, nc:] = real_block(unc, rng)
    T = np.linalg.qr(rng.normal(size=(n, n)))[0] @ np.diag(rng.uniform(0.5, 2.0, n))
    K = rng.normal(size=(m, n))
    M = rng.normal(size=(m, m)) + 2.0 * np.eye(m)
    return (
        np.linalg.solve(T, (A + B @ K) @ T),
        np.linalg.solve(T, B @ M),
        C @ T,
    )


# Pools of distinct roots: assigned poles, channel zeros and fixed modes never coincide,
# so that every eigenvalue is simple and well conditioned.
POLE_POOL = [-1.0 - 0.5 * k for k in range(16)]
PAIR_POOL = [-0.8 + 1.2j, -1.3 + 0.6j, -2.2 + 2.0j]
ZERO_CHOICES = [[], [-0.35], [-0.9 + 1.1j, -0.9 - 1.1j], [-1.7, -2.7]]
COUPLED_CHOICES = [[], [-0.25], [-0.25, -0.45]]
UNC_CHOICES = [[], [-3.3], [-0.6 + 0.8j, -0.6 - 0.8j]]


class RootSupply:
    """Hands out distinct conjugate-closed root sets from the pools."""

    def __init__(self):
        self.reals = list(POLE_POOL)
        self.pairs = list(PAIR_POOL)

    def take(self, k):
        out = []
        while len(out) < k:
            if k - len(out) >= 2 and self.pairs and len(out) % 3 == 0:
                z = self.pairs.pop(0)
                out += [z, z.conjugate()]
            else:
                out.append(self.reals.pop(0))
        return out


# ----------------------------------------------------------------------- X-15 (Parashar)


def test_x15_relative_degrees_Dstar_Astar(x15):
    s = gilbert_structure(x15)
    assert s.d == (1, 1)  # Appendix D print-out, quoted in section 4.2 ii)
    # D* and A* recomputed by hand from the section 4.1 matrices (ERRATA B[3,0] = +1.0647776):
    # phi row: C1 A B = B[2]; beta row: A[0] B = 0.3490658 B[2] - B[3].
    assert np.allclose(s.Dstar[0], [-13.359888, -26.719776], atol=1e-12)
    assert np.allclose(
        s.Dstar[1],
        [0.3490658 * -13.359888 - 1.0647776, 0.3490658 * -26.719776 + 1.4374497],
        atol=1e-12,
    )
    assert np.allclose(s.Astar[0], [2.6719776, 0, 0, 0], atol=1e-12)
    a0 = np.array([-0.0176076, 0.005367, 0.3490658, -1.0])
    A = x15.sys.A
    assert np.allclose(s.Astar[1], a0 @ A, atol=1e-12)
    # Section 4.2 ii): p_1 = p_2 = 2, r_1..r_4 = 0, no fixed modes.
    assert s.p == (2, 2, 0, 0) and s.r == (0, 0, 0, 0)
    assert s.fixed_modes.size == 0 and s.stably_decouplable
    assert s.cd_residual < 1e-12


def test_x15_G_matches_print(x15_design):
    # G = D*^-1 printed to 5 decimals: tolerance half a unit of the last digit.
    assert np.max(np.abs(x15_design.G - G_PRINT)) <= 5e-6


def test_x15_integrator_law_and_sigma_J_match_print(x15):
    s = gilbert_structure(x15)
    # Constant terms of the printed generic F(sigma) are F0 = -D*^-1 A* (ERRATA: eq 3.13's
    # sign), printed to 5 decimals in the layout rows (F[0,0:2], F[1,0:2], F[0,2:4], F[1,2:4]).
    F0_print = np.array(
        [[-2.23266, -0.00005, -0.00044, 0.00987], [1.21633, 0.00003, 0.00022, -0.00494]]
    )
    assert np.max(np.abs(s.F0 - F0_print)) <= 5e-6
    # The printed sigma terms are products sigma_ik * J_k^i with eq 4.3's sigmas substituted
    # (ERRATA). The thesis formed them from the 5-decimal G, so the tolerance is
    # 5e-6 (1 + |sigma|).
    printed = {
        ("phi", 0): {(0, 2): -0.12046, (1, 2): 0.08746},
        ("phi", 1): {(0, 1): -0.00397, (1, 1): 0.00288},
        ("beta", 0): {(0, 0): -0.00683, (1, 0): 0.00342, (0, 1): 0.00208, (1, 1): -0.00104,
                      (0, 2): 0.13544, (1, 2): -0.06772, (0, 3): -0.38800, (1, 3): 0.19400},
        ("beta", 1): {(0, 0): 5.59530, (1, 0): -2.79770},
    }
    for c in s.channels:
        for k in range(c.p):
            sig = X15_SIGMA[c.output][k]
            prod = sig * c.J[k]
            want = np.zeros((2, 4))
            for (i, j), v in printed[(c.output, k)].items():
                want[i, j] = v
            assert np.max(np.abs(prod - want)) <= 5e-6 * (1 + abs(sig)), (c.output, k)
            assert np.all(c.pi == 0)  # r_i = 0: pi_ik = 0


def test_x15_F_exact_and_against_print(x15, x15_design):
    A, B, C = x15.sys.A, x15.sys.B, x15.sys.C
    F = x15_design.F
    # Exact law, derived independently: with y_i'' = v_i after F0, choose
    # v_i = sigma_i1 y_i' + sigma_i2 y_i + lambda_i w_i, i.e. rows sigma_i1 C_i A + sigma_i2 C_i.
    Dstar = np.array([C[i] @ A @ B for i in range(2)])
    Astar = np.array([C[i] @ A @ A for i in range(2)])
    K = np.array([X15_SIGMA[y][0] * C[i] @ A + X15_SIGMA[y][1] * C[i]
                  for i, y in enumerate(["phi", "beta"])])
    F_exact = np.linalg.solve(Dstar, K - Astar)
    assert np.max(np.abs(F - F_exact)) <= 1e-12 * np.max(np.abs(F_exact))
    for i, y in enumerate(["phi", "beta"]):
        assert np.allclose(x15_design.sigma[i], X15_SIGMA[y], atol=1e-12)
    # Against the print (ERRATA): agreement to 2e-3 overall, about 7e-5 everywhere but
    # F[0,0], which the print has about 1.04e-3 low.
    diff = F - F_PRINT
    assert np.max(np.abs(diff)) <= 2e-3
    rest = np.abs(diff).ravel()[1:]
    assert np.max(rest) <= 1e-4
    assert 0.9e-3 <= diff[0, 0] <= 1.2e-3


def test_x15_closed_loop_poles_and_diagonal(x15, x15_design):
    A, B, C = x15.sys.A, x15.sys.B, x15.sys.C
    want = [-0.0346, -0.693, -0.346 + 3.14j, -0.346 - 3.14j]
    eig = np.linalg.eigvals(A + B @ x15_design.F)
    assert match_error(eig, want) <= 1e-10
    assert match_error(x15_design.closed_loop_poles, want) <= 1e-14
    assert x15_design.closed_loop_stable
    H = freq_response(A, B, C, x15_design.F, x15_design.G, W_GRID)
    assert offdiag_ratio(H) <= 1e-10
    s = 1j * W_GRID
    assert np.allclose(H[:, 0, 0], 1 / (s**2 + 0.7276 * s + 0.0239778), rtol=1e-10, atol=0)
    assert np.allclose(H[:, 1, 1], 1 / (s**2 + 0.692 * s + 9.979316), rtol=1e-10, atol=0)
    tfs = x15_design.channel_tfs
    assert np.allclose(tfs["phi"].den[0][0], [1, 0.7276, 0.0239778], atol=1e-12)
    assert np.allclose(tfs["beta"].num[0][0], [1.0])


def test_x15_psi_from_sigmas_equals_roots(x15, x15_design):
    # Eq 4.3 gives the design as sigmas: psi_i = s^2 - sigma_i1 s - sigma_i2.
    psi = {y: [1.0, -sg[0], -sg[1]] for y, sg in X15_SIGMA.items()}
    r = design(x15, psi=psi)
    assert np.max(np.abs(r.F - x15_design.F)) <= 1e-12
    mixed = design(x15, {"beta": X15_POLES["beta"]}, psi={"phi": [2.0, 1.4552, 0.0479556]})
    assert np.max(np.abs(mixed.F - x15_design.F)) <= 1e-12  # psi is scaled to monic
    with pytest.raises(DecouplingInputError, match="both poles and psi"):
        design(x15, X15_POLES, psi=psi)


def test_x15_dc_gain_and_gain_options(x15):
    r = design(x15, X15_POLES, gain={"beta": 2.5}, dc_gain={"phi": 1.0})
    assert r.lam[0] == pytest.approx(0.0346 * 0.693, rel=1e-12)  # lambda = 1 * psi(0)
    assert r.lam[1] == 2.5
    cl = r.closed_loop()
    dc = cl.C @ np.linalg.solve(-cl.A, cl.B)
    assert dc[0, 0] == pytest.approx(1.0, rel=1e-10)
    assert dc[1, 1] == pytest.approx(2.5 / 9.979316, rel=1e-10)
    assert abs(dc[0, 1]) + abs(dc[1, 0]) <= 1e-12
    # G scales column by column with lambda (G = D*^-1 diag(lambda)).
    assert np.allclose(r.G, G_PRINT @ np.diag(r.lam), atol=5e-6 * 2.5)


def test_x15_integrator_decoupled_law(x15):
    r = design(x15)
    assert r.law == "integrator-decoupled"
    assert np.allclose(r.F, r.structure.F0) and np.allclose(r.G, r.structure.G0)
    # y_i = v_i / s^2: Markov parameters C (A+BF)^k B G = 0, I, 0, 0.
    Acl = x15.sys.A + x15.sys.B @ r.F
    M = [x15.sys.C @ np.linalg.matrix_power(Acl, k) @ x15.sys.B @ r.G for k in range(4)]
    assert np.allclose(M[0], 0, atol=1e-12) and np.allclose(M[1], np.eye(2), atol=1e-12)
    assert np.allclose(M[2], 0, atol=1e-10) and np.allclose(M[3], 0, atol=1e-10)
    assert not r.closed_loop_stable
    with pytest.raises(DecouplingInputError, match="pole at the origin"):
        design(x15, dc_gain={"phi": 1.0})


def test_x15_result_plain_data_and_systems(x15_design):
    d = json.loads(json.dumps(x15_design.to_dict()))
    for key in ("d", "Dstar", "Astar", "F", "G", "closed_loop_poles", "channel_tfs",
                "fixed_modes", "channel_zeros", "stably_decouplable"):
        assert key in d
    assert d["d"] == [1, 1]
    poles = sorted(tuple(z) for z in d["closed_loop_poles"])
    assert poles[0] == pytest.approx((-0.693, 0.0)) and len(poles[0]) == 2
    assert d["channel_tfs"]["beta"]["den"] == pytest.approx([1, 0.692, 9.979316])
    text = x15_design.summary()
    assert "d = [1, 1]" in text and "-0.0346" in text and "stable" in text
    k = x15_design.controller()
    assert k.nstates == 0
    assert list(k.input_labels) == ["phi_cmd", "beta_cmd", "beta", "phi", "p", "r"]
    assert list(k.output_labels) == ["aileron", "rudder"]
    assert np.array_equal(k.D, np.hstack([x15_design.G, x15_design.F]))
    cl = x15_design.closed_loop()
    assert list(cl.input_labels) == ["phi_cmd", "beta_cmd"]
    assert list(cl.output_labels) == ["phi", "beta"]
    assert list(cl.state_labels) == ["beta", "phi", "p", "r"]
    # Wiring the controller to the plant by names gives the same closed loop.
    import control as ct

    plant = ct.ss(x15_design.structure.A, x15_design.structure.B,
                  np.vstack([x15_design.structure.C, np.eye(4)]), 0,
                  inputs=["aileron", "rudder"], outputs=["phi", "beta", "beta_x", "phi_x", "p",
                                                         "r"], states=["s0", "s1", "s2", "s3"])
    k2 = ct.ss([], [], [], k.D, inputs=["phi_cmd", "beta_cmd", "beta_x", "phi_x", "p", "r"],
               outputs=["aileron", "rudder"])
    loop = ct.interconnect([plant, k2], inputs=["phi_cmd", "beta_cmd"], outputs=["phi", "beta"])
    w = np.array([0.0, 0.3, 3.0])
    h_loop, h_cl = loop.frequency_response(w).complex, cl.frequency_response(w).complex
    assert np.max(np.abs(h_loop - h_cl)) <= 1e-12 * np.max(np.abs(h_cl))


def test_x15_cli(tmp_path, x15):
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    args = parser.parse_args(
        ["--poles", "phi=-0.0346,-0.693", "--poles", "beta=-0.346+3.14j,-0.346-3.14j",
         "--dc-gain", "beta=1", "--png", str(tmp_path / "png")]
    )
    r = run(x15, args)
    assert r.lam[1] == pytest.approx(9.979316, rel=1e-12)
    assert np.allclose(r.F, design(x15, X15_POLES).F, atol=1e-14)
    # step and magnitude matrices, and sigma(S), sigma(T) at the plant input (issue 17)
    assert [Path(f).name for f in r.png_files] == [
        "falb_wolovich_step.png", "falb_wolovich_magnitude.png",
        "falb_wolovich_sigma_plant_input.png"]
    for f in r.png_files:
        assert Path(f).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    psi_args = parser.parse_args(["--psi", "phi=1,0.7276,0.0239778", "--psi",
                                  "beta=1,0.692,9.979316"])
    assert np.max(np.abs(run(x15, psi_args).F - r.F)) <= 1e-12
    for bad in (["--poles", "phi"], ["--poles", "phi=-1,x"], ["--gain", "phi=big"],
                ["--psi", "phi=1,a"]):
        with pytest.raises(DecouplingInputError):
            run(x15, parser.parse_args(bad))


def test_design_input_errors(x15):
    with pytest.raises(DecouplingInputError, match="conjugate"):
        design(x15, {"phi": [-1, -2], "beta": [-1 + 1j, -2 - 1j]})
    with pytest.raises(DecouplingInputError, match="missing.*beta"):
        design(x15, {"phi": [-1, -2]})
    with pytest.raises(DecouplingInputError, match="unknown output.*theta"):
        design(x15, {"phi": [-1, -2], "beta": [-1, -2], "theta": [-1]})
    with pytest.raises(DecouplingInputError, match="needs p_i = 2 poles"):
        design(x15, {"phi": [-1], "beta": [-1, -2]})
    with pytest.raises(DecouplingInputError, match="both a gain and a dc gain"):
        design(x15, X15_POLES, gain={"phi": 1}, dc_gain={"phi": 1})
    with pytest.raises(DecouplingInputError, match="non-zero"):
        design(x15, X15_POLES, gain={"phi": 0})
    A, B, C = x15.sys.A, x15.sys.B, x15.sys.C
    with pytest.raises(DecouplingInputError, match="as many inputs as outputs"):
        design((A, B, C[:1]))
    import control as ct

    with pytest.raises(DecouplingInputError, match="feedthrough"):
        design(ct.ss(A, B, C, np.eye(2)))
    with pytest.raises(DecouplingInputError, match="continuous-time"):
        design(ct.ss(A, B, C, 0, dt=0.1))
    assert parse_poles(["beta=-0.346+3.14j, -0.346-3.14j"]) == {
        "beta": [-0.346 + 3.14j, -0.346 - 3.14j]
    }


def test_transfer_matrix_plant_zeros_become_fixed_modes():
    # A 2x2 first-order tf plant (realised minimally by python-control): d = [0, 0], and
    # both transmission zeros are coupled fixed modes (no channel keeps one).
    from flightsim.autopilots.plant import plant_from_dict

    p = plant_from_dict({
        "inputs": ["u1", "u2"], "outputs": ["y1", "y2"],
        "tf": [[{"num": [1.0], "den": [1.0, 1.0]}, {"num": [0.5], "den": [1.0, 2.0]}],
               [{"num": [0.2], "den": [1.0, 3.0]}, {"num": [1.0], "den": [1.0, 1.5]}]],
    })
    r = design(p, {"y1": [-2.0], "y2": [-3.0]})
    s = r.structure
    assert s.d == (0, 0) and s.p == (1, 1, 2, 0)
    sys = p.as_ss()
    assert match_error(s.coupled_modes, sys.zeros()) <= 1e-9
    check_design(sys.A, sys.B, sys.C, r, require=_require)
    assert match_error(r.closed_loop_poles, np.concatenate([[-2, -3], sys.zeros()])) <= 1e-9


def test_weak_staircase_chain_is_recovered():
    # Found by hypothesis: the staircase of (A_c, B_others) for y2 meets singular values
    # down to ~1e-5 ||A||, which amplify rounding into a spurious direction at rtol = 1e-9;
    # the consistency checks catch it and the subspace tolerance ladder recovers the
    # exact structure.
    d, zeros, coupled = [1, 2, 2], [[-0.35], [-0.35], [-1.7, -2.7]], [-0.25, -0.45]
    A, B, C = cd_system(np.random.default_rng(52767986), d, zeros, coupled, [])
    s = gilbert_structure((A, B, C))
    assert s.p == (3, 4, 5, 2, 0) and s.subspace_rtol in (1e-9, 1e-8, 1e-7)
    for c, z in zip(s.channels, zeros, strict=True):
        assert match_error(c.zeros, z) <= 1e-6
    assert match_error(s.coupled_modes, coupled) <= 1e-6
    assert s.cd_residual <= 1e-12


# ------------------------------------------------------------------- non-decouplable


def test_not_decouplable_names_dependent_outputs():
    # Row beta of D* is twice row phi: C_beta A^1 B = 2 C_phi A^0 B (mixed relative degrees).
    rng = np.random.default_rng(3)
    n, m = 7, 3
    A, B = rng.normal(size=(n, n)), rng.normal(size=(n, m))
    C = rng.normal(size=(m, n))
    # w with w B = 0 and w A B = 2 C_0 B: 2m = 6 equations in n = 7 unknowns.
    M = np.hstack([B, A @ B])
    w = np.linalg.lstsq(M.T, np.concatenate([np.zeros(m), 2 * C[0] @ B]), rcond=None)[0]
    assert np.allclose(w @ M, np.concatenate([np.zeros(m), 2 * C[0] @ B]))
    C[2] = w
    import control as ct

    sys = ct.ss(A, B, C, 0, outputs=["phi", "theta", "beta"])
    with pytest.raises(NotDecouplableError, match="'phi', 'beta'") as exc:
        design(sys, {"phi": [-1], "theta": [-1], "beta": [-1, -2]})
    assert exc.value.outputs == ("phi", "beta") and exc.value.reason == "dependent-rows"
    assert "theta" not in str(exc.value).split("dependent")[0]


def test_not_decouplable_unreachable_output():
    rng = np.random.default_rng(4)
    A, B, C = cd_system(rng, [0, 0], [[], []], [], [-1.0, -2.0])
    # An output that sees only the uncontrollable part: C_2 in the left null space of
    # the controllability matrix.
    from flightsim.autopilots.subspaces import controllable_basis

    L1 = controllable_basis(A, B)
    c = rng.normal(size=A.shape[0])
    c = c - L1 @ (L1.T @ c)
    C = np.vstack([C[0], c])
    with pytest.raises(NotDecouplableError, match="'y1' are not affected by any input") as e:
        gilbert_structure((A, B, C))
    assert e.value.outputs == ("y1",) and e.value.reason == "unreachable-output"


# ----------------------------------------------------------------- property tests


@st.composite
def cd_specs(draw):
    m = draw(st.integers(1, 3))
    d = [draw(st.integers(0, 2)) for _ in range(m)]
    zeros = [draw(st.sampled_from(ZERO_CHOICES)) for _ in range(m)]
    coupled = draw(st.sampled_from(COUPLED_CHOICES)) if m >= 2 else []
    unc = draw(st.sampled_from(UNC_CHOICES))
    seed = draw(st.integers(0, 2**32 - 1))
    return d, zeros, coupled, unc, seed


def noise_floor(A, B, C, F, G, H):
    """Bound on the off-diagonal ratio that rounding alone can produce on the grid.

    An O(eps) relative perturbation of A + B F moves C (jwI - A - BF)^-1 B G by up to
    eps (||A|| + ||B|| ||F||) ||C R|| ||R B G||, R the resolvent. Over ~10^4 draws the
    achieved ratio stayed below 5 times this bound (median 1e-2 times), so a draw is
    judged against the 1e-10 criterion only when its bound is below 1e-11: the others
    cannot be decided in double precision by any algorithm.
    """
    n = A.shape[0]
    Acl, BG = A + B @ F, B @ G
    scale = np.linalg.norm(A, 2) + np.linalg.norm(B, 2) * np.linalg.norm(F, 2)
    worst = 0.0
    for wk in W_GRID:
        R = np.linalg.inv(1j * wk * np.eye(n) - Acl)
        worst = max(worst, np.linalg.norm(C @ R, 2) * np.linalg.norm(R @ BG, 2))
    diag = min(np.max(np.abs(H[:, i, i])) for i in range(H.shape[1]))
    return np.finfo(float).eps * scale * worst / diag


def assert_zeros_are_alpha_roots(A, B, C, s):
    """Invariant zeros (slycot's AB08ND via python-control) = roots of alpha_1..alpha_(m+2).

    With D* nonsingular the infinite zeros have orders d_i + 1, so the n - sum(d_i + 1)
    finite zeros are exactly the modes F0 makes unobservable: the channel zeros, the
    coupled fixed modes and the uncontrollable modes.
    """
    import control as ct

    ours = np.concatenate([*(c.zeros for c in s.channels), s.fixed_modes])
    assert match_error(ct.ss(A, B, C, 0).zeros(), ours) <= 1e-6


def _require(condition):
    """Outside a property test a draw cannot be discarded: the condition must simply hold."""
    assert condition


def check_design(A, B, C, r, require=assume):
    """The shared property: diagonal closed loop, channels lambda alpha/psi, poles assigned.

    ``require`` discards draws whose rounding floor exceeds the criterion (``assume`` in
    property tests); a deterministic test passes ``_require`` so the floor must hold.
    """
    H = freq_response(A, B, C, r.F, r.G, W_GRID)
    require(noise_floor(A, B, C, r.F, r.G, H) <= 1e-11)
    assert offdiag_ratio(H) <= 1e-10
    # Channel i is lambda_i alpha_i / psi_i; alpha_i's coefficients are conditioned by the
    # spread of its roots (a zero near |s| = 1e2 costs about eight digits), hence 1e-6.
    s = 1j * W_GRID
    for i, (num, den) in enumerate(zip(r.numerators, r.denominators, strict=True)):
        want = np.polyval(num, s) / np.polyval(den, s)
        assert np.max(np.abs(H[:, i, i] - want)) <= 1e-6 * np.max(np.abs(want))
    eig = np.linalg.eigvals(A + B @ r.F)
    assert match_error(eig, r.closed_loop_poles) <= 1e-6
    json.dumps(r.to_dict())  # the plain-data face is JSON-ready for any design


@settings(max_examples=40, deadline=None)
@given(cd_specs())
def test_property_constructed_systems(spec):
    d, zeros, coupled, unc, seed = spec
    rng = np.random.default_rng(seed)
    A, B, C = cd_system(rng, d, zeros, coupled, unc)
    s = gilbert_structure((A, B, C))
    # Gilbert's indices and polynomials are recovered from the scrambled system.
    assert s.d == tuple(d)
    assert s.r == tuple(len(z) for z in zeros) + (len(coupled), len(unc))
    for c, z in zip(s.channels, zeros, strict=True):
        assert match_error(c.zeros, z) <= 1e-6
    assert match_error(s.coupled_modes, coupled) <= 1e-6
    assert match_error(s.uncontrollable_modes, unc) <= 1e-6
    assert_zeros_are_alpha_roots(A, B, C, s)
    assert s.stably_decouplable and s.minimum_phase_decouplable
    supply = RootSupply()
    poles, lam = {}, {}
    for i, c in enumerate(s.channels):
        k = c.p if (i % 2 == 0 or c.r == 0) else c.d + 1  # keep or cancel the zeros
        poles[c.output] = supply.take(k)
        lam[c.output] = 0.5 + i
    r = design((A, B, C), poles, gain=lam)
    check_design(A, B, C, r)
    assert r.closed_loop_stable
    for i, c in enumerate(s.channels):
        assert r.zeros_cancelled[i] == (len(poles[c.output]) < c.p)
        assert r.numerators[i][0] == pytest.approx(lam[c.output])
    # Gilbert's eq 3.15 with the J matrices gives the same F.
    F = s.F0 + sum((sg - c.pi[k]) * c.J[k] for c, sig in zip(s.channels, r.sigma, strict=True)
                   for k, sg in enumerate(sig))
    assert np.allclose(F, r.F, rtol=1e-9, atol=1e-9 * np.max(np.abs(r.F)))
    # Any F^u leaves the closed loop decoupled with the same channels.
    if s.Fu_basis:
        F2, G2 = s.law(r.sigma, r.lam, rng.normal(size=len(s.Fu_basis)))
        H2 = freq_response(A, B, C, F2, G2, W_GRID)
        assert offdiag_ratio(H2) <= 1e-10


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 3), st.integers(0, 3), st.integers(0, 2**32 - 1))
def test_property_generic_random_systems(m, extra, seed):
    rng = np.random.default_rng(seed)
    n = m + extra
    A, B, C = rng.normal(size=(n, n)), rng.normal(size=(n, m)), rng.normal(size=(m, n))
    s = gilbert_structure((A, B, C))
    # Well-posed draws only: D* well conditioned, and no row C_i A^d_i B nearly zero
    # relative to ||C_i A^d_i|| ||B|| (a near-miss of a higher relative degree puts a
    # zero near infinity and makes alpha_i, and every pole placement, ill conditioned).
    assume(np.linalg.cond(s.Dstar) < 1e3)
    for i, di in enumerate(s.d):
        row = C[i] @ np.linalg.matrix_power(A, di)
        assume(np.linalg.norm(s.Dstar[i]) > 1e-2 * np.linalg.norm(row) * np.linalg.norm(B, 2))
    # Fixed modes away from the imaginary axis keep the frequency-grid check meaningful.
    assume(all(abs(z.real) > 0.05 for z in s.fixed_modes))
    assert_zeros_are_alpha_roots(A, B, C, s)
    supply = RootSupply()
    poles = {c.output: supply.take(c.p) for c in s.channels}
    assigned = np.concatenate([np.asarray(v) for v in poles.values()])
    assume(all(np.min(np.abs(assigned - f)) > 0.05 for f in s.fixed_modes))
    r = design((A, B, C), poles, allow_unstable=True)
    check_design(A, B, C, r)
    assert r.closed_loop_stable == s.stably_decouplable


@settings(max_examples=40, deadline=None)
@given(st.integers(2, 4), st.integers(1, 3), st.integers(0, 2**32 - 1))
def test_property_non_decouplable(m, extra, seed):
    rng = np.random.default_rng(seed)
    n = m + extra
    A, B, C = rng.normal(size=(n, n)), rng.normal(size=(n, m)), rng.normal(size=(m, n))
    i, j = rng.choice(m, size=2, replace=False)
    # C_j = a C_i + w with w B = 0 keeps d_j = d_i = 0 and makes D* rows i, j dependent.
    N = np.linalg.svd(B.T)[2][m:]  # rows spanning the left null space of B
    C[j] = 1.7 * C[i] + rng.normal(size=N.shape[0]) @ N
    with pytest.raises(NotDecouplableError) as exc:
        gilbert_structure((A, B, C))
    assert set(exc.value.outputs) == {f"y{i}", f"y{j}"}
    assert f"'y{i}'" in str(exc.value) and f"'y{j}'" in str(exc.value)


@settings(max_examples=40, deadline=None)
@given(cd_specs(), st.sampled_from(["coupled", "uncontrollable", "zero"]), st.floats(0.2, 3.0))
def test_property_right_half_plane(spec, where, a):
    d, zeros, coupled, unc, seed = spec
    m = len(d)
    if where == "coupled":
        assume(m >= 2)
        coupled = [a]
    elif where == "uncontrollable":
        unc = [a]
    else:
        zeros = [[a]] + zeros[1:]
    rng = np.random.default_rng(seed)
    A, B, C = cd_system(rng, d, zeros, coupled, unc)
    s = gilbert_structure((A, B, C))
    supply = RootSupply()
    full = {c.output: supply.take(c.p) for c in s.channels}
    if where == "zero":
        # A right-half-plane zero stays in channel 0: stable decoupling keeps it visible,
        # cancelling it is refused.
        assert s.stably_decouplable and not s.minimum_phase_decouplable
        y0 = s.channels[0].output
        assert match_error(s.unstable_channel_zeros()[y0], [a]) <= 1e-6
        assert "right-half-plane zero" in s.stability_explanation()
        cancel = dict(full)
        cancel[y0] = supply.take(d[0] + 1)
        with pytest.raises(NotStablyDecouplableError, match="cancelling") as exc:
            design((A, B, C), cancel)
        assert match_error(exc.value.zeros[y0], [a]) <= 1e-6
        hidden = design((A, B, C), cancel, allow_unstable=True)
        assert not hidden.closed_loop_stable and hidden.zeros_cancelled[0]
        assert np.min(np.abs(np.linalg.eigvals(A + B @ hidden.F) - a)) <= 1e-6 * (1 + a)
        r = design((A, B, C), full)
        assert r.closed_loop_stable
        assert match_error(np.roots(r.numerators[0]), [a]) <= 1e-6
        check_design(A, B, C, r)
    else:
        assert not s.stably_decouplable and not s.minimum_phase_decouplable
        assert match_error(s.unstable_fixed_modes, [a]) <= 1e-6
        assert f"{where} " in s.stability_explanation()
        with pytest.raises(NotStablyDecouplableError, match="impossible") as exc:
            design((A, B, C), full)
        assert match_error(exc.value.modes, [a]) <= 1e-6
        r = design((A, B, C), full, allow_unstable=True)
        assert not r.closed_loop_stable
        check_design(A, B, C, r)


def test_dc_gain_on_a_channel_with_a_zero_closed_form():
    """A coupled plant whose y1 channel keeps a zero: y1 = 2 x1 + x2 on x1' = x2,
    x2' = -x1 - x2 + u1 + 0.5 u2 has the zero s = -2 (numerator s + 2, relative degree 1), and
    y2 = x3 on x3' = -x3 + 0.3 u1 + u2 has none. Kept in the channel with poles -3, -4, the
    channel is lambda (s + 2) / ((s + 3)(s + 4)): dc gain 1 needs lambda = 12 / 2 = 6 (and
    lambda = 5 for 1 / (s + 5)). The closed loop's dc gain is then the identity, computed here
    from A + B F, B G and C (not from the design's own numerators)."""
    A = np.array([[0.0, 1.0, 0.0], [-1.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
    B = np.array([[0.0, 0.0], [1.0, 0.5], [0.3, 1.0]])
    C = np.array([[2.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    sys = ct.ss(A, B, C, np.zeros((2, 2)), inputs=["u1", "u2"], outputs=["y1", "y2"])
    r = design(sys, {"y1": [-3.0, -4.0], "y2": [-5.0]}, dc_gain={"y1": 1.0, "y2": 1.0})
    assert [c.r for c in r.structure.channels] == [1, 0]
    assert np.allclose(r.structure.channels[0].zeros, [-2.0])
    assert r.lam == pytest.approx((6.0, 5.0), rel=1e-12)
    dc = C @ np.linalg.solve(-(A + B @ r.F), B @ r.G)
    assert np.allclose(dc, np.eye(2), atol=1e-12)
    # and a dc gain of 2.5 on y1 alone: lambda 15, the y1 column of the dc gain 2.5 and 0
    r2 = design(sys, {"y1": [-3.0, -4.0], "y2": [-5.0]}, dc_gain={"y1": 2.5})
    dc2 = C @ np.linalg.solve(-(A + B @ r2.F), B @ r2.G)
    assert np.allclose(dc2[:, 0], [2.5, 0.0], atol=1e-12) and r2.lam[0] == pytest.approx(15.0)
