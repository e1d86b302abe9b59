"""The ``flightsim`` command line: the parser, the ``aircraft`` and ``design`` commands, the entry point.

Each other subcommand registers itself from its own module; each returns an exit status. Bad
input prints one line on stderr and exits 2.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import json
import math
import os
import signal
import sys
from collections.abc import Sequence
from pathlib import Path

from flightsim import __version__
from flightsim.cli import simulate
from flightsim.cli.simulate import CliError
from flightsim.output_checks import check_output, check_outputs


def one_blas_thread() -> None:
    """Run NumPy's BLAS on one thread unless the user chose otherwise (before NumPy loads it).

    flightsim's matrices are a few dozen rows at most: BLAS threads there only spin, and on a
    two-core machine they take the core the recording process writes on (measured by
    ``tools/bench_recording.py --cli``). The command line calls this first thing; a script that
    imports flightsim keeps its own threads.
    """
    if "numpy" in sys.modules:
        return
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        if var in os.environ:
            return
    os.environ["OPENBLAS_NUM_THREADS"] = "1"


#: modules that add subcommands through ``register(subparsers)``
_PLUGGED = ("flightsim.cli.trim", "flightsim.cli.jsbsim", "flightsim.cli.fly", "flightsim.cli.nesc",
            "flightsim.cli.replay", "flightsim.cli.autopilots", "flightsim.cli.identify",
            "flightsim.cli.campaign")
#: design methods: (subcommand, module with add_arguments(parser) and run(plant, args))
_DESIGNS = (
    ("falb-wolovich", "flightsim.autopilots.falb_wolovich"),
    ("boksenbom-hood", "flightsim.autopilots.boksenbom_hood_command"),
    ("pairing", "flightsim.autopilots.pairing"),
    ("sequential", "flightsim.autopilots.loops"),
    ("closed-loop", "flightsim.autopilots.closed_loop"),
)


# --- aircraft -----------------------------------------------------------------
def _cmd_aircraft_list(args) -> int:
    # lazy: numba, after the recording process starts
    from flightsim.core.model import aircraft_dir, list_aircraft, load_aircraft

    for name in list_aircraft():
        ac = load_aircraft(name)
        print(f"{name:12s} {ac.description}")
    if args.verbose:
        print(f"(from {aircraft_dir()})")
    return 0


def _cmd_aircraft_show(args) -> int:
    # lazy: numba, after the recording process starts
    from flightsim.core.model import load_aircraft
    from flightsim.core.params import build

    ac = load_aircraft(args.name)
    if args.json:
        print(json.dumps(ac.to_dict(), indent=2, default=float))
        return 0
    p = build(ac)
    print(f"{ac.name}: {ac.description}")
    print(f"  file: {ac.path}")
    print(f"  mass {ac.mass:.6g} slug, S {ac.S:.6g} ft^2, b {ac.b:.6g} ft, cbar {ac.cbar:.6g} ft")
    print(f"  inertia [slug ft^2]: Ixx {ac.inertia[0, 0]:.6g}, Iyy {ac.inertia[1, 1]:.6g}, "
          f"Izz {ac.inertia[2, 2]:.6g}, Ixz {-ac.inertia[0, 2]:.6g}")
    print(f"  aero axes: {ac.aero_axes}; tables: {len(ac.tables)}; polar: {ac.polar is not None}")
    for c in ac.controls.values():
        unit, f = ("deg", math.degrees) if c.kind == "surface" else ("", float)
        act = "none" if c.actuator is None else f"order {c.actuator.order}"
        print(f"  control {c.name:10s} {c.kind:8s} [{f(c.min):.4g}, {f(c.max):.4g}] {unit}  actuator {act}")
    for e in ac.engines:
        print(f"  engine {e.name}: {e.thrust_per_throttle:.6g} lbf per throttle, lag {e.time_constant} s")
    for s in ac.sensors.values():
        print(f"  sensor {s.name}: {s.signal}, lag {s.time_constant} s")
    if ac.daveml is not None:
        for f in ac.daveml.files:
            ins = ", ".join(f"{i.name}<-{i.signal} [{i.unit}]" for i in f.inputs)
            outs = ", ".join(f"{d}<-{v}" for d, v in f.outputs)
            print(f"  DAVE-ML {f.role}: {Path(f.file).name} ({f.source})")
            print(f"    inputs {ins}")
            print(f"    outputs {outs}")
    print(f"  states ({p.nx}): {', '.join(p.state_names)}")
    assumed = sum(1 for q in ac.quantities.values() if q.source.startswith("assumed"))
    print(f"  quantities: {len(ac.quantities)} ({assumed} assumed)")
    return 0


# --- design -----------------------------------------------------------------------
def _add_design(sub, methods: bool = True) -> None:
    """Add ``design METHOD``; ``methods=False`` adds only the command's name and help (its method
    modules import python-control, which no other command needs to parse)."""
    p = sub.add_parser("design", help="design a decoupling controller from a linear plant file")
    if not methods:
        return
    dsub = p.add_subparsers(dest="method", metavar="METHOD")
    dsub.required = True
    for name, modname in _DESIGNS:
        mod = importlib.import_module(modname)
        mp = dsub.add_parser(name, help=(mod.__doc__ or name).strip().splitlines()[0])
        mp.add_argument("--plant", required=True, metavar="NAME|FILE",
                        help="plant file (TOML or JSON): state space or tf matrix, or a shipped plant by "
                             "name (x15_parashar, f86_darcy, afti_f16_hess, harv_hess)")
        mp.add_argument("--json", action="store_true", help="print every computed matrix as JSON")
        mod.add_arguments(mp)
        mp.set_defaults(func=_run_design, design_module=mod)


def _run_design(args) -> int:
    # lazy: python-control, for design only
    from flightsim.autopilots.plant import load_plant

    plant = load_plant(args.plant)
    try:
        result = args.design_module.run(plant, args)
    except (ValueError, ArithmeticError) as exc:  # the method refuses this plant: name its file
        msg = " ".join(str(exc.args[0] if exc.args else exc).split())
        raise CliError(msg if msg.startswith(str(args.plant)) else f"{args.plant}: {msg}") from None
    # lazy: the errata file, for design only
    from flightsim.autopilots.errata import for_context

    seed = plant.extra.get("seed") if isinstance(plant.extra.get("seed"), str) else ""
    method = next(name for name, mod in _DESIGNS if mod == args.design_module.__name__)
    errata = for_context(f"design {method} {seed}") if seed else []
    if args.json:
        d = result.to_dict()
        d["errata"] = [e.to_dict() for e in errata]
        print(json.dumps(d, indent=2, default=_json_default))
    else:
        print(result.summary())
        for e in errata:
            print(e.line())
    return 0


def _json_default(o):
    import numpy as np  # lazy: after one_blas_thread has set NumPy's threads

    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, complex | np.complexfloating):
        return [float(o.real), float(o.imag)]
    if isinstance(o, np.generic):
        return o.item()
    return str(o)


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The ``flightsim`` argument parser with every available subcommand.

    ``command``: the subcommand about to be parsed, when known; for any but ``design`` the
    design methods are not imported (see :func:`_add_design`).
    """
    ap = argparse.ArgumentParser(
        prog="flightsim",
        description="Nonlinear 6-DOF flight simulation for designing and proving decoupling autopilots.",
    )
    ap.add_argument("--version", action="version", version=f"flightsim {__version__}")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    a = sub.add_parser("aircraft", help="list or show the shipped aircraft")
    asub = a.add_subparsers(dest="action", metavar="ACTION")
    asub.required = True
    al = asub.add_parser("list", help="list the shipped aircraft")
    al.add_argument("-v", "--verbose", action="store_true")
    al.set_defaults(func=_cmd_aircraft_list)
    ash = asub.add_parser("show", help="show one aircraft as loaded (internal units)")
    ash.add_argument("name", help="shipped aircraft name or path to a TOML file")
    ash.add_argument("--json", action="store_true")
    ash.set_defaults(func=_cmd_aircraft_show)

    simulate.register(sub)

    _add_design(sub, methods=command in (None, "design"))
    for modname in _PLUGGED:
        importlib.import_module(modname).register(sub)
    return ap


