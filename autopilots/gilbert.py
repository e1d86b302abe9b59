"""Gilbert's structure of decoupling by state feedback: the canonical decoupled form.

For a square S = {A, B, C} that passes the Falb-Wolovich test
(:mod:`~flightsim.autopilots.decouplability`) this computes, in the notation of Parashar
(1981, chapter III) after Gilbert (1969, SIAM J. Control 7):

* the integrator-decoupling law F0 = -D*^-1 A*, G0 = D*^-1, which gives
  y_i = v_i / s^{d_i + 1} (Parashar's eq 3.13 prints the sign of F0 wrongly);
* the canonical decoupled (CD) form: the split of the integrator-decoupled system
  into its controllable and uncontrollable parts, the subspaces L_i with
  dimensions p_i, the integers r_i = p_i - d_i - 1, p_{m+1}, p_{m+2}, the channel
  numerators alpha_i(s) (the zeros channel i must keep) and the fixed-mode
  polynomials alpha_{m+1}(s) (modes coupled between channels) and alpha_{m+2}(s)
  (uncontrollable modes);
* the class of all decoupling laws, G = sum_i lambda_i G_i and
  F = F0 + sum_i sum_k (sigma_ik - pi_ik) J_k^i + F^u (Gilbert's Theorem 6), where
  psi_i(s) = s^{p_i} - sigma_i1 s^{p_i - 1} - ... - sigma_ip_i is the denominator of
  channel i, whose transfer function is lambda_i alpha_i(s) / psi_i(s).

Rank decisions and their tolerances: :mod:`~flightsim.autopilots.subspaces`. A CD form
that misses its zero pattern raises :class:`DecouplingNumericsError`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from flightsim.autopilots.decouplability import (
    DecouplingInputError,
    DecouplingNumericsError,
    as_system,
    check_rtol,
    consistency_tol,
    decoupling_matrices,
)
from flightsim.autopilots.subspaces import (
    DEFAULT_RTOL,
    charpoly,
    controllable_basis,
    controllable_split,
    eigenvalues,
    is_stable,
    rdiv,
    sort_roots,
)


@dataclass(frozen=True)
class ChannelBlock:
    """Channel i of the canonical decoupled form and its share of the class of laws.

    Attributes
    ----------
    output : str
        Output name.
    d, p, r : int
        Relative degree, dim L_i and r_i = p_i - d_i - 1.
    A : numpy.ndarray
        A_i (p x p): a chain of d_i + 1 integrators above [Y_i, Phi_i].
    b : numpy.ndarray
        b_i (length p): zeros, then gamma_i = 1 at row d_i, then beta_i.
    alpha : numpy.ndarray
        alpha_i(s) = det(sI - Phi_i), monic, descending powers (length r + 1).
    pi : numpy.ndarray
        pi_i1..pi_ip: minus the coefficients of det(sI - A_i) = s^{d_i+1} alpha_i(s).
    V : numpy.ndarray
        p x p; theta_i = (sigma_i - pi_i) @ V places det(sI - A_i - b_i theta_i) = psi_i.
    J : tuple of numpy.ndarray
        J_1^i..J_p^i (each m x n) of Gilbert's eq (3.15b).
    G : numpy.ndarray
        G_i = D*^-1 e_i e_i^T (m x m).
    """

    output: str
    d: int
    p: int
    r: int
    A: np.ndarray
    b: np.ndarray
    alpha: np.ndarray
    pi: np.ndarray
    V: np.ndarray
    J: tuple[np.ndarray, ...]
    G: np.ndarray

    @property
    def zeros(self) -> np.ndarray:
        """Roots of alpha_i(s): the zeros channel i keeps under every decoupling law."""
        return sort_roots(eigenvalues(self.A[self.d + 1 :, self.d + 1 :]))


@dataclass(frozen=True)
class GilbertStructure:
    """Everything Gilbert's theory says about decoupling S = {A, B, C} by u = F x + G v.

    Build it with :func:`gilbert_structure`. Coordinates: x_hat = T x carries the
    integrator-decoupled system {A_id, B_id, C} into the CD form
    {A_cd, B_cd, C_cd}; its blocks are the m channels (sizes p_i), the coupled
    block (p_{m+1}) and the uncontrollable block (p_{m+2}), in that order.
    """

    outputs: tuple[str, ...]
    inputs: tuple[str, ...]
    states: tuple[str, ...]
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    d: tuple[int, ...]
    Dstar: np.ndarray
    Astar: np.ndarray
    F0: np.ndarray
    G0: np.ndarray
    A_id: np.ndarray
    B_id: np.ndarray
    n_c: int
    T: np.ndarray
    A_cd: np.ndarray
    B_cd: np.ndarray
    C_cd: np.ndarray
    channels: tuple[ChannelBlock, ...]
    p_coupled: int
    p_uncontrollable: int
    alpha_coupled: np.ndarray
    alpha_uncontrollable: np.ndarray
    coupled_modes: np.ndarray
    uncontrollable_modes: np.ndarray
    Fu_basis: tuple[np.ndarray, ...]
    cd_residual: float
    rtol: float
    subspace_rtol: float

    @property
    def p(self) -> tuple[int, ...]:
        """p_1..p_m, p_{m+1}, p_{m+2}."""
        return tuple(c.p for c in self.channels) + (self.p_coupled, self.p_uncontrollable)

    @property
    def r(self) -> tuple[int, ...]:
        """r_1..r_m (channel zeros), r_{m+1} = p_{m+1}, r_{m+2} = p_{m+2}."""
        return tuple(c.r for c in self.channels) + (self.p_coupled, self.p_uncontrollable)

    @property
    def alpha(self) -> tuple[np.ndarray, ...]:
        """alpha_1(s)..alpha_m(s), alpha_{m+1}(s), alpha_{m+2}(s) (monic, descending)."""
        return tuple(c.alpha for c in self.channels) + (
            self.alpha_coupled,
            self.alpha_uncontrollable,
        )

    @property
    def fixed_modes(self) -> np.ndarray:
        """Roots of alpha_{m+1} alpha_{m+2}: closed-loop poles of every decoupling law."""
        return sort_roots(np.concatenate([self.coupled_modes, self.uncontrollable_modes]))

    @property
    def unstable_fixed_modes(self) -> np.ndarray:
        """Fixed modes not strictly in the open left half plane."""
        return np.array([z for z in self.fixed_modes if not is_stable(z, self.rtol)], complex)

    @property
    def stably_decouplable(self) -> bool:
        """True when some decoupling law gives an internally stable closed loop."""
        return self.unstable_fixed_modes.size == 0

    @property
    def minimum_phase_decouplable(self) -> bool:
        """True when a stable decoupled loop with no right-half-plane channel zero exists.

        That is, every fixed mode and every channel zero (root of alpha_i) is strictly
        stable, so every channel can be made lambda_i / psi_i with its zeros cancelled.
        """
        return self.stably_decouplable and not self.unstable_channel_zeros()

    def unstable_channel_zeros(self) -> dict[str, np.ndarray]:
        """Channel zeros (roots of alpha_i) not strictly in the open left half plane."""
        out = {}
        for c in self.channels:
            bad = [z for z in c.zeros if not is_stable(z, self.rtol)]
            if bad:
                out[c.output] = np.array(bad, complex)
        return out

    def stability_explanation(self) -> str:
        """Plain-text verdict on stable decoupling, naming every offending mode or zero."""
        lines = []
        if self.stably_decouplable:
            lines.append("A stable decoupled closed loop is possible: every fixed mode is stable.")
        else:
            lines.append("A stable decoupled closed loop is impossible:")
            kinds = (
                (self.coupled_modes, "a coupled fixed mode (root of alpha_{m+1})"),
                (self.uncontrollable_modes, "an uncontrollable mode (root of alpha_{m+2})"),
            )
            for modes, where in kinds:
                for z in modes:
                    if not is_stable(z, self.rtol):
                        lines.append(f"  {_fmt(z)} is {where}, a pole of every decoupling law")
        for y, zs in self.unstable_channel_zeros().items():
            lines.append(
                f"Channel {y!r} keeps right-half-plane zero(s) {', '.join(map(_fmt, zs))} "
                "(roots of alpha_i) under every decoupling law: its response is "
                "non-minimum-phase, and cancelling them would leave an unstable hidden mode."
            )
        return "\n".join(lines)

    def theta(self, sigma: Sequence[Sequence[float]]) -> list[np.ndarray]:
        """CD-form channel gains theta_i = (sigma_i - pi_i) V_i for the given sigma_i."""
        out = []
        for c, s in zip(self.channels, sigma, strict=True):
            s = np.asarray(s, dtype=float).ravel()
            if s.size != c.p:
                raise DecouplingInputError(
                    f"channel {c.output!r}: sigma needs p_i = {c.p} values, got {s.size}"
                )
            out.append((s - c.pi) @ c.V)
        return out

    def law(
        self,
        sigma: Sequence[Sequence[float]],
        lam: Sequence[float],
        fu: Sequence[float] | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The decoupling law {F, G} of Gilbert's eq (3.15) for given sigma, lambda, F^u.

        Parameters
        ----------
        sigma : sequence of arrays
            sigma_i1..sigma_ip_i per channel: psi_i(s) = s^p - sigma_i1 s^{p-1} - ... .
        lam : sequence of float
            lambda_i (non-zero).
        fu : sequence of float, optional
            Coefficients on :attr:`Fu_basis` (default zero: uncontrollable modes untouched).

        Returns
        -------
        F, G : numpy.ndarray
        """
        lam = np.asarray(lam, dtype=float).ravel()
        if lam.size != len(self.channels) or np.any(lam == 0) or not np.all(np.isfinite(lam)):
            raise DecouplingInputError(
                f"lambda needs {len(self.channels)} finite non-zero values, got {lam.tolist()}"
            )
        # F = F0 + D*^-1 Fhat T, with Fhat row i = theta_i on block i; identical to the
        # J-sum of eq (3.15b) but without forming the p_i matrices J_k^i.
        Fhat = np.zeros((len(self.channels), self.A.shape[0]))
        start = 0
        for i, (c, th) in enumerate(zip(self.channels, self.theta(sigma), strict=True)):
            Fhat[i, start : start + c.p] = th
            start += c.p
        F = self.F0 + np.linalg.solve(self.Dstar, Fhat @ self.T)
        if fu is not None:
            fu = np.asarray(fu, dtype=float).ravel()
            if fu.size != len(self.Fu_basis):
                raise DecouplingInputError(
                    f"F^u needs {len(self.Fu_basis)} coefficients (m p_(m+2)), got {fu.size}"
                )
            for a, M in zip(fu, self.Fu_basis, strict=True):
                F = F + a * M
        G = sum(li * c.G for li, c in zip(lam, self.channels, strict=True))
        return F, np.asarray(G)


