"""Record flights while they fly: a recorder on its own thread, fed chunk by chunk.

:func:`flightsim.closedloop.flight.fly` calls an ``on_chunk(flight, k0, k1)`` hook every
``chunk_s`` of simulated time. :class:`FlightStream` is such a hook: it sends
the new rows (the flight log, and per commanded channel the command, the
nonlinear response and the linear prediction) to a recorder. With
:class:`BackgroundRecorder` the sending happens on a thread of its own, in call
order, while the compiled loop flies the next segment without holding the GIL,
so recording a flight costs little more wall time than flying it; a viewer
(``--connect`` / ``--spawn``) sees the plots grow while the aircraft flies.

The rows a stream records are those :meth:`flightsim.recording.recorder.Recorder.log_closed_loop`
records for the finished flight, at the same times (the plot decimation and the
path strips are functions of time, not of how the flight was cut), so a
streamed recording and a re-flight to a file compare equal.

>>> rec = BackgroundRecorder("runs/x.rrd")                        # doctest: +SKIP
>>> rec.begin(params, channels={"phi": "rad"}, properties=props)  # doctest: +SKIP
>>> with rec:                                                     # doctest: +SKIP
...     flight = fly(params, tp, ap, cmds, 30.0, on_chunk=FlightStream(rec))

:func:`live_runner` wraps a flight runner so that every flight it flies streams
to a viewer as its own recording (what ``flightsim fly NAME --connect`` does).
"""

from __future__ import annotations

import itertools
import queue
import sys
import threading
import time
from collections.abc import Callable, Mapping
from typing import Any

from flightsim.recording import RecordingError
from flightsim.recording.recorder import Recorder, exit_status
from flightsim.recording.targets import DEFAULT_GRPC_URL, viewer_listening

__all__ = ["FILE_CHUNK_S", "LIVE_CHUNK_S", "PACED_CHUNK_S", "BackgroundRecorder", "FlightStream", "Pacer",
           "channels_of", "live_runner"]

#: simulated time between the chunks a flight streams to a file (fewer, larger chunks cost less
#: Python per row; a viewer gets LIVE_CHUNK_S, see :func:`live_runner`), s
FILE_CHUNK_S = 10.0
LIVE_CHUNK_S = 1.0
#: with pacing (``--realtime``): chunks this short, so the plots grow smoothly, s
PACED_CHUNK_S = 0.25

#: Recorder methods a BackgroundRecorder runs on its thread
_QUEUED = ("begin", "append", "flush_buffer", "log_flight_log", "log_channel", "log_series",
           "log_closed_loop", "log_summary_markdown", "set_properties", "style_series")


#: the interpreter's thread switch interval while a recorder thread runs, s. The flight's
#: compiled segments run without the GIL; when one returns, the flight thread waits for the
#: recorder thread to hand the GIL back, up to the switch interval (5 ms by default), at every
#: segment: a short interval makes that wait short.
SWITCH_INTERVAL_S = 0.0005
_switch_lock = threading.Lock()
_switch_state = {"active": 0, "saved": None}


def _switch_interval(delta: int) -> None:
    with _switch_lock:
        st = _switch_state
        if delta > 0 and st["active"] == 0:
            st["saved"] = sys.getswitchinterval()
            sys.setswitchinterval(min(SWITCH_INTERVAL_S, st["saved"]))
        st["active"] += delta
        if st["active"] == 0 and st["saved"] is not None:
            sys.setswitchinterval(st["saved"])
            st["saved"] = None


