"""Sequential loop closure on a square (or pseudo-controlled) plant.

Loops are closed one at a time.  Loop k is designed on its *effective plant*:
the transfer function from its input to its output with loops 1..k-1 closed by
their actual compensators and the later loops open.  With the pairs of the
closed loops ``L`` and compensators ``G_l = g_l / h_l``, McRuer's rule (Hess,
seed 001, page 1, generalised to n loops) gives the effective plant as a ratio
of polynomials::

    y/u |_L = sum_{T in L} prod_{l in T} g_l prod_{l not in T} h_l N^{y y_T}_{u u_T}
              -------------------------------------------------------------
              sum_{T in L} prod_{l in T} g_l prod_{l not in T} h_l N^{y_T}_{u_T}

(sums over the subsets T of L, ``N^{}_{} = Delta``; coupling numerators from
:mod:`flightsim.autopilots.coupling`).  :func:`effective_plant_closed_ss` gets
the same plant by interconnecting state spaces, as an independent check.

Sign convention: every loop is a negative-feedback loop,
``u_l = G_l(s) (r_l - y_l)``, so the loop transfer is ``G_l * plant`` and the
closed loop is stable when ``1 + G_l P_eff`` has no RHP root.  Hess's AFTI G1
(eq 21) has to be entered with the opposite sign of its print to reproduce his
eq 22 (ERRATA), because the aileron-to-roll-rate gain is negative.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import control as ct
import numpy as np
from flightsim.autopilots.coupling import CouplingError, CouplingNumerators, as_statespace, effective_plant
from flightsim.autopilots.polynomial import ROOT_TOL, Polynomial, Rational, roots_list
from flightsim.autopilots.pseudo_controls import PseudoControl


class SequentialError(CouplingError):
    """Invalid loops or compensators for a sequential loop closure."""


def compensator_rational(G: Any) -> Rational:
    """A SISO compensator as a :class:`~flightsim.autopilots.polynomial.Rational`.

    Parameters
    ----------
    G : control.TransferFunction, control.StateSpace, float or (num, den)
        SISO; ``(num, den)`` are descending coefficient lists.

    Returns
    -------
    Rational
    """
    if isinstance(G, (int, float)):
        return Rational(Polynomial(float(G)), Polynomial(1.0))
    if isinstance(G, tuple) and len(G) == 2:
        num, den = G
    elif isinstance(G, (ct.TransferFunction, ct.StateSpace)):
        if G.ninputs != 1 or G.noutputs != 1:
            raise SequentialError(f"a compensator must be SISO, got {G.noutputs}x{G.ninputs}")
        tf = ct.tf(G) if isinstance(G, ct.StateSpace) else G
        num, den = tf.num[0][0], tf.den[0][0]
    else:
        raise SequentialError(
            f"compensator must be a SISO TransferFunction/StateSpace, a number or (num, den); "
            f"got {G!r}")
    n, d = Polynomial.from_coeffs(num), Polynomial.from_coeffs(den)
    if d.gain == 0.0:
        raise SequentialError("compensator denominator is zero")
    if n.degree > d.degree:
        raise SequentialError(f"compensator is improper (numerator degree {n.degree} > "
                              f"denominator degree {d.degree})")
    return Rational(n, d)


@dataclass
class Loop:
    """One loop: ``input = G (output_cmd - output)``.

    Attributes
    ----------
    output : str
        Controlled (and measured) output.
    input : str
        Plant input, or pseudo-control when a K is used.
    compensator : Any
        SISO compensator (see :func:`compensator_rational`).
    """

    output: str
    input: str
    compensator: Any

    def rational(self) -> Rational:
        """The compensator as a Rational."""
        return compensator_rational(self.compensator)


def _as_loops(loops: Sequence[Loop | tuple]) -> list[Loop]:
    out = [lp if isinstance(lp, Loop) else Loop(*lp) for lp in loops]
    ys, us = [lp.output for lp in out], [lp.input for lp in out]
    if len(set(ys)) != len(ys) or len(set(us)) != len(us):
        raise SequentialError(
            f"loops must use distinct outputs and inputs, got {list(zip(ys, us, strict=True))}")
    return out


def effective_plant_closed(sys: Any | CouplingNumerators, output: str, input: str,
                           closed: Sequence[Loop | tuple], tol: float = ROOT_TOL) -> Rational:
    """Effective plant ``output/input`` with the ``closed`` loops closed by their compensators.

    Parameters
    ----------
    sys : plant or CouplingNumerators
        The plant whose inputs the loops use (``P K`` for pseudo-controls).
    output, input : str
        The next loop's pair.
    closed : sequence of Loop or (output, input, compensator)
        Loops already closed.
    tol : float
        Relative tolerance of the exact common-factor cancellation.

    Returns
    -------
    Rational
        McRuer's rule with coupling numerators, common factors cancelled.
    """
    cn = sys if isinstance(sys, CouplingNumerators) else CouplingNumerators(sys)
    loops = _as_loops(closed)
    if output in [lp.output for lp in loops] or input in [lp.input for lp in loops]:
        raise SequentialError(f"({output}, {input}) overlaps a closed loop")
    G = [lp.rational() for lp in loops]
    num = den = Polynomial(0.0)
    for r in range(len(loops) + 1):
        for T in itertools.combinations(range(len(loops)), r):
            w = Polynomial(1.0)
            for k, g in enumerate(G):
                w = w * (g.num if k in T else g.den)
            ty = [loops[k].output for k in T]
            tu = [loops[k].input for k in T]
            num = num + w * cn.numerator([output, *ty], [input, *tu])
            den = den + w * cn.numerator(ty, tu)
    if den.gain == 0.0:
        raise SequentialError("the closed loops make the characteristic polynomial vanish")
    return Rational(num, den).reduced(tol)


def _loop_matrix(sys: ct.StateSpace, loops: list[Loop]) -> ct.StateSpace:
    """Static-free feedback block: measured outputs -> plant inputs, -G on each loop's pair."""
    ys, us = list(sys.output_labels), list(sys.input_labels)
    blocks = [ct.ss(ct.tf(lp.rational().num.coeffs, lp.rational().den.coeffs)) for lp in loops]
    G = ct.append(*blocks) if len(blocks) > 1 else blocks[0]
    Sy = np.zeros((len(loops), len(ys)))
    Su = np.zeros((len(us), len(loops)))
    for k, lp in enumerate(loops):
        Sy[k, ys.index(lp.output)] = 1.0
        Su[us.index(lp.input), k] = 1.0
    return ct.ss(G.A, G.B @ Sy, Su @ G.C, Su @ G.D @ Sy)


