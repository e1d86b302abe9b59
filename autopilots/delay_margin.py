"""Delay margins of a feedback loop: per loop, and one common delay in all loops.

*Per loop* (the other loops closed): the SISO loop ``l_i = 1/S_ii - 1`` seen at channel
i; its delay margin is ``min over gain crossovers w_c of [(angle l_i(jw_c) + pi) mod 2 pi]
/ w_c``.  *All loops together* (one common delay in every channel): the first ``tau``
with ``det(I + L(jw) e^{-jw tau}) = 0``, i.e. an eigenvalue ``lambda(w)`` of ``L(jw)``
on the unit circle with ``w tau = (angle lambda + pi) mod 2 pi``; found by sweeping the
eigenvalue moduli over frequency.  A loop whose high-frequency gain (an eigenvalue of
``L(j inf)``) reaches 1 has no delay margin (0); an unstable closed loop has 0.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from flightsim.autopilots.loop_frequency import (
    N_GRID,
    as_ss,
    frequency_grid,
    high_frequency,
    is_discrete,
    is_stable,
    json_number,
    minimal_loop,
    response,
    sensitivity,
)
from scipy import optimize


@dataclass
class DelayMargin:
    """The delay that destabilises a loop.

    Attributes
    ----------
    channel : str
        Channel, or ``"all"`` for one common delay in every channel.
    delay_margin_s : float
        Seconds (inf: no crossover, no delay destabilises it; 0: unstable or high gain at
        high frequency).
    frequency_rad_s : float
        The crossover where the delay acts (nan when none).
    crossovers_rad_s : list of float
        Every gain crossover found.
    """

    channel: str
    delay_margin_s: float
    frequency_rad_s: float
    crossovers_rad_s: list[float] = field(default_factory=list)
    note: str = ""

    def to_dict(self) -> dict:
        """Plain data (inf as null)."""
        d = {"channel": self.channel, "delay_margin_s": json_number(self.delay_margin_s),
             "frequency_rad_s": json_number(self.frequency_rad_s),
             "crossovers_rad_s": [float(x) for x in self.crossovers_rad_s]}
        if self.note:
            d["note"] = self.note
        return d


def _crossings(f, w: np.ndarray, vals: np.ndarray) -> list[float]:
    """Roots of the continuous ``f(w)`` bracketed by sign changes of ``vals`` on the grid."""
    out = []
    sgn = np.sign(vals)
    for k in np.nonzero(sgn[:-1] * sgn[1:] < 0)[0]:
        a, b = math.log(w[k]), math.log(w[k + 1])
        try:
            t = optimize.brentq(lambda t: f(math.exp(t)), a, b, xtol=1e-13)
        except ValueError:
            t = 0.5 * (a + b)
        out.append(math.exp(t))
    out += [float(w[k]) for k in np.nonzero(vals == 0)[0]]
    return sorted(out)


def _wrap_lag(angle: float) -> float:
    """Phase still available before ``-pi``: ``(angle + pi) mod 2 pi`` in [0, 2 pi)."""
    return float((angle + math.pi) % (2.0 * math.pi))


def _delay_from(name: str, cross: list[float], angles: list[float], hf_gain: float) -> DelayMargin:
    if hf_gain >= 1.0:
        return DelayMargin(name, 0.0, math.inf, cross,
                           note=f"loop gain {hf_gain:.3g} >= 1 at high frequency: any delay "
                                "destabilises it")
    if not cross:
        return DelayMargin(name, math.inf, math.nan, [], note="no gain crossover")
    taus = [_wrap_lag(a) / x for a, x in zip(angles, cross, strict=True)]
    k = int(np.argmin(taus))
    return DelayMargin(name, taus[k], cross[k], cross)


def delay_margins(L: Any, channels: Sequence[str] | None = None,
                  omega: np.ndarray | None = None) -> tuple[list[DelayMargin], DelayMargin]:
    """Delay margins of each loop (others closed) and of one common delay in all loops.

    Parameters
    ----------
    L : control.StateSpace or control.TransferFunction
        Square loop transfer matrix (negative feedback), continuous or discrete (then the
        sweep ends at the Nyquist frequency and the delay is a continuous one, in seconds).
    channels : sequence of str, optional
    omega : numpy.ndarray, optional

    Returns
    -------
    (per_loop, all_loops)
    """
    Ls = as_ss(L)
    n = Ls.ninputs
    names = list(channels) if channels is not None else list(Ls.input_labels)
    Ls = minimal_loop(Ls)[0]
    if not is_stable(Ls):
        return ([DelayMargin(c, 0.0, math.nan, note="closed loop unstable") for c in names],
                DelayMargin("all", 0.0, math.nan, note="closed loop unstable"))
    w = frequency_grid(Ls, 2 * N_GRID) if omega is None else np.asarray(omega, float)
    Lw = response(Ls, w)
    S = sensitivity(Lw)
    Lhf = high_frequency(Ls)
    Shf = np.linalg.inv(np.eye(n) + Lhf)

    def li(x: float, i: int) -> complex:
        Sx = sensitivity(response(Ls, np.array([x])))[0]
        return 1.0 / Sx[i, i] - 1.0

    per = []
    for i, name in enumerate(names):
        l = 1.0 / S[:, i, i] - 1.0
        cross = _crossings(lambda x, i=i: abs(li(x, i)) - 1.0, w, np.abs(l) - 1.0)
        ang = [float(np.angle(li(x, i))) for x in cross]
        hf = abs(1.0 / Shf[i, i] - 1.0) if abs(Shf[i, i]) > 0 else math.inf
        per.append(_delay_from(name, cross, ang, hf))
    # common delay: sorted eigenvalue moduli of L(jw) are continuous in w
    def mods(x: float) -> np.ndarray:
        return np.sort(np.abs(np.linalg.eigvals(response(Ls, np.array([x]))[0])))

    E = np.sort(np.abs(np.linalg.eigvals(Lw)), axis=1)
    cross, ang = [], []
    for k in range(n):
        for x in _crossings(lambda x, k=k: mods(x)[k] - 1.0, w, E[:, k] - 1.0):
            lam = np.linalg.eigvals(response(Ls, np.array([x]))[0])
            j = int(np.argmin(np.abs(np.abs(lam) - 1.0)))
            cross.append(x)
            ang.append(float(np.angle(lam[j])))
    order = np.argsort(cross)
    cross = [cross[k] for k in order]
    ang = [ang[k] for k in order]
    hf = float(np.max(np.abs(np.linalg.eigvals(Lhf)))) if n else 0.0
    if is_discrete(Ls):  # no infinite frequency: the grid ends at Nyquist
        per = [_delay_from(d.channel, d.crossovers_rad_s,
                           [float(np.angle(li(x, i))) for x in d.crossovers_rad_s], 0.0)
               if d.delay_margin_s == 0.0 and d.note else d for i, d in enumerate(per)]
        hf = 0.0
    return per, _delay_from("all", cross, ang, hf)
