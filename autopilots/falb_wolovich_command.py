"""``flightsim design falb-wolovich``: its options, their parsing, and the run.

The command-line face of :func:`flightsim.autopilots.falb_wolovich.design`: repeated
``OUTPUT=VALUE`` options become the mappings it takes.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

from flightsim.autopilots.decouplability import DecouplingInputError
from flightsim.autopilots.falb_wolovich import design
from flightsim.autopilots.falb_wolovich_result import FalbWolovichDesign
from flightsim.autopilots.subspaces import DEFAULT_RTOL


def _split_spec(spec: str, option: str) -> tuple[str, str]:
    name, sep, value = spec.partition("=")
    if not sep or not name.strip() or not value.strip():
        raise DecouplingInputError(f"{option} expects OUTPUT=VALUE, got {spec!r}")
    return name.strip(), value.strip()


def parse_poles(specs: Sequence[str] | None) -> dict[str, list[complex]] | None:
    """Parse repeated ``--poles OUTPUT=ROOT,ROOT,...`` (roots like ``-0.346+3.14j``).

    Parameters
    ----------
    specs : sequence of str or None

    Returns
    -------
    dict or None
        None when no spec was given.
    """
    if not specs:
        return None
    out: dict[str, list[complex]] = {}
    for spec in specs:
        name, value = _split_spec(spec, "--poles")
        if name in out:
            raise DecouplingInputError(f"--poles given twice for output {name!r}")
        try:
            out[name] = [complex(v.strip().replace(" ", "")) for v in value.split(",")]
        except ValueError:
            raise DecouplingInputError(
                f"--poles {spec!r}: roots must be numbers like -0.693 or -0.346+3.14j"
            ) from None
    return out


def parse_psi(specs: Sequence[str] | None) -> dict[str, list[float]]:
    """Parse repeated ``--psi OUTPUT=C0,C1,...`` (coefficients, descending powers of s)."""
    out: dict[str, list[float]] = {}
    for spec in specs or []:
        name, value = _split_spec(spec, "--psi")
        if name in out:
            raise DecouplingInputError(f"--psi given twice for output {name!r}")
        try:
            out[name] = [float(v) for v in value.split(",")]
        except ValueError:
            raise DecouplingInputError(
                f"--psi {spec!r}: coefficients must be real numbers like 1,0.7276,0.0239778"
            ) from None
    return out


def parse_values(specs: Sequence[str] | None, option: str) -> dict[str, float]:
    """Parse repeated ``OPTION OUTPUT=VALUE`` into a dict of floats."""
    out: dict[str, float] = {}
    for spec in specs or []:
        name, value = _split_spec(spec, option)
        if name in out:
            raise DecouplingInputError(f"{option} given twice for output {name!r}")
        try:
            out[name] = float(value)
        except ValueError:
            raise DecouplingInputError(f"{option} {spec!r}: VALUE must be a number") from None
    return out


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``flightsim design falb-wolovich`` options to ``parser``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
    """
    parser.add_argument(
        "--poles", action="append", metavar="OUTPUT=ROOT,ROOT,...",
        help="closed-loop roots of one output's channel (repeat per output; complex as "
        "-0.346+3.14j, conjugates both given); none: integrator-decoupling law",
    )
    parser.add_argument(
        "--psi", action="append", metavar="OUTPUT=C0,C1,...",
        help="the channel denominator as coefficients in descending powers of s, instead of "
        "--poles for that output",
    )
    parser.add_argument(
        "--gain", action="append", metavar="OUTPUT=VALUE",
        help="numerator constant lambda of the channel lambda*alpha(s)/psi(s) (default 1)",
    )
    parser.add_argument(
        "--dc-gain", action="append", metavar="OUTPUT=VALUE",
        help="steady-state gain of the channel (sets lambda = VALUE*psi(0)/alpha(0))",
    )
    parser.add_argument("--png", metavar="DIR",
                        help="write step, magnitude and sigma(S), sigma(T) plots to DIR")
    parser.add_argument("--sigma", type=float, default=0.0,
                        help="disk-margin skew (0 balanced, as MATLAB's diskmargin; default 0)")
    parser.add_argument(
        "--allow-unstable", action="store_true",
        help="design even if the closed loop cannot be stable (unstable fixed mode, or "
        "cancelling a right-half-plane channel zero)",
    )
    parser.add_argument(
        "--rtol", type=float, default=DEFAULT_RTOL,
        help=f"relative tolerance of the SVD rank decisions (default {DEFAULT_RTOL:g})",
    )


def run(plant: Any, args: argparse.Namespace) -> FalbWolovichDesign:
    """Run the design the parsed options ask for (and write plots with ``--png``).

    Parameters
    ----------
    plant : flightsim.autopilots.plant.Plant
        The plant (or anything :func:`design` accepts).
    args : argparse.Namespace
        Options added by :func:`add_arguments`.

    Returns
    -------
    FalbWolovichDesign
    """
    res = design(
        plant,
        parse_poles(getattr(args, "poles", None)),
        parse_values(getattr(args, "gain", None), "--gain"),
        parse_values(getattr(args, "dc_gain", None), "--dc-gain"),
        psi=parse_psi(getattr(args, "psi", None)) or None,
        rtol=getattr(args, "rtol", DEFAULT_RTOL),
        allow_unstable=getattr(args, "allow_unstable", False),
    )
    res.margin_sigma = float(getattr(args, "sigma", 0.0) or 0.0)
    if getattr(args, "png", None):
        res.write_pngs(args.png)
    return res
