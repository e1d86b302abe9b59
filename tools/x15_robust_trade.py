"""The X-15 lateral law's robustness trade: the thesis's design, today's and the robust one.

For each design of ``scenarios/x15_lateral_decoupling.py`` (the thesis's, without actuators;
today's, with the actuators; the delay-model one, with actuators and a delay model; the robust
one, judged, with the delay model, integral action and its own roots): the off-axis
peak of the sampled linear loop at 0, 1 and 2 frames of computation delay (0: flightsim's
plant, 1: JSBSim's), the disk margins and delay margins at the plant input (the plant with its
actuators; autopilots/margins.py), and the campaign pass probability with its 95 %
Clopper-Pearson interval, with the default dispersions and with the computation delay alone.
Then the search over the delay-model law's extra roots and modelled delay that chose it, and
the search over the robust law's triple roots (nominal interaction, margins, and the off-axis
peak with a rolling-moment derivative off by two sigma of the default dispersions).

    python tools/x15_robust_trade.py [-n 200] [--seed 0] [--workers 2] [--out runs/x15-robust-trade]
                                     [--no-campaign] [--json]

Writes ``trade.json``, ``trade.txt`` and ``trade.png`` into ``--out``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import control as ct
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pyarrow.parquet as pq  # noqa: E402
from flightsim.analysis.linearize import linearize  # noqa: E402
from flightsim.analysis.statistics import clopper_pearson  # noqa: E402
from flightsim.autopilots import delay_decoupling as dd  # noqa: E402
from flightsim.autopilots import margins as mg  # noqa: E402
from flightsim.campaign import dispersions as dsp  # noqa: E402
from flightsim.campaign import engine  # noqa: E402
from flightsim.campaign.sample import prepare  # noqa: E402
from flightsim.core.model import load_aircraft  # noqa: E402
from flightsim.core.params import build  # noqa: E402
from flightsim.scenarios import x15_lateral_decoupling as x15  # noqa: E402

KEYS = ("thesis", "augmented", "delay", "robust")
LABELS = {"thesis": "thesis (no actuators)", "augmented": "today (actuators)",
          "delay": "delay model (+ loop delay)", "robust": "robust (+ integral action)"}
#: two sigma of the default file's rolling-moment derivative errors, as factors on the linear
#: plant's p-row entries (stability axes: act_rudder, act_aileron, beta), for the integral search
MOMENT_ERRORS = {"Cl_rudder -40 %": ("act_rudder", 0.6), "Cl_rudder +40 %": ("act_rudder", 1.4),
                 "Cl_aileron +20 %": ("act_aileron", 1.2), "Cl_beta +30 %": ("beta", 1.3)}
FILES = {"default": x15.DEFAULT_DISPERSIONS, "delay": "x15_lateral_decoupling.delay.dispersions.toml"}
DELAYS = (0.0, 1.0, 2.0)


def margins(plant: ct.StateSpace, ctrl: ct.StateSpace, integral=None) -> dict:
    """Disk and delay margins at the plant input (of ``integral``, an IntegralDecoupling, on its
    own grid)."""
    rb = integral.robustness() if integral is not None else mg.robustness(
        [mg.LoopBreak("plant input", dd.loop_at_plant_input(plant, ctrl), list(plant.input_labels))])
    dm = rb.disk_margins()
    per, alls = rb.delay_margins()
    a = dm.all_loops
    return {"stable": dm.stable, "disk_alpha": a.alpha, "disk_gain_db": list(a.gain_margin_db),
            "disk_phase_deg": a.phase_margin_deg,
            "disk_alpha_loop_at_a_time": {m.channel: m.alpha for m in dm.loop_at_a_time},
            "delay_margin_ms": 1e3 * alls.delay_margin_s,
            "delay_margin_per_loop_ms": {d.channel: 1e3 * d.delay_margin_s for d in per}}


def campaign(key: str, which: str, n: int, seed: int, workers: int, out: Path) -> dict:
    """Fly the scenario's campaign with design ``key`` and dispersion file ``which``."""
    case = x15.SCENARIO.campaign_case(law_key=key)
    disp = dsp.load(x15.HERE / FILES[which], case)
    t0 = time.perf_counter()
    run = engine.run(prepare(case), disp, n, seed, out / f"campaign-{key}-{which}", workers=workers)
    passed = int(np.sum(pq.read_table(run.table, columns=["passed"]).column("passed").to_numpy()))
    lo, hi = clopper_pearson(passed, n)
    return {"n": n, "passed": passed, "pass_probability": passed / n, "ci": [lo, hi],
            "wall_s": time.perf_counter() - t0, "table": str(run.table)}


