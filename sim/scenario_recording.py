"""Writing a scenario's recording: one Rerun recording per flight, merged into one file.

:func:`write_recording` is what :meth:`flightsim.scenario.Scenario.execute` calls once a run
is over. Each flight worth watching (``result.record``) becomes its own recording (its
blueprint, its timeline from 0) named ``"<scenario>: <label>"``, kept at most
:data:`flightsim.scenario.RECORDING_MAX_HZ` rows per second of flight, written side by side on
recorder threads and merged into ``options.rrd`` with ``rerun rrd merge`` (Rerun files cannot
be concatenated: each ends with a footer that indexes it).

When the recording only goes to a file, it is written by a :class:`RecordingProcess` started
with the run: a second Python process that imports Rerun (half a second) on the other core
while the scenario designs and flies, and then writes the files from the flights it is sent.
The flights' data (decimated logs, channel series, properties) cross as pickles; nothing of
the run waits for Rerun but the writing itself. A viewer (``--spawn``/``--connect``) is fed
from this process, as the live flights are.
"""

from __future__ import annotations

import importlib
import importlib.util
import math
import os
import pickle
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .scenario import RECORDING_MAX_HZ, RecordedFlight, RunOptions, ScenarioResult

__all__ = ["RecordingJob", "RecordingProcess", "merge_recordings", "place_files", "recording_jobs",
           "rerun_command", "write_jobs", "write_recording"]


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

    log: Any                      # FlightLog, decimated
    channels: dict[str, str]
    series: dict[str, tuple[np.ndarray | None, np.ndarray, np.ndarray | None]]  # command, nonlinear, linear
    properties: dict[str, Any]
    summary: str
    name: str


def recording_job(rf: RecordedFlight, name: str, properties: Mapping[str, Any], summary: str,
                  max_hz: float = RECORDING_MAX_HZ) -> RecordingJob:
    """One flight's recording as data: the log kept at ``max_hz``, the channels, the properties."""
    from .simulate import FlightLog

    log = rf.flight.log
    k = _decimation(log.t, max_hz)
    rows = np.unique(np.r_[np.arange(0, len(log.t), k), len(log.t) - 1])
    rlog = FlightLog(t=log.t[rows], X=log.X[rows], Y=log.Y[rows], U=log.U[rows], params=log.params,
                     status=log.status, meta=dict(log.meta))
    series = {}
    for ch in rf.channels:
        cmd, y, lin = _channel_series(rf, ch)
        series[ch] = (None if cmd is None else cmd[rows], y[rows], None if lin is None else lin[rows])
    props = {"kind": "scenario", "dt": float(log.meta.get("dt", 0.0)),
             "recorded_every_n_steps": k, "x0": log.X[0], "u0": log.U[0], "flight": rf.label}
    props.update(properties)
    return RecordingJob(rlog, dict(rf.channels), series, props, summary, name)


def recording_jobs(result: ScenarioResult, options: RunOptions) -> list[RecordingJob]:
    """The jobs of a run's recorded flights (``result.record``)."""
    from .replay import scenario_replay_properties

    summary = result.markdown()
    extra = {**options.extra, "plant": options.plant}
    base = {"scenario": result.name, "command": f"flightsim fly {result.name}", "passed": result.passed,
            **scenario_replay_properties(result.name, options.quick, extra)}
    return [recording_job(rf, f"{result.name}: {rf.label}", base, summary) for rf in result.record]


def _start(job: RecordingJob, path: Path | None, spawn: bool, connect: str | None):
    """Start writing one job on a recorder thread of its own; returns the recorder (to close)."""
    from .streaming import BackgroundRecorder

    log = job.log
    si = log.params._sidx
    ned = log.X[:, [si["north"], si["east"], si["down"]]]
    rec = BackgroundRecorder(path, spawn=spawn, connect=connect, name=job.name)
    try:
        rec.begin(log.params, channels=job.channels, properties=job.properties, summary=job.summary,
                  path_ned=ned - ned[0])
        rec.log_flight_log(log)
        for ch, (cmd, y, lin) in job.series.items():
            rec.log_channel(ch, log.t, command=cmd, nonlinear=y, linear=lin)
        rec.status = log.status
    except BaseException as exc:
        rec.close(f"stopped by {type(exc).__name__}: {exc}")
        raise
    return rec


def write_jobs(jobs: Sequence[RecordingJob], target: Path | None, spawn: bool = False,
               connect: str | None = None) -> tuple[list[str], list[str]]:
    """Write the jobs to ``target`` (merged) and/or a viewer; returns (files written, notes)."""
    written: list[str] = []
    notes: list[str] = []
    tmpdir = Path(tempfile.mkdtemp(prefix="flightsim-rrd-")) if target is not None else None
    try:
        files = []
        recorders = []
        # the live flights started the viewer (options.live): these join it, or start it if none did
        spawn_first = spawn and not _viewer_up()
        viewer = spawn and not spawn_first
        try:  # the flights are recorded side by side, each on its own thread (Rerun's waits overlap)
            for k, job in enumerate(jobs):
                path = None if tmpdir is None else tmpdir / f"{k:02d}.rrd"
                sp = spawn_first and k == 0
                con = connect if connect is not None else ("default" if viewer else None)
                if path is None and con is None and not sp:
                    continue
                recorders.append(_start(job, path, sp, con))
                if sp:  # the later ones connect once it listens (if it started: a display is needed)
                    recorders[-1].wait()
                    viewer = _viewer_up()
                    if not viewer:
                        notes.append("the Rerun viewer did not start (no display?): recorded to the file "
                                     "only")
                if path is not None:
                    files.append(path)
        finally:
            errors = []
            for rec in recorders:
                try:
                    rec.close()
                except Exception as exc:  # close them all, then report the first failure
                    errors.append(exc)
            if errors:
                raise errors[0]
        if target is None or not files:
            return written, notes
        placed, merged = place_files(files, target)
        if not merged:
            notes.append("rerun rrd merge unavailable: one recording file per flight")
        return [str(f) for f in placed], notes
    finally:
        if tmpdir is not None:
            shutil.rmtree(tmpdir, ignore_errors=True)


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


