"""The closed loop's compiled kernels: measurements, one frame of a discrete linear law, and the
RK4 segments the runner flies (with the law compiled in, or with inputs held for a Python plugin).

Kept apart from the runner so that the arithmetic both flight paths and the linear prediction
share reads in one place; the packed arrays travel as the named tuples below.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from flightsim.core import dynamics as dyn
from flightsim.core.integrate import ST_COMPLETED, ST_CONTROLLER, check, rk4_rest, rk4_step
from flightsim.core.units import wrap_angle
from flightsim.jit import numba

#: :func:`flightsim.core.units.wrap_angle` compiled for the kernels (inlined: the same arithmetic)
wrap_angle_kernel = numba.njit(cache=True, inline="always", error_model="numpy")(wrap_angle)


class Law(NamedTuple):
    """A discrete linear law's matrices: ``e = C xc + D w``, ``xc <- A xc + B w``, ``w = [r; m]``."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray


class SampledPlant(NamedTuple):
    """A linear plant sampled at the simulation step: ``P[q]``, ``G[q]`` take the state ``q``
    steps on under a held input (``x <- P[q] x + G[q] u``); measurements ``m = Cm x + Dm u``."""

    P: np.ndarray
    G: np.ndarray
    Cm: np.ndarray
    Dm: np.ndarray


class Sensing(NamedTuple):
    """What the autopilot measures: signal indices into ``[y, x, p_s, r_s]`` (int64), their trim
    values, and whether each is an angle whose perturbation is wrapped (bool)."""

    idx: np.ndarray
    trim: np.ndarray
    wrap: np.ndarray


class Record(NamedTuple):
    """The closed loop's log, one row per step: states, outputs, inputs, controller outputs and
    measurements."""

    X: np.ndarray
    Y: np.ndarray
    U: np.ndarray
    E: np.ndarray
    M: np.ndarray


class Scratch(NamedTuple):
    """Work buffers of the closed loop: the RK4 ``work`` (:func:`make_work`), the law's input
    ``w``, output ``e``, measurements ``m`` and next state ``xcn``, and the derivatives and
    outputs ``xd``, ``y`` of a measurement."""

    work: np.ndarray
    w: np.ndarray
    e: np.ndarray
    m: np.ndarray
    xcn: np.ndarray
    xd: np.ndarray
    y: np.ndarray


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def measure(t, x, u, model, xdot, y, cw, sensing, noise, m):
    """Measurements m = signal(x, u) - trim + noise; signal index into [y, x, p_s, r_s]."""
    dyn.evaluate(t, x, u, model, xdot, y, cw, 1.0)
    measurements(x, y, sensing, noise, m)


@numba.njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def measurements(x, y, sensing, noise, m):
    """:func:`measure` from outputs ``y`` already evaluated at the state ``x``."""
    ny = y.shape[0]
    nx = x.shape[0]
    midx = sensing.idx
    for j in range(midx.shape[0]):
        i = midx[j]
        if i < ny:
            v = y[i]
        elif i < ny + nx:
            v = x[i - ny]
        else:
            ca = np.cos(y[dyn.Y_ALPHA])
            sa = np.sin(y[dyn.Y_ALPHA])
            if i == ny + nx:
                v = y[dyn.Y_P] * ca + y[dyn.Y_R] * sa
            else:
                v = y[dyn.Y_R] * ca - y[dyn.Y_P] * sa
        d = v - sensing.trim[j]
        if sensing.wrap[j]:
            d = wrap_angle_kernel(d)
        m[j] = d + noise[j]


@numba.njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def law_step(law, r, m, w, e, xc, xcn):
    """One frame of a discrete linear law: ``w = [r; m]``, ``e = C xc + D w``, ``xc <- A xc + B w``.

    Returns False when an output is not finite. The one place of this arithmetic: the
    nonlinear flight and its linear prediction run the law through it alike.
    """
    nr = r.shape[0]
    nm = m.shape[0]
    nw = nr + nm
    nc = xc.shape[0]
    for j in range(nr):
        w[j] = r[j]
    for j in range(nm):
        w[nr + j] = m[j]
    ok = True
    for i in range(e.shape[0]):
        e[i] = affine_row(law.C, law.D, i, xc, w, nc, nw)
        if not np.isfinite(e[i]):
            ok = False
    for i in range(nc):
        xcn[i] = affine_row(law.A, law.B, i, xc, w, nc, nw)
    for i in range(nc):
        xc[i] = xcn[i]
    return ok


@numba.njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def affine_row(M, N, i, x, w, nx, nw):
    """Row ``i`` of ``M x + N w`` over the first ``nx`` and ``nw`` entries, summed in that order
    (the order fixes the bits: both flight paths and the linear prediction share it)."""
    s1 = 0.0
    for j in range(nx):
        s1 += M[i, j] * x[j]
    s2 = 0.0
    for j in range(nw):
        s2 += N[i, j] * w[j]
    return s1 + s2


@numba.njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def all_actuated(act, eidx):
    """Whether every effector the law drives has an actuator: then a command reaches the
    derivatives only through the actuator rows (:func:`flightsim.core.dynamics.actuator_rates`)."""
    for i in range(eidx.shape[0]):
        if act[eidx[i], dyn.A_TYPE] == 0.0:
            return False
    return True


