"""Sequential loop closure (Hess) from a loops file, each loop on its effective plant, with margins.

A loops file (TOML) lists the loops in closing order as ``[[loop]]`` tables::

    source = "Hess (seed 001), AFTI F-16 SCAS, eqs 21 and 23"
    [[loop]]
    output = "p_deg_s"
    input = "delta_a_deg"
    gain = -0.074                # leading-coefficient gain of the zpk form
    zeros = [-3, -0.1, -0.1]     # numbers, [re, im] pairs or "a+bj" strings
    poles = [0, 0, -0.2]
    [[loop]]
    output = "a_y_ft_s2"
    input = "delta_r_deg"
    num = [-1.42, -1.278, -12.78] # or num/den, descending powers of s
    den = [1, 50, 0]

A zpk loop may give second-order factors as ``quadratic_zeros`` / ``quadratic_poles``:
lists of ``[zeta, omega]`` (``s^2 + 2 zeta omega s + omega^2``, Hess's ``[zeta, omega]``).
Every loop is negative feedback, ``input = C(s) (output_cmd - output)``.  An optional
top-level ``pseudo_control`` names the plant file's pseudo-control matrix to use (the
``--pseudo-control`` option overrides it).

Each loop is reported on its effective plant (the earlier loops closed by their
compensators, the later ones open, :mod:`flightsim.autopilots.sequential`): crossover,
phase and gain margins, and the roots of that loop closed alone, with a warning when
one is in the right half plane.  Then the whole closed loop: its poles, the transfer
matrix from the commands to the controlled outputs, and the robustness margins of
:mod:`flightsim.autopilots.margins` at the loops' inputs and at the plant outputs.
"""

from __future__ import annotations

import argparse
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import control as ct
import numpy as np
from flightsim.autopilots import margins as mg
from flightsim.autopilots.coupling import as_statespace, is_rhp, transmission_zeros
from flightsim.autopilots.polynomial import ROOT_TOL, roots_list
from flightsim.autopilots.pseudo_controls import PseudoControl, parse_pseudo_control
from flightsim.autopilots.sequential import (
    Loop,
    SequentialDesign,
    SequentialError,
    sequential_loop_closure,
)
from flightsim.autopilots.transfer_matrix import TransferMatrix

#: where the package keeps its loops files (``--loops NAME`` finds ``NAME.loops.toml`` here)
DATA_DIR = Path(__file__).parent / "data"


class LoopsFileError(SequentialError):
    """A loops file is malformed; the message names the file, the loop and the key."""


# ------------------------------------------------------------------ reading
def _complex(x: Any, where: str) -> complex:
    if isinstance(x, (int, float)):
        return complex(float(x))
    if isinstance(x, list) and len(x) == 2 and all(isinstance(v, (int, float)) for v in x):
        return complex(float(x[0]), float(x[1]))
    if isinstance(x, str):
        try:
            return complex(x.replace(" ", "").replace("i", "j"))
        except ValueError:
            pass
    raise LoopsFileError(f"{where}: {x!r} is not a root (a number, [re, im] or 'a+bj')")


def _roots_poly(roots: list, quads: list, where: str, key: str) -> np.ndarray:
    r = [_complex(x, f"{where} '{key}'") for x in roots]
    c = np.real_if_close(np.poly(r)) if r else np.array([1.0])
    if np.iscomplexobj(c):
        raise LoopsFileError(f"{where} '{key}': complex roots must come in conjugate pairs")
    for q in quads:
        if not (isinstance(q, list) and len(q) == 2):
            raise LoopsFileError(f"{where} 'quadratic_{key}': expected [zeta, omega], got {q!r}")
        z, w = float(q[0]), float(q[1])
        c = np.polymul(c, [1.0, 2.0 * z * w, w * w])
    return np.asarray(c, float)