def trade(args) -> dict:
    params = build(load_aircraft("x15"))
    tp = x15.reference_trim(params)
    k_q, _, _ = x15.pitch_damper_gain(tp)
    laws = x15.lateral_laws(tp, k_q)
    states = x15.LAT + x15.ACT
    plant = linearize(tp, states=states, axes="stability", inputs=["aileron", "rudder"],
                      outputs=list(x15.CHANNELS)).sys
    dt = 1.0 / x15.RATE_HZ
    rows = {}
    for key in KEYS:
        ctrl = x15.lateral_controller(laws[key])
        inter = {}
        for q in DELAYS:
            pk = dd.sampled_step_peaks(plant, ctrl, dt, x15.CAMPAIGN_DURATION, q, substeps=1)
            inter[q] = 100 * pk["beta"]["phi"]
        il = laws[key].delay if isinstance(laws[key].delay, dd.IntegralDecoupling) else None
        rows[key] = {"label": LABELS[key], "interaction_pct": inter, **margins(plant, ctrl, il),
                     "campaign": {}}
        if not args.no_campaign:
            for which in FILES:
                print(f"campaign: {LABELS[key]}, {which} dispersions, n = {args.n}", file=sys.stderr)
                rows[key]["campaign"][which] = campaign(key, which, args.n, args.seed, args.workers,
                                                        args.out)
    cands = dd.search(plant, {"phi": list(x15.PHI_ROOTS), "beta": list(x15.BETA_ROOTS)},
                      x15.SEARCH_EXTRA_ROOTS, x15.SEARCH_TAUS_S, dt, 20.0, DELAYS,
                      {"phi": 1.0, "beta": 1.0}, commands=["beta"])
    search = [{"phi_root": c.extra_roots["phi"], "beta_root": c.extra_roots["beta"],
               "tau_ms": 1e3 * c.tau_s, "interaction_pct": {q: 100 * v for q, v in c.interaction.items()},
               "worst_pct": 100 * c.worst, "disk_alpha": c.disk_alpha,
               "delay_margin_ms": 1e3 * c.delay_margin_s} for c in cands]
    integral = []
    for pr in x15.INTEGRAL_SEARCH["phi"]:
        for br in x15.INTEGRAL_SEARCH["beta"]:
            law = dd.design_integral(plant, x15.robust_roots(pr, br), x15.DESIGN_DELAY_S,
                                     x15.ROBUST_COMMAND_FILTER_S)
            ctrl = law.controller()
            inter = {q: 100 * max(v for c, row in dd.sampled_step_peaks(plant, ctrl, dt, 20.0, q,
                                                                         substeps=1).items()
                                  for o, v in row.items() if o != c) for q in DELAYS}
            pert = {}
            for name, (state, factor) in MOMENT_ERRORS.items():
                A = np.array(plant.A, float)
                A[list(plant.state_labels).index("p"), list(plant.state_labels).index(state)] *= factor
                P = ct.ss(A, plant.B, plant.C, plant.D, states=plant.state_labels,
                          inputs=plant.input_labels, outputs=plant.output_labels)
                pk = dd.sampled_step_peaks(P, ctrl, dt, 20.0, 1.0, substeps=1)
                pert[name] = 100 * max(v for c, row in pk.items() for o, v in row.items() if o != c)
            integral.append({"phi_root": pr, "beta_root": br, "interaction_pct": inter,
                             "moment_error_pct": pert, **margins(plant, None, law)})
    pick = dd.choose(cands, x15.SEARCH_TOLERANCE)
    chosen = {"phi_root": pick.extra_roots["phi"], "beta_root": pick.extra_roots["beta"],
              "tau_ms": 1e3 * pick.tau_s}
    scenario = {"phi_root": x15.DELAY_PHI_ROOT, "beta_root": x15.DELAY_BETA_ROOT,
                "tau_ms": 1e3 * x15.DESIGN_DELAY_S}
    return {"designs": rows, "search": search, "chosen": chosen, "scenario": scenario,
            "integral_search": integral,
            "scenario_is_chosen": all(abs(chosen[k] - scenario[k]) < 1e-9 for k in chosen)}


