"""Writing a scenario's recording: one Rerun recording per flight, joined into one file.

A run's recording is a :class:`RunRecording`. A scenario hands it each flight worth watching
as soon as that flight is flown (:meth:`flightsim.scenario.results.ScenarioResult.record_flight`);
flights a scenario only lists in ``result.record`` are handed over when the run ends. Each
flight becomes its own recording (its blueprint, its timeline from 0) named
``"<scenario>: <label>"``, kept at most :data:`flightsim.scenario.base.RECORDING_MAX_HZ` rows per
second of flight (:class:`FlightWriter`). It is written whole as soon as it arrives, closed,
and streamed into one ``rerun rrd filter`` that writes the run's file as the flights come
(Rerun files cannot be concatenated: each ends with a footer that indexes it; that tool reads
several from one stream). When the run ends, its summary and verdict follow as a short
continuation of each flight's recording (same recording id), or go in with a flight not
written yet; the joined file is then placed at ``options.rrd``. Without the tool's filter the
flights' files are merged at the end (:func:`merge_recordings`).

When the recording only goes to a file, it is written by a :class:`RecordingProcess`: a
second Python process, started before the scenario is even imported
(:func:`prestart`), that imports Rerun on the other core and writes each
flight while this process designs and flies the next. The flights' data (decimated rows with
their layout, channel series, properties: plain data, so that process never imports the
dynamics) cross as pickles on a thread of this process; what the run waits for at its end is
the flights it flew last, the summary, and the joined file's last bytes. If the run stops early
(an error, Ctrl-C), what was flown is still closed and placed at ``options.rrd``. A viewer
(``--spawn``/``--connect``) is fed from this process, as the live flights are.
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import json
import math
import os
import pickle
import queue
import select
import shutil
import signal
import subprocess
import sys
import threading
import uuid
from collections.abc import Mapping, Sequence
from concurrent.futures import Future
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from flightsim.recording import RecordingError
from flightsim.recording.layout import ControlLayout, FlightLayout, FlightRows, rows_of
from flightsim.recording.process import (
    RecordingProcess,
    _receive,
    _send,
    prestart,
    start_process,
    take_prestarted,
    temp_folder,
)
from flightsim.recording.recorder import DEFAULT_GRPC_URL, Recorder, append_to_recording, viewer_listening
from flightsim.recording.reflyers import register_reflyer
from flightsim.recording.streaming import BackgroundRecorder
from flightsim.recording.view import STATE_GROUPS
from flightsim.scenario.base import RECORDING_MAX_HZ, RunOptions
from flightsim.scenario.discovery import get
from flightsim.scenario.results import RecordedFlight, ScenarioError

__all__ = ["FlightWriter", "RecordingJob", "RecordingProcess", "RunRecording", "merge_recordings",
           "place_files", "prestart", "refly_scenario", "rerun_command", "run_properties",
           "scenario_replay_properties", "start_process",
           "take_prestarted", "write_jobs"]


def _channel_series(rf: RecordedFlight, name: str):
    f = rf.flight
    j = f.commands.index(name) if name in f.commands else None
    cmd = f.command_values[:, j] if j is not None else None
    y = f.response(name)
    if rf.baseline is not None:
        y = y - rf.baseline.response(name)
    lin = None
    if f.linear is not None:
        for cand in (name, f.signals.get(name, name)):
            try:
                lin = f.linear_response(cand)
                break
            except KeyError:
                continue
    return cmd, y, lin


def _decimation(t: np.ndarray, max_hz: float) -> int:
    if t.size < 2:
        return 1
    dt = float(t[1] - t[0])
    return max(1, int(math.floor(1.0 / (dt * max_hz) + 1e-9)))


@dataclass
class RecordingJob:
    """What one flight's recording holds, ready to write (plain data: it pickles)."""

    log: FlightRows               # decimated (plain data: this process does not import the dynamics)
    channels: dict[str, str]
    series: dict[str, tuple[np.ndarray | None, np.ndarray, np.ndarray | None]]  # command, nonlinear, linear
    properties: dict[str, Any]
    summary: str | None           # None: sent when the run ends (FlightWriter.finish)
    name: str


