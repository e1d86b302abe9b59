"""The headline benchmark: flightsim against JSBSim on the same aircraft and step, in one run.

On the F-86 at Darcy & Forbes's condition (sea level, 275 ft/s, gamma -3 deg), with
JSBSim flying the same aircraft exported by :mod:`flightsim.jsbsim.export` (flat
planet), at one simulation step for both:

* **free flight**: steps per second of our compiled RK4 loop, every state and output
  logged (``tools/bench_eom.py``'s ``ours``), against JSBSim's ``run()`` from Python
  (no property reads) on its highest-order integrators (Adams-Bashforth 4, as the
  cross-check flies it) and on its default ones;
* **closed loop**: an LQI law on the airspeed transducer and the flight-path angle
  (elevator and throttle), a 5 ft/s and 1 deg step, at the autopilot rate: our
  compiled path and our Python-plugin path (:func:`flightsim.closedloop.flight.fly`) against
  :func:`flightsim.jsbsim.runner.fly_jsbsim` (the law called from Python, a full row of
  properties read through cached nodes every step);
* **trim and linearization**: our full trim and 12-state linearization
  (``tools/bench_trim.py``'s ``bench_flightsim``) against FGTrim (``do_trim(1)``) and
  FGLinearization on the exported F-86.

Beside it, the X-15 closed loop of ``tools/bench_closed_loop.py`` (its LQI lateral law:
compiled and Python paths, JSBSim's stock X15 flown from Python with ``fdm[...]``
strings) with the same law on the exported X-15 through the JSBSim plant, and the
stock-f16 figures of ``tools/bench_eom.py`` and ``tools/bench_trim.py`` as references.
Ratios are ours over JSBSim's for rates, JSBSim's over ours for times (above 1: ours
is faster).

Usage: python tools/bench.py [--json] [--quick] [--repeats N] [--seconds S] [--dt DT] [--rate-hz HZ]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_closed_loop  # noqa: E402
import bench_eom  # noqa: E402
import bench_trim  # noqa: E402
from flightsim.core.units import DEG

#: the F-86 condition of every F-86 figure (Darcy & Forbes App. II-B)
F86_CONDITION = {"speed_ft_s": 275.0, "altitude_ft": 0.0, "gamma_deg": -3.0}
_INTEGRATOR_KEYS = ("rate/rotational", "rate/translational", "position/rotational", "position/translational")


def _rate(fn, repeats: int) -> tuple[float, float]:
    """Median and best of ``steps / wall time`` over ``repeats`` calls of ``fn() -> steps``."""
    rates = []
    for _ in range(repeats):
        t = time.perf_counter()
        steps = fn()
        rates.append(steps / (time.perf_counter() - t))
    return statistics.median(rates), max(rates)


def f86_setup(rate_hz: float):
    """The F-86, its trim at :data:`F86_CONDITION`, an LQI law and its command steps.

    The law: LQR on the exact linearization (V, alpha, q, theta; elevator, throttle)
    with integrators on the airspeed and flight-path errors; it reads the airspeed
    transducer (``airspeed``, 0.2 s lag) for V.
    """
    from flightsim.analysis.linearize import linearize
    from flightsim.analysis.trim import trim
    from flightsim.autopilots.linear_autopilot import LinearAutopilot
    from flightsim.autopilots.lqi import lqi_law
    from flightsim.closedloop.profiles import Step
    from flightsim.core.model import load_aircraft
    from flightsim.core.params import build

    params = build(load_aircraft("f86"))
    tp = trim(params, **F86_CONDITION)
    lon = linearize(tp, states=["V", "alpha", "q", "theta"], inputs=["elevator", "throttle"])
    law = lqi_law(lon, {"airspeed": {"V": 1.0}, "gamma": {"theta": 1.0, "alpha": -1.0}},
                  [1e-2, 10.0, 10.0, 10.0], [1e-2, 10.0], [10.0, 1.0],
                  measured=["airspeed" if s == "V" else s for s in lon.states], name="f86-lqi")
    ap = LinearAutopilot(law, rate_hz=rate_hz)
    return params, tp, ap, {"airspeed": Step(5.0, 1.0), "gamma": Step(1 * DEG, 1.0)}


# ------------------------------------------------------------------------------ free flight
def jsbsim_free_flight(seconds: float, repeats: int, dt: float) -> dict:
    """JSBSim's ``run()`` on the exported F-86 from its trim, AB4 and default integrators."""
    from flightsim.jsbsim.plant import exported_plant
    from flightsim.jsbsim.session import HIGH_ORDER

    params, tp, _, _ = f86_setup(100.0)
    plant = exported_plant(params, dt)
    try:
        defaults = tuple(int(plant.session.model.load(dt)[f"simulation/integrator/{k}"])
                         for k in _INTEGRATOR_KEYS)
        f = plant.fdm
        n = max(1, int(round(seconds / dt)))
        out = {}
        for label, codes in (("ab4", HIGH_ORDER), ("default", defaults)):
            for k, v in zip(_INTEGRATOR_KEYS, codes, strict=True):
                f[f"simulation/integrator/{k}"] = v

            def flight():
                plant.start(tp)
                run = f.run
                t = time.perf_counter()
                for _ in range(n):
                    run()
                return n / (time.perf_counter() - t)

            flight()  # warm-up
            rates = [flight() for _ in range(repeats)]
            out[label] = {"steps_per_s": statistics.median(rates), "best": max(rates),
                          "integrators": list(codes)}
        return out
    finally:
        plant.close()


