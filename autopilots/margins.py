"""The robustness report of a design: margins at each point where its loop is broken.

A design names its loop breaks (:class:`LoopBreak`: the loop transfer matrix ``L`` seen
there, negative feedback ``e = r - L e``, see :mod:`~flightsim.autopilots.loop_frequency`);
:func:`robustness` gives, at each, the disk margins
(:mod:`~flightsim.autopilots.disk_margin`), the delay margins
(:mod:`~flightsim.autopilots.delay_margin`) and the peaks of sigma(S) and sigma(T), as text,
JSON (with the definitions of its keys) and PNGs. :func:`state_feedback_loop` is the loop
of a state-feedback law ``u = F x + G v`` broken at the actuators. Nothing here imports
the simulator.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import control as ct
import numpy as np
from flightsim.autopilots.delay_margin import DelayMargin, delay_margins
from flightsim.autopilots.disk_margin import DiskMargins, disk_margins
from flightsim.autopilots.loop_frequency import db, sensitivity_sigma


def _peak_info(sv: dict) -> dict:
    out = {}
    for key in ("S", "T"):
        k = int(np.argmax(sv[key][:, 0]))
        out[f"{key}_peak"] = float(sv[key][k, 0])
        out[f"{key}_peak_db"] = db(float(sv[key][k, 0]))
        out[f"{key}_peak_rad_s"] = float(sv["omega"][k])
    return out


@dataclass
class LoopBreak:
    """A loop transfer matrix and where it is broken.

    Attributes
    ----------
    where : str
        ``"plant input"``, ``"plant output"``, ...
    L : control.StateSpace
    channels : list of str
    """

    where: str
    L: Any
    channels: list[str]
    tag: str = ""

    @property
    def file_tag(self) -> str:
        """File-name part: ``tag`` or ``where`` with non-alphanumerics as ``_``."""
        return self.tag or re.sub(r"[^A-Za-z0-9]+", "_", self.where).strip("_")


@dataclass
class Robustness:
    """Disk margins, delay margins and sigma(S), sigma(T) at one or more loop breaks.

    The first break is the primary one (``disk_margins`` and ``delay_margin_s`` of the JSON);
    the others are listed under ``at`` with the same keys.
    """

    breaks: list[LoopBreak]
    sigma: float = 0.0
    _cache: dict = field(default_factory=dict, repr=False)

    def _of(self, b: LoopBreak) -> dict:
        key = id(b)
        if key not in self._cache:
            dm = disk_margins(b.L, self.sigma, b.channels)
            per, alls = delay_margins(b.L, b.channels)
            sv = sensitivity_sigma(b.L)
            self._cache[key] = (dm, per, alls, sv)
        return self._cache[key]

    def disk_margins(self, k: int = 0) -> DiskMargins:
        """Disk margins at break ``k``."""
        return self._of(self.breaks[k])[0]

    def delay_margins(self, k: int = 0) -> tuple[list[DelayMargin], DelayMargin]:
        """Delay margins at break ``k``."""
        return self._of(self.breaks[k])[1:3]

    def sigma_data(self, k: int = 0) -> dict:
        """sigma(S), sigma(T) at break ``k``."""
        return self._of(self.breaks[k])[3]

    def _entry(self, k: int) -> dict:
        b = self.breaks[k]
        dm, per, alls, sv = self._of(b)
        return {
            "loop_broken_at": b.where,
            "channels": list(b.channels),
            "disk_margins": {"loop_broken_at": b.where, **dm.to_dict()},
            "delay_margin_s": {"loop_broken_at": b.where,
                               "per_loop": [d.to_dict() for d in per],
                               "all_loops": alls.to_dict()},
            "sensitivity": {"loop_broken_at": b.where, **_peak_info(sv)},
        }

    def to_dict(self) -> dict:
        """``disk_margins``, ``delay_margin_s``, ``sensitivity`` (primary break), ``margins_at``."""
        first = self._entry(0)
        return {
            "loop_broken_at": first["loop_broken_at"],
            "disk_margins": first["disk_margins"],
            "delay_margin_s": first["delay_margin_s"],
            "sensitivity": first["sensitivity"],
            "margins_at": {self.breaks[k].where: self._entry(k) for k in range(len(self.breaks))},
            "margin_definitions": DEFINITIONS,
        }

    def summary(self) -> str:
        """Readable lines."""
        out = []
        for b in self.breaks:
            dm, per, alls, sv = self._of(b)
            pk = _peak_info(sv)
            out.append(f"robustness, loop broken at the {b.where} ({', '.join(b.channels)}):")
            if dm.fixed_modes.size:
                out.append("  modes the loop cannot move (cancelled in it; not in the margins): "
                           + ", ".join(f"{p:.4g}" for p in dm.fixed_modes))
            if not dm.stable:
                out.append("  closed loop UNSTABLE: every margin is 0")
                continue
            out += [f"  disk margin (sigma={self.sigma:g}) loop at a time, {m.line()}"
                    for m in dm.loop_at_a_time]
            a = dm.all_loops
            out.append(f"  disk margin all loops at once (mu upper bound, guaranteed), {a.line()}"
                       f"; cannot exceed alpha {a.alpha_upper_bound:.4g}")
            out += [f"  delay margin {d.channel}: {_fmt_s(d)}" for d in per]
            out.append(f"  delay margin, one common delay in all loops: {_fmt_s(alls)}")
            out.append(f"  max sigma(S) {pk['S_peak']:.4g} ({pk['S_peak_db']:.3g} dB) at "
                       f"{pk['S_peak_rad_s']:.3g} rad/s; max sigma(T) {pk['T_peak']:.4g} "
                       f"({pk['T_peak_db']:.3g} dB) at {pk['T_peak_rad_s']:.3g} rad/s")
        return "\n".join(out)

    def write_pngs(self, directory: str | Path, prefix: str, label: str | None = None) -> list[str]:
        """One PNG per break, ``<prefix>_sigma_<break>.png``: sigma(S) and sigma(T) over frequency,
        the multiloop disk margin in the title (``label`` names the design there)."""
        from flightsim.autopilots.plots import sigma_png

        files = []
        for k, b in enumerate(self.breaks):
            sv = self.sigma_data(k)
            tag = b.file_tag
            dm = self.disk_margins(k)
            note = (f"multiloop disk margin alpha {dm.all_loops.alpha:.3g} "
                    f"(gain [{dm.all_loops.gain_margin_db[0]:+.2g}, "
                    f"{dm.all_loops.gain_margin_db[1]:+.2g}] dB, "
                    f"phase +-{dm.all_loops.phase_margin_deg:.3g} deg)") if dm.stable else \
                "closed loop unstable"
            files.append(str(sigma_png(sv, Path(directory) / f"{prefix}_sigma_{tag}.png",
                                       title=f"{label or prefix}: sigma(S), sigma(T), loop broken at the "
                                             f"{b.where}\n{note}")))
        return files


def _fmt_s(d: DelayMargin) -> str:
    if math.isinf(d.delay_margin_s):
        return f"none destabilises ({d.note})"
    at = f" at {d.frequency_rad_s:.4g} rad/s" if math.isfinite(d.frequency_rad_s) else ""
    return f"{d.delay_margin_s:.4g} s{at}" + (f" ({d.note})" if d.note else "")


#: what the JSON keys mean (carried in the JSON, so a reader need not look here)
DEFINITIONS = {
    "loop": "negative feedback e = r - L e; S = (I + L)^-1, T = I - S",
    "disk_margins": "Seiler, Packard & Gahinet 2020 / MATLAB diskmargin: alpha = 1/||S_ii + "
                    "(sigma-1)/2||_inf loop at a time (others closed), 1/sup mu(S + (sigma-1)/2 I) "
                    "all loops at once (diagonal complex perturbation; D-scaled upper bound of "
                    "mu, so alpha is guaranteed; alpha_upper_bound from a mu lower bound); gain "
                    "margin = the disk's real interval (null = unbounded), phase margin = +- "
                    "the disk's angle on the unit circle; gain and phase may vary together",
    "delay_margin_s": "per loop: min over crossovers of ((angle l + 180 deg) mod 360 deg)/w_c "
                      "with l = 1/S_ii - 1 (others closed); all loops: smallest common delay "
                      "with det(I + L(jw) e^(-jw tau)) = 0 (eigenvalue of L(jw) on the unit "
                      "circle); null = no delay destabilises",
    "sensitivity": "peak singular values of S and T over frequency",
}


def robustness(breaks: Sequence[LoopBreak], sigma: float = 0.0) -> Robustness:
    """A :class:`Robustness` report for the given loop breaks (first = primary)."""
    return Robustness(list(breaks), sigma)


def state_feedback_loop(A: np.ndarray, B: np.ndarray, F: np.ndarray,
                        inputs: Sequence[str] | None = None) -> ct.StateSpace:
    """Loop of ``u = F x + G v`` broken at the plant input: ``L = -F (sI - A)^-1 B``."""
    m = B.shape[1]
    names = list(inputs) if inputs is not None else [f"u{i}" for i in range(m)]
    return ct.ss(A, B, -np.asarray(F, float), np.zeros((m, m)), inputs=names, outputs=names)


def state_feedback_loop_at_states(A: np.ndarray, B: np.ndarray, F: np.ndarray,
                                  states: Sequence[str] | None = None) -> ct.StateSpace:
    """The same law broken at the measured states: ``L = -(sI - A)^-1 B F`` (n x n)."""
    n = A.shape[0]
    names = list(states) if states is not None else [f"x{i}" for i in range(n)]
    F = np.asarray(F, float)
    return ct.ss(A, -B @ F, np.eye(n), np.zeros((n, n)), inputs=names, outputs=names)
