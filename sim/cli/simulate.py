"""``flightsim simulate AIRCRAFT``: an open-loop flight from trim (or a given state), and its re-flyer.

A recording of it carries the flight's arguments; :func:`refly_simulate`, registered as
``"simulate"`` in :mod:`flightsim.recording.reflyers`, flies them again for ``flightsim replay``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shlex
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from flightsim.output_checks import output_file
from flightsim.recording.reflyers import register_reflyer

if TYPE_CHECKING:
    from flightsim.core.simulate import FlightLog

#: simulate options that are not part of the flight (outputs and viewers)
_SIMULATE_OUTPUT_OPTIONS = ("func", "command", "csv", "rrd", "no_rrd", "json", "spawn", "connect")


class CliError(Exception):
    """A user error: printed as one line, exit status 2."""


def _parse_assignments(items: list[str] | None, what: str) -> dict[str, float]:
    out = {}
    for item in items or []:
        if "=" not in item:
            raise CliError(f"{what} {item!r}: expected NAME=VALUE")
        k, v = item.split("=", 1)
        try:
            out[k.strip()] = float(v)
        except ValueError:
            raise CliError(f"{what} {item!r}: {v!r} is not a number") from None
    return out


def control_value(option: str, item: str, name: str, value: float, ac) -> float:
    """``--control``/``--fix NAME=VALUE`` in internal units (deg to rad for surfaces), checked to be
    finite and inside the control's limits in ``ac`` (one line naming the option otherwise)."""
    if name not in ac.controls:
        raise CliError(f"{option} {name}: unknown control; known: {', '.join(ac.controls)}")
    c = ac.controls[name]
    surface = c.kind == "surface"
    unit, to_user = (" deg", math.degrees) if surface else ("", float)
    if not math.isfinite(value):
        raise CliError(f"{option} {item}: expected a finite number, found {value!r}")
    internal = math.radians(value) if surface else value
    if not (c.min <= internal <= c.max):
        raise CliError(f"{option} {item}: expected a value within {name}'s limits "
                       f"[{to_user(c.min):.6g}, {to_user(c.max):.6g}]{unit} ({ac.path}), found "
                       f"{value:.6g}{unit}")
    return internal


def _held_controls(args, ac) -> dict[str, float]:
    """``--control NAME=VALUE`` in internal units (deg to rad for surfaces), checked against ``ac``."""
    if args.speed_fps is None and "speed" not in ac.reference:
        raise CliError(f"{ac.path}: no [reference] speed; give --speed-fps")
    controls = {}
    for item in args.control or []:
        k, v = next(iter(_parse_assignments([item], "--control").items()))
        controls[k] = control_value("--control", item, k, v, ac)
    return controls


def check_simulate_args(args) -> None:
    """The ``simulate`` options that need no aircraft, checked before anything loads or flies."""
    for opt in ("speed_fps", "altitude_ft", "gamma_deg", "alpha_deg", "duration", "dt"):
        v = getattr(args, opt, None)
        if v is not None and not (isinstance(v, int | float) and math.isfinite(v)):
            raise CliError(f"--{opt.replace('_', '-')}: expected a finite number, found {v!r}")
    if not args.duration > 0:
        raise CliError(f"--duration: expected a positive time in s, found {args.duration:g}")
    if not args.dt > 0:
        raise CliError(f"--dt: expected a positive step in s, found {args.dt:g}")
    if args.dt > args.duration:
        raise CliError(f"--dt {args.dt:g}: expected a step no longer than --duration ({args.duration:g} s)")
    if args.speed_fps is not None and not args.speed_fps > 0:
        raise CliError(f"--speed-fps: expected a positive airspeed in ft/s, found {args.speed_fps:g}")
    if args.alpha_deg is not None and not args.no_trim:
        raise CliError("--alpha-deg: has no effect without --no-trim (a trim solves for alpha); give "
                       "--no-trim to start from that angle of attack, or drop --alpha-deg")


def register(subparsers) -> None:
    """Add the ``simulate`` subcommand to an argparse subparsers object."""
    s = subparsers.add_parser("simulate", help="fly an aircraft open loop from trim (or a given state)")
    s.add_argument("aircraft", help="shipped aircraft name or path to a TOML file")
    s.add_argument("--speed-fps", type=float, help="true airspeed, ft/s (default: the aircraft's reference)")
    s.add_argument("--altitude-ft", type=float, help="altitude, ft (default: the reference)")
    s.add_argument("--gamma-deg", type=float, help="flight-path angle, deg (default: the reference)")
    s.add_argument("--alpha-deg", type=float, help="angle of attack with --no-trim, deg")
    s.add_argument("--control", action="append", metavar="NAME=VALUE",
                   help="hold a control (deg for surfaces, 0..1 for throttles); repeatable")
    s.add_argument("--no-trim", action="store_true", help="start from the given state, not from trim")
    s.add_argument("--duration", type=float, default=60.0, help="s (default 60)")
    s.add_argument("--dt", type=float, default=1.0 / 120.0, help="RK4 step, s (default 1/120)")
    s.add_argument("--csv", type=output_file, metavar="FILE", help="write the flight log as CSV")
    s.add_argument("--json", action="store_true", help="print the flight log as JSON")
    # lazy: numpy; main() starts the recording process first
    from flightsim.recording.recorder import add_recording_arguments

    add_recording_arguments(s)
    s.set_defaults(func=_cmd_simulate)