def _fmt(z: complex) -> str:
    z = complex(z)
    if abs(z.imag) <= 1e-12 * max(1.0, abs(z)):
        return f"{z.real:.6g}"
    return f"{z.real:.6g}{z.imag:+.6g}j"


SUBSPACE_RTOL_LADDER = (1.0, 10.0, 100.0)
"""Factors on rtol tried in turn for the subspace rank decisions (see gilbert_structure)."""


def gilbert_structure(plant: Any, rtol: float = DEFAULT_RTOL) -> GilbertStructure:
    """Compute Gilbert's complete decoupling structure of a square system.

    The relative degrees and the decouplability test use ``rtol``. The subspace rank
    decisions of the canonical decoupled form use ``rtol`` first; if the result fails
    its consistency checks (chain rows outside L_i, dependent L_i, CD zero pattern
    missed by more than ``max(1e-6, 1e3 rtol)``) they are retried with 10 rtol and
    100 rtol: weakly coupled staircase chains amplify rounding until it passes for a
    direction. The tolerance that succeeded is :attr:`GilbertStructure.subspace_rtol`;
    the consistency limit stays that of ``rtol``.

    Parameters
    ----------
    plant : Plant, control.StateSpace or (A, B, C)
        A continuous-time system with as many inputs as outputs and D = 0.
    rtol : float
        Relative tolerance of the rank decisions (:mod:`~flightsim.autopilots.subspaces`).

    Returns
    -------
    GilbertStructure

    Raises
    ------
    DecouplingInputError
        Malformed system.
    NotDecouplableError
        det D* = 0 or an output reached by no input; the message names the outputs.
    DecouplingNumericsError
        The CD form could not be built consistently at any tolerance of the ladder.
    """
    rtol = check_rtol(rtol)
    A, B, C, states, inputs, outputs = as_system(plant)
    n, m = A.shape[0], B.shape[1]
    chk = consistency_tol(rtol)
    d, Dstar, Astar = decoupling_matrices(A, B, C, outputs, rtol)

    # Step 3 (tau_1): integrator-decoupled system, D_bar = I and A*_bar = 0.
    F0 = -np.linalg.solve(Dstar, Astar)
    G0 = np.linalg.solve(Dstar, np.eye(m))
    A_id = A + B @ F0
    B_id = B @ G0
    # A_id = A + B F0 is a cancellation: rank decisions are measured against the size
    # of its terms, not against its own (possibly rounding-level) norm.
    a_scale = np.linalg.norm(A, 2) + np.linalg.norm(B, 2) * np.linalg.norm(F0, 2)

    failures = []
    for factor in SUBSPACE_RTOL_LADDER:
        sub_rtol = rtol * factor
        try:
            form = _cd_form(A_id, B_id, C, d, outputs, sub_rtol, a_scale, chk)
            break
        except DecouplingNumericsError as exc:
            failures.append(f"rtol {sub_rtol:g}: {exc}")
    else:
        raise DecouplingNumericsError(
            "the canonical decoupled form could not be built consistently; "
            + "; ".join(failures)
        )
    L1, L2, Q_blocks, T, A_cd, B_cd, C_cd, residual = form
    n_c = L1.shape[1]
    p_list = [qb.shape[0] for qb in Q_blocks]
    p_sum = sum(p_list)
    p_coupled = n_c - p_sum
    p_unc = n - n_c

    # Step 6: per-channel data of Theorems 5 and 6.
    channels = []
    start = 0
    for i in range(m):
        p_i = p_list[i]
        sl = slice(start, start + p_i)
        Ai = A_cd[sl, sl]
        bi = B_cd[sl, i]
        alpha = charpoly(Ai[d[i] + 1 :, d[i] + 1 :])
        q = np.concatenate([alpha, np.zeros(d[i] + 1)])
        pi = -q[1:]
        if controllable_basis(Ai, bi[:, None], sub_rtol).shape[1] != p_i:
            raise DecouplingNumericsError(
                f"channel {outputs[i]!r}: (A_i, b_i) is numerically uncontrollable"
            )
        W = np.column_stack([np.linalg.matrix_power(Ai, k) @ bi for k in range(p_i)])
        w = np.linalg.solve(W.T, np.eye(p_i)[-1])
        V = np.array([w @ np.linalg.matrix_power(Ai, p_i - 1 - k) for k in range(p_i)])
        g = G0[:, i]
        J = tuple(np.outer(g, V[k] @ T[sl]) for k in range(p_i))
        Gi = np.outer(g, np.eye(m)[i])
        channels.append(
            ChannelBlock(outputs[i], d[i], p_i, p_i - d[i] - 1, Ai, bi, alpha, pi, V, J, Gi)
        )
        start += p_i
    cs = slice(p_sum, n_c)
    A_coupled = A_cd[cs, cs]
    A_unc = A_cd[n_c:, n_c:]
    Fu = tuple(np.outer(G0[:, i], T[n_c + j]) for i in range(m) for j in range(p_unc))
    return GilbertStructure(
        outputs=tuple(outputs),
        inputs=tuple(inputs),
        states=tuple(states),
        A=A,
        B=B,
        C=C,
        d=d,
        Dstar=Dstar,
        Astar=Astar,
        F0=F0,
        G0=G0,
        A_id=A_id,
        B_id=B_id,
        n_c=n_c,
        T=T,
        A_cd=A_cd,
        B_cd=B_cd,
        C_cd=C_cd,
        channels=tuple(channels),
        p_coupled=p_coupled,
        p_uncontrollable=p_unc,
        alpha_coupled=charpoly(A_coupled),
        alpha_uncontrollable=charpoly(A_unc),
        coupled_modes=sort_roots(eigenvalues(A_coupled)),
        uncontrollable_modes=sort_roots(eigenvalues(A_unc)),
        Fu_basis=Fu,
        cd_residual=residual,
        rtol=rtol,
        subspace_rtol=sub_rtol,
    )


