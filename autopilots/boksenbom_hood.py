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
(:mod:`flightsim.autopilots.transfer_matrix`, :mod:`flightsim.autopilots.zpk`) with exact common factors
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

import itertools
from collections.abc import Mapping, Sequence

import control as ct
import numpy as np
from flightsim.autopilots.boksenbom_hood_result import BoksenbomHoodError, BoksenbomHoodResult, CrossFeedEdit
from flightsim.autopilots.plant import Plant
from flightsim.autopilots.transfer_matrix import TransferMatrix
from flightsim.autopilots.zpk import CANCEL_TOL, TransferMatrixError, Zpk

__all__ = ["design", "lead_lag"]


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


# ----------------------------------------------------------------------- helpers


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
