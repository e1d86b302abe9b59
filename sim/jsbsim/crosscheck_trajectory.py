"""The cross-check's trajectories: a free and a doublet response flown by both simulators, their
largest differences beside JSBSim's integration error, ours and the flat planet's residual; and
the overlay plot.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
from flightsim.core.aircraft import Aircraft
from flightsim.core.params import Params
from flightsim.core.simulate import simulate
from flightsim.core.state import make_state
from flightsim.core.units import DEG, wrap_angle
from flightsim.jsbsim.crosscheck_report import TRAJ_STATES, Check
from flightsim.jsbsim.export import export_jsbsim
from flightsim.jsbsim.session import CrossCheckError, JSBSimSession


def doublets(ac: Aircraft, u_trim: np.ndarray, params: Params, amplitude: float = 1 * DEG,
              start: float = 1.0, width: float = 1.0, gap: float = 1.0) -> Callable[[float], np.ndarray]:
    """Commands: the trim, plus one doublet per surface in turn (+a for width s, -a for width s)."""
    plan = []
    t0 = start
    for name, c in ac.controls.items():
        if c.kind != "surface":
            continue
        a = min(amplitude, 0.25 * (c.max - c.min))
        plan.append((params.input_index(name), t0, a))
        t0 += 2 * width + gap

    def u(t: float) -> np.ndarray:
        v = u_trim.copy()
        tt = t + 1e-9
        for i, ts, a in plan:
            if ts <= tt < ts + width:
                v[i] += a
            elif ts + width <= tt < ts + 2 * width:
                v[i] -= a
        return v
    return u


def free_start(params: Params, tp) -> np.ndarray:
    fl = tp.flight
    # small enough that the X-15's slowly divergent spiral keeps it in its envelope for 60 s
    return make_state(params, V=fl["V"], altitude=fl["altitude"], alpha=fl["alpha"] + 0.5 * DEG,
                      beta=fl["beta"] + 0.25 * DEG, phi=fl["phi"], theta=fl["theta"], psi=fl["psi"],
                      p=0.5 * DEG, q=0.25 * DEG, r=-0.25 * DEG, controls=tp.u)


def _ours(params: Params, x0, controls, duration, dt, log=None) -> dict:
    if log is None:
        log = simulate(params, x0, controls, duration, dt)
    if not log.completed:
        raise CrossCheckError(f"our flight stopped early: {log.status}")
    out = {"t": log.t, "altitude": log["h"]}
    for s in TRAJ_STATES:
        if s != "altitude":
            out[s] = log[s]
    return out


def _maxdiff(a: dict, b: dict, step_a: int = 1, step_b: int = 1) -> dict:
    out = {}
    for s in TRAJ_STATES:
        d = np.asarray(a[s])[::step_a] - np.asarray(b[s])[::step_b]
        if s in ("phi", "psi"):
            d = wrap_angle(np.asarray(d))
        out[s] = float(np.max(np.abs(d)))
    return out


def check_trajectory(name: str, ac: Aircraft, tp, x0: np.ndarray, controls, duration: float, dt: float,
                     workdir: Path, radius: float) -> tuple[Check, dict]:
    """One trajectory: ours against JSBSim, with JSBSim's and our integration errors and the planet's.

    Returns
    -------
    (Check, dict)
        The check and the traces (``ours``, ``jsbsim``) for plotting.
    """
    params = tp.params
    k = 4
    note = ""
    first = simulate(params, x0, controls, duration, dt / k)
    if not first.completed:  # compare up to where our flight left the envelope
        t_end = math.floor(first.t[-1] / dt) * dt
        if t_end < 10 * dt:
            raise CrossCheckError(f"{name}: our flight left the envelope at once ({first.status})")
        note = f" (stopped at {t_end:g} s: {first.status})"
        duration = t_end
        first = None
    model = export_jsbsim(ac, workdir / "main", planet_radius_ft=radius)
    small = export_jsbsim(ac, workdir / "small", planet_radius_ft=radius / 10)
    ctrl = controls

    def fly(m, step, lat0=0.0, lon0=0.0):
        return JSBSimSession(m, ac, step, lat0=lat0, lon0=lon0).fly(x0, ctrl, duration)

    j1 = fly(model, dt)
    j2 = fly(model, dt / 2)
    j_small = fly(small, dt)
    j_moved = fly(model, dt, lat0=0.7, lon0=1.1)
    o1 = _ours(params, x0, ctrl, duration, dt / k, first)
    o2 = _ours(params, x0, ctrl, duration, dt / (2 * k))
    d = _maxdiff(o1, j1, step_a=k)
    e = _maxdiff(j1, j2, step_b=2)
    o = _maxdiff(o1, o2, step_b=2)
    curv = _maxdiff(j1, j_small)
    moved = _maxdiff(j1, j_moved)
    rows = {}
    ok = True
    for s in TRAJ_STATES:
        planet = curv[s] / 9.0 + moved[s]
        tol = 3.0 * (e[s] + o[s] + planet) + 1e-12
        rows[s] = {"difference": d[s], "jsbsim_error": e[s], "ours_error": o[s], "planet": planet,
                   "planet_curvature": curv[s] / 9.0, "planet_roundoff": moved[s], "tolerance": tol}
        ok = ok and d[s] <= tol
    worst = max(TRAJ_STATES, key=lambda s: rows[s]["difference"] / rows[s]["tolerance"])
    r = rows[worst]
    summary = (f"{duration:g} s{note} at 1/{1 / dt:.0f} s: largest difference/tolerance {worst} "
               f"{r['difference']:.1e} / {r['tolerance']:.1e} (JSBSim err {r['jsbsim_error']:.1e}, "
               f"planet {r['planet']:.1e}); V {rows['V']['difference']:.1e} ft/s, alpha "
               f"{rows['alpha']['difference']:.1e} rad")
    return Check(f"trajectory {name}", "pass" if ok else "fail", summary,
                 {"states": rows, "dt_jsbsim": dt, "dt_ours": dt / k, "duration": duration,
                  "planet_radius_ft": radius}), {"ours": o1, "jsbsim": j1, "step": k}


def plot_overlay(traces: dict[str, dict], path: str | Path, title: str) -> Path:
    """Write a PNG: ours (lines) over JSBSim (dashes) for each trajectory, with the differences."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sig = (("V", "ft/s", 1.0), ("alpha", "deg", 1 / DEG), ("beta", "deg", 1 / DEG), ("p", "deg/s", 1 / DEG),
           ("q", "deg/s", 1 / DEG), ("r", "deg/s", 1 / DEG), ("phi", "deg", 1 / DEG),
           ("theta", "deg", 1 / DEG), ("altitude", "ft", 1.0))
    names = list(traces)
    fig, axes = plt.subplots(len(sig), 2 * len(names), figsize=(6.5 * len(names), 2.0 * len(sig)),
                             sharex=True, squeeze=False)
    for c, n in enumerate(names):
        tr = traces[n]
        o, j, k = tr["ours"], tr["jsbsim"], tr["step"]
        for r, (s, unit, scale) in enumerate(sig):
            ax = axes[r, 2 * c]
            ax.plot(o["t"], o[s] * scale, lw=1.6, color="C0", label="flightsim (RK4)")
            ax.plot(j["t"], j[s] * scale, lw=1.0, ls="--", color="C3", label="JSBSim (AB4)")
            ax.set_ylabel(f"{s} [{unit}]", fontsize=8)
            ax.tick_params(labelsize=7)
            dd = np.abs(np.asarray(o[s])[::k] - np.asarray(j[s])) * scale
            if s in ("phi", "psi"):
                dd = np.abs(wrap_angle(np.asarray(o[s])[::k] - np.asarray(j[s]))) * scale
            ax2 = axes[r, 2 * c + 1]
            ax2.semilogy(j["t"], np.maximum(dd, 1e-16), lw=0.8, color="k")
            ax2.set_ylabel(f"|diff| [{unit}]", fontsize=8)
            ax2.tick_params(labelsize=7)
            if r == 0:
                ax.set_title(f"{n}", fontsize=10)
                ax2.set_title(f"{n}: |flightsim - JSBSim|", fontsize=10)
                ax.legend(fontsize=7, loc="best")
        axes[-1, 2 * c].set_xlabel("t [s]")
        axes[-1, 2 * c + 1].set_xlabel("t [s]")
    fig.suptitle(title, fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.985))
    path = Path(path)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
