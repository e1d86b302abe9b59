"""The recordings of one run's flights, written where Rerun is and joined into one file at its
target (:class:`FlightWriter`): each flight closed as soon as it is written, the run's summary
and verdict added as a continuation when the run ends.
"""

from __future__ import annotations

import dataclasses
import queue
import shutil
import threading
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from flightsim.recording.process import temp_folder
from flightsim.recording.properties import append_to_recording
from flightsim.recording.targets import DEFAULT_GRPC_URL, viewer_listening
from flightsim.scenario.jobs import RecordingJob, start_job, write_job
from flightsim.scenario.join import Joiner, place_files


class FlightWriter:
    """The recordings of one run's flights, where Rerun is, joined into one file at ``target``.

    A flight that goes to a file only is written whole when its job arrives, one after another
    on the writer's thread (side by side they only took turns at the interpreter, slower), then
    handed to a :class:`Joiner` that writes the run's file as the flights come. One that feeds a
    viewer too is written on a recorder thread of its own, and joined once it is closed.
    What the run knows only at its end (the summary, the verdict) :meth:`finish` writes as a
    short continuation of each flight's recording
    (:func:`flightsim.recording.properties.append_to_recording`), the first flight's last: the
    Rerun viewer makes each recording active as the file announces it, so it opens on the run's
    first flight (in a file joined as the flights come; the tool that merges files at the end
    may interleave them). Then the joined file is placed at ``target``. Without the ``rerun``
    tool, or when it fails, the files are merged at the end instead (:func:`place_files`).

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
        self._joiner: Joiner | None = None
        if self._tmpdir is not None:
            try:
                self._joiner = Joiner(self._tmpdir / "joined.rrd")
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
        self._open[key] = (start_job(job, path, sp, con), path)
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
                self._ids[key] = write_job(job, path)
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
            # the ends go in the other order: the viewer opens on the last recording a file
            # announces, and that should be the run's first flight (its headline)
            for k in reversed(keys):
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


def _viewer_up() -> bool:
    return viewer_listening(DEFAULT_GRPC_URL, 0.2)
