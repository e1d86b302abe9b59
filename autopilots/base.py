"""The autopilot plugin protocol: what a runner calls and what a plugin must do.

An autopilot is a discrete-time controller that a runner (``flightsim.closedloop.flight``)
calls at its own rate, holding its outputs between calls (zero-order hold). It
knows nothing of the simulator: it sees named measurements and commands as
perturbations about a trim point and returns effector commands as
perturbations, so a design made on the linear model plugs in unchanged.
:class:`Autopilot` states the contract in numbered steps; the linear controller every
design becomes is :mod:`~flightsim.autopilots.linear_autopilot`, the classical baseline
:mod:`~flightsim.autopilots.roll_sideslip_hold`, and the built-in and installed plugins by
name :mod:`~flightsim.autopilots.registry`.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import control as ct
import numpy as np


class AutopilotError(ValueError):
    """An autopilot was built or called with inputs that do not fit its declaration."""


@dataclass(frozen=True)
class OperatingPoint:
    """The trim an autopilot flies about, as the runner hands it to :meth:`Autopilot.reset`.

    Attributes
    ----------
    measurements : dict of str to float
        Trim value of every measured signal, internal units.
    commands : dict of str to float
        Trim value of every commanded signal.
    effectors : dict of str to float
        Trim position of every driven effector.
    source : object
        The runner's own trim point (for plugins that schedule on it), or None.
    """

    measurements: dict[str, float] = field(default_factory=dict)
    commands: dict[str, float] = field(default_factory=dict)
    effectors: dict[str, float] = field(default_factory=dict)
    source: Any = None


@dataclass(frozen=True)
class DiscreteLaw:
    """A linear discrete controller as plain matrices (what a compiled loop can run).

    ``x[k+1] = A x[k] + B w[k]``, ``e[k] = C x[k] + D w[k]``, with
    ``w = [commands; measurements]`` (perturbations) and ``e`` the effector
    perturbations, all in declaration order.

    Attributes
    ----------
    A, B, C, D : numpy.ndarray
        float64, C-contiguous.
    dt : float
        Sample period, s.
    commands, measurements, effectors : tuple of str
    method : str
        How it was obtained: ``"zoh"``, ``"tustin"`` (discretized from a continuous
        design) or ``"discrete"`` (designed discrete).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    dt: float
    commands: tuple[str, ...]
    measurements: tuple[str, ...]
    effectors: tuple[str, ...]
    method: str

    @property
    def nstates(self) -> int:
        """Number of controller states."""
        return self.A.shape[0]

    def to_statespace(self) -> ct.StateSpace:
        """The law as a named discrete python-control system (inputs ``<y>_cmd``, then measurements)."""
        return ct.ss(self.A, self.B, self.C, self.D, self.dt,
                     inputs=[f"{c}_cmd" for c in self.commands] + list(self.measurements),
                     outputs=list(self.effectors),
                     states=[f"xc{i}" for i in range(self.nstates)])


