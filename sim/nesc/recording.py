"""Rerun recordings of NESC check-cases: our trajectory beside the participants', and the check.

One recording per case (``"NESC case <id>: <title>"``), several cases merged into one file
(:func:`flightsim.scenario.join.place_files`). Entities, all on the ``time`` timeline:

``/check/<signal>``
    The test itself: our deviation from the participants' mean, and the band (plus and
    minus the verdict's limit, :mod:`flightsim.nesc.comparison`), at the comparison's 10 Hz times.
``/signals/<signal>/flightsim``, ``/signals/<signal>/<sim_NN>``
    Our trajectory and each participant's, in the NESC units.
``/path/flightsim``, ``/path/<sim_NN>``
    The path in Earth-fixed (ECEF) axes, ft, relative to our start point: one strip each.
``/summary``
    The case, the verdict and the table of every compared signal (markdown).

Properties (``flightsim``): ``format``, ``kind`` (``"nesc"``), ``case``, ``title``, ``status``,
``rule``, ``passed``, ``dt``, ``integrator``, ``versions``, ``command``.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from flightsim.nesc.comparison import CaseComparison, reference_values, wrap_deg
from flightsim.nesc.flights import WRAPPED, Trajectory
from flightsim.recording import RecordingError
from flightsim.recording.process import temp_folder
from flightsim.recording.properties import package_versions
from flightsim.recording.targets import DEFAULT_GRPC_URL, viewer_listening
from flightsim.recording.view import TIMELINE, time_axis
from flightsim.scenario.join import place_files

__all__ = ["GROUPS", "CaseRecordings", "case_blueprint", "case_summary_markdown", "group_of", "record_case",
           "record_cases"]

#: the participants' colours (sim_01 .. sim_06) and ours
_SIM_COLORS = ((31, 119, 180), (44, 160, 44), (148, 103, 189), (140, 86, 75), (227, 119, 194),
               (127, 127, 127))
_OURS = (255, 127, 14)
_PATH = ("gePosition_ft_X", "gePosition_ft_Y", "gePosition_ft_Z")


def _entity(name: str) -> str:
    return name.replace("/", "_")


def _sim_color(sim: str) -> tuple[int, int, int]:
    try:
        return _SIM_COLORS[(int(sim.rsplit("_", 1)[-1]) - 1) % len(_SIM_COLORS)]
    except ValueError:
        return _SIM_COLORS[-1]


def case_summary_markdown(traj: Trajectory, comparison: CaseComparison | None) -> str:
    """The case, how it was flown, the verdict and the signal table."""
    c = traj.case
    lines = [f"# NESC case {c.id}: {c.title}", "",
             f"- flown: {traj.status}, {traj.t[-1]:g} s simulated in {traj.wall_time_s:.2f} s "
             f"({traj.integrator}, step {traj.dt:g} s)"]
    lines.append(f"- verifies: {c.verifies.strip()}")
    lines.append(f"- planet: {c.planet_key}; vehicle: {c.vehicle}; duration {c.duration_s:g} s")
    if comparison is None:
        lines += ["", "No participants' trajectories are kept for this case: it is checked for "
                      "physical sanity by the tests, not compared (no reference data: it does not "
                      "count as passed)."]
        return "\n".join(lines) + "\n"
    near = comparison.closest
    rule = {"others": "each participant's largest deviation from the mean of the others",
            "mean": "each participant's largest deviation from the mean of all"}[comparison.rule]
    lines += [f"- participants: {', '.join(comparison.sims)}",
              f"- band: {rule}, plus a round-off floor",
              f"- verdict: **{'PASS' if comparison.passed else 'FAIL'}** ({len(comparison.failed)} of "
              f"{len(comparison.signals)} signals beyond the band)"]
    if near is not None:
        lines.append(f"- closest participant: {near[0]} (median over the signals of its largest "
                     f"distance from ours: {near[1]:.3g} of the band)")
    if comparison.missing:
        lines.append(f"- shared by the participants and missing from ours (each fails the case): "
                     f"{', '.join(comparison.missing)}")
    for name, why in comparison.not_judged.items():
        lines.append(f"- not judged ({why}): {name}")
    lines += ["", "| signal | sims | our largest deviation | band | ratio | at t [s] |",
              "|---|---|---|---|---|---|"]
    for s in comparison.signals:
        flag = "" if s.passed else " **FAIL**"
        lines.append(f"| {s.name} | {s.n_sims} | {s.deviation:.4g} | {s.limit:.4g} | {s.ratio:.3f}{flag} "
                     f"| {s.worst_time:.1f} |")
    return "\n".join(lines) + "\n"


#: tabs of signals, by the start of their NESC names (the rest go to the last)
GROUPS = (
    ("position", ("gePosition", "eiPosition", "altitudeMsl", "latitude", "longitude", "localGravity")),
    ("velocity", ("eiVelocity", "feVelocity", "altitudeRate")),
    ("attitude and rates", ("eulerAngle", "bodyAngularRate")),
    ("air data", ("speedOfSound", "airDensity", "ambient", "mach", "dynamicPressure", "trueAirspeed",
                  "equivalentAirspeed", "angleOf")),
    ("aerodynamics", ("aero_",)),
    ("controls and thrust", ()),
)


def group_of(name: str) -> str:
    """The tab a NESC signal is shown in."""
    for g, prefixes in GROUPS:
        if any(name.startswith(pre) for pre in prefixes):
            return g
    return GROUPS[-1][0]


def case_blueprint(signals: Sequence[str], compared: Sequence[str], has_path: bool):
    """The check and the signals, a tab per group of signals (one plot each), the 3-D path; the
    summary beside."""
    import rerun.blueprint as rrb  # lazy: rerun, for recordings only

    axis = time_axis()  # the whole case, zoomed together

    def tabs(prefix, names, name):
        groups = []
        for g, _ in GROUPS:
            views = [rrb.TimeSeriesView(origin=f"/{prefix}/{_entity(n)}", name=n, axis_x=axis) for n in names
                     if group_of(n) == g]
            if views:
                groups.append(rrb.Grid(*views, name=g))
        return rrb.Tabs(*groups, name=name) if groups else None

    top = [t for t in (tabs("check", compared, "check: ours - mean, and the band"),
                       tabs("signals", signals, "signals: ours and the participants'")) if t is not None]
    if has_path:
        top.append(rrb.Spatial3DView(origin="/path", name="path (ECEF, ft, from our start)"))
    main = rrb.Tabs(*top) if top else rrb.TextDocumentView(origin="/summary")
    return rrb.Blueprint(rrb.Horizontal(main, rrb.TextDocumentView(origin="/summary", name="summary"),
                                        column_shares=[3, 1]), collapse_panels=True)


def record_case(traj: Trajectory, refs: Mapping[str, Mapping[str, np.ndarray]],
                comparison: CaseComparison | None, path: Path | None = None, *, spawn: bool = False,
                connect: str | None = None, properties: Mapping | None = None) -> None:
    """One case's recording: to a file, a spawned viewer and/or a running one."""
    import rerun as rr  # lazy: rerun, for recordings only

    t = traj.t
    names = [n for n in traj.columns if n != "time"]
    compared = [s.name for s in comparison.signals] if comparison is not None else []
    has_path = all(k in traj.columns for k in _PATH)
    rec = rr.RecordingStream("flightsim-nesc")
    sinks = []
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        sinks.append(rr.FileSink(str(path)))
    if connect is not None:
        url = DEFAULT_GRPC_URL if connect in ("", "default") else connect
        if not viewer_listening(url):
            raise RecordingError(f"--connect {url}: no Rerun viewer is listening there")
        sinks.append(rr.GrpcSink(url))
    if spawn:
        rec.spawn(connect=False)
        if viewer_listening(DEFAULT_GRPC_URL):
            sinks.append(rr.GrpcSink(DEFAULT_GRPC_URL))
    if not sinks:
        raise RecordingError("no file and no viewer to record to")
    rec.set_sinks(*sinks, default_blueprint=case_blueprint(names, compared, has_path))
    rec.send_recording_name(f"NESC case {traj.case.id}: {traj.case.title}")
    props = {"format": "flightsim-nesc-recording-1", "kind": "nesc", "case": traj.case.id,
             "title": traj.case.title, "status": traj.status, "dt": traj.dt,
             "integrator": traj.integrator, "versions": json.dumps(package_versions()),
             "rule": "" if comparison is None else comparison.rule,
             "passed": "" if comparison is None else str(comparison.passed).lower()}
    props.update(properties or {})
    rec.send_property("flightsim", rr.AnyValues(**props))
    rec.log("summary", rr.TextDocument(case_summary_markdown(traj, comparison),
                                       media_type=rr.MediaType.MARKDOWN), static=True)

    def series(entity, times, values, labels, colors, widths):
        rec.log(entity, rr.SeriesLines(names=labels, colors=colors, widths=widths), static=True)
        v = np.asarray(values, dtype=np.float64).reshape(times.size, -1)
        rec.send_columns(entity, indexes=[rr.TimeColumn(TIMELINE, duration=times)],
                         columns=rr.Scalars.columns(scalars=v))

    for n in names:
        e = f"signals/{_entity(n)}"
        series(f"{e}/flightsim", t, traj.columns[n], ["flightsim"], [_OURS], [2.5])
        for sim, r in refs.items():
            if n in r:
                ok = np.isfinite(r[n]) & np.isfinite(r["time"])
                series(f"{e}/{sim}", r["time"][ok], r[n][ok], [sim], [_sim_color(sim)], [1.2])
    for s in (comparison.signals if comparison is not None else ()):
        vals = reference_values(refs, s.name, t)
        fin = np.isfinite(vals)
        ok = fin.sum(axis=0) >= 2
        m = np.where(fin[:, ok], vals[:, ok], 0.0).sum(axis=0) / fin[:, ok].sum(axis=0)
        d = traj.columns[s.name][ok] - m
        d = wrap_deg(d) if s.name in WRAPPED else d
        lim = np.full(d.size, s.limit)
        series(f"check/{_entity(s.name)}", t[ok], np.column_stack([d, lim, -lim]),
               ["ours - mean", "+band", "-band"], [_OURS, (200, 60, 60), (200, 60, 60)], [2.0, 1.0, 1.0])
    if has_path:
        start = np.array([traj.columns[k][0] for k in _PATH])
        rec.log("path", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        strips = {"flightsim": (np.column_stack([traj.columns[k] for k in _PATH]) - start, _OURS)}
        for sim, r in refs.items():
            if all(k in r for k in _PATH):
                p = np.column_stack([r[k] for k in _PATH])
                strips[sim] = (p[np.all(np.isfinite(p), axis=1)] - start, _sim_color(sim))
        for who, (pts, col) in strips.items():
            rec.log(f"path/{who}", rr.LineStrips3D([pts.astype(np.float32)], colors=[col],
                                                   radii=rr.Radius.ui_points(1.5)), static=True)
    rec.flush(timeout_sec=30.0)
    rec.disconnect()


class CaseRecordings:
    """The recording of a ``flightsim nesc`` run, written case by case as each is flown.

    :meth:`add` records a finished case at once (to a file of its own in a temporary folder,
    and to the viewers); :meth:`finish` puts the files at ``path`` (merged) and returns them. An
    interrupted run calls :meth:`finish` too, and keeps the cases it finished. The temporary
    folder goes on every way out (use it as a context manager).
    """

    def __init__(self, path: Path | None, *, spawn: bool = False, connect: str | None = None,
                 properties: Mapping | None = None) -> None:
        self.path = None if path is None else Path(path)
        self.spawn, self.connect, self.properties = spawn, connect, dict(properties or {})
        self._tmp = None if path is None else Path(temp_folder("nesc-rrd", beside=self.path))
        self._files: list[Path] = []
        self._k = 0

    def add(self, traj: Trajectory, refs: Mapping, comparison: CaseComparison | None) -> None:
        """Record one finished case."""
        k, self._k = self._k, self._k + 1
        spawn = self.spawn and k == 0  # the first case starts the viewer, the next connect to it
        connect = self.connect if self.connect is not None else ("default" if self.spawn and k else None)
        f = None if self._tmp is None else self._tmp / f"{k:02d}.rrd"
        if f is None and not spawn and connect is None:
            return
        record_case(traj, refs, comparison, f, spawn=spawn, connect=connect, properties=self.properties)
        if f is not None:
            self._files.append(f)

    def finish(self) -> list[Path]:
        """Put the recorded cases at ``path`` (one file; one per case beside it when the ``rerun``
        tool cannot merge) and return the files; none without a path or a case."""
        files, self._files = self._files, []
        if self.path is None or not files:
            return []
        return place_files(files, self.path)[0]

    def close(self) -> None:
        """Remove the temporary folder (what :meth:`finish` did not place goes with it)."""
        if self._tmp is not None:
            shutil.rmtree(self._tmp, ignore_errors=True)

    def __enter__(self) -> CaseRecordings:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def record_cases(entries: Sequence[tuple[Trajectory, Mapping, CaseComparison | None]],
                 path: Path | None, *, spawn: bool = False, connect: str | None = None,
                 properties: Mapping | None = None) -> list[Path]:
    """Record several cases: one recording each, merged into ``path`` (or one file each beside it
    when the ``rerun`` tool cannot merge). Returns the files written."""
    with CaseRecordings(path, spawn=spawn, connect=connect, properties=properties) as rec:
        for traj, refs, cmp in entries:
            rec.add(traj, refs, cmp)
        return rec.finish()
