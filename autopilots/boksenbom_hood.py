"""Non-interacting control by the transfer matrix (Boksenbom-Hood), after Darcy & Forbes (1958).

The plant seen by the controller is ``A = T Ā S``: the aircraft (or any plant)
transfer matrix ``Ā`` between a diagonal servo matrix ``S`` and a diagonal
transducer matrix ``T`` (Darcy & Forbes, Fig. 1, eqs 5-4, 5-5).  With unity
feedback of the measured outputs, ``y = (I + AC)^-1 AC x`` is non-interacting
exactly when ``AC = D`` is diagonal (eqs 2-6 to 2-9), i.e. ``C = A^-1 D``
(eq 2-10).  The designer chooses the diagonal elements ``c_ii`` by classical
compensation of the channel open loops ``d_ii = c_ii / a_ii^-1`` (eq 2-13;
``Y_o``), and the cross-feeds follow, ``c_ij = a_ij^-1 c_jj / a_jj^-1``
(eq 2-14).

What can go wrong is what this module reports:

* ``1 / a_ii^-1`` with right-half-plane poles (RHP zeros of the cofactor of
  ``a_ii``) makes the channel "impossible to compensate" (chapter IV); an
  interchange of inputs may remove them.
* Cross-feeds simplified by dropping high-frequency or troublesome factors
  (``c'_ij = q_ij c_ij``, eqs 4-1, 4-2) make ``D' = AC'`` non-diagonal; then the
  loop is stable only if the characteristic equation
  ``|I + D'| = (1 + d'11)(1 + d'22) - d'12 d'21`` has no RHP zeros (eqs 4-11,
  4-19), and the interaction is ``y1/x2 = d'12/|I+D'|`` (eqs 4-20, 4-21).
* Disturbances entering the controller (``C* u``) or the plant (``A* v``) give
  errors ``-(I + AC)^-1 A C* u`` and ``-(I + AC)^-1 A* v`` (eqs 3-2, 3-3).

Every transfer function is handled exactly in factored form
(:mod:`flightsim.autopilots.transfer_matrix`) with exact common factors
cancelled to a relative tolerance of 1e-6 (``tol``).  The document's
engineering cancellation of "essentially equal" left-half-plane factors is
applied only to the *displayed* channel open loops (``Y_o_simplified``,
``approx_tol``); all stability results use the exact functions and the
closed loop realized in state space.

Signal conventions
------------------
Channel i pairs plant output i with plant input i (after ``input_order``).
The controller maps the errors ``e_<y_i> = <y_i>_cmd - y_i`` (commands minus
measured outputs) to the servo signals named by the plant inputs.  The closed
loop maps the commands ``<y_i>_cmd`` to the measured outputs ``<y_i>``.
Indices in the Python API are 0-based; text (summary, CLI) uses the document's
1-based ``c11, c12, ...``.
"""

from __future__ import annotations

import argparse
import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import control as ct
import numpy as np
from flightsim.autopilots import margins as mg
from flightsim.autopilots.controllers import ControllerFileError, load_controller
from flightsim.autopilots.plant import Plant
from flightsim.autopilots.plots import magnitude_matrix_png, step_response_matrix_png
from flightsim.autopilots.transfer_matrix import (
    CANCEL_TOL,
    TransferMatrix,
    TransferMatrixError,
    Zpk,
)

__all__ = [
    "BoksenbomHoodError",
    "ImproperControllerError",
    "CrossFeedEdit",
    "BoksenbomHoodResult",
    "design",
    "lead_lag",
    "add_arguments",
    "run",
    "write_pngs",
]


class BoksenbomHoodError(ValueError):
    """Invalid input to the Boksenbom-Hood design (names the argument and what was expected)."""


class ImproperControllerError(BoksenbomHoodError):
    """A controller element has more zeros than poles and cannot be realized in state space.

    Attributes
    ----------
    elements : list of tuple
        ``(i, j, relative_degree)`` of each improper element, 0-based.
    """

    def __init__(self, elements: list[tuple[int, int, int]]) -> None:
        self.elements = elements
        text = ", ".join(f"c{i + 1}{j + 1} (zeros - poles = {-r})" for i, j, r in elements)
        super().__init__(
            f"the controller is improper and has no state-space realization: {text}; "
            "expected every c_ij to have at least as many poles as zeros "
            "(add high-frequency poles to c_ii or drop zeros of the cross-feeds)"
        )


def lead_lag(gain: float, tau_lead: float = 0.0, tau_lag: float = 0.0) -> Zpk:
    """``gain (tau_lead p + 1) / (tau_lag p + 1)``, the document's compensator form.

    Parameters
    ----------
    gain : float
        DC gain K.
    tau_lead, tau_lag : float
        Time constants (s) of numerator and denominator; 0 leaves the factor out.

    Returns
    -------
    Zpk
    """
    for name, v in (("gain", gain), ("tau_lead", tau_lead), ("tau_lag", tau_lag)):
        if not np.isfinite(v):
            raise BoksenbomHoodError(f"lead_lag: {name} must be finite, got {v}")
    return Zpk.from_coeffs([tau_lead * gain, gain] if tau_lead else [gain],
                           [tau_lag, 1.0] if tau_lag else [1.0])


@dataclass(frozen=True)
class CrossFeedEdit:
    """A deliberate change of one cross-feed, ``c'_ij = q_ij c_ij`` (eqs 4-1, 4-2, 5-12, 5-14).

    Applied to the exact non-interacting cross-feed in this order: drop the listed
    factors (each replaced by its DC value, so that ``q(0) = 1``), drop every factor
    faster than ``omega_max``, then multiply by ``factor``.

    Attributes
    ----------
    drop_zeros, drop_poles : tuple of complex
        Approximate roots of factors to remove (nearest root within ``rtol``).
    omega_max : float or None
        Remove all zeros and poles with ``|root| > omega_max`` (rad/s).
    factor : Zpk or None
        Extra multiplicative factor (e.g. an added lag ``1/(.4p+1)``).
    rtol : float
        Relative tolerance used to find the listed roots.
    """

    drop_zeros: tuple[complex, ...] = ()
    drop_poles: tuple[complex, ...] = ()
    omega_max: float | None = None
    factor: Zpk | None = None
    rtol: float = 0.05

    def apply(self, c: Zpk) -> Zpk:
        """The edited element ``q c``."""
        out = c.drop_roots(self.drop_zeros, self.drop_poles, self.rtol)
        if self.omega_max is not None:
            out = out.drop_fast(self.omega_max)
        if self.factor is not None:
            out = out * self.factor
        return out


