"""The one place that knows how Rerun's Python API differs across the tested rerun-sdk releases.

Rerun changes its Python API and its ``.rrd`` format with each minor release, and advises using
the viewer and the SDK of the same version. ``pyproject.toml`` admits the minors in
:data:`TESTED_MINORS`; every difference between them is handled here and nowhere else.
"""

from __future__ import annotations

import inspect
from functools import cache
from importlib import metadata
from pathlib import Path

from flightsim.validation import RRD_MAGIC

#: the rerun-sdk minors (0.x) the test suite has passed with, inclusive; keep pyproject.toml's range in step
TESTED_MINORS = (38, 47)
#: the first bytes of an .rrd file: this magic, then the writing SDK's version as (major, minor, patch, 0)
_RRD_MAGIC = RRD_MAGIC


@cache
def sdk_version() -> tuple[int, int, int]:
    """The installed rerun-sdk's (major, minor, patch), read from its metadata (no import of rerun)."""
    parts = (metadata.version("rerun-sdk").split("+")[0].split(".") + ["0", "0"])[:3]
    return tuple(int("".join(ch for ch in p if ch.isdigit()) or 0) for p in parts)


def sdk_version_text() -> str:
    return ".".join(map(str, sdk_version()))


def time_panel(**kwargs):
    """``rerun.blueprint.TimePanel(**kwargs)``, without the arguments this SDK does not take.

    ``play_state`` exists from 0.27 to 0.44 (0.45 moved playback state out of the blueprint);
    where it is gone, the viewer's own default applies.
    """
    import rerun.blueprint as rrb

    accepted = _time_panel_parameters()
    return rrb.TimePanel(**{k: v for k, v in kwargs.items() if k in accepted})


@cache
def _time_panel_parameters() -> frozenset[str]:
    import rerun.blueprint as rrb

    return frozenset(inspect.signature(rrb.TimePanel.__init__).parameters)


def file_version(path: str | Path) -> tuple[int, int, int] | None:
    """The rerun-sdk version that wrote an ``.rrd`` file, from its header, or None if it has none."""
    try:
        with open(path, "rb") as f:
            head = f.read(8)
    except OSError:
        return None
    if len(head) < 8 or head[:4] != _RRD_MAGIC:
        return None
    return head[4], head[5], head[6]


def version_mismatch(path: str | Path) -> str | None:
    """One line saying that a file was written by another rerun-sdk minor, and what to install; or None."""
    v = file_version(path)
    if v is None or v[:2] == sdk_version()[:2]:
        return None
    return (f"{path}: written by rerun-sdk {'.'.join(map(str, v))}, and this install has "
            f"{sdk_version_text()}; to read it as it was written: "
            f"python3 -m pip install 'rerun-sdk=={v[0]}.{v[1]}.*'")
