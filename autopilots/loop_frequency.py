"""A loop transfer matrix over frequency: its response, sensitivity and closed loop.

Everything the margins take is a *loop transfer matrix* ``L`` (python-control system,
square, continuous or discrete) closed in negative feedback, ``e = r - L e``: the
sensitivity is ``S = (I + L)^-1`` and the complementary sensitivity ``T = L (I + L)^-1 =
I - S``. Where the loop is broken is the caller's choice: ``L = K P`` at the plant input,
``L = P K`` at the plant output, ``L = -F (sI - A)^-1 B`` for a state-feedback law
``u = F x + G v`` broken at the actuators. This module evaluates ``L``, ``S`` and ``T`` on a
frequency grid that covers the loop's dynamics, and decides closed-loop stability.
"""

from __future__ import annotations

import math
from typing import Any

import control as ct
import numpy as np
from scipy import optimize

#: points of the logarithmic frequency grid (refined around every peak found)
N_GRID = 800


def db(g: float) -> float:
    """A gain ratio in dB (-inf for 0, inf for inf)."""
    if g <= 0.0:
        return -math.inf
    return 20.0 * math.log10(g) if math.isfinite(g) else math.inf


def json_number(x: float) -> float | None:
    """JSON number: None for inf or nan."""
    return float(x) if x is not None and math.isfinite(x) else None


def as_ss(L: Any) -> ct.StateSpace:
    """``L`` (state space, transfer function, or a constant matrix) as a state space."""
    if isinstance(L, ct.StateSpace):
        return L
    if isinstance(L, ct.TransferFunction):
        return ct.ss(L)
    if np.isscalar(L) or isinstance(L, np.ndarray):
        D = np.atleast_2d(np.asarray(L, float))
        return ct.ss(np.zeros((0, 0)), np.zeros((0, D.shape[1])), np.zeros((D.shape[0], 0)), D)
    return ct.ss(L)


def is_discrete(L: ct.StateSpace) -> bool:
    """Whether ``L`` is discrete with a known sampling time."""
    return bool(L.dt) and L.dt is not True and L.dt != 0


def response(L: ct.StateSpace, w: np.ndarray) -> np.ndarray:
    """``L`` at ``s = jw`` (or ``z = e^{jw dt}``), shape (N, n, n)."""
    A, B, C, D = (np.asarray(M, complex) for M in (L.A, L.B, L.C, L.D))
    n = A.shape[0]
    if is_discrete(L):
        pts = np.exp(1j * w * L.dt)
    elif L.dt is True:
        raise ValueError("a discrete loop needs a sampling time (dt = True has none)")
    else:
        pts = 1j * w
    out = np.empty((w.size, D.shape[0], D.shape[1]), complex)
    if n == 0:
        out[:] = D
        return out
    # Hessenberg-free but robust: solve (sI - A) X = B per point
    eye = np.eye(n)
    for k, s in enumerate(pts):
        try:
            X = np.linalg.solve(s * eye - A, B)
        except np.linalg.LinAlgError:
            X = np.linalg.lstsq(s * eye - A, B, rcond=None)[0]
        out[k] = C @ X + D
    return out


def high_frequency(L: ct.StateSpace) -> np.ndarray:
    """``L`` at infinite frequency (continuous) or at Nyquist (discrete)."""
    if is_discrete(L):
        return response(L, np.array([math.pi / L.dt]))[0]
    return np.asarray(L.D, complex)


def closed_loop_poles(L: Any) -> np.ndarray:
    """Poles of the negative-feedback loop ``(I + L)^-1`` (state-space, nothing cancelled)."""
    Ls = as_ss(L)
    n = Ls.noutputs
    M = np.eye(n) + np.asarray(Ls.D, float)
    if abs(np.linalg.det(M)) < 1e-12:
        raise ValueError("I + L(inf) is singular: the loop is not well posed")
    Acl = Ls.A - Ls.B @ np.linalg.solve(M, Ls.C)
    return np.linalg.eigvals(Acl) if Acl.size else np.zeros(0, complex)


