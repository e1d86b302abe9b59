"""Input-output pairing of a square plant, from its coupling numerators and effective plants.

Which input should close which output, and in what order.

:func:`pairing_analysis` ranks the closure sequences of a plant by the crossover each loop
is left (Hess, seed 001, generalised to n x n); ``flightsim design pairing`` runs it.

Crossover-limit rule
--------------------
For each loop of a closure sequence the effective plant (earlier loops tightly
closed, later loops open) bounds the crossover frequency ``w_c`` by the usual
rules of thumb for a real RHP zero ``z`` and RHP pole ``p`` (Skogestad &
Postlethwaite, Multivariable Feedback Control, sec. 5.6-5.8), applied with
``|z|`` and ``|p|`` to complex ones too::

    w_c < |z| / 2 (every RHP zero)        w_c > 2 |p| (every RHP pole)

and by ``omega_max`` (the practical bandwidth, default 50 rad/s, about the
actuator bandwidths of both seed examples).  Because a later loop sees the
earlier ones as tight only below their crossover, loop k may not cross over
above loop k-1: ``w_k = min(w_{k-1}, |z|min/2, omega_max)``.  A loop whose lower
bound is not below that is infeasible.  Sequences are ranked by feasibility,
then by the crossover left to the last loop, the one before, ..., then by the
smallest damping ratio of the effective plants' zeros: a tightly closed loop
drives closed-loop poles onto its zeros, so lightly damped zeros leave a
lightly damped mode (the reason to prefer beta first in the HARV example).
"""

from __future__ import annotations

import argparse
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import control as ct
import numpy as np
from flightsim.autopilots.coupling import (
    CouplingError,
    CouplingNumerators,
    NotSquareError,
    SingularPlantError,
    as_statespace,
    damping,
    effective_plant,
    is_rhp,
    select,
    transmission_zeros,
)
from flightsim.autopilots.plots import magnitude_matrix_png, step_response_matrix_png
from flightsim.autopilots.polynomial import (
    ROOT_TOL,
    Polynomial,
    Rational,
    factors_text,
    roots_list,
    sorted_roots,
)
from flightsim.autopilots.pseudo_controls import PseudoControl, parse_pseudo_control

#: Default practical crossover limit in rad/s (see the module docstring).
OMEGA_MAX = 50.0


#: Crossover bounds per RHP zero / pole (see the module docstring).
RHP_ZERO_FACTOR = 0.5


RHP_POLE_FACTOR = 2.0


def _finite(x: float) -> float | None:
    return None if math.isinf(x) else float(x)


def _sig(x: float) -> float:
    return x if math.isinf(x) or x == 0.0 else float(f"{x:.6g}")


@dataclass
class LoopStep:
    """One loop of a closure sequence: its effective plant and crossover bounds.

    Attributes
    ----------
    output, input : str
        The pair closed by this loop.
    held : list of (str, str)
        Earlier loops, taken as tightly closed.
    plant : Rational or None
        Effective plant (None when the earlier loops cannot be held, ``N^{y_H}_{u_H} = 0``).
    omega_upper : float
        ``min |z| / 2`` over the RHP zeros (inf when there are none), rad/s.
    omega_lower : float
        ``max 2 |p|`` over the RHP poles (0 when there are none), rad/s.
    omega_crossover_max : float
        Largest usable crossover: ``min(omega_upper, previous loop's, omega_max)``.
    feasible : bool
        ``omega_lower < omega_crossover_max``.
    """

    output: str
    input: str
    held: list[tuple[str, str]]
    plant: Rational | None
    omega_upper: float
    omega_lower: float
    omega_crossover_max: float
    feasible: bool

    @property
    def label(self) -> str:
        """``y/u | y_h->u_h, ...``."""
        return _label(self.output, self.input, self.held)

    @property
    def rhp_zeros(self) -> np.ndarray:
        """Zeros of the effective plant in the open right half plane."""
        return np.array([] if self.plant is None else [z for z in self.plant.zeros if is_rhp(z)])

    @property
    def rhp_poles(self) -> np.ndarray:
        """Poles of the effective plant in the open right half plane."""
        return np.array([] if self.plant is None else [p for p in self.plant.poles if is_rhp(p)])

    def reason(self) -> str:
        """Why the crossover is bounded as it is."""
        if self.plant is None:
            return "the earlier loops cannot be held (their coupling numerator is zero): infeasible"
        if self.plant.num.gain == 0.0:
            return "this effective plant is identically zero: infeasible"
        parts = []
        for z in sorted_roots(self.rhp_zeros):
            parts.append(f"RHP zero {z.real:.4g}{'' if z.imag == 0 else f'{z.imag:+.4g}j'}")
        for p in sorted_roots(self.rhp_poles):
            parts.append(f"RHP pole {p.real:.4g}{'' if p.imag == 0 else f'{p.imag:+.4g}j'}")
        lo = f"needs w_c > {self.omega_lower:.4g}, " if self.omega_lower > 0 else ""
        txt = (", ".join(parts) + ": " if parts else "") + (
            f"{lo}w_c up to {self.omega_crossover_max:.4g} rad/s")
        return txt + ("" if self.feasible else " -> infeasible")

    def to_dict(self) -> dict:
        """Plain data (inf as null)."""
        return {"output": self.output, "input": self.input, "held": [list(h) for h in self.held],
                "symbol": self.label,
                "plant": None if self.plant is None else self.plant.to_dict(),
                "rhp_zeros": roots_list(self.rhp_zeros), "rhp_poles": roots_list(self.rhp_poles),
                "omega_upper_rad_s": _finite(self.omega_upper),
                "omega_lower_rad_s": float(self.omega_lower),
                "crossover_limit_rad_s": _finite(self.omega_crossover_max),
                "feasible": self.feasible, "reason": self.reason()}