class BackgroundRecorder:
    """A :class:`~flightsim.recording.recorder.Recorder` whose calls run in order on a thread of its own.

    Takes the Recorder's arguments (checked at once, in the caller's thread).
    Every recording call returns at once; the arrays passed must not change
    afterwards (a flight's finished rows do not). An error on the thread is
    raised by the next call, or by :meth:`close`, which always runs: it sends
    what is buffered, the status and the row count and closes the sinks, so a
    flight that breaks off still leaves a readable recording.
    """

    def __init__(self, *args, **kwargs) -> None:
        self.recorder = Recorder(*args, **kwargs)
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._error: BaseException | None = None
        self._closed = False
        _switch_interval(+1)
        self._thread = threading.Thread(target=self._work, name="flightsim-recorder", daemon=True)
        self._thread.start()

    def _work(self) -> None:
        while True:
            item = self._queue.get()
            if item is None:
                return
            fn, args, kwargs, always = item
            if self._error is not None and not always:
                continue
            try:
                fn(*args, **kwargs)
            except BaseException as exc:  # kept for the caller's thread (raised there)
                if self._error is None:
                    self._error = exc

    def _submit(self, fn: Callable, args, kwargs, always: bool = False) -> None:
        if self._closed:
            raise RecordingError("recorder: already closed")
        self._raise()
        self._queue.put((fn, args, kwargs, always))

    def _raise(self) -> None:
        """Raise the thread's error (it stays: later calls are skipped, close() still runs)."""
        if self._error is not None:
            err = self._error
            raise RecordingError(f"recording failed on its thread: {type(err).__name__}: {err}") from err

    def __getattr__(self, name: str):
        if name in _QUEUED:
            fn = getattr(self.recorder, name)
            return lambda *args, **kwargs: self._submit(fn, args, kwargs)
        return getattr(self.recorder, name)

    @property
    def status(self) -> str | None:
        return self.recorder.status

    @status.setter
    def status(self, value: str | None) -> None:
        def set_status(v=value):
            self.recorder.status = v

        if not self._closed:  # the status is what close() records: it is set even after an error
            self._queue.put((set_status, (), {}, True))

    def wait(self) -> None:
        """Block until every call so far has run (and raise its error, if any)."""
        done = threading.Event()
        self._queue.put((done.set, (), {}, True))
        done.wait()
        self._raise()

    def close(self, status: str | None = None) -> None:
        """Run what is queued, then close the recording (always); raise a queued call's error."""
        if self._closed:
            return
        self._queue.put((self.recorder.close, (status,), {}, True))
        self._queue.put(None)
        self._closed = True
        try:
            self._thread.join()
        finally:
            _switch_interval(-1)
        self._raise()

    def __enter__(self) -> BackgroundRecorder:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(exit_status(exc_type, exc))


class Pacer:
    """Hold a flight to a multiple of real time: ``pace(t_sim)`` sleeps until ``t_sim / speed`` has passed."""

    def __init__(self, speed: float = 1.0) -> None:
        if not speed > 0:
            raise ValueError(f"speed: expected a positive multiple of real time, got {speed}")
        self.speed = float(speed)
        self._start: float | None = None
        self._t0 = 0.0

    def __call__(self, t_sim: float) -> None:
        now = time.monotonic()
        if self._start is None:
            self._start, self._t0 = now, t_sim
            return
        wait = (t_sim - self._t0) / self.speed - (now - self._start)
        if wait > 0:
            time.sleep(wait)


class FlightStream:
    """An ``on_chunk`` hook for :func:`flightsim.closedloop.flight.fly` that records each new chunk of rows.

    Parameters
    ----------
    recorder : Recorder or BackgroundRecorder
        Already begun, with the flight's channels (:func:`channels_of`).
    baseline : Flight, optional
        Channels are recorded relative to this flight's response (a scenario's
        unperturbed flight), as :func:`flightsim.scenario.jobs.recording_job` does.
    pace : callable, optional
        Called with the chunk's last time (a :class:`Pacer`, to watch in real time).
    """

    def __init__(self, recorder, baseline=None, pace: Callable[[float], None] | None = None,
                 strict: bool = True) -> None:
        self.recorder = recorder
        self.baseline = baseline
        self.pace = pace
        self.strict = strict
        self.rows = 0
        self.failed: str | None = None

    def __call__(self, flight, k0: int, k1: int) -> None:
        if self.failed is None:
            try:
                self._send(flight, k0, k1)
            except RecordingError as exc:
                if self.strict:
                    raise
                self.failed = str(exc)
                print(f"flightsim: warning: live recording stopped, the flight goes on ({exc})",
                      file=sys.stderr)
        self.rows = k1
        if self.pace is not None and k1 > k0:
            self.pace(float(flight.log.t[k1 - 1]))

    def _send(self, flight, k0: int, k1: int) -> None:
        rec, log = self.recorder, flight.log
        sl = slice(k0, k1)
        # the last call: the flight stopped, or reached its duration (rows n + 1)
        n = int(round(float(flight.meta["duration"]) / float(flight.meta["dt"])))
        final = log.status != "completed" or len(log.t) >= n + 1
        t = log.t[sl]
        rec.append(t, log.X[sl], log.Y[sl], log.U[sl])
        rec.flush_buffer()  # so that the channels below are decimated with the rows they belong to
        for j, name in enumerate(flight.commands):
            trim = flight.trim[name]
            y = flight.response(name)[sl]
            if self.baseline is not None:
                y = y - self.baseline.response(name)[sl]
            lin = None
            if flight.linear is not None:
                try:
                    lin = trim + flight.linear_response(name)[sl]
                except KeyError:
                    lin = None
            rec.log_channel(name, t, command=trim + flight.command_values[sl, j], nonlinear=trim + y,
                            linear=lin, final=final)


