"""Open-loop simulation and the flight log of named time histories."""

from __future__ import annotations

import csv
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from flightsim.core import integrate
from flightsim.core.aircraft import Aircraft
from flightsim.core.params import Environment, Params, build
from flightsim.core.state import controls_vector
from flightsim.output_checks import check_log_size

#: steps per compiled call of an open-loop flight (Ctrl-C lands between two)
INTERRUPT_STEPS = 4096


class FlightInterrupted(KeyboardInterrupt):  # noqa: N818 (a KeyboardInterrupt, named as one)
    """Ctrl-C (or SIGTERM, which the command line turns into it) during a flight.

    A :class:`KeyboardInterrupt`, so everything that handles one handles it; it carries the
    simulated time the flight had reached.

    Attributes
    ----------
    t_s : float or None
        The flight's time when it was stopped, s (None: not known, e.g. inside one compiled call).
    recording : list of str
        The recording files written of what was flown (set by whoever wrote them).
    log : FlightLog or None
        What was flown up to ``t_s``, when the runner that stopped keeps it (:func:`simulate`).
    """

    def __init__(self, t_s: float | None = None, recording: list[str] | None = None) -> None:
        super().__init__("interrupted" if t_s is None else f"interrupted at t = {t_s:.6g} s")
        self.t_s = t_s
        self.recording = list(recording or [])
        self.log: FlightLog | None = None


@dataclass
class FlightLog:
    """Named time histories of one flight.

    Columns are the states, the outputs (air data, angles, forces, effector
    positions, sensor readings) and the input commands (``<control>_cmd``);
    ``log["alpha"]`` returns one as an array. Units are in :meth:`units`.

    Attributes
    ----------
    t : numpy.ndarray
        Time, s.
    X, Y, U : numpy.ndarray
        States, outputs and inputs, one row per time.
    params : Params
    status : str
        ``"completed"`` or why the flight stopped early.
    meta : dict
        What produced the log (aircraft, dt, integrator, ...).
    """

    t: np.ndarray
    X: np.ndarray
    Y: np.ndarray
    U: np.ndarray
    params: Params
    status: str = "completed"
    meta: dict = field(default_factory=dict)

    @property
    def completed(self) -> bool:
        """True when the flight ran its whole duration."""
        return self.status == "completed"

    def columns(self) -> list[str]:
        """Every column name: outputs, then states not already outputs, then commands."""
        out = self.params.output_names
        seen = set(out)
        cols = list(out) + [s for s in self.params.state_names if s not in seen]
        return cols + [f"{u}_cmd" for u in self.params.input_names]

    def units(self) -> dict[str, str]:
        """Unit of every column."""
        u = {s.name: s.unit for s in self.params.states}
        u.update({s.name: s.unit for s in self.params.outputs})
        u.update({f"{s.name}_cmd": s.unit for s in self.params.inputs})
        return u

    def __getitem__(self, name: str) -> np.ndarray:
        p = self.params
        if name in p.output_indices:
            return self.Y[:, p.output_indices[name]]
        if name in p.state_indices:
            return self.X[:, p.state_indices[name]]
        if name.endswith("_cmd") and name[:-4] in p.input_indices:
            return self.U[:, p.input_indices[name[:-4]]]
        raise KeyError(f"unknown column {name!r}; known: {', '.join(self.columns())}")

    def __len__(self) -> int:
        return self.t.size

    def to_dict(self) -> dict:
        """Plain data: ``{"t": [...], "<column>": [...], "units": {...}, "status": ...}``."""
        d = {"t": self.t.tolist()}
        for c in self.columns():
            d[c] = self[c].tolist()
        d["units"] = self.units()
        d["status"] = self.status
        d["meta"] = self.meta
        return d

    def to_json(self, path: str | Path | None = None) -> str:
        """JSON text of :meth:`to_dict`; also written to ``path`` if given."""
        s = json.dumps(self.to_dict())
        if path is not None:
            Path(path).write_text(s)
        return s

    def to_csv(self, path: str | Path) -> Path:
        """Write a CSV with one column per signal, the unit in each header (``alpha [rad]``)."""
        cols = self.columns()
        units = self.units()
        path = Path(path)
        with path.open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["t [s]"] + [f"{c} [{units[c]}]" for c in cols])
            data = np.column_stack([self.t] + [self[c] for c in cols])
            w.writerows(data.tolist())
        return path


