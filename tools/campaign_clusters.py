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
import math
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SCENARIOS = ("x15-lateral-decoupling", "harv-beta-p", "afti-f16-scas", "f86-glidepath-airspeed")


def _exe(name: str) -> str:
    path = Path(sys.executable).with_name(name)
    return str(path) if path.exists() else (shutil.which(name) or name)


def _start_cluster(log_dir: Path) -> tuple[str, list[subprocess.Popen]]:
    """A localhost scheduler and two one-thread workers; returns its address and the processes."""
    from dask.distributed import Client

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    addr = f"tcp://127.0.0.1:{port}"
    procs = [subprocess.Popen([_exe("dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], stdout=subprocess.DEVNULL,
                              stderr=open(log_dir / "scheduler.log", "w"))]
    for i in range(2):
        procs.append(subprocess.Popen([_exe("dask"), "worker", addr, "--nthreads", "1", "--nworkers", "1",
                                       "--no-dashboard"], stdout=subprocess.DEVNULL,
                                      stderr=open(log_dir / f"worker{i}.log", "w")))
    deadline = time.monotonic() + 120
    while True:
        try:
            with Client(addr, timeout="5s") as c:
                if len(c.scheduler_info()["workers"]) == 2:
                    return addr, procs
        except OSError:
            pass
        if time.monotonic() > deadline:
            _stop(procs)
            raise SystemExit("the localhost scheduler and its two workers did not come up within 120 s")
        time.sleep(0.5)


def _stop(procs: list[subprocess.Popen]) -> None:
    for p in reversed(procs):
        p.terminate()
    for p in procs:
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            p.kill()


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


def _rows(path: str) -> list[dict]:
    import pyarrow.parquet as pq

    return pq.read_table(path).sort_by("sample").to_pylist()


def _same(a: list[dict], b: list[dict]) -> bool:
    def eq(x, y):
        return x == y or (isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y))

    return len(a) == len(b) and all(r.keys() == s.keys() and all(eq(r[k], s[k]) for k in r)
                                    for r, s in zip(a, b, strict=True))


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
        addr, procs = _start_cluster(out)
        try:
            for r in results:
                name = r["scenario"]
                r["scheduler"] = _campaign(name, args.n, args.seed, out / f"{name}-scheduler", addr)
        finally:
            _stop(procs)
        for r in results:
            r["identical"] = _same(_rows(r["local"]["table"]), _rows(r["scheduler"]["table"]))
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