def _coeffs(data: dict, key: str, where: str) -> list[float]:
    v = data[key]
    if isinstance(v, (int, float)):
        v = [v]
    if not isinstance(v, list) or not v or not all(isinstance(x, (int, float)) for x in v):
        raise LoopsFileError(f"{where}: '{key}' must be a list of numbers (descending powers of s)")
    return [float(x) for x in v]


def compensator_from_table(t: dict, where: str) -> ct.TransferFunction:
    """C(s) of one ``[[loop]]`` table: ``num``/``den`` or ``gain``/``zeros``/``poles``."""
    has_nd = "num" in t or "den" in t
    has_zpk = any(k in t for k in ("gain", "zeros", "poles", "quadratic_zeros", "quadratic_poles"))
    if has_nd and has_zpk:
        raise LoopsFileError(f"{where}: give num/den or gain/zeros/poles, not both")
    if has_nd:
        if "num" not in t or "den" not in t:
            raise LoopsFileError(f"{where}: 'num' and 'den' go together")
        num, den = _coeffs(t, "num", where), _coeffs(t, "den", where)
    elif has_zpk:
        if "gain" not in t:
            raise LoopsFileError(f"{where}: a zpk compensator needs 'gain'")
        k = t["gain"]
        if not isinstance(k, (int, float)):
            raise LoopsFileError(f"{where}: 'gain' must be a number")
        for key in ("zeros", "poles", "quadratic_zeros", "quadratic_poles"):
            if key in t and not isinstance(t[key], list):
                raise LoopsFileError(f"{where}: '{key}' must be a list")
        num = float(k) * _roots_poly(t.get("zeros", []), t.get("quadratic_zeros", []), where,
                                     "zeros")
        den = _roots_poly(t.get("poles", []), t.get("quadratic_poles", []), where, "poles")
        num, den = list(num), list(den)
    else:
        raise LoopsFileError(f"{where}: no compensator (num/den or gain/zeros/poles)")
    if not any(num):
        raise LoopsFileError(f"{where}: the compensator is zero")
    return ct.tf(num, den)


@dataclass
class LoopsFile:
    """A parsed loops file.

    Attributes
    ----------
    loops : list of Loop
        In closing order.
    path : str
    source : str
        The file's ``source`` text (where the compensators come from).
    notes : list of str
        Each loop's ``note``, if any (``""`` otherwise).
    pseudo_control : str or None
        Name or file of the pseudo-control matrix the file asks for.
    """

    loops: list[Loop]
    path: str = "<dict>"
    source: str = ""
    notes: list[str] = field(default_factory=list)
    pseudo_control: str | None = None


def resolve_loops_path(spec: str | Path) -> Path:
    """A loops file path; a bare name that is not a file is looked up in :data:`DATA_DIR`."""
    p = Path(spec)
    if p.is_file():
        return p
    for cand in (DATA_DIR / f"{spec}.loops.toml", DATA_DIR / f"{spec}.toml", DATA_DIR / str(spec)):
        if cand.is_file():
            return cand
    shipped = sorted(x.name.removesuffix(".loops.toml") for x in DATA_DIR.glob("*.loops.toml"))
    raise LoopsFileError(f"{spec}: no such loops file (shipped: {', '.join(shipped) or 'none'})")


def load_loops(spec: str | Path | dict) -> LoopsFile:
    """Read a loops file (or its parsed dict).

    Raises
    ------
    LoopsFileError
        Naming the file, the loop (1-based) and the key.
    """
    if isinstance(spec, dict):
        data, where = spec, "<dict>"
    else:
        p = resolve_loops_path(spec)
        try:
            data = tomllib.loads(p.read_text())
        except tomllib.TOMLDecodeError as exc:
            raise LoopsFileError(f"{p}: cannot parse ({exc})") from None
        where = str(p)
    tables = data.get("loop")
    if not isinstance(tables, list) or not tables:
        raise LoopsFileError(f"{where}: no [[loop]] tables")
    loops, notes = [], []
    for k, t in enumerate(tables):
        w = f"{where}: loop {k + 1}"
        for key in ("output", "input"):
            if not isinstance(t.get(key), str):
                raise LoopsFileError(f"{w}: missing '{key}' (a signal name)")
        loops.append(Loop(t["output"], t["input"], compensator_from_table(t, w)))
        notes.append(str(t.get("note", "")))
    pc = data.get("pseudo_control")
    if pc is not None and not isinstance(pc, str):
        raise LoopsFileError(f"{where}: 'pseudo_control' must be a name or a file")
    return LoopsFile(loops, where, str(data.get("source", "")), notes, pc)


