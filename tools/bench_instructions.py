"""Benchmark: the work of the compiled paths in instructions, before and after a change, in one run.

Wall-clock medians on a shared machine move by tens of percent from run to run, too much to
show that a restructuring lost nothing. Instruction counts do not: each case is counted
under valgrind's callgrind as the difference between two measured calls of different size
(N1 and N2 steps, or K1 and K2 calls), so interpreter start-up, imports, kernel loading and
each call's fixed set-up cancel. The cases are tools/bench.py's: the F-86 free flight (every
state and output logged), the F-86 and X-15 LQI closed loops (compiled path), the F-86 full
trim and its 12-state linearization; and tools/bench_campaign.py's: samples of the X-15
campaign with its default dispersions (18,000 steps a sample; left out for a tree without
campaigns).

The run measures two trees: this checkout ("after") and ``--before REV`` (default
``d10eb4e^``, the commit before the layered layout), checked out into a temporary
``git worktree`` with its own venv and numba cache. The measured snippet is this file run as
a child by each tree's interpreter; the old tree's flat modules are reached through a small
adapter (:data:`LAYOUTS`, module names only: both trees have the same public calls).

Under valgrind the CPU reports a smaller feature set, so numba would not reuse the kernels
cached for the host CPU; the counted runs compile (natively, once) and load kernels for
valgrind's CPU (``NUMBA_CPU_NAME``/``NUMBA_CPU_FEATURES`` set to what valgrind reports), the
same target for both trees. Each count is taken twice (N1 before and after N2) and the
printed spread is their difference. Beside the counts: wall-clock medians of the same cases
(host CPU, trees alternated over ``--rounds``) and JSBSim's times from tools/bench.py's
functions (wall only: JSBSim is the same library in both trees). ``OPENBLAS_NUM_THREADS=1``
in every child: the old tree set it on import, the new one on the command line.

Usage: python tools/bench_instructions.py [--json] [--before REV] [--workdir DIR] [--rounds N]
       [--no-jsbsim] [--tiny]
"""

from __future__ import annotations

import argparse
import gc
import importlib
import importlib.util
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
DEFAULT_BEFORE = "d10eb4e^"
CASES = ("free_flight", "f86_closed_loop", "x15_closed_loop", "trim", "linearize", "x15_campaign")
#: what a case's size counts
UNITS = {"free_flight": "step", "f86_closed_loop": "step", "x15_closed_loop": "step",
         "trim": "call", "linearize": "call", "x15_campaign": "sample"}
DT = 0.005  # tools/bench.py's step
RATE_HZ = 100.0
#: counted sizes (N1, N2) per case, full and --tiny
SIZES = {"free_flight": (200, 2200), "f86_closed_loop": (200, 2200), "x15_closed_loop": (200, 2200),
         "trim": (1, 4), "linearize": (1, 4), "x15_campaign": (2, 6)}
TINY_SIZES = {"free_flight": (20, 220), "f86_closed_loop": (20, 220), "x15_closed_loop": (20, 220),
              "trim": (1, 2), "linearize": (1, 2), "x15_campaign": (1, 2)}
#: the module of each name in each layout (the adapter for the tree before the layered layout)
LAYOUTS = {
    "layered": {"trim": "flightsim.analysis.trim", "linearize": "flightsim.analysis.linearize",
                "model": "flightsim.core.model", "params": "flightsim.core.params",
                "state": "flightsim.core.state", "simulate": "flightsim.core.simulate",
                "flight": "flightsim.closedloop.flight", "profiles": "flightsim.closedloop.profiles"},
    "flat": {"trim": "flightsim.trim", "linearize": "flightsim.linearize", "model": "flightsim.model",
             "params": "flightsim.params", "state": "flightsim.state", "simulate": "flightsim.simulate",
             "flight": "flightsim.flight", "profiles": "flightsim.profiles"},
}


class BenchError(Exception):
    """A tree, tool or child run that cannot be measured; the message says which and why."""


