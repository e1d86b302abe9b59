"""Campaign throughput: aircraft-steps per second per core of the X-15 campaign, beside JSBSim.

``python tools/bench_campaign.py [--json] [--samples N] [--scaling-samples M]``

* ``steps_per_s_per_core``: one process flies N samples of the x15-lateral-decoupling campaign
  with its default dispersions in batched chunks (:func:`flightsim.campaign.batch.fly_chunk`;
  each sample: the designed law at 200 Hz, dt 5 ms, three 30 s flights (the no-command
  baseline and the two steps measured against it), metrics computed as it flies), after a
  warm-up, median of ``--repeats``; everything a sample costs is counted
  (drawing, applying the dispersions, noise tables, the compiled call, the metrics).
  ``kernel_steps_per_s`` counts the compiled call alone. The default file disperses the
  computation delay continuously around one frame, so nearly every step holds the old output
  for a fraction of it: RK4 steps where the input changes, and the state at each frame time is
  the step's dense output (five evaluations a step). ``..._whole_frame_delay``: the same file
  with both delays set to whole frames (four evaluations a step).
* ``jsbsim_steps_per_s``: JSBSim's stock X15 flown from Python at the same dt and rate, in the
  same run (tools/bench_closed_loop.py's ``jsbsim_rate``, the LQI law of that benchmark).
* ``scaling_2_workers``: samples per second of ``flightsim.campaign.engine.run`` on a local
  cluster of 2 worker processes over 1, from the first chunk sent to the last result: the
  cluster's start-up and the workers' one-time kernel load (``startup_s_...``) excluded.
* ``seconds_for_10000_flights_of_30s``: the wall time of ``engine.run`` flying 10,000 flights of
  30 s (``--flights``; 10,000 / legs per sample samples: the no-command baseline leg and the two
  steps) on a local cluster of 2 workers, start-up included (the law's design, done once
  before, is not); ``..._extrapolated``: the start-up plus the flights at the scaling run's rate.

Targets (issue 18): >= 2,000,000 steps/s per core, ratio >= 50, scaling >= 1.8, 10,000 flights
within 60 s on this 2-core machine.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import statistics
import sys
import tempfile
import time
from pathlib import Path


def _jsbsim_rate(dt: float, rate_hz: float) -> float | None:
    spec = importlib.util.spec_from_file_location("bench_closed_loop",
                                                  Path(__file__).with_name("bench_closed_loop.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.jsbsim_rate(10.0, 3, dt, rate_hz)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--samples", type=int, default=40, help="samples flown in one process (default 40)")
    ap.add_argument("--chunk", type=int, default=20, help="samples per batched call (default 20)")
    ap.add_argument("--repeats", type=int, default=3, help="repeats of the one-process figure (median)")
    ap.add_argument("--scaling-samples", type=int, default=200,
                    help="samples per cluster run of the scaling measurement (default 200)")
    ap.add_argument("--flights", type=int, default=10000,
                    help="flights of the campaign flown on 2 workers for the wall-time figure "
                         "(default 10000; 0: extrapolate only)")
    args = ap.parse_args(argv)

    from flightsim.campaign import batch, engine
    from flightsim.campaign import dispersions as dp
    from flightsim.campaign import sample as sp
    from flightsim.scenario.discovery import get

    case = get("x15-lateral-decoupling").campaign_case()
    disp = dp.load(case.default_dispersions, case)
    prep = sp.prepare(case)
    steps = prep.steps_per_sample

    def rate(d) -> tuple[float, float]:
        """Median over repeats of (whole-chunk, kernel-only) steps/s of batched chunks."""
        batch.fly_chunk(prep, d, 0, 0, 1)  # warm-up (compile or load the kernel)
        whole, kern = [], []
        for r in range(args.repeats):
            timing = {}
            t = time.perf_counter()
            for a in range(0, args.samples, args.chunk):
                batch.fly_chunk(prep, d, r, a, min(a + args.chunk, args.samples), timing)
            whole.append(args.samples * steps / (time.perf_counter() - t))
            kern.append(args.samples * steps / timing["kernel_s"])
        return statistics.median(whole), statistics.median(kern)

    per_core, kernel_rate = rate(disp)
    with tempfile.TemporaryDirectory() as tmp:
        # the same campaign with the delay a whole frame (one RK4 step per step, no hold inside it)
        p = Path(tmp) / "whole-frame.toml"
        text = Path(case.default_dispersions).read_text()
        fixed = text.replace(
            'distribution = "truncnormal"\nmean = 1.0\nstd = 0.5\nlow = 0.0\nhigh = 2.0\nunit = "frames"',
            'distribution = "constant"\nvalue = 1.0\nunit = "frames"', 1).replace(
            'target = "sensor.delay"\ndistribution = "uniform"\nlow = 0.0\nhigh = 1.0',
            'target = "sensor.delay"\ndistribution = "constant"\nvalue = 0.0', 1)
        if fixed.count('distribution = "constant"') != text.count('distribution = "constant"') + 2:
            raise SystemExit(f"{case.default_dispersions}: its delays are no longer the ones this benchmark "
                             "sets to whole frames; update tools/bench_campaign.py")
        p.write_text(fixed)
        whole_frame, whole_frame_kernel = rate(dp.load(p, case))
    js = _jsbsim_rate(prep.dt, 1.0 / case.autopilot.dt)
    rates = {}
    startup = {}
    flown = None
    with tempfile.TemporaryDirectory() as tmp:
        for w in (1, 2):
            r = engine.run(prep, disp, args.scaling_samples, 0, Path(tmp) / f"w{w}", workers=w,
                           chunk=max(1, args.scaling_samples // (4 * w)), progress=False)
            rates[w] = args.scaling_samples / r.fly_wall_s
            startup[w] = r.startup_s
        if args.flights:
            n = math.ceil(args.flights / len(prep.legs))
            r = engine.run(prep, disp, n, 1, Path(tmp) / "flights", workers=2, progress=False)
            flown = {"samples": n, "flights": n * len(prep.legs), "wall_s": r.wall_s,
                     "startup_s": r.startup_s, "fly_wall_s": r.fly_wall_s}
    res = {
        "scenario": case.scenario, "dt": prep.dt, "rate_hz": 1.0 / case.autopilot.dt,
        "steps_per_sample": steps, "samples": args.samples,
        "steps_per_s_per_core": per_core,
        "kernel_steps_per_s": kernel_rate,
        "steps_per_s_per_core_whole_frame_delay": whole_frame,
        "kernel_steps_per_s_whole_frame_delay": whole_frame_kernel,
        "jsbsim_steps_per_s": js,
        "ratio": per_core / js if js else None,
        "samples_per_s_1_worker": rates[1], "samples_per_s_2_workers": rates[2],
        "scaling_2_workers": rates[2] / rates[1],
        "legs_per_sample": len(prep.legs),
        "startup_s_1_worker": startup[1], "startup_s_2_workers": startup[2],
        "seconds_for_10000_flights_of_30s_extrapolated": startup[2] + 10000 / len(prep.legs) / rates[2],
        "seconds_for_10000_flights_of_30s": flown["wall_s"] if flown else None,
        "flown": flown,
        "targets": {"steps_per_s_per_core": 2e6, "ratio": 50, "scaling_2_workers": 1.8,
                    "seconds_for_10000_flights_of_30s": 60},
    }
    if args.json:
        print(json.dumps(res, indent=2))
        return 0
    print(f"x15-lateral-decoupling campaign, dt {prep.dt:g} s, {res['rate_hz']:g} Hz, "
          f"{steps} steps per sample ({len(prep.legs)} flights of 30 s)")
    print(f"  one process, whole samples   {per_core:12,.0f} steps/s per core (target 2,000,000)")
    print(f"  the compiled flights alone   {kernel_rate:12,.0f} steps/s")
    print(f"  delays in whole frames       {whole_frame:12,.0f} steps/s per core "
          f"({whole_frame_kernel:,.0f} compiled flights alone)")
    if js:
        print(f"  JSBSim stock X15 (Python)    {js:12,.0f} steps/s; ratio {res['ratio']:.1f} (target 50)")
    print(f"  local cluster: {rates[1]:.1f} samples/s on 1 worker, {rates[2]:.1f} on 2: "
          f"scaling {res['scaling_2_workers']:.2f} (target 1.8)")
    print(f"  start-up (cluster, workers' kernels loaded): {startup[1]:.1f} s with 1 worker, "
          f"{startup[2]:.1f} s with 2")
    print(f"  10,000 flights of 30 s: {res['seconds_for_10000_flights_of_30s_extrapolated']:.0f} s "
          "extrapolated from that (start-up + flights at the 2-worker rate; target 60 s)")
    if flown:
        print(f"  flown: {flown['flights']:,} flights ({flown['samples']:,} samples) on 2 workers in "
              f"{flown['wall_s']:.1f} s (start-up {flown['startup_s']:.1f} s; target 60 s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
