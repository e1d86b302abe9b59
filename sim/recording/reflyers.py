"""The registry of re-flyers: how :func:`flightsim.recording.replay.replay` re-flies a recording.

A recording names its re-flyer in its ``replay_entry`` property; the name is looked up here,
never imported: a recording is data, and replaying it runs no code it names (a module path, a
scenario script), only the registered re-flyers on the arguments it recorded. Each producer
registers its own at import (``simulate`` in :mod:`flightsim.cli.simulate`, ``scenario`` in
:mod:`flightsim.scenario.refly`, ``inputs`` in :mod:`flightsim.recording.replay_inputs`).
Standard library only: a command registers its re-flyer without importing the simulator.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

#: ``f(properties, out_path, allow_scripts)``: re-fly the recording with those properties, write it
#: to ``out_path``; ``allow_scripts`` is the set of resolved script paths the *user* allowed on the
#: command line (``flightsim replay REC --allow-script FILE.py``): a script a recording names runs
#: only when it is one of them. A re-flyer never imports or runs anything else a recording names.
Reflyer = Callable[[dict[str, Any], Path, frozenset[Path]], None]

_REFLYERS: dict[str, Reflyer] = {}

#: the module paths that recordings written before the registry name, and their re-flyer
LEGACY_ENTRIES = {
    "flightsim.replay:refly_simulate": "simulate",
    "flightsim.replay:refly_scenario": "scenario",
    "flightsim.replay_inputs:refly_inputs": "inputs",
}


class UnknownReflyer(LookupError):
    """A ``replay_entry`` that names no registered re-flyer."""


def register_reflyer(name: str, fn: Reflyer) -> None:
    """Register ``fn`` as the re-flyer of recordings whose ``replay_entry`` is ``name``."""
    _REFLYERS[name] = fn


def reflyer(entry: str) -> Reflyer:
    """The registered re-flyer for a recording's ``replay_entry``.

    Raises
    ------
    UnknownReflyer
        ``entry`` names no registered re-flyer (its message lists the registered ones).
    """
    name = LEGACY_ENTRIES.get(entry, entry) if isinstance(entry, str) else entry
    fn = _REFLYERS.get(name) if isinstance(name, str) else None
    if fn is None:
        shown = repr(entry) if isinstance(entry, str) and len(entry) <= 80 else f"of {type(entry).__name__}"
        raise UnknownReflyer(f"replay_entry {shown}: not a registered re-flyer (expected one of "
                             f"{', '.join(sorted(_REFLYERS)) or 'none'}); replay imports nothing a "
                             "recording names")
    return fn

