"""What a closed-loop runner resolves before it flies: the trim vectors, the autopilot's names as
signal indices, the command and noise tables, and the checks of its call. Shared by our runner
and JSBSim's, so both plants fly the same tables.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from flightsim.autopilots.base import Autopilot, OperatingPoint
from flightsim.closedloop.profiles import Profile, as_profile, sample
from flightsim.closedloop.records import DERIVED, WRAPPED, Flight, held
from flightsim.core import dynamics as dyn
from flightsim.core.params import Params
from flightsim.core.simulate import FlightLog


class FlightError(ValueError):
    """A closed-loop flight was asked for with inputs that do not fit together."""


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
    mwrap = np.array([sig[n] in WRAPPED for n in autopilot.measurements], dtype=np.bool_)
    n = int(round(duration / dt))
    n_frames = -(-n // spf)
    R = np.ascontiguousarray(sample(commands, autopilot.commands, t0 + dt * spf * np.arange(n_frames)))
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    NZ, std, off = _noise_table(params, autopilot.measurements, [sig[m] for m in autopilot.measurements],
                                n_frames, noise, bias, sensor_errors, rng)
    return FlightSetup(sig, midx, cidx, eidx, commands, trim, op, mtrim, mwrap, n, R, NZ, std, off)