class Autopilot:
    """Base class of autopilot plugins.

    To implement a new autopilot:

    1. Subclass :class:`Autopilot` and call ``super().__init__(...)`` with its
       declaration: ``measurements`` (names of the aircraft's outputs, sensor
       readings or states it reads: ``"phi"``, ``"airspeed"``, ``"act_rudder"``),
       ``commands`` (names of the signals it makes follow a command: ``"phi"``
       means it tracks ``phi_cmd``), ``effectors`` (names of the controls it
       drives) and ``rate_hz`` (how often it runs, Hz).
    2. Work in perturbations about the trim point and internal units (rad, ft/s,
       throttle fraction): the runner subtracts the trim from measurements and
       commands before calling, and adds the trim effector positions to what
       :meth:`update` returns.
    3. Implement :meth:`reset` ``(operating_point)``: put every internal state
       back to its start (normally zero: in trim). It receives an
       :class:`OperatingPoint` (the trim values of its signals, and the runner's
       own trim object) for plugins that schedule on the flight condition. The
       runner calls it before each flight.
    4. Implement :meth:`update` ``(t, measurements, commands)``: given the time
       (s) and float64 arrays in declaration order, return the effector commands,
       a sequence of ``len(effectors)`` finite floats. The runner calls it at
       ``t0, t0 + 1/rate_hz, ...`` and holds each result until the next call
       (zero-order hold). Keep the state you need between calls on ``self``.
       A non-finite output stops the flight with that reason.
    5. Do not read the simulator: only what the runner passes. Measurement noise,
       sensor lags and effector limits are the simulation's, not the plugin's.
    6. Optional: if the controller is linear and time-invariant, return its
       :class:`DiscreteLaw` from :meth:`discrete_law`, and make :meth:`update`
       compute exactly that law. The runner then runs it inside its compiled loop
       (no Python call per control frame); both paths give the same flight.
    7. Optional: override :meth:`to_dict` to describe the parameters (JSON-safe).
    8. To make it available by name, publish a factory (the class, or a function
       of keyword parameters returning an instance) in the ``flightsim.autopilots``
       entry-point group of your package, e.g. in ``pyproject.toml``::

           [project.entry-points."flightsim.autopilots"]
           my-hold = "mypkg.autopilot:MyHold"

       ``flightsim autopilots list`` then shows it and
       :func:`flightsim.autopilots.registry.create` builds it.

    Parameters
    ----------
    measurements, commands, effectors : sequence of str
    rate_hz : float
        Update rate, Hz (positive, finite).
    name : str, optional
        Default: the class name.

    Raises
    ------
    AutopilotError
        On a repeated or empty name, no effector, or a bad rate.
    """

    def __init__(self, measurements: Sequence[str], commands: Sequence[str],
                 effectors: Sequence[str], rate_hz: float, name: str | None = None):
        self.measurements = _names(measurements, "measurements")
        self.commands = _names(commands, "commands")
        self.effectors = _names(effectors, "effectors")
        if not self.effectors:
            raise AutopilotError("effectors: expected at least one control name, got none")
        check_rate(rate_hz)
        self.rate_hz = float(rate_hz)
        self.name = name or type(self).__name__

    @property
    def dt(self) -> float:
        """Update period, s."""
        return 1.0 / self.rate_hz

    def reset(self, operating_point: OperatingPoint | None) -> None:
        """Return to the start state about ``operating_point`` (see the class contract, 3)."""
        raise NotImplementedError(f"{type(self).__name__} must implement reset(operating_point)")

    def update(self, t: float, measurements: np.ndarray, commands: np.ndarray) -> np.ndarray:
        """Effector perturbations for this frame (see the class contract, 4)."""
        raise NotImplementedError(f"{type(self).__name__} must implement update(t, measurements, "
                                  "commands)")

    def discrete_law(self) -> DiscreteLaw | None:
        """The controller as a :class:`DiscreteLaw` if it is linear; None (the default) if not."""
        return None

    def to_dict(self) -> dict:
        """Plain-data description: name, kind, declared signals and rate."""
        return {"name": self.name, "kind": type(self).__name__, "rate_hz": self.rate_hz,
                "measurements": list(self.measurements), "commands": list(self.commands),
                "effectors": list(self.effectors)}

    def _check_inputs(self, measurements, commands) -> tuple[np.ndarray, np.ndarray]:
        m = np.asarray(measurements, dtype=np.float64).reshape(-1)
        c = np.asarray(commands, dtype=np.float64).reshape(-1)
        if m.size != len(self.measurements):
            raise AutopilotError(f"{self.name}: expected {len(self.measurements)} measurements "
                                 f"{self.measurements}, got {m.size}")
        if c.size != len(self.commands):
            raise AutopilotError(f"{self.name}: expected {len(self.commands)} commands "
                                 f"{self.commands}, got {c.size}")
        return m, c

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(name={self.name!r}, rate_hz={self.rate_hz:g}, "
                f"measurements={self.measurements}, commands={self.commands}, "
                f"effectors={self.effectors})")


def _names(names: Sequence[str], what: str) -> tuple[str, ...]:
    if isinstance(names, str):
        raise AutopilotError(f"{what}: expected a sequence of names, got the string {names!r}")
    out = tuple(names)
    for n in out:
        if not isinstance(n, str) or not n:
            raise AutopilotError(f"{what}: expected non-empty names, got {n!r}")
    dup = sorted({n for n in out if out.count(n) > 1})
    if dup:
        raise AutopilotError(f"{what}: names repeated: {', '.join(dup)}")
    return out



def check_rate(rate_hz) -> None:
    """Raise :class:`AutopilotError` unless ``rate_hz`` is a positive finite rate (Hz)."""
    if not (isinstance(rate_hz, numbers.Real) and not isinstance(rate_hz, bool)
            and math.isfinite(rate_hz) and rate_hz > 0):
        raise AutopilotError(f"rate_hz: expected a positive finite rate in Hz, got {rate_hz!r}")
