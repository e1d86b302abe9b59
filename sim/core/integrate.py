"""Fixed-step RK4 with its whole inner loop compiled.

The loop calls the one kernel :func:`flightsim.core.dynamics.evaluate` four times a
step, holds the inputs over the step (zero-order hold), renormalises the
attitude quaternion after each step, logs the state and outputs at every
step, and stops at the first non-finite state or envelope exit, keeping
what it logged up to there.
"""

from __future__ import annotations

import numpy as np
from flightsim.core import dynamics as dyn
from flightsim.jit import numba

# why a run stopped: the kernels return these codes, STATUS names them
ST_COMPLETED = 0
ST_NONFINITE = 1
ST_ALPHA_LOW = 2
ST_ALPHA_HIGH = 3
ST_BETA = 4
ST_V_LOW = 5
ST_V_HIGH = 6
ST_H_LOW = 7
ST_H_HIGH = 8
ST_CONTROLLER = 9  # the closed loops only
_REASONS = {
    ST_COMPLETED: "completed",
    ST_NONFINITE: "non-finite state",
    ST_ALPHA_LOW: "angle of attack below the envelope",
    ST_ALPHA_HIGH: "angle of attack above the envelope",
    ST_BETA: "sideslip beyond the envelope",
    ST_V_LOW: "airspeed below the envelope",
    ST_V_HIGH: "airspeed above the envelope",
    ST_H_LOW: "altitude below the envelope",
    ST_H_HIGH: "altitude above the envelope",
    ST_CONTROLLER: "non-finite controller output",
}
#: the reason of each status code (index = code)
STATUS = tuple(_REASONS[k] for k in range(len(_REASONS)))
# envelope vector: alpha_min, alpha_max, beta_max, V_min, V_max, h_min, h_max
ENVELOPE_KEYS = ("alpha_min", "alpha_max", "beta_max", "V_min", "V_max", "altitude_min",
                 "altitude_max")
ENV_ALPHA_MIN, ENV_ALPHA_MAX, ENV_BETA_MAX, ENV_V_MIN, ENV_V_MAX, ENV_H_MIN, ENV_H_MAX = range(7)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _normalize_quaternion(x):
    q = dyn.X_QUAT
    n = np.sqrt(x[q] * x[q] + x[q + 1] * x[q + 1] + x[q + 2] * x[q + 2] + x[q + 3] * x[q + 3])
    for k in range(q, q + 4):
        x[k] /= n


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def check(x, y, env):
    """The status of a logged row: :data:`ST_NONFINITE`, an envelope exit, or :data:`ST_COMPLETED`."""
    # v * 0 is 0 for every finite v and NaN for NaN or inf: one branch-free, vectorised sum
    s = 0.0
    for k in range(x.shape[0]):
        s += x[k] * 0.0
    for k in range(y.shape[0]):
        s += y[k] * 0.0
    if s != 0.0:
        return ST_NONFINITE
    a = y[dyn.Y_ALPHA]
    if a < env[ENV_ALPHA_MIN]:
        return ST_ALPHA_LOW
    if a > env[ENV_ALPHA_MAX]:
        return ST_ALPHA_HIGH
    if abs(y[dyn.Y_BETA]) > env[ENV_BETA_MAX]:
        return ST_BETA
    if y[dyn.Y_V] < env[ENV_V_MIN]:
        return ST_V_LOW
    if y[dyn.Y_V] > env[ENV_V_MAX]:
        return ST_V_HIGH
    if y[dyn.Y_H] < env[ENV_H_MIN]:
        return ST_H_LOW
    if y[dyn.Y_H] > env[ENV_H_MAX]:
        return ST_H_HIGH
    return ST_COMPLETED


@numba.njit(cache=True, error_model="numpy")
def make_work(nx, ny):
    """Scratch for :func:`rk4_step`: rows k1..k4, a trial state, stage outputs, kernel scratch."""
    return np.empty((7, max(nx, ny, dyn.N_SCRATCH)))


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def rk4_stage(x, k, h, out):
    """``out = x + h k``: the trial state of an RK4 stage."""
    for i in range(x.shape[0]):
        out[i] = x[i] + h * k[i]


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def rk4_finish(x, k1, k2, k3, k4, dt):
    """``x += dt/6 (k1 + 2 k2 + 2 k3 + k4)`` in place, then the attitude quaternion renormalised."""
    for i in range(x.shape[0]):
        x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    _normalize_quaternion(x)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def rk4_step(t, x, u, dt, model, y, work, full):
    """One RK4 step in place on ``x``; ``y`` receives the outputs at the step's start (all of
    them; with ``full`` 0.0, only those a derivative reads, for a caller that does not read
    ``y``: :func:`flightsim.core.dynamics.evaluate`).

    ``work`` is scratch from :func:`make_work`. The stages are :func:`rk4_stage` and
    :func:`rk4_finish`, which Python-side integrators (the NESC external-force path) share.
    """
    dyn.evaluate(t, x, u, model, work[0, :x.shape[0]], y, work[6], full)
    rk4_rest(t, x, u, dt, model, work)