# ------------------------------------------------------------------------------ closed loop
def f86_closed_loop(seconds: float, repeats: int, dt: float, rate_hz: float) -> dict:
    """The F-86 LQI flight: our compiled and Python paths, and the JSBSim plant."""
    from flightsim.closedloop.flight import fly
    from flightsim.jsbsim.plant import exported_plant
    from flightsim.jsbsim.runner import fly_jsbsim

    params, tp, ap, cmds = f86_setup(rate_hz)
    plant = exported_plant(params, dt)
    try:
        out = {}
        runs = {"compiled": lambda: fly(params, tp, ap, cmds, seconds, dt, path="compiled"),
                "python": lambda: fly(params, tp, ap, cmds, seconds, dt, path="python"),
                "jsbsim": lambda: fly_jsbsim(plant, tp, ap, cmds, seconds)}
        for key, run in runs.items():
            f = run()  # warm-up (compiles, loads)
            if not f.completed:
                raise RuntimeError(f"the F-86 benchmark flight ({key}) stopped: {f.reason}")
            med, best = _rate(lambda run=run: len(run().t) - 1, repeats)
            out[key] = {"steps_per_s": med, "best": best}
        out["controller"] = {"states": ap.law.nstates, "inputs": len(ap.commands) + len(ap.measurements),
                             "outputs": len(ap.effectors)}
        return out
    finally:
        plant.close()


def x15_exported_closed_loop(seconds: float, repeats: int, dt: float, rate_hz: float) -> float:
    """bench_closed_loop's X-15 LQI flight on the exported X-15 through the JSBSim plant, steps/s."""
    from flightsim.jsbsim.plant import exported_plant
    from flightsim.jsbsim.runner import fly_jsbsim

    params, tp, ap, cmds = bench_closed_loop.x15_setup(rate_hz)
    plant = exported_plant(params, dt)
    try:
        f = fly_jsbsim(plant, tp, ap, cmds, seconds)
        if not f.completed:
            raise RuntimeError(f"the X-15 benchmark flight on JSBSim stopped: {f.reason}")
        return _rate(lambda: len(fly_jsbsim(plant, tp, ap, cmds, seconds).t) - 1, repeats)[0]
    finally:
        plant.close()


# ------------------------------------------------------------------------------ trim, linearization
def jsbsim_trim_linearize(repeat: int) -> dict:
    """FGTrim (full) and FGLinearization on the exported F-86 at :data:`F86_CONDITION`, ms."""
    import jsbsim
    from flightsim.core.state import make_state
    from flightsim.jsbsim.plant import exported_plant

    params, tp, _, _ = f86_setup(100.0)
    plant = exported_plant(params, 1 / 120)
    try:
        f = plant.fdm
        x_guess = make_state(params, V=F86_CONDITION["speed_ft_s"], altitude=F86_CONDITION["altitude_ft"],
                             alpha=0.0, theta=F86_CONDITION["gamma_deg"] * DEG)
        plant.start(tp)

        def do_trim():
            plant.session.set_ic(x_guess, np.zeros(params.nu))
            f["ic/gamma-deg"] = F86_CONDITION["gamma_deg"]
            f.run_ic()
            f.do_trim(1)

        with bench_trim._quiet():
            do_trim()
            alpha = f["aero/alpha-rad"]
            trim_ms = bench_trim._median_ms(do_trim, repeat)
            lin_times = []
            for _ in range(max(3, min(repeat, 7))):  # about 0.1 s a call
                do_trim()
                t0 = time.perf_counter()
                lin = jsbsim.FGLinearization(f)
                lin_times.append((time.perf_counter() - t0) * 1e3)
        return {"jsbsim_trim_ms": trim_ms, "jsbsim_linearize_ms": statistics.median(lin_times),
                "jsbsim_linearize_states": len(lin.x_names), "jsbsim_trim_alpha_deg": alpha / DEG,
                "ours_trim_alpha_deg": tp.flight["alpha"] / DEG}
    finally:
        plant.close()