def _cd_form(
    A_id: np.ndarray, B_id: np.ndarray, C: np.ndarray, d: Sequence[int], outputs: Sequence[str],
    rtol: float, a_scale: float, chk: float,
) -> tuple:
    """Steps 4 and 5: controllable split, bases Q_i of L_i, and the CD form."""
    m = B_id.shape[1]
    # Step 4 (tau_2, Lemma 3): controllable / uncontrollable split, orthonormal.
    L1, L2 = controllable_split(A_id, B_id, rtol, a_scale)
    n_c = L1.shape[1]
    A_c = L1.T @ A_id @ L1
    B_c = L1.T @ B_id
    C_c = C @ L1

    # Step 5 (tau_3, Proposition 1): bases Q_i of L_i = {eta : eta A_c^j B_k = 0, k != i}.
    Q_blocks: list[np.ndarray] = []
    N_all: list[np.ndarray] = []
    for i in range(m):
        others = np.delete(B_c, i, axis=1)
        N = controllable_split(A_c, others, rtol, a_scale)[1]  # columns span L_i
        chain = [C_c[i]]
        for _ in range(d[i]):
            chain.append(chain[-1] @ A_c)
        R = np.array(chain)
        coords = R @ N
        if np.linalg.norm(R - coords @ N.T) > chk * np.linalg.norm(R):
            raise DecouplingNumericsError(
                f"output {outputs[i]!r}: C_i A^k (k <= d_i) left L_i by more than {chk:g}"
            )
        if N.shape[1] < d[i] + 1:
            raise DecouplingNumericsError(
                f"output {outputs[i]!r}: dim L_i = {N.shape[1]} < d_i + 1 = {d[i] + 1}"
            )
        _, sc, Vt = np.linalg.svd(coords, full_matrices=True)
        if sc[-1] <= chk * sc[0]:
            raise DecouplingNumericsError(
                f"output {outputs[i]!r}: C_i A^k (k <= d_i) are numerically dependent"
            )
        ext = (N @ Vt[d[i] + 1 :].T).T  # orthonormal rows completing the chain to L_i
        Q_blocks.append(np.vstack([R, ext]))
        N_all.append(N)
    Nstack = np.hstack(N_all) if N_all else np.zeros((n_c, 0))
    p_sum = Nstack.shape[1]
    if p_sum > n_c or (p_sum and np.linalg.svd(Nstack, compute_uv=False)[-1] <= chk):
        raise DecouplingNumericsError(
            f"the subspaces L_i are not independent (sum of dims {p_sum}, n_c = {n_c})"
        )
    # Q_{m+1}: any rows completing Q_1..Q_m to a basis; the orthogonal complement.
    Q_coupled = np.linalg.svd(Nstack, full_matrices=True)[0][:, p_sum:].T
    Q = np.vstack([*Q_blocks, Q_coupled])
    T = np.vstack([Q @ L1.T, L2.T])
    Tinv = np.hstack([rdiv(L1, Q), L2])
    A_cd = T @ A_id @ Tinv
    B_cd = T @ B_id
    C_cd = C @ Tinv
    p_list = [qb.shape[0] for qb in Q_blocks]
    residual = _cd_residual(A_cd, B_cd, C_cd, d, p_list, n_c - p_sum)
    if residual > chk:
        raise DecouplingNumericsError(
            f"the canonical decoupled form misses its zero pattern by {residual:.3g} "
            f"(relative; limit {chk:g})"
        )
    return L1, L2, Q_blocks, T, A_cd, B_cd, C_cd, residual


