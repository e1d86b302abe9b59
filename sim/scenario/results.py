"""What a scenario run gives: metrics with limits and a verdict, PNGs, the flights it recorded.

:class:`ScenarioResult` passes when every :class:`Metric` with a limit is within it; it prints
as a table and serialises to plain data for ``flightsim validate --json``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any


class ScenarioError(ValueError):
    """An unknown scenario, a scenario module without a scenario, or bad scenario options."""


#: the comparison kinds of a metric's limit
KINDS = ("max", "min", "true")


@dataclass
class Metric:
    """One measured number and, when it decides the verdict, its limit.

    Attributes
    ----------
    name : str
        Dotted, e.g. ``"phi_step.interaction.beta"``.
    value : float or bool
    limit : float or None
        None: reported only.
    kind : {"max", "min", "true"}
        ``"max"``: passes when ``value <= limit``; ``"min"``: ``value >= limit``;
        ``"true"``: passes when the value is true (no number for the limit).
    unit : str
        ``"%"``, ``"s"``, ``"deg"``, ``"1"``, ...
    description : str
    """

    name: str
    value: float | bool
    limit: float | None = None
    kind: str = "max"
    unit: str = ""
    description: str = ""

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ScenarioError(f"metric {self.name}: kind {self.kind!r}, expected one of {KINDS}")

    @property
    def checked(self) -> bool:
        """Whether it has a limit (a bool metric always has one: being true)."""
        return self.kind == "true" or self.limit is not None

    @property
    def passed(self) -> bool | None:
        """Whether the value meets the limit (None when it has none; NaN fails)."""
        if self.kind == "true":
            return bool(self.value)
        if self.limit is None:
            return None
        v = float(self.value)
        if not math.isfinite(v):
            return False
        return v <= self.limit if self.kind == "max" else v >= self.limit

    def limit_text(self) -> str:
        """``"<= 2"``, ``">= 0.5"``, ``"true"`` or ``""``."""
        if self.kind == "true":
            return "true"
        if self.limit is None:
            return ""
        return f"{'<=' if self.kind == 'max' else '>='} {_num(self.limit)}"

    def value_text(self) -> str:
        """The value, readable."""
        if isinstance(self.value, bool) or self.kind == "true":
            return "true" if self.value else "false"
        return _num(float(self.value))

    def to_dict(self) -> dict:
        """``{"value", "limit", "kind", "passed", "unit", "description"}`` (JSON-safe)."""
        v = self.value if isinstance(self.value, bool) else _json_float(float(self.value))
        lim = None if self.limit is None else _json_float(float(self.limit))
        return {"value": v, "limit": lim, "kind": self.kind, "passed": self.passed,
                "unit": self.unit, "description": self.description}


def _num(v: float) -> str:
    if not math.isfinite(v):
        return str(v)
    if v == 0:
        return "0"
    a = abs(v)
    return f"{v:.4g}" if 1e-3 <= a < 1e5 else f"{v:.3e}"


def _json_float(v: float):
    return v if math.isfinite(v) else str(v)


@dataclass
class RecordedFlight:
    """A flight to put in the scenario's recording.

    Attributes
    ----------
    label : str
        Its name in the recording, e.g. ``"phi step, 1 deg"``.
    flight : flightsim.closedloop.records.Flight
    channels : dict of str to str
        Controlled channel -> unit of its values (``"rad"`` shows in deg).
    baseline : Flight or None
        A flight with no command whose responses are subtracted.
    """

    label: str
    flight: Any
    channels: dict
    baseline: Any = None


@dataclass
class ScenarioResult:
    """What a scenario run measured and decided.

    Attributes
    ----------
    name, title : str
    header : str
        What the flight verifies, with which aircraft, earth and atmosphere.
    metrics : list of Metric
    tables : list of str
        Further text sections (sweeps, comparisons), printed after the metrics.
    data : dict
        Plain data behind the tables (JSON-safe).
    pngs : list of str
    recording : list of str
        The ``.rrd`` files written (normally one).
    flights : dict
        Label -> Flight (not in :meth:`to_dict`).
    record : list of RecordedFlight
        The flights the recording holds.
    notes : list of str
    elapsed_s : float
    error : str or None
        Why the run stopped early (an exception), if it did.
    recording_error : str or None
        Why a recording that was asked for could not be written (the run then exits 1, whatever
        its metrics said).
    """

    name: str
    title: str
    header: str
    metrics: list[Metric] = field(default_factory=list)
    tables: list[str] = field(default_factory=list)
    data: dict = field(default_factory=dict)
    pngs: list[str] = field(default_factory=list)
    recording: list[str] = field(default_factory=list)
    flights: dict = field(default_factory=dict)
    record: list[RecordedFlight] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    elapsed_s: float = 0.0
    error: str | None = None
    recording_error: str | None = None
    #: the run's recording, handed each flight :meth:`record_flight` records (set by the runner)
    recorder: Any = field(default=None, repr=False, compare=False)

    def record_flight(self, label: str, flight, channels: dict, baseline=None) -> RecordedFlight:
        """Put a flight in the recording (appended to :attr:`record`) as soon as it is flown: the
        run's recording writes it while the run goes on. The first flight recorded is the one the
        viewer opens the run's file on: record the headline first. Returns the
        :class:`RecordedFlight`."""
        rf = RecordedFlight(label, flight, channels, baseline)
        self.record.append(rf)
        if self.recorder is not None:
            self.recorder.add(rf)
        return rf

    def add(self, name: str, value, limit: float | None = None, kind: str = "max", unit: str = "",
            description: str = "") -> Metric:
        """Append a :class:`Metric` and return it."""
        m = Metric(name, value, limit, kind, unit, description)
        self.metrics.append(m)
        return m

    def metric(self, name: str) -> Metric:
        """The metric called ``name`` (KeyError listing the known ones)."""
        for m in self.metrics:
            if m.name == name:
                return m
        raise KeyError(f"{self.name}: no metric {name!r}; known: {', '.join(m.name for m in self.metrics)}")

    @property
    def passed(self) -> bool:
        """No error, and every metric with a limit met it."""
        return self.error is None and all(m.passed is not False for m in self.metrics)

    @property
    def failures(self) -> list[Metric]:
        """The metrics that did not meet their limits."""
        return [m for m in self.metrics if m.passed is False]

    def table(self) -> str:
        """The metrics as an aligned text table with a verdict line."""
        rows = [("metric", "value", "unit", "limit", "")]
        for m in self.metrics:
            mark = {True: "pass", False: "FAIL", None: ""}[m.passed]
            rows.append((m.name, m.value_text(), m.unit, m.limit_text(), mark))
        w = [max(len(r[k]) for r in rows) for k in range(5)]
        lines = [f"{r[0]:<{w[0]}}  {r[1]:>{w[1]}}  {r[2]:<{w[2]}}  {r[3]:<{w[3]}}  {r[4]}".rstrip()
                 for r in rows]
        lines.insert(1, "-" * len(lines[0]))
        verdict = "PASSED" if self.passed else "FAILED"
        extra = f" ({len(self.failures)} over their limits)" if self.failures else ""
        if self.error:
            extra += f"; stopped: {self.error}"
        lines.append(f"{self.name}: {verdict}{extra} in {self.elapsed_s:.1f} s")
        return "\n".join(lines)

    def report(self) -> str:
        """Header, metrics table, further tables, notes and written files."""
        out = [self.title, "=" * len(self.title), self.header.strip(), "", self.table()]
        for t in self.tables:
            out += ["", t]
        if self.notes:
            out += [""] + [f"note: {n}" for n in self.notes]
        for p in self.pngs:
            out.append(f"wrote {p}")
        for p in self.recording:
            out.append(f"wrote {p}")
        return "\n".join(out)

    def to_dict(self) -> dict:
        """Plain data: ``{"name", "passed", "metrics": {name: {...}}, "data", "pngs", ...}``."""
        return {"name": self.name, "title": self.title, "passed": self.passed, "error": self.error,
                "elapsed_s": self.elapsed_s,
                "metrics": {m.name: m.to_dict() for m in self.metrics},
                "data": self.data, "pngs": list(self.pngs), "recording": list(self.recording),
                "notes": list(self.notes), "recording_error": self.recording_error}

    def markdown(self) -> str:
        """The header, metrics and tables as markdown (a recording's summary)."""
        lines = [f"# {self.title}", "", self.header.strip(), "",
                 f"**{'PASSED' if self.passed else 'FAILED'}**", "",
                 "| metric | value | unit | limit | |", "|---|---:|---|---|---|"]
        for m in self.metrics:
            mark = {True: "pass", False: "**FAIL**", None: ""}[m.passed]
            lines.append(f"| {m.name} | {m.value_text()} | {m.unit} | {m.limit_text()} | {mark} |")
        for t in self.tables:
            lines += ["", "```", t, "```"]
        return "\n".join(lines)