# ------------------------------------------------------------------------------ the measured snippet (child)
def _modules():
    """The modules of the tree this interpreter imports, through :data:`LAYOUTS`."""
    layout = "layered" if importlib.util.find_spec("flightsim.core") else "flat"
    mods = {k: importlib.import_module(v) for k, v in LAYOUTS[layout].items()}
    # LinearAutopilot: autopilots.base in the old tree, its own module since the split of base
    new = "flightsim.autopilots.linear_autopilot"
    mods["base"] = importlib.import_module(new if importlib.util.find_spec(new)
                                           else "flightsim.autopilots.base")
    mods["lqi"] = importlib.import_module("flightsim.autopilots.lqi")
    return layout, mods


def _cases(m) -> dict:
    """Each case as ``work(n)``: n steps of a flight, or n calls; tools/bench.py's set-ups."""
    import numpy as np  # the child's, after the tree's flightsim chose its environment

    deg = np.pi / 180.0
    f86 = m["params"].build(m["model"].load_aircraft("f86"))
    u = f86.input_vector({"throttle": 0.0685, "elevator": np.radians(0.009)})
    x0 = m["state"].make_state(f86, V=275.0, altitude=0.0, alpha=np.radians(9.481),
                               theta=np.radians(6.481), controls=u)
    cond = {"speed_ft_s": 275.0, "altitude_ft": 0.0, "gamma_deg": -3.0}
    tp86 = m["trim"].trim(f86, **cond)
    lon = m["linearize"].linearize(tp86, states=["V", "alpha", "q", "theta"], inputs=["elevator", "throttle"])
    law = m["lqi"].lqi_law(lon, {"airspeed": {"V": 1.0}, "gamma": {"theta": 1.0, "alpha": -1.0}},
                           [1e-2, 10.0, 10.0, 10.0], [1e-2, 10.0], [10.0, 1.0],
                           measured=["airspeed" if s == "V" else s for s in lon.states], name="f86-lqi")
    ap86 = m["base"].LinearAutopilot(law, rate_hz=RATE_HZ)
    cmd86 = {"airspeed": m["profiles"].Step(5.0, 1.0), "gamma": m["profiles"].Step(1 * deg, 1.0)}

    x15 = m["params"].build(m["model"].load_aircraft("x15"))
    ref = x15.aircraft.reference
    tp15 = m["trim"].trim(x15, speed_ft_s=ref["speed"].value, altitude_ft=ref["altitude"].value,
                          gamma_deg=ref["gamma"].value / deg)
    lat = m["linearize"].linearize(tp15, states=["beta", "p", "r", "phi"], inputs=["aileron", "rudder"])
    ap15 = m["base"].LinearAutopilot(m["lqi"].lqi_law(lat, ["phi", "beta"], [10.0, 1.0, 1.0, 10.0],
                                                      [4.0, 4.0]), rate_hz=RATE_HZ, method="zoh")
    cmd15 = {"phi": m["profiles"].Step(1.0 * deg, 1.0),
             "beta": m["profiles"].Doublet(0.5 * deg, 5.0, 1.0)}

    def free_flight(n):
        log = m["simulate"].simulate(f86, x0, u, n * DT, DT)
        if not (log.completed and len(log) - 1 == n):
            raise BenchError(f"the free flight flew {len(log) - 1} of {n} steps ({log.status})")

    def closed_loop(params, tp, ap, cmds):
        def work(n):
            f = m["flight"].fly(params, tp, ap, cmds, n * DT, DT, path="compiled")
            if not (f.completed and len(f.t) - 1 == n):
                raise BenchError(f"the closed loop flew {len(f.t) - 1} of {n} steps ({f.reason})")
        return work

    def calls(fn):
        def work(n):
            for _ in range(n):
                fn()
        return work

    cases = {"free_flight": free_flight,
             "f86_closed_loop": closed_loop(f86, tp86, ap86, cmd86),
             "x15_closed_loop": closed_loop(x15, tp15, ap15, cmd15),
             "trim": calls(lambda: m["trim"].trim(f86, **cond)),
             "linearize": calls(lambda: m["linearize"].linearize(tp86, "full"))}
    if importlib.util.find_spec("flightsim.campaign"):  # trees since issue 18
        cases["x15_campaign"] = _campaign_case()
    return cases


