"""``flightsim nesc``: fly NASA's NESC atmospheric check-cases and compare with the participants.

Registered by :mod:`flightsim.cli.main` through :func:`register`.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from flightsim.nesc.cases import FLOWN_CASES, NescError, load_cases
from flightsim.nesc.comparison import BAND_RULES, DEFAULT_RULE, compare, load_reference, plot_case
from flightsim.nesc.flights import fly_case, write_csv
from flightsim.output_checks import output_file, output_folder


def register(subparsers) -> None:
    """Add the ``nesc`` subcommand to an argparse subparsers object."""
    p = subparsers.add_parser(
        "nesc", help="fly the NESC 6-DOF check-cases (NASA/TM-2015-218675) and compare",
        description="Fly NASA's NESC atmospheric check-cases (1-11, 13.1-13.4, 15, 16; case 12 is "
                    "Mach 2, beyond the F-16 package's subsonic aerodynamics), write each "
                    "trajectory with the NESC column names and units at 10 Hz, and compare every "
                    "signal shared with the participating simulations against their mean, with "
                    "their own spread as the band. Exit status 1 when a compared case fails.")
    p.add_argument("cases", nargs="*", metavar="CASE",
                   help=f"case ids (default all flown: {' '.join(FLOWN_CASES)})")
    p.add_argument("--csv", metavar="DIR", type=output_folder,
                   help="write Atmos_<case>_flightsim.csv files here")
    p.add_argument("--png", metavar="DIR", type=output_folder,
                   help="write one overlay plot per case here")
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    p.add_argument("--reference", metavar="DIR",
                   help="folder of the participants' Atmos_NN_* trajectories (default: the copy "
                        "kept with the tests)")
    p.add_argument("--rule", choices=BAND_RULES, default=DEFAULT_RULE,
                   help="band: each participant's largest deviation from the mean of the others "
                        "(others, leave-one-out: how ours is measured; the default) or from the "
                        "mean of all, itself included (mean: half the gap when two share a signal)")
    p.add_argument("--dt", type=float, help="RK4 step in s (default 1 ms for the sphere and "
                                            "brick, 5 ms for the F-16)")
    p.add_argument("--table", action="store_true",
                   help="print every signal's row (default: a one-line summary per case)")
    g = p.add_argument_group("recording (Rerun)")
    g.add_argument("--rrd", metavar="PATH", type=output_file,
                   help="write a Rerun recording of the cases here (one "
                                                 "recording per case: ours, the participants', the check)")
    g.add_argument("--spawn", action="store_true", help="show them in a new Rerun viewer")
    g.add_argument("--connect", nargs="?", const="default", metavar="ADDR",
                   help="send them to a running Rerun viewer")
    p.set_defaults(func=run)


def _fail(msg: str) -> int:
    print(f"flightsim nesc: {msg}", file=sys.stderr)
    return 2


class _RecordingFailed(Exception):
    """A case's recording could not be written (its message says why)."""


def _finish_recording(rec) -> list[Path]:
    from flightsim.recording import RecordingError  # lazy: the recording modules, when recording

    try:
        return rec.finish()
    except (RecordingError, OSError) as exc:
        raise _RecordingFailed(str(exc)) from None


def _finish_quietly(rec) -> list[Path]:
    try:
        return rec.finish()
    except Exception:  # noqa: BLE001 (an interrupted run's one line then says "no recording")
        return []


def _report_case(args, cid, traj, cases, dirs, results, rec) -> int:
    """Compare, write and record one flown case, print its line; 1 when it failed, else 0."""
    try:
        refs = load_reference(cid, args.reference, cases=cases)
    except NescError:
        refs = {}
    cmp = compare(traj, refs, args.rule)
    entry = {"case": cid, "title": traj.case.title, "status": traj.status,
             "wall_time_s": traj.wall_time_s, "simulated_s": float(traj.t[-1]),
             "dt": traj.dt, "integrator": traj.integrator,
             "reference": "shared" if refs else "none here",
             "verdict": cmp.verdict, "comparison": cmp.to_dict()}
    tag = "Atmos_" + cid.replace(".", "p")
    if "csv" in dirs:
        entry["csv"] = str(write_csv(traj, dirs["csv"] / f"{tag}_flightsim.csv"))
    if "png" in dirs:
        entry["png"] = str(plot_case(traj, refs, dirs["png"] / f"{tag}_flightsim.png",
                                        cmp if cmp.compared else None))
    results.append(entry)
    if rec is not None:
        from flightsim.recording import RecordingError  # lazy: the recording modules, when recording

        try:
            rec.add(traj, refs, cmp if cmp.compared else None)
        except (RecordingError, OSError) as exc:
            raise _RecordingFailed(str(exc)) from None
    if not args.json:
        head = (f"case {cid:5s} {traj.status:10s} {traj.t[-1]:6.1f} s simulated in "
                f"{traj.wall_time_s:6.2f} s")
        if args.table:
            print(head)
            print(cmp.table())
        else:
            print(f"{head}  {cmp.summary()}")
    return 0 if traj.completed and cmp.passed else 1  # no reference data does not pass either


def run(args: argparse.Namespace) -> int:
    """Run the subcommand; returns the exit status."""
    try:
        cases = load_cases()
    except NescError as exc:
        return _fail(str(exc))
    ids = []
    for c in args.cases or FLOWN_CASES:
        key = c if c in cases else ("0" + c if c.isdigit() and len(c) == 1 else c)
        if key not in cases:
            return _fail(f"unknown case {c!r}; expected one of {', '.join(cases)}")
        if key not in FLOWN_CASES:
            return _fail(f"case {key} is not flown: Mach 2 is beyond the F-16 package's subsonic "
                         "aerodynamics")
        ids.append(key)
    if args.dt is not None and not args.dt > 0:
        return _fail(f"--dt: expected a positive step in s, got {args.dt}")
    dirs = {}
    for opt in ("csv", "png"):
        d = getattr(args, opt)
        if d:
            dirs[opt] = Path(d)
            try:
                dirs[opt].mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                return _fail(f"--{opt} {d}: {exc}")
    if args.reference and not Path(args.reference).is_dir():
        return _fail(f"--reference {args.reference}: no such folder")
    results = []
    status = 0
    rec = None
    if args.rrd or args.spawn or args.connect is not None:
        # lazy: the recording modules, for a run that records
        from flightsim.nesc.recording import CaseRecordings

        rec = CaseRecordings(Path(args.rrd) if args.rrd else None, spawn=args.spawn, connect=args.connect,
                             properties={"command": "flightsim nesc " + " ".join(ids)})
    try:
        for cid in ids:
            try:
                traj = fly_case(cid, dt=args.dt, cases=cases)
            except NescError as exc:  # the cases flown before it are kept
                kept = [] if rec is None else _finish_quietly(rec)
                return _fail(str(exc) + (f" (the cases before it recorded to {', '.join(map(str, kept))})"
                                         if kept else ""))
            status |= _report_case(args, cid, traj, cases, dirs, results, rec)
        out = {"rule": args.rule, "cases": results}
        if rec is not None:
            files = _finish_recording(rec)
            out["recording"] = [str(f) for f in files]
            if not args.json:
                for f in files:
                    print(f"  wrote {f}")
    except _RecordingFailed as exc:
        return _fail(f"recording: {exc}")
    except KeyboardInterrupt as exc:  # the cases finished so far are kept, in one file
        exc.recording = [] if rec is None else [str(f) for f in _finish_quietly(rec)]
        raise
    finally:
        if rec is not None:
            rec.close()
    if args.json:
        print(json.dumps(out, indent=2, default=float))
    return status
