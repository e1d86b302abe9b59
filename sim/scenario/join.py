"""Joining a run's recordings into one file with the Rerun tool: a ``rerun rrd filter`` fed each
recording as it is complete (:class:`Joiner`), or a merge at the end (:func:`merge_recordings`).

Rerun files cannot be concatenated: each ends with a footer that indexes it; that tool reads
several from one stream.
"""

from __future__ import annotations

import importlib.util
import os
import queue
import shutil
import subprocess
import sys
import threading
from collections.abc import Sequence
from pathlib import Path


class Joiner:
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
    to one file as it is, without re-chunking: quicker than ``rerun rrd merge`` (which
    compacts the chunks as well), the one used when it fails. Returns False when the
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
