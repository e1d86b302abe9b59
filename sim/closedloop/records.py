"""The records of a closed-loop flight: :class:`Flight` (the nonlinear log with what the autopilot
saw and did) and :class:`LinearPrediction` (the same autopilot on the linear model), with the
stop reason a record carries.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from flightsim.core import dynamics as dyn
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
)
from flightsim.core.params import Params
from flightsim.core.simulate import FlightLog
from flightsim.core.units import wrap_angle

#: derived signals the runner can measure besides outputs and states
DERIVED = ("p_s", "r_s")
#: outputs whose perturbation is wrapped into (-pi, pi]
WRAPPED = ("phi", "psi", "chi")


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
        return wrap_angle(d) if sig in WRAPPED else d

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


def held(R: np.ndarray, spf: int, rows: int) -> np.ndarray:
    """Per-frame rows repeated over their steps, for ``rows`` log rows (the last row repeats)."""
    k = np.minimum(np.arange(rows) // spf, R.shape[0] - 1)
    return R[k]