def _roots_list(r: np.ndarray) -> list[list[float]]:
    return [[float(x.real), float(x.imag)] for x in np.asarray(r, dtype=complex)]


def _fmt_roots(r: np.ndarray, digits: int = 4) -> str:
    if len(r) == 0:
        return "none"
    parts = []
    for x in r:
        if abs(x.imag) > 0:
            sign = "+" if x.imag >= 0 else "-"
            parts.append(f"{x.real:.{digits}g}{sign}{abs(x.imag):.{digits}g}j")
        else:
            parts.append(f"{x.real:.{digits}g}")
    return ", ".join(parts)


@dataclass
class BoksenbomHoodResult:
    """Everything the transfer-matrix non-interacting design computed.

    Matrices are :class:`~flightsim.autopilots.transfer_matrix.TransferMatrix`,
    scalar transfer functions :class:`~flightsim.autopilots.transfer_matrix.Zpk`
    (exact, common factors cancelled).  Indices are 0-based.

    Attributes
    ----------
    inputs, outputs : list of str
        Plant inputs (after ``input_order``) and outputs; channel i is (outputs[i], inputs[i]).
    input_order : list of int
        Plant input k of the design is original plant input ``input_order[k]``.
    a_bar : TransferMatrix
        The plant ``Ā`` (columns in design order).
    servo, transducer : list of Zpk
        Diagonals of S (per design input) and T (per output).
    A : TransferMatrix
        ``T Ā S``.
    det_A : Zpk
        ``|A|``.
    a_inv : TransferMatrix
        ``A^-1`` (elements ``a_ij^-1``).
    channel_plant : list of Zpk
        ``1 / a_ii^-1``, the plant each diagonal compensator ``c_ii`` works on.
    compensation_rhp_poles : list of numpy.ndarray
        RHP poles of ``1 / a_ii^-1`` ("impossible compensation", chapter IV).
    interchange : list of dict
        For every input order: ``order`` and the RHP poles of each ``1 / a'_ii^-1``.
    c_diag : list of Zpk
        The chosen diagonal controllers.
    c_exact : TransferMatrix
        The non-interacting controller ``A^-1 D`` from ``c_diag`` (eqs 2-12, 2-14).
    c : TransferMatrix
        The controller as built (``c_exact`` with the cross-feed edits).
    q : dict
        ``(i, j) -> c_ij / c_exact_ij`` for each edited element.
    d : TransferMatrix
        ``D' = A C`` (diagonal when no cross-feed was edited).
    Y_o : list of Zpk
        Exact non-interacting channel open loops ``d_ii = c_ii / a_ii^-1`` (eqs 5-6, 5-7).
    Y_o_simplified : list of Zpk
        ``Y_o`` with essentially equal LHP factors cancelled (``approx_tol``), as printed.
    Y_o_loop_roots : list of numpy.ndarray
        Zeros of ``1 + Y_o[i]`` (nothing cancelled, see :meth:`Zpk.loop_roots`): the roots
        of channel i closed alone, non-interacting.
    loop_roots : list of numpy.ndarray
        Zeros of ``1 + d'_ii`` for the controller as built (nothing cancelled).
    char_eq : Zpk
        ``|I + D'|`` (eqs 4-11, 4-19), with exact common factors cancelled, so that a
        closed-loop root within ``tol`` of an open-loop pole shows in neither; the
        authoritative roots are ``characteristic_roots``.
    characteristic_roots : numpy.ndarray or None
        Poles of the closed loop realized in state space (None when the controller is
        improper).  They are the zeros of ``|I + D'| * phi_A * phi_C`` (phi = characteristic
        polynomials of the realizations of A and C).  A state-space plant is used with all
        its states (plus servo and transducer states), so modes the chosen inputs and
        outputs do not see are included; a transfer-matrix plant is realized minimally.
    stable : bool or None
        All characteristic roots in the open LHP.
    interaction : TransferMatrix or None
        Closed-loop ``y / x``; its off-diagonal elements are the interaction
        (eqs 4-20, 4-21).
    interaction_bound : float or None
        For 2x2: ``max_w (1 + M1)(1 + M2)|d'12 d'21|`` with ``M_i = max |d'_ii/(1+d'_ii)|``;
        below 1 it proves stability when the ``1 + d'_ii`` are stable (eq 4-13).
    improper : list of tuple
        ``(i, j, relative_degree)`` of controller elements that are improper.
    tol, approx_tol : float
        Exact and engineering cancellation tolerances used.
    """

    inputs: list[str]
    outputs: list[str]
    input_order: list[int]
    a_bar: TransferMatrix
    servo: list[Zpk]
    transducer: list[Zpk]
    A: TransferMatrix
    det_A: Zpk
    a_inv: TransferMatrix
    channel_plant: list[Zpk]
    compensation_rhp_poles: list[np.ndarray]
    interchange: list[dict]
    c_diag: list[Zpk]
    c_exact: TransferMatrix
    c: TransferMatrix
    q: dict[tuple[int, int], Zpk]
    d: TransferMatrix
    Y_o: list[Zpk]
    Y_o_simplified: list[Zpk]
    Y_o_loop_roots: list[np.ndarray]
    loop_roots: list[np.ndarray]
    char_eq: Zpk
    characteristic_roots: np.ndarray | None
    stable: bool | None
    interaction: TransferMatrix | None
    interaction_bound: float | None
    improper: list[tuple[int, int, int]]
    tol: float
    approx_tol: float
    plant_ss: ct.StateSpace | None = field(default=None, repr=False)
    png_files: list[str] = field(default_factory=list)
    margin_sigma: float = 0.0
    _robustness: Any = field(default=None, repr=False, compare=False)
    controller_file: str = ""
    controller_source: str = ""
    given: tuple[tuple[int, int], ...] = ()
    corrected: BoksenbomHoodResult | None = field(default=None, repr=False)

    @property
    def rhp_roots(self) -> np.ndarray:
        """Closed-loop roots in the closed right half plane (empty when stable or unrealizable)."""
        cl = self.characteristic_roots
        return np.zeros(0, complex) if cl is None else cl[cl.real >= 0]

    @property
    def n(self) -> int:
        """Number of channels."""
        return len(self.outputs)

    @property
    def error_names(self) -> list[str]:
        """Names of the error signals ``e_<y>`` (controller inputs)."""
        return [f"e_{y}" for y in self.outputs]

    @property
    def command_names(self) -> list[str]:
        """Names of the commands ``<y>_cmd`` (closed-loop inputs)."""
        return [f"{y}_cmd" for y in self.outputs]

    # ---------------------------------------------------------- realizations
    def controller(self) -> ct.StateSpace:
        """The controller C as a minimal state space, errors -> plant inputs.

        Inputs are ``e_<y_i>`` (command minus measured output), outputs the plant input
        names, states ``c0, c1, ...``.

        Returns
        -------
        control.StateSpace

        Raises
        ------
        ImproperControllerError
            If an element of C has more zeros than poles.
        """
        if self.improper:
            raise ImproperControllerError(self.improper)
        return _realize(self.c.with_names(self.error_names, self.inputs), "controller",
                        "c", self.tol)

    def plant(self) -> ct.StateSpace:
        """The plant ``A = T Ā S`` in state space (servo signals -> measured outputs)."""
        if self.plant_ss is not None:
            return self.plant_ss
        return _realize(self.A, "plant", "x", self.tol)

    def closed_loop(self) -> ct.StateSpace:
        """The unity-feedback closed loop, commands ``<y>_cmd`` -> measured outputs ``<y>``.

        Returns
        -------
        control.StateSpace

        Raises
        ------
        ImproperControllerError
            If an element of C has more zeros than poles.
        """
        return _close(self.plant(), self.controller(), self.outputs, self.inputs)

    def disturbance_errors(
        self, c_star: TransferMatrix | None = None, a_star: TransferMatrix | None = None
    ) -> tuple[TransferMatrix, TransferMatrix]:
        """Error transfer matrices of eq 3-3: ``-(I+AC)^-1 A C*`` and ``-(I+AC)^-1 A*``.

        Parameters
        ----------
        c_star : TransferMatrix, optional
            n x m matrix of how controller disturbances u enter (``delta = C e + C* u``).
            Default: one disturbance at the input of every element c_ij (column
            ``u_c<i><j>`` = c_ij in row i), as the document's n^2 drift signals.
        a_star : TransferMatrix, optional
            n x r matrix of how plant disturbances v enter (``y = A delta + A* v``).
            Default: ``A`` itself (a disturbance added to each servo signal).

        Returns
        -------
        (TransferMatrix, TransferMatrix)
            ``eps / u`` and ``eps / v``, rows named by the errors.
        """
        n = self.n
        if c_star is None:
            cols = [(i, j) for i in range(n) for j in range(n)]
            c_star = TransferMatrix(
                [[self.c[i, j] if r == i else 0.0 for (i, j) in cols] for r in range(n)],
                [f"u_c{i + 1}{j + 1}" for (i, j) in cols], self.inputs,
            )
        if a_star is None:
            a_star = self.A.with_names([f"v_{u}" for u in self.inputs], self.outputs)
        if c_star.nrows != n or a_star.nrows != n:
            raise BoksenbomHoodError(
                f"c_star and a_star need {n} rows, got {c_star.nrows} and {a_star.nrows}"
            )
        sens = self.sensitivity()
        e_u = -(sens @ (self.A @ c_star))
        e_v = -(sens @ a_star)
        return (e_u.with_names(c_star.inputs, self.error_names),
                e_v.with_names(a_star.inputs, self.error_names))

    def sensitivity(self) -> TransferMatrix:
        """``(I + AC)^-1`` (commands -> errors), exact from the state-space closed loop."""
        if self.improper:
            raise ImproperControllerError(self.improper)
        L = ct.series(self.controller(), self.plant())
        S = ct.feedback(ct.ss(np.zeros((0, 0)), np.zeros((0, self.n)), np.zeros((self.n, 0)),
                              np.eye(self.n)), L)
        return TransferMatrix.from_lti(S, self.tol).with_names(self.command_names,
                                                               self.error_names)

    def robustness(self, sigma: float | None = None):
        """Margins at the plant input (``L = C A``) and at the outputs (``L = A C``).

        Returns
        -------
        flightsim.autopilots.margins.Robustness or None
            None when the controller is improper (no realisation to break).
        """
        if self.improper:
            return None
        sigma = self.margin_sigma if sigma is None else sigma
        if self._robustness is None or self._robustness.sigma != sigma:
            C, P = self.controller(), self.plant()
            self._robustness = mg.robustness([
                mg.LoopBreak("plant input", ct.series(P, C), list(self.inputs)),
                mg.LoopBreak("plant output", ct.series(C, P), list(self.outputs)),
            ], sigma)
        return self._robustness

    # ------------------------------------------------------------ plain data
    def to_dict(self) -> dict[str, Any]:
        """Plain data with the document's symbols as keys.

        Polynomials are coefficient lists in descending powers of p, roots ``[re, im]``,
        matrices nested lists ``[i][j]`` of ``{num, den, zeros, poles, gain}``.
        """
        cl = self.characteristic_roots
        return {
            "method": "boksenbom-hood",
            "inputs": self.inputs,
            "outputs": self.outputs,
            "input_order": self.input_order,
            "a_bar": self.a_bar.to_dict(),
            "S": [s.to_dict() for s in self.servo],
            "T": [t.to_dict() for t in self.transducer],
            "A": self.A.to_dict(),
            "det_A": self.det_A.to_dict(),
            "a_inv": self.a_inv.to_dict(),
            "one_over_a_inv_ii": [g.to_dict() for g in self.channel_plant],
            "compensation_rhp_poles": [_roots_list(r) for r in self.compensation_rhp_poles],
            "interchange": [
                {"order": o["order"], "rhp_poles": [_roots_list(r) for r in o["rhp_poles"]]}
                for o in self.interchange
            ],
            "c_diag": [g.to_dict() for g in self.c_diag],
            "c_exact": self.c_exact.to_dict(),
            "c": self.c.to_dict(),
            "q": {f"q{i + 1}{j + 1}": g.to_dict() for (i, j), g in self.q.items()},
            "d": self.d.to_dict(),
            "Y_o": [g.to_dict() for g in self.Y_o],
            "Y_o_simplified": [g.to_dict() for g in self.Y_o_simplified],
            "Y_o_loop_roots": [_roots_list(r) for r in self.Y_o_loop_roots],
            "loop_roots": [_roots_list(r) for r in self.loop_roots],
            "char_eq": self.char_eq.to_dict(),
            "characteristic_roots": None if cl is None else _roots_list(cl),
            "stable": self.stable,
            "interaction": None if self.interaction is None else self.interaction.to_dict(),
            "interaction_bound": self.interaction_bound,
            "improper": [[i, j, r] for i, j, r in self.improper],
            "tol": self.tol,
            "approx_tol": self.approx_tol,
            "rhp_roots": _roots_list(self.rhp_roots),
            "controller_file": self.controller_file,
            "controller_source": self.controller_source,
            "given_as_printed": [f"c{i + 1}{j + 1}" for i, j in self.given],
            "corrected": None if self.corrected is None else self.corrected._brief_dict(),
            "png_files": list(self.png_files),
            "disturbance_errors": self._disturbance_dict(),
            **self._robustness_dict(),
        }

    def _brief_dict(self) -> dict[str, Any]:
        cl = self.characteristic_roots
        return {"controller_file": self.controller_file, "controller_source": self.controller_source,
                "c": self.c.to_dict(),
                "characteristic_roots": None if cl is None else _roots_list(cl),
                "stable": self.stable, "rhp_roots": _roots_list(self.rhp_roots)}

    def _stability_lines(self) -> list[str]:
        if self.characteristic_roots is None:
            return ["closed loop: not realizable (improper controller)"]
        out = [f"closed-loop roots: {_fmt_roots(self.characteristic_roots)}",
               f"stable: {self.stable}"]
        if not self.stable:
            out.append(f"UNSTABLE: right-half-plane closed-loop roots {_fmt_roots(self.rhp_roots)}")
        return out

    def _disturbance_dict(self) -> dict[str, Any] | str:
        """Eq 3-3's error transfer matrices, eps/u (u_cij at each c_ij) and eps/v (at each servo)."""
        if self.improper:
            return "not computed: the controller is improper"
        e_u, e_v = self.disturbance_errors()
        return {"eq": "3-3: eps = -(I + AC)^-1 A C* u - (I + AC)^-1 A* v; u_cij enters at the "
                      "input of c_ij, v_<input> at the servo input",
                "eps_over_u": {"inputs": list(e_u.inputs), "outputs": list(e_u.outputs),
                               "elements": e_u.to_dict()},
                "eps_over_v": {"inputs": list(e_v.inputs), "outputs": list(e_v.outputs),
                               "elements": e_v.to_dict()}}

    def _robustness_dict(self) -> dict[str, Any]:
        rb = self.robustness()
        if rb is None:
            why = "not computed: the controller is improper (no state-space loop to break)"
            return {"disk_margins": why, "delay_margin_s": why}
        return rb.to_dict()

    def summary(self) -> str:
        """Readable report of the design, in the document's notation (1-based)."""
        n = self.n
        L: list[str] = ["Boksenbom-Hood non-interacting design (Darcy & Forbes 1958)"]
        if self.controller_file:
            L.append(f"controller file: {self.controller_file}"
                     + (f" ({self.controller_source})" if self.controller_source else ""))
        pairs = ", ".join(f"{self.outputs[i]} <- {self.inputs[i]}" for i in range(n))
        L.append(f"channels: {pairs}")
        L.append("plant A-bar:")
        for i in range(n):
            for j in range(n):
                L.append(f"  a{i + 1}{j + 1} = {self.a_bar[i, j]}")
        L.append(f"|A| = {self.det_A}")
        for i in range(n):
            L.append(f"1/a{i + 1}{i + 1}^-1 = {self.channel_plant[i]}")
            L.append(f"  RHP poles: {_fmt_roots(self.compensation_rhp_poles[i])}")
        L.append("input interchange (RHP poles of 1/a'_ii^-1 per channel):")
        for o in self.interchange:
            names = [self.inputs[self.input_order.index(k)] if k in self.input_order else str(k)
                     for k in o["order"]]
            cnt = [len(r) for r in o["rhp_poles"]]
            L.append(f"  inputs {names}: {cnt}")
        for i in range(n):
            L.append(f"Y_o{i + 1} = {self.Y_o_simplified[i].format('time')}  (simplified)")
            L.append(f"  roots of 1 + Y_o{i + 1}: {_fmt_roots(self.Y_o_loop_roots[i])}")
        L.append("controller as built:")
        for i in range(n):
            for j in range(n):
                tag = (" (as given)" if (i, j) in self.given else
                       " (edited)" if (i, j) in self.q else "")
                L.append(f"  c{i + 1}{j + 1} = {self.c[i, j].format('time')}{tag}")
        for i in range(n):
            L.append(f"roots of 1 + d'{i + 1}{i + 1}: {_fmt_roots(self.loop_roots[i])}")
        L.append(f"zeros of |I + D'|: {_fmt_roots(self.char_eq.zeros)}")
        L += self._stability_lines()
        if self.interaction_bound is not None:
            L.append(f"interaction bound (1+M1)(1+M2)|d'12 d'21|: {self.interaction_bound:.4g}")
        rb = self.robustness()
        L.append("robustness: not computed (improper controller)" if rb is None else rb.summary())
        if self.corrected is not None:
            k = self.corrected
            L.append(f"beside it, the corrected design ({k.controller_file}"
                     + (f": {k.controller_source}" if k.controller_source else "") + "):")
            for i in range(k.n):
                for j in range(k.n):
                    L.append(f"  c{i + 1}{j + 1} = {k.c[i, j].format('time')}")
            L += ["  " + x for x in k._stability_lines()]
        return "\n".join(L)


