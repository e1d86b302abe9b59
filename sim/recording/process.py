"""The recording process: a second Python process that imports Rerun and writes recordings
while this one flies (:mod:`flightsim.scenario.recording` is what it runs and what it is sent).

This module imports nothing but the standard library, so that the command line can start the
process first thing (:func:`prestart`), before NumPy and the rest of flightsim: the sooner
Rerun's half-second import starts over there, the less a short command waits for it.
"""

from __future__ import annotations

import atexit
import os
import pickle
import queue
import subprocess
import sys
import threading
from concurrent.futures import Future

from flightsim.recording import RecordingError

__all__ = ["RecordingError", "RecordingProcess", "prestart", "start_process", "take_prestarted"]


class RecordingProcess:
    """A second Python process that imports Rerun now and writes recordings when asked.

    Rerun's import then happens on the other core while this process
    flies. :meth:`post` sends a module-level function and its (picklable) arguments and returns
    a :class:`~concurrent.futures.Future` of its result at once (the pickling and the pipe are a
    thread's work, in call order); :meth:`call` waits for it. A failure there is a
    :class:`RecordingError` with the error it raised.
    The process is ``python -m flightsim.scenario.recording`` (pickles over its stdin and
    stdout), not a multiprocessing child: that would import the caller's ``__main__`` again,
    which a user's script without a main guard does not survive.
    """

    def __init__(self) -> None:
        self._proc = subprocess.Popen([sys.executable, "-m", "flightsim.scenario.recording"],
                                      stdin=subprocess.PIPE, stdout=subprocess.PIPE)
        self._gone: str | None = None
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._thread = threading.Thread(target=self._pipe, name="flightsim-recording-pipe", daemon=True)
        self._thread.start()

    @property
    def alive(self) -> bool:
        return self._gone is None and self._proc.poll() is None

    def _pipe(self) -> None:
        while True:
            item = self._queue.get()
            if item is None:
                return
            fn, args, kwargs, fut = item
            if self._gone is not None:
                fut.set_exception(RecordingError(self._gone))
                continue
            try:
                msg = pickle.dumps((fn, args, kwargs), protocol=pickle.HIGHEST_PROTOCOL)
            except Exception as exc:
                fut.set_exception(RecordingError(f"cannot be sent: {type(exc).__name__}: {exc}"))
                continue
            try:
                _send(self._proc.stdin, msg)
                ok, value = pickle.loads(_receive(self._proc.stdout))
            except (OSError, EOFError, ValueError) as exc:
                self._gone = f"the recording process went away ({type(exc).__name__}: {exc})"
                fut.set_exception(RecordingError(self._gone))
                continue
            if ok:
                fut.set_result(value)
            else:
                fut.set_exception(RecordingError(value))

    def post(self, fn, *args, **kwargs) -> Future:
        """Run ``fn(*args, **kwargs)`` there, after what was posted before; returns its future."""
        fut: Future = Future()
        if self._thread.is_alive():
            self._queue.put((fn, args, kwargs, fut))
        else:
            fut.set_exception(RecordingError("the recording process was closed"))
        return fut

    def call(self, fn, *args, **kwargs):
        """Run ``fn(*args, **kwargs)`` there and return its result."""
        return self.post(fn, *args, **kwargs).result()

    def close(self) -> None:
        """Wait for what was posted, then stop the process (it keeps what a run left unfinished)."""
        if self._thread.is_alive():
            self._queue.put(None)
            self._thread.join()
        try:
            _send(self._proc.stdin, b"")
            self._proc.stdin.close()
        except (OSError, ValueError):
            pass
        try:
            self._proc.wait(timeout=60.0)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait()
        self._proc.stdout.close()

    def kill(self) -> None:
        """Stop the process at once (for one that was never sent a run)."""
        self._queue.put(None)
        self._proc.kill()
        self._proc.wait()
        for stream in (self._proc.stdin, self._proc.stdout):
            try:
                stream.close()
            except OSError:
                pass

    def __enter__(self) -> RecordingProcess:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


_prestarted: list[RecordingProcess] = []


def prestart() -> None:
    """Start a recording process now, for the next run that records to a file to take
    (:func:`take_prestarted`): the command line does this before it imports the scenario, so
    Rerun is imported by the time the first flight lands. Unused, it is closed at exit."""
    if _prestarted:
        return
    p = start_process()
    if p is not None:
        _prestarted.append(p)
        atexit.register(_close_prestarted)


def start_process() -> RecordingProcess | None:
    """A new recording process; None when ``FLIGHTSIM_RECORD_IN_PROCESS=1`` asks for none or
    it cannot start (the recording is then written in this process)."""
    if os.environ.get("FLIGHTSIM_RECORD_IN_PROCESS") == "1":
        return None
    try:
        return RecordingProcess()
    except (OSError, RuntimeError):
        return None


def take_prestarted() -> RecordingProcess | None:
    """The process :func:`prestart` started (once; None when there is none or it died)."""
    while _prestarted:
        p = _prestarted.pop()
        if p.alive:
            return p
        p.close()
    return None


def _close_prestarted() -> None:
    while _prestarted:  # never used: it holds nothing, and may still be importing Rerun
        _prestarted.pop().kill()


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


# ----------------------------------------------------------------------- temporary folders
#: how old a temporary folder left behind (its process gone) must be before a later start
#: removes it, s (its process id is checked too: this only guards a process just started)
STALE_AFTER_S = 60.0


def temp_folder(kind: str, beside: str | os.PathLike | None = None) -> str:
    """A new folder for a run's files while it runs: ``flightsim-<kind>-<pid>-XXXX`` in the
    temporary folder (the pid says whose it is, so that :func:`clean_stale_temp_folders` can tell
    one left by a killed process from one in use), or, ``beside`` a recording's target,
    ``<target>.partial-<pid>-XXXX`` next to it: a run killed outright (SIGKILL, the one way out
    that cannot clean up) leaves what it recorded there, where its user looks for it."""
    import tempfile

    if beside is not None:
        target = os.fspath(beside)
        folder = os.path.dirname(target) or "."
        os.makedirs(folder, exist_ok=True)
        return tempfile.mkdtemp(prefix=f"{os.path.basename(target)}.partial-{os.getpid()}-", dir=folder)
    return tempfile.mkdtemp(prefix=f"flightsim-{kind}-{os.getpid()}-")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True  # someone else's: leave it
    return True


def clean_stale_temp_folders(now: float | None = None, root: str | None = None) -> list[str]:
    """Remove the ``flightsim-<kind>-<pid>-*`` temporary folders older than :data:`STALE_AFTER_S`
    whose process is gone (left by a SIGKILL, the one way out that cannot clean up); returns
    what was removed. Cheap: one listing of the temporary folder."""
    import re
    import shutil
    import tempfile
    import time

    root = root or tempfile.gettempdir()
    now = time.time() if now is None else now
    removed = []
    try:
        names = os.listdir(root)
    except OSError:
        return removed
    pattern = re.compile(r"flightsim-[a-z-]+?-(\d+)-[^/]+")
    for name in names:
        m = pattern.fullmatch(name)
        if m is None:
            continue
        path = os.path.join(root, name)
        try:
            st = os.lstat(path)
        except OSError:
            continue
        if (not os.path.isdir(path) or os.path.islink(path) or now - st.st_mtime < STALE_AFTER_S
                or st.st_uid != os.getuid() or _alive(int(m.group(1)))):
            continue
        shutil.rmtree(path, ignore_errors=True)
        removed.append(path)
    return removed
