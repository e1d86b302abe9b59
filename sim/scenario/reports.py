"""``flightsim validate``: every scenario run headless, with a table, JSON and JUnit XML reports."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from xml.sax.saxutils import escape, quoteattr

from flightsim.scenario.base import Progress, RunOptions
from flightsim.scenario.discovery import PACKAGE, discover, get
from flightsim.scenario.results import ScenarioResult


def summary_table(results: Iterable[ScenarioResult]) -> str:
    """Every scenario's metrics table, then one verdict line per scenario."""
    results = list(results)
    parts = [r.table() for r in results]
    w = max((len(r.name) for r in results), default=8)
    lines = [f"{r.name:<{w}}  {'pass' if r.passed else 'FAIL'}  {r.elapsed_s:7.1f} s"
             + (f"  ({len(r.failures)} metrics over their limits)" if r.failures else "")
             + (f"  error: {r.error}" if r.error else "") for r in results]
    n_fail = sum(not r.passed for r in results)
    lines.append(f"{len(results) - n_fail} passed, {n_fail} failed")
    return "\n\n".join(parts + ["\n".join(lines)])


def results_json(results: Iterable[ScenarioResult]) -> dict:
    """``{"passed": bool, "scenarios": {name: ScenarioResult.to_dict()}}``."""
    results = list(results)
    return {"passed": all(r.passed for r in results),
            "scenarios": {r.name: r.to_dict() for r in results}}


def junit_xml(results: Iterable[ScenarioResult], suite: str = "flightsim.validate") -> str:
    """JUnit XML: a test suite per scenario, a test case per metric with a limit.

    A scenario that stopped with an exception has one case with an ``<error>``.
    """
    results = list(results)
    out = ['<?xml version="1.0" encoding="UTF-8"?>']
    tests = sum(max(1, sum(m.checked for m in r.metrics)) for r in results)
    fails = sum(len(r.failures) for r in results)
    errors = sum(r.error is not None for r in results)
    total_t = sum(r.elapsed_s for r in results)
    out.append(f"<testsuites name={quoteattr(suite)} tests=\"{tests}\" failures=\"{fails}\" "
               f"errors=\"{errors}\" time=\"{total_t:.3f}\">")
    for r in results:
        cases = [m for m in r.metrics if m.checked]
        n = max(1, len(cases)) if r.error is None else 1
        out.append(f"  <testsuite name={quoteattr(r.name)} tests=\"{n}\" "
                   f"failures=\"{len(r.failures) if r.error is None else 0}\" "
                   f"errors=\"{int(r.error is not None)}\" time=\"{r.elapsed_s:.3f}\">")
        cls = quoteattr(f"{PACKAGE}.{r.name}")
        if r.error is not None:
            out.append(f"    <testcase classname={cls} name=\"run\" time=\"{r.elapsed_s:.3f}\">")
            out.append(f"      <error message={quoteattr(r.error)}>{escape(r.error)}</error>")
            out.append("    </testcase>")
        else:
            if not cases:
                out.append(f"    <testcase classname={cls} name=\"run\" time=\"{r.elapsed_s:.3f}\"/>")
            for m in cases:
                text = f"{m.name} = {m.value_text()} {m.unit} (limit {m.limit_text()})"
                if m.passed:
                    out.append(f"    <testcase classname={cls} name={quoteattr(m.name)} time=\"0\">"
                               f"<system-out>{escape(text)}</system-out></testcase>")
                else:
                    out.append(f"    <testcase classname={cls} name={quoteattr(m.name)} time=\"0\">")
                    out.append(f"      <failure message={quoteattr(text)}>{escape(m.description)}"
                               "</failure>")
                    out.append("    </testcase>")
        out.append("  </testsuite>")
    out.append("</testsuites>")
    return "\n".join(out) + "\n"


def validate(names: Sequence[str] | None = None, quick: bool = False,
             progress: Progress | None = None, png_dir: Path | None = None,
             on_result: Callable[[ScenarioResult], None] | None = None) -> list[ScenarioResult]:
    """Run scenarios headless (no recording, no viewer) and return their results.

    Parameters
    ----------
    names : sequence of str, optional
        Default: every scenario.
    quick : bool
        Their short forms.
    progress : Progress, optional
    png_dir : Path, optional
        Write each scenario's PNGs under ``png_dir/<name>``.
    on_result : callable, optional
        Called with each result as it is ready.

    Raises
    ------
    ScenarioError
        An unknown name (before anything runs).
    """
    scenarios = [get(n, allow_script=True) for n in names] if names else list(discover().values())
    progress = progress or Progress()
    results = []
    for k, sc in enumerate(scenarios):
        if progress.enabled:
            progress.stream.write(f"[{k + 1}/{len(scenarios)}] {sc.name}\n")
        opts = RunOptions(quick=quick, png_dir=None if png_dir is None else Path(png_dir) / sc.name,
                          progress=progress)
        r = sc.execute(opts)
        results.append(r)
        if on_result is not None:
            on_result(r)
    return results
