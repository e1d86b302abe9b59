"""Our NESC trajectories against the participants': reading their files, the verdict, the plot.

A signal passes when, over the whole case, our deviation from the participants' mean stays within
a band plus a round-off floor (1e-9 of the signal's largest magnitude). The verdict's band
(``rule="others"``) is each participant's largest deviation from the mean of the *other*
participants, so that they are measured as we are; ``rule="mean"`` (the data README's literal
rule) is reported too. Yaw, roll and longitude are compared modulo 360 deg.
"""

from __future__ import annotations

import csv
import io
import lzma
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from flightsim.nesc.cases import CaseDef, NescError, case_def, default_reference_dir
from flightsim.nesc.flights import WRAPPED, Trajectory


def _read_table(path: Path) -> dict[str, np.ndarray]:
    raw = lzma.open(path, "rt") if path.suffix == ".xz" else path.open()
    with raw as f:
        rows = list(csv.reader(io.StringIO(f.read())))
    head = [h.strip() for h in rows[0]]
    body = [r for r in rows[1:] if r]
    arr = np.array([[float(v) if v.strip() else np.nan for v in r] for r in body], dtype=float)
    out: dict[str, np.ndarray] = {}
    for i, n in enumerate(head):
        if n not in out:  # a repeated column name keeps its first occurrence
            out[n] = arr[:, i]
    return out


def load_reference(case: str | CaseDef, reference_dir: str | Path | None = None,
                   cases: Mapping[str, CaseDef] | None = None) -> dict[str, dict[str, np.ndarray]]:
    """The participants' trajectories of a case, by sim name (``"sim_01"``...).

    Parameters
    ----------
    case : str or CaseDef
    reference_dir : str or Path, optional
        A folder holding ``Atmos_NN_<name>/Atmos_NN_sim_MM.csv`` (or ``.csv.xz``); default
        :func:`default_reference_dir`.

    Returns
    -------
    dict
        Empty when the case's trajectories are not there (held back).

    Raises
    ------
    NescError
        When no reference folder is available at all.
    """
    c = case_def(case, cases)
    root = Path(reference_dir) if reference_dir is not None else default_reference_dir()
    if root is None or not root.is_dir():
        raise NescError(f"no reference folder {root} (give one with the participants' "
                        "Atmos_NN_* folders)")
    out = {}
    for d in sorted(root.glob(c.reference_prefix + "*")):
        for f in sorted(d.glob("*.csv*")):
            m = re.search(r"(sim_\d+)\.csv", f.name)
            if m:
                out[m.group(1)] = _read_table(f)
    return out


#: band rules of :func:`compare`
BAND_RULES = ("others", "mean")


#: the verdict's band (see :func:`compare`): leave-one-out, the like-for-like measure
DEFAULT_RULE = "others"


@dataclass(frozen=True)
class SignalComparison:
    """One signal of a case against the participants.

    Attributes
    ----------
    name : str
    deviation : float
        Our largest deviation from the participants' mean over the case.
    band : float
        The participants' largest deviation from the mean of all of them (``rule="mean"``).
    band_others : float
        The participants' largest deviation from the mean of the *other* participants
        (leave-one-out): what a participant would have to pass as the newcomer.
    floor : float
        The round-off floor added to either band.
    n_sims : int
        Participants with this signal.
    worst_time : float
        When our deviation is largest, s.
    rule : str
        ``"mean"`` or ``"others"``: which band decides :attr:`passed`.
    """

    name: str
    deviation: float
    band: float
    band_others: float
    floor: float
    n_sims: int
    worst_time: float
    rule: str = DEFAULT_RULE

    @property
    def limit(self) -> float:
        """The band of the rule plus the floor."""
        return (self.band if self.rule == "mean" else self.band_others) + self.floor

    @property
    def passed(self) -> bool:
        """True when the deviation is within the limit."""
        return bool(self.deviation <= self.limit)

    @property
    def ratio(self) -> float:
        """deviation / limit: at most 1 passes."""
        return self.deviation / self.limit

    def by_rule(self) -> dict[str, dict[str, float | bool]]:
        """Both band rules, each with its band (floor included), ratio and verdict (JSON-safe)."""
        out = {}
        for rule, band in (("others", self.band_others), ("mean", self.band)):
            limit = band + self.floor
            out[rule] = {"band": limit, "ratio": self.deviation / limit,
                         "passed": bool(self.deviation <= limit)}
        return out


