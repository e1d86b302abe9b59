"""Benchmark: what a Rerun recording adds to a flight's wall time.

Three flights, each flown with and without its recording (a ``.rrd`` file in
a temporary folder: open the sinks and blueprint, send every chunk, write the
properties, flush and close), medians of ``--repeats`` interleaved runs:

* ``fly``: the X-15 at its reference condition under a lateral LQI law
  (designed on its exact linearization), a roll step and a sideslip step,
  flown on the compiled path with the linear prediction beside it, as a
  closed-loop command does; recorded after the flight (``Recorder.log_closed_loop``)
  and streamed from a recorder thread while it flies (``flightsim.recording.streaming``);
* ``fly_python``: the same flight through the Python-plugin path;
* ``simulate``: the F-86 open loop from its reference state (``flightsim simulate``'s
  flight, recorded with ``record_simulation``).

These are timed in one process after a warm-up, so Rerun's import (about half a
second, once per process) is not in them. ``--cli`` times whole commands with
``--no-rrd`` and with ``--rrd``, interleaved: ``flightsim simulate``, ``flightsim fly
f86-glidepath-airspeed --quick`` and the README's main job ``flightsim fly
x15-lateral-decoupling``. There a second process, started first thing, imports Rerun and
writes each flight while the command flies the next, joining them into the run's file as
they come (``flightsim.scenario.recording``), so what the recording adds is its share of the
machine while both run, the flights that end a run (written after it flew them) and the
summary at the end, and, for a command shorter than Rerun's import (``simulate``: under a
second), the rest of that import.

``--checksums`` times the recordings with and without their per-chunk checksums.

Usage: python tools/bench_recording.py [--quick] [--json] [--repeats N] [--seconds S] [--chunk S]
                                       [--cli] [--cli-repeats N] [--cli-only simulate|fly|main] [--no-flights]
                                       [--checksums]
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from flightsim.core.units import DEG


def x15_closed_loop(seconds: float):
    """A function flying the X-15 LQI flight on a path, and the flight's channels."""
    from flightsim.analysis.linearize import linearize
    from flightsim.analysis.trim import trim
    from flightsim.autopilots.linear_autopilot import LinearAutopilot
    from flightsim.autopilots.lqi import lqi_law
    from flightsim.closedloop.flight import fly
    from flightsim.closedloop.profiles import Step
    from flightsim.core.model import load_aircraft
    from flightsim.core.params import build

    params = build(load_aircraft("x15"))
    ref = params.aircraft.reference
    tp = trim(params, speed_ft_s=ref["speed"].value, altitude_ft=ref["altitude"].value, gamma_deg=0.0)
    lat_states = ["beta", "p", "r", "phi"]
    lat = linearize(tp, states=lat_states, inputs=["aileron", "rudder"])
    plant = linearize(tp, states=lat_states + ["act_aileron", "act_rudder"], inputs=["aileron", "rudder"],
                      outputs=lat_states)
    law = lqi_law(lat, ["phi", "beta"], [10.0, 1.0, 1.0, 10.0], [4.0, 4.0])
    ap = LinearAutopilot(law, rate_hz=100.0, method="zoh")
    commands = {"phi": Step(5 * DEG, 0.5), "beta": Step(1 * DEG, 0.5 * seconds)}

    def go(path: str, **kwargs):
        return fly(params, tp, ap, commands, duration=seconds, linear=plant, path=path, **kwargs)

    go.autopilot = ap
    return params, go


def record_closed_loop(flight, path: Path) -> None:
    from flightsim.recording.recorder import Recorder, closed_loop_channels

    with Recorder(path) as rec:
        rec.begin(flight.log.params, channels=closed_loop_channels(flight), properties={"kind": "benchmark"},
                  summary="# benchmark flight\n")
        rec.log_closed_loop(flight)


def best(fn, repeats: int) -> float:
    """The least wall time of ``repeats`` calls, s."""
    out = math.inf
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        out = min(out, time.perf_counter() - t)
    return out


def medians(fns: dict, repeats: int) -> dict:
    """Median wall time of each function, s, the calls interleaved (a, b, c, a, b, c, ...) so that
    the machine's load (2 shared cores) falls on all of them alike."""
    times = {k: [] for k in fns}
    for _ in range(repeats):
        for k, fn in fns.items():
            t = time.perf_counter()
            fn()
            times[k].append(time.perf_counter() - t)
    return {k: float(np.median(v)) for k, v in times.items()}


def streamed(params, go, path_kind: str, out: Path, chunk_s: float) -> None:
    """Fly while a background recorder streams the flight to ``out`` (returns once the file is closed)."""
    from flightsim.recording.streaming import BackgroundRecorder, FlightStream, channels_of

    rec = BackgroundRecorder(out)
    ap = go.autopilot
    rec.begin(params, channels=channels_of(ap, params), properties={"kind": "benchmark"},
              summary="# benchmark flight\n")
    with rec:
        f = go(path_kind, on_chunk=FlightStream(rec), chunk_s=chunk_s)
        rec.status = f.reason


