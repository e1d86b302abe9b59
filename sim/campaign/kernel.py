"""The compiled flight of one campaign leg: the nominal law on a dispersed aircraft.

:func:`fly_leg` is the closed loop of :func:`flightsim.closedloop.kernels.closed_loop` (RK4 at
``dt``, the discrete linear law every ``spf`` steps, the same measurement and law arithmetic)
with what a campaign disperses and nothing it does not need:

* computation delay: the output reaches the actuators ``cw + cf`` steps late (whole steps
  through a FIFO of held inputs; a fraction ``cf`` as a hold inside the step: RK4 steps on the
  grid ``t_k + cf dt``, where the input changes, and the state at each frame time, which the
  sensors see and the statistics judge, is the step's dense output
  (:func:`~flightsim.core.integrate.hermite`);
* sensor lag (a first-order filter per measurement at the control rate, ``mf += a (m - mf)``)
  and sensor delay (whole frames through a FIFO, a fraction by linear interpolation);
* gusts (body axes, one row per step) added to the steady wind, turned into NED through the
  attitude at the step's start and held over the step;
* statistics of monitored signals as it flies (peak |.| from step ``k_from``, sum of squares
  against a reference, last value), either as perturbations from the trim or minus a baseline
  flight's (:class:`Monitor`: the same sample flown with no command, whose monitored series the
  baseline leg writes as it flies), and the time an effector spends at its travel or rate limit
  (:func:`flightsim.closedloop.metrics.effector_usage`'s definition), instead of logged rows;
  unless ``log`` is set (a re-flown sample for a recording): then rows of X, Y, U are written
  too, and the statistics are the same numbers.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from flightsim.closedloop.kernels import (
    all_actuated,
    law_step,
    measure,
    measurements,
    rk4_step_from_measurement,
    wrap_angle_kernel,
)
from flightsim.closedloop.metrics import RATE_TOL
from flightsim.core import dynamics as dyn
from flightsim.core.integrate import ST_COMPLETED, ST_CONTROLLER, check, hermite, rk4_rest, rk4_step
from flightsim.jit import numba

#: stats columns per monitored signal: peak |.| from k_from, sum of squares against the reference,
#: last value, and for an angle the peak of its perturbation followed through +-180 deg (unwrapped)
ST_PEAK, ST_SUMSQ, ST_FINAL, ST_UPEAK = 0, 1, 2, 3
N_STATS = 4


@numba.njit(cache=True, inline="always")
def _signal(y, x, i, ny, nx):
    if i < ny:
        return y[i]
    if i < ny + nx:
        return x[i - ny]
    ca = np.cos(y[dyn.Y_ALPHA])
    sa = np.sin(y[dyn.Y_ALPHA])
    if i == ny + nx:
        return y[dyn.Y_P] * ca + y[dyn.Y_R] * sa
    return y[dyn.Y_R] * ca - y[dyn.Y_P] * sa


@numba.njit(cache=True, inline="always")
def _limited(k, y, ua, act, eidx, dt, clipped, pos):
    """How many effectors were limited over step k - 1 (its command beyond the travel, or the
    position from its start to step k's at the rate limit), from the outputs ``y`` at step k's
    start and the command ``ua`` in force over step k; updates ``clipped`` and ``pos`` for the
    next call."""
    count = 0
    for e in range(eidx.shape[0]):
        ci = eidx[e]
        p = y[dyn.NY_BASE + ci]
        if k > 0:
            rated = False
            if act[ci, dyn.A_TYPE] != 0.0:
                rated = abs(p - pos[e]) / dt >= act[ci, dyn.A_RATE] * (1.0 - RATE_TOL)
            if clipped[e] or rated:
                count += 1
        clipped[e] = ua[ci] > act[ci, dyn.A_MAX] or ua[ci] < act[ci, dyn.A_MIN]
        pos[e] = p
    return count


@numba.njit(cache=True, inline="always")
def _gust_wind(pf, wind0, g, x):
    """The wind over a step: the steady wind plus the step's body-axes gust ``g`` turned into NED
    through the attitude of the state ``x`` at the step's start (``wind_n = C_bn^T g_b``)."""
    q0 = x[dyn.X_QUAT]
    q1 = x[dyn.X_QUAT + 1]
    q2 = x[dyn.X_QUAT + 2]
    q3 = x[dyn.X_QUAT + 3]
    gu = g[0]
    gv = g[1]
    gw = g[2]
    pf[dyn.P_WIND] = wind0[0] + ((q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3) * gu
                                 + 2 * (q1 * q2 - q0 * q3) * gv + 2 * (q1 * q3 + q0 * q2) * gw)
    pf[dyn.P_WIND + 1] = wind0[1] + (2 * (q1 * q2 + q0 * q3) * gu
                                     + (q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3) * gv
                                     + 2 * (q2 * q3 - q0 * q1) * gw)
    pf[dyn.P_WIND + 2] = wind0[2] + (2 * (q1 * q3 - q0 * q2) * gu + 2 * (q2 * q3 + q0 * q1) * gv
                                     + (q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3) * gw)


class Delays(NamedTuple):
    """Computation delay ``steps + frac`` (simulation steps) and sensor delay ``frames + frac``
    (control frames), each split into its whole part and its fraction."""

    steps: int
    frac: float
    frames: int
    frame_frac: float


class Monitor(NamedTuple):
    """The monitored signals: indices into ``[y, x, p_s, r_s]``, trim values, wrapped (bool), and
    the reference each is compared with (one row per step).

    ``base`` (steps x baseline signals; no columns: none): the baseline flight's monitored
    perturbations at the start of each step; signal j is measured as its perturbation minus
    ``base[:, bmap[j]]`` (the peak from ``k_from``, its unwrapped peak the same). ``keep``
    (steps x signals; no rows: none): where this leg writes its own perturbations (the baseline
    leg, for the others)."""

    idx: np.ndarray
    trim: np.ndarray
    wrap: np.ndarray
    ref: np.ndarray
    base: np.ndarray
    bmap: np.ndarray
    keep: np.ndarray


@numba.njit(cache=True, error_model="numpy", nogil=True)
def fly_leg(dt, spf, n, model, env, law, x0, utrim, eidx, sensing, R, NZ, gust, wind0, delays, lag_a,
            monitor, k_from, stats, log, X, Y, U):
    """Fly ``n`` steps; returns ``(rows, status, saturated)`` (rows = n + 1 when completed;
    status as :data:`flightsim.core.integrate.STATUS`; saturated: the seconds, summed over the
    effectors, that an effector's command was beyond its travel or its position moved at its
    rate limit). ``stats[j]`` gets peak, sum of squares, final value and unwrapped peak of
    monitored signal j (perturbations, phi-like signals wrapped; minus the baseline's, when
    ``monitor`` has one).

    ``model`` is written (the wind in ``pf``): pass a copy."""
    pf = model.pf
    midx = sensing.idx
    cw, cf, sw, sf = delays
    mon_idx, mon_trim, mon_wrap, mon_ref, base, bmap, keep = monitor
    against = base.shape[1] > 0
    keeping = keep.shape[0] > 0
    act = model.act
    nx = x0.shape[0]
    nu = utrim.shape[0]
    ny = Y.shape[1]
    nm = midx.shape[0]
    ne = eidx.shape[0]
    nmon = mon_idx.shape[0]
    nc = law.A.shape[0]
    x = x0.copy()
    xp = np.empty(nx)
    y = np.empty(ny)
    y2 = np.empty(ny)
    y_s = np.empty(ny)
    xd_s = np.empty(nx)
    work = np.empty((7, max(nx, ny, dyn.N_SCRATCH)))
    cwork = work[6]
    m = np.empty(nm)
    mf = np.empty(nm)
    md = np.empty(nm)
    w = np.empty(R.shape[1] + nm)
    e = np.zeros(ne)
    xc = np.zeros(nc)
    xcn = np.empty(nc)
    Lu = cw + 2
    uring = np.empty((Lu, nu))
    Ls = sw + 2
    mring = np.empty((Ls, nm))
    ucmd = utrim.copy()
    ua = utrim.copy()
    for j in range(nmon):
        stats[j, ST_PEAK] = 0.0
        stats[j, ST_SUMSQ] = 0.0
        stats[j, ST_FINAL] = np.nan
        stats[j, ST_UPEAK] = 0.0
    unw = np.zeros(nmon)
    # effector limits: clipped[e] (the command of the step before beyond the travel), pos[e]
    # (the position at that step's start); a step counts once per effector, clipped or rated
    clipped = np.zeros(ne, dtype=np.bool_)
    pos = np.zeros(ne)
    n_sat = 0
    for i in range(3):
        pf[dyn.P_WIND + i] = wind0[i]
    has_gust = gust.shape[0] > 0
    # A frame's measurement evaluates the model at the step's state with the input of the step
    # before: reused as the step's first RK4 stage (its actuator rows patched) unless gusts change
    # the wind in between; one evaluation in five saved at one step per frame.
    reuse = not has_gust and all_actuated(act, eidx)
    # A fraction cf of a step of computation delay: the input changes cf dt into every step.
    # RK4 then steps on the grid s_k = t_k + cf dt, where the input is constant over a step,
    # and the state at the frame time t_k (measured, logged, judged) is the step's dense output
    # (integrate.hermite, O(h^4) like RK4 itself), from the end derivative the next step's first
    # stage reuses: five evaluations a step, where two RK4 sub-steps cost seven.
    dense = cf > 0.0
    xt = x0.copy()  # dense: the state at the frame time t_k (x is the state at s_k)
    xd1 = np.empty(nx)  # dense: the derivatives at (s_k, x) with the input of the step before
    if dense:
        if has_gust:
            _gust_wind(pf, wind0, gust[0], x)
        # outputs at t_0, then the trim input held to s_0
        dyn.evaluate(0.0, x, utrim, model, work[0, :nx], y_s, cwork, 1.0)
        rk4_rest(0.0, x, utrim, cf * dt, model, work)
        dyn.evaluate(cf * dt, x, utrim, model, xd1, y2, cwork, 0.0)
    status = ST_COMPLETED
    rows = n + 1
    for k in range(n):
        t = k * dt
        if k % spf == 0:
            f = k // spf
            if dense:  # the outputs at (t_k, xt) were evaluated at the end of the step before
                measurements(xt, y_s, sensing, NZ[f], m)
            else:
                measure(t, x, ua, model, xd_s, y_s, cwork, sensing, NZ[f], m)
            for j in range(nm):
                if f == 0 or lag_a[j] == 1.0:  # no lag: the measurement itself, bit for bit
                    mf[j] = m[j]
                else:
                    mf[j] += lag_a[j] * (m[j] - mf[j])
                mring[f % Ls, j] = mf[j]
            fa = max(f - sw, 0)
            fb = max(f - sw - 1, 0)
            for j in range(nm):
                if sf == 0.0:
                    md[j] = mring[fa % Ls, j]
                else:
                    md[j] = (1.0 - sf) * mring[fa % Ls, j] + sf * mring[fb % Ls, j]
            ok = law_step(law, R[f], md, w, e, xc, xcn)
            if not ok:
                status = ST_CONTROLLER
                rows = k + 1
                break
            for i in range(nu):
                ucmd[i] = utrim[i]
            for i in range(ne):
                ucmd[eidx[i]] += e[i]
        for i in range(nu):
            uring[k % Lu, i] = ucmd[i]
        ka = k - cw
        for i in range(nu):
            ua[i] = uring[ka % Lu, i] if ka >= 0 else utrim[i]
        if has_gust:
            _gust_wind(pf, wind0, gust[k], x)
        for i in range(nx):
            xp[i] = x[i]
        if not dense:  # one RK4 step over [t_k, t_k+1] with ua; y: the outputs at t_k
            if reuse and k % spf == 0:
                rk4_step_from_measurement(t, x, ua, dt, model, y, work, xd_s, y_s)
            else:
                rk4_step(t, x, ua, dt, model, y, work, 1.0)
            xr = xp
            yr = y
        else:  # one RK4 step over [s_k, s_k+1] with ua; row k: xt and y_s
            k1 = work[0, :nx]
            if reuse:
                for i in range(nx):
                    k1[i] = xd1[i]
                dyn.actuator_rates(xp, ua, act, k1)
            else:
                dyn.evaluate(t + cf * dt, xp, ua, model, k1, y2, cwork, 0.0)
            rk4_rest(t + cf * dt, x, ua, dt, model, work)
            xr = xt
            yr = y_s
        if log:
            for i in range(nx):
                X[k, i] = xr[i]
            for i in range(ny):
                Y[k, i] = yr[i]
            for i in range(nu):
                U[k, i] = ua[i]
        st = check(xr, yr, env)
        if st != ST_COMPLETED:
            status = st
            rows = k + 1
            break
        n_sat += _limited(k, yr, ua, act, eidx, dt, clipped, pos)
        for j in range(nmon):
            v = _signal(yr, xr, mon_idx[j], ny, nx) - mon_trim[j]
            if mon_wrap[j]:
                v = wrap_angle_kernel(v)
            if keeping:
                keep[k, j] = v
            if against:
                v -= base[k, bmap[j]]
                unw[j] = v
            elif mon_wrap[j]:
                if k == 0:
                    unw[j] = v
                else:
                    unw[j] += wrap_angle_kernel(v - unw[j])
            else:
                unw[j] = v
            if k >= k_from:
                a = abs(v)
                if a > stats[j, ST_PEAK]:
                    stats[j, ST_PEAK] = a
                a = abs(unw[j])
                if a > stats[j, ST_UPEAK]:
                    stats[j, ST_UPEAK] = a
            d = v - mon_ref[k, j]
            stats[j, ST_SUMSQ] += d * d
            stats[j, ST_FINAL] = v
        if dense:  # the next frame time t_k+1 = s_k+1 - cf dt: its state and outputs
            dyn.evaluate(t + (1.0 + cf) * dt, x, ua, model, xd1, y2, cwork, 0.0)
            hermite(xp, work[0, :nx], x, xd1, dt, 1.0 - cf, xt)
            dyn.evaluate(t + dt, xt, ua, model, xd_s, y_s, cwork, 1.0)
    if status == ST_COMPLETED:  # the last row: outputs at the final state (checked, as the runner does)
        if dense:
            xr = xt
        else:
            dyn.evaluate(n * dt, x, ua, model, xd_s, y_s, cwork, 1.0)
            xr = x
        status = check(xr, y_s, env)
        n_sat += _limited(n, y_s, ua, act, eidx, dt, clipped, pos)
        if log:
            for i in range(nx):
                X[n, i] = xr[i]
            for i in range(nu):
                U[n, i] = ua[i]
            for i in range(ny):
                Y[n, i] = y_s[i]
    return rows, status, n_sat * dt