def _records_to_a_file_only(command: str | None, argv: Sequence[str]) -> bool:
    """Whether the command line will write a recording file and feed no viewer: ``fly NAME``
    or ``simulate`` without ``--no-rrd``, ``--spawn``, ``--connect`` or ``--help`` (read off the
    words before they are parsed: a wrong guess costs an idle process, stopped at exit)."""
    words = [w for w in argv if not w.startswith("-")]
    if command not in ("fly", "simulate") or len(words) < 2:
        return False
    return not any(w in ("-h", "--help", "--no-rrd", "--spawn") or w.startswith("--connect") for w in argv)


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    command = next((w for w in argv if not w.startswith("-")), None)
    if _records_to_a_file_only(command, argv):  # Rerun's import there overlaps all of ours
        from flightsim.recording.process import prestart  # lazy: a command that records only

        prestart()
    from flightsim.core.model import AircraftFileError  # lazy: numba, after the recording process starts

    ap = build_parser(command)
    args = ap.parse_args(argv)
    try:
        check_outputs(args)  # every output path can be written, before anything flies
        if getattr(args, "design_module", None) is not None and getattr(args, "png", None):
            check_output(args.png, "--png", folder=True)
        return int(args.func(args) or 0)
    except (CliError, AircraftFileError) as exc:
        print(f"flightsim: error: {' '.join(str(exc).split())}", file=sys.stderr)  # one line
        return 2
    except (KeyError, ValueError) as exc:  # a PlantFileError too (a ValueError)
        msg = exc.args[0] if exc.args else str(exc)
        print(f"flightsim: error: {' '.join(str(msg).split())}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        return 0
    except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM (console_main): one line, no traceback
        print(interrupted_line(exc), file=sys.stderr)
        return 130
    except OSError as exc:  # an output that passed its check and failed as written (a full disk)
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"flightsim: error: {where}cannot write ({exc.strerror or exc})", file=sys.stderr)
        return 2