@dataclass
class ClosureSequence:
    """A pairing and the order in which its loops are closed.

    Attributes
    ----------
    loops : list of LoopStep
        In closure order.
    """

    loops: list[LoopStep]

    @property
    def order(self) -> list[tuple[str, str]]:
        """The (output, input) pairs in closure order."""
        return [(lp.output, lp.input) for lp in self.loops]

    @property
    def feasible(self) -> bool:
        """Every loop feasible."""
        return all(lp.feasible for lp in self.loops)

    @property
    def crossover_limit(self) -> float:
        """Crossover left to the last loop (0 when infeasible), rad/s."""
        return self.loops[-1].omega_crossover_max if self.feasible else 0.0

    @property
    def min_zero_damping(self) -> float:
        """Smallest damping ratio over the zeros of all loops' effective plants."""
        zs = [damping(z) for lp in self.loops if lp.plant is not None for z in lp.plant.zeros]
        return min(zs, default=1.0)

    def key(self) -> tuple:
        """Ranking key, larger is better (see the module docstring)."""
        w = [_sig(lp.omega_crossover_max) for lp in reversed(self.loops)]
        return (self.feasible, *w, round(self.min_zero_damping, 6))

    def describe(self) -> str:
        """One line per loop."""
        return "\n".join(f"    {k + 1}. {lp.label}: {lp.reason()}"
                         for k, lp in enumerate(self.loops))

    def to_dict(self) -> dict:
        """Plain data."""
        return {"pairing": sorted([list(p) for p in self.order]),
                "order": [list(p) for p in self.order],
                "loops": [lp.to_dict() for lp in self.loops], "feasible": self.feasible,
                "crossover_limit_rad_s": _finite(self.crossover_limit),
                "min_zero_damping": self.min_zero_damping}


def _loop_step(cn: CouplingNumerators, y: str, u: str, held: list[tuple[str, str]],
               previous: float, omega_max: float) -> LoopStep:
    try:
        plant = effective_plant(cn, y, u, held)
    except SingularPlantError:
        plant = None
    if plant is None or plant.num.gain == 0.0:
        return LoopStep(y, u, held, plant, 0.0, 0.0, 0.0, False)
    rz = [z for z in plant.zeros if is_rhp(z)]
    rp = [p for p in plant.poles if is_rhp(p)]
    upper = min((RHP_ZERO_FACTOR * abs(z) for z in rz), default=math.inf)
    lower = max((RHP_POLE_FACTOR * abs(p) for p in rp), default=0.0)
    wmax = float(min(upper, previous, omega_max))
    return LoopStep(y, u, held, plant, float(upper), float(lower), wmax, bool(lower < wmax))