def is_stable(L: Any, poles: np.ndarray | None = None, tol: float = 1e-9) -> bool:
    """Whether the negative-feedback closed loop of ``L`` is stable."""
    Ls = as_ss(L)
    p = closed_loop_poles(Ls) if poles is None else poles
    if is_discrete(Ls):
        return bool(np.all(np.abs(p) < 1.0 - tol))
    return bool(np.all(p.real < -tol * np.maximum(1.0, np.abs(p))))


def minimal_loop(L: Any) -> tuple[ct.StateSpace, np.ndarray]:
    """A minimal realisation of ``L`` and the closed-loop modes that it drops.

    A mode of the realisation that the loop cannot excite or see (a pole-zero cancellation
    between compensator and plant, e.g. the bank angle of a roll-rate loop) keeps its
    eigenvalue under every change of the loop's gain and phase: it does not bear on the
    margins, and is reported as a fixed mode instead.

    Returns
    -------
    (control.StateSpace, numpy.ndarray)
    """
    Ls = as_ss(L)
    if Ls.nstates == 0:
        return Ls, np.zeros(0, complex)
    Lm = ct.minreal(Ls, verbose=False)
    if not isinstance(Lm, ct.StateSpace):
        Lm = ct.ss(Lm)
    left = list(closed_loop_poles(Ls))
    for p in (closed_loop_poles(Lm) if Lm.nstates else []):
        left.pop(int(np.argmin([abs(p - q) for q in left])))
    return Lm, np.array(left, complex)


def frequency_grid(L: Any, n: int = N_GRID) -> np.ndarray:
    """A log grid covering the loop's dynamics (poles, zeros, closed-loop poles) by 2 decades.

    For a discrete loop it stops at the Nyquist frequency.
    """
    Ls = as_ss(L)
    roots = [np.linalg.eigvals(Ls.A)] if Ls.nstates else []
    try:
        roots.append(closed_loop_poles(Ls))
    except ValueError:
        pass
    r = np.concatenate(roots) if roots else np.zeros(0)
    if is_discrete(Ls):
        r = r[np.abs(r) > 0]
        r = np.log(r.astype(complex)) / Ls.dt
    mags = np.abs(r)
    mags = mags[(mags > 1e-8) & np.isfinite(mags)]
    lo = 1e-3 if mags.size == 0 else min(1e-3, mags.min() / 100.0)
    hi = 1e3 if mags.size == 0 else max(1e2, mags.max() * 100.0)
    if is_discrete(Ls):
        hi = math.pi / Ls.dt
        lo = min(lo, hi / 1e5)
    return np.logspace(math.log10(lo), math.log10(hi), n)


def refine_peak(fun, w: np.ndarray, vals: np.ndarray) -> tuple[float, float]:
    """Refine the largest of ``vals = fun(w)`` by a bounded search between grid neighbours."""
    k = int(np.argmax(vals))
    best_w, best_v = float(w[k]), float(vals[k])
    if 0 < k < w.size - 1:
        a, b = math.log(w[k - 1]), math.log(w[k + 1])
        res = optimize.minimize_scalar(lambda t: -fun(math.exp(t)), bounds=(a, b),
                                       method="bounded", options={"xatol": 1e-10})
        if -res.fun > best_v:
            best_w, best_v = math.exp(res.x), float(-res.fun)
    return best_w, best_v


def sensitivity(Lw: np.ndarray) -> np.ndarray:
    """``S = (I + L)^-1`` at each frequency of ``Lw`` (shape (N, n, n))."""
    n = Lw.shape[1]
    return np.linalg.inv(np.eye(n)[None, :, :] + Lw)


def sensitivity_sigma(L: Any, omega: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Singular values of ``S = (I + L)^-1`` and ``T = I - S`` over frequency.

    Returns
    -------
    dict
        ``omega`` (N,), ``S`` and ``T`` (N, n), largest first.
    """
    Ls = as_ss(L)
    w = frequency_grid(Ls, 400) if omega is None else np.asarray(omega, float)
    S = sensitivity(response(Ls, w))
    T = np.eye(Ls.ninputs)[None] - S
    return {"omega": w, "S": np.linalg.svd(S, compute_uv=False),
            "T": np.linalg.svd(T, compute_uv=False)}
