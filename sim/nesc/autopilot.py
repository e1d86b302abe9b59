"""NASA's F-16 control law as an autopilot plugin: the NESC package's SAS and autopilot.

``F16_control.dml`` (NASA/TM-2015-218675's F-16 package) is a stability augmentation system
(pitch, roll and yaw dampers) and an autopilot that holds altitude, equivalent airspeed and a
true course, written as DAVE-ML. :class:`NescF16Autopilot` runs it, compiled to a tape
(:mod:`flightsim.daveml.tape`), as an ordinary plugin at its own rate on any aircraft with the
F-16's effectors: the shipped ``f16`` aircraft flies with its own flight control system.

The NESC check-cases evaluate this law at every integration stage on WGS-84
(:mod:`flightsim.nesc.f16`); here it is sampled at ``rate_hz`` with a zero-order hold, as any
plugin is. Commands are perturbations of altitude ``h`` (ft) and heading ``psi`` (rad, used
as the true course command: no wind and little sideslip make them the same); the airspeed is
held at its trim equivalent airspeed.

At :meth:`~NescF16Autopilot.reset` the law's trim inputs (``trimmedPilotControl_throttle``
and ``trimmedPilotControl_long``) are solved so that, at the trim point, it commands the trim
elevator and throttle (the package README's way to trim it); the law is then in equilibrium
where the aircraft is.

It lives with the simulator, not in ``autopilots/`` (whose plugins import nothing of it), because
it runs a DAVE-ML model with the simulator's DAVE-ML machinery; it is registered in the
``flightsim.autopilots`` entry-point group as a third-party plugin would be
(``pyproject.toml``), so ``flightsim autopilots list`` and ``create("nesc-f16-autopilot")``
find it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from flightsim.autopilots.base import Autopilot, AutopilotError, OperatingPoint
from flightsim.core.units import DEG

__all__ = ["NescF16Autopilot"]

#: sea-level density (slug/ft^3) and the knot (ft/s), for the equivalent airspeed the law reads
_RHO_SL = 0.0023768924
_KT = 1.6878098571011957


class NescF16Autopilot(Autopilot):
    """The NESC F-16 SAS and autopilot (``F16_control.dml``).

    Parameters
    ----------
    rate_hz : float
        How often the law runs, Hz.
    sas : bool
        Stability augmentation on (``stabilityAugmentationOn_disc``).
    autopilot : bool
        Altitude, airspeed and course hold on (``autopilotOn_disc``); without it the law is
        the SAS about the trimmed stick and throttle.
    """

    MEASUREMENTS = ("h", "V", "rho", "alpha", "beta", "phi", "theta", "psi", "p", "q", "r")
    COMMANDS = ("h", "psi")
    EFFECTORS = ("elevator", "aileron", "rudder", "throttle")

    def __init__(self, rate_hz: float = 100.0, sas: bool = True, autopilot: bool = True,
                 name: str | None = None) -> None:
        super().__init__(self.MEASUREMENTS, self.COMMANDS, self.EFFECTORS, rate_hz,
                         name=name or "nesc-f16-autopilot")
        # lazy: numba; listing the plugin must not compile the NESC cases
        from flightsim.nesc.f16 import F16Model

        # the same law (and inputs) the NESC cases fly, compiled
        self._model = F16Model("control")
        self._law = self._model._ctrl
        self._inputs = list(self._model._ctrl_inputs)
        self._ix = {n: i for i, n in enumerate(self._inputs)}
        for need in ("altitudeMslCommand", "equivalentAirspeedCommand", "trueBaseCourseCommand",
                     "trimmedPilotControl_throttle", "trimmedPilotControl_long"):
            if need not in self._ix:
                raise AutopilotError(f"F16_control.dml: the law has no input {need!r}")
        self.sas = bool(sas)
        self.autopilot = bool(autopilot)
        self._trim: dict[str, float] | None = None
        self._pilot = (0.0, 0.0)
        self._keas = 0.0

    # --- the law on absolute values -------------------------------------------------------
    def _vector(self, meas: Sequence[float], h_cmd: float, course_deg: float,
                pilot: tuple[float, float]) -> list[float]:
        h, V, rho, alpha, beta, phi, theta, psi, p, q, r = meas
        keas = V * math.sqrt(rho / _RHO_SL) / _KT
        v = [0.0] * len(self._inputs)
        vals = {"altitudeMsl": h, "equivalentAirspeed": keas, "angleOfAttack": alpha / DEG,
                "angleOfSideslip": beta / DEG, "eulerAngle_Roll": phi / DEG,
                "eulerAngle_Pitch": theta / DEG, "eulerAngle_Yaw": psi / DEG,
                "bodyAngularRate_Roll": p, "bodyAngularRate_Pitch": q, "bodyAngularRate_Yaw": r,
                "stabilityAugmentationOn_disc": float(self.sas),
                "autopilotOn_disc": float(self.autopilot),
                "equivalentAirspeedCommand": self._keas, "altitudeMslCommand": h_cmd,
                "trueBaseCourseCommand": course_deg % 360.0, "lateralDeviationError": 0.0,
                "trimmedPilotControl_throttle": pilot[0], "trimmedPilotControl_long": pilot[1]}
        for k, x in vals.items():
            if k in self._ix:
                v[self._ix[k]] = x
        return v

    def _effectors(self, v: list[float]) -> np.ndarray:
        el, ail, rdr, pla = self._law(v)
        return np.array([el * DEG, ail * DEG, rdr * DEG, pla / 100.0])

    # --- the plugin contract --------------------------------------------------------------
    def reset(self, operating_point: OperatingPoint | None) -> None:
        """Take the trim, and solve the law's trimmed throttle and stick for it (see the module)."""
        if operating_point is None:
            raise AutopilotError(f"{self.name}: needs the trim point (the law works on absolute values)")
        tr = {**operating_point.measurements, **{f"{k}_cmd": v for k, v in operating_point.commands.items()}}
        missing = [m for m in self.MEASUREMENTS if m not in operating_point.measurements]
        if missing:
            raise AutopilotError(f"{self.name}: the operating point lacks {missing}")
        self._trim = tr
        self._eff0 = np.array([operating_point.effectors[e] for e in self.EFFECTORS])
        meas = [tr[m] for m in self.MEASUREMENTS]
        self._keas = tr["V"] * math.sqrt(tr["rho"] / _RHO_SL) / _KT
        course = tr["psi"] / DEG

        def residual(x):
            e = self._effectors(self._vector(meas, tr["h"], course, (x[0], x[1])))
            return np.array([e[3] - self._eff0[3], (e[0] - self._eff0[0]) / DEG])

        x = np.array([self._eff0[3], 0.1])  # the law's throttle and stick, fractions
        for _ in range(20):  # the law is piecewise linear in these two: Newton ends in a step or two
            f = residual(x)
            if np.max(np.abs(f)) < 1e-10:
                break
            J = np.empty((2, 2))
            for j in range(2):
                dx = np.zeros(2)
                dx[j] = 1e-4 * max(1.0, abs(x[j]))
                J[:, j] = (residual(x + dx) - f) / dx[j]
            try:
                x = x - np.linalg.solve(J, f)
            except np.linalg.LinAlgError:
                raise AutopilotError(f"{self.name}: the law's trim inputs do not move elevator and "
                                     "throttle independently here") from None
        if np.max(np.abs(residual(x))) > 1e-8:
            raise AutopilotError(f"{self.name}: no trimmed throttle and stick reproduce the trim "
                                 f"elevator {self._eff0[0] / DEG:.4g} deg and throttle {self._eff0[3]:.4g}")
        self._pilot = (float(x[0]), float(x[1]))

    def update(self, t: float, measurements: np.ndarray, commands: np.ndarray) -> np.ndarray:
        """The law at the absolute measurements and commands, as effector perturbations."""
        m, c = self._check_inputs(measurements, commands)
        if self._trim is None:
            raise AutopilotError(f"{self.name}: reset(operating_point) first")
        tr = self._trim
        meas = [tr[n] + m[i] for i, n in enumerate(self.MEASUREMENTS)]
        v = self._vector(meas, tr["h"] + c[0], (tr["psi"] + c[1]) / DEG, self._pilot)
        return self._effectors(v) - self._eff0

    def to_dict(self) -> dict:
        d = super().to_dict()
        d.update({"law": "F16_control.dml (NASA/TM-2015-218675)", "sas": self.sas,
                  "autopilot": self.autopilot, "trimmed_pilot_controls": list(self._pilot)})
        return d
