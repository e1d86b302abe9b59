"""One flight of a scenario's recording as plain data (a :class:`RecordingJob`: decimated rows with
their layout, channel series, properties), and the writing of one job to a recorder.

Plain data so that the recording process, which writes most of them, never imports the dynamics.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from flightsim.recording.layout import FlightRows, rows_of
from flightsim.recording.recorder import Recorder
from flightsim.recording.streaming import BackgroundRecorder
from flightsim.scenario.base import RECORDING_MAX_HZ
from flightsim.scenario.results import RecordedFlight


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


def log_job(rec, job: RecordingJob) -> None:
    """Everything of one job, into a begun-to-be recorder (a Recorder or a BackgroundRecorder)."""
    log = job.log
    ned = log.layout.ned(log.X)
    rec.begin(log.layout, channels=job.channels, properties=job.properties, summary=job.summary,
              path_ned=ned - ned[0])
    rec.log_flight_log(log)
    for ch, (cmd, y, lin) in job.series.items():
        rec.log_channel(ch, log.t, command=cmd, nonlinear=y, linear=lin)
    rec.status = log.status


def start_job(job: RecordingJob, path: Path | None, spawn: bool, connect: str | None):
    """Start writing one job on a recorder thread of its own; returns the recorder (to close)."""
    rec = BackgroundRecorder(path, spawn=spawn, connect=connect, name=job.name)
    try:
        log_job(rec, job)
    except BaseException as exc:
        rec.close(f"stopped by {type(exc).__name__}: {exc}")
        raise
    return rec


def write_job(job: RecordingJob, path: Path) -> str:
    """Write one job to a file, whole, on this thread; returns its recording id."""
    rec = Recorder(path, name=job.name)
    with rec:  # closed, and so readable, whatever happens
        log_job(rec, job)
    return rec.recording_id