def _ci(c: dict | None) -> str:
    if not c:
        return "-"
    return f"{c['passed']}/{c['n']} [{c['ci'][0]:.3f}, {c['ci'][1]:.3f}]"


def text(res: dict) -> str:
    head = ["design", "phi/beta %, 0 fr", "1 fr", "2 fr", "disk alpha", "disk gain dB",
            "disk phase deg", "delay margin ms", "P pass default", "P pass delay only"]
    lines = []
    for r in res["designs"].values():
        i = r["interaction_pct"]
        g = r["disk_gain_db"]
        lines.append([r["label"], f"{i[0.0]:.3g}", f"{i[1.0]:.3g}", f"{i[2.0]:.3g}",
                      f"{r['disk_alpha']:.3g}", f"[{g[0]:+.2f}, {g[1]:+.2f}]",
                      f"{r['disk_phase_deg']:.3g}", f"{r['delay_margin_ms']:.3g}",
                      _ci(r["campaign"].get("default")), _ci(r["campaign"].get("delay"))])
    w = [max(len(h), *(len(row[k]) for row in lines)) for k, h in enumerate(head)]
    out = ["  ".join(h.ljust(w[k]) for k, h in enumerate(head))]
    out += ["  ".join(c.ljust(w[k]) for k, c in enumerate(row)) for row in lines]
    out.append("interaction: peak |phi| over a 1 deg beta step / step, sampled linear loop, 30 s, "
               "0/1/2 frames of computation delay (flightsim's plant has 0, JSBSim's 1); margins "
               "at the plant input, all loops at once; P pass: passes/n [95 % Clopper-Pearson]")
    out.append("search (delay-model law: extra roots and modelled delay), best first:")
    for s in res["search"][:8]:
        i = s["interaction_pct"]
        out.append(f"  phi {s['phi_root']:g}, beta {s['beta_root']:g}, tau {s['tau_ms']:g} ms: "
                   f"{i[0.0]:.3g} / {i[1.0]:.3g} / {i[2.0]:.3g} %, disk alpha {s['disk_alpha']:.3g}, "
                   f"delay margin {s['delay_margin_ms']:.3g} ms")
    c = res["chosen"]
    out.append(f"chosen (within {100 * x15.SEARCH_TOLERANCE:g} points of the best worst case: largest "
               f"disk margin, then delay margin, then slowest roots): phi {c['phi_root']:g}, beta "
               f"{c['beta_root']:g}, tau {c['tau_ms']:g} ms; the scenario's law "
               f"{'is' if res['scenario_is_chosen'] else 'is NOT'} this one")
    out.append("search (robust law: phi and beta triple roots, 1 s command filters): nominal "
               "interaction 0/1/2 fr, worst with a rolling-moment derivative 2 sigma off (1 fr), margins")
    for s in res.get("integral_search", []):
        i = s["interaction_pct"]
        out.append(f"  phi {s['phi_root']:g}, beta {s['beta_root']:g}: {i[0.0]:.2g} / {i[1.0]:.2g} / "
                   f"{i[2.0]:.2g} %, moment error {max(s['moment_error_pct'].values()):.3g} %, disk "
                   f"alpha {s['disk_alpha']:.3g}, delay margin {s['delay_margin_ms']:.3g} ms")
    out.append(f"the scenario's robust law: phi {x15.ROBUST_PHI_ROOT:g}, beta {x15.ROBUST_BETA_ROOT:g} "
               "(faster phi roots answer the moment errors, at the cost of delay margin; the pick "
               "among the fast candidates is the campaign's, scenarios/x15_lateral_decoupling.py)")
    return "\n".join(out)


