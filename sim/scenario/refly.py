"""Re-flying a ``flightsim fly NAME`` recording: the properties a run's recording carries to be
flown again, and the ``scenario`` re-flyer (registered here: a scenario owns its re-flyer).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from flightsim.recording import RecordingError
from flightsim.recording.reflyers import register_reflyer
from flightsim.scenario.base import RunOptions
from flightsim.scenario.discovery import get
from flightsim.scenario.results import ScenarioError


def run_properties(name: str, options: RunOptions) -> dict[str, Any]:
    """The properties every flight of a run ``flightsim fly NAME`` carries (the verdict comes at the end)."""
    extra = {**options.extra, "plant": options.plant}
    if options.autopilot is not None:
        extra["autopilot"] = options.autopilot
    return {"scenario": name, "command": f"flightsim fly {name}",
            **scenario_replay_properties(name, options.quick, extra)}


def scenario_replay_properties(name: str, quick: bool, extra: dict[str, Any]) -> dict[str, Any]:
    """The properties a ``flightsim fly NAME`` recording needs for :func:`refly_scenario`."""
    return {"replay_entry": "scenario",
            "args": json.dumps({"scenario": name, "quick": bool(quick), "extra": extra}, default=str)}


def refly_scenario(props: dict[str, Any], out: Path, allow_scripts: frozenset[Path] = frozenset()) -> None:
    """Re-fly a recorded ``flightsim fly NAME`` scenario (its flights, with its options) to ``out``.

    ``NAME`` must be a shipped scenario; a scenario script the recording names runs only when the
    user allowed that very file (``allow_scripts``, resolved paths, from ``--allow-script``).
    """
    a = recorded_args(props)
    name = a.get("scenario")
    if not isinstance(name, str) or not name:
        raise RecordingError(f"property args: expected a scenario name under 'scenario', found "
                          f"{type(name).__name__}")
    extra = a.get("extra") or {}
    if not isinstance(extra, dict):
        raise RecordingError(f"property args: expected a table of scenario options under 'extra', found "
                          f"{type(extra).__name__}")
    extra = dict(extra)
    plant = extra.pop("plant", "nonlinear")
    autopilot = extra.pop("autopilot", None)
    if autopilot is not None and (not isinstance(autopilot, str) or ":" in autopilot):
        raise RecordingError(f"re-flying scenario {name!r}: its autopilot is a file "
                          f"({autopilot}); replay runs no code a recording names")
    script = name.endswith(".py") or "/" in name or "\\" in name
    if script and Path(name).resolve() not in allow_scripts:
        raise RecordingError(f"re-flying scenario {name!r}: the recording names a scenario script; replay "
                          f"runs no code a recording names (to run that file, give it yourself: "
                          f"--allow-script {name})")
    try:
        scenario = get(name, allow_script=script)
    except ScenarioError as exc:
        raise RecordingError(f"re-flying scenario {name!r}: {exc}") from None
    result = scenario.execute(RunOptions(quick=bool(a.get("quick")), rrd=Path(out),
                                         extra=extra, plant=plant, autopilot=autopilot))
    if result.error:
        raise RecordingError(f"re-flying scenario {name!r} failed: {result.error}")
    if not Path(out).is_file():
        raise RecordingError(f"re-flying scenario {name!r} wrote no recording "
                          f"({'; '.join(result.notes) or 'no flights to record'})")


def recorded_args(props: dict[str, Any]) -> dict[str, Any]:
    """A recording's ``args`` property: a JSON object, or a one-line error."""
    raw = props.get("args")
    try:
        a = json.loads(raw) if isinstance(raw, str) else None
    except ValueError:
        a = None
    if not isinstance(a, dict):
        raise RecordingError("property args: expected the recorded arguments as a JSON object, found "
                          + ("none" if raw is None else type(raw).__name__ if not isinstance(raw, str)
                             else "text that is not one"))
    return a


register_reflyer("scenario", refly_scenario)
