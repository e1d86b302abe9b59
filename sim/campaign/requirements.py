"""Robustness requirements judged on a campaign's table: ``flightsim validate --campaign``.

A scenario states requirements such as P(interaction <= 2 %) >= 0.95
(:class:`flightsim.scenario.campaign.CampaignRequirement`). Each is judged on the lower end of
the two-sided Clopper-Pearson interval of the estimated probability (k of n samples in the
event), as the campaign summary prints it:

* ``pass``: the lower bound is at least the required probability;
* ``fail``: it is not, and the campaign was large enough that it could have been (or the upper
  bound is below the requirement: refuted whatever n);
* ``too few samples``: fewer than :func:`samples_needed` samples, so that even every sample in
  the event could not show the requirement (a small CI campaign); reported as skipped, not
  failed, unless the upper bound already refutes it.

JUnit output: a test suite per scenario's campaign, a test case per requirement (``failure``
for ``fail``, ``skipped`` for too few samples).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from xml.sax.saxutils import escape, quoteattr

import numpy as np
import pyarrow.parquet as pq
from flightsim.analysis.statistics import clopper_pearson


def samples_needed(probability: float, confidence: float = 0.95) -> float:
    """The fewest samples whose lower Clopper-Pearson bound can reach ``probability`` (all of them
    in the event): ``(alpha / 2) ** (1 / n) >= probability``."""
    if probability <= 0.0:
        return 1
    if probability >= 1.0:
        return math.inf
    a = (1.0 - confidence) / 2.0
    return int(math.ceil(math.log(a) / math.log(probability) - 1e-12))


@dataclass
class RequirementResult:
    scenario: str
    name: str
    probability: float
    confidence: float
    k: int
    n: int
    estimate: float
    ci: tuple[float, float]
    verdict: str  # "pass", "fail", "too few samples"
    text: str
    description: str = ""

    @property
    def passed(self) -> bool:
        return self.verdict == "pass"

    def to_dict(self) -> dict:
        return {"name": self.name, "probability": self.probability, "confidence": self.confidence,
                "k": self.k, "n": self.n, "estimate": self.estimate, "ci": list(self.ci),
                "verdict": self.verdict, "text": self.text, "description": self.description}


def _event(table, case, req) -> np.ndarray:
    if req.metrics is None:
        return table.column("passed").to_numpy(zero_copy_only=False).astype(bool)
    by_name = {m.name: m for m in case.metrics}
    ok = np.ones(table.num_rows, dtype=bool)
    for name in req.metrics:
        m = by_name.get(name)
        if m is None:
            raise ValueError(f"{case.scenario}: requirement {req.name!r}: no metric {name!r}; "
                             f"expected one of {', '.join(by_name)}")
        v = table.column(name).to_numpy(zero_copy_only=False)
        if m.kind == "true":
            ok &= v.astype(bool)
            continue
        limit = req.limit if req.limit is not None else m.limit
        if limit is None:
            raise ValueError(f"{case.scenario}: requirement {req.name!r}: metric {name!r} has no limit")
        v = v.astype(float)
        ok &= np.isfinite(v) & (v <= limit)
    return ok


def check(table_path, case) -> list[RequirementResult]:
    """Every requirement of ``case`` judged on the campaign table at ``table_path``."""
    table = pq.read_table(table_path)
    n = table.num_rows
    out = []
    for req in case.robustness_requirements():
        k = int(_event(table, case, req).sum())
        lo, hi = clopper_pearson(k, n, req.confidence)
        need = samples_needed(req.probability, req.confidence)
        pct = f"{100 * req.confidence:g} %"
        head = (f"{k}/{n} samples in the event, P = {k / n if n else math.nan:.4g}, "
                f"{pct} interval [{lo:.4g}, {hi:.4g}]; required {req.probability:g} on the lower bound")
        if lo >= req.probability:
            verdict, why = "pass", ""
        elif hi < req.probability:
            verdict, why = "fail", ": refuted (the upper bound is below the requirement)"
        elif n < need:
            verdict, why = "too few samples", (f": not shown; {n} samples cannot show it "
                                               f"(at least {need}, all in the event)")
        else:
            verdict, why = "fail", ": not shown (the lower bound is below the requirement)"
        out.append(RequirementResult(case.scenario, req.name, req.probability, req.confidence, k, n,
                                     k / n if n else math.nan, (lo, hi), verdict, head + why,
                                     req.description))
    return out


def table_text(results: list[RequirementResult]) -> str:
    """One line per requirement, then the verdict counts."""
    lines = []
    for r in results:
        mark = {"pass": "pass", "fail": "FAIL", "too few samples": "skip"}[r.verdict]
        lines.append(f"{r.scenario}  {mark}  {r.name}: {r.text}")
    n_fail = sum(r.verdict == "fail" for r in results)
    n_skip = sum(r.verdict == "too few samples" for r in results)
    lines.append(f"{len(results) - n_fail - n_skip} passed, {n_fail} failed, {n_skip} with too few samples")
    return "\n".join(lines)


def junit_xml(by_scenario: dict, errors: dict | None = None, times: dict | None = None,
              suite: str = "flightsim.validate.campaign") -> str:
    """JUnit XML: a test suite per scenario campaign (``by_scenario``: name -> results), a test
    case per requirement; ``errors``: name -> message of a campaign that did not run."""
    errors = errors or {}
    times = times or {}
    names = list(dict.fromkeys([*by_scenario, *errors]))
    tests = sum(len(by_scenario.get(s, [])) or 1 for s in names)
    fails = sum(r.verdict == "fail" for rs in by_scenario.values() for r in rs)
    skips = sum(r.verdict == "too few samples" for rs in by_scenario.values() for r in rs)
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           f"<testsuites name={quoteattr(suite)} tests=\"{tests}\" failures=\"{fails}\" "
           f"errors=\"{len(errors)}\" skipped=\"{skips}\">"]
    for s in names:
        rs = by_scenario.get(s, [])
        t = float(times.get(s, 0.0))
        cls = quoteattr(f"flightsim.campaign.{s}")
        out.append(f"  <testsuite name={quoteattr(s + '.campaign')} tests=\"{len(rs) or 1}\" "
                   f"failures=\"{sum(r.verdict == 'fail' for r in rs)}\" errors=\"{int(s in errors)}\" "
                   f"skipped=\"{sum(r.verdict == 'too few samples' for r in rs)}\" time=\"{t:.3f}\">")
        if s in errors:
            out.append(f"    <testcase classname={cls} name=\"campaign\" time=\"{t:.3f}\">")
            out.append(f"      <error message={quoteattr(errors[s])}>{escape(errors[s])}</error>")
            out.append("    </testcase>")
        for r in rs:
            out.append(f"    <testcase classname={cls} name={quoteattr(r.name)} time=\"0\">")
            if r.verdict == "fail":
                out.append(f"      <failure message={quoteattr(r.text)}>{escape(r.description)}</failure>")
            elif r.verdict == "too few samples":
                out.append(f"      <skipped message={quoteattr(r.text)}/>")
            else:
                out.append(f"      <system-out>{escape(r.text)}</system-out>")
            out.append("    </testcase>")
        out.append("  </testsuite>")
    out.append("</testsuites>")
    return "\n".join(out) + "\n"