def _campaign_case():
    """n samples of the X-15 campaign with its default dispersions (tools/bench_campaign.py's
    figure: three 30 s legs a sample, 18,000 steps), one batched call."""
    from flightsim.campaign import batch
    from flightsim.campaign import dispersions as dp
    from flightsim.campaign import sample as sp
    from flightsim.scenario.discovery import get

    case = get("x15-lateral-decoupling").campaign_case()
    prep = sp.prepare(case)
    disp = dp.load(case.default_dispersions, case)

    def work(n):
        rows = batch.fly_chunk(prep, disp, 0, 0, n)
        if len(rows) != n:
            raise BenchError(f"the campaign chunk gave {len(rows)} rows for {n} samples")
    return work


def child_instructions(sizes: dict) -> list:
    """Run each case at N1, N2, N1 between markers; the parent counts what lies between them.

    A marker is a call of libc's ``getppid`` (``os.getppid``), which callgrind is told to dump
    its counters before (``--dump-before=getppid``); nothing else here calls it (the parent
    checks the count of dumps). Returns the measured (case, n) in marker order.
    """
    _, m = _modules()
    cases = _cases(m)
    order = []
    for case, (n1, n2) in sizes.items():
        if case not in cases:  # a case the tree has not got (the campaign, before issue 18)
            continue
        cases[case](n1)  # warm: kernels loaded, lazy paths taken
        for n in (n1, n2, n1):
            gc.collect()
            os.getppid()
            cases[case](n)
            os.getppid()
            order.append((case, n))
    return order


def child_wall(sizes: dict, repeats: int) -> dict:
    """Median wall seconds per step (per call) of each case at its N2, after a warm call."""
    layout, m = _modules()
    cases = _cases(m)
    out = {"layout": layout}
    for case, (n1, n2) in sizes.items():
        if case not in cases:
            continue
        cases[case](n1)
        times = []
        for _ in range(repeats):
            t = time.perf_counter()
            cases[case](n2)
            times.append((time.perf_counter() - t) / n2)
        out[case] = times
    return out


# ------------------------------------------------------------------------------ the trees (parent)
def _run(cmd, what: str, env=None, cwd=None) -> str:
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=cwd)
    if p.returncode != 0:
        tail = (p.stderr or p.stdout).strip().splitlines()[-3:]
        raise BenchError(f"{what} failed (exit {p.returncode}): {' | '.join(tail)}")
    return p.stdout


def resolve(rev: str) -> str:
    """The commit ``rev`` names in this repository."""
    p = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--verify", "-q", f"{rev}^{{commit}}"],
                       capture_output=True, text=True)
    if p.returncode != 0:
        raise BenchError(f"--before: expected a commit of {REPO}, found {rev!r}")
    return p.stdout.strip()


def prepare_before(rev: str, commit: str, workdir: Path) -> Path:
    """A worktree of ``commit`` in ``workdir/before`` and its venv; reused when already there."""
    tree, venv = workdir / "before", workdir / "venv-before"
    python = venv / "bin" / "python"
    done = workdir / "before.installed"
    if tree.exists() and done.exists() and done.read_text() == commit:
        return python
    if tree.exists():
        _run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(tree)], "git worktree remove")
    _progress(f"checking out {rev} ({commit[:10]}) and installing it into its own venv")
    _run(["git", "-C", str(REPO), "worktree", "add", "--detach", str(tree), commit], "git worktree add")
    _run([sys.executable, "-m", "venv", "--clear", str(venv)], "python -m venv")
    _run([str(python), "-m", "pip", "install", "-q", "-e", str(tree)], f"pip install -e {tree}")
    done.write_text(commit)
    return python


def remove_before(workdir: Path) -> None:
    tree = workdir / "before"
    if tree.exists():
        subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(tree)],
                       capture_output=True)