@dataclass(frozen=True)
class CaseComparison:
    """A case's comparison: every signal two or more participants share, judged.

    A shared signal missing from our output fails the case (:attr:`missing`); a signal only one
    participant has is not judged, and is listed so (:attr:`not_judged`); a case without any
    participants' data (no :attr:`sims`) is not compared and does not pass.
    """

    case_id: str
    signals: tuple[SignalComparison, ...]
    sims: tuple[str, ...]
    t_end: float
    rule: str = DEFAULT_RULE
    #: per participant: the median over the signals it has of max|ours - its| / the signal's limit
    closeness: Mapping[str, float] = field(default_factory=dict)
    #: signals two or more participants share that our output lacks (each fails the case)
    missing: tuple[str, ...] = ()
    #: signal -> why it is not judged ("one participant", "no time two participants share")
    not_judged: Mapping[str, str] = field(default_factory=dict)

    @property
    def compared(self) -> bool:
        """Whether there were participants' data to compare against."""
        return bool(self.sims)

    @property
    def verdict(self) -> str:
        """``"passed"``, ``"failed"`` or ``"no reference data"``."""
        if not self.compared:
            return "no reference data"
        return "passed" if self.passed else "failed"

    @property
    def closest(self) -> tuple[str, float] | None:
        """The participant our trajectory is nearest to, and its :attr:`closeness`."""
        if not self.closeness:
            return None
        k = min(self.closeness, key=self.closeness.get)
        return k, self.closeness[k]

    @property
    def passed(self) -> bool:
        """True when there was reference data, no shared signal is missing from ours, and every
        judged signal passes (a case with nothing judged does not pass)."""
        return self.compared and bool(self.signals) and not self.missing and all(
            s.passed for s in self.signals)

    @property
    def worst(self) -> SignalComparison | None:
        """The signal closest to (or furthest beyond) its limit."""
        return max(self.signals, key=lambda s: s.ratio, default=None)

    @property
    def failed(self) -> tuple[SignalComparison, ...]:
        """The signals beyond their limit."""
        return tuple(s for s in self.signals if not s.passed)

    def to_dict(self) -> dict:
        """Plain data."""
        w = self.worst
        return {"case": self.case_id, "passed": self.passed, "verdict": self.verdict,
                "compared": self.compared, "rule": self.rule,
                "sims": list(self.sims), "t_end": self.t_end, "closeness": dict(self.closeness),
                "worst": None if w is None else {"name": w.name, "ratio": w.ratio},
                "missing": list(self.missing),
                "not_judged": [{"name": k, "why": v} for k, v in self.not_judged.items()],
                "signals": [{"name": s.name, "deviation": s.deviation, "band": s.band,
                             "band_others": s.band_others, "floor": s.floor, "ratio": s.ratio,
                             "passed": s.passed, "n_sims": s.n_sims, "worst_time": s.worst_time,
                             "rules": s.by_rule()}
                            for s in self.signals]}

    def table(self) -> str:
        """A text table, one row per signal (the ratio is against this comparison's rule)."""
        rule = {"mean": "band = largest deviation from the mean",
                "others": "band = largest deviation from the others' mean"}[self.rule]
        near = self.closest
        if not self.compared:
            return f"case {self.case_id}: NOT COMPARED (no reference data): does not count as passed"
        lines = [f"case {self.case_id}: {'PASS' if self.passed else 'FAIL'} "
                 f"({len(self.signals)} signals, {rule}; sims {', '.join(self.sims)}; "
                 f"0-{self.t_end:g} s)"
                 + ("" if near is None else f"; closest {near[0]}, median max|ours - it| = "
                    f"{near[1]:.3g} of the band"),
                 f"  {'signal':34s} {'n':>2s} {'deviation':>11s} {'band':>11s} {'ratio':>7s} "
                 f"{'band(oth)':>11s} {'at t':>6s}"]
        for s in self.signals:
            flag = "" if s.passed else "  FAIL"
            lines.append(f"  {s.name:34s} {s.n_sims:2d} {s.deviation:11.4g} {s.band + s.floor:11.4g} "
                         f"{s.ratio:7.3f} {s.band_others + s.floor:11.4g} {s.worst_time:6.1f}{flag}")
        for name in self.missing:
            lines.append(f"  {name:34s} shared by the participants, missing from ours  FAIL")
        for name, why in self.not_judged.items():
            lines.append(f"  {name:34s} not judged ({why})")
        return "\n".join(lines)

    def summary(self) -> str:
        """One line: the verdict, the signals judged and beyond the band, missing, not judged."""
        if not self.compared:
            return "NOT COMPARED: no reference data (does not count as passed)"
        w = self.worst
        text = (f"{'PASS' if self.passed else 'FAIL'}: {len(self.signals)} signals, {len(self.failed)} "
                "beyond the band")
        if w is not None:
            text += f"; worst {w.name} at {w.ratio:.3f} of its band"
        if self.missing:
            text += f"; missing from ours: {', '.join(self.missing)}"
        if self.not_judged:
            text += f"; not judged: {', '.join(f'{k} ({v})' for k, v in self.not_judged.items())}"
        return text