def _cmd_simulate(args) -> int:
    # lazy: numpy and the recorder, after the recording process starts
    from flightsim.recording.recorder import recording_target

    path, spawn, connect = recording_target(args, os.path.splitext(os.path.basename(args.aircraft))[0])
    process = None
    if path is not None and not spawn and connect is None:  # Rerun's import there overlaps the flight
        from flightsim.recording.process import start_process, take_prestarted  # lazy: when recording

        process = take_prestarted() or start_process()
    try:
        return _simulate_and_report(args, path, spawn, connect, process)
    finally:
        if process is not None:
            process.close()


def _simulate_and_report(args, path, spawn, connect, process) -> int:
    # lazy: numba; the recording process goes first
    from flightsim.core.simulate import FlightInterrupted

    try:
        log = simulate_from_args(args)
    except FlightInterrupted as exc:  # keep what was flown: record it, then stop with one line
        if exc.log is not None and len(exc.log) > 1 and (path is not None or spawn or connect is not None):
            try:
                record_simulation(exc.log, args, path, spawn=spawn, connect=connect, process=process,
                                  command=command_line("flightsim simulate", simulate_args(args)))
            except Exception:  # noqa: BLE001 (the one line then says "no recording")
                pass
            exc.recording = [str(path)] if path is not None and Path(path).is_file() else []
        raise
    ac, how = log.params.aircraft, log.meta["initial_condition"]
    wrote = []
    if args.csv:
        wrote.append(str(log.to_csv(args.csv)))
    recording_error = None
    if path is not None or spawn or connect is not None:
        try:  # a recording that fails must not take the summary and the CSV with it
            record_simulation(log, args, path, spawn=spawn, connect=connect, process=process,
                              command=command_line("flightsim simulate", simulate_args(args)))
        except KeyboardInterrupt as exc:  # the flight is flown: its recording closes as far as it got
            exc.recording = [str(path)] if path is not None and Path(path).is_file() else []
            exc.t_s = float(log.t[-1])
            raise
        except Exception as exc:  # noqa: BLE001 (reported below, and the command exits 1)
            recording_error = f"{type(exc).__name__}: {exc}"
        else:
            if path is not None:
                wrote.append(str(path))
    if args.json:
        print(log.to_json())
    else:
        last = -1
        print(f"{ac.name}: {log.t[last]:.3f} s flown ({len(log)} steps of {args.dt:.6g} s, RK4), "
              f"{log.status}; start from {how}")
        for name, f, unit in (("V", float, "ft/s"), ("alpha", math.degrees, "deg"),
                              ("gamma", math.degrees, "deg"), ("h", float, "ft"),
                              ("theta", math.degrees, "deg")):
            print(f"  {name:6s} {f(log[name][0]):12.5f} -> {f(log[name][last]):12.5f} {unit}")
        for w in wrote:
            print(f"  wrote {w}")
    if recording_error is not None:
        print(f"flightsim: error: recording not written: {recording_error}", file=sys.stderr)
        return 1
    return 0 if log.completed else 1


# --- the flight, its recording and its re-flyer ---------------------------------------
def simulate_args(args) -> dict[str, Any]:
    """The parsed ``flightsim simulate`` arguments that define the flight (not its outputs)."""
    return {k: v for k, v in vars(args).items() if k not in _SIMULATE_OUTPUT_OPTIONS}


def command_line(prog: str, flight_args: dict[str, Any]) -> str:
    """A readable command line for flight arguments (``aircraft`` first, then ``--options``)."""
    words = [str(flight_args.get("aircraft", ""))]
    for k, v in flight_args.items():
        opt = "--" + k.replace("_", "-")
        if k == "aircraft" or v is None or v is False:
            continue
        if v is True:
            words.append(opt)
        elif isinstance(v, list):
            for item in v:
                words += [opt, str(item)]
        else:
            words += [opt, repr(v) if isinstance(v, float) else str(v)]
    return f"{prog} {shlex.join(words)}"