@dataclass
class PairingResult:
    """Coupling numerators, effective plants and ranked loop-closure sequences of a square plant.

    Attributes
    ----------
    plant : control.StateSpace
        The square plant analysed (``P K`` when a pseudo-control was given).
    effectors : list of str
        Inputs of the original plant.
    pseudo_control : PseudoControl or None
    delta : Polynomial
        ``det(sI - A)``.
    transmission_zeros : numpy.ndarray
    coupling_numerators : list of (outputs, inputs, Polynomial)
        Every order, state-space form.
    det_P : Rational
    elements : list of (output, input, Rational)
        ``P_ij``, common factors cancelled.
    effective_plants : list of (output, input, held, Rational)
        Each pair with every other output tightly held by the other inputs (pairs whose
        cofactor is identically zero, so that the others cannot be held, are left out).
    sequences : list of ClosureSequence
        Every pairing and closure order, best first.
    omega_max : float
        Practical crossover cap, rad/s.
    check_error : float
        Largest relative difference between the output and state-space forms.
    """

    plant: ct.StateSpace
    effectors: list[str]
    pseudo_control: PseudoControl | None
    delta: Polynomial
    transmission_zeros: np.ndarray
    coupling_numerators: list[tuple[list[str], list[str], Polynomial]]
    det_P: Rational
    elements: list[tuple[str, str, Rational]]
    effective_plants: list[tuple[str, str, list[tuple[str, str]], Rational]]
    sequences: list[ClosureSequence]
    omega_max: float
    check_error: float
    png_files: list[str] = field(default_factory=list)

    @property
    def outputs(self) -> list[str]:
        """Outputs of the square plant."""
        return list(self.plant.output_labels)

    @property
    def inputs(self) -> list[str]:
        """Inputs of the square plant (pseudo-controls when K was given)."""
        return list(self.plant.input_labels)

    @property
    def recommendation(self) -> ClosureSequence | None:
        """The best feasible sequence, or None when none is feasible."""
        best = self.sequences[0] if self.sequences else None
        return best if best is not None and best.feasible else None

    def numerator(self, outputs: Sequence[str], inputs: Sequence[str]) -> Polynomial:
        """A coupling numerator by names (any order; sign follows the pairing order)."""
        return CouplingNumerators(self.plant).numerator(outputs, inputs)

    def recommendation_text(self) -> str:
        """The recommendation in words."""
        best = self.recommendation
        if best is None:
            return "no pairing and closure order is feasible under the crossover rule"
        steps = []
        for k, lp in enumerate(best.loops):
            w = lp.omega_crossover_max
            lim = "no RHP-zero limit" if math.isinf(lp.omega_upper) else f"w_c < {w:.3g} rad/s"
            if math.isinf(lp.omega_upper) and w < self.omega_max:
                lim = f"w_c < {w:.3g} rad/s (earlier loop)"
            if math.isinf(lp.omega_upper) and w == self.omega_max:
                lim += f" (cap {self.omega_max:g})"
            what = "first" if k == 0 else "with the earlier loop(s) closed"
            steps.append(f"close {lp.output} with {lp.input} {what} ({lim})")
        return "; then ".join(steps)

    def to_dict(self) -> dict:
        """Plain data, keyed with the document's symbols where it has them."""
        pc = None if self.pseudo_control is None else {
            **self.pseudo_control.to_dict(), "effectors": list(self.effectors)}
        full = CouplingNumerators(self.plant)
        best = self.recommendation
        return {
            "outputs": self.outputs, "inputs": self.inputs, "effectors": list(self.effectors),
            "pseudo_control": pc,
            "Delta": self.delta.to_dict(),
            "transmission_zeros": roots_list(self.transmission_zeros),
            "coupling_numerators": [
                {"symbol": f"N^{{{' '.join(I)}}}_{{{' '.join(J)}}}", "outputs": I, "inputs": J,
                 "order": len(I) - 1, **N.to_dict()} for I, J, N in self.coupling_numerators],
            "output_coupling_numerators": [
                {"symbol": f"N_E^{{{' '.join(I)}}}_{{{' '.join(J)}}}", "outputs": I, "inputs": J,
                 **full.output_numerator(I, J).to_dict()} for I, J, _ in self.coupling_numerators],
            "coupling_numerator_check": {"max_rel_diff": self.check_error},
            "det_P": self.det_P.to_dict(),
            "elements": [{"symbol": f"{y}/{u}", "output": y, "input": u, **r.to_dict()}
                         for y, u, r in self.elements],
            "effective_plants": [
                {"symbol": _label(y, u, h), "output": y, "input": u, "held": [list(x) for x in h],
                 **r.to_dict()} for y, u, h, r in self.effective_plants],
            "pairings": [{"rank": k + 1, **s.to_dict()} for k, s in enumerate(self.sequences)],
            "recommendation": None if best is None else {
                "order": [list(p) for p in best.order],
                "crossover_limits_rad_s": [_finite(lp.omega_crossover_max) for lp in best.loops],
                "text": self.recommendation_text()},
            "omega_max_rad_s": self.omega_max,
            "rule": ("w_c < |z|/2 per RHP zero, w_c > 2|p| per RHP pole, w_c <= omega_max, "
                     "each loop no faster than the one closed before it"),
            "png_files": list(self.png_files),
        }

    def summary(self) -> str:
        """Readable text (Hess's shorthand: (a) = (s + a), [zeta, w] a quadratic)."""
        L = [f"Pairing analysis: outputs {self.outputs}, inputs {self.inputs}"]
        if self.pseudo_control is not None:
            L.append(f"  pseudo-controls u = K v, effectors {self.effectors}, K = "
                     f"{np.array2string(self.pseudo_control.K, separator=', ')}")
        tz = ", ".join(_fmt_root(z) for z in self.transmission_zeros) or "none"
        L += [f"Delta(s) = {factors_text(self.delta.roots)}",
              f"transmission zeros: {tz}",
              f"det P = {self.det_P.shorthand()}",
              f"output/state-space coupling numerators agree to {self.check_error:.1e}",
              "elements P_ij:"]
        L += [f"  {y}/{u} = {r.shorthand()}" for y, u, r in self.elements]
        L.append("effective plants, every other loop tightly closed:")
        L += [f"  {_label(y, u, h)} = {r.shorthand()}" for y, u, h, r in self.effective_plants]
        L.append(f"closure sequences, best first (w_c < |z|/2 per RHP zero, w_c > 2|p| per RHP "
                 f"pole, cap {self.omega_max:g} rad/s, no loop faster than the one before):")
        for k, s in enumerate(self.sequences):
            L.append(f"  #{k + 1} {'feasible' if s.feasible else 'infeasible'}, "
                     f"min zero damping {s.min_zero_damping:.3g}")
            L.append(s.describe())
        L.append("recommendation: " + self.recommendation_text())
        return "\n".join(L)