# ----------------------------------------------------------------------- helpers
def _realize(tm: TransferMatrix, name: str, prefix: str, tol: float) -> ct.StateSpace:
    sys = ct.minreal(ct.ss(tm.to_tf()), tol=tol, verbose=False)
    return ct.ss(sys.A, sys.B, sys.C, sys.D, inputs=tm.inputs, outputs=tm.outputs,
                 states=[f"{prefix}{k}" for k in range(sys.nstates)], name=name)


def _close(plant: ct.StateSpace, ctrl: ct.StateSpace, outputs: list[str],
           inputs: list[str]) -> ct.StateSpace:
    """Unity negative feedback y -> e = x - y -> controller -> plant, feedthrough allowed."""
    Ap, Bp, Cp, Dp = (np.asarray(m, dtype=float) for m in (plant.A, plant.B, plant.C, plant.D))
    Ac, Bc, Cc, Dc = (np.asarray(m, dtype=float) for m in (ctrl.A, ctrl.B, ctrl.C, ctrl.D))
    n = len(outputs)
    W = np.eye(n) + Dp @ Dc
    if np.linalg.cond(W) > 1e12:
        raise BoksenbomHoodError(
            "the loop is not well posed: I + D_plant D_controller is singular at infinite "
            "frequency (|I + AC| vanishes as p -> infinity)"
        )
    M = np.linalg.inv(W)
    npx, ncx = Ap.shape[0], Ac.shape[0]
    # y = M (Cp xp + Dp Cc xc + Dp Dc x);  e = x - y;  u = Cc xc + Dc e
    Cy = M @ np.hstack([Cp, Dp @ Cc])
    Dy = M @ Dp @ Dc
    Ce, De = -Cy, np.eye(n) - Dy
    Cu = np.hstack([np.zeros((Cc.shape[0], npx)), Cc]) + Dc @ Ce
    Du = Dc @ De
    Acl = np.block([[Ap, np.zeros((npx, ncx))], [np.zeros((ncx, npx)), Ac]])
    Acl = Acl + np.vstack([Bp @ Cu, Bc @ Ce])
    Bcl = np.vstack([Bp @ Du, Bc @ De])
    states = [f"plant_{s}" for s in plant.state_labels] + [
        f"controller_{s}" for s in ctrl.state_labels]
    return ct.ss(Acl, Bcl, Cy, Dy, inputs=[f"{y}_cmd" for y in outputs],
                 outputs=list(outputs), states=states, name="closed_loop")