def effective_plant_closed_ss(sys: Any, output: str, input: str,
                              closed: Sequence[Loop | tuple]) -> ct.StateSpace:
    """The same effective plant by state-space interconnection and :func:`control.minreal`.

    Parameters
    ----------
    sys : plant
    output, input : str
    closed : sequence of Loop or (output, input, compensator)

    Returns
    -------
    control.StateSpace
        SISO, minimal.
    """
    g = as_statespace(sys)
    loops = _as_loops(closed)
    cl = ct.feedback(g, _loop_matrix(g, loops)) if loops else g
    i = list(g.output_labels).index(output)
    j = list(g.input_labels).index(input)
    siso = ct.ss(cl.A, cl.B[:, [j]], cl.C[[i], :], cl.D[[i], [j]])
    return ct.minreal(siso, verbose=False)


@dataclass
class LoopDesign:
    """One closed loop with its effective plant and margins.

    Attributes
    ----------
    loop : Loop
    held : list of (str, str)
        Earlier loops (closed by their compensators).
    plant : Rational
        Effective plant with the earlier loops closed by their compensators.
    plant_tight : Rational
        Effective plant with the earlier loops tightly closed (coupling.effective_plant).
    gain_margin : float
        Absolute (inf when the phase never crosses -180 deg).
    phase_margin_deg : float
    crossover_rad_s : float
        Gain-crossover frequency of ``G * plant`` (nan when none).
    """

    loop: Loop
    held: list[tuple[str, str]]
    plant: Rational
    plant_tight: Rational
    gain_margin: float
    phase_margin_deg: float
    crossover_rad_s: float

    def loop_transfer(self) -> ct.TransferFunction:
        """``G(s) * plant(s)``."""
        g = self.loop.rational()
        return ct.tf((g.num * self.plant.num).coeffs, (g.den * self.plant.den).coeffs)

    def to_dict(self) -> dict:
        """Plain data (inf/nan as null)."""
        def f(x: float) -> float | None:
            return float(x) if np.isfinite(x) else None
        return {"output": self.loop.output, "input": self.loop.input,
                "held": [list(h) for h in self.held],
                "compensator": self.loop.rational().to_dict(),
                "effective_plant": self.plant.to_dict(),
                "effective_plant_tight": self.plant_tight.to_dict(),
                "margins": {"gain_margin": f(self.gain_margin),
                            "phase_margin_deg": f(self.phase_margin_deg),
                            "crossover_rad_s": f(self.crossover_rad_s)}}