def _fmt_root(z: complex) -> str:
    if abs(z.imag) <= ROOT_TOL * max(1.0, abs(z)):
        return f"{z.real:.5g}"
    return f"{z.real:.5g}{z.imag:+.5g}j"


def _all_held(cn: CouplingNumerators, y: str, u: str) -> tuple | None:
    """(y, u, held, plant) with every other loop held, or None when its cofactor is zero."""
    held = list(zip([x for x in cn.outputs if x != y], [x for x in cn.inputs if x != u],
                    strict=True))
    try:
        return (y, u, held, effective_plant(cn, y, u, held))
    except SingularPlantError:
        return None


def pairing_analysis(
    sys: Any,
    outputs: Sequence[str] | None = None,
    inputs: Sequence[str] | None = None,
    pseudo_control: PseudoControl | None = None,
    omega_max: float = OMEGA_MAX,
) -> PairingResult:
    """Analyse every input-output pairing and loop-closure order of a square plant.

    Parameters
    ----------
    sys : control.StateSpace, control.TransferFunction or Plant
        The plant with named signals.
    outputs, inputs : sequence of str, optional
        A square selection (inputs name pseudo-controls when ``pseudo_control`` is given).
    pseudo_control : PseudoControl, optional
        ``u = K v`` applied before the selection (``P_E = P K``).
    omega_max : float
        Practical crossover cap in rad/s.

    Returns
    -------
    PairingResult
    """
    if not (omega_max > 0 and math.isfinite(omega_max)):
        raise CouplingError(f"omega_max must be a positive finite frequency, got {omega_max}")
    g = as_statespace(sys)
    effectors = list(g.input_labels)
    if pseudo_control is not None:
        g = pseudo_control.apply(g)
    g = select(g, outputs, inputs)
    if g.ninputs != g.noutputs or g.ninputs == 0:
        raise NotSquareError(
            f"pairing needs a square plant, got {g.noutputs} outputs {list(g.output_labels)} and "
            f"{g.ninputs} inputs {list(g.input_labels)}; choose --outputs/--inputs or a "
            "pseudo-control matrix"
        )
    cn = CouplingNumerators(g)
    if cn.full().gain == 0.0:
        raise SingularPlantError(f"det P(s) is identically zero for {cn.outputs} x {cn.inputs}")
    ys, us = cn.outputs, cn.inputs
    seqs = []
    for perm in itertools.permutations(us):
        pairs = list(zip(ys, perm, strict=True))
        for order in itertools.permutations(pairs):
            loops: list[LoopStep] = []
            prev = math.inf
            for y, u in order:
                step = _loop_step(cn, y, u, [(lp.output, lp.input) for lp in loops], prev,
                                  omega_max)
                loops.append(step)
                prev = step.omega_crossover_max
            seqs.append(ClosureSequence(loops))
    seqs.sort(key=lambda s: s.key(), reverse=True)
    return PairingResult(
        plant=g, effectors=effectors, pseudo_control=pseudo_control, delta=cn.delta,
        transmission_zeros=transmission_zeros(g), coupling_numerators=cn.all_numerators(),
        det_P=cn.det_P(),
        elements=[(y, u, cn.element(y, u).reduced()) for y in ys for u in us],
        effective_plants=[e for y in ys for u in us if (e := _all_held(cn, y, u)) is not None],
        sequences=seqs, omega_max=float(omega_max), check_error=cn.check(),
    )