def _as_tm(plant: Plant | ct.LTI | TransferMatrix, tol: float
           ) -> tuple[TransferMatrix, ct.StateSpace | None]:
    if isinstance(plant, Plant):
        plant = plant.sys
    if isinstance(plant, TransferMatrix):
        return plant, None
    if isinstance(plant, (ct.StateSpace, ct.TransferFunction)):
        ss = plant if isinstance(plant, ct.StateSpace) else None
        return TransferMatrix.from_lti(plant, tol), ss
    raise BoksenbomHoodError(
        f"plant: expected a Plant, control.StateSpace, control.TransferFunction or "
        f"TransferMatrix, got {type(plant).__name__}"
    )


def _diag_list(x: Sequence | None, n: int, what: str) -> list[Zpk]:
    if x is None:
        return [Zpk.const(1.0)] * n
    if len(x) != n:
        raise BoksenbomHoodError(f"{what}: expected {n} diagonal elements, got {len(x)}")
    try:
        return [Zpk.coerce(e, f"{what}[{k}]") for k, e in enumerate(x)]
    except TransferMatrixError as exc:
        raise BoksenbomHoodError(str(exc)) from None


def _augmented_ss(ss: ct.StateSpace, order: list[int], servo: list[Zpk],
                  transducer: list[Zpk], inputs: list[str], outputs: list[str]
                  ) -> ct.StateSpace:
    """T * P[:, order] * S as a state space that keeps the plant's own states."""
    P = ct.ss(ss.A, np.asarray(ss.B)[:, order], ss.C, np.asarray(ss.D)[:, order])
    S = ct.ss(TransferMatrix.diag(servo).to_tf())
    T = ct.ss(TransferMatrix.diag(transducer).to_tf())
    sys = ct.series(S, P, T)
    states = ([f"servo{k}" for k in range(S.nstates)] + list(ss.state_labels)
              + [f"transducer{k}" for k in range(T.nstates)])
    if len(states) != sys.nstates:
        states = [f"x{k}" for k in range(sys.nstates)]
    return ct.ss(sys.A, sys.B, sys.C, sys.D, inputs=inputs, outputs=outputs, states=states,
                 name="plant")


