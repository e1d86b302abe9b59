"""Sensors between a stock JSBSim plant and the law: what a campaign can give them from outside.

A stock model's aerodynamics, mass properties, FCS and engines live in its XML files; what a
campaign (:mod:`flightsim.campaign.jsbsim_flights`) can still disperse sits between the plant
and the law. The computation delay is the runner's (``fly_jsbsim(output_delay_steps=...)``);
the sensors are a wrapper of the law, :class:`SensedLaw`: the law sees its measurements with
per-frame errors (bias plus noise), each through a first-order lag sampled at the control rate,
and all of them a delay late (whole frames from a FIFO, a fraction by linear interpolation
between frames).

The sensor model is the compiled campaign kernel's (:func:`flightsim.campaign.kernel.fly_leg`),
term for term: the error is added first, the lag filters ``mf += a (m - mf)`` (``mf = m`` at
the first frame), and the delayed value is ``(1 - sf) mf[f - sw] + sf mf[f - sw - 1]``, the
frames before the first held at the first.
"""

from __future__ import annotations

import math

import numpy as np
from flightsim.autopilots.base import Autopilot
from flightsim.jsbsim.plant import JSBSimPlantError


class SensedLaw(Autopilot):
    """A law whose measurements carry per-frame errors ``NZ`` (bias plus noise, one row per
    frame), pass each through a first-order lag of gain ``lag_a``
    (:func:`flightsim.campaign.dispersions.sensor_draw`; 1: none)
    and reach the law ``delay_frames`` control frames late (see the module docstring)."""

    def __init__(self, inner: Autopilot, NZ: np.ndarray, lag_a: np.ndarray | None = None,
                 delay_frames: float = 0.0):
        super().__init__(inner.measurements, inner.commands, inner.effectors, inner.rate_hz,
                         name=f"{inner.name}+sensors")
        nm = len(inner.measurements)
        self.inner, self.NZ = inner, np.asarray(NZ, dtype=float).reshape(-1, nm)
        self.lag_a = np.ones(nm) if lag_a is None else np.asarray(lag_a, dtype=float).reshape(nm)
        if not (delay_frames >= 0.0 and math.isfinite(delay_frames)):
            raise JSBSimPlantError(f"sensor delay: expected 0 or more frames, got {delay_frames}")
        self.whole = int(math.floor(delay_frames))
        self.frac = float(delay_frames - self.whole)
        self._f = 0
        self._mf = np.zeros(nm)
        self._ring: list[np.ndarray] = []

    def reset(self, operating_point) -> None:
        """Reset the inner law, the frame counter, the lags and the delay line."""
        self.inner.reset(operating_point)
        self._f = 0
        self._ring = []

    def update(self, t: float, measurements: np.ndarray, commands: np.ndarray) -> np.ndarray:
        """The inner law on this frame's sensed measurements."""
        m = np.asarray(measurements, dtype=float) + self.NZ[min(self._f, self.NZ.shape[0] - 1)]
        a = self.lag_a
        if self._f == 0:
            self._mf = m.copy()
        else:  # a == 1 is no lag: the measurement itself, bit for bit (as the kernel)
            self._mf = np.where(a == 1.0, m, self._mf + a * (m - self._mf))
        self._f += 1
        # the last whole + 2 filtered frames, newest last; frames before the first are the first
        self._ring.append(self._mf)
        if len(self._ring) > self.whole + 2:
            self._ring.pop(0)
        a_ = self._ring[max(len(self._ring) - 1 - self.whole, 0)]
        if self.frac == 0.0:
            md = a_
        else:
            b_ = self._ring[max(len(self._ring) - 2 - self.whole, 0)]
            md = (1.0 - self.frac) * a_ + self.frac * b_
        return self.inner.update(t, md, commands)