def recording_job(rf: RecordedFlight, scenario: str, properties: Mapping[str, Any],
                  summary: str | None = None, max_hz: float = RECORDING_MAX_HZ) -> RecordingJob:
    """One flight's recording as data, named ``"<scenario>: <label>"``: the log kept at
    ``max_hz``, the channels, the properties."""
    log = rf.flight.log
    k = _decimation(log.t, max_hz)
    rows = np.unique(np.r_[np.arange(0, len(log.t), k), len(log.t) - 1])
    rlog = rows_of(log, rows)
    series = {}
    for ch in rf.channels:
        cmd, y, lin = _channel_series(rf, ch)
        series[ch] = (None if cmd is None else cmd[rows], y[rows], None if lin is None else lin[rows])
    props = {"kind": "scenario", "dt": float(log.meta.get("dt", 0.0)),
             "recorded_every_n_steps": k, "x0": log.X[0], "u0": log.U[0], "flight": rf.label}
    props.update(properties)
    return RecordingJob(rlog, dict(rf.channels), series, props, summary, f"{scenario}: {rf.label}")


def run_properties(name: str, options: RunOptions) -> dict[str, Any]:
    """The properties every flight of a run ``flightsim fly NAME`` carries (the verdict comes at the end)."""
    extra = {**options.extra, "plant": options.plant}
    if options.autopilot is not None:
        extra["autopilot"] = options.autopilot
    return {"scenario": name, "command": f"flightsim fly {name}",
            **scenario_replay_properties(name, options.quick, extra)}


def scenario_replay_properties(name: str, quick: bool, extra: dict[str, Any]) -> dict[str, Any]:
    """The properties a ``flightsim fly NAME`` recording needs for :func:`refly_scenario`."""
    return {"replay_entry": "scenario",
            "args": json.dumps({"scenario": name, "quick": bool(quick), "extra": extra}, default=str)}


def refly_scenario(props: dict[str, Any], out: Path, allow_scripts: frozenset[Path] = frozenset()) -> None:
    """Re-fly a recorded ``flightsim fly NAME`` scenario (its flights, with its options) to ``out``.

    ``NAME`` must be a shipped scenario; a scenario script the recording names runs only when the
    user allowed that very file (``allow_scripts``, resolved paths, from ``--allow-script``).
    """
    a = _recorded_args(props)
    name = a.get("scenario")
    if not isinstance(name, str) or not name:
        raise RecordingError(f"property args: expected a scenario name under 'scenario', found "
                          f"{type(name).__name__}")
    extra = a.get("extra") or {}
    if not isinstance(extra, dict):
        raise RecordingError(f"property args: expected a table of scenario options under 'extra', found "
                          f"{type(extra).__name__}")
    extra = dict(extra)
    plant = extra.pop("plant", "nonlinear")
    autopilot = extra.pop("autopilot", None)
    if autopilot is not None and (not isinstance(autopilot, str) or ":" in autopilot):
        raise RecordingError(f"re-flying scenario {name!r}: its autopilot is a file "
                          f"({autopilot}); replay runs no code a recording names")
    script = name.endswith(".py") or "/" in name or "\\" in name
    if script and Path(name).resolve() not in allow_scripts:
        raise RecordingError(f"re-flying scenario {name!r}: the recording names a scenario script; replay "
                          f"runs no code a recording names (to run that file, give it yourself: "
                          f"--allow-script {name})")
    try:
        scenario = get(name, allow_script=script)
    except ScenarioError as exc:
        raise RecordingError(f"re-flying scenario {name!r}: {exc}") from None
    result = scenario.execute(RunOptions(quick=bool(a.get("quick")), rrd=Path(out),
                                         extra=extra, plant=plant, autopilot=autopilot))
    if result.error:
        raise RecordingError(f"re-flying scenario {name!r} failed: {result.error}")
    if not Path(out).is_file():
        raise RecordingError(f"re-flying scenario {name!r} wrote no recording "
                          f"({'; '.join(result.notes) or 'no flights to record'})")