def _margins(L: ct.TransferFunction) -> tuple[float, float, float]:
    with np.errstate(all="ignore"):
        gm, pm, _, _, wgc, _ = ct.stability_margins(L)
    return float(gm), float(pm), float(wgc)


def _fmt(r: np.ndarray) -> str:
    return ", ".join(f"{p.real:.4g}" if abs(p.imag) < 1e-9 else f"{p.real:.4g}{p.imag:+.4g}j"
                     for p in r)


@dataclass
class SequentialDesign:
    """A sequential loop-closure design and its closed loop.

    Attributes
    ----------
    plant : control.StateSpace
        The effector plant (inputs = effector commands).
    pseudo_control : PseudoControl or None
        ``u = K v`` when the loops use pseudo-controls.
    loops : list of LoopDesign
        In closure order.
    """

    plant: ct.StateSpace
    pseudo_control: PseudoControl | None
    loops: list[LoopDesign]

    @property
    def commands(self) -> list[str]:
        """Controller command inputs, ``<output>_cmd``."""
        return [f"{ld.loop.output}_cmd" for ld in self.loops]

    @property
    def measurements(self) -> list[str]:
        """Controller measurement inputs (the loops' outputs)."""
        return [ld.loop.output for ld in self.loops]

    def controller(self) -> ct.StateSpace:
        """The controller: commands and measurements in, effector commands out.

        Returns
        -------
        control.StateSpace
            Inputs ``[<y>_cmd ..., <y> ...]``, outputs the plant's inputs,
            states ``G<k>_x<i>``; ``u = K v`` with ``v_k = G_k (r_k - y_k)``.
        """
        n = len(self.loops)
        blocks = [ct.ss(ct.tf(ld.loop.rational().num.coeffs, ld.loop.rational().den.coeffs))
                  for ld in self.loops]
        G = ct.append(*blocks) if n > 1 else blocks[0]
        effectors = list(self.plant.input_labels)
        if self.pseudo_control is None:
            dist = np.zeros((len(effectors), n))
            for k, ld in enumerate(self.loops):
                dist[effectors.index(ld.loop.input), k] = 1.0
        else:
            names = self.pseudo_control.names
            dist = self.pseudo_control.K[:, [names.index(ld.loop.input) for ld in self.loops]]
        E = np.hstack([np.eye(n), -np.eye(n)])
        states = [f"G{k + 1}_x{i}" for k, b in enumerate(blocks) for i in range(b.nstates)]
        return ct.ss(G.A, G.B @ E, dist @ G.C, dist @ G.D @ E, states=states,
                     inputs=self.commands + self.measurements, outputs=effectors,
                     name="sequential_controller")

    def closed_loop(self) -> ct.StateSpace:
        """Commands in; plant outputs and effector commands out.

        Returns
        -------
        control.StateSpace
            States: the plant's, then the controller's.
        """
        K = self.controller()
        P = self.plant
        p_out, u_in = list(P.output_labels), list(P.input_labels)
        n = len(self.loops)
        # measured outputs y_m = S P_out; controller u = Kr r - Ky y_m (Ky includes the sign)
        S = np.zeros((n, len(p_out)))
        for k, y in enumerate(self.measurements):
            S[k, p_out.index(y)] = 1.0
        Kr, Ky = K.D[:, :n], K.D[:, n:]
        Br, By = K.B[:, :n], K.B[:, n:]
        # u = Kc x_c + Kr r + Ky S (C x + D u)  ->  (I - Ky S D) u = ...
        M = np.eye(len(u_in)) - Ky @ S @ P.D
        if np.linalg.cond(M) > 1e12:
            raise SequentialError("the loop is algebraically ill-posed (I - K D singular)")
        Mi = np.linalg.inv(M)
        Ux = Mi @ Ky @ S @ P.C
        Uc = Mi @ K.C
        Ur = Mi @ Kr
        A = np.block([[P.A + P.B @ Ux, P.B @ Uc],
                      [By @ S @ (P.C + P.D @ Ux), K.A + By @ S @ P.D @ Uc]])
        B = np.vstack([P.B @ Ur, Br + By @ S @ P.D @ Ur])
        C = np.vstack([np.hstack([P.C + P.D @ Ux, P.D @ Uc]), np.hstack([Ux, Uc])])
        D = np.vstack([P.D @ Ur, Ur])
        return ct.ss(A, B, C, D, inputs=self.commands, outputs=p_out + u_in,
                     states=list(P.state_labels) + list(K.state_labels), name="closed_loop")

    def closed_loop_poles(self) -> np.ndarray:
        """Eigenvalues of the whole closed loop (plant and controller states)."""
        return np.linalg.eigvals(self.closed_loop().A)

    def input_output_poles(self) -> np.ndarray:
        """Poles of a minimal realisation from the commands to the controlled outputs."""
        cl = self.closed_loop()
        rows = [list(cl.output_labels).index(y) for y in self.measurements]
        io = ct.ss(cl.A, cl.B, cl.C[rows, :], cl.D[rows, :])
        return np.asarray(ct.minreal(io, verbose=False).poles(), dtype=complex)

    def hidden_modes(self) -> np.ndarray:
        """Closed-loop eigenvalues that do not show from commands to controlled outputs."""
        left = list(self.closed_loop_poles())
        for p in self.input_output_poles():
            left.pop(int(np.argmin([abs(p - q) for q in left])))
        return np.array(left, dtype=complex)

    def marginal_modes(self) -> np.ndarray:
        """Closed-loop eigenvalues on the imaginary axis (within ``ROOT_TOL``)."""
        return np.array([p for p in self.closed_loop_poles()
                         if abs(p.real) <= ROOT_TOL * max(1.0, abs(p))], dtype=complex)

    @property
    def internally_stable(self) -> bool:
        """Every closed-loop eigenvalue strictly in the left half plane."""
        return all(p.real < -ROOT_TOL * max(1.0, abs(p)) for p in self.closed_loop_poles())

    @property
    def stable(self) -> bool:
        """Commands-to-controlled-outputs stability (poles of the minimal closed loop in the LHP).

        A mode that this hides (e.g. the bank angle of a roll-rate loop, a pole at
        s = 0 that cancels the plant's transmission zero there) is listed by
        :meth:`hidden_modes` and :meth:`marginal_modes`.
        """
        return all(p.real < -ROOT_TOL * max(1.0, abs(p)) for p in self.input_output_poles())

    def to_dict(self) -> dict:
        """Plain data."""
        return {
            "convention": "u = G (r - y) on every loop (negative feedback)",
            "pseudo_control": None if self.pseudo_control is None else
            self.pseudo_control.to_dict(),
            "effectors": list(self.plant.input_labels),
            "loops": [ld.to_dict() for ld in self.loops],
            "closed_loop_poles": roots_list(self.closed_loop_poles()),
            "input_output_poles": roots_list(self.input_output_poles()),
            "hidden_modes": roots_list(self.hidden_modes()),
            "marginal_modes": roots_list(self.marginal_modes()),
            "internally_stable": self.internally_stable,
            "stable": self.stable,
        }

    def summary(self) -> str:
        """Readable text."""
        L = ["Sequential loop closure (u = G (r - y) on every loop)"]
        if self.pseudo_control is not None:
            L.append(f"  pseudo-controls {self.pseudo_control.names} through u = K v")
        for k, ld in enumerate(self.loops):
            held = ", ".join(f"{y}->{u}" for y, u in ld.held) or "none"
            L += [f"loop {k + 1}: {ld.loop.output} <- {ld.loop.input}, earlier loops closed: "
                  f"{held}",
                  f"  G = {ld.loop.rational().shorthand()}",
                  f"  effective plant = {ld.plant.shorthand()}",
                  f"  (earlier loops tight: {ld.plant_tight.shorthand()})",
                  f"  crossover {ld.crossover_rad_s:.3g} rad/s, phase margin "
                  f"{ld.phase_margin_deg:.3g} deg, gain margin {ld.gain_margin:.3g}"]
        hid, marg = self.hidden_modes(), self.marginal_modes()
        L.append(f"closed loop: {'stable' if self.stable else 'UNSTABLE'} from commands to "
                 f"controlled outputs; {'' if self.internally_stable else 'not '}internally stable")
        if hid.size:
            L.append(f"  modes hidden from commands to outputs: {_fmt(hid)}")
        if marg.size:
            L.append(f"  modes on the imaginary axis: {_fmt(marg)}")
        worst = max(self.closed_loop_poles(), key=lambda p: p.real)
        L.append(f"  rightmost closed-loop pole {worst:.4g}")
        return "\n".join(L)