def pseudo_control_from(plant: Any, spec: str, n_effectors: int) -> PseudoControl:
    """``--pseudo-control NAME|FILE|MATRIX``: NAME is a table of the plant file.

    A plant file table counts as named NAME when its key is NAME or its ``name`` is NAME
    (the HARV file's ``[pseudo_control]`` is ``K1``, ``[pseudo_control_second]`` ``K2``).
    Anything else goes to :func:`~flightsim.autopilots.pseudo_controls.parse_pseudo_control`.
    """
    extra = getattr(plant, "extra", {}) or {}
    named = {}
    for key, val in extra.items():
        if isinstance(val, dict) and "K" in val:
            named[key] = val
            if isinstance(val.get("name"), str):
                named[val["name"]] = val
    if spec in named:
        return parse_pseudo_control(named[spec], n_effectors)
    if not Path(spec).is_file() and not any(c in spec for c in ",; ") and named:
        raise LoopsFileError(f"--pseudo-control {spec}: the plant file names "
                             f"{', '.join(sorted(named))}; no {spec!r}")
    return parse_pseudo_control(spec, n_effectors)


# ------------------------------------------------------------------ the design
def _loop_roots(ld, sign: float = 1.0) -> np.ndarray:
    """Roots of ``1 + sign C P_eff`` (the loop closed alone on its effective plant)."""
    g = ld.loop.rational()
    char = g.den * ld.plant.den + g.num * ld.plant.num * sign
    return np.roots(char.coeffs) if char.degree > 0 else np.zeros(0, complex)


def loop_gain_margin(ld) -> tuple[float, float, str]:
    """Classical gain margin of one loop ``C * effective plant``, with the limit at infinite frequency.

    :func:`control.stability_margins` looks at finite phase crossovers only; a biproper loop
    whose gain tends to a negative real ``L(inf)`` (a compensator with as many zeros as poles
    on a plant with direct feedthrough, like Hess's G2 on a_y) has the gain margin
    ``-1/L(inf)`` there, which can be the smaller one.

    Returns
    -------
    (gain_margin, frequency_rad_s, note)
        Absolute gain margin (inf when none) and where it occurs.
    """
    Lt = ld.loop_transfer()
    with np.errstate(all="ignore"):
        gm, _, _, wpc, _, _ = ct.stability_margins(Lt)
    gm, wpc = float(gm), float(wpc)
    num = np.trim_zeros(np.asarray(Lt.num[0][0], float), "f")
    den = np.trim_zeros(np.asarray(Lt.den[0][0], float), "f")
    note = ""
    if num.size == den.size and num.size:
        linf = num[0] / den[0]
        if linf < 0 and (not math.isfinite(gm) or -1.0 / linf < gm):
            gm, wpc = -1.0 / linf, math.inf
            note = (f"the loop gain tends to {linf:.4g} at infinite frequency: a gain of "
                    f"{gm:.4g} makes 1 + L vanish there (python-control's finite-frequency "
                    "margin misses it)")
    return gm, wpc, note


def _gm_db(gm: float) -> float:
    if not math.isfinite(gm) or gm <= 0:
        return math.inf if (math.isinf(gm) or math.isnan(gm)) else -math.inf
    return 20.0 * math.log10(gm)