def _recorded_args(props: dict[str, Any]) -> dict[str, Any]:
    """A recording's ``args`` property: a JSON object, or a one-line error."""
    raw = props.get("args")
    try:
        a = json.loads(raw) if isinstance(raw, str) else None
    except ValueError:
        a = None
    if not isinstance(a, dict):
        raise RecordingError("property args: expected the recorded arguments as a JSON object, found "
                          + ("none" if raw is None else type(raw).__name__ if not isinstance(raw, str)
                             else "text that is not one"))
    return a


register_reflyer("scenario", refly_scenario)


def _log_job(rec, job: RecordingJob) -> None:
    """Everything of one job, into a begun-to-be recorder (a Recorder or a BackgroundRecorder)."""
    log = job.log
    ned = log.layout.ned(log.X)
    rec.begin(log.layout, channels=job.channels, properties=job.properties, summary=job.summary,
              path_ned=ned - ned[0])
    rec.log_flight_log(log)
    for ch, (cmd, y, lin) in job.series.items():
        rec.log_channel(ch, log.t, command=cmd, nonlinear=y, linear=lin)
    rec.status = log.status


def _start(job: RecordingJob, path: Path | None, spawn: bool, connect: str | None):
    """Start writing one job on a recorder thread of its own; returns the recorder (to close)."""
    rec = BackgroundRecorder(path, spawn=spawn, connect=connect, name=job.name)
    try:
        _log_job(rec, job)
    except BaseException as exc:
        rec.close(f"stopped by {type(exc).__name__}: {exc}")
        raise
    return rec


def _write(job: RecordingJob, path: Path) -> str:
    """Write one job to a file, whole, on this thread; returns its recording id."""
    rec = Recorder(path, name=job.name)
    with rec:  # closed, and so readable, whatever happens
        _log_job(rec, job)
    return rec.recording_id


class _Joiner:
    """One ``rerun rrd filter`` that reads a run's recordings from its stdin as each one is
    complete and writes them all, as they are, to one file.

    Rerun's reader takes several recordings one after another on a stream, and the filter
    writes as it reads: the decoding and re-encoding that joining the files costs is done by
    that process while the run flies, not at its end. The
    files are fed from a thread of this one (the pipe goes at the filter's pace), in order.
    """

    def __init__(self, out: Path) -> None:
        cmd = rerun_command()
        if cmd is None:
            raise OSError("no rerun tool")
        self.out = out
        self.error: str | None = None
        self.fed: list[Path] = []
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        # its own session: a Ctrl-C at the terminal is this run's to handle (it finishes the file),
        # not the joiner's to die of; if this process is killed, the joiner's stdin ends and so does it
        self._proc = subprocess.Popen([*cmd, "rrd", "filter", "-o", str(out)], stdin=subprocess.PIPE,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                      start_new_session=True)
        self._thread = threading.Thread(target=self._pump, daemon=True, name="flightsim-recording-join")
        self._thread.start()

    def _pump(self) -> None:
        while True:
            path = self._queue.get()
            if path is None:
                break
            if self.error is not None:
                continue
            try:
                with open(path, "rb") as f:
                    shutil.copyfileobj(f, self._proc.stdin, 1 << 20)
                self.fed.append(path)
            except (OSError, ValueError) as exc:
                self.error = f"{type(exc).__name__}: {exc}"
        try:
            self._proc.stdin.close()
        except OSError as exc:
            self.error = self.error or f"{type(exc).__name__}: {exc}"

    def feed(self, path: Path) -> None:
        """Send one complete recording file, whole, after those sent before (returns at once)."""
        self._queue.put(path)

    def close(self, timeout: float = 300.0) -> bool:
        """End the input and wait for the file; whether it holds everything fed."""
        self._queue.put(None)
        self._thread.join(timeout)
        try:
            rc = self._proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.kill()
            return False
        return rc == 0 and self.error is None and self.out.is_file()

    def kill(self) -> None:
        if self._proc.poll() is None:
            self._proc.kill()
            self._proc.wait()
        self._queue.put(None)