def _env(cache: Path, cpu: tuple[str, str] | None = None) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env.update(NUMBA_CACHE_DIR=str(cache), OPENBLAS_NUM_THREADS="1", PYTHONHASHSEED="0",
               JSBSIM_DEBUG="0")
    if cpu:
        env.update(NUMBA_CPU_NAME=cpu[0], NUMBA_CPU_FEATURES=cpu[1])
    return env


def _child_cmd(python: Path, mode: str, sizes: dict, repeats: int = 1) -> list:
    spec = json.dumps({"mode": mode, "sizes": sizes, "repeats": repeats})
    return [str(python), str(Path(__file__).resolve()), "--child", spec]


def _child(python: Path, mode: str, sizes: dict, env: dict, repeats: int = 1) -> str:
    return _run(_child_cmd(python, mode, sizes, repeats), f"{python} ({mode})", env=env,
                cwd=tempfile.gettempdir())


def valgrind_cpu() -> tuple[str, str]:
    """The CPU name and features LLVM sees under valgrind (what the counted kernels target)."""
    if not shutil.which("valgrind"):
        raise BenchError("valgrind: not found on PATH (needed to count instructions)")
    code = ("import llvmlite.binding as b; print(b.get_host_cpu_name()); "
            "print(b.get_host_cpu_features().flatten())")
    out = _run(["valgrind", "--tool=none", "-q", sys.executable, "-c", code], "valgrind --tool=none")
    name, features = out.strip().splitlines()[-2:]
    return name, features


def count(cmd: list, env: dict, outdir: Path) -> dict:
    """Instructions per step (call) of each case in one callgrind run of ``cmd``.

    ``cmd`` follows :func:`child_instructions`'s protocol: each measured (case, n) lies between
    two ``getppid`` calls, three per case (N1, N2, N1), and its last line of output is the
    JSON list of those (case, n) in order.
    """
    outdir.mkdir(parents=True, exist_ok=True)
    for f in outdir.glob("cg.*"):
        f.unlink()
    vg = ["valgrind", "--tool=callgrind", "--dump-before=getppid",
          f"--callgrind-out-file={outdir}/cg.%p"]
    order = json.loads(_run([*vg, *cmd], f"callgrind {cmd[0]}", env=env,
                            cwd=tempfile.gettempdir()).strip().splitlines()[-1])
    parts = {}
    for f in outdir.glob("cg.*.*"):
        text = f.read_text(errors="replace")
        if "Trigger: --dump-before=getppid" not in text:
            continue
        ir = next(int(line.split()[1]) for line in text.splitlines() if line.startswith("totals:"))
        parts[int(f.name.rsplit(".", 1)[1])] = ir
    if sorted(parts) != list(range(1, 2 * len(order) + 1)):
        raise BenchError(f"callgrind wrote {len(parts)} marker dumps for {2 * len(order)} markers "
                         f"(something else calls getppid?) in {outdir}")
    measured = {}
    for j, (case, n) in enumerate(order):
        measured.setdefault(case, []).append((n, parts[2 * j + 2]))
    out = {}
    for case, ((n1, a), (n2, b), (_, c)) in measured.items():
        a_mid = (a + c) / 2
        per = (b - a_mid) / (n2 - n1)
        out[case] = {"per_unit": per, "fixed": a_mid - n1 * per, "n1": n1, "n2": n2,
                     "ir_n1": [a, c], "ir_n2": b, "spread_per_unit": abs(a - c) / (n2 - n1)}
    return out


