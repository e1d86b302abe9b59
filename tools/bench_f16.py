"""Benchmark: the NESC F-16 on the compiled kernel (aircraft/f16.toml) against the F-86 and
against the F-16's Python DAVE-ML path (flightsim.nesc.f16.F16Model through the external-force slot).

Both compiled flights are free flights from trim with RK4 at the same step, every state and
output logged; the Python path flies the same F-16 (its control law with SAS and autopilot off)
from the same trim.

Usage: python tools/bench_f16.py [--json] [--repeats N] [--seconds S] [--dt DT]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import statistics
import sys
import time


def _rate(tp, seconds: float, dt: float, repeats: int) -> float:
    from flightsim.core.simulate import simulate

    simulate(tp.params, tp.state, tp.u, 1.0, dt)  # compiled and warm
    rates = []
    for _ in range(repeats):
        t = time.perf_counter()
        log = simulate(tp.params, tp.state, tp.u, seconds, dt)
        rates.append((len(log) - 1) / (time.perf_counter() - t))
    assert log.completed, log.status
    return statistics.median(rates)


def _python_path_rate(seconds: float, dt: float) -> float:
    from flightsim.core.params import Environment, build
    from flightsim.nesc.cases import load_cases
    from flightsim.nesc.f16 import F16Model, trim_f16
    from flightsim.nesc.vehicles import fly_external

    ic = load_cases()["11"].initial
    model = F16Model("control")
    params = build(model.aircraft, Environment())
    tr = trim_f16(model, params, dataclasses.replace(ic, latitude_deg=0.0, longitude_deg=0.0))
    model.trim = (tr["throttle"], tr["long_stick"])
    t = time.perf_counter()
    fl = fly_external(params, tr["x0"], model, seconds, dt, log_dt=dt)
    return fl.steps / (time.perf_counter() - t)


def main(argv: list[str] | None = None) -> int:
    from flightsim.analysis.trim import trim
    from flightsim.core.model import load_aircraft
    from flightsim.nesc.cases import load_cases

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--seconds", type=float, default=120.0, help="simulated seconds per repeat")
    ap.add_argument("--dt", type=float, default=1.0 / 120.0)
    args = ap.parse_args(argv)
    ic = load_cases()["11"].initial
    f16 = trim(load_aircraft("f16"), speed_ft_s=math.hypot(*ic.v_ned_ft_s), altitude_ft=ic.altitude_msl_ft)
    f86 = trim(load_aircraft("f86"), speed_ft_s=275.0, altitude_ft=0.0, gamma_deg=-3.0)
    res = {"dt": args.dt, "f16_steps_per_s": _rate(f16, args.seconds, args.dt, args.repeats),
           "f86_steps_per_s": _rate(f86, args.seconds, args.dt, args.repeats),
           "f16_python_path_steps_per_s": _python_path_rate(2.0, args.dt),
           "f16_tape_instructions": f16.params.aircraft.daveml.tape.n_instructions,
           "f16_tape_registers": f16.params.aircraft.daveml.tape.n_registers}
    if args.json:
        print(json.dumps(res, indent=2))
    else:
        ratio = res["f16_steps_per_s"] / res["f86_steps_per_s"]
        print(f"F-16 (DAVE-ML tape, compiled): {res['f16_steps_per_s']:,.0f} steps/s; F-86: "
              f"{res['f86_steps_per_s']:,.0f} steps/s (ratio {ratio:.2f}); "
              f"F-16 Python DAVE-ML path: {res['f16_python_path_steps_per_s']:,.0f} steps/s "
              f"(RK4 at {args.dt:g} s, median of {args.repeats})")
        print(f"tape: {res['f16_tape_instructions']} instructions, {res['f16_tape_registers']} registers")
    return 0


if __name__ == "__main__":
    sys.exit(main())