def simulate_from_args(args) -> FlightLog:
    """Fly what ``flightsim simulate`` flies for these parsed arguments (the command and its replay)."""
    # lazy: numba; a recording process the command starts goes first
    from flightsim.analysis.condition import initial_condition
    from flightsim.core.model import load_aircraft
    from flightsim.core.params import build
    from flightsim.core.simulate import simulate

    check_simulate_args(args)
    ac = load_aircraft(args.aircraft)
    params = build(ac)
    controls = _held_controls(args, ac)
    # lazy: numpy's memory check, after the recording process starts
    from flightsim.output_checks import check_log_size

    check_log_size(args.duration / args.dt + 1, params.nx + params.ny + 2 * params.nu,
                   f"--duration {args.duration:g} --dt {args.dt:g}", CliError)
    x0, u, how = initial_condition(params, speed_fps=args.speed_fps, altitude_ft=args.altitude_ft,
                                   gamma_deg=args.gamma_deg, alpha_deg=args.alpha_deg,
                                   controls=controls, trimmed=not args.no_trim)
    log = simulate(params, x0, u, args.duration, args.dt)
    log.meta["initial_condition"] = how
    return log


def simulation_properties(log: FlightLog, args, command: str = "") -> dict[str, Any]:
    """The recording properties that let :func:`refly_simulate` re-fly a ``flightsim simulate`` flight."""
    flight = simulate_args(args)
    return {"kind": "simulate", "replay_entry": "simulate",
            "args": json.dumps(flight), "command": command or command_line("flightsim simulate", flight),
            "seed": "none (no random inputs)", "aircraft_file": str(Path(log.params.aircraft.path).resolve())}


def record_simulation(log: FlightLog, args, path: str | Path | None = None, *, spawn: bool = False,
                      connect: str | None = None, command: str = "", process=None) -> None:
    """Record a ``flightsim simulate`` flight with what :func:`refly_simulate` needs to re-fly it.

    With a live ``process`` (a :class:`flightsim.scenario.recording.RecordingProcess`) and only a
    file to write, the file is written there (Rerun was imported there while this one flew);
    a process that stopped is replaced by this one.
    """
    # lazy: numpy and the recorder, after the recording process starts
    from flightsim.recording.recorder import flight_summary_markdown, record_flight_log, write_flight_log

    props = simulation_properties(log, args, command)
    name = f"{log.params.aircraft.name} simulate"
    if process is not None and process.alive and path is not None and not spawn and connect is None:
        # lazy: numpy, after the recording process starts
        from flightsim.recording import RecordingError
        from flightsim.recording.layout import rows_of

        try:  # plain rows and the summary: that process does not import the dynamics
            process.call(write_flight_log, rows_of(log), str(path), props, name, flight_summary_markdown(log))
            return
        except RecordingError:
            if process.alive:  # it ran and failed: the same would fail here
                raise
    record_flight_log(log, path, spawn=spawn, connect=connect, properties=props, name=name)


#: the type of each recorded ``simulate`` argument (what :func:`refly_simulate` accepts)
_RECORDED_TYPES = {"aircraft": (str,), "speed_fps": (float, int, type(None)),
                   "altitude_ft": (float, int, type(None)), "gamma_deg": (float, int, type(None)),
                   "alpha_deg": (float, int, type(None)), "control": (list, type(None)),
                   "no_trim": (bool,), "duration": (float, int), "dt": (float, int)}


def refly_simulate(props: dict[str, Any], out: Path, allow_scripts: frozenset[Path] = frozenset()) -> None:
    """Re-fly a recorded ``flightsim simulate`` flight and record it to ``out``.

    The recorded arguments are data: only ``simulate``'s own, of their own types, are taken, and
    they are checked as the command checks them (:func:`check_flight_args`). Runs no script.
    """
    # lazy: the recorder, when a recording is re-flown
    from flightsim.recording import RecordingError

    try:
        flight = json.loads(props["args"]) if isinstance(props.get("args"), str) else None
    except ValueError:
        flight = None
    if not isinstance(flight, dict):
        raise RecordingError("property args: expected the recorded simulate arguments as a JSON object")
    for k, v in flight.items():
        types = _RECORDED_TYPES.get(k)
        if types is None:
            raise RecordingError(f"property args: {k!r} is not a simulate argument (expected some of "
                                 f"{', '.join(_RECORDED_TYPES)})")
        if not isinstance(v, types) or (isinstance(v, bool) and bool not in types) or (
                isinstance(v, list) and not all(isinstance(i, str) for i in v)):
            raise RecordingError(f"property args: {k}: expected "
                                 f"{' or '.join(t.__name__ for t in types)}, found {type(v).__name__}")
    if "aircraft" not in flight:
        raise RecordingError("property args: no aircraft")
    ac_file = props.get("aircraft_file", "")
    known = isinstance(ac_file, str) and ac_file and Path(ac_file).is_file()
    aircraft = ac_file if known else flight["aircraft"]
    ap = argparse.ArgumentParser(prog="flightsim")
    register(ap.add_subparsers(dest="command"))
    args = ap.parse_args(["simulate", str(aircraft)])
    for k, v in flight.items():
        setattr(args, k, float(v) if isinstance(v, int) and not isinstance(v, bool) else v)
    args.aircraft = str(aircraft)
    record_simulation(simulate_from_args(args), args, out, command=str(props.get("command", "")))


register_reflyer("simulate", refly_simulate)
