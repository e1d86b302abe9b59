"""A campaign's statistics: pass probability (Clopper-Pearson), distributions, worst cases,
sensitivity (Spearman rank correlation with the failure margin), PNGs."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import scipy.stats
from flightsim.analysis.statistics import clopper_pearson
from flightsim.campaign.dispersions import Dispersions


def table_rows(path) -> list[dict]:
    """The rows of a ``samples.parquet`` table, sorted by sample."""
    return pq.read_table(path).sort_by("sample").to_pylist()


def same_rows(a: list[dict], b: list[dict]) -> bool:
    """Rows equal to the bit (NaN equal to NaN: a flight that left its envelope has NaN metrics)."""
    def eq(x, y):
        return x == y or (isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y))

    return len(a) == len(b) and all(r.keys() == q.keys() and all(eq(r[k], q[k]) for k in r)
                                    for r, q in zip(a, b, strict=True))


def _summary(v: np.ndarray) -> dict:
    f = v[np.isfinite(v)]
    if f.size == 0:
        return {"finite": 0}
    q = np.percentile(f, [5, 50, 95])
    return {"finite": int(f.size), "mean": float(f.mean()), "std": float(f.std()), "min": float(f.min()),
            "p5": float(q[0]), "median": float(q[1]), "p95": float(q[2]), "max": float(f.max())}


def sensitivity(columns: dict, margin: np.ndarray) -> list[dict]:
    """Parameters ranked by how strongly they drive the failure margin (negative: failing).

    Two Spearman rank correlations per parameter: of its value (a one-sided effect: more delay,
    less margin) and of its distance from its median (a two-sided effect: a bias of either sign);
    ranked by the larger magnitude of the two.
    """
    out = []
    m = np.where(np.isfinite(margin), margin, np.nanmin(np.where(np.isfinite(margin), margin, np.inf)))
    for name, x in columns.items():
        if np.ptp(x) == 0 or np.ptp(m) == 0:
            continue
        r = scipy.stats.spearmanr(x, m)
        ra = scipy.stats.spearmanr(np.abs(x - np.median(x)), m)
        out.append({"parameter": name, "spearman_rho": float(r.statistic), "p_value": float(r.pvalue),
                    "spearman_rho_abs": float(ra.statistic), "p_value_abs": float(ra.pvalue)})
    out.sort(key=lambda d: -max(abs(d["spearman_rho"]), abs(d["spearman_rho_abs"])))
    return out


def analyse(table_path: Path, case, disp: Dispersions, n_worst: int = 5) -> dict:
    """The campaign's summary from ``samples.parquet``."""
    t = pq.read_table(table_path).sort_by("sample")
    n = t.num_rows
    passed = t.column("passed").to_numpy(zero_copy_only=False).astype(bool)
    k = int(passed.sum())
    margin = t.column("margin").to_numpy()
    lo, hi = clopper_pearson(k, n)
    metrics = {}
    for m in case.metrics:
        v = t.column(m.name).to_numpy(zero_copy_only=False)
        if m.kind == "true":
            metrics[m.name] = {"kind": "true", "fraction_true": float(np.mean(v.astype(bool))) if n else 0.0}
        else:
            s = _summary(v.astype(float))
            s.update({"unit": m.unit, "limit": m.limit, "kind": m.kind,
                      "fraction_within_limit": (float(np.mean(v <= m.limit)) if m.limit is not None and n
                                                else None)})
            metrics[m.name] = s
    order = np.argsort(margin, kind="stable")[:n_worst]
    samples = t.column("sample").to_numpy()
    worst = []
    for i in order:
        w = {"sample": int(samples[i]), "margin": float(margin[i]), "passed": bool(passed[i]),
             "stop_reason": t.column("stop_reason")[int(i)].as_py()}
        for m in case.metrics:
            val = t.column(m.name)[int(i)].as_py()
            w[m.name] = val
        worst.append(w)
    params = {c: t.column(c).to_numpy() for c in disp.columns}
    sens = sensitivity(params, margin) if n > 2 else []
    return {"scenario": case.scenario, "n": n, "passed": k, "pass_probability": k / n if n else float("nan"),
            "pass_probability_ci": [lo, hi], "confidence": 0.95, "metrics": metrics, "worst": worst,
            "sensitivity": sens, "table": str(table_path)}


def _jsonable(o):
    if isinstance(o, float) and not math.isfinite(o):
        return str(o)
    if isinstance(o, dict):
        return {k: _jsonable(v) for k, v in o.items()}
    if isinstance(o, list):
        return [_jsonable(v) for v in o]
    return o


def write(summary: dict, out: Path) -> Path:
    p = Path(out) / "summary.json"
    p.write_text(json.dumps(_jsonable(summary), indent=2) + "\n")
    return p


