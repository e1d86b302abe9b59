"""A classical lateral autopilot, roll-attitude and sideslip hold, to compare designs against.

A plain Python plugin (the runner calls it every frame); :meth:`RollSideslipHold.as_linear`
gives the same law as a :class:`~flightsim.autopilots.linear_autopilot.LinearAutopilot`
for the compiled loop.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping

import control as ct
import numpy as np
from flightsim.autopilots.base import Autopilot, AutopilotError, OperatingPoint
from flightsim.autopilots.linear_autopilot import LinearAutopilot


class RollSideslipHold(Autopilot):
    """Classical lateral autopilot: roll-attitude hold and sideslip hold with a yaw damper.

    A plain Python plugin (it goes through the runner's per-frame call), as a
    baseline to compare decoupling designs against. In perturbations, with the
    errors ``e_phi = phi_cmd - phi`` and ``e_beta = beta_cmd - beta``::

        aileron = k_phi e_phi + k_phi_i integral(e_phi) + k_p p
        rudder  = k_beta e_beta + k_beta_i integral(e_beta) + k_r r_w

    where ``r_w`` is the yaw rate through a washout ``tau s / (tau s + 1)``
    (``washout_s = 0``: plain r). The gains carry their signs, which depend on
    the aircraft's effector conventions (for Parashar's X-15, positive aileron
    rolls left, so ``k_phi < 0``). Integrals are forward Euler at the update
    period and the washout's low-pass is the exact zero-order-hold discretization.

    Parameters
    ----------
    k_phi, k_p, k_phi_i : float
        Roll-attitude gain (rad/rad), roll-rate gain (rad per rad/s), roll
        integral gain (rad per rad s).
    k_beta, k_r, k_beta_i : float
        Sideslip gain, yaw damper gain (rad per rad/s), sideslip integral gain.
    washout_s : float
        Yaw-damper washout time constant, s (0: none).
    rate_hz : float
    signals : dict, optional
        Names to use instead of ``phi``, ``beta``, ``p``, ``r``, ``aileron``,
        ``rudder`` (keys are those defaults).
    name : str, optional
    """

    _DEFAULT_SIGNALS = {"phi": "phi", "beta": "beta", "p": "p", "r": "r",
                        "aileron": "aileron", "rudder": "rudder"}

    def __init__(self, k_phi: float, k_p: float, k_beta: float, k_r: float,
                 k_phi_i: float = 0.0, k_beta_i: float = 0.0, washout_s: float = 1.0,
                 rate_hz: float = 100.0, signals: Mapping[str, str] | None = None,
                 name: str | None = None):
        sig = dict(self._DEFAULT_SIGNALS)
        unknown = set(signals or {}) - set(sig)
        if unknown:
            raise AutopilotError(f"signals: unknown keys {sorted(unknown)}; expected some of "
                                 f"{sorted(sig)}")
        sig.update(signals or {})
        self.gains = {"k_phi": k_phi, "k_p": k_p, "k_phi_i": k_phi_i, "k_beta": k_beta, "k_r": k_r,
                      "k_beta_i": k_beta_i}
        for k, v in self.gains.items():
            if not (isinstance(v, numbers.Real) and math.isfinite(v)):
                raise AutopilotError(f"{k}: expected a finite gain, got {v!r}")
        if not (isinstance(washout_s, numbers.Real) and math.isfinite(washout_s) and washout_s >= 0):
            raise AutopilotError(f"washout_s: expected a time constant >= 0 s, got {washout_s!r}")
        self.washout_s = float(washout_s)
        self.signals = sig
        super().__init__([sig["phi"], sig["beta"], sig["p"], sig["r"]], [sig["phi"], sig["beta"]],
                         [sig["aileron"], sig["rudder"]], rate_hz, name=name)
        self._a = math.exp(-self.dt / self.washout_s) if self.washout_s > 0 else 0.0
        self.reset(None)

    def reset(self, operating_point: OperatingPoint | None) -> None:
        """Zero the integrators and the washout state."""
        self.i_phi = 0.0
        self.i_beta = 0.0
        self.r_low = 0.0

    def update(self, t: float, measurements: np.ndarray, commands: np.ndarray) -> np.ndarray:
        """Aileron and rudder perturbations from (phi, beta, p, r) and (phi_cmd, beta_cmd)."""
        m, c = self._check_inputs(measurements, commands)
        phi, beta, p, r = m
        g = self.gains
        e_phi = c[0] - phi
        e_beta = c[1] - beta
        r_w = r - self.r_low if self.washout_s > 0 else r
        aileron = g["k_phi"] * e_phi + g["k_phi_i"] * self.i_phi + g["k_p"] * p
        rudder = g["k_beta"] * e_beta + g["k_beta_i"] * self.i_beta + g["k_r"] * r_w
        self.i_phi += self.dt * e_phi
        self.i_beta += self.dt * e_beta
        self.r_low = self._a * self.r_low + (1.0 - self._a) * r
        return np.array([aileron, rudder])

    def as_linear(self) -> LinearAutopilot:
        """The same law as a discrete :class:`LinearAutopilot` (states: integrals, washout low-pass).

        For cross-checks: it runs in the compiled loop and must fly identically.
        """
        g, dt, a = self.gains, self.dt, self._a
        wo = 1.0 if self.washout_s > 0 else 0.0
        # w = [phi_cmd, beta_cmd, phi, beta, p, r]; x = [i_phi, i_beta, r_low]
        A = np.diag([1.0, 1.0, a])
        B = np.array([[dt, 0, -dt, 0, 0, 0], [0, dt, 0, -dt, 0, 0], [0, 0, 0, 0, 0, 1.0 - a]])
        C = np.array([[g["k_phi_i"], 0, 0], [0, g["k_beta_i"], -g["k_r"] * wo]])
        D = np.array([[g["k_phi"], 0, -g["k_phi"], 0, g["k_p"], 0],
                      [0, g["k_beta"], 0, -g["k_beta"], 0, g["k_r"]]])
        s = self.signals
        sys = ct.ss(A, B, C, D, dt, inputs=[f"{s['phi']}_cmd", f"{s['beta']}_cmd", s["phi"],
                                            s["beta"], s["p"], s["r"]],
                    outputs=[s["aileron"], s["rudder"]], name=f"{self.name}_linear")
        return LinearAutopilot(sys)

    def to_dict(self) -> dict:
        """Declaration, gains and washout."""
        d = super().to_dict()
        d.update(self.gains)
        d["washout_s"] = self.washout_s
        return d