class FlightWriter:
    """The recordings of one run's flights, where Rerun is, joined into one file at ``target``.

    A flight that goes to a file only is written whole when its job arrives, one after another
    on the writer's thread (side by side they only took turns at the interpreter, slower), then
    handed to a :class:`_Joiner` that writes the run's file as the flights come. One that feeds a
    viewer too is written on a recorder thread of its own, and joined once it is closed.
    What the run knows only at its end (the summary, the verdict) :meth:`finish` writes as a
    short continuation of each flight's recording (:func:`flightsim.recording.recorder.append_to_recording`),
    then the joined file is placed at ``target``. Without the ``rerun`` tool, or when it fails,
    the files are merged at the end instead (:func:`place_files`).

    Parameters
    ----------
    target : Path or None
        The file (None: only a viewer).
    spawn, connect
        A viewer to send them to as well (see :class:`flightsim.recording.recorder.Recorder`).
    """

    def __init__(self, target: Path | None, spawn: bool = False, connect: str | None = None) -> None:
        self.target = None if target is None else Path(target)
        self.connect = connect
        self.notes: list[str] = []
        # beside the target: a killed run leaves its flights there (<target>.partial-*/NNN.rrd)
        self._tmpdir = Path(temp_folder("rrd", beside=self.target)) if target is not None else None
        self._open: dict[int, tuple[Any, Path | None]] = {}
        self._closing: dict[int, threading.Thread] = {}
        self._errors: dict[int, BaseException] = {}
        self._ids: dict[int, str] = {}
        self._jobs: queue.SimpleQueue = queue.SimpleQueue()
        self._writer: threading.Thread | None = None
        # the run's end (summary, properties) once finish() has it; flights written after that
        # carry it themselves and need no continuation
        self._end: tuple[str | None, Mapping[str, Any] | None] | None = None
        self._end_lock = threading.Lock()
        self._with_end: set[int] = set()
        self._joiner: _Joiner | None = None
        if self._tmpdir is not None:
            try:
                self._joiner = _Joiner(self._tmpdir / "joined.rrd")
            except OSError:
                self._joiner = None
        # the live flights started the viewer (options.live): these join it, or start it if none did
        self._spawn_first = spawn and not _viewer_up()
        self._viewer = spawn and not self._spawn_first

    def add(self, key: int, job: RecordingJob) -> None:
        """Begin flight ``key``'s recording (its rows are written on its thread)."""
        if key in self._open:
            raise ValueError(f"flight {key} of this run was recorded already")
        path = None if self._tmpdir is None else self._tmpdir / f"{key:03d}.rrd"
        sp = self._spawn_first
        con = self.connect if self.connect is not None else ("default" if self._viewer else None)
        if path is None and con is None and not sp:
            return
        if path is not None and con is None and not sp:  # a file only: written in turn
            self._open[key] = (None, path)
            self._jobs.put((key, job, path))
            if self._writer is None:
                self._writer = threading.Thread(target=self._write_files, daemon=True,
                                                name="flightsim-recording-writer")
                self._writer.start()
            return
        self._open[key] = (_start(job, path, sp, con), path)
        if sp:  # the later ones connect once it listens (if it started: a display is needed)
            self._spawn_first = False
            self._open[key][0].wait()
            self._viewer = _viewer_up()
            if not self._viewer:
                self.notes.append("the Rerun viewer did not start (no display?): recorded to the file only")
        if path is not None:
            th = threading.Thread(target=self._close_and_join, args=(key,), daemon=True,
                                  name="flightsim-recording-close")
            self._closing[key] = th
            th.start()

    def _write_files(self) -> None:
        while True:
            item = self._jobs.get()
            if item is None:
                return
            key, job, path = item
            with self._end_lock:
                if self._end is not None:
                    summary, props = self._end
                    job = dataclasses.replace(job, summary=job.summary if summary is None else summary,
                                              properties={**job.properties, **(props or {})})
                    self._with_end.add(key)
            try:
                self._ids[key] = _write(job, path)
            except BaseException as exc:  # reported by finish (what was written is closed)
                self._errors[key] = exc
                continue
            if self._joiner is not None:
                self._joiner.feed(path)

    def _close_and_join(self, key: int) -> None:
        rec, path = self._open[key]
        try:
            rec.close()
        except BaseException as exc:  # reported by finish (the file is closed all the same)
            self._errors[key] = exc
            return
        self._ids[key] = rec.recorder.recording_id
        if self._joiner is not None:
            self._joiner.feed(path)

    def finish(self, order: Sequence[int] | None = None, summary: str | None = None,
               properties: Mapping[str, Any] | None = None) -> tuple[list[str], list[str]]:
        """Give every recording ``summary`` and ``properties``, close them all, then place the
        run's file at the target (the flights of ``order``, default every one in the order added,
        when they have to be merged). Returns (files written, notes)."""
        try:
            if summary is not None or properties:
                with self._end_lock:
                    self._end = (summary, properties)
            if self._writer is not None:
                self._jobs.put(None)
                self._writer.join()
            for th in self._closing.values():
                th.join()
            errors = list(self._errors.values())
            keys = list(self._open) if order is None else [k for k in order if k in self._open]
            ends = []
            for k in keys:
                rec, path = self._open[k]
                try:
                    if path is None:  # a viewer only: still open, it gets them itself
                        if summary is not None:
                            rec.log_summary_markdown(summary)
                        if properties:
                            rec.set_properties(dict(properties))
                        rec.close()
                    elif ((summary is not None or properties) and k not in self._errors
                          and k not in self._with_end):
                        end = append_to_recording(self._tmpdir / f"{k:03d}-end.rrd", self._ids[k],
                                                  summary=summary, properties=properties)
                        ends.append(end)
                        if self._joiner is not None:
                            self._joiner.feed(end)
                except Exception as exc:  # close them all, then report the first failure
                    errors.append(exc)
            if errors:
                raise errors[0]
            files = [p for p in (self._open[k][1] for k in keys) if p is not None]
            if self.target is None or not files:
                return [], self.notes
            j = self._joiner
            self._joiner = None
            if j is not None and j.close() and set(j.fed) >= set(files + ends):
                self.target.parent.mkdir(parents=True, exist_ok=True)
                shutil.move(str(j.out), self.target)
                return [str(self.target)], self.notes
            placed, merged = place_files(files + ends, self.target)
            if not merged:
                self.notes.append("the rerun tool could not merge the files: one recording file per flight")
            return [str(f) for f in placed], self.notes
        finally:
            self._open = {}
            if self._joiner is not None:
                self._joiner.kill()
            if self._tmpdir is not None:
                shutil.rmtree(self._tmpdir, ignore_errors=True)