def _interchange(A: TransferMatrix, det_A: Zpk, base_order: list[int]) -> list[dict]:
    n = A.nrows
    out = []
    perms = itertools.permutations(range(n)) if n <= 4 else [tuple(range(n))]
    for perm in perms:
        Ap = A.permute_columns(list(perm))
        d = det_A if list(perm) == list(range(n)) else Ap.det()
        rhp = []
        for i in range(n):
            cof = Ap.cofactor(i, i)
            rhp.append(np.zeros(0, complex) if cof.is_zero else (d / cof).rhp_poles())
        out.append({"order": [base_order[k] for k in perm], "rhp_poles": rhp})
    return out


def _interaction_bound(d: TransferMatrix) -> float | None:
    if d.shape != (2, 2):
        return None
    w = np.logspace(-4, 3, 1500) * 1j
    t1 = d[0, 0](w) / (1 + d[0, 0](w))
    t2 = d[1, 1](w) / (1 + d[1, 1](w))
    m1, m2 = float(np.max(np.abs(t1))), float(np.max(np.abs(t2)))
    return float(np.max((1 + m1) * (1 + m2) * np.abs(d[0, 1](w) * d[1, 0](w))))


# ------------------------------------------------------------------------ design
def design(
    plant: Plant | ct.StateSpace | ct.TransferFunction | TransferMatrix,
    c_diag: Sequence[Zpk | ct.TransferFunction | float],
    *,
    servo: Sequence[Zpk | ct.TransferFunction | float] | None = None,
    transducer: Sequence[Zpk | ct.TransferFunction | float] | None = None,
    input_order: Sequence[int] | None = None,
    edits: Mapping[tuple[int, int], CrossFeedEdit] | None = None,
    simplify_above: float | None = None,
    tol: float = CANCEL_TOL,
    approx_tol: float = 0.1,
    given: Mapping[tuple[int, int], Zpk | ct.TransferFunction | float] | None = None,
) -> BoksenbomHoodResult:
    """Design a non-interacting controller ``C = A^-1 D`` and check what it does.

    Parameters
    ----------
    plant : Plant, control.StateSpace, control.TransferFunction or TransferMatrix
        The square plant ``Ā`` (n inputs, n outputs), with named signals.
    c_diag : sequence
        The designer's diagonal controllers ``c_ii`` (numbers, SISO TransferFunctions
        or Zpk), one per channel.
    servo : sequence, optional
        Diagonal of S, one element per *original* plant input (default 1).
    transducer : sequence, optional
        Diagonal of T, one element per plant output (default 1).
    input_order : sequence of int, optional
        Interchange of inputs: design input k is plant input ``input_order[k]``
        (chapter IV).  Default: the plant's order.
    edits : mapping, optional
        ``{(i, j): CrossFeedEdit}`` for off-diagonal elements (0-based) that deviate
        from non-interaction, e.g. Darcy & Forbes' q2 and g1.
    simplify_above : float, optional
        Drop every factor faster than this (rad/s) from each cross-feed that has no
        explicit edit (the "simplified cross-feeds" of chapter IV).
    tol : float
        Exact-cancellation tolerance (relative).
    approx_tol : float
        Relative distance of "essentially equal" LHP factors cancelled in
        ``Y_o_simplified`` (display only).
    given : mapping, optional
        ``{(i, j): element}`` off-diagonal elements entered as printed (a controller file),
        used as they are instead of the theory's cross-feed; ``q`` reports their ratio to it.

    Returns
    -------
    BoksenbomHoodResult

    Raises
    ------
    BoksenbomHoodError
        If the plant is not square, ``|A|`` is identically zero, an argument has the
        wrong length, or an edit names a diagonal or missing element.
    """
    a_bar0, ss0 = _as_tm(plant, tol)
    n = a_bar0.nrows
    if a_bar0.ncols != n:
        raise BoksenbomHoodError(
            f"plant: the transfer-matrix method needs as many inputs as outputs, got "
            f"{a_bar0.ncols} inputs and {n} outputs"
        )
    order = list(range(n)) if input_order is None else [int(k) for k in input_order]
    if sorted(order) != list(range(n)):
        raise BoksenbomHoodError(
            f"input_order: expected a permutation of 0..{n - 1}, got {list(input_order or [])}"
        )
    servo0 = _diag_list(servo, n, "servo")
    trans = _diag_list(transducer, n, "transducer")
    cd = _diag_list(c_diag, n, "c_diag")
    if any(c.is_zero for c in cd):
        raise BoksenbomHoodError("c_diag: every diagonal controller must be non-zero")
    if not (0 < tol < 1e-2):
        raise BoksenbomHoodError(f"tol: expected a small positive number, got {tol}")
    if approx_tol < 0:
        raise BoksenbomHoodError(f"approx_tol: expected >= 0, got {approx_tol}")
    edits = dict(edits or {})
    for key in edits:
        i, j = key
        if not (0 <= i < n and 0 <= j < n) or i == j:
            raise BoksenbomHoodError(
                f"edits: key {key} must name an off-diagonal element (i, j), 0 <= i != j < {n}"
            )
    given = dict(given or {})
    for key in given:
        i, j = key
        if not (0 <= i < n and 0 <= j < n) or i == j:
            raise BoksenbomHoodError(
                f"given: key {key} must name an off-diagonal element (i, j), 0 <= i != j < {n}"
            )
        if key in edits:
            raise BoksenbomHoodError(f"c{i + 1}{j + 1}: given as printed and edited; choose one")
        try:
            given[key] = Zpk.coerce(given[key], f"given[{key}]")
        except TransferMatrixError as exc:
            raise BoksenbomHoodError(str(exc)) from None
    if simplify_above is not None and not simplify_above > 0:
        raise BoksenbomHoodError(f"simplify_above: expected a frequency > 0, got {simplify_above}")

    a_bar = a_bar0.permute_columns(order)
    sv = [servo0[k] for k in order]
    inputs, outputs = a_bar.inputs, a_bar.outputs
    A = TransferMatrix(
        [[trans[i] * a_bar[i, j] * sv[j] for j in range(n)] for i in range(n)], inputs, outputs
    )
    det_A = A.det()
    if det_A.is_zero:
        raise BoksenbomHoodError(
            "plant: |A| is identically zero, so the outputs cannot be controlled "
            "independently (eq 2-10 needs A^-1)"
        )
    a_inv = A.inv()
    for i in range(n):
        if a_inv[i, i].is_zero:
            raise BoksenbomHoodError(
                f"a{i + 1}{i + 1}^-1 is identically zero: d{i + 1}{i + 1} is arbitrary and "
                "this pairing is not supported; interchange the inputs (input_order)"
            )
    channel_plant = [a_inv[i, i].inverse() for i in range(n)]
    Y_o = [cd[i] * channel_plant[i] for i in range(n)]

    c_exact_rows = [[cd[i] if i == j else a_inv[i, j] * cd[j] / a_inv[j, j] for j in range(n)]
                    for i in range(n)]
    c_rows = [row[:] for row in c_exact_rows]
    q: dict[tuple[int, int], Zpk] = {}
    for i in range(n):
        for j in range(n):
            if (i, j) in given:
                c_rows[i][j] = given[(i, j)]
                if not c_exact_rows[i][j].is_zero and not given[(i, j)].is_zero:
                    q[(i, j)] = c_rows[i][j] / c_exact_rows[i][j]
                continue
            if i == j or c_exact_rows[i][j].is_zero:
                continue
            edit = edits.get((i, j))
            if edit is None and simplify_above is not None:
                edit = CrossFeedEdit(omega_max=simplify_above)
            if edit is None:
                continue
            try:
                c_rows[i][j] = edit.apply(c_exact_rows[i][j])
            except TransferMatrixError as exc:
                raise BoksenbomHoodError(f"edits[({i}, {j})] on c{i + 1}{j + 1}: {exc}") from None
            q[(i, j)] = c_rows[i][j] / c_exact_rows[i][j]
    errs = [f"e_{y}" for y in outputs]
    c_exact = TransferMatrix(c_exact_rows, errs, inputs)
    c = TransferMatrix(c_rows, errs, inputs)
    d = A @ c
    char_eq = (TransferMatrix.identity(n) + d).det()
    loop_roots = [d[i, i].loop_roots() for i in range(n)]
    improper = [(i, j, c[i, j].relative_degree) for i in range(n) for j in range(n)
                if not c[i, j].is_proper]

    plant_ss = None
    if ss0 is not None:
        plant_ss = _augmented_ss(ss0, order, sv, trans, inputs, outputs)
    result = BoksenbomHoodResult(
        inputs=inputs, outputs=outputs, input_order=order, a_bar=a_bar, servo=sv,
        transducer=trans, A=A, det_A=det_A, a_inv=a_inv, channel_plant=channel_plant,
        compensation_rhp_poles=[g.rhp_poles() for g in channel_plant],
        interchange=_interchange(A, det_A, order), c_diag=cd, c_exact=c_exact, c=c, q=q,
        d=d, Y_o=Y_o, Y_o_simplified=[g.approx_cancel(approx_tol) for g in Y_o],
        Y_o_loop_roots=[g.loop_roots() for g in Y_o], loop_roots=loop_roots,
        char_eq=char_eq, characteristic_roots=None, stable=None, interaction=None,
        interaction_bound=_interaction_bound(d), improper=improper, tol=tol,
        approx_tol=approx_tol, plant_ss=plant_ss,
    )
    if not improper:
        cl = result.closed_loop()
        roots = np.linalg.eigvals(cl.A) if cl.nstates else np.zeros(0, complex)
        result.characteristic_roots = roots[np.lexsort((roots.imag, roots.real))]
        result.stable = bool(np.all(roots.real < 0))
        result.interaction = TransferMatrix.from_lti(cl, tol)
    return result