def sequential_loop_closure(sys: Any, loops: Sequence[Loop | tuple],
                            pseudo_control: PseudoControl | None = None,
                            tol: float = ROOT_TOL) -> SequentialDesign:
    """Close the loops in the given order and evaluate each effective plant.

    Parameters
    ----------
    sys : control.StateSpace, control.TransferFunction or Plant
        The effector plant, with named signals.
    loops : sequence of Loop or (output, input, compensator)
        In closure order; inputs are pseudo-control names when ``pseudo_control`` is given.
    pseudo_control : PseudoControl, optional
        ``u = K v``.
    tol : float
        Exact-cancellation tolerance.

    Returns
    -------
    SequentialDesign
    """
    plant = as_statespace(sys)
    square = pseudo_control.apply(plant) if pseudo_control is not None else plant
    lps = _as_loops(loops)
    if not lps:
        raise SequentialError("no loops given")
    for lp in lps:
        if lp.output not in square.output_labels:
            raise SequentialError(f"unknown output '{lp.output}'; outputs are "
                                  f"{list(square.output_labels)}")
        if lp.input not in square.input_labels:
            raise SequentialError(f"unknown input '{lp.input}'; inputs are "
                                  f"{list(square.input_labels)}")
    cn = CouplingNumerators(square)
    designs = []
    for k, lp in enumerate(lps):
        eff = effective_plant_closed(cn, lp.output, lp.input, lps[:k], tol)
        held = [(x.output, x.input) for x in lps[:k]]
        tight = effective_plant(cn, lp.output, lp.input, held)
        g = lp.rational()
        gm, pm, wc = _margins(ct.tf((g.num * eff.num).coeffs, (g.den * eff.den).coeffs))
        designs.append(LoopDesign(lp, held, eff, tight, gm, pm, wc))
    return SequentialDesign(plant, pseudo_control, designs)