def write_jobs(jobs: Sequence[RecordingJob], target: Path | None, spawn: bool = False,
               connect: str | None = None) -> tuple[list[str], list[str]]:
    """Write the jobs to ``target`` (merged) and/or a viewer; returns (files written, notes)."""
    writer = FlightWriter(target, spawn, connect)
    try:
        for k, job in enumerate(jobs):
            writer.add(k, job)
    except BaseException:
        writer.finish()  # what was begun is closed (and kept) before the error goes on
        raise
    return writer.finish()


def place_files(files: Sequence[Path], target: Path) -> tuple[list[Path], bool]:
    """Put recordings (one per file) at ``target``: moved (one) or merged (several); when they
    cannot be merged, each beside it as ``<stem>-<n>.rrd``. Returns the files and whether they
    are one file."""
    target.parent.mkdir(parents=True, exist_ok=True)
    if len(files) == 1:
        shutil.move(str(files[0]), target)
        return [target], True
    if merge_recordings(files, target):
        return [target], True
    out = []
    for k, f in enumerate(files):
        dst = target.with_name(f"{target.stem}-{k + 1}{target.suffix}")
        shutil.move(str(f), dst)
        out.append(dst)
    return out, False


class RunRecording:
    """The recording of one scenario run, written while the run goes on.

    :meth:`add` hands over a flight the moment it is flown: with a live ``process`` (and no
    viewer) it is pickled to it on a thread and written there while this process flies on;
    otherwise it is kept and written here by :meth:`finish`. :meth:`finish` sends the summary
    and the verdict, and returns the files. A process that stopped is replaced by this one (the
    flights are written here); one that ran and failed raises its error.
    """

    def __init__(self, name: str, options: RunOptions, process: RecordingProcess | None = None) -> None:
        self.name = name
        self.options = options
        self.process = process if process is not None and process.alive and not options.live else None
        self.flights: list[RecordedFlight] = []
        self._keys: dict[int, int] = {}
        self._posted: list[Future] = []
        self._id = uuid.uuid4().hex
        self._base = run_properties(name, options)
        self.finished = False

    def add(self, rf: RecordedFlight) -> None:
        """Hand over one recorded flight (again: nothing more)."""
        if id(rf) in self._keys:
            return
        key = self._keys[id(rf)] = len(self.flights)
        self.flights.append(rf)
        if self.process is not None and self.process.alive:
            job = recording_job(rf, self.name, self._base)
            self._posted.append(self.process.post(_child_add, self._id, self.options.rrd, key, job))

    def finish(self, flights: Sequence[RecordedFlight], summary: str,
               properties: Mapping[str, Any]) -> tuple[list[Path], list[str]]:
        """Record ``flights`` (in this order; those not handed over yet are now) with the run's
        summary and final properties; returns (files written, notes)."""
        self.finished = True
        for rf in flights:
            self.add(rf)
        notes = []
        if self.process is not None:
            try:
                for fut in self._posted:
                    fut.result()
                order = [self._keys[id(rf)] for rf in flights]
                files, more = self.process.call(_child_finish, self._id, self.options.rrd, order, summary,
                                                dict(properties))
                return [Path(f) for f in files], more
            except RecordingError as exc:
                if self.process.alive:  # it ran and failed: the same would fail here
                    raise
                notes.append(f"the recording process stopped ({exc}); recorded in this one")
        base = {**self._base, **properties}
        jobs = [recording_job(rf, self.name, base, summary) for rf in flights]
        files, more = write_jobs(jobs, self.options.rrd, self.options.spawn, self.options.connect)
        return [Path(f) for f in files], notes + more