# --------------------------------------------------------------------------- CLI
def _coeffs(text: str, what: str) -> list[float]:
    try:
        vals = [float(v) for v in text.replace(" ", "").split(",") if v != ""]
    except ValueError:
        raise BoksenbomHoodError(
            f"{what}: expected comma-separated numbers (descending powers of p), got {text!r}"
        ) from None
    if not vals:
        raise BoksenbomHoodError(f"{what}: expected at least one coefficient, got {text!r}")
    return vals


def _channel(text: str, n: int, what: str) -> int:
    try:
        k = int(text)
    except ValueError:
        raise BoksenbomHoodError(
            f"{what}: channel must be an integer 1..{n}, got {text!r}"
        ) from None
    if not 1 <= k <= n:
        raise BoksenbomHoodError(f"{what}: channel must be in 1..{n}, got {k}")
    return k - 1


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``flightsim design boksenbom-hood`` to ``parser``.

    Channels and elements are numbered from 1, as in the document (c11, c21, ...).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The sub-command parser.
    """
    g = parser.add_argument_group("Boksenbom-Hood (transfer-matrix) design")
    g.add_argument("--controller", default=None, metavar="NAME|FILE",
                   help="controller file (TOML) with c11, c12, ... in the document's form (gain "
                        "and time constants, factors, roots, or exact cross-feeds); a bare name "
                        "is shipped: darcy_printed, darcy_corrected")
    g.add_argument("--cii", nargs=3, action="append", default=[], metavar=("CH", "NUM", "DEN"),
                   help="diagonal controller c_ii of channel CH as coefficient lists in "
                        "descending powers of p, e.g. --cii 1 1,0.5 0.1,1")
    g.add_argument("--cii-leadlag", nargs=4, action="append", default=[],
                   metavar=("CH", "K", "T_LEAD", "T_LAG"),
                   help="c_ii = K (T_LEAD p + 1)/(T_LAG p + 1), e.g. --cii-leadlag 2 -1 1.2 0.02")
    g.add_argument("--servo", nargs=3, action="append", default=[], metavar=("CH", "NUM", "DEN"),
                   help="servo s_jj of plant input CH (default: the plant file's [servo] "
                        "table, else 1)")
    g.add_argument("--transducer", nargs=3, action="append", default=[],
                   metavar=("CH", "NUM", "DEN"),
                   help="transducer t_ii of output CH (default: the plant file's [transducer] "
                        "table, else 1)")
    g.add_argument("--input-order", default=None, metavar="K1,K2,...",
                   help="interchange inputs: design input k is plant input K_k (1-based)")
    g.add_argument("--drop", nargs=4, action="append", default=[],
                   metavar=("I", "J", "KIND", "ROOT"),
                   help="drop the factor at ROOT (KIND zero|pole) from cross-feed c_IJ, "
                        "keeping its DC gain, e.g. --drop 2 1 pole 8.5")
    g.add_argument("--simplify-above", type=float, default=None, metavar="OMEGA",
                   help="drop cross-feed factors faster than OMEGA rad/s")
    g.add_argument("--cancel-tol", type=float, default=CANCEL_TOL,
                   help=f"exact pole-zero cancellation tolerance (default {CANCEL_TOL})")
    g.add_argument("--approx-tol", type=float, default=0.1,
                   help="relative tolerance of the displayed Y_o simplification (default 0.1)")
    g.add_argument("--png", default=None, metavar="DIR",
                   help="write controller magnitudes (cf. Fig. 8), step responses and sigma(S), "
                        "sigma(T) to DIR")
    g.add_argument("--sigma", type=float, default=0.0,
                   help="disk-margin skew (0 balanced, as MATLAB's diskmargin; default 0)")


def _file_diag(plant: Plant, key: str) -> list[Zpk] | None:
    """The plant file's ``[servo]`` (per input) or ``[transducer]`` (per output) table, if any.

    Each entry is ``NAME = { num = [...], den = [...] }``; signals not listed get 1.
    """
    table = (getattr(plant, "extra", None) or {}).get(key)
    if table is None:
        return None
    names = plant.inputs if key == "servo" else plant.outputs
    if not isinstance(table, dict):
        raise BoksenbomHoodError(f"{plant.source}: key '{key}': expected a table of "
                                 f"{{num, den}} by signal name")
    unknown = sorted(set(table) - set(names))
    if unknown:
        raise BoksenbomHoodError(f"{plant.source}: key '{key}': {unknown} not among {names}")
    out = []
    for name in names:
        e = table.get(name, {"num": [1.0], "den": [1.0]})
        if not isinstance(e, dict) or "num" not in e or "den" not in e:
            raise BoksenbomHoodError(f"{plant.source}: key '{key}.{name}': expected "
                                     f"{{num = [...], den = [...]}}")
        try:
            out.append(Zpk.from_coeffs([float(x) for x in e["num"]], [float(x) for x in e["den"]]))
        except (TypeError, ValueError, TransferMatrixError) as exc:
            raise BoksenbomHoodError(f"{plant.source}: key '{key}.{name}': {exc}") from None
    return out


def run(plant: Plant, args: argparse.Namespace) -> BoksenbomHoodResult:
    """Run the design from parsed CLI options.

    Parameters
    ----------
    plant : Plant
        The plant file's contents.
    args : argparse.Namespace
        Options from :func:`add_arguments`.

    Returns
    -------
    BoksenbomHoodResult

    Raises
    ------
    BoksenbomHoodError
        On a missing or malformed option.
    """
    n = len(plant.outputs)
    if len(plant.inputs) != n:
        raise BoksenbomHoodError(
            f"{plant.source}: the plant has {len(plant.inputs)} inputs and {n} outputs; "
            "the transfer-matrix method needs a square plant"
        )
    spec = getattr(args, "controller", None)
    if spec:
        return _run_controller_file(plant, args, spec)
    cd: list[Zpk | None] = [None] * n
    for ch, num, den in getattr(args, "cii", []) or []:
        k = _channel(ch, n, "--cii")
        cd[k] = Zpk.from_coeffs(_coeffs(num, "--cii NUM"), _coeffs(den, "--cii DEN"))
    for ch, kk, t1, t2 in getattr(args, "cii_leadlag", []) or []:
        k = _channel(ch, n, "--cii-leadlag")
        vals = _coeffs(f"{kk},{t1},{t2}", "--cii-leadlag K T_LEAD T_LAG")
        cd[k] = lead_lag(*vals)
    missing = [k + 1 for k, c in enumerate(cd) if c is None]
    if missing:
        raise BoksenbomHoodError(
            f"no diagonal controller for channel(s) {missing}: give --cii CH NUM DEN or "
            "--cii-leadlag CH K T_LEAD T_LAG for each"
        )

    def diag(opt: str, items: list) -> list[Zpk] | None:
        out = _file_diag(plant, opt.removeprefix("--"))
        if not items:
            return out
        out = out or [Zpk.const(1.0)] * n
        for ch, num, den in items:
            k = _channel(ch, n, opt)
            out[k] = Zpk.from_coeffs(_coeffs(num, f"{opt} NUM"), _coeffs(den, f"{opt} DEN"))
        return out

    order = None
    if getattr(args, "input_order", None):
        order = [_channel(t, n, "--input-order") for t in str(args.input_order).split(",")]
    edits: dict[tuple[int, int], dict[str, list[complex]]] = {}
    for i, j, kind, root in getattr(args, "drop", []) or []:
        key = (_channel(i, n, "--drop I"), _channel(j, n, "--drop J"))
        if kind not in ("zero", "pole"):
            raise BoksenbomHoodError(f"--drop KIND: expected 'zero' or 'pole', got {kind!r}")
        try:
            r = complex(root.replace("i", "j"))
        except ValueError:
            raise BoksenbomHoodError(f"--drop ROOT: expected a number, got {root!r}") from None
        edits.setdefault(key, {"zero": [], "pole": []})[kind].append(r)
    result = design(
        plant, cd, servo=diag("--servo", getattr(args, "servo", []) or []),
        transducer=diag("--transducer", getattr(args, "transducer", []) or []),
        input_order=order,
        edits={k: CrossFeedEdit(tuple(v["zero"]), tuple(v["pole"])) for k, v in edits.items()},
        simplify_above=getattr(args, "simplify_above", None),
        tol=getattr(args, "cancel_tol", CANCEL_TOL), approx_tol=getattr(args, "approx_tol", 0.1),
    )
    result.margin_sigma = float(getattr(args, "sigma", 0.0) or 0.0)
    if getattr(args, "png", None):
        result.png_files = write_pngs(result, args.png)
    return result


def _run_controller_file(plant: Plant, args: argparse.Namespace, spec: str,
                         follow_corrected: bool = True) -> BoksenbomHoodResult:
    """The design with the controller of a controller file (and its ``corrected`` one beside)."""
    n = len(plant.outputs)
    clash = [o for o in ("cii", "cii_leadlag", "drop") if getattr(args, o, None)]
    if clash:
        raise BoksenbomHoodError(f"--controller {spec}: gives every element; drop "
                                 + ", ".join("--" + o.replace("_", "-") for o in clash))
    try:
        cf = load_controller(spec)
    except ControllerFileError as exc:
        raise BoksenbomHoodError(str(exc)) from None
    if cf.n != n:
        raise BoksenbomHoodError(f"{cf.path}: a {cf.n}x{cf.n} controller for a plant with {n} "
                                 "channels")
    edits = {k: CrossFeedEdit(e.drop_zeros, e.drop_poles, e.omega_max)
             for k, e in cf.exact().items() if e.drop_zeros or e.drop_poles or e.omega_max}

    def diag(key: str, items: list) -> list[Zpk] | None:
        out = _file_diag(plant, key)
        for ch, num, den in items or []:
            out = out or [Zpk.const(1.0)] * n
            out[_channel(ch, n, f"--{key}")] = Zpk.from_coeffs(
                _coeffs(num, f"--{key} NUM"), _coeffs(den, f"--{key} DEN"))
        return out

    order = None
    if getattr(args, "input_order", None):
        order = [_channel(t, n, "--input-order") for t in str(args.input_order).split(",")]
    result = design(
        plant, cf.diagonal(), servo=diag("servo", getattr(args, "servo", [])),
        transducer=diag("transducer", getattr(args, "transducer", [])), input_order=order,
        edits=edits, simplify_above=getattr(args, "simplify_above", None),
        tol=getattr(args, "cancel_tol", CANCEL_TOL), approx_tol=getattr(args, "approx_tol", 0.1),
        given=cf.given(),
    )
    result.controller_file = cf.path
    result.controller_source = cf.source
    result.given = tuple(sorted(cf.given()))
    result.margin_sigma = float(getattr(args, "sigma", 0.0) or 0.0)
    if follow_corrected and cf.corrected:
        result.corrected = _run_controller_file(plant, args, cf.corrected, follow_corrected=False)
    if getattr(args, "png", None) and follow_corrected:
        result.png_files = write_pngs(result, args.png)
    return result


def write_pngs(result: BoksenbomHoodResult, directory: str | Path,
               t_final: float = 60.0) -> list[str]:
    """Write the controller magnitude matrix (cf. Fig. 8) and, if stable, the step responses.

    Parameters
    ----------
    result : BoksenbomHoodResult
        A design whose controller is proper.
    directory : str or Path
        Output folder (created).
    t_final : float
        Length of the step responses (s).

    Returns
    -------
    list of str
        The files written.
    """
    out = Path(directory)
    files = [str(magnitude_matrix_png(result.controller(), out / "bh_controller_magnitude.png",
                                      title="controller |c_ij(jw)|"))]
    if result.stable:
        files.append(str(step_response_matrix_png(result.closed_loop(),
                                                  out / "bh_closed_loop_step.png",
                                                  title="closed loop y / x",
                                                  t_final=t_final)))
    rb = result.robustness()
    if rb is not None:
        files += rb.write_pngs(out, "bh", "Boksenbom-Hood")
    return files
