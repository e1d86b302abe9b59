"""Rank decisions for the decoupling theory: the controllable subspace and its complement.

The orthogonal staircase (SVD rank decisions) with a Newton refinement of the split, and
the small root helpers that :mod:`~flightsim.autopilots.decouplability` and
:mod:`~flightsim.autopilots.gilbert` share. No library computes these subspaces to the
accuracy the canonical decoupled form needs (python-control and slycot provide no
decoupling synthesis), so they are written here.

Tolerances
----------
One relative tolerance ``rtol`` (default :data:`DEFAULT_RTOL`) drives every rank
decision of the decoupling theory:

* C_i A^k B counts as zero when ||C_i A^k B|| <= rtol ||C_i|| ||A^k|| ||B|| (2-norms);
* D* is singular when, after scaling each row to unit norm, its smallest singular
  value is <= rtol times its largest;
* a controllable-subspace (staircase) direction is dropped when its singular value
  is <= rtol ||B|| (first block) or <= rtol ||A|| (later blocks); for the
  integrator-decoupled A + B F0 the scale is ||A|| + ||B|| ||F0||, the size of
  the terms whose cancellation leaves it; each split is then Newton-refined
  (:func:`_refine_split`) until its residual is at rounding level, because the
  staircase's own residual can be far larger and becomes coupling in the law;
* a mode lambda counts as stable when Re(lambda) < -rtol max(1, |lambda|).

Internal consistency (the CD form really having its zero pattern) is checked at
``max(1e-6, 1e3 rtol)``, relative (:func:`flightsim.autopilots.decouplability.consistency_tol`).
"""

from __future__ import annotations

import numpy as np

DEFAULT_RTOL = 1e-9
"""Default relative tolerance of every rank decision (see the module docstring)."""


def _complement(V: np.ndarray) -> np.ndarray:
    """Orthonormal basis (columns) of the orthogonal complement of the orthonormal columns V."""
    n, k = V.shape
    if k == 0:
        return np.eye(n)
    U, _, _ = np.linalg.svd(V, full_matrices=True)
    return U[:, k:]


