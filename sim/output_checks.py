"""Output checks, done before anything runs: a path the run will write, and a log's size.

:func:`output_file` / :func:`output_folder` mark argparse values; :func:`check_outputs` checks
them all; :func:`check_log_size` refuses a log larger than half the memory available.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from flightsim.validation import Error, one_line


class OutputPathError(ValueError):
    """An output path that cannot be written (its folder missing, ``/proc``, ``/dev/full``)."""


class OutputFile(str):
    """A command-line value that names a file to write (``type=output_file``)."""


class OutputFolder(str):
    """A command-line value that names a folder to write files in (``type=output_folder``)."""


def output_file(text: str) -> OutputFile:
    """argparse ``type`` of an option naming a file to write; checked by :func:`check_outputs`."""
    return OutputFile(text)


def output_folder(text: str) -> OutputFolder:
    """argparse ``type`` of an option naming a folder to write in; checked by :func:`check_outputs`."""
    return OutputFolder(text)


def check_output(path: str | Path, option: str, folder: bool = False,
                 error: Error = OutputPathError) -> Path:
    """The shared check that an output can be written, done before anything runs.

    A file: its folder must exist (a missing folder is an error, not made on the way); the file
    is opened for writing without being changed (created and removed again when new; a device
    gets one byte, so ``/dev/full`` fails here and ``/dev/null`` passes). A folder: made when
    its parent exists, then a scratch file is created and removed in it. ``option`` names the
    option in the one-line message (``--csv /proc/x.csv: cannot write there (...)``).
    """
    import os
    import stat
    import tempfile

    p = Path(path)
    where = f"{option} {path}" if option else str(path)

    def bad(expected: str, exc: OSError | None = None) -> Exception:
        why = "" if exc is None else f" ({exc.strerror or exc})"
        return error(one_line(f"{where}: expected {expected}{why}"))

    if str(path) == "":
        raise bad("a path, found an empty one")
    if folder:
        if p.exists() and not p.is_dir():
            raise bad("a folder to write in, found a file there")
        if not p.exists():
            parent = p.parent
            if not parent.is_dir():
                raise bad(f"a folder whose parent exists, found no folder {str(parent)!r}")
            try:
                p.mkdir()
            except FileExistsError:
                pass
            except OSError as exc:
                raise bad("a folder that can be made", exc) from None
        try:
            with tempfile.TemporaryFile(dir=p):
                pass
        except OSError as exc:
            raise bad("a folder that can be written", exc) from None
        return p
    if p.is_dir():
        raise bad("a file to write, found a folder")
    parent = p.parent
    if not parent.is_dir():
        raise bad(f"a file in an existing folder, found no folder {str(parent)!r}")
    try:
        st = p.stat() if p.exists() else None
        if st is None:
            fd = os.open(p, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
            os.close(fd)
            os.unlink(p)
        elif stat.S_ISREG(st.st_mode):
            fd = os.open(p, os.O_WRONLY | os.O_APPEND)
            os.close(fd)
        elif stat.S_ISCHR(st.st_mode):
            fd = os.open(p, os.O_WRONLY | os.O_NONBLOCK)
            try:
                if not os.isatty(fd):
                    os.write(fd, b"\n")
            finally:
                os.close(fd)
        else:
            raise bad("a regular file or a device, found a pipe or socket")
    except OSError as exc:
        raise bad("a file that can be written", exc) from None
    return p


def check_outputs(namespace: Any, error: Error = OutputPathError) -> None:
    """:func:`check_output` every :class:`OutputFile` / :class:`OutputFolder` value of parsed
    arguments (an ``argparse.Namespace``), in option order; ``-`` (stdout) and ``none`` pass."""
    for key, value in vars(namespace).items():
        for v in value if isinstance(value, list) else [value]:
            if isinstance(v, OutputFile | OutputFolder) and str(v) not in ("-", "none"):
                check_output(v, "--" + key.replace("_", "-"), folder=isinstance(v, OutputFolder),
                             error=error)


def available_memory_bytes() -> int | None:
    """Physical memory available now (``os.sysconf``), bytes; None where it cannot be asked."""
    import os

    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def _size(n: float) -> str:
    for unit in ("bytes", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"):
        if n < 1024 or unit == "EiB":
            return f"{n:.3g} {unit}" if unit != "bytes" else f"{int(n)} bytes"
        n /= 1024
    return f"{n:.3g} EiB"


def check_log_size(rows: float, columns: int, what: str, error: Error = ValueError,
                   fraction: float = 0.5) -> None:
    """``error`` before allocating a log of ``rows`` x ``columns`` float64 values that would need
    more than ``fraction`` of the memory available now (the message says how much)."""
    need = float(rows) * float(columns) * 8.0
    avail = available_memory_bytes()
    if not math.isfinite(need) or (avail is not None and need > fraction * avail):
        have = "" if avail is None else f" of the {_size(avail)} available"
        raise error(one_line(f"{what}: the flight log would need {_size(need)} ({rows:.4g} rows x "
                             f"{columns} columns x 8 bytes); expected at most half{have}: shorten "
                             "the duration or lengthen dt"))
