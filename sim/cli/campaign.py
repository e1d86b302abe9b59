"""``flightsim campaign NAME``: a scenario's designed law on N dispersed aircraft, on Dask.

``flightsim campaign NAME [--dispersions FILE] [-n N] [--seed S] [--workers K]
[--scheduler ADDRESS] [--out DIR] [--resume] [--json] [--chunk C] [--no-png] [--record-worst M]``

Prints the pass probability with its 95 % Clopper-Pearson interval, each metric's
distribution, the worst samples and what drives the failures; writes ``samples.parquet``,
``summary.json`` and PNGs to ``--out`` (default ``runs/campaign-NAME``). Exit 0 when every
sample passed, 1 when some did not, 2 on bad input (a dispersion file that fails its checks).
A scenario on a stock JSBSim plant (``jsbsim-*``) flies on JSBSim
(:mod:`flightsim.campaign.jsbsim_flights`, through the same ``prepare``).

:func:`refly` is ``flightsim fly NAME --seed S --sample K [--dispersions FILE]``: one sample
flown alone, the same bits as its row.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from flightsim.cli.simulate import CliError


def _case(name: str):
    # lazy: scenarios import numba and python-control
    from flightsim.scenario import discovery

    scenario = discovery.get(name)
    make = getattr(scenario, "campaign_case", None)
    if make is None:
        raise CliError(f"scenario {scenario.name} has no campaign_case(): it cannot run a campaign yet")
    return make(None)


def _load(case, path):
    # lazy: the campaign package imports numba
    from flightsim.campaign import dispersions as dp

    path = path or case.default_dispersions
    if path is None:
        raise CliError(f"{case.scenario}: no default dispersion file; give --dispersions FILE")
    try:
        return dp.load(path, case)
    except dp.DispersionError as exc:
        raise CliError(str(exc)) from None


def _chunk(prep) -> int:
    """The default samples per Dask task: the kernel's, or the prepared case's own (a JSBSim case
    flies its samples one by one from Python: smaller chunks keep every worker busy)."""
    # lazy: the campaign package imports numba
    from flightsim.campaign import engine

    return int(getattr(prep, "chunk_default", engine.CHUNK_DEFAULT))


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return v


def _cmd_campaign(args: argparse.Namespace) -> int:
    # lazy: numba, dask, pyarrow
    from flightsim.campaign import engine, report
    from flightsim.campaign.sample import prepare

    case = _case(args.name)
    disp = _load(case, args.dispersions)
    prep = prepare(case)
    out = Path(args.out or f"runs/campaign-{case.scenario}")
    try:
        r = engine.run(prep, disp, args.n, args.seed, out, workers=args.workers, scheduler=args.scheduler,
                       resume=args.resume, chunk=args.chunk or _chunk(prep))
    except engine.CampaignError as exc:
        raise CliError(str(exc)) from None
    except KeyboardInterrupt as exc:  # the finished chunks stay; one line says how to complete them
        kept = getattr(exc, "chunks_kept", None)
        if kept is None:
            raise
        print(f"flightsim: interrupted; {kept} of {exc.chunks_total} chunks kept in {out / 'chunks'}; "
              "the same command with --resume completes the campaign", file=sys.stderr)
        return 130
    summary = report.analyse(r.table, case, disp)
    summary.update({"seed": args.seed, "dispersions": str(disp.path), "wall_s": r.wall_s,
                    "workers": r.workers, "scheduler": r.scheduler, "chunks_flown": r.chunks_flown,
                    "chunks_resumed": r.chunks_resumed, "worker_kernel_compiles": r.worker_compiles,
                    "steps_per_sample": prep.steps_per_sample})
    if not args.no_png:
        summary["pngs"] = report.pngs(summary, case, disp, out)
    if args.record_worst:
        try:
            summary["recording"] = record_worst(prep, disp, args.seed, summary, out, args.record_worst)
        except Exception as exc:  # noqa: BLE001 (the statistics stand without the recording)
            summary["recording_error"] = f"{type(exc).__name__}: {exc}"
    report.write(summary, out)
    if args.json:
        print(json.dumps(report._jsonable(summary), indent=2))
    else:
        print(report.text(summary, case))
        print(f"\n{summary['n']} samples ({r.chunks_flown} chunks flown, {r.chunks_resumed} resumed) "
              f"in {r.wall_s:.1f} s on {r.scheduler}; table {r.table}")
        for p in summary.get("pngs", []):
            print(f"png: {p}")
        if "recording" in summary:
            print(f"recordings: {', '.join(summary['recording'])}")
        if "recording_error" in summary:
            print(f"recording not written: {summary['recording_error']}", file=sys.stderr)
    return 0 if summary["passed"] == summary["n"] else 1


def validate_campaigns(args: argparse.Namespace) -> int:
    """``flightsim validate --campaign [NAMES] [-n N] ...``: each scenario's robustness
    requirements judged on an N-sample campaign with its default dispersions; a table, JSON and
    JUnit (a test case per requirement). Exit 0 when none failed, 1 when one did."""
    # lazy: numba, dask, pyarrow
    from flightsim.campaign import engine
    from flightsim.campaign import requirements as rq
    from flightsim.campaign.sample import prepare
    from flightsim.scenario import discovery as sc

    if args.n < 1:
        raise CliError(f"-n: expected a positive number of samples, got {args.n}")
    if args.names:
        names = [sc.get(n).name for n in args.names]
    else:
        names = [s.name for s in sc.discover().values() if getattr(s, "campaign_case", None) is not None]
    base = Path(args.out or "runs/validate-campaign")
    by_scenario, errors, times, data = {}, {}, {}, {}
    for name in names:
        case = _case(name)
        disp = _load(case, None)
        prep = prepare(case)
        try:
            r = engine.run(prep, disp, args.n, args.seed, base / name, workers=args.workers,
                           scheduler=args.scheduler, chunk=_chunk(prep))
        except (engine.CampaignError, OSError) as exc:
            errors[name] = f"{type(exc).__name__}: {exc}"
            continue
        times[name] = r.wall_s
        by_scenario[name] = rq.check(r.table, case)
        data[name] = {"n": args.n, "seed": args.seed, "dispersions": str(disp.path), "table": str(r.table),
                      "wall_s": r.wall_s, "requirements": [x.to_dict() for x in by_scenario[name]]}
    results = [x for rs in by_scenario.values() for x in rs]
    failed = bool(errors) or any(x.verdict == "fail" for x in results)
    to_stdout_json = args.json == "-"
    text = rq.table_text(results) + "".join(f"\n{n}  ERROR  {e}" for n, e in errors.items())
    print(text, file=sys.stderr if to_stdout_json else sys.stdout)
    if args.json is not None:
        s = json.dumps({"passed": not failed, "campaigns": data, "errors": errors}, indent=2)
        if to_stdout_json:
            print(s)
        else:
            Path(args.json).write_text(s + "\n")
    if args.junit:
        Path(args.junit).write_text(rq.junit_xml(by_scenario, errors, times))
    return 1 if failed else 0


def record_worst(prep, disp, seed: int, summary: dict, out: Path, m: int) -> list[str]:
    """Re-fly the ``m`` worst samples with logging into ``out/worst/sample-K-LEG.rrd``."""
    # lazy: the recording imports rerun
    from flightsim.campaign.flights import write_flights

    (out / "worst").mkdir(parents=True, exist_ok=True)
    return write_flights(prep, disp, seed, [w["sample"] for w in summary["worst"][:m]], out / "worst")


def refly(name: str, argv: list[str]) -> int:
    """``flightsim fly NAME --seed S --sample K [--dispersions FILE] [--json] [--rrd PATH]``."""
    p = argparse.ArgumentParser(prog=f"flightsim fly {name} --sample K",
                                description="Re-fly one campaign sample alone")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--sample", type=int, required=True)
    p.add_argument("--dispersions", metavar="FILE")
    p.add_argument("--json", action="store_true")
    p.add_argument("--rrd", metavar="PATH", help="write the sample's flights to recordings in this folder")
    try:
        a = p.parse_args(argv)
    except SystemExit as exc:
        return 0 if exc.code == 0 else 2
    # lazy: numba
    from flightsim.campaign.sample import prepare

    case = _case(name)
    disp = _load(case, a.dispersions)
    prep = prepare(case)
    row, _ = prep.fly_sample(disp, a.seed, a.sample)
    if a.rrd:
        # lazy: the recording imports rerun
        from flightsim.campaign.flights import write_flights

        Path(a.rrd).mkdir(parents=True, exist_ok=True)
        row["recording"] = write_flights(prep, disp, a.seed, [a.sample], Path(a.rrd))
    if a.json:
        print(json.dumps(row, indent=2))
    else:
        for k, v in row.items():
            print(f"{k:36s} {v}")
    return 0 if row["passed"] else 1


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``campaign`` to a ``flightsim`` subparsers object."""
    p = subparsers.add_parser(
        "campaign", help="fly a scenario's law on N dispersed aircraft (Dask): pass probability, drivers",
        description="Fly N dispersed copies of a scenario's closed loop with its designed law (in a "
                    "compiled kernel; the jsbsim-* scenarios on JSBSim, sample by sample); print the "
                    "pass probability (95 % Clopper-Pearson), metric distributions, worst samples and "
                    "the parameters that drive the failures. Exit 0 when all passed, 1 when not, 2 on "
                    "bad input (a target a stock JSBSim plant cannot take, ...).")
    p.add_argument("name", help="scenario name")
    p.add_argument("--dispersions", metavar="FILE", help="dispersion file (default: the scenario's own)")
    p.add_argument("-n", type=_positive_int, default=100, help="number of samples (default 100)")
    p.add_argument("--seed", type=int, default=0, help="campaign seed (default 0)")
    p.add_argument("--workers", type=_positive_int, default=2, help="local cluster processes (default 2)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="a running Dask scheduler, tcp://HOST:PORT")
    p.add_argument("--out", metavar="DIR", help="output folder (default runs/campaign-NAME)")
    p.add_argument("--resume", action="store_true", help="fly only the chunks --out does not hold yet")
    p.add_argument("--chunk", type=_positive_int, default=None,
                   help="samples per Dask task (default 50; 5 for a scenario flown on JSBSim)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--no-png", action="store_true", help="no PNG summaries")
    p.add_argument("--record-worst", type=int, default=2, metavar="M",
                   help="re-fly the M worst samples into OUT/worst/*.rrd")
    p.set_defaults(func=_cmd_campaign)