def controllable_split(
    A: np.ndarray, B: np.ndarray, rtol: float = DEFAULT_RTOL, a_norm: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal bases of the controllable subspace span{A^j B} and of its complement.

    The orthogonal staircase reduction (as in Varga's or SLICOT's AB01ND, here with
    SVD rank decisions): each step takes the SVD of the block that couples the part
    found so far into the rest and keeps the directions whose singular value exceeds
    ``rtol * ||B||`` (first step) or ``rtol * a_norm`` (later steps). Only orthogonal
    transformations are applied to A, so the subspace found is exactly invariant for
    a system within about ``rtol * a_norm`` of (A, B); a Krylov basis built from powers
    of A would not be.

    Parameters
    ----------
    A : numpy.ndarray
        n x n.
    B : numpy.ndarray
        n x k (k may be 0).
    rtol : float
        Relative tolerance.
    a_norm : float, optional
        Scale of A for the rank decisions (default ||A||_2). Pass the scale of the
        data A was computed from when A is the result of a cancellation (such as
        A + B F0) and carries rounding noise of that size.

    Returns
    -------
    L1 : numpy.ndarray
        n x n_c, orthonormal columns spanning the controllable subspace.
    L2 : numpy.ndarray
        n x (n - n_c), orthonormal columns spanning its orthogonal complement.
    """
    n = A.shape[0]
    if B.size == 0 or n == 0:
        return np.zeros((n, 0)), np.eye(n)
    U, s, _ = np.linalg.svd(B, full_matrices=True)
    k = int(np.sum(s > rtol * s[0])) if s.size and s[0] > 0 else 0
    if k == 0:
        return np.zeros((n, 0)), np.eye(n)
    tol_a = rtol * (np.linalg.norm(A, 2) if a_norm is None else a_norm)
    Z = U
    At = U.T @ A @ U
    k_prev = 0
    while k < n:
        U, s, _ = np.linalg.svd(At[k:, k_prev:k], full_matrices=True)
        r = int(np.sum(s > tol_a))
        if r == 0:
            break
        At[k:, :] = U.T @ At[k:, :]
        At[:, k:] = At[:, k:] @ U
        Z[:, k:] = Z[:, k:] @ U
        k_prev, k = k, k + r
    return _refine_split(A, B, Z[:, :k], Z[:, k:])


def _split_residual(A: np.ndarray, B: np.ndarray, L1: np.ndarray, L2: np.ndarray) -> float:
    """How far span(L1) is from being A-invariant and containing range(B)."""
    return max(np.linalg.norm(L2.T @ A @ L1), np.linalg.norm(L2.T @ B))


def _refine_split(
    A: np.ndarray, B: np.ndarray, L1: np.ndarray, L2: np.ndarray, iters: int = 3
) -> tuple[np.ndarray, np.ndarray]:
    """Newton refinement of a controllable/uncontrollable split, for a small residual.

    The staircase truncates, at its last step, a block whose size is set by the
    rounding errors of the earlier steps amplified by their small singular values;
    that block is the split's backward error and can be far above eps ||A||. Here
    the uncontrollable rows are moved to L2^T + X L1^T, where X solves, in least
    squares, the linearised conditions X A11 - A22 X = -E21 and X B1 = -B2 (the
    operator has full column rank because (A11, B1) is controllable). A step is kept
    only when it lowers the residual ||L2^T A L1||, ||L2^T B||.
    """
    nc, nu = L1.shape[1], L2.shape[1]
    if nc == 0 or nu == 0:
        return L1, L2
    floor = 8 * np.finfo(float).eps * (np.linalg.norm(A, 2) + np.linalg.norm(B, 2))
    res = _split_residual(A, B, L1, L2)
    for _ in range(iters):
        if res <= floor:
            break
        A11, A22 = L1.T @ A @ L1, L2.T @ A @ L2
        E21, B1, B2 = L2.T @ A @ L1, L1.T @ B, L2.T @ B
        eye_u = np.eye(nu)
        K = np.vstack([np.kron(A11.T, eye_u) - np.kron(np.eye(nc), A22), np.kron(B1.T, eye_u)])
        rhs = -np.concatenate([E21.ravel(order="F"), B2.ravel(order="F")])
        X = np.linalg.lstsq(K, rhs, rcond=None)[0].reshape((nu, nc), order="F")
        L2n = np.linalg.qr(L2 + L1 @ X.T)[0]
        L1n = _complement(L2n)
        res_n = _split_residual(A, B, L1n, L2n)
        if res_n >= res:
            break
        L1, L2, res = L1n, L2n, res_n
    return L1, L2


def controllable_basis(
    A: np.ndarray, B: np.ndarray, rtol: float = DEFAULT_RTOL, a_norm: float | None = None
) -> np.ndarray:
    """Orthonormal basis (columns) of the controllable subspace; see :func:`controllable_split`."""
    return controllable_split(A, B, rtol, a_norm)[0]


def rdiv(M: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """M Q^-1 by a linear solve."""
    return np.linalg.solve(Q.T, M.T).T


def charpoly(M: np.ndarray) -> np.ndarray:
    """Monic characteristic polynomial det(sI - M), descending powers (``[1.]`` if empty)."""
    if M.size == 0:
        return np.array([1.0])
    return np.real(np.poly(M))


def eigenvalues(M: np.ndarray) -> np.ndarray:
    """Eigenvalues of M as complex numbers (none if empty)."""
    if M.size == 0:
        return np.zeros(0, dtype=complex)
    return np.linalg.eigvals(M).astype(complex)


def sort_roots(z: np.ndarray) -> np.ndarray:
    """Roots sorted by real part, then imaginary part (a stable, documented order)."""
    z = np.asarray(z, dtype=complex).ravel()
    return z[np.lexsort((z.imag, z.real))]


def is_stable(lam: complex, rtol: float = DEFAULT_RTOL) -> bool:
    """True when Re(lam) < -rtol * max(1, |lam|) (strictly in the open left half plane)."""
    return bool(lam.real < -rtol * max(1.0, abs(lam)))