def _num(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


@dataclass
class SequentialResult:
    """``flightsim design sequential``: the design, each loop's account, the closed loop, margins.

    Attributes
    ----------
    design : SequentialDesign
    loops_file : LoopsFile
    pseudo_control_name : str or None
    robustness : Robustness
    png_files : list of str
    """

    design: SequentialDesign
    loops_file: LoopsFile
    pseudo_control_name: str | None
    robustness: mg.Robustness
    png_files: list[str] = field(default_factory=list)

    # per-loop -------------------------------------------------------------
    def loop_accounts(self) -> list[dict]:
        """Per loop: effective plant, crossover, phase margin, gain margin (dB), its own roots."""
        out = []
        for k, ld in enumerate(self.design.loops):
            roots = _loop_roots(ld)
            rhp = [r for r in roots if is_rhp(r)]
            d = ld.to_dict()
            gm, wpc, gm_note = loop_gain_margin(ld)
            d.update({
                "crossover_rad_s": _num(ld.crossover_rad_s),
                "phase_margin_deg": _num(ld.phase_margin_deg),
                "gain_margin": _num(gm),
                "gain_margin_db": _num(_gm_db(gm)),
                "gain_margin_rad_s": _num(wpc),
                "loop_closed_loop_poles": roots_list(roots),
                "loop_stable": not rhp,
                "note": self.loops_file.notes[k] if k < len(self.loops_file.notes) else "",
            })
            if gm_note:
                d["gain_margin_note"] = gm_note
            if rhp:
                msg = (f"loop {k + 1} ({ld.loop.output} <- {ld.loop.input}) is UNSTABLE closed on "
                       f"its effective plant: pole(s) at {', '.join(_fmt(r) for r in rhp)}")
                inherited = [p for p in ld.plant.poles if is_rhp(p)]
                flipped = _loop_roots(ld, -1.0)
                if inherited:
                    msg += (f"; its effective plant is already unstable (pole(s) "
                            f"{', '.join(_fmt(r) for r in inherited)}) from the earlier loops")
                elif not any(is_rhp(r) for r in flipped):
                    origin = [r for r in flipped if abs(r) <= ROOT_TOL]
                    rest = [r for r in flipped if abs(r) > ROOT_TOL]
                    where = (f"rightmost root {_fmt(max(rest, key=lambda r: r.real))}" if rest
                             else "no root off the origin")
                    if origin:
                        where += f" (and {len(origin)} at s = 0, which no gain moves)"
                    msg += (f"; with the compensator's sign reversed (gain "
                            f"{-ld.loop.rational().gain:.4g}) it is stable, {where}: with "
                            f"negative feedback u = C (r - y) the entered sign is a "
                            f"positive-feedback loop")
                d["warning"] = msg
            out.append(d)
        return out

    def transmission_zeros(self) -> dict[str, list[list[float]]]:
        """Invariant zeros of the effector plant and, with a pseudo-control, of ``P K``."""
        out = {"plant": roots_list(transmission_zeros(self.design.plant))}
        if self.design.pseudo_control is not None:
            out["plant_times_K"] = roots_list(
                transmission_zeros(self.design.pseudo_control.apply(self.design.plant)))
        return out

    def transfer_matrix(self) -> TransferMatrix:
        """Closed loop from the commands to the controlled outputs (exact cancellations made)."""
        cl = self.design.closed_loop()
        rows = [list(cl.output_labels).index(y) for y in self.design.measurements]
        io = ct.ss(cl.A, cl.B, cl.C[rows, :], cl.D[rows, :], inputs=list(cl.input_labels),
                   outputs=self.design.measurements)
        return TransferMatrix.from_lti(io)

    def to_dict(self) -> dict:
        """Plain data (JSON-ready)."""
        base = self.design.to_dict()
        loops = self.loop_accounts()
        tm = self.transfer_matrix()
        return {
            "method": "sequential",
            "loops_file": self.loops_file.path,
            "source": self.loops_file.source,
            "convention": base["convention"],
            "pseudo_control_name": self.pseudo_control_name,
            "pseudo_control": base["pseudo_control"],
            "effectors": base["effectors"],
            "loops": loops,
            "unstable_loops": [k + 1 for k, d in enumerate(loops) if not d["loop_stable"]],
            "closed_loop_poles": base["closed_loop_poles"],
            "input_output_poles": base["input_output_poles"],
            "hidden_modes": base["hidden_modes"],
            "marginal_modes": base["marginal_modes"],
            "internally_stable": base["internally_stable"],
            "stable": base["stable"],
            "transmission_zeros": self.transmission_zeros(),
            "closed_loop_transfer_matrix": {"inputs": list(tm.inputs), "outputs": list(tm.outputs),
                                            "elements": tm.to_dict()},
            **self.robustness.to_dict(),
            "png_files": list(self.png_files),
        }

    def summary(self) -> str:
        """Readable text."""
        L = [self.design.summary()]
        if self.loops_file.source:
            L.insert(0, f"loops: {self.loops_file.path} ({self.loops_file.source})")
        for k, d in enumerate(self.loop_accounts()):
            gm = d["gain_margin_db"]
            L.append(f"loop {k + 1} closed alone on its effective plant: roots "
                     f"{', '.join(_fmt(complex(*r)) for r in d['loop_closed_loop_poles'])}; "
                     f"gain margin {'inf' if gm is None else f'{gm:.3g}'} dB")
            if "gain_margin_note" in d:
                L.append("  note: " + d["gain_margin_note"])
            if "warning" in d:
                L.append("  WARNING: " + d["warning"])
        tm = self.transfer_matrix()
        L.append("closed-loop transfer matrix (commands -> outputs):")
        for i, y in enumerate(tm.outputs):
            for j, r in enumerate(tm.inputs):
                L.append(f"  {y} / {r} = {tm[i, j]}")
        L.append(self.robustness.summary())
        return "\n".join(L)


def _fmt(r: complex) -> str:
    return f"{r.real:.4g}" if abs(r.imag) < 1e-9 else f"{r.real:.4g}{r.imag:+.4g}j"


def loop_breaks(design: SequentialDesign) -> list[mg.LoopBreak]:
    """Where the loops are broken: at the plant input (the effectors), at the loops' inputs when
    they are pseudo-controls (``u = K v``), and at the plant outputs. The first is primary."""
    square = (design.pseudo_control.apply(design.plant) if design.pseudo_control is not None
              else as_statespace(design.plant))
    ys = [ld.loop.output for ld in design.loops]
    us = [ld.loop.input for ld in design.loops]
    ins, outs = list(square.input_labels), list(square.output_labels)
    P = ct.ss(square.A, square.B[:, [ins.index(u) for u in us]],
              square.C[[outs.index(y) for y in ys], :],
              square.D[np.ix_([outs.index(y) for y in ys], [ins.index(u) for u in us])])
    blocks = [ct.ss(ct.tf(ld.loop.rational().num.coeffs, ld.loop.rational().den.coeffs))
              for ld in design.loops]
    C = ct.append(*blocks) if len(blocks) > 1 else blocks[0]
    L_in = ct.series(P, C)    # C P: broken at the loops' inputs
    L_out = ct.series(C, P)   # P C: broken at the outputs
    where_in = ("pseudo-controls (loop inputs; u = K v)" if design.pseudo_control is not None
                else "plant input")
    tag_in = "loop_inputs" if design.pseudo_control is not None else "plant_input"
    breaks = [mg.LoopBreak(where_in, L_in, us, tag_in), mg.LoopBreak("plant output", L_out, ys)]
    if design.pseudo_control is not None:
        # at the effectors: u = K C (r - y), L = K C P (effectors x effectors)
        g = as_statespace(design.plant)
        gouts = list(g.output_labels)
        rows = [gouts.index(y) for y in ys]
        Pe = ct.ss(g.A, g.B, g.C[rows, :], g.D[rows, :])
        names = design.pseudo_control.names
        Kc = design.pseudo_control.K[:, [names.index(u) for u in us]]
        Km = ct.ss(np.zeros((0, 0)), np.zeros((0, len(us))), np.zeros((Kc.shape[0], 0)), Kc)
        L_eff = ct.series(Pe, C, Km)
        breaks.insert(0, mg.LoopBreak("plant input (effectors)", L_eff, list(g.input_labels),
                                      "plant_input"))
    return breaks


def sequential(plant: Any, loops: LoopsFile, pseudo_control: PseudoControl | None = None,
               pseudo_control_name: str | None = None, sigma: float = 0.0,
               tol: float = ROOT_TOL) -> SequentialResult:
    """Close the file's loops on the plant and evaluate everything the command reports."""
    d = sequential_loop_closure(plant, loops.loops, pseudo_control=pseudo_control, tol=tol)
    return SequentialResult(d, loops, pseudo_control_name, mg.robustness(loop_breaks(d), sigma))


# ------------------------------------------------------------------ command line
def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``flightsim design sequential``."""
    shipped = sorted(x.name.removesuffix(".loops.toml") for x in DATA_DIR.glob("*.loops.toml"))
    parser.add_argument("--loops", required=True, metavar="LOOPS.toml",
                        help="loops file: [[loop]] tables in closing order with output, input and "
                             "C(s) as num/den or gain/zeros/poles (u = C (r - y)); a bare name is "
                             f"one shipped with the package ({', '.join(shipped)})")
    parser.add_argument("--pseudo-control", metavar="NAME|FILE",
                        help="pseudo-control matrix u = K v: a name the plant file gives one (K1, "
                             "K2), a TOML/JSON file, or an inline matrix '0,0.6; 0,1; ...'")
    parser.add_argument("--sigma", type=float, default=0.0,
                        help="disk-margin skew (0 balanced, as MATLAB's diskmargin; default 0)")
    parser.add_argument("--png", metavar="DIR",
                        help="write sigma(S), sigma(T) and the closed-loop step responses to DIR")


def run(plant: Any, args: argparse.Namespace) -> SequentialResult:
    """Run ``flightsim design sequential`` from parsed options."""
    lf = load_loops(args.loops)
    spec = getattr(args, "pseudo_control", None) or lf.pseudo_control
    g = as_statespace(plant)
    pc = None if spec is None else pseudo_control_from(plant, spec, g.ninputs)
    res = sequential(plant, lf, pc, spec, getattr(args, "sigma", 0.0))
    if getattr(args, "png", None):
        res.png_files = write_pngs(res, args.png)
    return res


def write_pngs(res: SequentialResult, directory: str | Path) -> list[str]:
    """sigma(S) and sigma(T) at each loop break, and the step-response matrix when stable."""
    from flightsim.autopilots.plots import step_response_matrix_png

    out = Path(directory)
    files = res.robustness.write_pngs(out, "sequential", "sequential loop closure")
    if res.design.stable:
        cl = res.design.closed_loop()
        rows = [list(cl.output_labels).index(y) for y in res.design.measurements]
        io = ct.ss(cl.A, cl.B, cl.C[rows, :], cl.D[rows, :], inputs=list(cl.input_labels),
                   outputs=res.design.measurements)
        slow = min((abs(p.real) for p in res.design.input_output_poles() if p.real < 0),
                   default=0.0)
        t_final = float(min(6.0 / slow, 120.0)) if slow > 0 else 20.0
        files.append(str(step_response_matrix_png(io, out / "sequential_step.png",
                                                  title="sequential loop closure: step responses",
                                                  t_final=t_final)))
    return files


__all__ = ["LoopsFile", "LoopsFileError", "SequentialResult", "add_arguments", "load_loops",
           "loop_breaks", "pseudo_control_from", "run", "sequential"]
