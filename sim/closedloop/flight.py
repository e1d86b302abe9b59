"""The closed-loop runner: an autopilot flies the nonlinear aircraft, and its linear model.

:func:`fly` integrates the nonlinear aircraft (RK4 at the simulation step, with
its actuator, engine and sensor dynamics and limits) while an autopilot
(:class:`flightsim.autopilots.base.Autopilot`) runs at its own rate with a
zero-order hold. At each control frame the runner reads the autopilot's
measurements (aircraft outputs, sensor readings or states, plus optional noise
and bias from a seeded generator), subtracts their trim values, samples the
command profiles, calls the controller, and holds ``trim + output`` on the
effectors until the next frame.

Two paths run the controller:

* ``"compiled"``: a linear controller (one whose ``discrete_law()`` gives a
  :class:`~flightsim.autopilots.base.DiscreteLaw`, as every design of the library
  does) runs inside the compiled loop: no Python call per control frame.
* ``"python"``: any plugin; the compiled loop runs one control period at a time
  and the plugin's ``update`` is called between periods.

Both make the same arithmetic on the same numbers, so the same linear controller
flies the same flight on either path (to round-off of its matrix products).

With a linear plant (a :class:`flightsim.analysis.linearize.LinearModel` or a named
python-control state space whose inputs are effectors and whose outputs or
states include the measurements), the same autopilot also flies the linear model,
sampled exactly (zero-order hold at the simulation step), with the same commands
and measurement errors: the linear prediction beside the nonlinear flight.

A flight that diverges (non-finite numbers, or the aircraft leaving its
envelope, or a non-finite controller output) stops with the reason and keeps
its log up to that point.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import control as ct
import numpy as np
import scipy.linalg
from flightsim.autopilots.base import Autopilot, DiscreteLaw, OperatingPoint
from flightsim.closedloop.profiles import Profile, as_profile, sample
from flightsim.core import dynamics as dyn
from flightsim.core.aircraft import Aircraft
from flightsim.core.integrate import (
    ENV_ALPHA_MAX,
    ENV_ALPHA_MIN,
    ENV_BETA_MAX,
    ENV_H_MAX,
    ENV_H_MIN,
    ENV_V_MAX,
    ENV_V_MIN,
    ST_ALPHA_HIGH,
    ST_ALPHA_LOW,
    ST_BETA,
    ST_COMPLETED,
    ST_CONTROLLER,
    ST_H_HIGH,
    ST_H_LOW,
    ST_V_HIGH,
    ST_V_LOW,
    STATUS,
    check,
    envelope_vector,
    make_work,
    rk4_step,
)
from flightsim.core.params import Params, build, evaluate
from flightsim.core.simulate import FlightInterrupted, FlightLog
from flightsim.core.units import wrap_angle
from flightsim.jit import numba, typed
from flightsim.output_checks import check_log_size

#: derived signals the runner can measure besides outputs and states
DERIVED = ("p_s", "r_s")
_DERIVED_DOC = {"p_s": "roll rate, stability axes (p cos alpha + r sin alpha)",
                "r_s": "yaw rate, stability axes (r cos alpha - p sin alpha)"}
#: outputs whose perturbation is wrapped into (-pi, pi]
_WRAPPED = ("phi", "psi", "chi")
#: the largest default simulation step, s
DT_MAX_DEFAULT = 0.005


#: steps of one compiled segment when nothing streams (about 0.1 s of work: how soon Ctrl-C lands)
INTERRUPT_STEPS = 4096


class FlightError(ValueError):
    """A closed-loop flight was asked for with inputs that do not fit together."""


# ------------------------------------------------------------------------------ compiled parts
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
    dyn.evaluate(t, x, u, model, xdot, y, cw)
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
        e[i] = _affine_row(law.C, law.D, i, xc, w, nc, nw)
        if not np.isfinite(e[i]):
            ok = False
    for i in range(nc):
        xcn[i] = _affine_row(law.A, law.B, i, xc, w, nc, nw)
    for i in range(nc):
        xc[i] = xcn[i]
    return ok


@numba.njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def _affine_row(M, N, i, x, w, nx, nw):
    """Row ``i`` of ``M x + N w`` over the first ``nx`` and ``nw`` entries, summed in that order
    (the order fixes the bits: both flight paths and the linear prediction share it)."""
    s1 = 0.0
    for j in range(nx):
        s1 += M[i, j] * x[j]
    s2 = 0.0
    for j in range(nw):
        s2 += N[i, j] * w[j]
    return s1 + s2


# nogil: a recorder thread sends the rows already flown while the next segment flies
@numba.njit(cache=True, error_model="numpy", _nrt=False, nogil=True)
def _closed_loop(t0, dt, spf, k0, k1, model, env, law, xc, utrim, eidx, sensing, R, NZ, rec, scr):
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
        rk4_step(t, xk, u, dt, model, Y[k], work)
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
    dyn.evaluate(t, X[n], U[n], model, work[0], Y[n], work[6])


@numba.njit(cache=True, error_model="numpy", _nrt=False, nogil=True)
def _segment(t0, dt, k0, nsteps, u, model, env, X, Y, U, work, sensing, noise, m, xd_s, y_s):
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
        rk4_step(t0 + k * dt, xk, uk, dt, model, Y[k], work)
        st = check(X[k], Y[k], env)
        if st != ST_COMPLETED:
            return k + 1, st
    k = k0 + nsteps
    measure(t0 + k * dt, X[k], u, model, xd_s, y_s, work[6], sensing, noise, m)
    return k, ST_COMPLETED


# ------------------------------------------------------------------------------ records
@dataclass
class LinearPrediction:
    """The autopilot flying the linear model: perturbations about trim, one row per log row.

    Attributes
    ----------
    t : numpy.ndarray
        s.
    outputs, states, inputs : tuple of str
        The plant's signal names.
    Y, X, U : numpy.ndarray
        Plant outputs, states and inputs (perturbations), one row per time.
    method : str
        How the plant was sampled (``"zoh"`` at the simulation step).
    """

    t: np.ndarray
    outputs: tuple[str, ...]
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    Y: np.ndarray
    X: np.ndarray
    U: np.ndarray
    method: str = "zoh"

    def __getitem__(self, name: str) -> np.ndarray:
        for names, arr in ((self.outputs, self.Y), (self.states, self.X), (self.inputs, self.U)):
            if name in names:
                return arr[:, names.index(name)]
        raise KeyError(f"linear prediction has no signal {name!r}; outputs: {', '.join(self.outputs)}"
                       f"; states: {', '.join(self.states)}; inputs: {', '.join(self.inputs)}")

    def to_dict(self) -> dict:
        """Plain data: ``{"t", "outputs": {name: [...]}, "states": {...}, "inputs": {...}}``."""
        return {"t": self.t.tolist(), "method": self.method,
                "outputs": {n: self.Y[:, i].tolist() for i, n in enumerate(self.outputs)},
                "states": {n: self.X[:, i].tolist() for i, n in enumerate(self.states)},
                "inputs": {n: self.U[:, i].tolist() for i, n in enumerate(self.inputs)}}


@dataclass
class Flight:
    """The record of one closed-loop flight.

    Attributes
    ----------
    log : FlightLog
        The nonlinear flight: states, outputs, inputs (absolute, as applied), one
        row per simulation step.
    commands, measurements, effectors : tuple of str
        The autopilot's declaration (measurements as the autopilot names them).
    command_values : numpy.ndarray
        Commands as the autopilot received them (perturbations about trim), held
        per row.
    measured : numpy.ndarray
        Measurements as the autopilot received them (perturbations, with noise and
        bias), held per row.
    controller_output : numpy.ndarray
        What the autopilot returned (effector perturbations), held per row.
    trim : dict of str to float
        Trim values of every commanded and measured signal and every effector.
    signals : dict of str to str
        Autopilot name -> runner signal name, where they differ.
    linear : LinearPrediction or None
    reason : str
        ``"completed"`` or why and when the flight stopped.
    meta : dict
        Path, rates, discretization, seed, noise, autopilot description, ...
    """

    log: FlightLog
    commands: tuple[str, ...]
    measurements: tuple[str, ...]
    effectors: tuple[str, ...]
    command_values: np.ndarray
    measured: np.ndarray
    controller_output: np.ndarray
    trim: dict
    signals: dict
    linear: LinearPrediction | None
    reason: str
    meta: dict = field(default_factory=dict)

    @property
    def t(self) -> np.ndarray:
        """Time, s."""
        return self.log.t

    @property
    def status(self) -> str:
        """``"completed"`` or the kind of stop (one of :data:`STATUS`)."""
        return self.log.status

    @property
    def completed(self) -> bool:
        """True when the flight ran its whole duration."""
        return self.log.completed

    def __getitem__(self, name: str) -> np.ndarray:
        """A column of the nonlinear log (absolute), or a derived signal ``p_s``/``r_s``."""
        if name in DERIVED:
            a, p, r = self.log["alpha"], self.log["p"], self.log["r"]
            return p * np.cos(a) + r * np.sin(a) if name == "p_s" else r * np.cos(a) - p * np.sin(a)
        return self.log[name]

    def command(self, name: str) -> np.ndarray:
        """The absolute command on ``name`` (trim plus the profile), per row."""
        j = _index(self.commands, name, "command")
        return self.trim[name] + self.command_values[:, j]

    def response(self, name: str) -> np.ndarray:
        """The nonlinear perturbation of an autopilot-named signal about its trim, per row."""
        sig = self.signals.get(name, name)
        d = self[sig] - self.trim[name]
        return wrap_angle(d) if sig in _WRAPPED else d

    def linear_response(self, name: str) -> np.ndarray:
        """The linear prediction of a signal (perturbation, the plant's naming), per row."""
        if self.linear is None:
            raise KeyError("this flight has no linear prediction (fly(..., linear=model))")
        return self.linear[name]

    def output(self, name: str) -> np.ndarray:
        """The controller output for effector ``name`` (perturbation), per row."""
        return self.controller_output[:, _index(self.effectors, name, "effector")]

    def to_dict(self) -> dict:
        """Plain data: the nonlinear log, commands, measurements, controller outputs, linear."""
        return {
            "t": self.t.tolist(),
            "status": self.status,
            "reason": self.reason,
            "nonlinear": self.log.to_dict(),
            "commands": {n: self.command(n).tolist() for n in self.commands},
            "command_perturbations": {n: self.command_values[:, j].tolist()
                                      for j, n in enumerate(self.commands)},
            "measurements": {n: self.measured[:, j].tolist() for j, n in enumerate(self.measurements)},
            "controller_output": {n: self.controller_output[:, j].tolist()
                                  for j, n in enumerate(self.effectors)},
            "trim": dict(self.trim),
            "signals": dict(self.signals),
            "linear": None if self.linear is None else self.linear.to_dict(),
            "meta": self.meta,
        }

    def to_json(self, path: str | Path | None = None) -> str:
        """JSON text of :meth:`to_dict`; also written to ``path`` if given."""
        s = json.dumps(self.to_dict())
        if path is not None:
            Path(path).write_text(s)
        return s


def _index(names, name, what) -> int:
    try:
        return names.index(name)
    except ValueError:
        raise KeyError(f"unknown {what} {name!r}; known: {', '.join(names)}") from None


# ------------------------------------------------------------------------------ set-up helpers
def trim_vectors(params: Params, trim_point) -> tuple[np.ndarray, np.ndarray]:
    """The full state and input vectors of a trim point.

    Parameters
    ----------
    params : Params
    trim_point : object
        A :class:`flightsim.analysis.trim.TrimPoint` (``.x``, ``.u``), any object with
        ``.state`` and ``.controls`` (arrays, or dicts by name), or a
        ``(state, controls)`` pair.

    Returns
    -------
    x0, u0 : numpy.ndarray

    Raises
    ------
    FlightError
        If the vectors do not fit the aircraft.
    """
    if isinstance(trim_point, tuple) and len(trim_point) == 2:
        x, u = trim_point
    elif isinstance(getattr(trim_point, "x", None), np.ndarray) and hasattr(trim_point, "u"):
        x, u = trim_point.x, trim_point.u
    elif hasattr(trim_point, "state") and hasattr(trim_point, "controls"):
        x, u = trim_point.state, trim_point.controls
    else:
        raise FlightError(f"trim_point: expected a TrimPoint, an object with .state and .controls, "
                          f"or a (state, controls) pair; got {type(trim_point).__name__}")
    if isinstance(x, Mapping):
        x = [x[n] for n in params.state_names]
    if isinstance(u, Mapping):
        u = params.input_vector(dict(u))
    x = np.array(x, dtype=np.float64).reshape(-1)
    u = np.array(u, dtype=np.float64).reshape(-1)
    if x.shape != (params.nx,) or u.shape != (params.nu,):
        raise FlightError(f"trim_point: expected {params.nx} states and {params.nu} inputs, got "
                          f"{x.size} and {u.size}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(u))):
        raise FlightError("trim_point: state and controls must be finite")
    return x, u


def signal_index(params: Params, name: str) -> int:
    """Index of a measurable signal in ``[outputs, states, p_s, r_s]``.

    Outputs (air data, angles, rates, sensor readings by sensor name) come first,
    then states (``act_*``, ``u``, ...), then the stability-axis rates.

    Raises
    ------
    FlightError
        For an unknown name (the message lists what can be measured).
    """
    if name in params.output_indices:
        return params.output_indices[name]
    if name in params.state_indices:
        return params.ny + params.state_indices[name]
    if name in DERIVED:
        return params.ny + params.nx + DERIVED.index(name)
    raise FlightError(f"unknown signal {name!r}: expected an output ({', '.join(params.output_names)}),"
                      f" a state ({', '.join(params.state_names)}) or one of {', '.join(DERIVED)}")


def signal_values(params: Params, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    a, p, r = y[dyn.Y_ALPHA], y[dyn.Y_P], y[dyn.Y_R]
    return np.concatenate([y, x, [p * np.cos(a) + r * np.sin(a), r * np.cos(a) - p * np.sin(a)]])


def _noise_table(params: Params, measurements, sig_names, n_frames, noise, bias, sensor_errors,
                 rng) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    std = np.zeros(len(measurements))
    off = np.zeros(len(measurements))
    sensors = params.aircraft.sensors
    for j, sig in enumerate(sig_names):
        if sensor_errors and sig in sensors:
            std[j] = sensors[sig].noise_std
            off[j] = sensors[sig].bias
    for what, table, vec in (("noise", noise, std), ("bias", bias, off)):
        for k, v in (table or {}).items():
            if k not in measurements:
                raise FlightError(f"{what}: {k!r} is not a measurement of the autopilot "
                                  f"({', '.join(measurements)})")
            if not (isinstance(v, int | float) and math.isfinite(v)) or (what == "noise" and v < 0):
                raise FlightError(f"{what}[{k!r}]: expected a finite number"
                                  f"{' >= 0' if what == 'noise' else ''}, got {v!r}")
            vec[measurements.index(k)] = v
    table = off + std * rng.standard_normal((n_frames, len(measurements)))
    return np.ascontiguousarray(table), std, off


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
            m[i] = _affine_row(Cm, Dm, i, xp, u, nxp, nup) + NZ[f, i]
        law_step(law, R[f], m, w, e, xc, xcn)
        for j in range(nup):
            u[j] = 0.0
        for i in range(ne):
            u[eidx[i]] = e[i]
        steps = min(spf, n - k)
        for q in range(steps + 1):
            Pq, Gq = P[q], G[q]
            for i in range(nxp):
                xpn[i] = _affine_row(Pq, Gq, i, xp, u, nxp, nup)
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


def stop_reason(params: Params, status: int, t: float, y: np.ndarray, env: np.ndarray,
                 e: np.ndarray, effectors) -> str:
    if status == ST_COMPLETED:
        return "completed"
    head = f"{STATUS[status]} at t = {t:.6g} s"
    deg = math.degrees
    if status in (ST_ALPHA_LOW, ST_ALPHA_HIGH):
        lim = env[ENV_ALPHA_MIN] if status == ST_ALPHA_LOW else env[ENV_ALPHA_MAX]
        return f"{head}: alpha = {deg(y[dyn.Y_ALPHA]):.4g} deg, limit {deg(lim):.4g} deg"
    if status == ST_BETA:
        return f"{head}: beta = {deg(y[dyn.Y_BETA]):.4g} deg, limit +-{deg(env[ENV_BETA_MAX]):.4g} deg"
    if status in (ST_V_LOW, ST_V_HIGH):
        lim = env[ENV_V_MIN] if status == ST_V_LOW else env[ENV_V_MAX]
        return f"{head}: V = {y[dyn.Y_V]:.6g} ft/s, limit {lim:.6g} ft/s"
    if status in (ST_H_LOW, ST_H_HIGH):
        lim = env[ENV_H_MIN] if status == ST_H_LOW else env[ENV_H_MAX]
        return f"{head}: altitude = {y[dyn.Y_H]:.6g} ft, limit {lim:.6g} ft"
    if status == ST_CONTROLLER:
        bad = [n for n, v in zip(effectors, e, strict=True) if not np.isfinite(v)]
        return f"{head}: the autopilot returned {', '.join(bad)} = non-finite"
    return head


# ------------------------------------------------------------------------------ shared by the runners
def check_autopilot_call(autopilot, duration) -> None:
    """The checks every runner makes of its autopilot and duration."""
    if not isinstance(autopilot, Autopilot):
        raise FlightError(f"autopilot: expected an Autopilot, got {type(autopilot).__name__}")
    if not (isinstance(duration, int | float) and math.isfinite(duration) and duration > 0):
        raise FlightError(f"duration: expected a positive time in s, got {duration!r}")


def steps_per_frame(autopilot: Autopilot, dt: float) -> int:
    """Simulation steps per control frame; the period must be a whole number of steps."""
    period = autopilot.dt
    spf = round(period / dt)
    if spf < 1 or abs(spf * dt - period) > 1e-9 * period:
        raise FlightError(f"dt: the control period {period:g} s ({autopilot.rate_hz:g} Hz) must be "
                          f"a whole number of simulation steps; {dt:g} s gives {period / dt:.6g}")
    return spf


@dataclass
class FlightSetup:
    """What a runner resolves before flying: names to indices, the trim, commands and noise.

    Built by :func:`setup_flight` from the autopilot's declaration and the values ``z0`` of
    every signal (:func:`signal_index` layout) and ``u0`` of every input at the trim point;
    the same for our plant and for JSBSim's.
    """

    sig: dict[str, str]
    midx: np.ndarray
    cidx: list[int]
    eidx: np.ndarray
    commands: dict[str, Profile]
    trim: dict[str, float]
    op: OperatingPoint
    mtrim: np.ndarray
    mwrap: np.ndarray
    n: int
    R: np.ndarray
    NZ: np.ndarray
    noise_std: np.ndarray
    bias: np.ndarray

    def meta(self, autopilot: Autopilot, seed, spf: int, path: str, discretization) -> dict:
        """The flight's description (``Flight.meta`` beyond the log's)."""
        return {"path": path, "rate_hz": autopilot.rate_hz, "steps_per_frame": spf,
                "discretization": discretization, "autopilot": autopilot.to_dict(),
                "seed": seed if isinstance(seed, int) else None,
                "noise_std": dict(zip(autopilot.measurements, self.noise_std.tolist(), strict=True)),
                "bias": dict(zip(autopilot.measurements, self.bias.tolist(), strict=True)),
                "commands": {k: p.to_dict() for k, p in self.commands.items()}}

    def flight(self, autopilot: Autopilot, log: FlightLog, spf: int, measured, controller_output,
               linear, reason: str, meta: dict) -> Flight:
        """The :class:`Flight` over ``log``'s rows."""
        return Flight(log=log, commands=autopilot.commands, measurements=autopilot.measurements,
                      effectors=autopilot.effectors, command_values=held(self.R, spf, len(log.t)),
                      measured=measured, controller_output=controller_output, trim=self.trim,
                      signals={k: v for k, v in self.sig.items() if k != v}, linear=linear,
                      reason=reason, meta=meta)


def setup_flight(params: Params, autopilot: Autopilot, trim_point, z0: np.ndarray, u0: np.ndarray,
                 commands, signals, duration: float, dt: float, spf: int, t0: float, noise, bias,
                 sensor_errors: bool, seed) -> FlightSetup:
    """Resolve an autopilot's names on ``params``, its trim, the command and noise tables.

    Raises
    ------
    FlightError
        A signal, effector or command that does not resolve.
    """
    signals = dict(signals or {})
    for k in signals:
        if k not in autopilot.measurements and k not in autopilot.commands:
            raise FlightError(f"signals: {k!r} is neither a measurement nor a command of "
                              f"{autopilot.name}")
    sig = {n: signals.get(n, n) for n in autopilot.measurements + autopilot.commands}
    midx = np.array([signal_index(params, sig[n]) for n in autopilot.measurements], dtype=np.int64)
    cidx = [signal_index(params, sig[n]) for n in autopilot.commands]
    for e in autopilot.effectors:
        if e not in params.input_indices:
            raise FlightError(f"{autopilot.name} drives {e!r}, which is not a control of "
                              f"{params.aircraft.name}; controls: {', '.join(params.input_names)}")
    eidx = np.array([params.input_indices[e] for e in autopilot.effectors], dtype=np.int64)
    commands = dict(commands or {})
    for k in commands:
        if k not in autopilot.commands:
            raise FlightError(f"commands: {autopilot.name} follows no command {k!r}; it follows "
                              f"{', '.join(autopilot.commands) or 'none'}")
        commands[k] = as_profile(commands[k])
    trim = {n: float(z0[i]) for n, i in zip(autopilot.measurements, midx, strict=True)}
    trim.update({n: float(z0[i]) for n, i in zip(autopilot.commands, cidx, strict=True)})
    trim.update({e: float(u0[i]) for e, i in zip(autopilot.effectors, eidx, strict=True)})
    op = OperatingPoint(measurements={n: trim[n] for n in autopilot.measurements},
                        commands={n: trim[n] for n in autopilot.commands},
                        effectors={n: trim[n] for n in autopilot.effectors}, source=trim_point)
    mtrim = np.array([trim[n] for n in autopilot.measurements])
    mwrap = np.array([sig[n] in _WRAPPED for n in autopilot.measurements], dtype=np.bool_)
    n = int(round(duration / dt))
    n_frames = -(-n // spf)
    R = np.ascontiguousarray(sample(commands, autopilot.commands, t0 + dt * spf * np.arange(n_frames)))
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    NZ, std, off = _noise_table(params, autopilot.measurements, [sig[m] for m in autopilot.measurements],
                                n_frames, noise, bias, sensor_errors, rng)
    return FlightSetup(sig, midx, cidx, eidx, commands, trim, op, mtrim, mwrap, n, R, NZ, std, off)


# ------------------------------------------------------------------------------ the runner
def fly(
    aircraft: Aircraft | Params,
    trim_point,
    autopilot: Autopilot,
    commands: Mapping[str, Profile | float] | None = None,
    duration: float = 10.0,
    dt: float | None = None,
    *,
    linear=None,
    signals: Mapping[str, str] | None = None,
    path: str = "auto",
    noise: Mapping[str, float] | None = None,
    bias: Mapping[str, float] | None = None,
    sensor_errors: bool = True,
    seed: int | np.random.Generator | None = 0,
    t0: float = 0.0,
    on_chunk: Callable[[Flight, int, int], None] | None = None,
    chunk_s: float = 1.0,
) -> Flight:
    """Fly an autopilot on the nonlinear aircraft (and on its linear model).

    Parameters
    ----------
    aircraft : Aircraft or Params
    trim_point : TrimPoint or (state, controls)
        Where the flight starts and what the perturbations are about
        (see :func:`trim_vectors`).
    autopilot : Autopilot
        Reset before the flight (and before the linear prediction).
    commands : dict of str to Profile or float, optional
        A profile per commanded signal, perturbation about trim in internal units
        (rad, ft/s); a signal without one is held at trim. Sampled at each control
        frame.
    duration : float
        s.
    dt : float, optional
        Simulation (RK4) step, s; the control period must be a whole number of
        steps. Default: the control period divided into steps of at most
        :data:`DT_MAX_DEFAULT`.
    linear : LinearModel or control.StateSpace, optional
        A linear plant for the linear prediction (see :func:`predict_linear`).
    signals : dict of str to str, optional
        Which runner signal an autopilot name means where they differ, e.g.
        ``{"p": "p_s", "r": "r_s"}`` for a design in stability-axis rates, or
        ``{"V": "airspeed"}`` to read a transducer.
    path : {"auto", "compiled", "python"}
        ``"auto"``: compiled when the autopilot has a discrete linear law.
    noise, bias : dict of str to float, optional
        Measurement noise standard deviation and bias by measurement name
        (internal units); they override a sensor's own ``noise_std`` and ``bias``.
    sensor_errors : bool
        Apply the noise and bias the aircraft file gives its sensors.
    seed : int, numpy.random.Generator or None
        Noise generator (drawn once per control frame and measurement before the
        flight, so both paths and the linear prediction see the same numbers).
    t0 : float
        Start time, s.
    on_chunk : callable, optional
        ``on_chunk(flight, k0, k1)`` after every ``chunk_s`` of simulated time and at
        the end: ``flight`` is the flight so far (a :class:`Flight` over rows ``0 .. k1-1``,
        views of the arrays being filled, the linear prediction cut to the same rows)
        and rows ``k0 .. k1-1`` are new. A recorder streams them (to a viewer, or to a
        file from a thread of its own, :mod:`flightsim.recording.streaming`: the compiled segments
        run without the GIL). The last call has the flight :func:`fly` returns. An
        exception from it stops the flight and propagates.
    chunk_s : float
        Simulated time between ``on_chunk`` calls, s (whole control periods, at least one).

    Returns
    -------
    Flight

    Raises
    ------
    FlightError
        Names that do not resolve, a step that does not divide the control
        period, a compiled path for a controller with no linear law, ...
    """
    params = aircraft if isinstance(aircraft, Params) else build(aircraft)
    check_autopilot_call(autopilot, duration)
    period = autopilot.dt
    if dt is None:
        dt = period / math.ceil(period / DT_MAX_DEFAULT - 1e-9)
    if not (isinstance(dt, int | float) and math.isfinite(dt) and dt > 0):
        raise FlightError(f"dt: expected a positive step in s, got {dt!r}")
    spf = steps_per_frame(autopilot, dt)
    if path not in ("auto", "compiled", "python"):
        raise FlightError(f"path: expected 'auto', 'compiled' or 'python', got {path!r}")
    law = autopilot.discrete_law()
    if law is not None and not isinstance(law, DiscreteLaw):
        raise FlightError(f"{autopilot.name}: discrete_law() returned {type(law).__name__}, "
                          "expected a DiscreteLaw or None")
    if path == "auto":
        path = "compiled" if law is not None else "python"
    if path == "compiled":
        if law is None:
            raise FlightError(f"path 'compiled': {autopilot.name} has no discrete linear law; "
                              "use path 'python'")
        if not math.isclose(law.dt, period, rel_tol=1e-9):
            raise FlightError(f"{autopilot.name}: its law's period {law.dt} s differs from its "
                              f"rate's {period} s")

    steps = round(duration / dt)
    if steps < 1:
        raise FlightError(f"dt: expected a step no longer than the duration ({duration:g} s), got {dt:g} s")
    check_log_size(steps + 1, params.nx + params.ny + params.nu + 2 * len(autopilot.measurements)
                   + len(autopilot.effectors) + 2 * len(autopilot.commands),
                   f"duration {duration:g} s at dt {dt:g} s", FlightError)
    x0, u0 = trim_vectors(params, trim_point)
    _, y0 = evaluate(t0, x0, u0, params)
    su = setup_flight(params, autopilot, trim_point, signal_values(params, x0, y0), u0, commands,
                      signals, duration, dt, spf, t0, noise, bias, sensor_errors, seed)
    eidx, midx, mtrim, mwrap, R, NZ, n = su.eidx, su.midx, su.mtrim, su.mwrap, su.R, su.NZ, su.n

    lin = None
    if linear is not None:
        lin = predict_linear(linear, autopilot, su.op, R, NZ, dt, spf, n, t0)

    env = envelope_vector(params.aircraft.envelope)
    nx, ny, nu = params.nx, params.ny, params.nu
    nm, ne, nr = len(autopilot.measurements), len(autopilot.effectors), len(autopilot.commands)
    X = np.empty((n + 1, nx))
    Y = np.empty((n + 1, ny))
    U = np.empty((n + 1, nu))
    E = np.zeros((n + 1, ne))
    M = np.zeros((n + 1, nm))
    X[0] = x0
    work = make_work(nx, ny)
    xd_s = np.empty(nx)
    y_s = np.empty(ny)
    m = np.empty(nm)
    if on_chunk is not None and not (isinstance(chunk_s, int | float) and math.isfinite(chunk_s)
                                     and chunk_s > 0):
        raise FlightError(f"chunk_s: expected a positive time in s, got {chunk_s!r}")
    # steps between on_chunk calls: whole control frames (the compiled loop resumes at a frame);
    # without on_chunk, segments of about INTERRUPT_STEPS, so that Ctrl-C lands within one
    seg = (spf * max(1, INTERRUPT_STEPS // spf) if on_chunk is None
           else spf * max(1, int(round(chunk_s / (spf * dt)))))
    meta = {"aircraft": params.aircraft.name, "dt": dt, "integrator": "rk4", "duration": duration,
            "planet": params.env.planet}
    meta_fly = su.meta(autopilot, seed, spf, path, getattr(law, "method", None) if law is not None
                       else getattr(autopilot, "method", "python"))

    def record(rows: int, status: int) -> Flight:
        """The flight over rows 0 .. rows-1 (views), with the status it stopped with."""
        t = t0 + dt * np.arange(rows)
        reason = stop_reason(params, status, float(t[-1]), Y[rows - 1], env, E[rows - 1],
                              autopilot.effectors)
        log = FlightLog(t=t, X=X[:rows], Y=Y[:rows], U=U[:rows], params=params, status=STATUS[status],
                        meta=dict(meta))
        li = lin
        if lin is not None and rows < n + 1:
            li = LinearPrediction(t=lin.t[:rows], outputs=lin.outputs, states=lin.states,
                                  inputs=lin.inputs, Y=lin.Y[:rows], X=lin.X[:rows], U=lin.U[:rows],
                                  method=lin.method)
        return su.flight(autopilot, log, spf, M[:rows], E[:rows], li, reason, {**meta, **meta_fly})

    done = [0]

    def segment_done(rows: int) -> None:
        if on_chunk is not None and rows > done[0]:
            on_chunk(record(rows, 0), done[0], rows)
            done[0] = rows

    autopilot.reset(su.op)
    reached = [0]  # steps flown (for the time an interruption reports)
    try:
        if path == "compiled":
            xc = np.zeros(law.nstates)
            scr = Scratch(work, np.empty(nr + nm), np.empty(ne), m, np.empty(law.nstates), xd_s, y_s)
            rec = Record(X, Y, U, E, M)
            law_k = Law(law.A, law.B, law.C, law.D)
            sensing = Sensing(midx, mtrim, mwrap)
            k = 0
            while True:
                k1 = min(k + seg, n)
                rows, status = _closed_loop(t0, dt, spf, k, k1, params.arrays, env, law_k, xc, u0, eidx,
                                            sensing, R, NZ, rec, scr)
                reached[0] = rows - 1
                if status != ST_COMPLETED or k1 >= n:
                    break
                segment_done(rows)
                k = k1
        else:
            rows, status = _python_loop(params, autopilot, t0, dt, spf, n, env, u0, eidx, midx, mtrim,
                                        mwrap, R, NZ, X, Y, U, E, M, work, m, xd_s, y_s,
                                        seg if on_chunk is not None else 0, segment_done, reached)
    except FlightInterrupted:
        raise
    except KeyboardInterrupt:
        raise FlightInterrupted(t0 + dt * reached[0]) from None
    flight = record(rows, status)
    if on_chunk is not None:
        on_chunk(flight, done[0], rows)
    return flight


def held(R: np.ndarray, spf: int, rows: int) -> np.ndarray:
    """Per-frame rows repeated over their steps, for ``rows`` log rows (the last row repeats)."""
    k = np.minimum(np.arange(rows) // spf, R.shape[0] - 1)
    return R[k]


def _python_loop(params, autopilot, t0, dt, spf, n, env, u0, eidx, midx, mtrim, mwrap, R, NZ, X, Y,
                 U, E, M, work, m, xd_s, y_s, seg: int = 0,
                 segment_done: Callable[[int], None] | None = None,
                 reached: list[int] | None = None) -> tuple[int, int]:
    """The Python-plugin path: the compiled loop one control period at a time.

    With ``seg`` > 0, ``segment_done(rows)`` is called after every ``seg`` steps.
    """
    model = params.arrays
    sensing = Sensing(midx, mtrim, mwrap)
    segment = None  # _segment compiled for this flight's argument types (it is called every frame)
    ne = eidx.size
    u = u0.copy()
    measure(t0, X[0], u, model, xd_s, y_s, work[6], sensing, NZ[0], m)
    k = 0
    f = 0
    while k < n:
        e = np.asarray(autopilot.update(t0 + k * dt, m.copy(), R[f].copy()), dtype=np.float64)
        if e.shape != (ne,):
            raise FlightError(f"{autopilot.name}.update returned shape {e.shape}; expected ({ne},) "
                              f"for effectors {autopilot.effectors}")
        steps = min(spf, n - k)
        M[k:k + steps] = m
        E[k:k + steps] = e
        if not np.all(np.isfinite(e)):
            U[k] = u
            Y[k] = y_s
            return k + 1, ST_CONTROLLER
        u = u0.copy()
        u[eidx] += e
        f += 1
        noise_next = NZ[min(f, NZ.shape[0] - 1)]
        args = (t0, dt, k, steps, u, model, env, X, Y, U, work, sensing, noise_next, m, xd_s, y_s)
        if segment is None:
            segment = typed(_segment, *args)
        rows, st = segment(*args)
        if st != ST_COMPLETED:
            return rows, st
        k += steps
        if reached is not None:
            reached[0] = k
        if seg and k % seg == 0 and k < n and segment_done is not None:
            segment_done(k)
    # the final row: outputs at the last state under the last inputs (what _segment just evaluated)
    U[n] = U[n - 1]
    E[n] = E[n - 1]
    M[n] = M[n - 1]
    Y[n] = y_s
    return n + 1, check(X[n], Y[n], env)
