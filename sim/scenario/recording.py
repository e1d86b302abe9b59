"""A scenario run's recording (:class:`RunRecording`), and the recording process that writes it.

A scenario hands each flight worth watching to its :class:`RunRecording` as soon as that flight
is flown (:meth:`flightsim.scenario.results.ScenarioResult.record_flight`); flights it only lists
in ``result.record`` are handed over when the run ends. Each becomes its own Rerun recording,
``"<scenario>: <label>"`` (:class:`~flightsim.scenario.jobs.RecordingJob`), written whole, closed
and joined into the run's file as it comes (:class:`~flightsim.scenario.writer.FlightWriter`);
the run's summary and verdict follow when it ends, and the joined file is placed at
``options.rrd``.

When the recording only goes to a file, the flights are written by a
:class:`~flightsim.recording.process.RecordingProcess`: a second Python process, started before
the scenario is even imported (:func:`~flightsim.recording.process.prestart`), that runs this
module (``python -m flightsim.scenario.recording``), imports Rerun on the other core and writes
each flight while this process designs and flies the next. The jobs (plain data, so that process
never imports the dynamics) cross as pickles on a thread of this process. If the run stops early
(an error, Ctrl-C), what was flown is still closed and placed at ``options.rrd``. A viewer
(``--spawn``/``--connect``) is fed from this process, as the live flights are.
"""

from __future__ import annotations

import os
import pickle
import select
import shutil
import signal
import sys
import uuid
from collections.abc import Mapping, Sequence
from concurrent.futures import Future
from pathlib import Path
from typing import Any

import numpy as np
from flightsim.recording import RecordingError
from flightsim.recording.layout import ControlLayout, FlightLayout, FlightRows
from flightsim.recording.process import RecordingProcess, _receive, _send, temp_folder
from flightsim.recording.view import STATE_GROUPS
from flightsim.scenario.base import RunOptions
from flightsim.scenario.jobs import RecordingJob, recording_job, write_job
from flightsim.scenario.refly import run_properties
from flightsim.scenario.results import RecordedFlight
from flightsim.scenario.writer import FlightWriter, write_jobs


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
        write_job(job, tmp / "warm.rrd")  # the very path a flight takes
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
    from flightsim.recording import finished, streaming  # noqa: F401  # lazy: the process's warm-up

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


if __name__ == "__main__":  # the RecordingProcess: stdout carries the replies, prints go to stderr
    # served by the module under its own name, where the functions sent (pickled by name) keep their state
    from flightsim.scenario.recording import _serve as _serve_here

    _reply = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)
    _serve_here(sys.stdin.buffer, _reply)