def png(res: dict, path: Path) -> Path:
    rows = list(res["designs"].values())
    names = [r["label"].replace(" (", "\n(") for r in rows]
    x = np.arange(len(rows))
    fig, ax = plt.subplots(2, 2, figsize=(12, 8))
    a = ax[0, 0]
    for k, q in enumerate(DELAYS):
        a.bar(x + (k - 1) * 0.25, [max(r["interaction_pct"][q], 1e-6) for r in rows], 0.25,
              label=f"{q:g} frame{'s' if q != 1 else ''} of delay")
    a.axhline(100 * x15.INTERACTION_LIMIT, color="k", ls="--", lw=1, label="limit 2 %")
    a.set_yscale("log")
    a.set_ylabel("peak |phi| / beta step [%]")
    a.set_title("interaction, sampled linear loop (0 fr: flightsim, 1 fr: JSBSim)")
    a.legend(fontsize=8)
    a = ax[0, 1]
    a.bar(x, [r["delay_margin_ms"] for r in rows], color="tab:green")
    a.set_ylabel("delay margin [ms]")
    a.set_title("delay margin, both loops at the plant input")
    a = ax[1, 0]
    al = [r["disk_alpha"] for r in rows]
    a.bar(x, al, 0.5, color="tab:purple")
    for k, r in enumerate(rows):
        a.annotate(f"gain +-{r['disk_gain_db'][1]:.2g} dB\nphase +-{r['disk_phase_deg']:.3g} deg",
                   (x[k], al[k]), ha="center", va="bottom", fontsize=8, xytext=(0, 3),
                   textcoords="offset points")
    a.set_ylim(0, 1.3 * max(al))
    a.set_ylabel("disk margin alpha (all loops)")
    a.set_title("disk margins at the plant input (gain and phase together)")
    a = ax[1, 1]
    for k, which in enumerate(FILES):
        p, lo, hi = [], [], []
        for r in rows:
            c = r["campaign"].get(which)
            p.append(c["pass_probability"] if c else np.nan)
            lo.append(c["pass_probability"] - c["ci"][0] if c else 0)
            hi.append(c["ci"][1] - c["pass_probability"] if c else 0)
        a.bar(x + (k - 0.5) * 0.35, p, 0.35, yerr=[lo, hi], capsize=4,
              label=f"{which} dispersions")
        for j, r in enumerate(rows):
            c = r["campaign"].get(which)
            if c:
                a.annotate(f"{c['passed']}/{c['n']}", (x[j] + (k - 0.5) * 0.35, c["ci"][1]),
                           ha="center", va="bottom", fontsize=7, xytext=(0, 2),
                           textcoords="offset points")
    a.axhline(0.95, color="k", ls="--", lw=1, label="requirement 0.95 (lower bound)")
    a.set_ylim(0, 1.05)
    a.set_ylabel("pass probability (95 % CI)")
    n = next((c["n"] for r in rows for c in r["campaign"].values()), None)
    a.set_title(f"campaign pass probability{f', n = {n}' if n else ' (not flown)'}")
    a.legend(fontsize=8)
    for a in ax.ravel():
        a.set_xticks(x, names, fontsize=8)
    fig.suptitle("X-15 lateral decoupling: the thesis's design, today's, the delay-model one and the "
                 "robust one")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("-n", type=int, default=200, help="campaign samples per design and file (default 200)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path("runs/x15-robust-trade"))
    ap.add_argument("--no-campaign", action="store_true", help="margins and linear figures only")
    ap.add_argument("--json", action="store_true", help="print the result as JSON")
    args = ap.parse_args(argv)
    if args.n < 1:
        print(f"x15_robust_trade: -n: expected a positive sample count, got {args.n}", file=sys.stderr)
        return 2
    res = trade(args)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "trade.json").write_text(json.dumps(res, indent=1, default=_jsonable) + "\n")
    (args.out / "trade.txt").write_text(text(res) + "\n")
    res["png"] = str(png(res, args.out / "trade.png"))
    print(json.dumps(res, indent=1, default=_jsonable) if args.json else text(res) + f"\n{res['png']}")
    return 0


def _jsonable(o):
    if isinstance(o, float) and not math.isfinite(o):
        return None
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(type(o).__name__)


if __name__ == "__main__":
    sys.exit(main())
