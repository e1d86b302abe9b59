"""The linear prediction: the autopilot of a flight flying a linear plant, sampled exactly at the
simulation step, with the flight's commands and measurement errors.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import scipy.linalg
from flightsim.autopilots.base import Autopilot, OperatingPoint
from flightsim.autopilots.threads import one_blas_thread
from flightsim.closedloop.kernels import Law, SampledPlant, affine_row, law_step
from flightsim.closedloop.preflight import FlightError
from flightsim.closedloop.records import LinearPrediction
from flightsim.jit import numba


def _plant_sys(linear) -> ct.StateSpace:
    sys = getattr(linear, "sys", linear)
    if not isinstance(sys, ct.StateSpace):
        raise FlightError(f"linear: expected a LinearModel or a control.StateSpace, got "
                          f"{type(linear).__name__}")
    return sys


def _sampled(sys: ct.StateSpace, dt: float) -> tuple[np.ndarray, np.ndarray]:
    A, B = np.asarray(sys.A, dtype=float), np.asarray(sys.B, dtype=float)
    n, m = B.shape
    if sys.isdtime(strict=True):
        if sys.dt is True or not math.isclose(sys.dt, dt, rel_tol=1e-9):
            raise FlightError(f"linear: a discrete plant must have the simulation step {dt} s as "
                              f"its period, got {sys.dt}")
        return A, B
    Mx = np.zeros((n + m, n + m))
    Mx[:n, :n] = A * dt
    Mx[:n, n:] = B * dt
    with one_blas_thread():  # bits independent of BLAS's threads (autopilots/threads.py)
        E = scipy.linalg.expm(Mx)
    return E[:n, :n], E[:n, n:]


@numba.njit(cache=True, error_model="numpy", _nrt=False, nogil=True)
def _linear_loop(plant, law, R, NZ, eidx, spf, n, Xl, Ul, xp, xpn, u, m, w, e, xc, xcn):
    """The linear prediction of a discrete linear law on the sampled plant, compiled.

    The same arithmetic as the frame loop of :func:`predict_linear` with the law's
    ``update`` (``e = C xc + D w``, ``xc <- A xc + B w``, ``w = [commands; measurements]``).
    ``plant`` is a :class:`SampledPlant`.
    """
    P, G, Cm, Dm = plant
    nxp = xp.shape[0]
    nup = u.shape[0]
    nm = m.shape[0]
    ne = e.shape[0]
    k = 0
    f = 0
    while k < n:
        for i in range(nm):
            m[i] = affine_row(Cm, Dm, i, xp, u, nxp, nup) + NZ[f, i]
        law_step(law, R[f], m, w, e, xc, xcn)
        for j in range(nup):
            u[j] = 0.0
        for i in range(ne):
            u[eidx[i]] = e[i]
        steps = min(spf, n - k)
        for q in range(steps + 1):
            Pq, Gq = P[q], G[q]
            for i in range(nxp):
                xpn[i] = affine_row(Pq, Gq, i, xp, u, nxp, nup)
            if q < steps:
                for i in range(nxp):
                    Xl[k + q, i] = xpn[i]
                for j in range(nup):
                    Ul[k + q, j] = u[j]
        for i in range(nxp):
            xp[i] = xpn[i]
        k += steps
        f += 1
    for i in range(nxp):
        Xl[n, i] = xp[i]
    for j in range(nup):
        Ul[n, j] = u[j]


def predict_linear(linear, autopilot: Autopilot, op: OperatingPoint, R: np.ndarray,
                   NZ: np.ndarray, dt: float, spf: int, n: int, t0: float = 0.0) -> LinearPrediction:
    """Fly ``autopilot`` on a linear plant: the linear prediction of a flight.

    The plant is sampled exactly at the simulation step (zero-order hold), the
    autopilot runs every ``spf`` steps as in the nonlinear flight, with the same
    command table ``R`` and measurement errors ``NZ`` (one row per frame).

    Parameters
    ----------
    linear : LinearModel or control.StateSpace
        Inputs named like controls; the autopilot's measurements among its outputs
        (first) or states.
    autopilot : Autopilot
        Reset here before flying.
    op : OperatingPoint
    R, NZ : numpy.ndarray
        Commands and measurement errors per frame.
    dt : float
        Simulation step, s.
    spf : int
        Steps per control frame.
    n : int
        Number of steps (rows n + 1).
    t0 : float

    Returns
    -------
    LinearPrediction
    """
    sys = _plant_sys(linear)
    outs, sts, ins = list(sys.output_labels), list(sys.state_labels), list(sys.input_labels)
    missing = [e for e in autopilot.effectors if e not in ins]
    if missing:
        raise FlightError(f"linear: the plant has no input for effectors {missing}; its inputs: "
                          f"{', '.join(ins)}")
    C, D = np.asarray(sys.C, dtype=float), np.asarray(sys.D, dtype=float)
    nxp, nup = C.shape[1], D.shape[1]
    # measurement rows from [C; I] and [D; 0]
    Cz = np.vstack([C, np.eye(nxp)])
    Dz = np.vstack([D, np.zeros((nxp, nup))])
    rows = []
    for mname in autopilot.measurements:
        if mname in outs:
            rows.append(outs.index(mname))
        elif mname in sts:
            rows.append(len(outs) + sts.index(mname))
        else:
            raise FlightError(f"linear: the plant has no output or state {mname!r} that the "
                              f"autopilot measures; outputs: {', '.join(outs)}; states: "
                              f"{', '.join(sts)}")
    Cm, Dm = Cz[rows], Dz[rows]
    Phi, Gam = _sampled(sys, dt)
    # x after j steps of a held u: P[j] x + G[j] u, j = 0..spf
    P = np.empty((spf + 1, nxp, nxp))
    G = np.empty((spf + 1, nxp, nup))
    P[0], G[0] = np.eye(nxp), 0.0
    for j in range(spf):
        P[j + 1] = Phi @ P[j]
        G[j + 1] = Phi @ G[j] + Gam
    eidx = [ins.index(e) for e in autopilot.effectors]
    Xl = np.empty((n + 1, nxp))
    Ul = np.empty((n + 1, nup))
    xp = np.zeros(nxp)
    u = np.zeros(nup)
    autopilot.reset(op)
    law = autopilot.discrete_law()
    if law is not None:  # a linear law: the frame loop below, compiled (a Python call per frame otherwise)
        nm, ne, nc = len(autopilot.measurements), len(autopilot.effectors), law.nstates
        plant = SampledPlant(P, G, np.ascontiguousarray(Cm), np.ascontiguousarray(Dm))
        _linear_loop(plant, Law(law.A, law.B, law.C, law.D), np.ascontiguousarray(R, dtype=float),
                     np.ascontiguousarray(NZ, dtype=float), np.array(eidx, dtype=np.int64), spf, n, Xl,
                     Ul, xp, np.empty(nxp), u, np.empty(nm), np.empty(R.shape[1] + nm), np.empty(ne),
                     np.zeros(nc), np.empty(nc))
        Yl = Xl @ C.T + Ul @ D.T
        return LinearPrediction(t=t0 + dt * np.arange(n + 1), outputs=tuple(outs), states=tuple(sts),
                                inputs=tuple(ins), Y=Yl, X=Xl, U=Ul)
    k = 0
    f = 0
    while k < n:
        m = Cm @ xp + Dm @ u + NZ[f]
        e = np.asarray(autopilot.update(t0 + k * dt, m, R[f].copy()), dtype=float).reshape(-1)
        u = np.zeros(nup)
        u[eidx] = e
        steps = min(spf, n - k)
        Xl[k:k + steps] = P[:steps] @ xp + G[:steps] @ u
        Ul[k:k + steps] = u
        xp = P[steps] @ xp + G[steps] @ u
        k += steps
        f += 1
    Xl[n] = xp
    Ul[n] = u
    Yl = Xl @ C.T + Ul @ D.T
    return LinearPrediction(t=t0 + dt * np.arange(n + 1), outputs=tuple(outs), states=tuple(sts),
                            inputs=tuple(ins), Y=Yl, X=Xl, U=Ul)
