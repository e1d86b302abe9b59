"""Disk margins of a feedback loop, loop at a time and all loops at once.

After Seiler, Packard & Gahinet, "An Introduction to Disk Margins", IEEE Control Systems
Magazine 40(5), 2020 (MATLAB's ``diskmargin``). Each channel's loop is multiplied by a
complex factor ``f`` from the disk

    D(alpha, sigma) = { (1 + (1 - sigma)/2 delta) / (1 - (1 + sigma)/2 delta) : |delta| < alpha }

(``sigma`` is the skew: 0 balanced, the disk symmetric in gain about 1 on a log scale;
+1 is python-control's "stability margin" 1/||S||, -1 is 1/||T||).  Substituting ``f``
into ``1 + f L = 0`` gives ``1 - delta (S + (sigma - 1)/2) = 0``, so the SISO loop stays
stable for every ``|delta| < alpha`` exactly when

    alpha < alpha_max = 1 / || S + (sigma - 1)/2 ||_inf .

*Loop at a time* (one channel perturbed, the others closed and nominal): the same
formula with ``S_ii``.  *All loops at once* (an independent factor in each channel):
``alpha_max = 1 / sup_w mu_Delta(S(jw) + (sigma - 1)/2 I)`` with ``Delta`` diagonal
complex, bounded by :mod:`~flightsim.autopilots.mu`: the reported ``alpha`` is a
guaranteed (lower) bound of the true multiloop margin, and ``alpha_upper_bound`` (from a
lower bound of ``mu``) is beside it; for up to three channels the two coincide.

The disk's real-axis interval is the gain margin ``[(2 - alpha (1 - sigma)) / (2 + alpha
(1 + sigma)), (2 + alpha (1 - sigma)) / (2 - alpha (1 + sigma))]`` (upper end unbounded
when ``alpha (1 + sigma) >= 2``); its intersection with the unit circle is the phase
margin ``cos(PM) = (1 + gmin gmax) / (gmin + gmax)`` (balanced: ``PM = 2 atan(alpha/2)``).
Gain and phase may vary *together* inside the disk: these are simultaneous margins and
smaller than the classical ones. python-control 0.10.2's ``control.disk_margins`` agrees
(tests/test_margins.py); this adds the loop-at-a-time margins, the peak refined between
grid points, the mu lower bound and the gain margin's two ends. An unstable closed loop
has every margin 0 (as ``diskmargin`` does) and ``stable`` False.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from flightsim.autopilots.loop_frequency import (
    as_ss,
    db,
    frequency_grid,
    high_frequency,
    is_stable,
    json_number,
    minimal_loop,
    refine_peak,
    response,
    sensitivity,
)
from flightsim.autopilots.mu import mu_lower, mu_upper, mu_upper_on_grid

#: a disk edge within this of 0 (or of infinity, for 1/gain) is taken as there
SNAP = 1e-9


def disk_gain_phase(alpha: float, sigma: float = 0.0) -> tuple[float, float, float]:
    """Gain interval and phase margin of the disk ``D(alpha, sigma)`` (MATLAB ``dm2gm``).

    Parameters
    ----------
    alpha : float
        Disk size (>= 0).
    sigma : float
        Skew.

    Returns
    -------
    (gmin, gmax, pm_deg)
        ``gmax`` is ``inf`` when the disk reaches infinity (``alpha (1 + sigma) >= 2``);
        ``pm_deg`` in [0, 180].

    Examples
    --------
    >>> [round(x, 6) for x in disk_gain_phase(1.0)]
    [0.333333, 3.0, 53.130102]
    """
    if alpha <= 0.0:
        return 1.0, 1.0, 0.0
    gmin = (2.0 - alpha * (1.0 - sigma)) / (2.0 + alpha * (1.0 + sigma))
    den = 2.0 - alpha * (1.0 + sigma)
    # a disk that reaches 0 or infinity to rounding (e.g. L = k/s: alpha = 2 exactly) does so
    gmax = math.inf if den <= SNAP else (2.0 + alpha * (1.0 - sigma)) / den
    if abs(gmin) <= SNAP:
        gmin = 0.0
    gmin = max(gmin, 0.0) if den > 0.0 else gmin
    if math.isinf(gmax):
        c = max(-1.0, min(1.0, gmin))
    else:
        s = gmin + gmax
        c = -1.0 if s <= 0.0 else max(-1.0, min(1.0, (1.0 + gmin * gmax) / s))
    return float(gmin), float(gmax), math.degrees(math.acos(c))


@dataclass
class DiskMargin:
    """A disk margin and what it allows.

    Attributes
    ----------
    channel : str
        Channel name, or ``"all"`` for the multiloop margin.
    alpha : float
        Disk size (for ``"all"``: the guaranteed lower bound from the mu upper bound).
    sigma : float
        Skew.
    frequency_rad_s : float
        Where the smallest margin occurs (nan when the peak is flat over frequency).
    alpha_upper_bound : float or None
        Multiloop only: the margin cannot exceed this (from a mu lower bound).
    """

    channel: str
    alpha: float
    sigma: float
    frequency_rad_s: float
    alpha_upper_bound: float | None = None

    @property
    def gain_margin(self) -> tuple[float, float]:
        """``(gmin, gmax)`` as gain ratios."""
        lo, hi, _ = disk_gain_phase(self.alpha, self.sigma)
        return lo, hi

    @property
    def gain_margin_db(self) -> tuple[float, float]:
        """The gain margin in dB."""
        lo, hi = self.gain_margin
        return db(lo), db(hi)

    @property
    def phase_margin_deg(self) -> float:
        """Phase margin in degrees (the phase may vary by +-this)."""
        return disk_gain_phase(self.alpha, self.sigma)[2]

    def to_dict(self) -> dict:
        """Plain data; an unbounded gain margin end is ``null``."""
        lo, hi = self.gain_margin
        dlo, dhi = self.gain_margin_db
        d = {"channel": self.channel, "alpha": json_number(self.alpha),
             "gain_margin": [json_number(lo), json_number(hi)],
             "gain_margin_db": [json_number(dlo), json_number(dhi)],
             "phase_margin_deg": json_number(self.phase_margin_deg),
             "frequency_rad_s": json_number(self.frequency_rad_s)}
        if math.isinf(self.frequency_rad_s):
            d["frequency_note"] = ("at infinite frequency (Nyquist, if discrete): the loop's "
                                   "direct feedthrough sets it")
        elif math.isnan(self.frequency_rad_s) and self.alpha > 0:
            d["frequency_note"] = "the margin is the same at every frequency"
        if self.alpha_upper_bound is not None:
            d["alpha_upper_bound"] = json_number(self.alpha_upper_bound)
        return d

    def line(self) -> str:
        """One line of text."""
        lo, hi = self.gain_margin_db
        f = self.frequency_rad_s
        w = (f"{f:.4g} rad/s" if math.isfinite(f) else
             "infinite frequency" if math.isinf(f) else "all frequencies (flat)")
        return (f"{self.channel}: alpha {self.alpha:.4g}, gain [{lo:+.3g}, {hi:+.3g}] dB, "
                f"phase +-{self.phase_margin_deg:.3g} deg at {w}")


def _flat(vals: np.ndarray, peak: float) -> bool:
    return bool(np.min(vals) > peak * (1.0 - 1e-6))


@dataclass
class DiskMargins:
    """Loop-at-a-time and all-loops disk margins of one loop-breaking point.

    Attributes
    ----------
    channels : list of str
    sigma : float
    stable : bool
        Nominal closed-loop stability (margins are 0 when False).
    loop_at_a_time : list of DiskMargin
    all_loops : DiskMargin
    fixed_modes : numpy.ndarray
        Closed-loop modes the loop cannot move (cancelled in it, see
        :func:`~flightsim.autopilots.loop_frequency.minimal_loop`);
        stability and margins are those of the other modes.
    """

    channels: list[str]
    sigma: float
    stable: bool
    loop_at_a_time: list[DiskMargin]
    all_loops: DiskMargin
    fixed_modes: np.ndarray = field(default_factory=lambda: np.zeros(0, complex))

    def to_dict(self) -> dict:
        """Plain data."""
        return {"sigma": self.sigma, "stable": self.stable,
                "loop_at_a_time": [m.to_dict() for m in self.loop_at_a_time],
                "all_loops": self.all_loops.to_dict(),
                "fixed_modes": [[float(p.real), float(p.imag)] for p in self.fixed_modes]}


def disk_margins(L: Any, sigma: float = 0.0, channels: Sequence[str] | None = None,
                 omega: np.ndarray | None = None) -> DiskMargins:
    """Disk margins of the negative-feedback loop ``L``, loop at a time and all loops at once.

    Parameters
    ----------
    L : control.StateSpace or control.TransferFunction
        Square loop transfer matrix.
    sigma : float
        Disk skew (0: balanced, as ``diskmargin``'s default).
    channels : sequence of str, optional
        Channel names (default: L's input labels).
    omega : numpy.ndarray, optional
        Frequency grid in rad/s (default :func:`frequency_grid`).

    Returns
    -------
    DiskMargins
    """
    Ls = as_ss(L)
    n = Ls.ninputs
    if Ls.noutputs != n:
        raise ValueError(f"the loop transfer must be square, got {Ls.noutputs}x{n}")
    names = list(channels) if channels is not None else list(Ls.input_labels)
    Ls, fixed = minimal_loop(Ls)
    stable = is_stable(Ls)
    if not stable:
        zero = [DiskMargin(c, 0.0, sigma, math.nan) for c in names]
        return DiskMargins(names, sigma, False, zero, DiskMargin("all", 0.0, sigma, math.nan, 0.0),
                           fixed)
    w = frequency_grid(Ls) if omega is None else np.asarray(omega, float)
    shift = (sigma - 1.0) / 2.0

    def S_at(x: float) -> np.ndarray:
        return sensitivity(response(Ls, np.array([x])))[0]

    # include the high-frequency end (w = inf, or Nyquist) explicitly
    S_hf = np.linalg.inv(np.eye(n) + high_frequency(Ls))
    S = sensitivity(response(Ls, w))
    lat = []
    for i, name in enumerate(names):
        vals = np.abs(S[:, i, i] + shift)
        wk, pk = refine_peak(lambda x, i=i: abs(S_at(x)[i, i] + shift), w, vals)
        hf = abs(S_hf[i, i] + shift)
        if hf > pk:
            wk, pk = math.inf, hf
        if _flat(vals, pk):
            wk = math.nan
        lat.append(DiskMargin(name, 1.0 / pk if pk > 0 else math.inf, sigma, wk))
    eye = np.eye(n)
    mus = mu_upper_on_grid(S + shift * eye[None])
    wk, pk = refine_peak(lambda x: mu_upper(S_at(x) + shift * eye)[0], w, mus)
    Mpk = S_at(wk) + shift * eye
    hf = mu_upper(S_hf + shift * eye)[0]
    if hf > pk:
        wk, pk, Mpk = math.inf, hf, S_hf + shift * eye
    if _flat(mus, pk):
        wk = math.nan
    lower = mu_lower(Mpk)
    alls = DiskMargin("all", 1.0 / pk if pk > 0 else math.inf, sigma, wk,
                      alpha_upper_bound=1.0 / lower if lower > 0 else math.inf)
    return DiskMargins(names, sigma, True, lat, alls, fixed)