def measure(seconds: float, repeats: int, chunk_s: float) -> dict:
    """Flight and recording wall times of the three flights, s, and the overhead, %."""
    import rerun  # noqa: F401  (imported once here, so that no figure below holds it)
    from flightsim.cli.main import build_parser
    from flightsim.cli.simulate import record_simulation, simulate_from_args

    res = {}
    params, go = x15_closed_loop(seconds)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "bench.rrd"
        for key, path in (("fly", "compiled"), ("fly_python", "python")):
            flight = go(path)                      # warm-up (compilation caches, first calls)
            record_closed_loop(flight, out)
            streamed(params, go, path, out, chunk_s)
            m = medians({
                "flight": lambda path=path: go(path),
                "after": lambda path=path: record_closed_loop(go(path), out),
                "streamed": lambda path=path: streamed(params, go, path, out, chunk_s),
            }, repeats)
            res[key] = {"rows": len(flight.t), "flight_s": m["flight"],
                        "recording_s": m["after"] - m["flight"],
                        "overhead_percent": 100.0 * (m["after"] / m["flight"] - 1.0),
                        "streamed_s": m["streamed"],
                        "streamed_overhead_percent": 100.0 * (m["streamed"] / m["flight"] - 1.0),
                        "rrd_bytes": out.stat().st_size}
        args = build_parser().parse_args(["simulate", "f86", "--no-trim", "--duration", str(seconds)])
        log = simulate_from_args(args)
        record_simulation(log, args, out)
        m = medians({"flight": lambda: simulate_from_args(args),
                     "after": lambda: record_simulation(simulate_from_args(args), args, out)}, repeats)
        res["simulate"] = {"rows": len(log), "flight_s": m["flight"], "recording_s": m["after"] - m["flight"],
                           "overhead_percent": 100.0 * (m["after"] / m["flight"] - 1.0),
                           "rrd_bytes": out.stat().st_size}
    return res


def measure_checksums(seconds: float, repeats: int) -> dict:
    """What the per-chunk checksums (:mod:`flightsim.recording.integrity`) cost: the same flown
    flights recorded to a file with them and with the checksum calls made no-ops, interleaved, s."""
    import rerun  # noqa: F401  (imported once here, so that no figure below holds it)
    from flightsim.cli.main import build_parser
    from flightsim.cli.simulate import simulate_from_args
    from flightsim.recording import recorder
    from flightsim.recording.recorder import record_flight_log

    params, go = x15_closed_loop(seconds)
    flight = go("compiled")
    log = simulate_from_args(build_parser().parse_args(["simulate", "f86", "--no-trim", "--duration",
                                                        str(seconds)]))
    real = (recorder.column_checksum, recorder.Recorder._send_checksums)

    def off(fn):
        def run():
            recorder.column_checksum, recorder.Recorder._send_checksums = (lambda *a: 0), (lambda self: None)
            try:
                fn()
            finally:
                recorder.column_checksum, recorder.Recorder._send_checksums = real
        return run

    res = {}
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "bench.rrd"
        for key, fn in (("fly", lambda: record_closed_loop(flight, out)),
                        ("simulate", lambda: record_flight_log(log, out))):
            fn()
            off(fn)()
            m = medians({"with": fn, "without": off(fn)}, repeats)
            res[key] = {"with_s": m["with"], "without_s": m["without"],
                        "overhead_percent": 100.0 * (m["with"] / m["without"] - 1.0)}
    return res


#: whole commands timed by --cli (each run with --no-rrd and with --rrd)
CLI_COMMANDS = {
    "simulate": ["simulate", "f86", "--no-trim", "--duration", "{seconds}"],
    "fly": ["fly", "f86-glidepath-airspeed", "--quick"],
    "main": ["fly", "x15-lateral-decoupling"],
}