def jsbsim_figures(seconds: float, repeats: int) -> dict:
    """tools/bench.py's JSBSim cases (same step, rate, aircraft), wall time, this tree's bridge."""
    sys.path.insert(0, str(REPO / "tools"))
    import bench  # noqa: PLC0415  (a sibling tool, only when JSBSim figures are asked for)
    import bench_closed_loop  # noqa: PLC0415
    from flightsim.jsbsim.plant import exported_plant  # noqa: PLC0415
    from flightsim.jsbsim.runner import fly_jsbsim  # noqa: PLC0415

    free = bench.jsbsim_free_flight(seconds, repeats, DT)
    params, tp, ap, cmds = bench.f86_setup(RATE_HZ)
    plant = exported_plant(params, DT)
    try:
        fly_jsbsim(plant, tp, ap, cmds, seconds)
        cl = bench._rate(lambda: len(fly_jsbsim(plant, tp, ap, cmds, seconds).t) - 1, repeats)[0]
    finally:
        plant.close()
    tl = bench.jsbsim_trim_linearize(11)
    x15 = bench_closed_loop.jsbsim_rate(seconds, repeats, DT, RATE_HZ)
    return {"free_flight": 1.0 / free["ab4"]["steps_per_s"], "f86_closed_loop": 1.0 / cl,
            "x15_closed_loop": 1.0 / x15 if x15 else None,
            "trim": tl["jsbsim_trim_ms"] / 1e3, "linearize": tl["jsbsim_linearize_ms"] / 1e3,
            "notes": {"free_flight": "exported F-86, run() from Python, AB4",
                      "f86_closed_loop": "exported F-86 through flightsim.jsbsim.plant",
                      "x15_closed_loop": "JSBSim's stock X15 flown from Python",
                      "trim": "FGTrim do_trim(1), exported F-86", "linearize": "FGLinearization"}}


def _progress(msg: str) -> None:
    if sys.stderr.isatty() and not os.environ.get("CI"):
        print(f"bench_instructions: {msg}", file=sys.stderr, flush=True)


def run(rev: str, workdir: Path, rounds: int, repeats: int, tiny: bool, jsbsim: bool) -> dict:
    sizes = TINY_SIZES if tiny else SIZES
    before_commit = resolve(rev)
    cpu = valgrind_cpu()
    head = _run(["git", "-C", str(REPO), "rev-parse", "HEAD"], "git rev-parse HEAD").strip()
    dirty = bool(_run(["git", "-C", str(REPO), "status", "--porcelain", "--untracked-files=no"],
                      "git status").strip())
    before_py = prepare_before(rev, before_commit, workdir)
    trees = {"before": before_py, "after": Path(sys.executable)}
    wall = {t: {c: [] for c in CASES} for t in trees}
    for r in range(rounds):
        for t, py in trees.items():
            _progress(f"wall clock, round {r + 1} of {rounds}: {t}")
            res = json.loads(_child(py, "wall", sizes, _env(workdir / f"numba-{t}"), repeats)
                             .strip().splitlines()[-1])
            for c in CASES:
                wall[t][c] += res.get(c, [])
    counts = {}
    for t, py in trees.items():
        env = _env(workdir / f"numba-{t}-valgrind-cpu", cpu)
        _progress(f"compiling {t}'s kernels for valgrind's CPU ({cpu[0]})")
        _child(py, "wall", TINY_SIZES, env)  # natively: fills the cache that the counted run loads
        _progress(f"counting {t} under callgrind")
        counts[t] = count(_child_cmd(py, "instructions", sizes), env, workdir / f"callgrind-{t}")
    js = jsbsim_figures(2.0 if tiny else 10.0, 3) if jsbsim else None
    res = {"before": {"rev": rev, "commit": before_commit},
           "after": {"commit": head, "uncommitted_changes": dirty},
           "valgrind_cpu": cpu[0], "dt": DT, "rate_hz": RATE_HZ, "cases": {}}
    for c in (c for c in CASES if c in counts["before"] and c in counts["after"]):
        b, a = counts["before"][c], counts["after"][c]
        wb, wa = statistics.median(wall["before"][c]), statistics.median(wall["after"][c])
        res["cases"][c] = {
            "unit": UNITS[c], "instructions_before": b["per_unit"], "instructions_after": a["per_unit"],
            "ratio": a["per_unit"] / b["per_unit"],
            "fixed_instructions_before": b["fixed"], "fixed_instructions_after": a["fixed"],
            "spread_before": b["spread_per_unit"], "spread_after": a["spread_per_unit"],
            "counted": {"before": b, "after": a},
            "wall_s_before": wb, "wall_s_after": wa, "wall_ratio": wa / wb,
            "wall_runs": len(wall["after"][c]), "jsbsim_wall_s": js.get(c) if js else None}
    if js:
        res["jsbsim_notes"] = js["notes"]
    return res