# ------------------------------------------------------------------------------ the run
def run(seconds: float, repeats: int, dt: float, rate_hz: float, trim_repeat: int) -> dict:
    """Every figure, one run; plain data."""
    os.environ.setdefault("JSBSIM_DEBUG", "0")
    import jsbsim

    spf = rate_hz * dt
    if abs(1.0 / (rate_hz * dt) - round(1.0 / (rate_hz * dt))) > 1e-9:
        raise ValueError(f"--dt {dt:g} s must divide the autopilot period {1 / rate_hz:g} s ({spf:g})")
    free_ours = bench_eom.ours(seconds, repeats, dt)
    free_js = jsbsim_free_flight(min(seconds, 60.0), repeats, dt)
    cl = f86_closed_loop(seconds, repeats, dt, rate_hz)
    tr_ours = bench_trim.bench_flightsim(trim_repeat)
    tr_js = jsbsim_trim_linearize(trim_repeat)
    x15_c = bench_closed_loop.ours("compiled", seconds, repeats, dt, rate_hz)
    x15_p = bench_closed_loop.ours("python", seconds, repeats, dt, rate_hz)
    x15_stock = bench_closed_loop.jsbsim_rate(min(seconds, 30.0), max(3, repeats // 2 + 1), dt, rate_hz)
    x15_exp = x15_exported_closed_loop(min(seconds, 30.0), max(3, repeats // 2 + 1), dt, rate_hz)
    ref_f16_free = bench_eom.jsbsim_rate(min(seconds, 60.0), max(3, repeats // 2), dt)
    ref_f16_trim = bench_trim.bench_jsbsim("f16", trim_repeat)

    ab4 = free_js["ab4"]["steps_per_s"]
    res = {
        "aircraft": "f86", "condition": "sea level, 275 ft/s, gamma -3 deg (Darcy & Forbes App. II-B)",
        "dt": dt, "rate_hz": rate_hz, "seconds": seconds, "repeats": repeats,
        "jsbsim_version": jsbsim.__version__,
        "free_flight": {
            "ours_steps_per_s": free_ours["steps_per_s"],
            "jsbsim_steps_per_s": ab4,
            "jsbsim_default_integrators_steps_per_s": free_js["default"]["steps_per_s"],
            "ratio": free_ours["steps_per_s"] / ab4,
            "ratio_default_integrators": free_ours["steps_per_s"] / free_js["default"]["steps_per_s"],
            "ours": "compiled RK4, every state and output logged every step",
            "jsbsim": "exported F-86, run() from Python, no property reads",
            "jsbsim_integrators": {k: v["integrators"] for k, v in free_js.items()},
        },
        "closed_loop": {
            "ours_steps_per_s": cl["compiled"]["steps_per_s"],
            "ours_python_plugin_steps_per_s": cl["python"]["steps_per_s"],
            "jsbsim_steps_per_s": cl["jsbsim"]["steps_per_s"],
            "ratio": cl["compiled"]["steps_per_s"] / cl["jsbsim"]["steps_per_s"],
            "python_plugin_ratio": cl["python"]["steps_per_s"] / cl["jsbsim"]["steps_per_s"],
            "law": "LQI on airspeed (transducer) and gamma, elevator and throttle",
            "controller": cl["controller"],
            "jsbsim": "exported F-86 through flightsim.jsbsim.plant (AB4; a logged row per step)",
        },
        "trim": {"ours_ms": tr_ours["trim_ms"], "jsbsim_ms": tr_js["jsbsim_trim_ms"],
                 "ratio": tr_js["jsbsim_trim_ms"] / tr_ours["trim_ms"],
                 "ours": "full trim (alpha, theta, phi, four controls)", "jsbsim": "FGTrim do_trim(1)",
                 "alpha_deg": {"ours": tr_js["ours_trim_alpha_deg"],
                               "jsbsim": tr_js["jsbsim_trim_alpha_deg"]}},
        "linearize": {"ours_ms": tr_ours["linearize_ms"], "jsbsim_ms": tr_js["jsbsim_linearize_ms"],
                      "ratio": tr_js["jsbsim_linearize_ms"] / tr_ours["linearize_ms"],
                      "states": {"ours": tr_ours["linearize_states"],
                                 "jsbsim": tr_js["jsbsim_linearize_states"]},
                      "ours": "exact (complex step), A B C D", "jsbsim": "FGLinearization"},
        "x15_closed_loop": {
            "ours_steps_per_s": x15_c["steps_per_s"], "ours_python_plugin_steps_per_s": x15_p["steps_per_s"],
            "jsbsim_exported_steps_per_s": x15_exp, "jsbsim_stock_x15_steps_per_s": x15_stock,
            "ratio": x15_c["steps_per_s"] / x15_exp, "ratio_stock": x15_c["steps_per_s"] / x15_stock,
            "law": "tools/bench_closed_loop.py's LQI lateral law",
        },
        "reference_stock_f16": {
            "free_flight_steps_per_s": ref_f16_free, "trim_ms": ref_f16_trim["jsbsim_trim_ms"],
            "linearize_ms": ref_f16_trim["jsbsim_linearize_ms"],
            "note": "JSBSim's stock f16 at 10,000 ft, 300 kt, default integrators (tools/bench_eom.py, "
                    "tools/bench_trim.py)",
        },
    }
    res["headline"] = {k: res[k]["ratio"] for k in ("free_flight", "closed_loop", "trim", "linearize")}
    return res


def text(res: dict) -> str:
    """The figures as a table."""
    ff, cl, tr, li, x = (res[k] for k in ("free_flight", "closed_loop", "trim", "linearize",
                                           "x15_closed_loop"))
    lines = [f"flightsim vs JSBSim {res['jsbsim_version']}: F-86, {res['condition']}; step {res['dt']:g} s, "
             f"autopilot {res['rate_hz']:g} Hz",
             f"  {'':34}{'ours':>14}{'JSBSim':>14}{'ratio':>9}",
             f"  {'free flight, steps/s':34}{ff['ours_steps_per_s']:14,.0f}{ff['jsbsim_steps_per_s']:14,.0f}"
             f"{ff['ratio']:8.2f}x   (JSBSim default integrators "
             f"{ff['jsbsim_default_integrators_steps_per_s']:,.0f}: {ff['ratio_default_integrators']:.2f}x)",
             f"  {'closed loop, steps/s':34}{cl['ours_steps_per_s']:14,.0f}{cl['jsbsim_steps_per_s']:14,.0f}"
             f"{cl['ratio']:8.2f}x",
             f"  {'closed loop, Python plugin':34}{cl['ours_python_plugin_steps_per_s']:14,.0f}"
             f"{cl['jsbsim_steps_per_s']:14,.0f}{cl['python_plugin_ratio']:8.2f}x",
             f"  {'trim, ms':34}{tr['ours_ms']:14.3f}{tr['jsbsim_ms']:14.3f}{tr['ratio']:8.1f}x",
             f"  {'linearization, ms':34}{li['ours_ms']:14.3f}{li['jsbsim_ms']:14.3f}{li['ratio']:8.1f}x",
             f"X-15 closed loop (bench_closed_loop's law): ours {x['ours_steps_per_s']:,.0f} steps/s "
             f"(Python plugin {x['ours_python_plugin_steps_per_s']:,.0f}); JSBSim exported "
             f"{x['jsbsim_exported_steps_per_s']:,.0f} ({x['ratio']:.1f}x), stock X15 "
             f"{x['jsbsim_stock_x15_steps_per_s']:,.0f} ({x['ratio_stock']:.1f}x)"]
    r = res["reference_stock_f16"]
    lines.append(f"reference, JSBSim stock f16: free flight {r['free_flight_steps_per_s']:,.0f} steps/s, "
                 f"FGTrim {r['trim_ms']:.3f} ms, FGLinearization {r['linearize_ms']:.1f} ms")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; print a table or JSON."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print JSON")
    ap.add_argument("--quick", action="store_true", help="short flights, few repeats (CI)")
    ap.add_argument("--repeats", type=int, default=None, help="runs per median (default 5; quick 3)")
    ap.add_argument("--seconds", type=float, default=None,
                    help="simulated seconds per flight (default 60; quick 10)")
    ap.add_argument("--dt", type=float, default=0.005, help="simulation step of both, s (default 0.005)")
    ap.add_argument("--rate-hz", type=float, default=100.0, help="autopilot rate, Hz (default 100)")
    args = ap.parse_args(argv)
    repeats = args.repeats if args.repeats is not None else (3 if args.quick else 5)
    seconds = args.seconds if args.seconds is not None else (10.0 if args.quick else 60.0)
    trim_repeat = 11 if args.quick else 51
    if not (repeats >= 1 and seconds > 0 and args.dt > 0 and args.rate_hz > 0):
        print("bench: --repeats, --seconds, --dt and --rate-hz must be positive", file=sys.stderr)
        return 2
    try:
        res = run(seconds, repeats, args.dt, args.rate_hz, trim_repeat)
    except ValueError as exc:
        print(f"bench: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(res, indent=2) if args.json else text(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