@numba.njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def rk4_step_from_measurement(t, x, u, dt, model, y, work, xd_m, y_m):
    """:func:`~flightsim.core.integrate.rk4_step` whose first stage is the frame's measurement
    evaluation at this state (derivatives ``xd_m``, outputs ``y_m``), taken with the input of the
    step before, its actuator rows recomputed for ``u``. The same bits as the full step when
    :func:`all_actuated` holds and the model is unchanged in between (no gust); one evaluation
    fewer."""
    nx = x.shape[0]
    k1 = work[0, :nx]
    for i in range(nx):
        k1[i] = xd_m[i]
    dyn.actuator_rates(x, u, model.act, k1)
    for i in range(y.shape[0]):
        y[i] = y_m[i]
    rk4_rest(t, x, u, dt, model, work)


# nogil: a recorder thread sends the rows already flown while the next segment flies
@numba.njit(cache=True, error_model="numpy", _nrt=False, nogil=True)
def closed_loop(t0, dt, spf, k0, k1, model, env, law, xc, utrim, eidx, sensing, R, NZ, rec, scr):
    """RK4 with a discrete linear controller every ``spf`` steps, all compiled: steps k0 .. k1-1.

    Row k of ``rec.X`` holds the state at step k; ``rec.Y``, ``U``, ``E``, ``M`` the outputs,
    inputs, controller outputs and measurements in force over step k. ``k0`` is a control frame
    (a multiple of ``spf``); the controller state ``xc`` carries over between segments, and the
    last segment (``k1 == n``) writes row n as well. Returns ``(rows, status)``: ``rows == k1``
    (``n + 1`` after the last) unless the flight stopped.
    """
    X, Y, U, E, M = rec
    work, w, e, m, xcn, xd_s, y_s = scr
    n = U.shape[0] - 1
    nm = sensing.idx.shape[0]
    ne = eidx.shape[0]
    nx = X.shape[1]
    cw = work[6]
    reuse = all_actuated(model.act, eidx)
    if k0 == 0:
        u = U[0]
        for i in range(utrim.shape[0]):
            u[i] = utrim[i]
    else:  # the input held over the step before this segment (what the frame's measurement sees)
        u = U[k0 - 1]
    for k in range(k0, k1):
        t = t0 + k * dt
        if k % spf == 0:
            f = k // spf
            measure(t, X[k], u, model, xd_s, y_s, cw, sensing, NZ[f], m)
            ok = law_step(law, R[f], m, w, e, xc, xcn)
            if not ok:
                uk = U[k]
                if k > 0:
                    for i in range(uk.shape[0]):
                        uk[i] = U[k - 1, i]
                for i in range(ne):
                    E[k, i] = e[i]
                for j in range(nm):
                    M[k, j] = m[j]
                for i in range(y_s.shape[0]):
                    Y[k, i] = y_s[i]
                return k + 1, ST_CONTROLLER
            u = U[k]
            for i in range(utrim.shape[0]):
                u[i] = utrim[i]
            for i in range(ne):
                u[eidx[i]] += e[i]
        else:
            uk = U[k]
            for i in range(uk.shape[0]):
                uk[i] = u[i]
            u = uk
        for i in range(ne):
            E[k, i] = e[i]
        for j in range(nm):
            M[k, j] = m[j]
        xk = X[k + 1]
        for i in range(nx):
            xk[i] = X[k, i]
        if reuse and k % spf == 0:
            rk4_step_from_measurement(t, xk, u, dt, model, Y[k], work, xd_s, y_s)
        else:
            rk4_step(t, xk, u, dt, model, Y[k], work, 1.0)
        st = check(X[k], Y[k], env)
        if st != ST_COMPLETED:
            return k + 1, st
    if k1 < n:
        return k1, ST_COMPLETED
    _final_row(t0 + n * dt, n, model, rec, work)
    return n + 1, check(X[n], Y[n], env)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _final_row(t, n, model, rec, work):
    """Row n: outputs at the last state under the last held inputs."""
    X, Y, U, E, M = rec
    for i in range(U.shape[1]):
        U[n, i] = U[n - 1, i]
    for i in range(E.shape[1]):
        E[n, i] = E[n - 1, i]
    for i in range(M.shape[1]):
        M[n, i] = M[n - 1, i]
    dyn.evaluate(t, X[n], U[n], model, work[0], Y[n], work[6], 1.0)


@numba.njit(cache=True, error_model="numpy", _nrt=False, nogil=True)
def held_segment(t0, dt, k0, nsteps, u, model, env, X, Y, U, work, sensing, noise, m, xd_s, y_s):
    """Steps k0 .. k0+nsteps-1 with inputs u held, then the measurements at the state reached.

    Returns ``(rows, status)``; rows = k0 + nsteps when nothing stopped the flight.
    """
    nx = X.shape[1]
    for j in range(nsteps):
        k = k0 + j
        uk = U[k]
        for i in range(u.shape[0]):
            uk[i] = u[i]
        xk = X[k + 1]
        for i in range(nx):
            xk[i] = X[k, i]
        rk4_step(t0 + k * dt, xk, uk, dt, model, Y[k], work, 1.0)
        st = check(X[k], Y[k], env)
        if st != ST_COMPLETED:
            return k + 1, st
    k = k0 + nsteps
    measure(t0 + k * dt, X[k], u, model, xd_s, y_s, work[6], sensing, noise, m)
    return k, ST_COMPLETED