def interrupted_line(exc: BaseException) -> str:
    """``interrupted at t = 3.25 s; recording written to runs/x.rrd`` (or ``interrupted; no
    recording``): what a :class:`KeyboardInterrupt` carries, set by the runner that was flying
    (``t_s``, :class:`flightsim.core.simulate.FlightInterrupted`) and by whoever wrote the recording
    (``recording``)."""
    t = getattr(exc, "t_s", None)
    files = [f for f in getattr(exc, "recording", None) or [] if Path(f).is_file()]
    at = "" if t is None else f" at t = {t:.3f} s"
    where = f"recording written to {', '.join(files)}" if files else "no recording"
    return f"flightsim: interrupted{at}; {where}"


def _terminate(_signum, _frame) -> None:
    """SIGTERM: stop as Ctrl-C does (the recording of what was flown is written, exit 130)."""
    raise KeyboardInterrupt


def console_main() -> int:
    """The ``flightsim`` command: :func:`main`, then a quick exit.

    By the end of a run the heap holds the compiled flight code's and python-control's objects,
    and the interpreter's final garbage collections would walk them all after the work is done.
    Frozen (``gc.freeze``), they are left to the process's exit; reference counting and
    ``atexit`` still run, so files and recordings close as before.
    :func:`main` itself leaves the collector alone (tests and scripts call it in-process).
    """
    from flightsim.recording.process import clean_stale_temp_folders  # lazy: only the command cleans up

    one_blas_thread()
    clean_stale_temp_folders()  # what a SIGKILL left behind (its process gone)
    try:
        previous = signal.signal(signal.SIGTERM, _terminate)
    except ValueError:  # not the main thread: leave signals alone
        previous = None
    try:
        return main()
    except KeyboardInterrupt as exc:  # before or after a command ran (its imports, its exit)
        print(interrupted_line(exc), file=sys.stderr)
        return 130
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
        gc.freeze()


if __name__ == "__main__":  # pragma: no cover
    # ``python -m flightsim.cli.main``: run the package's own module, whose error classes are the
    # ones the commands raise (this copy, ``__main__``, has others); ``python -m flightsim`` is better
    from flightsim.cli.main import console_main as _console_main

    sys.exit(_console_main())