# ----------------------------------------------------------------------- the recording process
#: the runs being recorded in the recording process (run id -> writer)
_WRITERS: dict[str, FlightWriter] = {}


def _child_add(run_id: str, target: Path | None, key: int, job: RecordingJob) -> None:
    w = _WRITERS.get(run_id)
    if w is None:
        w = _WRITERS[run_id] = FlightWriter(target)
    w.add(key, job)


def _child_finish(run_id: str, target: Path | None, order: Sequence[int], summary: str,
                  properties: Mapping[str, Any]) -> tuple[list[str], list[str]]:
    w = _WRITERS.pop(run_id, None)
    if w is None:
        return [], []
    return w.finish(order, summary, properties)


def _child_open(run_id: str) -> list[int]:
    """The flights of a run being written there (a diagnostic: what :meth:`RunRecording.add` began)."""
    w = _WRITERS.get(run_id)
    return [] if w is None else sorted(w._open)


def _finish_all(reason: str) -> None:
    """The parent stopped before finishing its runs: keep what they recorded, marked so."""
    while _WRITERS:
        _, w = _WRITERS.popitem()
        try:
            w.finish(properties={"run": reason})
        except Exception as exc:  # noqa: BLE001 (the parent is gone: stderr is all there is)
            print(f"flightsim: the recording of {w.target} failed: {type(exc).__name__}: {exc}",
                  file=sys.stderr)


def _waiting(inp) -> bool:
    """Whether something has been sent to this process already."""
    try:
        return bool(select.select([inp], [], [], 0)[0])
    except (OSError, ValueError):
        return False


_WARMED: list[bool] = []  # whether the warm-up ran (a diagnostic)


def _warm_up() -> None:
    """Write a throw-away three-row recording, so that the first flight's is not the one that
    pays Rerun's first-use costs (its lazy imports, the first blueprint, sink and chunk, most of
    a short flight's recording); done while the parent still designs."""
    outputs = tuple(dict.fromkeys([n for _, names, *_ in STATE_GROUPS for n in names] + ["elevator"]))
    lay = FlightLayout(aircraft="warm-up", aircraft_file="", aircraft_sha256="", span_ft=30.0, cbar_ft=7.0,
                       speed_fps=300.0, state_names=("north", "east", "down", "q0", "q1", "q2", "q3"),
                       output_names=outputs, input_names=("elevator",),
                       controls={"elevator": ControlLayout("surface", -0.3, 0.3)})
    X = np.zeros((3, lay.nx))
    X[:, 3] = 1.0
    t = np.array([0.0, 0.02, 0.04])
    rows = FlightRows(t=t, X=X, Y=np.zeros((3, lay.ny)), U=np.zeros((3, 1)), layout=lay)
    job = RecordingJob(rows, {"phi": "rad"}, {"phi": (t, t, t)}, {}, "warm-up", "warm-up")
    tmp = None
    try:
        tmp = Path(temp_folder("warm"))
        _write(job, tmp / "warm.rrd")  # the very path a flight takes
        _WARMED.append(True)
    except Exception:  # noqa: BLE001 (only a head start: the real flights report their own errors)
        pass
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