def _input_table(params: Params, controls, n: int, t0: float, dt: float) -> np.ndarray:
    """Inputs held over each of n steps (zero-order hold), shape (n, nu)."""
    if callable(controls):
        rows = [controls_vector(params, controls(t0 + k * dt)) for k in range(n)]
        return np.array(rows, dtype=np.float64).reshape(n, params.nu)
    if isinstance(controls, dict) or controls is None:
        return np.tile(controls_vector(params, controls), (n, 1))
    arr = np.asarray(controls, dtype=np.float64)
    if arr.shape == (params.nu,):
        return np.tile(arr, (n, 1))
    if arr.ndim == 2 and arr.shape[1] == params.nu and arr.shape[0] >= n:
        return np.ascontiguousarray(arr[:n])
    raise ValueError(
        f"controls: expected a dict by name, {params.nu} values, an ({n}, {params.nu}) table or a"
        f" function of time; got shape {arr.shape}"
    )


def simulate(
    aircraft: Aircraft | Params,
    x0: np.ndarray,
    controls: dict | np.ndarray | Callable | None,
    duration: float,
    dt: float,
    env: Environment | None = None,
    t0: float = 0.0,
) -> FlightLog:
    """Fly the nonlinear aircraft open loop with fixed-step RK4.

    Parameters
    ----------
    aircraft : Aircraft or Params
        The aircraft (packed with ``env`` if an Aircraft).
    x0 : numpy.ndarray
        Initial state (see :func:`flightsim.core.state.make_state`).
    controls : dict, array, (n, nu) table or callable
        Input commands: constant by name or vector, one row per step, or a
        function ``f(t) -> dict | vector`` sampled at each step's start (held
        over the step).
    duration : float
        s.
    dt : float
        Step, s.
    env : Environment, optional
        Used when ``aircraft`` is an Aircraft.
    t0 : float
        Start time, s.

    Returns
    -------
    FlightLog
        Every step logged; a flight that diverges or leaves the aircraft's
        envelope stops there with ``status`` saying why and keeps its log.
    """
    params = aircraft if isinstance(aircraft, Params) else build(aircraft, env)
    if not (dt > 0 and np.isfinite(dt)):
        raise ValueError(f"dt: expected a positive step in s, got {dt}")
    if not (duration > 0 and np.isfinite(duration)):
        raise ValueError(f"duration: expected a positive time in s, got {duration}")
    x0 = np.asarray(x0, dtype=np.float64)
    if x0.shape != (params.nx,):
        raise ValueError(f"x0: expected {params.nx} states ({params.state_names}), got {x0.shape}")
    n = int(round(duration / dt))
    if n < 1:
        raise ValueError(f"dt: expected a step no longer than the duration ({duration:g} s), got {dt:g} s")
    check_log_size(n + 1, params.nx + params.ny + 2 * params.nu,
                   f"duration {duration:g} s at dt {dt:g} s")
    U = _input_table(params, controls, n, t0, dt)
    X = np.empty((n + 1, params.nx))
    Y = np.empty((n + 1, params.ny))
    env_vec = integrate.envelope_vector(params.aircraft.envelope)
    rows, status, k = 1, 0, 0
    X[0] = x0
    try:  # compiled calls of INTERRUPT_STEPS: Ctrl-C lands between two, at a known time
        while k < n and status == 0:  # (the model is autonomous: the chunks give the same bits)
            k1 = min(k + INTERRUPT_STEPS, n)
            got, status = integrate.rk4_run(t0 + k * dt, X[k], U[k:k1], dt, params.arrays, env_vec,
                                            X[k:k1 + 1], Y[k:k1 + 1])
            rows, k = k + got, k1
    except FlightInterrupted:
        raise
    except KeyboardInterrupt:
        exc = FlightInterrupted(t0 + dt * (rows - 1))
        exc.log = _log(params, t0, dt, duration, X, Y, U, rows, "interrupted (Ctrl-C)")
        raise exc from None
    return _log(params, t0, dt, duration, X, Y, U, rows, integrate.STATUS[status])


def _log(params: Params, t0: float, dt: float, duration: float, X: np.ndarray, Y: np.ndarray,
         U: np.ndarray, rows: int, status: str) -> FlightLog:
    """The flight log of the first ``rows`` rows (views)."""
    t = t0 + dt * np.arange(rows)
    Ulog = np.vstack([U, U[-1:]])[:rows]
    meta = {"aircraft": params.aircraft.name, "dt": dt, "integrator": "rk4",
            "duration": duration, "planet": params.env.planet}
    return FlightLog(t=t, X=X[:rows], Y=Y[:rows], U=Ulog, params=params, status=status, meta=meta)
