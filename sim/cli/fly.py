"""``flightsim fly NAME`` and ``flightsim validate [NAMES]``: scenarios from the command line.

``fly`` runs one scenario (a module of :mod:`flightsim.scenarios`, or a
scenario script given by path), prints its header, metrics table and further
tables (or ``--json``), writes its PNGs (``--png DIR``) and its Rerun
recording (``--rrd PATH``; by default ``runs/<name>-<UTC time>.rrd``;
``--no-rrd`` for none, ``--spawn`` / ``--connect`` to watch it), and exits 0
when it passed, 1 when it did not. Options a scenario defines itself come
after its name. Without a name it lists the scenarios.
``--planet flat|round|wgs84 [--latitude-deg L --longitude-deg M --heading-deg H]``, after the
name, flies a scenario that supports it (``flies_on_planets``) on that planet: its condition is
trimmed there and its design redone from the linearization there
(:mod:`flightsim.scenario.planet`); a scenario that does not, or a latitude, longitude or
heading on the flat Earth, is refused (exit 2).

``validate`` runs scenarios headless (no recording, no viewer), prints every
metrics table and a verdict per scenario, writes JUnit XML (``--junit
FILE``) and JSON (``--json`` to stdout, ``--json FILE`` to a file), and exits
non-zero when any scenario failed. ``validate --campaign [NAMES] [-n N]`` judges each scenario's
robustness requirements on an N-sample campaign instead (:mod:`flightsim.campaign.requirements`;
JUnit: a test case per requirement). Long work shows progress on a terminal and
stays quiet otherwise (not a TTY, or ``CI=true``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from flightsim.cli.trim import add_planet_arguments
from flightsim.output_checks import output_file, output_folder
from flightsim.scenario import base as sc
from flightsim.scenario import discovery, reports


def _scenario_names() -> list[str]:
    return [m.replace("_", "-") for m in discovery.scenario_modules()]


def _list() -> int:
    scenarios = discovery.discover()
    if not scenarios:
        print("no scenarios found")
        return 0
    w = max(len(n) for n in scenarios)
    for name, s in scenarios.items():
        print(f"{name:<{w}}  {s.title}")
    return 0


def _cmd_fly(args: argparse.Namespace) -> int:
    if not args.name:
        return _list()
    if "--sample" in args.args:  # one campaign sample, re-flown alone
        # lazy: the campaign package (numba, pyarrow) only for this form
        from flightsim.cli import campaign

        return campaign.refly(args.name, args.args)
    scenario = discovery.get(args.name, allow_script=True)  # the user's own path: it may be a script
    parser = argparse.ArgumentParser(prog=f"flightsim fly {scenario.name}", description=scenario.title)
    sc.add_run_arguments(parser)
    scenario.add_arguments(parser)
    add_planet_arguments(parser)
    try:
        own = parser.parse_args(args.args)
    except SystemExit as exc:  # --help, or bad scenario options (argparse printed why)
        return 0 if exc.code == 0 else 2
    bad = _planet_refusal(scenario, own)
    if bad:
        print(f"flightsim fly: error: {bad}", file=sys.stderr)
        return 2
    # options given before the name (``flightsim fly --quick NAME``) count too
    defaults = sc.add_run_arguments_namespace()
    for k, v in vars(args).items():
        if k in vars(defaults) and v != getattr(defaults, k):
            setattr(own, k, v)
    return sc.run_and_report(scenario, own)


def _planet_refusal(scenario, own: argparse.Namespace) -> str | None:
    """Why the planet options cannot be flown (None when they can, or none were given)."""
    # lazy: the planet options' checks load the planet table
    from flightsim.scenario.planet import OPTIONS, Where, WhereError

    given = [k for k in OPTIONS if getattr(own, k, None) is not None]
    if not given:
        return None
    try:
        where = Where(**{k: getattr(own, k) for k in given})
    except WhereError as exc:
        return str(exc)
    if where.flat and where.heading_deg is not None:
        return ("--heading-deg: has no effect on the flat Earth (--planet flat, the default); "
                "give --planet round or wgs84")
    if not where.flat and not getattr(scenario, "flies_on_planets", False):
        return (f"--planet {own.planet}: scenario {scenario.name} flies on the flat Earth only "
                f"(its design is set up there)")
    if not where.flat and getattr(own, "plant", None) == "jsbsim":
        return (f"--planet {own.planet} with --plant jsbsim: the JSBSim export flies on a flat "
                f"planet; fly the planet on the nonlinear plant")
    return None


def _cmd_validate(args: argparse.Namespace) -> int:
    if args.campaign:  # robustness requirements on campaigns
        # lazy: the campaign package (numba, dask, pyarrow) only for this form
        from flightsim.cli import campaign

        return campaign.validate_campaigns(args)
    progress = sc.Progress()
    results = reports.validate(args.names or None, quick=args.quick, progress=progress,
                          png_dir=Path(args.png) if args.png else None)
    progress.done()
    to_stdout_json = args.json == "-"
    text = reports.summary_table(results)
    print(text, file=sys.stderr if to_stdout_json else sys.stdout)
    data = reports.results_json(results)
    if args.json is not None:
        s = json.dumps(data, indent=2)
        if to_stdout_json:
            print(s)
        else:
            Path(args.json).write_text(s + "\n")
    if args.junit:
        Path(args.junit).write_text(reports.junit_xml(results))
    return 0 if data["passed"] else 1


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``fly`` and ``validate`` to a ``flightsim`` subparsers object."""
    names = _scenario_names()
    epilog = ("scenarios: " + ", ".join(names)) if names else None
    p = subparsers.add_parser(
        "fly", help="fly a scenario: design, nonlinear flight, metrics, PNGs, recording",
        description="Fly a scenario and print its metrics; exit 0 when it passed, 1 when not. "
                    "Options a scenario defines itself, and the planet options (--planet "
                    "flat|round|wgs84, --latitude-deg, --longitude-deg, --heading-deg; for "
                    "scenarios that fly on planets), go after its name "
                    "(flightsim fly NAME --help lists them).", epilog=epilog)
    p.add_argument("name", nargs="?", help="scenario name (or a scenario .py file); none: list them")
    sc.add_run_arguments(p)
    p.add_argument("args", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)
    p.set_defaults(func=_cmd_fly)

    v = subparsers.add_parser(
        "validate", help="run scenarios headless and judge them (table, JSON, JUnit)",
        description="Run scenarios without a viewer; print their metrics with pass or fail; "
                    "exit non-zero when any failed.", epilog=epilog)
    v.add_argument("names", nargs="*", metavar="NAME", help="scenarios (default: all)")
    v.add_argument("--quick", action="store_true", help="their short forms (for CI)")
    v.add_argument("--json", nargs="?", const="-", metavar="FILE", type=output_file,
                   help="write the results as JSON to FILE (no FILE: to stdout, the table to stderr)")
    v.add_argument("--junit", metavar="FILE", type=output_file,
                   help="write JUnit XML to FILE")
    v.add_argument("--png", metavar="DIR", type=output_folder,
                   help="write each scenario's PNGs under DIR/<name>")
    c = v.add_argument_group("robustness campaigns (--campaign)")
    c.add_argument("--campaign", action="store_true",
                   help="judge each scenario's robustness requirements (e.g. P(interaction <= 2 %%) >= 0.95 "
                        "on the lower Clopper-Pearson bound) on an N-sample campaign with its default "
                        "dispersions, instead of its nominal flights")
    c.add_argument("-n", type=int, default=100, help="samples per campaign (default 100: a CI size)")
    c.add_argument("--seed", type=int, default=0, help="campaign seed (default 0)")
    c.add_argument("--workers", type=int, default=2, help="local cluster processes (default 2)")
    c.add_argument("--scheduler", metavar="ADDRESS", help="a running Dask scheduler, tcp://HOST:PORT")
    c.add_argument("--out", metavar="DIR", type=output_folder,
                   help="campaign folders under DIR/<name> (default runs/validate-campaign)")
    v.set_defaults(func=_cmd_validate)