def text(res: dict) -> str:
    lines = [f"instructions per step (per call), callgrind, kernels built for {res['valgrind_cpu']}; "
             f"before {res['before']['rev']} ({res['before']['commit'][:10]}), after "
             f"{res['after']['commit'][:10]}"
             + (" + uncommitted changes" if res["after"]["uncommitted_changes"] else ""),
             f"  {'case':21}{'before':>13}{'after':>13}{'ratio':>8}{'spread':>8}   "
             f"{'wall before':>12}{'wall after':>12}{'ratio':>7}{'JSBSim':>12}"]
    for c, r in res["cases"].items():
        js = r["jsbsim_wall_s"]
        unit = "us" if r["unit"] == "step" else "ms"
        k = 1e6 if unit == "us" else 1e3
        spread = max(r["spread_before"], r["spread_after"]) / r["instructions_before"]
        lines.append(f"  {c + '/' + r['unit']:21}{r['instructions_before']:13,.0f}"
                     f"{r['instructions_after']:13,.0f}"
                     f"{r['ratio']:8.3f}{spread:8.1%}   {r['wall_s_before'] * k:9.2f} {unit}"
                     f"{r['wall_s_after'] * k:9.2f} {unit}{r['wall_ratio']:7.2f}"
                     + (f"{js * k:9.2f} {unit}" if js else f"{'-':>12}"))
    lines.append("  ratio: after / before (below 1: fewer instructions, less time); spread: the two N1 "
                 "counts' difference per step, over before's count; wall: medians of "
                 f"{next(iter(res['cases'].values()))['wall_runs']} runs per tree, host CPU")
    fixed = ", ".join(f"{c} {r['fixed_instructions_before'] / 1e6:.2f} -> "
                      f"{r['fixed_instructions_after'] / 1e6:.2f}" for c, r in res["cases"].items())
    lines.append(f"  fixed cost of a call, M instructions (before -> after): {fixed}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print JSON")
    ap.add_argument("--before", default=DEFAULT_BEFORE, metavar="REV",
                    help=f"the tree to compare against (default {DEFAULT_BEFORE})")
    ap.add_argument("--workdir", type=Path, default=None,
                    help="keep the before tree, venvs, caches and counts here and reuse them "
                         "(default: a temporary folder, removed)")
    ap.add_argument("--rounds", type=int, default=2, help="wall-clock rounds, trees alternated (default 2)")
    ap.add_argument("--repeats", type=int, default=5, help="wall-clock runs per case per round (default 5)")
    ap.add_argument("--no-jsbsim", action="store_true", help="skip JSBSim's wall-clock figures")
    ap.add_argument("--tiny", action="store_true", help="small sizes (a smoke run)")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        spec = json.loads(args.child)
        sizes = {k: tuple(v) for k, v in spec["sizes"].items()}
        out = (child_instructions(sizes) if spec["mode"] == "instructions"
               else child_wall(sizes, spec["repeats"]))
        print(json.dumps(out))
        return 0
    if args.rounds < 1 or args.repeats < 1:
        print("bench_instructions: --rounds and --repeats must be at least 1", file=sys.stderr)
        return 2
    workdir = args.workdir or Path(tempfile.mkdtemp(prefix="bench_instructions-"))
    workdir.mkdir(parents=True, exist_ok=True)
    try:
        res = run(args.before, workdir.resolve(), args.rounds, args.repeats, args.tiny, not args.no_jsbsim)
    except BenchError as exc:
        print(f"bench_instructions: {exc}", file=sys.stderr)
        return 2
    finally:
        if args.workdir is None:
            remove_before(workdir)
            shutil.rmtree(workdir, ignore_errors=True)
    print(json.dumps(res, indent=2) if args.json else text(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
