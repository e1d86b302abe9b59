"""A finished flight to a recording in one call: an open-loop flight log, or a closed-loop flight
with its channels (a file, a spawned viewer and/or a running viewer).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from flightsim.recording import RecordingError
from flightsim.recording.layout import FlightRows, layout_of
from flightsim.recording.recorder import Recorder
from flightsim.recording.view import flight_summary_markdown

if TYPE_CHECKING:
    from flightsim.core.simulate import FlightLog

def closed_loop_channels(flight) -> dict[str, str]:
    """``{command name: unit}`` of a closed-loop flight, for :meth:`Recorder.begin`."""
    units = flight.log.units()
    out = {}
    for name in flight.commands:
        sig = flight.signals.get(name, name)
        out[name] = units.get(sig, "rad/s" if sig in ("p_s", "r_s") else "1")
    return out


def write_rrd(log: FlightLog, path: str | Path, application_id: str = "flightsim",
              properties: dict | None = None) -> Path:
    """Write a flight log to a Rerun recording file.

    Parameters
    ----------
    log : FlightLog
    path : str or Path
        The ``.rrd`` file to write (its folder is created).
    application_id : str
        Rerun application id.
    properties : dict, optional
        Extra facts stored as recording properties (see the module docstring).

    Returns
    -------
    Path
    """
    path = Path(path)
    record_flight_log(log, path, application_id=application_id, properties=properties)
    return path


def record_flight_log(log: FlightLog | FlightRows, path: str | Path | None = None, *, spawn: bool = False,
                      connect: str | None = None, application_id: str = "flightsim",
                      properties: Mapping[str, Any] | None = None, summary: str | None = None,
                      name: str | None = None) -> Recorder:
    """Record a finished open-loop flight (file, spawned viewer and/or running viewer).

    The summary defaults to :func:`flight_summary_markdown` (of a ``FlightLog``: rows alone
    do not know the aircraft well enough to write it). Returns the closed recorder.
    """
    props = {"dt": float(log.meta.get("dt", 0.0)), "duration": float(log.meta.get("duration", 0.0)),
             "integrator": str(log.meta.get("integrator", "")), "x0": log.X[0], "u0": log.U[0]}
    props.update(properties or {})
    model = log.layout if isinstance(log, FlightRows) else log.params
    lay = layout_of(model)
    if summary is None:
        if isinstance(log, FlightRows):
            raise RecordingError("record_flight_log: flight rows need their summary given")
        summary = flight_summary_markdown(log)
    rec = Recorder(path, spawn=spawn, connect=connect, application_id=application_id,
                   name=name or f"{lay.aircraft} open-loop")
    with rec:
        ned = lay.ned(log.X)
        rec.begin(model, properties=props, path_ned=ned - ned[0], summary=summary)
        rec.log_flight_log(log)
        rec.status = log.status
    return rec


def write_flight_log(log: FlightLog | FlightRows, path: str, properties: dict[str, Any], name: str,
                     summary: str | None = None) -> None:
    """:func:`record_flight_log` to a file, returning nothing: the recording process runs it
    (on rows and a summary made here: it does not import the dynamics), and its reply must pickle."""
    record_flight_log(log, path, properties=properties, name=name, summary=summary)


def record_closed_loop(flight, path: str | Path | None = None, *, spawn: bool = False,
                       connect: str | None = None, application_id: str = "flightsim",
                       properties: Mapping[str, Any] | None = None, summary: str | None = None,
                       name: str | None = None) -> Recorder:
    """Record a finished closed-loop flight (a :class:`flightsim.closedloop.records.Flight`) in one call.

    ``properties`` should hold what re-flies it (``kind``, ``replay_entry``, its
    arguments, ``seed``; see the module docstring). Returns the closed recorder.
    """
    log = flight.log
    props = {"dt": float(log.meta.get("dt", flight.meta.get("dt", 0.0))), "x0": log.X[0], "u0": log.U[0],
             "seed": str(flight.meta.get("seed", ""))}
    props.update(properties or {})
    ned = layout_of(log.params).ned(log.X)
    rec = Recorder(path, spawn=spawn, connect=connect, application_id=application_id,
                   name=name or f"{log.params.aircraft.name} closed loop")
    with rec:
        rec.begin(log.params, channels=closed_loop_channels(flight), properties=props, path_ned=ned - ned[0],
                  summary=summary if summary is not None else flight_summary_markdown(log))
        rec.log_closed_loop(flight)
        rec.status = flight.reason
    return rec
