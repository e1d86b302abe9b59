"""``flightsim identify``: aircraft-file derivatives from a published linear model."""

from __future__ import annotations

import json
import sys
import tomllib
from pathlib import Path

from flightsim.analysis.aircraft_writer import apply_identification, read_header, write_aircraft
from flightsim.analysis.identify import identify
from flightsim.analysis.linear_source import FlightPoint, IdentificationError, MassGeometry, source_from_plant
from flightsim.core.model import AircraftFileError, load_aircraft, resolve_aircraft_path
from flightsim.core.units import DEG
from flightsim.output_checks import output_file


def register(subparsers) -> None:
    """Add the ``identify`` subcommand to an argparse subparsers object."""
    p = subparsers.add_parser(
        "identify", help="aircraft-file derivatives from a published linear model",
        description="Trim a base aircraft at the source's condition, identify the non-dimensional "
                    "derivatives that reproduce the source's state space, print them and the "
                    "checks, and optionally write the base aircraft with them.")
    p.add_argument("plant", help="state-space plant file (states, inputs, outputs, A, B, C, D)")
    p.add_argument("--aircraft", required=True, help="base aircraft (mass, geometry, controls, "
                                                     "longitudinal aerodynamics, engine)")
    sp = p.add_mutually_exclusive_group(required=True)
    sp.add_argument("--mach", type=float)
    sp.add_argument("--speed-fps", type=float)
    p.add_argument("--altitude-ft", type=float, required=True)
    p.add_argument("--gamma-deg", type=float, default=0.0)
    p.add_argument("--axes", choices=("stability", "body"), default="stability",
                   help="frame of the source's p, r and moments")
    p.add_argument("--moments", choices=("primed", "unprimed"), default="primed")
    p.add_argument("--map", action="append", default=[], metavar="SOURCE=CONTROL",
                   help="source input name -> aircraft control name (repeatable, or comma-separated)")
    p.add_argument("--default-unit", choices=("rad", "deg"), default="rad",
                   help="unit of angles without a unit suffix in their name")
    p.add_argument("--side-force-from", choices=("dynamics", "ay"), default="dynamics")
    p.add_argument("--out", type=output_file,
                   help="write the aircraft with the identified derivatives here")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=_cmd_identify)


def _cmd_identify(args) -> int:
    # lazy: python-control, for plant files only; the trim, which building the parser must not import
    from flightsim.analysis.flight_condition import FlightCondition
    from flightsim.analysis.trim import TrimError, trim
    from flightsim.autopilots.plant import PlantFileError

    try:
        cmap = {}
        for item in args.map:
            for pair in filter(None, item.split(",")):
                if "=" not in pair:
                    raise IdentificationError(f"--map {pair!r}: expected SOURCE=CONTROL")
                a, b = pair.split("=", 1)
                cmap[a.strip()] = b.strip()
        du = args.default_unit
        units = {"angle": du, "angular rate": f"{du}/s", "control": du}
        src = source_from_plant(args.plant, axes=args.axes, moments=args.moments, control_map=cmap,
                                default_units=units)
        path = resolve_aircraft_path(args.aircraft)
        ac = load_aircraft(path)
        cond = FlightCondition(mach=args.mach, speed_ft_s=args.speed_fps,
                               altitude_ft=args.altitude_ft, gamma_deg=args.gamma_deg)
        tp = trim(ac, cond)
        ident = identify(src, FlightPoint.from_trim(tp), MassGeometry.from_aircraft(ac),
                         side_force_from=args.side_force_from)
        if args.out:
            data = tomllib.loads(Path(path).read_text())
            write_aircraft(args.out, apply_identification(data, ident), header=read_header(path))
    except (IdentificationError, AircraftFileError, PlantFileError, TrimError, ValueError,
            OSError) as exc:
        print(f"flightsim identify: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(ident.to_dict(), indent=2))
        return 0
    pt = ident.point
    print(f"{src.label}: {src.axes} axes, {src.moments} moments; trim alpha0 = "
          f"{pt.alpha / DEG:.4f} deg, V = {pt.V:.2f} ft/s, qbar = {pt.qbar:.2f} psf")
    for coef, dd in ident.terms.items():
        print(f"  {coef}: " + ", ".join(f"{v} = {x:.6g}" for v, x in dd.items()))
    for c in ident.checks:
        if c.source == 0.0 and c.model == 0.0:
            continue
        flag = "" if c.relative_error <= 0.01 else "   <-- differs"
        print(f"  check {c.what}: source {c.source:.6g}, model {c.model:.6g} ({c.note}){flag}")
    if args.out:
        print(f"wrote {args.out}")
    return 0
