"""The ``flightsim export-jsbsim`` and ``flightsim crosscheck`` subcommands, and ``jsbsim:NAME``
aircraft for ``trim`` and ``linearize``.

    flightsim export-jsbsim f86 -o out/            # out/f86/f86.xml, out/f86/Engines/...
    flightsim crosscheck f86 [--short] [--json] [--png overlay.png]
    flightsim trim jsbsim:X15                      # JSBSim's stock X15: FGTrim, then polished
    flightsim linearize jsbsim:737 --speed-fps 750 --altitude-ft 30000 --states lateral \
        --inputs aileron,rudder --json > plant.json  # a plant file for ``flightsim design``

A ``jsbsim:NAME`` aircraft is one of the installed jsbsim package's stock models
(:mod:`flightsim.jsbsim.stock`): trimmed by :func:`flightsim.jsbsim.stock_trim.trim_stock`,
linearized by :func:`flightsim.jsbsim.stock_linear.linearize_stock`. The condition options
it takes are the speed (``--speed-fps`` or ``--mach``; the X15 defaults to 6,000 ft/s),
the altitude (``--altitude-ft``; the X15 defaults to where 6,000 ft/s gives 200 psf) and
``--gamma-deg``; the others are refused.

``crosscheck`` prints a table (or JSON), writes the trajectory overlay PNG
(``crosscheck_<aircraft>.png`` unless ``--png none``) and exits 1 when a check is
past its tolerance. Bad input prints one line on stderr and exits 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from flightsim.cli.linear_report import print_linear_model, print_modes
from flightsim.output_checks import output_file, output_folder


def register(subparsers) -> None:
    """Add ``export-jsbsim`` and ``crosscheck`` to an argparse subparsers object."""
    # lazy: numba; building the parser must not compile
    from flightsim.jsbsim.export import FLAT_PLANET_RADIUS_FT

    e = subparsers.add_parser("export-jsbsim", help="write an aircraft as a JSBSim model (XML)",
                              description="Write a JSBSim aircraft with the same mass, inertia, "
                                          "geometry, aerodynamics, thrust and actuators, on a flat "
                                          "planet unless --no-planet.")
    e.add_argument("aircraft", help="aircraft name (see 'flightsim aircraft list') or file")
    e.add_argument("-o", "--out", required=True, type=output_folder,
                   help="JSBSim aircraft folder to write into")
    e.add_argument("--name", help="JSBSim model name (default: the aircraft file's stem)")
    e.add_argument("--no-planet", action="store_true", help="leave JSBSim's WGS-84 Earth")
    e.add_argument("--planet-radius-ft", type=float, default=FLAT_PLANET_RADIUS_FT,
                   help=f"radius of the flat planet, ft (default {FLAT_PLANET_RADIUS_FT:g})")
    e.add_argument("--actuators", choices=("exact", "native"), default="exact",
                   help="exact discretization of flightsim's actuators (default) or JSBSim's own "
                        "<actuator> components")
    e.add_argument("--json", action="store_true", help="print the property map as JSON")
    e.set_defaults(func=_cmd_export)

    c = subparsers.add_parser("crosscheck", help="cross-check the equations of motion against JSBSim",
                              description="Forces at random states, trim, linearization and two "
                                          "trajectories, flightsim against the exported JSBSim model.")
    c.add_argument("aircraft", help="aircraft name or file")
    c.add_argument("--short", action="store_true", help="the CI version (5 states, 5 s trajectories)")
    c.add_argument("--json", action="store_true", help="print the report as JSON")
    c.add_argument("--png", type=output_file,
                   help="trajectory overlay PNG (default crosscheck_<aircraft>.png; 'none' "
                                 "for no picture)")
    c.add_argument("--workdir", type=output_folder,
                   help="keep the exported JSBSim models here (default: a temporary folder)")
    c.add_argument("--duration", type=float, help="trajectory length, s")
    c.add_argument("--dt", type=float, help="JSBSim's frame time, s")
    c.add_argument("--states", type=int, help="number of random states of the force check")
    c.add_argument("--seed", type=int, default=0, help="random states' seed (default 0)")
    c.add_argument("--speed-fps", type=float, help="true airspeed of the trim, ft/s (default: [reference])")
    c.add_argument("--altitude-ft", type=float, help="altitude of the trim, ft (default: [reference] or 0)")
    c.add_argument("--gamma-deg", type=float, help="flight-path angle, deg (default: [reference] or 0)")
    c.set_defaults(func=_cmd_crosscheck)


def _fail(msg: str) -> int:
    print(f"flightsim: error: {msg}", file=sys.stderr)
    return 2


def _cmd_export(args) -> int:
    # lazy: numba; building the parser must not compile
    from flightsim.core.model import load_aircraft
    from flightsim.jsbsim.export import export_jsbsim

    ac = load_aircraft(args.aircraft)
    model = export_jsbsim(ac, args.out, args.name, flat_planet=not args.no_planet,
                          planet_radius_ft=args.planet_radius_ft, actuators=args.actuators)
    if args.json:
        print(json.dumps(model.to_dict(), indent=1))
    else:
        print(f"wrote {model.file}")
        print(f"  load with: jsbsim.FGFDMExec(None).load_model_with_paths({model.name!r}, "
              f"{str(model.root)!r}, {str(model.engine_dir)!r}, ...)")
        for name, cp in model.controls.items():
            print(f"  {name:<10} command {' + '.join(cp.commands)}  position {cp.position}")
    return 0


def _cmd_crosscheck(args) -> int:
    # lazy: numba and JSBSim, for this command only
    from flightsim.core.model import load_aircraft
    from flightsim.jsbsim.crosscheck import CrossCheckError, crosscheck

    ac = load_aircraft(args.aircraft)
    png = args.png
    if png is None:
        png = f"crosscheck_{Path(args.aircraft).stem}.png"
    elif png.lower() == "none":
        png = None
    try:
        report = crosscheck(ac, short=args.short, png=png, workdir=args.workdir, duration=args.duration,
                            dt=args.dt, n_states=args.states, seed=args.seed, speed_ft_s=args.speed_fps,
                            altitude_ft=args.altitude_ft, gamma_deg=args.gamma_deg)
    except CrossCheckError as exc:
        return _fail(str(exc))
    except RuntimeError as exc:  # JSBSim's own errors
        return _fail(f"JSBSim: {exc}")
    if args.json:
        print(json.dumps(report.to_dict(), indent=1))
    else:
        print(report.table())
    return 0 if report.passed else 1


def main(argv: list[str] | None = None) -> int:
    """Run these two subcommands alone (``python -m flightsim.cli.jsbsim crosscheck f86``)."""
    # lazy: numba; building the parser must not compile
    from flightsim.core.model import AircraftFileError

    ap = argparse.ArgumentParser(prog="flightsim")
    register(ap.add_subparsers(dest="command", required=True))
    args = ap.parse_args(argv)
    try:
        return int(args.func(args))
    except (AircraftFileError, ValueError) as exc:
        return _fail(str(exc.args[0] if exc.args else exc))


if __name__ == "__main__":
    sys.exit(main())


# ------------------------------------------------------------------------------ jsbsim:NAME aircraft
#: condition options of ``trim``/``linearize`` a stock JSBSim aircraft does not take (steady
#: straight flight only) -> their argparse destination
_REFUSED = {"--eas-kt": "eas_kt", "--bank-deg": "bank_deg", "--turn-rate-dps": "turn_rate_dps",
            "--load-factor": "load_factor", "--fix": "fix", "--with-actuators": "with_actuators",
            "--thesis-approximations": "thesis_approximations", "--form": "form"}


def is_stock(name: str) -> bool:
    """Whether an aircraft argument names a stock JSBSim model (``jsbsim:NAME``)."""
    return isinstance(name, str) and name.lower().startswith("jsbsim:")


def stock_trim(args):
    """``(plant, StockTrim)`` for a ``jsbsim:NAME`` aircraft and the command's condition options.

    Raises
    ------
    ValueError
        A :class:`~flightsim.jsbsim.plant.JSBSimPlantError` for a bad name or condition.
    """
    # lazy: JSBSim, for a jsbsim: aircraft only
    from flightsim.jsbsim.plant import JSBSimPlantError
    from flightsim.jsbsim.stock import parse_name, resolve, stock_plant
    from flightsim.jsbsim.stock_trim import trim_stock

    for opt, dest in _REFUSED.items():
        if getattr(args, dest, None) not in (None, False):
            raise JSBSimPlantError(f"{args.aircraft}: {opt} is not supported for a stock JSBSim aircraft "
                                   "(steady straight flight: --speed-fps/--mach, --altitude-ft, --gamma-deg)")
    if getattr(args, "beta_deg", 0.0):
        raise JSBSimPlantError(f"{args.aircraft}: --beta-deg is not supported for a stock JSBSim aircraft")
    name = resolve(parse_name(args.aircraft))
    speed, mach, alt = args.speed_fps, args.mach, args.altitude_ft
    qbar = None
    if name == "X15":
        if speed is None and mach is None:
            speed = 6000.0
        if alt is None:
            qbar = 200.0
    if speed is None and mach is None:
        raise JSBSimPlantError(f"{args.aircraft}: give the speed (--speed-fps or --mach)")
    if alt is None and qbar is None:
        raise JSBSimPlantError(f"{args.aircraft}: give the altitude (--altitude-ft)")
    gamma = args.gamma_deg if args.gamma_deg is not None else 0.0
    plant = stock_plant(name)
    kw = {"alpha_guess_deg": 15.0} if name == "X15" else {}
    tp = trim_stock(plant, speed, mach=mach, altitude_ft=alt, qbar_psf=qbar, gamma_deg=gamma, **kw)
    return plant, tp


def print_stock_trim(plant, tp) -> None:
    """The trim report of ``flightsim trim``, for a stock JSBSim aircraft."""
    f = tp.flight
    print(f"{plant.params.aircraft.name} trim (JSBSim, {plant.meta['model']}): V {f['V']:.6g} ft/s, "
          f"altitude {f['altitude_ft']:.6g} ft, gamma {f['gamma_deg']:.6g} deg, turn rate 0 deg/s")
    print(f"  alpha {f['alpha_deg']:.6g} deg, beta {f['beta_deg']:.6g} deg, phi {f['phi_deg']:.6g} deg, "
          f"theta {f['theta_deg']:.6g} deg")
    print("  p, q, r 0, 0, 0 rad/s")
    _, u0, _ = plant.start(tp)
    for s, v in zip(plant.params.inputs, u0, strict=True):
        shown = f"{math.degrees(v):.6g} deg" if s.unit == "rad" else f"{v:.6g}"
        print(f"  {s.name:10s} {shown}")
    print(f"  {'pitch trim':10s} {f['pitch_trim']:.6g} (fcs/pitch-trim-cmd-norm)")
    for k, key in (("qbar", "qbar_psf"), ("mach", "mach"), ("thrust", "thrust_lbf")):
        print(f"  {k:10s} {f[key]:.6g}")
    print(f"  largest acceleration residual {f['residual']:.3g}; solved for alpha, phi, pitch trim, "
          f"throttle, aileron, rudder by FGTrim (left {f['fgtrim_residual']:.3g}) and "
          f"{f['polish_iterations']} Newton iterations")


def cmd_stock_trim(args) -> int:
    """``flightsim trim jsbsim:NAME``."""
    plant, tp = stock_trim(args)
    if args.json:
        print(json.dumps({"aircraft": args.aircraft, "plant": plant.to_dict(), **tp.to_dict()}, indent=2))
    else:
        print_stock_trim(plant, tp)
    return 0


def cmd_stock_linearize(args) -> int:
    """``flightsim linearize jsbsim:NAME``: central differences through JSBSim's property tree."""
    # lazy: JSBSim, for a jsbsim: aircraft only
    from flightsim.jsbsim.stock_linear import linearize_stock

    plant, tp = stock_trim(args)

    def names(text):
        return None if text is None else [s.strip() for s in text.split(",") if s.strip()]

    states = args.states if "," not in args.states else names(args.states)
    lm = linearize_stock(plant, tp, states=states, inputs=names(args.inputs), outputs=names(args.outputs),
                         axes=args.axes)
    if args.json:
        d = lm.to_dict()
        d["aircraft"] = args.aircraft
        d["difference_steps"] = lm.steps
        print(json.dumps(d, indent=2, default=float))
        return 0
    print_stock_trim(plant, tp)
    print_linear_model(lm, f"linear model ({lm.axes} axes; JSBSim, central differences)")
    print("difference steps (chosen per column, error estimate):")
    for k, v in lm.steps.items():
        print(f"  {k:10s} step {v['step']:.3g}  error {v['error']:.2g}")
    print_modes(lm)
    return 0