def wrap_deg(a: np.ndarray) -> np.ndarray:
    return (a + 180.0) % 360.0 - 180.0


def _on_grid(grid: np.ndarray, t: np.ndarray, v: np.ndarray, wrapped: bool) -> np.ndarray:
    ok = np.isfinite(v) & np.isfinite(t)
    t, v = t[ok], v[ok]
    if wrapped:  # unwrap before interpolating (the data are 10 Hz or finer)
        v = np.degrees(np.unwrap(np.radians(v)))
    out = np.interp(grid, t, v, left=np.nan, right=np.nan)
    return wrap_deg(out) if wrapped else out


def reference_values(refs: Mapping[str, Mapping[str, np.ndarray]], name: str, grid: np.ndarray
                     ) -> np.ndarray:
    """The participants' values of one signal on a time grid, shape ``(n_sims, n_t)``.

    NaN where a participant has no data; angles that wrap are expressed about the first
    available participant's value, so that they can be averaged.
    """
    wrapped = name in WRAPPED
    vals = np.array([_on_grid(grid, r["time"], r[name], wrapped) for r in refs.values()
                     if name in r]).reshape(-1, grid.size)
    if wrapped and vals.shape[0]:
        first = np.argmax(np.isfinite(vals), axis=0)
        base = vals[first, np.arange(grid.size)]
        vals = base + wrap_deg(vals - base)
    return vals


def compare(traj: Trajectory, refs: Mapping[str, Mapping[str, np.ndarray]],
            rule: str = DEFAULT_RULE) -> CaseComparison:
    """Check every signal two or more participants share against their spread.

    A shared signal our trajectory lacks fails the case (:attr:`CaseComparison.missing`); one
    only a single participant has is listed as not judged (:attr:`CaseComparison.not_judged`).
    Without any participants (``refs`` empty) the comparison is "no reference data": not passed.

    At each 10 Hz time where two or more participants have the signal, the mean is taken over
    them; our deviation is ours from that mean, largest over the case. Two bands are computed,
    each the largest over the case and the participants:

    * ``rule="others"`` (the default): each participant's deviation from the mean of the
      *other* participants. This is how our deviation is measured (from a mean we are not
      part of), so it is the same test applied to a participant as to us: a participant
      joining the others would pass it by construction.
    * ``rule="mean"``: each participant's deviation from the mean of all of them, themselves
      included (the literal reading of the data README). A participant pulls that mean toward
      itself, which shrinks its deviation by (n - 1)/n: with two participants the band is half
      their gap, and a simulation identical to either of them sits exactly on its edge.

    The floor is 1e-9 times the largest magnitude of the mean (at least 1e-9): round-off of
    the printed data. The comparison also says which participant we are nearest to
    (:attr:`CaseComparison.closest`).

    Raises
    ------
    NescError
        For an unknown rule.
    """
    if rule not in BAND_RULES:
        raise NescError(f"rule {rule!r}: expected one of {', '.join(BAND_RULES)}")
    t = traj.t
    signals = []
    t_end = 0.0
    near: dict[str, list[float]] = {k: [] for k in refs}
    # every signal of the participants', in their order (not ours: a signal we lack must be seen)
    shared = list(dict.fromkeys(n for r in refs.values() for n in r if n != "time"))
    missing, not_judged = [], {}
    for name in shared:
        holders = sum(1 for r in refs.values() if name in r)
        if holders < 2:
            not_judged[name] = "one participant"
            continue
        if name not in traj.columns:
            missing.append(name)
            continue
        vals = reference_values(refs, name, t)
        fin = np.isfinite(vals)
        count = fin.sum(axis=0)
        ok = count >= 2
        if not np.any(ok):
            not_judged[name] = "no time two participants share"
            continue
        v = vals[:, ok]
        f = fin[:, ok]
        n = count[ok]
        total = np.where(f, v, 0.0).sum(axis=0)
        m = total / n
        others = np.where(f, (total - np.where(f, v, 0.0)) / np.maximum(n - 1, 1), np.nan)
        d_ref, d_oth, d_ours = v - m, v - others, traj.columns[name][ok] - m
        if name in WRAPPED:
            d_ref, d_oth, d_ours = wrap_deg(d_ref), wrap_deg(d_oth), wrap_deg(d_ours)
        band = float(np.nanmax(np.abs(d_ref)))
        band_others = float(np.nanmax(np.abs(d_oth)))
        dev = np.abs(d_ours)
        if np.all(np.isfinite(dev)):
            k = int(np.argmax(dev))
            deviation = float(dev[k])
        else:
            k = int(np.argmax(~np.isfinite(dev)))
            deviation = math.inf
        floor = 1e-9 * max(1.0, float(np.max(np.abs(m))))
        sc = SignalComparison(name, deviation, band, band_others, floor, int(vals.shape[0]),
                              float(t[ok][k]), rule)
        signals.append(sc)
        t_end = max(t_end, float(t[ok][-1]))
        with_it = [sim for sim, r in refs.items() if name in r]
        ours = traj.columns[name][ok]
        for row, sim in enumerate(with_it):
            d = ours - v[row]
            d = wrap_deg(d) if name in WRAPPED else d
            if np.any(np.isfinite(d)):
                near[sim].append(float(np.nanmax(np.abs(d))) / sc.limit)
    closeness = {k: float(np.median(x)) for k, x in near.items() if x}
    return CaseComparison(traj.case.id, tuple(signals), tuple(refs), t_end, rule, closeness,
                          tuple(missing), not_judged)


