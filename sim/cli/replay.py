"""``flightsim replay``: re-fly a recording bit for bit, or fly a recorded control history.

    flightsim replay FLIGHT.rrd [--keep OUT.rrd] [--allow-script FILE.py] [--json]
    flightsim replay --inputs FILE.csv AIRCRAFT [--dt S] [--map COLUMN=NAME[*SCALE]]
                     [--rrd PATH | --no-rrd] [--spawn] [--connect [ADDR]] [--json]

Exit status: 0 identical (or the inputs flight completed), 1 a difference (or
the flight stopped early), 2 bad input (a missing, truncated or foreign file).

A recording is data: replay re-flies the shipped scenarios by name and ``simulate`` /
``--inputs`` flights from their recorded arguments, and runs no code the recording names. A
recording of ``flightsim fly FILE.py`` re-flies only with ``--allow-script FILE.py``, given by
the user.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from flightsim.output_checks import output_file
from flightsim.recording import compat as rerun_compat


def register(subparsers) -> None:
    """Add the ``replay`` subcommand."""
    # lazy: numpy and the recorder; building the parser must stay light
    from flightsim.recording.recorder import add_recording_arguments

    p = subparsers.add_parser(
        "replay", help="re-fly a recorded flight and check it bit for bit, or fly a recorded control history",
        description="Re-fly FILE.rrd from its recorded properties and compare every time history bit for "
                    "bit; or, with --inputs, fly AIRCRAFT open loop with the controls of a CSV file "
                    "(flightsim simulate --csv, or a JSBSim CSV log) and overlay the file's states.")
    p.add_argument("target", metavar="FILE.rrd | AIRCRAFT",
                   help="the recording to replay; with --inputs, the aircraft to fly")
    p.add_argument("--inputs", metavar="FILE.csv", help="fly the control history of this CSV file")
    p.add_argument("--keep", metavar="OUT.rrd", type=output_file,
                   help="keep the re-flown recording (replay of a .rrd)")
    p.add_argument("--allow-script", action="append", metavar="FILE.py", default=[],
                   help="let the re-flight run this scenario script (a recording of flightsim fly FILE.py); "
                        "a script the recording names is never run otherwise; repeatable")
    p.add_argument("--dt", type=float, help="RK4 step with --inputs, s (default: the file's sample interval)")
    p.add_argument("--map", action="append", metavar="COLUMN=NAME[*SCALE]",
                   help="with --inputs: read a column as a control or signal, scaled; repeatable")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    add_recording_arguments(p)
    p.set_defaults(func=_cmd_replay)


def _cmd_replay(args) -> int:
    # lazy: numpy and the recorder, when the command runs
    from flightsim.recording import RecordingError

    try:
        return _inputs(args) if args.inputs else _replay(args)
    except RecordingError as exc:
        print(f"flightsim: error: {exc}", file=sys.stderr)
        return 2


def _replay(args) -> int:
    # lazy: numba; the producers that register the re-flyers a recording may name
    from flightsim.campaign import flights  # noqa: F401
    from flightsim.cli import simulate  # noqa: F401
    from flightsim.recording import replay_inputs  # noqa: F401
    from flightsim.recording.replay import replay
    from flightsim.scenario import recording  # noqa: F401

    for opt in ("dt", "map"):
        if getattr(args, opt):
            print(f"flightsim: error: --{opt} goes with --inputs", file=sys.stderr)
            return 2
    res = replay(args.target, keep=args.keep, allow_scripts=args.allow_script)
    if args.json:
        print(json.dumps(res.to_dict(), default=str))
        return 0 if res.identical else 1
    scope = " (the recorded span of an interrupted flight)" if res.prefix_only else ""
    other = rerun_compat.version_mismatch(args.target)
    if other is not None:  # read all the same (Rerun reads some older files): say so
        print(f"note: {other}", file=sys.stderr)
    if res.aircraft_changed:
        print(f"note: the aircraft file changed since {args.target} was recorded (SHA-256 differs)")
    if res.identical:
        print(f"{args.target}: re-flown; all {res.signals} time histories ({res.rows} rows) are bit-for-bit "
              f"identical{scope}")
    else:
        print(f"{args.target}: re-flown; differs{scope}: first difference in {res.difference}")
    if res.reflown_path is not None:
        print(f"  kept the re-flown recording in {res.reflown_path}")
    return 0 if res.identical else 1


def _inputs(args) -> int:
    # lazy: numba, when the command runs
    from flightsim.recording.recorder import recording_target
    from flightsim.recording.replay_inputs import fly_inputs, parse_mapping, record_inputs_flight

    for opt in ("keep", "allow_script"):
        if getattr(args, opt):
            print(f"flightsim: error: --{opt.replace('_', '-')} goes with replaying a .rrd, not with "
                  "--inputs", file=sys.stderr)
            return 2
    mapping = parse_mapping(args.map)
    fl = fly_inputs(args.inputs, args.target, dt=args.dt, mapping=mapping)
    log = fl.log
    path, spawn, connect = recording_target(args, f"{Path(args.target).stem}-inputs")
    flight_args = {"aircraft": args.target, "dt": args.dt,
                   "mapping": {k: list(v) for k, v in mapping.items()}}
    command = "flightsim replay --inputs " + " ".join(
        [args.inputs, args.target] + ([f"--dt {args.dt!r}"] if args.dt else [])
        + [f"--map {m}" for m in args.map or []])
    if path or spawn or connect is not None:
        record_inputs_flight(fl, path, spawn=spawn, connect=connect, args=flight_args, command=command)
    units = log.units()
    if args.json:
        print(json.dumps({"status": log.status, "rows": len(log), "controls": fl.controls, "held": fl.held,
                          "max_difference": fl.max_difference, "units": {k: units.get(k, "")
                                                                         for k in fl.max_difference},
                          "rrd": None if path is None else str(path)}))
    else:
        print(f"{log.params.aircraft.name}: flown {log.t[-1] - log.t[0]:.6g} s with the controls of "
              f"{args.inputs} ({fl.file.kind} CSV), {log.status}")
        print(f"  controls from the file: {', '.join(fl.controls)}; held: {', '.join(fl.held) or 'none'}")
        for name, d in fl.max_difference.items():
            u = units.get(name, "")
            v, u = (math.degrees(d), u.replace("rad", "deg")) if u.startswith("rad") else (d, u)
            print(f"  {name:10s} largest |flown - recorded| {v:12.6g} {u}")
        if path is not None:
            print(f"  wrote {path}")
    return 0 if log.completed else 1
