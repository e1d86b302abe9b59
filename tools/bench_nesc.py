"""Benchmark: wall time of every NESC check-case and its simulated-to-wall-time ratio.

The sphere and brick cases (1-10) fly on the compiled RK4; the F-16 cases (11-16) evaluate
their DAVE-ML aerodynamics, thrust and control law at every RK4 stage (compiled to tapes,
:mod:`flightsim.daveml.tape`) and enter the same compiled dynamics function through its
external force slot from a Python RK4 loop, so they are much slower per step. Each case is
flown once to warm the caches (numba, DAVE-ML), then timed.

Usage: python tools/bench_nesc.py [CASE ...] [--json] [--repeats N] [--dt S]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time


def bench(case_ids: list[str], repeats: int, dt: float | None) -> list[dict]:
    """Median wall time of ``repeats`` flights of each case (after one warm-up flight)."""
    from flightsim.nesc.cases import load_cases
    from flightsim.nesc.flights import fly_case

    cases = load_cases()
    rows = []
    for cid in case_ids:
        t0 = time.perf_counter()
        traj = fly_case(cid, cases=cases, dt=dt)
        first = time.perf_counter() - t0
        walls = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            traj = fly_case(cid, cases=cases, dt=dt)
            walls.append(time.perf_counter() - t0)
        wall = statistics.median(walls)
        sim = float(traj.t[-1])
        rows.append({"case": cid, "vehicle": traj.case.vehicle, "simulated_s": sim,
                     "dt_s": traj.dt, "steps": int(round(sim / traj.dt)), "wall_s": wall,
                     "first_wall_s": first, "sim_to_wall": sim / wall,
                     "steps_per_s": sim / traj.dt / wall, "integrator": traj.integrator,
                     "status": traj.status})
    return rows


def main(argv: list[str] | None = None) -> int:
    from flightsim.nesc.cases import FLOWN_CASES

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cases", nargs="*", default=list(FLOWN_CASES))
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--dt", type=float, default=None, help="RK4 step, s (default per vehicle)")
    args = ap.parse_args(argv)
    if args.repeats < 1:
        print("bench_nesc: --repeats must be at least 1", file=sys.stderr)
        return 2
    rows = bench(args.cases, args.repeats, args.dt)
    total_sim = sum(r["simulated_s"] for r in rows)
    total_wall = sum(r["wall_s"] for r in rows)
    if args.json:
        print(json.dumps({"cases": rows, "total_simulated_s": total_sim, "total_wall_s": total_wall},
                         indent=2))
        return 0
    print(f"{'case':6s} {'vehicle':16s} {'sim s':>7s} {'dt ms':>6s} {'wall s':>8s} "
          f"{'sim/wall':>9s} {'steps/s':>10s}  status")
    for r in rows:
        print(f"{r['case']:6s} {r['vehicle']:16s} {r['simulated_s']:7.1f} {1e3 * r['dt_s']:6.2f} "
              f"{r['wall_s']:8.3f} {r['sim_to_wall']:9.1f} {r['steps_per_s']:10.0f}  {r['status']}")
    print(f"all    {total_sim:7.1f} s simulated in {total_wall:.1f} s wall "
          f"(ratio {total_sim / total_wall:.1f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