def write_recording(result: ScenarioResult, options: RunOptions,
                    process: RecordingProcess | None = None) -> list[Path]:
    """Record ``result.record`` into ``options.rrd`` (merged) and/or the viewer the options name.

    With a live ``process`` (and no viewer) the files are written there; otherwise here.
    When merging is not possible, the flights stay in separate files named ``<stem>-<n>.rrd``
    beside the target. Returns the files written.
    """
    jobs = recording_jobs(result, options)
    target = options.rrd
    files = None
    if process is not None and process.alive and not options.live:
        try:
            files, notes = process.call(write_jobs, jobs, target)
        except RecordingError as exc:
            if process.alive:  # it ran and failed: the same would fail here
                raise
            result.notes.append(f"the recording process stopped ({exc}); recorded in this one")
    if files is None:
        files, notes = write_jobs(jobs, target, options.spawn, options.connect)
    result.notes.extend(notes)
    return [Path(f) for f in files]


class RecordingError(RuntimeError):
    """The recording process failed (its message names the error it raised)."""


class RecordingProcess:
    """A second Python process that imports Rerun now and writes recordings when asked.

    Rerun's import (about half a second) then happens on the other core while this process
    flies. :meth:`call` sends a module-level function and its (picklable) arguments and
    returns its result, or raises :class:`RecordingError` with the error it raised there.
    The process is ``python -m flightsim.scenario_recording`` (pickles over its stdin and
    stdout), not a multiprocessing child: that would import the caller's ``__main__`` again,
    which a user's script without a main guard does not survive.
    """

    def __init__(self) -> None:
        self._proc = subprocess.Popen([sys.executable, "-m", "flightsim.scenario_recording"],
                                      stdin=subprocess.PIPE, stdout=subprocess.PIPE)

    @property
    def alive(self) -> bool:
        return self._proc.poll() is None

    def call(self, fn, *args, **kwargs):
        msg = pickle.dumps((fn, args, kwargs), protocol=pickle.HIGHEST_PROTOCOL)
        try:
            _send(self._proc.stdin, msg)
            ok, value = pickle.loads(_receive(self._proc.stdout))
        except (OSError, EOFError) as exc:
            raise RecordingError(f"the recording process went away ({type(exc).__name__}: {exc})") from None
        if not ok:
            raise RecordingError(value)
        return value

    def close(self) -> None:
        try:
            _send(self._proc.stdin, b"")
            self._proc.stdin.close()
        except OSError:
            pass
        try:
            self._proc.wait(timeout=30.0)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait()
        self._proc.stdout.close()

    def __enter__(self) -> RecordingProcess:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _send(stream, payload: bytes) -> None:
    """One message: its length (8 bytes, little-endian) and its bytes (empty: stop)."""
    stream.write(len(payload).to_bytes(8, "little") + payload)
    stream.flush()


def _receive(stream) -> bytes:
    head = stream.read(8)
    if len(head) < 8:
        raise EOFError("the pipe closed")
    n = int.from_bytes(head, "little")
    body = stream.read(n)
    if len(body) < n:
        raise EOFError("the pipe closed mid-message")
    return body


def _serve(inp, out) -> None:
    """The recording process: import Rerun at once, then run what is sent until told to stop."""
    try:
        import rerun  # noqa: F401  (the point of the process: imported while the parent flies)
        import rerun.blueprint  # noqa: F401

        from . import recording, streaming  # noqa: F401
    except ImportError:
        pass
    while True:
        try:
            msg = _receive(inp)
        except (EOFError, OSError):
            return
        if not msg:  # every file was closed when its call returned: skip the slow teardown
            out.flush()
            os._exit(0)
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
            return


def _viewer_up() -> bool:
    from .recording import DEFAULT_GRPC_URL, viewer_listening

    return viewer_listening(DEFAULT_GRPC_URL, 0.2)


def rerun_command() -> list[str] | None:
    """How to run the Rerun command-line tool: its binary in the ``rerun_cli`` package when there
    is one (0.2 s to start), else ``python -m rerun`` (about 1 s: Python and the SDK's import),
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
    """Merge ``.rrd`` files (one recording each) into one file with ``rerun rrd merge``.

    Rerun files cannot simply be concatenated (each ends with a footer that indexes it).
    Returns False when the ``rerun`` tool is not available or fails (the files are then
    left as they are).
    """
    cmd = rerun_command()
    if cmd is None:
        return False
    try:
        proc = subprocess.run([*cmd, "rrd", "merge", *map(str, files), "-o", str(target)],
                              capture_output=True, text=True, timeout=300)
    except (OSError, subprocess.SubprocessError):
        return False
    return proc.returncode == 0 and target.is_file()




if __name__ == "__main__":  # the RecordingProcess: stdout carries the replies, prints go to stderr
    _reply = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)
    _serve(sys.stdin.buffer, _reply)