def measure_cli(seconds: float, repeats: int, only: list[str] | None = None) -> dict:
    """Whole ``flightsim`` commands, with and without their recording (Rerun's import included), s."""
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for key, words in CLI_COMMANDS.items():
            if only and key not in only:
                continue
            base = [sys.executable, "-m", "flightsim.cli.main"] + [w.format(seconds=seconds) for w in words]

            def run(extra, base=base):
                """Wall time and CPU time (user + system, of the command and every process it
                waited for: the recording process, the rerun tool) of one run, s."""
                try:
                    import resource
                except ImportError:  # not on Unix: no CPU times
                    resource = None
                r0 = resource.getrusage(resource.RUSAGE_CHILDREN) if resource else None
                t0 = time.perf_counter()
                subprocess.run(base + extra, cwd=tmp, check=False, capture_output=True)
                wall = time.perf_counter() - t0
                if resource is None:
                    return wall, math.nan
                r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
                return wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)

            run(["--no-rrd"])
            pairs, cpu = [], []
            for _ in range(repeats):  # interleaved: the machine's drift hits both alike
                (wa, ca), (wb, cb) = run(["--no-rrd"]), run(["--rrd", "f.rrd"])
                pairs.append((wa, wb))
                cpu.append((ca, cb))
            without = float(np.median([p[0] for p in pairs]))
            with_ = float(np.median([p[1] for p in pairs]))
            out[key] = {"command": " ".join(["flightsim"] + base[3:]), "without_s": without,
                        "with_s": with_, "overhead_percent": 100.0 * (with_ / without - 1.0),
                        "paired_overhead_percent": 100.0 * float(np.median([b / a - 1.0 for a, b in pairs])),
                        "cpu_without_s": float(np.median([c[0] for c in cpu])),
                        "cpu_with_s": float(np.median([c[1] for c in cpu])), "runs": repeats}
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 s flights, 1 repeat (a smoke test)")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--seconds", type=float, default=30.0, help="simulated time per flight, s")
    ap.add_argument("--chunk", type=float, default=None,
                    help="simulated time per streamed chunk, s (default: the file recorder's, "
                         "flightsim.recording.streaming.FILE_CHUNK_S)")
    ap.add_argument("--cli", action="store_true", help="also time whole commands (simulate, fly)")
    ap.add_argument("--cli-repeats", type=int, default=None,
                    help="interleaved runs of each whole command (default: repeats/2, 3 to 7)")
    ap.add_argument("--cli-only", action="append", choices=sorted(CLI_COMMANDS), default=None,
                    help="time only this whole command (repeatable): simulate, fly (the F-86 "
                         "scenario, quick) or main (the README's main job)")
    ap.add_argument("--checksums", action="store_true",
                    help="also time the recordings with and without their per-chunk checksums")
    ap.add_argument("--no-flights", action="store_true",
                    help="skip the in-process flights (with --cli: whole commands only)")
    a = ap.parse_args(argv)
    from flightsim.recording.streaming import FILE_CHUNK_S

    seconds, repeats = (2.0, 1) if a.quick else (a.seconds, a.repeats)
    chunk = a.chunk or FILE_CHUNK_S
    res = {"seconds": seconds, "repeats": repeats, "chunk_s": chunk,
           "flights": {} if a.no_flights else measure(seconds, repeats, chunk)}
    if a.checksums:
        res["checksums"] = measure_checksums(seconds, repeats)
    if a.cli or a.cli_only:
        res["cli"] = measure_cli(seconds, a.cli_repeats or max(3, min(7, repeats // 2)), a.cli_only)
    if a.json:
        print(json.dumps(res, indent=2))
        return 0
    if res["flights"]:
        print(f"Recording overhead, {seconds:g} s flights, medians of {repeats} interleaved runs:")
        print(f"  {'flight':12s} {'rows':>6s} {'flight [s]':>11s} {'+after [s]':>11s} {'overhead':>9s} "
              f"{'streamed [s]':>13s} {'overhead':>9s} {'file':>8s}")
        for k, r in res["flights"].items():
            st = (f"{r['streamed_s']:13.4f} {r['streamed_overhead_percent']:8.1f}%" if "streamed_s" in r
                  else f"{'-':>13s} {'-':>9s}")
            print(f"  {k:12s} {r['rows']:6d} {r['flight_s']:11.4f} {r['recording_s']:11.4f} "
                  f"{r['overhead_percent']:8.1f}% {st} {r['rrd_bytes'] / 1e6:6.2f}MB")
        print(f"  after: recorded once the flight is over; streamed: recorded from a thread while it flies "
              f"({chunk:g} s chunks), until the file is closed")
    for k, c in res.get("checksums", {}).items():
        print(f"  {k} recorded (after the flight) with its checksums {c['with_s']:.4f} s, without "
              f"{c['without_s']:.4f} s: {c['overhead_percent']:+.1f}% (medians of {repeats} interleaved)")
    for c in res.get("cli", {}).values():
        print(f"  {c['command']} (whole command, medians of {c['runs']}): {c['without_s']:.3f} s without, "
              f"{c['with_s']:.3f} s with a recording ({c['overhead_percent']:+.1f}%; median of the "
              f"interleaved pairs' ratios {c['paired_overhead_percent']:+.1f}%); CPU time (all its "
              f"processes) {c['cpu_without_s']:.2f} s without, {c['cpu_with_s']:.2f} s with")
    return 0


if __name__ == "__main__":
    sys.exit(main())
