"""The ``flightsim trim`` and ``flightsim linearize`` subcommands.

    flightsim trim f86 --speed-fps 275 --altitude-ft 0 --gamma-deg -3 [--json]
    flightsim linearize f86 --speed-fps 275 --gamma-deg -3 --states darcy \\
        --inputs throttle,elevator --outputs v_p,theta_w --thesis-approximations --json
    flightsim trim x15 --planet wgs84 --latitude-deg 34.9 --longitude-deg -117.9 --heading-deg 90

``--planet`` picks the Earth model (``flat``, the default; ``round``, a sphere at rest;
``wgs84``, the rotating ellipsoid with J2; or the full names ``round_rotating`` and
``round_nonrotating``); on a planet the trim is steady relative to local NED at the
``--latitude-deg``, ``--longitude-deg`` (default 0, 0) and true ``--heading-deg``
(:mod:`flightsim.analysis.trim`). Latitude and longitude on the flat Earth are refused.

Angles on the command line are in degrees; the JSON output is in internal
units (rad, ft, ft/s) with ``_deg`` copies of the trim angles. ``linearize --json``
prints a plant file (:func:`flightsim.autopilots.plant.plant_from_dict`).
Bad input prints one line on stderr and exits 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np
from flightsim.cli import jsbsim as jsbsim_cli
from flightsim.cli.linear_report import print_linear_model, print_modes


def _add_condition(p: argparse.ArgumentParser) -> None:
    p.add_argument("aircraft", help="aircraft name (see 'flightsim aircraft list'), file, or jsbsim:NAME "
                                    "(one of JSBSim's stock models: X15, 737, ...)")
    speed = p.add_mutually_exclusive_group()
    speed.add_argument("--speed-fps", type=float, help="true airspeed, ft/s (default: the "
                       "aircraft's [reference] speed)")
    speed.add_argument("--mach", type=float, help="Mach number")
    speed.add_argument("--eas-kt", type=float, help="equivalent airspeed, kt")
    p.add_argument("--altitude-ft", type=float, help="altitude, ft (default: [reference] or 0)")
    p.add_argument("--gamma-deg", type=float, help="flight-path angle, deg (default: [reference] or 0)")
    turn = p.add_mutually_exclusive_group()
    turn.add_argument("--bank-deg", type=float, help="bank angle of a steady coordinated turn, deg")
    turn.add_argument("--turn-rate-dps", type=float, help="turn rate of a steady turn, deg/s")
    p.add_argument("--beta-deg", type=float, default=0.0, help="sideslip, deg (default 0)")
    p.add_argument("--load-factor", type=float, help="normal load factor of a symmetric pull-up")
    add_planet_arguments(p)
    p.add_argument("--fix", action="append", metavar="CONTROL=VALUE",
                   help="hold a control instead of trimming it (deg for surfaces, 0..1 throttles)")
    p.add_argument("--no-envelope", action="store_true", help="accept a trim outside the envelope")
    p.add_argument("--json", action="store_true", help="print JSON")


def add_planet_arguments(p: argparse.ArgumentParser) -> None:
    """``--planet``, ``--latitude-deg``, ``--longitude-deg``, ``--heading-deg`` (trim, linearize, fly)."""
    g = p.add_argument_group("planet")
    g.add_argument("--planet", default=None, metavar="PLANET",
                   help="Earth model: flat (default), round (sphere at rest), wgs84 (rotating "
                        "ellipsoid, J2), round_rotating, round_nonrotating")
    g.add_argument("--latitude-deg", type=float, help="geodetic latitude on a planet, deg (default 0)")
    g.add_argument("--longitude-deg", type=float, help="longitude on a planet, deg (default 0)")
    g.add_argument("--heading-deg", type=float, help="true heading, deg (default 0: north)")


def planet_choice(args) -> tuple[str, dict]:
    """``(planet name, condition keywords)`` from :func:`add_planet_arguments`'s options
    (:func:`flightsim.analysis.condition.planet_location`; ValueError, one line, when bad)."""
    # lazy: numba; building the parser must not compile
    from flightsim.analysis.condition import planet_location

    return planet_location(getattr(args, "planet", None), getattr(args, "latitude_deg", None),
                           getattr(args, "longitude_deg", None), getattr(args, "heading_deg", None))


def register(subparsers) -> None:
    """Add the ``trim`` and ``linearize`` subcommands to an argparse subparsers object."""
    p = subparsers.add_parser("trim", help="trim an aircraft at a flight condition",
                              description="Solve for the controls and attitude of a steady flight "
                                          "condition (straight, climbing, turning, sideslipping, "
                                          "or a pull-up).")
    _add_condition(p)
    p.set_defaults(func=_cmd_trim)
    q = subparsers.add_parser("linearize", help="linearize about a trim: named A, B, C, D and modes",
                              description="Trim, then linearize the nonlinear model exactly "
                                          "(complex step) in named flight-mechanics coordinates.")
    _add_condition(q)
    q.add_argument("--states", default="full",
                   help="a named set (full, full_uvw, longitudinal, lateral, darcy, parashar, hess) "
                        "or a comma-separated list of state names")
    q.add_argument("--inputs", help="comma-separated control names (default: all)")
    q.add_argument("--outputs", help="comma-separated output names (default: the states)")
    q.add_argument("--axes", choices=("body", "stability"), help="axes of the rate states p, r")
    q.add_argument("--with-actuators", action="store_true",
                   help="include actuator, engine and sensor states")
    q.add_argument("--thesis-approximations", action="store_true",
                   help="apply the source document's approximations (parashar and darcy forms)")
    q.add_argument("--form", choices=("darcy", "parashar"),
                   help="print the model in the seed document's own form beside its printed "
                        "values: darcy (K coefficients, a-bar_ij), parashar (Table 4.1, sec 4.1 "
                        "A and B); implies that state set, its inputs and --thesis-approximations")
    q.set_defaults(func=_cmd_linearize)


class _BadInput(ValueError):
    pass


def _condition(args, params):
    # lazy: numba; building the parser must not compile
    from flightsim.analysis.flight_condition import FlightCondition

    ref = params.aircraft.reference
    speed = args.speed_fps
    if speed is None and args.mach is None and args.eas_kt is None:
        if "speed" not in ref:
            raise _BadInput(f"{params.aircraft.path}: no [reference] speed; give --speed-fps, --mach "
                            f"or --eas-kt")
        speed = ref["speed"].value
    alt = args.altitude_ft if args.altitude_ft is not None else (
        ref["altitude"].value if "altitude" in ref else 0.0)
    gamma = args.gamma_deg if args.gamma_deg is not None else (
        math.degrees(ref["gamma"].value) if "gamma" in ref else 0.0)
    _, where = planet_choice(args)
    return FlightCondition(speed_ft_s=speed, mach=args.mach, eas_kt=args.eas_kt, altitude_ft=alt,
                           gamma_deg=gamma, bank_deg=args.bank_deg,
                           turn_rate_deg_s=args.turn_rate_dps, beta_deg=args.beta_deg,
                           load_factor=args.load_factor, **where)


def _fixed(args, params) -> dict[str, float]:
    # lazy: the shared check of a control's value against its limits
    from flightsim.cli.simulate import CliError, control_value

    out = {}
    for item in args.fix or []:
        if "=" not in item:
            raise _BadInput(f"--fix {item!r}: expected CONTROL=VALUE")
        k, v = (s.strip() for s in item.split("=", 1))
        try:
            val = float(v)
        except ValueError:
            raise _BadInput(f"--fix {item!r}: {v!r} is not a number") from None
        try:
            out[k] = control_value("--fix", item, k, val, params.aircraft)
        except CliError as exc:
            raise _BadInput(str(exc)) from None
    return out


def _check_condition_args(args) -> None:
    """The numbers of a flight condition are finite (before anything loads)."""
    for opt in ("speed_fps", "mach", "eas_kt", "altitude_ft", "gamma_deg", "bank_deg", "turn_rate_dps",
                "beta_deg", "load_factor"):
        v = getattr(args, opt, None)
        if v is not None and not math.isfinite(v):
            raise _BadInput(f"--{opt.replace('_', '-')}: expected a finite number, found {v!r}")
    for opt in ("speed_fps", "mach", "eas_kt"):
        v = getattr(args, opt, None)
        if v is not None and not v > 0:
            raise _BadInput(f"--{opt.replace('_', '-')}: expected a positive speed, found {v:g}")


def _trim(args):
    # lazy: numba; building the parser must not compile
    from flightsim.analysis.trim import trim
    from flightsim.core.model import load_aircraft
    from flightsim.core.params import Environment, build

    _check_condition_args(args)
    planet, _ = planet_choice(args)
    params = build(load_aircraft(args.aircraft), Environment(planet=planet))
    return trim(params, _condition(args, params), fixed_controls=_fixed(args, params),
                check_envelope=not args.no_envelope)


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, complex):
        return [o.real, o.imag]
    raise TypeError(f"not JSON serializable: {type(o).__name__}")


def _run(func, args) -> int:
    # lazy: numba; building the parser must not compile
    from flightsim.core.model import AircraftFileError

    try:
        return func(args)
    except (ValueError, KeyError, AircraftFileError) as exc:
        msg = exc.args[0] if exc.args else str(exc)
        print(f"flightsim {args.command_name}: error: {msg}", file=sys.stderr)
        return 2


def _print_trim(tp) -> None:
    f = tp.flight
    print(f"{tp.params.aircraft.name} trim: V {f['V']:.6g} ft/s, altitude {f['altitude']:.6g} ft, "
          f"gamma {math.degrees(f['gamma']):.6g} deg, turn rate {math.degrees(f['turn_rate']):.6g} deg/s")
    print(f"  alpha {math.degrees(f['alpha']):.6g} deg, beta {math.degrees(f['beta']):.6g} deg, "
          f"phi {math.degrees(f['phi']):.6g} deg, theta {math.degrees(f['theta']):.6g} deg")
    if "latitude" in f:
        print(f"  on planet {tp.params.env.planet_name} at latitude {math.degrees(f['latitude']):.6g} "
              f"deg, longitude {math.degrees(f['longitude']):.6g} deg, true heading "
              f"{math.degrees(f['psi']):.6g} deg; local gravitation {tp.output('g_local'):.6g} ft/s^2")
        print(f"  p, q, r {f['p']:.6g}, {f['q']:.6g}, {f['r']:.6g} rad/s (relative to inertial space: "
              f"the turn plus the Earth rate and the transport rate)")
    else:
        print(f"  p, q, r {f['p']:.6g}, {f['q']:.6g}, {f['r']:.6g} rad/s")
    for s in tp.params.inputs:
        v = tp.controls[s.name]
        shown = f"{math.degrees(v):.6g} deg" if s.unit == "rad" else f"{v:.6g}"
        print(f"  {s.name:10s} {shown}")
    for k in ("qbar", "mach", "nz", "thrust", "CL", "CD", "CX", "CZ"):
        if k in tp.params.output_indices:
            print(f"  {k:10s} {tp.output(k):.6g}")
    print(f"  largest acceleration residual {tp.max_acceleration_residual:.3g}; solved for "
          f"{', '.join(tp.free)} in {tp.iterations} iterations")


def _no_planet_for_stock(args) -> None:
    """Planet options have no effect on a ``jsbsim:NAME`` model (JSBSim flies its own Earth)."""
    for opt in ("planet", "latitude_deg", "longitude_deg", "heading_deg"):
        if getattr(args, opt, None) is not None:
            raise _BadInput(f"--{opt.replace('_', '-')}: has no effect on {args.aircraft} (a stock "
                            f"JSBSim model flies on JSBSim's own Earth)")


def _cmd_trim(args) -> int:
    args.command_name = "trim"

    def go(a):
        if jsbsim_cli.is_stock(a.aircraft):  # a stock JSBSim model (jsbsim:NAME)
            _no_planet_for_stock(a)
            return jsbsim_cli.cmd_stock_trim(a)
        tp = _trim(a)
        if a.json:
            print(json.dumps(tp.to_dict(), indent=2, default=_json_default))
        else:
            _print_trim(tp)
        return 0

    return _run(go, args)


def _names(text: str | None) -> list[str] | None:
    if text is None:
        return None
    return [s.strip() for s in text.split(",") if s.strip()]


def _cmd_linearize(args) -> int:
    args.command_name = "linearize"

    def go(a):
        # lazy: python-control, for linearize only
        from flightsim.analysis.coordinate_map import STATE_SETS
        from flightsim.analysis.linearize import linearize

        if jsbsim_cli.is_stock(a.aircraft):  # a stock JSBSim model (jsbsim:NAME)
            _no_planet_for_stock(a)
            return jsbsim_cli.cmd_stock_linearize(a)
        planet, _ = planet_choice(a)
        if planet != "flat" and (a.form or a.thesis_approximations):
            flag = "--form" if a.form else "--thesis-approximations"
            raise _BadInput(f"{flag}: the seed documents' forms are of the flat Earth; they have "
                            f"no meaning with --planet {a.planet}")
        if a.form:
            a.states = a.form
            a.inputs = a.inputs or {"darcy": "throttle,elevator", "parashar": "aileron,rudder"}[a.form]
            a.thesis_approximations = True
        tp = _trim(a)
        states = a.states if a.states in STATE_SETS else _names(a.states)
        lm = linearize(tp, states=states, inputs=_names(a.inputs), outputs=_names(a.outputs),
                       axes=a.axes, with_actuators=a.with_actuators,
                       thesis_approximations=a.thesis_approximations)
        errata = _errata(a, lm) if planet == "flat" else []  # the seeds' numbers are flat-Earth
        form = None
        if a.form:
            # lazy: the seed forms read the design library's data, for --form only
            from flightsim.analysis.seed_forms import SeedFormError, seed_form

            try:
                form = seed_form(a.form, lm, tp.params.aircraft, Path(a.aircraft).stem.lower())
            except SeedFormError as exc:
                raise _BadInput(str(exc)) from None
        if a.json:
            d = lm.to_dict()
            if form is not None:
                d["seed_form"] = form.to_dict()
            d["errata"] = [e.to_dict() for e in errata]
            print(json.dumps(d, indent=2, default=_json_default))
            return 0
        _print_trim(tp)
        approx = f", {', '.join(lm.approximations)} approximations" if lm.approximations else ""
        print_linear_model(lm, f"linear model ({lm.axes} axes{approx})")
        print_modes(lm)
        if form is not None:
            print(form.summary())
        for e in errata:
            print(e.line())
        return 0

    return _run(go, args)


def _errata(a, lm) -> list:
    """The seed errata this linearization reproduces (context ``linearize AIRCRAFT STATES``)."""
    # lazy: the errata file, for linearize only
    from flightsim.autopilots.errata import checked, for_context

    name = Path(a.aircraft).stem.lower()
    found = for_context(f"linearize {name} {a.states}")
    return checked(found, list(lm.states), list(lm.inputs), {"A": lm.A, "B": lm.B})
