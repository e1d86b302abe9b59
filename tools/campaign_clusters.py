"""Every shipped campaign on both Dask set-ups, from the command line, with the tables compared.

For each scenario with a campaign, ``flightsim campaign NAME -n N --json`` runs twice: on the
default embedded local cluster, then with ``--scheduler`` on a ``dask scheduler`` and two
``dask worker`` processes started here on localhost (one thread each). The two
``samples.parquet`` tables must be equal in every column, compared row by row after sorting by
sample (NaN equal to NaN). Printed per scenario: passes, the 95 % Clopper-Pearson interval, the
top drivers, the wall time of each command, and whether the tables are identical.

    python tools/campaign_clusters.py [-n 1000] [--seed 0] [--out DIR] [--json] [NAMES ...]

Exit 0 when every pair of tables is identical (a campaign whose samples fail still counts: the
command exits 1 then, and its table is compared all the same).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from flightsim.campaign import engine, report

SCENARIOS = ("x15-lateral-decoupling", "harv-beta-p", "afti-f16-scas", "f86-glidepath-airspeed")


def _exe(name: str) -> str:
    path = Path(sys.executable).with_name(name)
    return str(path) if path.exists() else (shutil.which(name) or name)


def _campaign(name: str, n: int, seed: int, out: Path, scheduler: str | None) -> dict:
    cmd = [_exe("flightsim"), "campaign", name, "-n", str(n), "--seed", str(seed), "--out", str(out),
           "--json"]
    if scheduler:
        cmd += ["--scheduler", scheduler]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, "CI": "true"})
    wall = time.perf_counter() - t0
    if r.returncode not in (0, 1):
        raise SystemExit(f"{' '.join(cmd)}: exit {r.returncode}\n{r.stderr.strip()}")
    return {"exit": r.returncode, "wall_s": wall, **json.loads(r.stdout)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", default=list(SCENARIOS), help="scenarios (default: the four shipped)")
    ap.add_argument("-n", type=int, default=1000, help="samples per campaign (default 1000)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=None, help="where the campaigns go (default: a temporary "
                                                             "folder, removed)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    tmp = None
    out = args.out
    if out is None:
        tmp = tempfile.TemporaryDirectory()
        out = Path(tmp.name)
    out.mkdir(parents=True, exist_ok=True)
    results = []
    try:
        for name in args.names:  # the local cluster first: its own processes, started by the command
            results.append({"scenario": name,
                            "local": _campaign(name, args.n, args.seed, out / f"{name}-local", None)})
        with engine.localhost_scheduler(2) as (addr, _):
            for r in results:
                name = r["scenario"]
                r["scheduler"] = _campaign(name, args.n, args.seed, out / f"{name}-scheduler", addr)
        for r in results:
            r["identical"] = report.same_rows(report.table_rows(r["local"]["table"]),
                                              report.table_rows(r["scheduler"]["table"]))
    finally:
        if tmp is not None:
            tmp.cleanup()
    if args.json:
        print(json.dumps([{"scenario": r["scenario"], "identical": r["identical"],
                           **{f"{m}_{k}": r[m][k] for m in ("local", "scheduler")
                              for k in ("wall_s", "passed", "n", "pass_probability_ci")},
                           "drivers": [s["parameter"] for s in r["local"]["sensitivity"][:3]]}
                          for r in results], indent=2))
    else:
        for r in results:
            lo, hi = r["local"]["pass_probability_ci"]
            drivers = ", ".join(f"{s['parameter']} {s['spearman_rho']:+.2f}/{s['spearman_rho_abs']:+.2f}"
                                for s in r["local"]["sensitivity"][:3])
            print(f"{r['scenario']}: {r['local']['passed']}/{r['local']['n']} passed [{lo:.3f}, {hi:.3f}]; "
                  f"wall local {r['local']['wall_s']:.1f} s, scheduler {r['scheduler']['wall_s']:.1f} s; "
                  f"tables {'identical' if r['identical'] else 'DIFFER'}")
            print(f"  drivers (Spearman rho of the value / of |x - median| with the margin): {drivers}")
    return 0 if all(r["identical"] for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
