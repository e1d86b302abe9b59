"""The linear autopilot: any named python-control controller as a plugin.

Every design of the library becomes one: its ``controller()`` is a named state space that
:class:`LinearAutopilot` discretizes and runs, and hands to the runner's compiled loop as a
:class:`~flightsim.autopilots.base.DiscreteLaw`.

Example
-------
>>> import control as ct
>>> law = ct.ss([], [], [], [[2.0, -2.0, -0.5]], inputs=["phi_cmd", "phi", "p"],
...             outputs=["aileron"])
>>> ap = LinearAutopilot(law, rate_hz=50.0)
>>> ap.commands, ap.measurements, ap.effectors
(('phi',), ('phi', 'p'), ('aileron',))
>>> ap.reset(None)
>>> ap.update(0.0, [0.1, 0.0], [0.2]).tolist()
[0.2]
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import control as ct
import numpy as np
from flightsim.autopilots.base import Autopilot, AutopilotError, DiscreteLaw, OperatingPoint, check_rate
from flightsim.autopilots.threads import one_blas_thread

#: discretization methods of :class:`LinearAutopilot` (``"bilinear"`` is Tustin's)
METHODS = ("zoh", "tustin")


def _classify_inputs(labels: Sequence[str]) -> tuple[list[str], list[str], np.ndarray]:
    """Commands, measurements and the map M with (system inputs) = M [commands; measurements].

    ``<y>_cmd`` is a command on y, ``e_<y>`` the error ``<y>_cmd - y``, any other
    name a measurement.
    """
    commands: list[str] = []
    measurements: list[str] = []
    kinds = []
    for lab in labels:
        if lab.endswith("_cmd") and len(lab) > 4:
            y = lab[:-4]
            if y not in commands:
                commands.append(y)
            kinds.append(("cmd", y))
        elif lab.startswith("e_") and len(lab) > 2:
            y = lab[2:]
            if y not in commands:
                commands.append(y)
            if y not in measurements:
                measurements.append(y)
            kinds.append(("err", y))
        else:
            if lab not in measurements:
                measurements.append(lab)
            kinds.append(("meas", lab))
    nr = len(commands)
    M = np.zeros((len(labels), nr + len(measurements)))
    for i, (kind, y) in enumerate(kinds):
        if kind in ("cmd", "err"):
            M[i, commands.index(y)] = 1.0
        if kind in ("meas", "err"):
            M[i, nr + measurements.index(y)] += -1.0 if kind == "err" else 1.0
    return commands, measurements, M


class LinearAutopilot(Autopilot):
    """A linear controller from a named python-control state space.

    The system's inputs name what it reads: ``<y>_cmd`` is the command on y,
    ``e_<y>`` the tracking error ``<y>_cmd - y`` (Boksenbom-Hood's naming), any
    other name a measurement; its outputs are effector (control) names. This is
    what the ``controller()`` methods of the design library return: Falb-Wolovich
    (``[<y>_cmd..., states...]``), sequential loop closure (``[<y>_cmd..., y...]``)
    and Boksenbom-Hood (``[e_<y>...]``).

    A continuous system is discretized at ``rate_hz`` by zero-order hold or
    Tustin's method (recorded in :attr:`method`); a discrete one runs at its own
    sample period.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        The controller, with named inputs and outputs.
    rate_hz : float, optional
        Update rate. Required for a continuous system (or a discrete one with
        unspecified period ``dt=True``); for a discrete one it must equal ``1/sys.dt``.
    method : {"zoh", "tustin"}
        Discretization of a continuous system (``"bilinear"`` is accepted for Tustin).
    prewarp_hz : float, optional
        Tustin only: frequency (Hz) at which the discrete response matches exactly.
    name : str, optional

    Raises
    ------
    AutopilotError
        On a missing rate, a mismatched period, an unknown method, or names that
        repeat.
    """

    def __init__(self, sys: ct.StateSpace | ct.TransferFunction, rate_hz: float | None = None,
                 method: str = "zoh", prewarp_hz: float | None = None, name: str | None = None):
        if isinstance(sys, ct.TransferFunction):
            sys = ct.ss(sys, inputs=sys.input_labels, outputs=sys.output_labels)
        if not isinstance(sys, ct.StateSpace):
            raise AutopilotError(f"sys: expected a control.StateSpace, got {type(sys).__name__}")
        method = {"bilinear": "tustin"}.get(method, method)
        if sys.isctime():
            if method not in METHODS:
                raise AutopilotError(f"method: expected one of {METHODS}, got {method!r}")
            if rate_hz is None:
                raise AutopilotError("rate_hz: a continuous controller needs an update rate to be "
                                     "discretized at")
            check_rate(rate_hz)
            wp = None if prewarp_hz is None else 2.0 * math.pi * prewarp_hz
            if wp is not None and method != "tustin":
                raise AutopilotError("prewarp_hz: only Tustin's method prewarps")
            with one_blas_thread():  # the law's bits must not hang on BLAS's threads (see threads.py)
                dsys = sys.sample(1.0 / rate_hz, method=method, prewarp_frequency=wp)
            self.method = method
        else:
            if sys.dt is True:
                if rate_hz is None:
                    raise AutopilotError("rate_hz: a discrete controller with unspecified period "
                                         "(dt=True) needs a rate")
                check_rate(rate_hz)
            else:
                if rate_hz is not None and not math.isclose(rate_hz * sys.dt, 1.0, rel_tol=1e-9):
                    raise AutopilotError(f"rate_hz: {rate_hz} Hz does not match the discrete "
                                         f"controller's period {sys.dt} s ({1.0 / sys.dt:g} Hz)")
                rate_hz = 1.0 / sys.dt
            dsys = sys
            self.method = "discrete"
        self.continuous = sys if sys.isctime() else None
        labels = list(sys.input_labels)
        commands, measurements, M = _classify_inputs(labels)
        super().__init__(measurements, commands, list(sys.output_labels), rate_hz,
                         name=name or sys.name)
        Bw = np.asarray(dsys.B, dtype=float) @ M
        Dw = np.asarray(dsys.D, dtype=float) @ M
        n, nw, ne = dsys.nstates, M.shape[1], len(self.effectors)
        self.law = DiscreteLaw(
            A=np.ascontiguousarray(np.asarray(dsys.A, dtype=float).reshape(n, n)),
            B=np.ascontiguousarray(Bw.reshape(n, nw)),
            C=np.ascontiguousarray(np.asarray(dsys.C, dtype=float).reshape(ne, n)),
            D=np.ascontiguousarray(Dw.reshape(ne, nw)),
            dt=1.0 / self.rate_hz, commands=self.commands, measurements=self.measurements,
            effectors=self.effectors, method=self.method)
        self.x = np.zeros(n)

    @classmethod
    def from_gains(cls, K: np.ndarray, commands: Sequence[str], measurements: Sequence[str],
                   effectors: Sequence[str], rate_hz: float, name: str | None = None
                   ) -> LinearAutopilot:
        """A static law ``e = K [commands; measurements]`` (a gain matrix)."""
        K = np.atleast_2d(np.asarray(K, dtype=float))
        labels = [f"{c}_cmd" for c in commands] + list(measurements)
        if K.shape != (len(effectors), len(labels)):
            raise AutopilotError(f"K: expected shape ({len(effectors)}, {len(labels)}) for "
                                 f"effectors {list(effectors)} and inputs {labels}, got {K.shape}")
        sys = ct.ss(np.zeros((0, 0)), np.zeros((0, len(labels))), np.zeros((len(effectors), 0)), K,
                    inputs=labels, outputs=list(effectors), name=name or "gains")
        return cls(sys, rate_hz=rate_hz)

    def reset(self, operating_point: OperatingPoint | None) -> None:
        """Zero the controller state (the trim)."""
        self.x = np.zeros(self.law.nstates)

    def update(self, t: float, measurements: np.ndarray, commands: np.ndarray) -> np.ndarray:
        """``e = C x + D w``, then ``x <- A x + B w``, with ``w = [commands; measurements]``."""
        m, c = self._check_inputs(measurements, commands)
        w = np.concatenate([c, m])
        law = self.law
        e = law.C @ self.x + law.D @ w
        self.x = law.A @ self.x + law.B @ w
        return e

    def discrete_law(self) -> DiscreteLaw:
        """The law's matrices (the compiled loop runs these)."""
        return self.law

    def to_dict(self) -> dict:
        """Declaration, discretization method and matrices."""
        d = super().to_dict()
        law = self.law
        d.update({"method": self.method, "dt": law.dt, "nstates": law.nstates,
                  "A": law.A.tolist(), "B": law.B.tolist(), "C": law.C.tolist(),
                  "D": law.D.tolist()})
        return d
