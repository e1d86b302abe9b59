"""What a recording says about itself: the versions a flight's numbers depend on, the recording
properties (with their checksums), and a continuation of a closed recording that adds the
properties and summary a run knows only at its end.
"""

from __future__ import annotations

import functools
import json
import sys
from collections.abc import Mapping
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
from flightsim.recording.integrity import ENTITY, property_checksum
from flightsim.recording.targets import FLUSH_TIMEOUT_S


@functools.cache
def package_versions() -> dict[str, str]:
    """Versions of Python and of the packages a flight's numbers depend on."""
    out = {"python": sys.version.split()[0]}
    for mod, dist in (("flightsim", "flightsim"), ("numpy", "numpy"), ("scipy", "scipy"), ("numba", "numba"),
                      ("control", "control"), ("slycot", "slycot"), ("rerun", "rerun-sdk")):
        v = getattr(sys.modules.get(mod), "__version__", None)  # imported already: no metadata scan
        if v is None:
            try:
                v = metadata.version(dist)
            except metadata.PackageNotFoundError:
                v = "not installed"
        out[dist] = str(v)
    return dict(out)


def send_properties(rec, props: Mapping[str, Any]) -> None:
    """Recording properties under ``flightsim``: str, numbers, lists; dicts as JSON, booleans as
    ``"true"``/``"false"``, None as ``""``; and their checksums (:mod:`flightsim.recording.integrity`)."""
    import rerun as rr

    values = {}
    for k, v in props.items():
        if isinstance(v, dict):
            v = json.dumps(v, default=float)
        elif isinstance(v, np.ndarray):
            v = v.tolist()
        elif isinstance(v, bool):
            v = str(v).lower()
        elif v is None:
            v = ""
        values[k] = v
    rec.send_property("flightsim", rr.AnyValues(**values))
    # each one's checksum beside it (the later ones win, as the properties do)
    rec.log(ENTITY[1:], rr.AnyValues(**{f"p_{k}": str(property_checksum(v)) for k, v in values.items()}),
            static=True)


def append_to_recording(path: str | Path, recording_id: str, *, summary: str | None = None,
                        properties: Mapping[str, Any] | None = None,
                        application_id: str = "flightsim") -> Path:
    """Write more of a closed recording to a file of its own: the summary and the properties a
    run knows only at its end (its verdict), for flights closed as soon as they were written.

    The file holds the same recording (``recording_id``); joined with the flight's own file
    (``rerun rrd filter``/``merge``, see :func:`flightsim.scenario.join.merge_recordings`)
    it is one recording whose summary and properties are these (the later ones win).
    """
    import rerun as rr

    path = Path(path)
    rec = rr.RecordingStream(application_id, recording_id=recording_id, send_properties=False)
    rec.set_sinks(rr.FileSink(str(path)))
    if summary is not None:
        rec.log("summary", rr.TextDocument(summary, media_type=rr.MediaType.MARKDOWN), static=True)
    if properties:
        send_properties(rec, properties)
    rec.flush(timeout_sec=FLUSH_TIMEOUT_S)
    rec.disconnect()
    return path