def channels_of(autopilot, params) -> dict[str, str]:
    """``{command: unit}`` of a flight an autopilot is about to fly (for :meth:`Recorder.begin`)."""
    units = {s.name: s.unit for s in params.outputs}
    units.update({s.name: s.unit for s in params.states})
    out = {}
    for name in autopilot.commands:
        out[name] = units.get(name, "rad/s" if name in ("p_s", "r_s") else "1")
    return out


def live_runner(runner: Callable, *, connect: str | None, spawn: bool, scenario: str,
                properties: Mapping[str, Any] | None = None, speed: float | None = None) -> Callable:
    """Wrap a flight runner so that each flight streams live, as its own recording, while it flies.

    Parameters
    ----------
    runner : callable
        :func:`flightsim.closedloop.flight.fly` (only runners with its ``on_chunk`` hook stream;
        others fly as they are).
    connect, spawn :
        Where the viewer is (``spawn`` starts one for the first flight).
    scenario : str
        Names the recordings ``"<scenario> live <n>: <commands>"``.
    speed : float, optional
        Fly at this multiple of real time (None: as fast as it computes).
    """
    counter = itertools.count(1)
    state = {"spawned": False, "off": None}

    def fly_live(params, trim_point, autopilot, commands=None, duration=10.0, dt=None, **kwargs):
        # lazy: numba and python-control; the recorder thread imports neither
        from flightsim.closedloop.flight import fly

        if runner is not fly or "on_chunk" in kwargs or state["off"]:
            return runner(params, trim_point, autopilot, commands, duration, dt, **kwargs)
        k = next(counter)
        what = ", ".join(commands or {}) or "no command"
        do_spawn = spawn and not state["spawned"]
        state["spawned"] = state["spawned"] or do_spawn
        # a spawned viewer is started by the first flight; the later ones connect to it
        target = connect if connect is not None else (None if do_spawn else "default")
        url = None if target is None else (DEFAULT_GRPC_URL if target in ("", "default") else target)
        if url is not None and not viewer_listening(url):
            state["off"] = f"no Rerun viewer listening at {url}"
            print(f"flightsim: warning: {state['off']}; the flights are not streamed live", file=sys.stderr)
            return runner(params, trim_point, autopilot, commands, duration, dt, **kwargs)
        # lazy: numba; the recorder thread does not need it
        from flightsim.core.params import Params, build  # here: the recording process never flies

        p = params if isinstance(params, Params) else build(params)
        rec = BackgroundRecorder(connect=target, spawn=do_spawn, name=f"{scenario} live {k}: {what}")
        rec.begin(p, channels=channels_of(autopilot, p),
                  properties={"kind": "live", "scenario": scenario, "flight": f"live {k}: {what}",
                              **(properties or {})},
                  summary=f"# {scenario}: live flight {k}\n\ncommands: {what}\n")
        stream = FlightStream(rec, pace=Pacer(speed) if speed else None, strict=False)
        try:
            flight = fly(p, trim_point, autopilot, commands, duration, dt, on_chunk=stream,
                         chunk_s=PACED_CHUNK_S if speed else LIVE_CHUNK_S, **kwargs)
        except BaseException as exc:
            _close_quietly(rec, f"stopped by {type(exc).__name__}: {exc}")
            raise
        rec.status = flight.reason
        _close_quietly(rec)
        return flight

    return fly_live


def _close_quietly(rec: BackgroundRecorder, status: str | None = None) -> None:
    """Close a live recording; a viewer that went away is a warning, not the flight's failure."""
    try:
        rec.close(status)
    except RecordingError as exc:
        print(f"flightsim: warning: {exc}", file=sys.stderr)
