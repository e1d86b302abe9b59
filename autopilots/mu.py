"""Bounds of the structured singular value mu for a diagonal complex perturbation.

The all-loops disk margin is ``1 / sup_w mu(S(jw) + (sigma - 1)/2 I)``. ``mu`` is bounded
above by ``inf_D sigma_max(D M D^-1)`` (D positive diagonal; exact for up to three
channels) and below by the largest spectral radius of ``Q M`` over diagonal unitary ``Q``.
python-control's ``disk_margins`` uses slycot's AB13MD on the caller's grid; these bounds
add the optimised scaling between grid points and the lower bound.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import optimize


def mu_upper(M: np.ndarray) -> tuple[float, np.ndarray]:
    """Upper bound of mu for a diagonal complex perturbation: ``min_D sigma_max(D M D^-1)``.

    Parameters
    ----------
    M : numpy.ndarray
        Square complex matrix.

    Returns
    -------
    (bound, d)
        The bound and the optimal scaling diagonal ``d`` (``d[0] = 1``).
    """
    M = np.asarray(M, complex)
    n = M.shape[0]
    if n == 1:
        return float(abs(M[0, 0])), np.ones(1)
    if n == 2:
        # closed form: with D = diag(1, d), det is invariant and sigma_max^2 =
        # (F + sqrt(F^2 - 4 |det M|^2)) / 2 grows with F = |m11|^2 + |m22|^2 + |m12|^2 d^2
        # + |m21|^2 / d^2, least at d^2 = |m12| / |m21|
        a12, a21 = abs(M[0, 1]), abs(M[1, 0])
        F = abs(M[0, 0]) ** 2 + abs(M[1, 1]) ** 2 + 2.0 * a12 * a21
        det = abs(M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0])
        smax = math.sqrt(max(0.5 * (F + math.sqrt(max(F * F - 4.0 * det * det, 0.0))), 0.0))
        d = math.sqrt(a12 / a21) if a12 > 0 and a21 > 0 else 1.0
        return smax, np.array([1.0, d])

    def f(x: np.ndarray) -> float:
        d = np.exp(np.concatenate([[0.0], x]))
        return float(np.linalg.norm(d[:, None] * M / d[None, :], 2))

    d = osborne_scaling(M)
    x0 = np.log(d[1:] / d[0])
    x0 = np.clip(x0, -30, 30)
    if n == 2:
        res = optimize.minimize_scalar(lambda t: f(np.array([t])), bracket=(x0[0] - 1, x0[0] + 1),
                                       tol=1e-10)
        best = min((res.fun, np.array([res.x])), (f(x0), x0), key=lambda p: p[0])
    else:
        res = optimize.minimize(f, x0, method="Nelder-Mead",
                                options={"xatol": 1e-9, "fatol": 1e-12, "maxiter": 4000})
        best = min((res.fun, res.x), (f(x0), x0), key=lambda p: p[0])
    return float(best[0]), np.exp(np.concatenate([[0.0], best[1]]))


def osborne_scaling(M: np.ndarray, sweeps: int = 30) -> np.ndarray:
    """Osborne's balancing of ``|M|``: d with equal off-diagonal row and column sums of
    ``|D M D^-1|``. ``sigma_max(D M D^-1)`` with it is a valid (not optimal) mu upper bound."""
    A = np.abs(np.asarray(M, complex)) + 1e-300
    n = A.shape[0]
    d = np.ones(n)
    for _ in range(sweeps):
        for i in range(n):
            r = sum(A[i, j] * d[i] / d[j] for j in range(n) if j != i)
            c = sum(A[j, i] * d[j] / d[i] for j in range(n) if j != i)
            if r > 0 and c > 0:
                d[i] *= math.sqrt(c / r)
    return d / d[0]


def mu_upper_on_grid(Ms: np.ndarray) -> np.ndarray:
    """The optimised mu upper bound wherever it can be the largest on the grid.

    For more than two channels the optimisation is costly: a cheap valid bound (Osborne's
    scaling) is taken everywhere, and the optimised one computed in decreasing order of the
    cheap one until the cheap one falls below the best optimised value. The grid's maximum
    is then that of the optimised bound everywhere.
    """
    if Ms.shape[1] <= 2:
        return np.array([mu_upper(M)[0] for M in Ms])
    rough = np.empty(len(Ms))
    for k, M in enumerate(Ms):
        d = osborne_scaling(M)
        rough[k] = np.linalg.norm(d[:, None] * M / d[None, :], 2)
    out = rough.copy()
    best = 0.0
    for k in np.argsort(-rough):
        if rough[k] <= best:
            break
        out[k] = min(mu_upper(Ms[k])[0], rough[k])
        best = max(best, out[k])
    return out


def mu_lower(M: np.ndarray, n_phase: int = 72) -> float:
    """Lower bound of mu for a diagonal complex perturbation: ``max_Q rho(Q M)``, Q diagonal unitary.

    A coarse phase grid then a local search from its best point.
    """
    M = np.asarray(M, complex)
    n = M.shape[0]
    if n == 1:
        return float(abs(M[0, 0]))

    def rho(th: np.ndarray) -> float:
        q = np.exp(1j * np.concatenate([[0.0], th]))
        return float(np.max(np.abs(np.linalg.eigvals(q[:, None] * M))))

    grid = np.linspace(-math.pi, math.pi, n_phase, endpoint=False)
    if n == 2:
        vals = [rho(np.array([t])) for t in grid]
        t0 = np.array([grid[int(np.argmax(vals))]])
    else:
        rng = np.random.default_rng(0)
        cand = rng.uniform(-math.pi, math.pi, size=(200 * n, n - 1))
        vals = [rho(c) for c in cand]
        t0 = cand[int(np.argmax(vals))]
    res = optimize.minimize(lambda t: -rho(t), t0, method="Nelder-Mead",
                            options={"xatol": 1e-10, "fatol": 1e-13})
    return float(max(-res.fun, max(vals)))