def plot_case(traj: Trajectory, refs: Mapping[str, Mapping[str, np.ndarray]],
                 path: str | Path, comparison: CaseComparison | None = None) -> Path:
    """One PNG: every compared signal (or, without participants, the main ones) over time.

    The participants are thin coloured lines, flightsim a black dashed line; a signal outside
    its band has its title in red.
    """
    import matplotlib  # lazy: matplotlib, for the PNGs only

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    comparison = comparison or (compare(traj, refs) if refs else None)
    if comparison is not None and comparison.signals:
        names = [s.name for s in comparison.signals]
        by_name = {s.name: s for s in comparison.signals}
    else:
        names = [n for n in ("altitudeMsl_ft", "latitude_deg", "longitude_deg", "feVelocity_ft_s_X",
                             "feVelocity_ft_s_Y", "feVelocity_ft_s_Z", "eulerAngle_deg_Roll",
                             "eulerAngle_deg_Pitch", "eulerAngle_deg_Yaw",
                             "bodyAngularRateWrtEi_deg_s_Roll", "bodyAngularRateWrtEi_deg_s_Pitch",
                             "bodyAngularRateWrtEi_deg_s_Yaw", "mach", "localGravity_ft_s2",
                             "aero_bodyForce_lbf_X", "aero_bodyForce_lbf_Z") if n in traj.columns]
        by_name = {}
    ncol = 4 if len(names) > 9 else 3
    nrow = max(1, math.ceil(len(names) / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 2.3 * nrow), squeeze=False)
    fig.subplots_adjust(left=0.06, right=0.98, bottom=0.3 / (2.3 * nrow),
                        top=1.0 - 1.0 / (2.3 * nrow), wspace=0.3, hspace=0.5)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, name in zip(axes.flat, names, strict=False):
        for i, (sim, r) in enumerate(refs.items()):
            if name in r:
                ax.plot(r["time"], r[name], color=colors[i % len(colors)], lw=1.0, alpha=0.8,
                        label=sim)
        ax.plot(traj.t, traj.columns[name], "k--", lw=1.2, label="flightsim")
        ax.set_xlim(0.0, traj.case.duration_s)
        s = by_name.get(name)
        title = name if s is None else f"{name}  ({s.ratio:.2f} of band)"
        ax.set_title(title, fontsize=8, color="k" if s is None or s.passed else "r")
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.3)
    for ax in list(axes.flat)[len(names):]:
        ax.axis("off")
    handles = {}
    for ax in axes.flat:
        for line in ax.get_lines():
            handles.setdefault(line.get_label(), line)
    if handles:
        fig.legend(list(handles.values()), list(handles), loc="upper right", fontsize=8,
                   ncol=len(handles), frameon=False)
    verdict = "" if comparison is None else (" - PASS" if comparison.passed else " - FAIL")
    fig.suptitle(f"NESC case {traj.case.id}: {traj.case.title}{verdict}", fontsize=11,
                 y=1.0 - 0.15 / (2.3 * nrow), va="top")
    path = Path(path)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