def _serve(inp, out) -> None:
    """The recording process: import Rerun at once, then run what is sent until told to stop.

    Ctrl-C is the parent's to handle (it finishes its run's recording, then stops this one).
    If the parent goes away mid-run, the runs it left are closed and placed all the same.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    import rerun  # noqa: F401  (the point of the process: imported while the parent flies)
    import rerun.blueprint  # noqa: F401
    from flightsim.recording import recorder, streaming  # noqa: F401  # lazy: the process's warm-up

    if not _waiting(inp):  # a flight already sent (a short command) goes first
        _warm_up()
    while True:
        try:
            msg = _receive(inp)
        except (EOFError, OSError):
            _finish_all("the run stopped before it ended")
            return
        if not msg:
            _finish_all("the run stopped before it ended")
            out.flush()
            os._exit(0)  # every file is closed: skip the slow teardown
        try:
            fn, args, kwargs = pickle.loads(msg)
            res = (True, fn(*args, **kwargs))
        except BaseException as exc:  # sent back to the parent, which raises it
            res = (False, f"{type(exc).__name__}: {exc}")
        try:
            reply = pickle.dumps(res, protocol=pickle.HIGHEST_PROTOCOL)
        except Exception as exc:  # a result that does not pickle
            reply = pickle.dumps((False, f"{type(exc).__name__}: {exc}"))
        try:
            _send(out, reply)
        except OSError:
            _finish_all("the run stopped before it ended")
            return


def _viewer_up() -> bool:
    return viewer_listening(DEFAULT_GRPC_URL, 0.2)


def rerun_command() -> list[str] | None:
    """How to run the Rerun command-line tool: its binary in the ``rerun_cli`` package when there
    is one (it starts fastest), else ``python -m rerun`` (Python and the SDK's import first),
    else a ``rerun`` on the PATH; None when there is none."""
    spec = importlib.util.find_spec("rerun_cli")
    if spec is not None and spec.origin:
        exe = Path(spec.origin).parent / ("rerun.exe" if sys.platform == "win32" else "rerun")
        if exe.is_file() and os.access(exe, os.X_OK):
            return [str(exe)]
    if importlib.util.find_spec("rerun") is not None:
        return [sys.executable, "-m", "rerun"]
    found = shutil.which("rerun")
    return [found] if found else None


def merge_recordings(files: Sequence[Path], target: Path) -> bool:
    """Write ``.rrd`` files (one recording each) into one file, with the Rerun tool.

    Rerun files cannot simply be concatenated (each ends with a footer that indexes it).
    ``rerun rrd filter`` with nothing to filter out reads them all and writes every message
    to one file as it is, without re-chunking: about 30 % quicker than ``rerun rrd merge``
    (which compacts the chunks as well), the one used when it fails. Returns False when the
    ``rerun`` tool is not available or both fail (the files are then left as they are).
    """
    cmd = rerun_command()
    if cmd is None:
        return False
    for verb in ("filter", "merge"):
        try:
            proc = subprocess.run([*cmd, "rrd", verb, *map(str, files), "-o", str(target)],
                                  capture_output=True, text=True, timeout=300, start_new_session=True)
        except (OSError, subprocess.SubprocessError):
            return False
        if proc.returncode == 0 and target.is_file():
            return True
    return False


if __name__ == "__main__":  # the RecordingProcess: stdout carries the replies, prints go to stderr
    # served by the module under its own name, where the functions sent (pickled by name) keep their state
    from flightsim.scenario.recording import _serve as _serve_here

    _reply = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)
    _serve_here(sys.stdin.buffer, _reply)