# inlined: a call of its own costs the free flight ~1 % more instructions per step
# (tools/bench_instructions.py), the arguments passed again for each step
@numba.njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def rk4_rest(t, x, u, dt, model, work):
    """The rest of an RK4 step whose first stage's derivatives at (t, x, u) are in ``work[0]``:
    the three other stages, then the update of ``x`` in place."""
    nx = x.shape[0]
    k1 = work[0, :nx]
    k2 = work[1, :nx]
    k3 = work[2, :nx]
    k4 = work[3, :nx]
    xt = work[4, :nx]
    ys = work[5]
    cw = work[6]
    rk4_stage(x, k1, 0.5 * dt, xt)
    dyn.evaluate(t + 0.5 * dt, xt, u, model, k2, ys, cw, 0.0)
    rk4_stage(x, k2, 0.5 * dt, xt)
    dyn.evaluate(t + 0.5 * dt, xt, u, model, k3, ys, cw, 0.0)
    rk4_stage(x, k3, dt, xt)
    dyn.evaluate(t + dt, xt, u, model, k4, ys, cw, 0.0)
    rk4_finish(x, k1, k2, k3, k4, dt)


@numba.njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def hermite(x0, f0, x1, f1, h, theta, out):
    """RK4's dense output: the state a fraction ``theta`` into a step of ``h`` from ``x0`` to
    ``x1``, by the cubic Hermite interpolant of the end states and their derivatives ``f0``,
    ``f1`` (both at the step's input); error O(h^4), the order of RK4's global error (Hairer,
    Norsett & Wanner, *Solving ODEs I*, II.6). The attitude quaternion is renormalised as a
    step's end is."""
    th2 = theta * theta
    th3 = th2 * theta
    a0 = 2.0 * th3 - 3.0 * th2 + 1.0
    b0 = h * (th3 - 2.0 * th2 + theta)
    a1 = 3.0 * th2 - 2.0 * th3
    b1 = h * (th3 - th2)
    for i in range(x0.shape[0]):
        out[i] = a0 * x0[i] + b0 * f0[i] + a1 * x1[i] + b1 * f1[i]
    _normalize_quaternion(out)


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def _rk4_loop(t0, U, dt, model, env, X, Y, work):
    """The stepping loop proper: row k of X holds the state, row k+1 is stepped in place."""
    n = U.shape[0]
    nx = X.shape[1]
    for k in range(n):
        xk = X[k + 1]
        for i in range(nx):
            xk[i] = X[k, i]
        rk4_step(t0 + k * dt, xk, U[k], dt, model, Y[k], work, 1.0)
        st = check(X[k], Y[k], env)
        if st != ST_COMPLETED:
            return k + 1, st
    dyn.evaluate(t0 + n * dt, X[n], U[n - 1], model, work[0], Y[n], work[6], 1.0)
    return n + 1, check(X[n], Y[n], env)


@numba.njit(cache=True, error_model="numpy")
def rk4_run(t0, x0, U, dt, model, env, X, Y):
    """Integrate ``U.shape[0]`` steps from x0; log rows 0..n of X (states) and Y (outputs).

    Returns ``(rows_logged, status)``; status indexes :data:`STATUS`.
    """
    X[0] = x0
    work = make_work(X.shape[1], Y.shape[1])
    return _rk4_loop(t0, U, dt, model, env, X, Y, work)


def envelope_vector(envelope: dict[str, float]) -> np.ndarray:
    """The kernel's envelope vector from an aircraft's ``[envelope]`` (missing keys are open)."""
    inf = np.inf
    default = {"alpha_min": -inf, "alpha_max": inf, "beta_max": inf, "V_min": 1e-6, "V_max": inf,
               "altitude_min": -inf, "altitude_max": inf}
    default.update(envelope)
    return np.array([default[k] for k in ENVELOPE_KEYS], dtype=np.float64)