def _cd_residual(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, d: Sequence[int], p: Sequence[int], p_c: int
) -> float:
    """Largest deviation of {A, B, C} from Definition 4's pattern, relative to the norms."""
    m = B.shape[1]
    n_c = sum(p) + p_c
    wantA = np.full(A.shape, np.nan)  # nan = free entry
    wantB = np.full(B.shape, np.nan)
    wantC = np.full(C.shape, np.nan)
    wantA[n_c:, :n_c] = 0.0
    wantB[n_c:, :] = 0.0
    start = 0
    for i in range(m):
        sl = slice(start, start + p[i])
        rows = np.arange(start, start + p[i])
        other = np.ones(n_c, bool)
        other[sl] = False
        wantA[np.ix_(rows, np.flatnonzero(other))] = 0.0
        for k in range(d[i] + 1):
            wantA[start + k, sl] = 0.0
            if k < d[i]:
                wantA[start + k, start + k + 1] = 1.0
            wantB[start + k, :] = 0.0
        wantB[start + d[i], i] = 1.0
        wantB[np.ix_(rows, [j for j in range(m) if j != i])] = 0.0
        wantC[i, :n_c] = 0.0
        wantC[i, start] = 1.0
        start += p[i]
    res = 0.0
    for M, want in ((A, wantA), (B, wantB), (C, wantC)):
        mask = ~np.isnan(want)
        if mask.any():
            scale = max(1.0, np.linalg.norm(M, 2))
            res = max(res, float(np.max(np.abs(M[mask] - want[mask]))) / scale)
    return res
