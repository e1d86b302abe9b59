"""Benchmark: closed-loop flight of the X-15 with the autopilot in the loop, on both paths.

The X-15 (aircraft/x15.toml) flies at its [reference] condition (Parashar Table 4.1:
6,000 ft/s, 200 psf, alpha 20 deg, level) with its surface actuators, under a
lateral LQI law designed on its exact linearization (states beta, p, r, phi;
two integrator states; commands phi and beta; effectors aileron and rudder): a
roll-attitude step and a sideslip doublet. Steps per second are measured on

* the compiled path: the law runs inside the compiled RK4 loop;
* the Python-plugin path: the same law, called from Python once per control frame;
* JSBSim flying its own stock X15 from Python in the same run, at the same step and
  control rate, with the same controller object in the loop (read beta, p, r, phi;
  update; write the normalised aileron and rudder commands every frame).

Targets (issue 5): compiled >= 5x JSBSim, Python plugin >= 1x.

Usage: python tools/bench_closed_loop.py [--json] [--repeats N] [--seconds S] [--dt DT]
       [--rate-hz HZ]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time

import numpy as np
from flightsim.core.units import DEG


def x15_setup(rate_hz: float):
    """The packed X-15, its reference trim, the LQI law and the command profiles."""
    from flightsim.analysis.linearize import linearize
    from flightsim.analysis.trim import trim
    from flightsim.autopilots.linear_autopilot import LinearAutopilot
    from flightsim.autopilots.lqi import lqi_law
    from flightsim.closedloop.profiles import Doublet, Step
    from flightsim.core.model import load_aircraft
    from flightsim.core.params import build

    params = build(load_aircraft("x15"))
    ref = params.aircraft.reference
    tp = trim(params, speed_ft_s=ref["speed"].value, altitude_ft=ref["altitude"].value,
              gamma_deg=ref["gamma"].value / DEG)
    lat = linearize(tp, states=["beta", "p", "r", "phi"], inputs=["aileron", "rudder"])
    law = lqi_law(lat, ["phi", "beta"], [10.0, 1.0, 1.0, 10.0], [4.0, 4.0])
    ap = LinearAutopilot(law, rate_hz=rate_hz, method="zoh")
    commands = {"phi": Step(1.0 * DEG, 1.0), "beta": Doublet(0.5 * DEG, 5.0, 1.0)}
    return params, tp, ap, commands


def ours(path: str, seconds: float, repeats: int, dt: float, rate_hz: float) -> dict:
    """Median steps per second of the closed-loop flight on one path (after a warm-up)."""
    from flightsim.closedloop.flight import fly

    params, tp, ap, commands = x15_setup(rate_hz)
    fly(params, tp, ap, commands, 1.0, dt, path=path)
    rates = []
    for _ in range(repeats):
        t = time.perf_counter()
        f = fly(params, tp, ap, commands, seconds, dt, path=path)
        rates.append((len(f.t) - 1) / (time.perf_counter() - t))
    if not f.completed:
        raise RuntimeError(f"the benchmark flight stopped: {f.reason}")
    return {"steps_per_s": statistics.median(rates), "best": max(rates),
            "controller_states": ap.law.nstates, "controller_inputs": len(ap.commands) +
            len(ap.measurements), "controller_outputs": len(ap.effectors), "states": params.nx}


def jsbsim_rate(seconds: float, repeats: int, dt: float, rate_hz: float) -> float | None:
    """Median steps per second of JSBSim's stock X15 flown from Python with the same law."""
    try:
        import jsbsim
    except ImportError:
        return None
    os.environ.setdefault("JSBSIM_DEBUG", "0")
    params, tp, ap, commands = x15_setup(rate_hz)
    spf = round(1.0 / (rate_hz * dt))
    ail_max = params.aircraft.controls["aileron"].max
    rud_max = params.aircraft.controls["rudder"].max
    ref = params.aircraft.reference
    alpha = ref["alpha"].value
    rates = []
    for _ in range(repeats):
        fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir())
        fdm.set_debug_level(0)
        fdm.set_dt(dt)
        fdm.load_model("X15")
        fdm["ic/h-sl-ft"] = ref["altitude"].value
        fdm["ic/u-fps"] = ref["speed"].value * math.cos(alpha)
        fdm["ic/w-fps"] = ref["speed"].value * math.sin(alpha)
        fdm["ic/theta-deg"] = alpha / DEG
        fdm.run_ic()
        ap.reset(None)
        n = int(round(seconds / dt))
        run = fdm.run
        t = time.perf_counter()
        for k in range(n):
            if k % spf == 0:
                tk = k * dt
                m = np.array([fdm["aero/beta-rad"], fdm["velocities/p-rad_sec"],
                              fdm["velocities/r-rad_sec"], fdm["attitude/phi-rad"]])
                c = np.array([commands["phi"](tk), commands["beta"](tk)])
                e = ap.update(tk, m, c)
                fdm["fcs/aileron-cmd-norm"] = min(max(e[0] / ail_max, -1.0), 1.0)
                fdm["fcs/rudder-cmd-norm"] = min(max(e[1] / rud_max, -1.0), 1.0)
            run()
        rates.append(n / (time.perf_counter() - t))
    return statistics.median(rates)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--seconds", type=float, default=60.0, help="simulated seconds per repeat")
    ap.add_argument("--dt", type=float, default=0.005, help="simulation step, s")
    ap.add_argument("--rate-hz", type=float, default=100.0, help="autopilot rate, Hz")
    args = ap.parse_args(argv)
    if not (args.repeats >= 1 and args.seconds > 0 and args.dt > 0 and args.rate_hz > 0):
        print("bench_closed_loop: --repeats, --seconds, --dt and --rate-hz must be positive",
              file=sys.stderr)
        return 2
    compiled = ours("compiled", args.seconds, args.repeats, args.dt, args.rate_hz)
    python = ours("python", args.seconds, args.repeats, args.dt, args.rate_hz)
    js = jsbsim_rate(min(args.seconds, 30.0), max(3, args.repeats // 2 + 1), args.dt, args.rate_hz)
    res = {
        "steps_per_s": compiled["steps_per_s"],
        "python_plugin_steps_per_s": python["steps_per_s"],
        "jsbsim_steps_per_s": js,
        "ratio": compiled["steps_per_s"] / js if js else None,
        "python_plugin_ratio": python["steps_per_s"] / js if js else None,
        "targets": {"ratio": 5.0, "python_plugin_ratio": 1.0},
        "dt": args.dt, "rate_hz": args.rate_hz, "seconds": args.seconds,
        "controller": {k: compiled[k] for k in ("controller_states", "controller_inputs",
                                                "controller_outputs")},
        "aircraft_states": compiled["states"],
    }
    if js:
        res["passed"] = res["ratio"] >= 5.0 and res["python_plugin_ratio"] >= 1.0
    if args.json:
        print(json.dumps(res, indent=2))
        return 0
    c = res["controller"]
    print(f"X-15 closed loop, RK4 at {args.dt:g} s, autopilot at {args.rate_hz:g} Hz "
          f"({c['controller_states']} states, {c['controller_inputs']} inputs, "
          f"{c['controller_outputs']} outputs):")
    print(f"  compiled path      {res['steps_per_s']:12,.0f} steps/s")
    print(f"  Python-plugin path {res['python_plugin_steps_per_s']:12,.0f} steps/s")
    if js:
        print(f"  JSBSim stock X15   {js:12,.0f} steps/s (same law, from Python)")
        print(f"  ratios: compiled {res['ratio']:.1f}x (target 5x), Python plugin "
              f"{res['python_plugin_ratio']:.2f}x (target 1x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