def write_pngs(result: PairingResult, directory: str | Path) -> list[Path]:
    """Write step-response and magnitude matrices of the plant and of its effective plants.

    Parameters
    ----------
    result : PairingResult
    directory : str or Path
        Created if missing.

    Returns
    -------
    list of Path
        ``plant_step.png``, ``plant_magnitude.png``, ``effective_plants_magnitude.png``.
    """
    d = Path(directory)
    g = result.plant
    ys, us = result.outputs, result.inputs
    eff = {(y, u): r for y, u, _, r in result.effective_plants}
    zero = Rational(Polynomial(0.0), Polynomial(1.0))
    tight = ct.tf([[list(eff.get((y, u), zero).num.coeffs) for u in us] for y in ys],
                  [[list(eff.get((y, u), zero).den.coeffs) for u in us] for y in ys],
                  inputs=us, outputs=ys)
    w = np.logspace(-3, math.log10(max(10.0 * result.omega_max, 100.0)), 500)
    out = [
        step_response_matrix_png(g, d / "plant_step.png", title="plant step responses"),
        magnitude_matrix_png(g, d / "plant_magnitude.png", title="plant |P_ij(jw)|", omega=w),
        magnitude_matrix_png(tight, d / "effective_plants_magnitude.png", omega=w,
                             title="effective plants, other loops tightly closed"),
    ]
    result.png_files = [str(p) for p in out]
    return out


def _names_arg(text: str | None) -> list[str] | None:
    if text is None:
        return None
    names = [t.strip() for t in text.split(",") if t.strip()]
    if not names:
        raise CouplingError(f"expected a comma-separated list of signal names, got '{text}'")
    return names


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``flightsim design pairing`` to a parser.

    Parameters
    ----------
    parser : argparse.ArgumentParser
    """
    parser.add_argument(
        "--pseudo-control", metavar="K",
        help="pseudo-control matrix u = K v: a TOML/JSON file with K (and names), or with a "
             "[pseudo_control] table (a plant file may carry one), or an inline matrix "
             "'0,0.6; 0,1; 1,0' (rows separated by ';')")
    parser.add_argument("--outputs", metavar="NAMES",
                        help="comma-separated outputs of the square subset to analyse")
    parser.add_argument("--inputs", metavar="NAMES",
                        help="comma-separated inputs (pseudo-controls when K is given)")
    parser.add_argument("--omega-max", type=float, default=OMEGA_MAX, metavar="RAD_S",
                        help=f"practical crossover cap in rad/s (default {OMEGA_MAX:g})")
    parser.add_argument("--png", metavar="DIR",
                        help="write plant and effective-plant plots into DIR")


def run(plant: Any, args: argparse.Namespace) -> PairingResult:
    """Run the pairing analysis from parsed command-line options.

    Parameters
    ----------
    plant : flightsim.autopilots.plant.Plant
        The plant read from ``--plant``.
    args : argparse.Namespace
        Options added by :func:`add_arguments`.

    Returns
    -------
    PairingResult
        ``summary()`` for text, ``to_dict()`` for JSON; PNG paths in ``png_files``.
    """
    g = as_statespace(plant)
    spec = getattr(args, "pseudo_control", None)
    pc = None if spec is None else parse_pseudo_control(spec, g.ninputs)
    result = pairing_analysis(
        g, outputs=_names_arg(getattr(args, "outputs", None)),
        inputs=_names_arg(getattr(args, "inputs", None)), pseudo_control=pc,
        omega_max=getattr(args, "omega_max", OMEGA_MAX))
    if getattr(args, "png", None):
        write_pngs(result, args.png)
    return result


def _label(output: str, input: str, held: Sequence[tuple[str, str]]) -> str:
    tail = ", ".join(f"{y}->{u}" for y, u in held)
    return f"{output}/{input}" + (f" | {tail}" if tail else "")