def text(summary: dict, case) -> str:
    """The report printed by ``flightsim campaign``."""
    lo, hi = summary["pass_probability_ci"]
    lines = [f"{summary['scenario']}: {summary['passed']} of {summary['n']} samples passed: "
             f"P(pass) = {summary['pass_probability']:.4f}, 95 % Clopper-Pearson [{lo:.4f}, {hi:.4f}]", ""]
    lines.append(f"{'metric':28s} {'limit':>8s} {'within':>7s} {'median':>10s} {'p95':>10s} {'max':>10s}")
    for name, s in summary["metrics"].items():
        if s.get("kind") == "true":
            lines.append(f"{name:28s} {'true':>8s} {100 * s['fraction_true']:6.1f}%")
            continue
        lim = "-" if s.get("limit") is None else f"{s['limit']:g}"
        within = "-" if s.get("fraction_within_limit") is None else f"{100 * s['fraction_within_limit']:.1f}%"
        if s.get("finite", 0):
            lines.append(f"{name:28s} {lim:>8s} {within:>7s} {s['median']:10.4g} {s['p95']:10.4g} "
                         f"{s['max']:10.4g}"
                         f"  {s['unit']}")
        else:
            lines.append(f"{name:28s} {lim:>8s} {within:>7s}  (no finite value)")
    lines += ["", "worst samples (smallest margin):"]
    for w in summary["worst"]:
        vals = ", ".join(f"{m.name} {w[m.name]:.4g}" if isinstance(w[m.name], float)
                         else f"{m.name} {w[m.name]}" for m in case.metrics)
        lines.append(f"  sample {w['sample']}: margin {w['margin']:.4g}; {vals}; {w['stop_reason']}")
    lines += ["", "what drives the failures (Spearman rank correlation with the margin: of the value; "
                  "of its distance from the median):"]
    for s in summary["sensitivity"][:8]:
        lines.append(f"  {s['parameter']:34s} rho {s['spearman_rho']:+.3f} (p {s['p_value']:.2g});  "
                     f"|x - median| {s['spearman_rho_abs']:+.3f} (p {s['p_value_abs']:.2g})")
    return "\n".join(lines)


def pngs(summary: dict, case, disp: Dispersions, out: Path) -> list[str]:
    """Histograms of the limited metrics with their limits; the most-failed metric against its
    top three drivers."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = pq.read_table(summary["table"]).sort_by("sample")
    files = []
    limited = [m for m in case.metrics if m.kind == "max"]
    if limited:
        cols = min(2, len(limited))
        rows = -(-len(limited) // cols)
        fig, axes = plt.subplots(rows, cols, figsize=(6 * cols, 3.6 * rows), squeeze=False)
        for ax, m in zip(axes.flat, limited, strict=False):
            v = t.column(m.name).to_numpy(zero_copy_only=False).astype(float)
            v = v[np.isfinite(v) & (v > 0)]
            if v.size:
                lo, hi = v.min(), max(v.max(), m.limit or v.max())
                bins = (np.logspace(math.log10(lo), math.log10(hi), 40) if hi / lo > 100 else 40)
                ax.hist(v, bins=bins, color="C0", alpha=0.8)
                if isinstance(bins, np.ndarray):
                    ax.set_xscale("log")
            if m.limit is not None:
                ax.axvline(m.limit, color="C3", lw=2, label=f"limit {m.limit:g} {m.unit}")
                ax.legend(loc="upper right", fontsize=8)
            ax.set_title(m.name, fontsize=10)
            ax.set_xlabel(f"{m.name} [{m.unit}]")
            ax.set_ylabel("samples")
        for ax in list(axes.flat)[len(limited):]:
            ax.set_visible(False)
        lo_ci, hi_ci = summary["pass_probability_ci"]
        fig.suptitle(f"{case.scenario}: {summary['n']} samples, P(pass) {summary['pass_probability']:.3f} "
                     f"[{lo_ci:.3f}, {hi_ci:.3f}]", fontsize=11)
        fig.tight_layout()
        p = Path(out) / "histograms.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        files.append(str(p))
        # the judged metric that fails most often, against the top drivers of the margin (a
        # reported metric, without a limit, never fails); of those that fail as often (samples
        # that stopped fail them all), the one whose median is nearest its limit
        judged = [m for m in limited if m.limit is not None] or limited

        def failing(m):
            st = summary["metrics"][m.name]
            near = st["median"] / m.limit if m.limit and "median" in st else 0.0
            return 1 - (st.get("fraction_within_limit") or 0), near

        worst_m = max(judged, key=failing)
        drivers = [s["parameter"] for s in summary["sensitivity"][:3]]
        if drivers:
            fig, axes = plt.subplots(1, len(drivers), figsize=(max(7, 5 * len(drivers)), 4), squeeze=False)
            y = t.column(worst_m.name).to_numpy(zero_copy_only=False).astype(float)
            ok = t.column("passed").to_numpy(zero_copy_only=False).astype(bool)
            for ax, d in zip(axes.flat, drivers, strict=True):
                x = t.column(d).to_numpy()
                ax.scatter(x[ok], y[ok], s=8, c="C2", label="passed")
                ax.scatter(x[~ok], y[~ok], s=8, c="C3", label="failed")
                if worst_m.limit is not None:
                    ax.axhline(worst_m.limit, color="k", lw=1, ls="--", label="limit")
                nz = np.abs(y[np.isfinite(y) & (y != 0)])
                if nz.size and nz.max() / nz.min() > 100:
                    ax.set_yscale("log")
                sd = next(s for s in summary["sensitivity"] if s["parameter"] == d)
                rho = sd["spearman_rho"] if abs(sd["spearman_rho"]) >= abs(sd["spearman_rho_abs"]) else \
                    sd["spearman_rho_abs"]
                dd = next(dd for dd in disp.items if dd.column == d)
                unit = {"deg": "rad", "deg/s": "rad/s", "ms": "s", "1/deg": "1/rad"}.get(dd.unit, dd.unit)
                what = "relative change" if dd.mode == "relative" else f"offset [{unit}]"
                ax.set_xlabel(f"{d}: {what}")
                ax.set_ylabel(f"{worst_m.name} [{worst_m.unit}]")
                kind = "" if rho == sd["spearman_rho"] else " (of |x - median|)"
                ax.set_title(f"Spearman rho with margin {rho:+.2f}{kind}", fontsize=9)
                ax.legend(fontsize=7)
            fig.suptitle(f"{case.scenario}: {worst_m.name} against its top drivers", fontsize=11)
            fig.tight_layout()
            p = Path(out) / "drivers.png"
            fig.savefig(p, dpi=110)
            plt.close(fig)
            files.append(str(p))
    return files
