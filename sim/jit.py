"""The kernel loader: every compiled kernel's module takes numba from here (``from .jit import numba``).

Importing it does what compiled code needs before numba loads, and nothing at ``import flightsim``:

- **One cache for every caller.** numba's on-disk cache goes to
  ``$XDG_CACHE_HOME/flightsim/numba-<key>`` (``~/.cache/...``), where the key hashes numba's
  version and the source of every module of the package that compiles kernels. numba itself
  invalidates a cached function only when its own file changes, and the dynamics kernel inlines
  others; keying on all of them makes any change recompile everything once. The command line,
  scripts and the test suite all land here, so a warm cache is warm for each of them. A user's
  ``NUMBA_CACHE_DIR`` is the base the keyed folder goes in (a stale kernel is never reused).
- **A word while it compiles.** A first run compiles for a minute or more; on a terminal one line
  says what is compiling and for how long (:class:`CompileProgress`). Quiet when stdout or stderr
  is not a terminal, or when ``CI`` is set.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import sys
import threading
import time
from importlib import metadata
from pathlib import Path

#: a module that compiles kernels, or whose numbers or functions kernels compile in (it says so on a
#: line of its own: ``# compiled into the kernels``)
_COMPILES = re.compile(
    rb"^\s*(?:import numba|from numba\b|from \S*jit import numba|# compiled into the kernels$)", re.MULTILINE)
#: the name of a keyed cache folder (:func:`cache_folder`)
_KEYED = re.compile(r"numba-[0-9a-f]{16}")
#: how many caches of earlier sources are kept beside the current one
KEEP_OLD_CACHES = 3


def cache_folder(package: Path | None = None) -> Path | None:
    """The numba cache folder for the current kernel sources of ``package`` (default: flightsim's
    own folder); None when numba is missing."""
    try:
        version = metadata.version("numba")
    except metadata.PackageNotFoundError:  # pragma: no cover - numba is a hard dependency
        return None
    here = Path(__file__).parent if package is None else Path(package)
    h = hashlib.sha256(version.encode())
    for f in sorted(here.rglob("*.py")):  # every subpackage: a moved module changes the key
        src = f.read_bytes()
        if _COMPILES.search(src):
            h.update(f.relative_to(here).as_posix().encode())
            h.update(src)
    return cache_base() / f"numba-{h.hexdigest()[:16]}"


def cache_base() -> Path:
    """Where the keyed cache folders go: the user's ``NUMBA_CACHE_DIR`` when set (a keyed folder
    inside it; one this loader chose already is its own base's child), else
    ``$XDG_CACHE_HOME/flightsim`` (``~/.cache/flightsim``)."""
    user = os.environ.get("NUMBA_CACHE_DIR")
    if user:
        p = Path(user)
        return p.parent if _KEYED.fullmatch(p.name) else p
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "flightsim"


def _use_cache_folder() -> None:
    folder = cache_folder()
    if folder is None:
        return
    try:
        if not folder.is_dir():
            folder.mkdir(parents=True, exist_ok=True)
            old = sorted((p for p in folder.parent.glob("numba-*") if p != folder),
                         key=lambda p: p.stat().st_mtime, reverse=True)
            for p in old[KEEP_OLD_CACHES:]:
                shutil.rmtree(p, ignore_errors=True)
    except OSError:
        return  # unwritable home: numba falls back to __pycache__
    if "numba" in sys.modules:  # imported before us (a user's script): set its configuration
        sys.modules["numba"].config.CACHE_DIR = str(folder)
    else:
        os.environ["NUMBA_CACHE_DIR"] = str(folder)


def progress_wanted() -> bool:
    """A terminal on both streams, and not CI."""
    if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
        return False
    try:
        return sys.stdout.isatty() and sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False


_use_cache_folder()
import numba  # noqa: E402  (after its cache folder is set: numba reads NUMBA_CACHE_DIR on import)
import numpy as np  # noqa: E402  (numba has imported it)
from numba.core import event as _event  # noqa: E402


class CompileProgress(_event.Listener):
    """One terminal line while numba compiles: what, how many so far, and the seconds elapsed.

    numba reports each compilation (a cache miss) as a ``numba:compile`` event; nested ones (a
    kernel compiling what it calls) count once, under the outermost. The line is redrawn every
    half second, and ends (with the total) once nothing has compiled for a second.
    """

    def __init__(self, stream=None):
        super().__init__()
        self.stream = stream or sys.stderr
        self.depth = 0
        self.count = 0
        self.current = ""
        self.t0 = None
        self.last = 0.0
        self._lock = threading.Lock()
        self._thread = None

    # numba's Listener protocol
    def on_start(self, event) -> None:
        with self._lock:
            self.depth += 1
            if self.depth == 1:
                d = event.data.get("dispatcher") if isinstance(event.data, dict) else None
                self.current = getattr(getattr(d, "py_func", None), "__qualname__", "") or "a kernel"
                self.count += 1
                if self.t0 is None:
                    self.t0 = time.monotonic()
                    self._thread = threading.Thread(target=self._tick, daemon=True)
                    self._thread.start()
            self.last = time.monotonic()

    def on_end(self, event) -> None:
        with self._lock:
            self.depth = max(0, self.depth - 1)
            self.last = time.monotonic()

    def _line(self) -> str:
        return (f"\rcompiling flight kernels (first run; cached afterwards): {self.count} so far, "
                f"now {self.current[:40]}, {time.monotonic() - self.t0:.0f} s\x1b[K")

    def _tick(self) -> None:
        while True:
            time.sleep(0.5)
            with self._lock:
                idle = self.depth == 0 and time.monotonic() - self.last > 1.0
                if idle:
                    self.stream.write(f"\rcompiled {self.count} flight kernels in "
                                      f"{self.last - self.t0:.0f} s (cached for later runs)\x1b[K\n")
                    self.stream.flush()
                    self.t0, self.count, self._thread = None, 0, None
                    return
                self.stream.write(self._line())
                self.stream.flush()


if progress_wanted():
    _event.register("numba:compile", CompileProgress())



_TYPED: dict = {}
#: the array flags numba's array type depends on: C and F contiguity, aligned, writeable (NumPy's
#: NPY_ARRAY_* bits, read in one ``flags.num``: ``dtype.str`` and four flag reads formatted a string
#: and built a flags object per array, a tenth of a trim's instructions)
_LAYOUT_FLAGS = 0x1 | 0x2 | 0x100 | 0x400


def _type_key(a):
    """What numba's type of an argument depends on, cheaply: arrays by dtype, dimensions and
    layout flags, tuples by their class and items, anything else by its Python type."""
    if isinstance(a, np.ndarray):
        return (a.dtype, a.ndim, a.flags.num & _LAYOUT_FLAGS)
    if isinstance(a, tuple):
        return (type(a), tuple(_type_key(v) for v in a))
    return type(a)


def typed(kernel, *args):
    """``kernel`` compiled for the types of ``args``: a function to call many times from Python
    with arguments of those same types (not checked: pass the same dtypes, dimensions and
    contiguity every call).

    numba types a named-tuple argument in Python at every call (a few microseconds, about twice
    a flat argument list); the compiled entry point skips that dispatch. Looked up once per
    kernel and argument types (numba's own look-up takes its compiler lock).
    """
    key = (kernel, tuple(_type_key(a) for a in args))
    fn = _TYPED.get(key)
    if fn is None:
        fn = _TYPED[key] = kernel.compile(tuple(numba.typeof(a) for a in args))
    return fn


__all__ = ["numba", "cache_folder", "CompileProgress", "typed"]
