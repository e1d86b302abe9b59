"""What a Boksenbom-Hood design gives: the controller, the channel open loops, the closed loop
and its checks (stability, interaction, disturbances, robustness), as text and plain data.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import control as ct
import numpy as np
from flightsim.autopilots import margins as mg
from flightsim.autopilots.transfer_matrix import TransferMatrix
from flightsim.autopilots.zpk import Zpk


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
    scalar transfer functions :class:`~flightsim.autopilots.zpk.Zpk`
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
        return realize(self.c.with_names(self.error_names, self.inputs), "controller",
                        "c", self.tol)

    def plant(self) -> ct.StateSpace:
        """The plant ``A = T Ā S`` in state space (servo signals -> measured outputs)."""
        if self.plant_ss is not None:
            return self.plant_ss
        return realize(self.A, "plant", "x", self.tol)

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
        return close_loop(self.plant(), self.controller(), self.outputs, self.inputs)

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


def realize(tm: TransferMatrix, name: str, prefix: str, tol: float) -> ct.StateSpace:
    sys = ct.minreal(ct.ss(tm.to_tf()), tol=tol, verbose=False)
    return ct.ss(sys.A, sys.B, sys.C, sys.D, inputs=tm.inputs, outputs=tm.outputs,
                 states=[f"{prefix}{k}" for k in range(sys.nstates)], name=name)


def close_loop(plant: ct.StateSpace, ctrl: ct.StateSpace, outputs: list[str],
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
