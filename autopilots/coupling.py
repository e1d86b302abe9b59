"""Coupling numerators, transmission zeros, effective plants and input-output pairing.

This is the frequency-domain analysis of square control architectures in Hess's
"Transmission Zeros, Coupling Numerators and Input-Output Pairing in Square
Control System Architectures" (seed 001), generalised from 2x2 to n x n.

Two forms of coupling numerator
-------------------------------
For a plant ``x' = Ax + Bu, y = Cx + Du`` with ``P(s) = C(sI - A)^-1 B + D``:

* the *state-space* (McRuer) form, a polynomial: for ordered outputs
  ``I = (i_1..i_k)`` paired with ordered inputs ``J = (j_1..j_k)``::

      N^{y_I}_{u_J}(s) = det [[sI - A, -B_J], [C_I, D_IJ]] = Delta(s) det P_IJ(s)

  with ``Delta(s) = det(sI - A)`` (the ``k = 0`` numerator).  Its roots are the
  invariant zeros of ``(A, B_J, C_I, D_IJ)``, found with slycot's AB08ND (the
  routine behind :func:`control.zeros`); its gain is fitted by evaluating the
  determinant at a few complex points, which also checks the root count.  When
  that check fails, AB08ND's rank decisions are retried at tolerances that allow
  for the rounding of the realization (a mis-ranked infinite zero shows up as a
  "finite" one near 1/eps), and a result is taken only if it passes the same check.

* the *output* form of the document, ``E(s) = P(s)^-1`` and ``E y = u``: the
  numerator ``N_E^{y_I}_{u_J}(s)`` is the determinant of ``E(s)`` with the
  column of each ``y_{i_k}`` replaced by the unit column of ``u_{j_k}``, and the
  output-form ``Delta`` is ``det E``.  It is a rational function, equal to
  ``N^{y_I}_{u_J} / N^{y}_{u}`` (the full-order numerator), so that both forms
  give the same ratios ``N / Delta = det P_IJ``.  :func:`output_coupling_numerator_at`
  evaluates it from its definition at complex points and
  :meth:`CouplingNumerators.check` compares the two forms there.

Effective plants and the sign of eq 16
--------------------------------------
With the pairs in ``H`` held tightly (``|G| -> oo``) and every other loop open,
McRuer's rule reduces to ``y_i/u_j |_H = N^{y_i y_H}_{u_j u_H} / N^{y_H}_{u_H}``.
With *all* other outputs held by all other inputs this is ``det P / C_ij``
(``C_ij`` the cofactor), i.e. ``-det P / P_ji`` for an off-diagonal pair of a
2x2 plant: the ERRATA's sign, not the ``+`` printed in eq 16.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import Any

import control as ct
import numpy as np
import scipy.linalg
from flightsim.autopilots.polynomial import (
    ROOT_TOL,
    Polynomial,
    Rational,
    match_roots,
    sorted_roots,
)
from slycot import ab08nd

#: Relative agreement required between the Rosenbrock determinant ``det R(s)`` and
#: ``gain * prod(s - z)`` over the invariant zeros ``z``, at points on a circle around
#: every pole and zero; a numerator that misses it is refused as ill-conditioned.
CHECK_TOL = 1e-6

#: AB08ND rank tolerances tried in turn when the zeros found at its default
#: (``sqrt((n+p)(n+m)) eps``) fail that check; a result found at one of them must
#: pass the same check and may only have moved to infinity candidates that the check
#: cannot tell from infinite ones (see ``CouplingNumerators._compute``).  They span
#: the rounding that computing a realization leaves (a few to a few hundred eps of
#: the data's size: 1e-13 is the most any plant of the tests needs) and stop there:
#: a pivot above 1e-12 is taken as data, so that a system whose zeros lie where the
#: determinant cannot confirm them is still refused as ill-conditioned.
RANK_TOLS = (1e-14, 1e-13, 1e-12)


class CouplingError(ValueError):
    """Invalid input to a coupling-numerator or pairing computation."""


class SignalNameError(CouplingError):
    """A signal name that the system does not have."""


class NotSquareError(CouplingError):
    """An analysis that needs as many outputs as inputs got a non-square selection."""


class SingularPlantError(CouplingError):
    """``det P(s)`` is identically zero, so ``P^-1`` and the effective plants do not exist."""


# --------------------------------------------------------------------------- polynomials


def is_rhp(r: complex, tol: float = ROOT_TOL) -> bool:
    """True when ``r`` lies strictly in the right half plane (beyond ``tol`` relative)."""
    return r.real > tol * max(1.0, abs(r))


def damping(r: complex) -> float:
    """Damping ratio ``-Re r / |r|`` (1 for the origin)."""
    return 1.0 if abs(r) < 1e-12 else float(-r.real / abs(r))


# --------------------------------------------------------------------------- systems


def as_statespace(sys: Any) -> ct.StateSpace:
    """A python-control StateSpace from a StateSpace, TransferFunction or Plant."""
    if hasattr(sys, "as_ss"):
        sys = sys.as_ss()
    if isinstance(sys, ct.TransferFunction):
        return ct.ss(sys, inputs=sys.input_labels, outputs=sys.output_labels)
    if isinstance(sys, ct.StateSpace):
        return sys
    raise CouplingError(f"expected a control.StateSpace, TransferFunction or Plant, got {sys!r}")


def _index(names: Sequence[str], wanted: Sequence[str], kind: str) -> list[int]:
    if isinstance(wanted, str):
        wanted = [wanted]
    out = []
    for w in wanted:
        if w not in names:
            raise SignalNameError(f"unknown {kind} '{w}'; the system's {kind}s are {list(names)}")
        out.append(list(names).index(w))
    if len(set(out)) != len(out):
        raise SignalNameError(f"repeated {kind} in {list(wanted)}")
    return out


def transfer_matrix_at(sys: Any, s: complex) -> np.ndarray:
    """``P(s) = C (sI - A)^-1 B + D`` at a complex point."""
    g = as_statespace(sys)
    A, B, C, D = (np.asarray(m, dtype=float) for m in (g.A, g.B, g.C, g.D))
    if A.shape[0] == 0:
        return D.astype(complex)
    return C @ np.linalg.solve(s * np.eye(A.shape[0]) - A, B) + D


def _perm_sign(idx: Sequence[int]) -> int:
    sign, seen = 1, list(idx)
    for i in range(len(seen)):
        for j in range(i + 1, len(seen)):
            if seen[i] > seen[j]:
                sign = -sign
    return sign


class CouplingNumerators:
    """Coupling numerators of one state-space system, computed once and cached.

    Parameters
    ----------
    sys : control.StateSpace, control.TransferFunction or Plant
        The plant (any number of inputs and outputs; named signals).
    """

    def __init__(self, sys: Any) -> None:
        self.sys = as_statespace(sys)
        self.inputs = list(self.sys.input_labels)
        self.outputs = list(self.sys.output_labels)
        self._A = np.asarray(self.sys.A, dtype=float)
        self._B = np.asarray(self.sys.B, dtype=float)
        self._C = np.asarray(self.sys.C, dtype=float)
        self._D = np.asarray(self.sys.D, dtype=float)
        self._cache: dict[tuple[tuple[int, ...], tuple[int, ...]], Polynomial] = {}

    @property
    def delta(self) -> Polynomial:
        """``Delta(s) = det(sI - A)``, the order -1 (empty) numerator."""
        return Polynomial(1.0, np.linalg.eigvals(self._A).astype(complex)
                          if self._A.size else np.zeros(0, complex))

    def numerator(self, outputs: Sequence[str], inputs: Sequence[str]) -> Polynomial:
        """``N^{y_I}_{u_J}(s) = det [[sI - A, -B_J], [C_I, D_IJ]]`` (state-space form).

        Parameters
        ----------
        outputs, inputs : sequence of str
            Equally many names; the k-th output is paired with the k-th input,
            which fixes the sign.

        Returns
        -------
        Polynomial
            The coupling numerator of order ``len(outputs) - 1``.
        """
        I = _index(self.outputs, outputs, "output")
        J = _index(self.inputs, inputs, "input")
        if len(I) != len(J):
            raise NotSquareError(
                f"a coupling numerator needs as many outputs as inputs, got {len(I)} and {len(J)}"
            )
        if not I:
            return self.delta
        key = (tuple(sorted(I)), tuple(sorted(J)))
        if key not in self._cache:
            self._cache[key] = self._compute(list(key[0]), list(key[1]))
        sign = _perm_sign(I) * _perm_sign(J)
        return self._cache[key] if sign > 0 else -self._cache[key]

    def _rosenbrock_det(self, I: list[int], J: list[int], s: complex) -> complex:
        n = self._A.shape[0]
        top = np.hstack([s * np.eye(n) - self._A, -self._B[:, J]])
        bot = np.hstack([self._C[I, :], self._D[np.ix_(I, J)]])
        return complex(np.linalg.det(np.vstack([top, bot])))

    def _zeros(self, I: list[int], J: list[int], tol: float) -> tuple[int, np.ndarray]:
        """AB08ND's normal rank and finite invariant zeros at rank tolerance ``tol``."""
        n, k = self._A.shape[0], len(I)
        out = ab08nd(n, k, k, self._A, self._B[:, J], self._C[I, :],
                     self._D[np.ix_(I, J)], tol=tol)
        nu, rank, Af, Bf = out[0], out[1], out[8], out[9]
        z = (scipy.linalg.eigvals(Af[:nu, :nu], Bf[:nu, :nu]).astype(complex)
             if nu else np.zeros(0, complex))
        return int(rank), z

    def _radius(self, z: np.ndarray) -> float:
        return 1.0 + 2.0 * max([abs(x) for x in z] + [float(np.max(np.abs(
            np.linalg.eigvals(self._A))))])

    @staticmethod
    def _invisible(z: np.ndarray, radius: float) -> bool:
        """The factor ``prod(1 - s/z)`` is 1 to :data:`CHECK_TOL` for ``|s| <= radius``."""
        s = radius * np.exp(2j * np.pi * np.arange(16) / 16)
        return bool(np.all(np.abs(z) > radius) and np.max(np.abs(
            np.prod(1.0 - s[:, None] / z[None, :], axis=1) - 1.0)) <= CHECK_TOL)

    def _gain(self, I: list[int], J: list[int], z: np.ndarray) -> complex | None:
        """The numerator's leading constant: ``det R(s) / prod(s - z)`` on a circle.

        The circle has twice the radius of the largest pole and zero, so that every
        root is inside it.  None when the ratio is not one real constant (to
        :data:`CHECK_TOL`), i.e. when ``z`` does not account for the determinant.
        """
        pts = self._radius(z) * np.exp(1j * np.array([0.37, 0.91, 1.33, 2.07, 2.71]))
        g = np.array([self._rosenbrock_det(I, J, s) / np.prod(s - z) for s in pts])
        gm = g.mean()
        if not np.isfinite(gm):
            return None
        if np.max(np.abs(g - gm)) > CHECK_TOL * abs(gm) or abs(gm.imag) > CHECK_TOL * abs(gm):
            return None
        return gm

    def _compute(self, I: list[int], J: list[int]) -> Polynomial:
        """Invariant zeros (AB08ND) and the gain fitted to the Rosenbrock determinant.

        AB08ND decides the ranks of its staircase reduction at its default tolerance
        ``sqrt((n+p)(n+m)) eps``, which trusts the data to its last bits.  A
        realization that carries rounding (td04ad's minimal realization of a transfer
        matrix leaves entries of a few eps where the exact ones are zero) can then
        have an eps-sized pivot taken as nonzero: for the 2x2 plant of
        ``test_transfer_function_plant`` (infinite zeros of orders 1 and 3, no finite
        one) it stops at orders 1 and 2 and leaves the 1x1 pencil
        ``7.106 - s 1.443e-14``, a "finite" zero at 4.9e14.  Verifying that zero puts
        the determinant's circle at radius 1e15, where LU gives rounding only.
        So when the zeros at the default tolerance do not account for the
        determinant, the reduction is repeated at the coarser :data:`RANK_TOLS`, and
        a result is taken only when its zeros are the default's smallest ones, the
        candidates it moved to infinity lie outside its circle with ``prod(1 - s/z)``
        equal to 1 there to :data:`CHECK_TOL` (so that the determinant could not tell
        them from infinite ones: they are at most mis-ranked infinite zeros), and the
        determinant check passes unchanged on its own, smaller circle.
        """
        n, k = self._A.shape[0], len(I)
        Dij = self._D[np.ix_(I, J)]
        if n == 0:
            return Polynomial(float(np.linalg.det(Dij)))
        rank, z0 = self._zeros(I, J, 0.0)
        if rank < k:
            return Polynomial(0.0)
        z, gm = z0, self._gain(I, J, z0)
        by_size = z0[np.argsort(np.abs(z0), kind="stable")]
        for tol in RANK_TOLS if gm is None else ():
            rank, z = self._zeros(I, J, tol)
            if rank < k or z.size >= z0.size:
                continue
            kept, _ = match_roots(z, by_size[:z.size], ROOT_TOL)
            if len(kept) != z.size or not self._invisible(by_size[z.size:], self._radius(z)):
                continue
            if (gm := self._gain(I, J, z)) is not None:
                break
        if gm is None:
            raise CouplingError(
                f"coupling numerator of outputs {[self.outputs[i] for i in I]} and inputs "
                f"{[self.inputs[j] for j in J]}: the invariant zeros do not account for the "
                "Rosenbrock determinant (numerically ill-conditioned system)"
            )
        z = np.where(np.abs(z.imag) <= 1e-12 * np.maximum(1.0, np.abs(z)), z.real, z)
        return Polynomial(float(gm.real), z.astype(complex))

    def full(self) -> Polynomial:
        """The full-order numerator ``N^{y_1..y_n}_{u_1..u_n} = Delta det P`` (square plants)."""
        self._require_square()
        return self.numerator(self.outputs, self.inputs)

    def element(self, output: str, input: str) -> Rational:
        """``P_ij = N^{y_i}_{u_j} / Delta`` (not reduced)."""
        return Rational(self.numerator([output], [input]), self.delta)

    def det_P(self) -> Rational:
        """``det P(s) = N^{y}_{u} / Delta``, common factors cancelled."""
        return Rational(self.full(), self.delta).reduced()

    def output_numerator(self, outputs: Sequence[str], inputs: Sequence[str]) -> Rational:
        """Hess's output-form numerator ``N_E^{y_I}_{u_J} = N^{y_I}_{u_J} / N^{y}_{u}``."""
        return Rational(self.numerator(outputs, inputs), self.full()).reduced()

    def _require_square(self) -> None:
        if len(self.inputs) != len(self.outputs):
            raise NotSquareError(
                f"the plant has {len(self.outputs)} outputs and {len(self.inputs)} inputs; "
                "select a square subset (outputs=/inputs=) or apply a pseudo-control matrix"
            )

    def all_numerators(self) -> list[tuple[list[str], list[str], Polynomial]]:
        """Every coupling numerator of every order (subsets in the plant's signal order)."""
        n = min(len(self.outputs), len(self.inputs))
        out = []
        for k in range(1, n + 1):
            for I in itertools.combinations(self.outputs, k):
                for J in itertools.combinations(self.inputs, k):
                    out.append((list(I), list(J), self.numerator(I, J)))
        return out

    def check(self, points: Sequence[complex] | None = None) -> float:
        """Largest relative difference between the output form and the state-space form.

        At each point ``s`` the output form is evaluated from its definition
        (:func:`output_coupling_numerator_at`) and compared with
        ``N^{y_I}_{u_J}(s) / N^{y}_{u}(s)`` for every subset pair.

        Parameters
        ----------
        points : sequence of complex, optional
            Where to compare (default: six points off the real axis at the
            plant's frequency scale).

        Returns
        -------
        float
            ``max |N_E - N/N_full| / max(|N_E|, |N/N_full|)``.
        """
        self._require_square()
        if points is None:
            scale = 1.0 + float(np.max(np.abs(np.linalg.eigvals(self._A)))) if self._A.size else 1
            points = scale * np.exp(1j * np.array([0.3, 0.8, 1.2, 1.7, 2.2, 2.9])) * 0.7
        full = self.full()
        worst = 0.0
        for s in points:
            E = np.linalg.inv(transfer_matrix_at(self.sys, s))
            for I, J, N in self.all_numerators():
                a = _output_numerator(E, _index(self.outputs, I, "output"),
                                      _index(self.inputs, J, "input"))
                b = N(s) / full(s)
                worst = max(worst, abs(a - b) / max(abs(a), abs(b), 1e-300))
        return worst


def _output_numerator(E: np.ndarray, I: list[int], J: list[int]) -> complex:
    M = np.array(E, dtype=complex)
    for i, j in zip(I, J, strict=True):
        M[:, i] = 0.0
        M[j, i] = 1.0
    return complex(np.linalg.det(M))


def output_coupling_numerator_at(
    sys: Any, outputs: Sequence[str], inputs: Sequence[str], s: complex
) -> complex:
    """Hess's output-form coupling numerator at one point, from its definition.

    ``E(s) = P(s)^-1`` with the column of each ``y_{i_k}`` replaced by the unit
    column of ``u_{j_k}`` (``E y = u``: columns of E belong to outputs, rows to inputs).

    Parameters
    ----------
    sys : control.StateSpace, control.TransferFunction or Plant
        A square plant.
    outputs, inputs : sequence of str
        Paired, equally many.
    s : complex
        Evaluation point (not a transmission zero or pole).

    Returns
    -------
    complex
    """
    g = as_statespace(sys)
    cn = CouplingNumerators(g)
    cn._require_square()
    I, J = _index(cn.outputs, outputs, "output"), _index(cn.inputs, inputs, "input")
    if len(I) != len(J):
        raise NotSquareError(f"got {len(I)} outputs and {len(J)} inputs")
    return _output_numerator(np.linalg.inv(transfer_matrix_at(g, s)), I, J)


def coupling_numerator(sys: Any, outputs: Sequence[str], inputs: Sequence[str]) -> Polynomial:
    """State-space coupling numerator ``det [[sI - A, -B_J], [C_I, D_IJ]]`` (see module doc).

    Parameters
    ----------
    sys : control.StateSpace, control.TransferFunction or Plant
    outputs, inputs : sequence of str
        Paired in order.

    Returns
    -------
    Polynomial
    """
    return CouplingNumerators(sys).numerator(outputs, inputs)


def transmission_zeros(sys: Any) -> np.ndarray:
    """Transmission (invariant) zeros by slycot AB08ND (the routine of :func:`control.zeros`).

    For a square plant of full normal rank these are the roots of the full coupling
    numerator, which the Rosenbrock determinant has confirmed (and which are
    :func:`control.zeros` itself wherever AB08ND's default rank decisions hold; see
    ``CouplingNumerators._compute``); otherwise, or when that numerator is refused as
    ill-conditioned, :func:`control.zeros`.

    Parameters
    ----------
    sys : control.StateSpace, control.TransferFunction or Plant

    Returns
    -------
    numpy.ndarray
        Complex zeros, largest magnitude first.
    """
    g = as_statespace(sys)
    if g.ninputs == g.noutputs and g.nstates > 0:
        try:
            full = CouplingNumerators(g).full()
        except CouplingError:
            full = None
        if full is not None and full.gain != 0.0:
            return sorted_roots(full.roots)
    return sorted_roots(np.asarray(ct.zeros(g), dtype=complex))


# --------------------------------------------------------------------------- effective plants


def effective_plant(
    sys: Any | CouplingNumerators,
    output: str,
    input: str,
    held: Sequence[tuple[str, str]] | None = None,
) -> Rational:
    """Effective plant ``y/u`` with the pairs in ``held`` tightly closed, the rest open.

    ``y/u |_H = N^{y y_H}_{u u_H} / N^{y_H}_{u_H}`` (McRuer's rule with ``|G| -> oo``).

    Parameters
    ----------
    sys : plant or CouplingNumerators
    output, input : str
        The pair whose effective plant is wanted.
    held : sequence of (output, input), optional
        Pairs held tightly; default: on a square plant, every other output held by
        the other inputs, which gives ``det P / C_ij``.

    Returns
    -------
    Rational
        Common factors cancelled.
    """
    cn = sys if isinstance(sys, CouplingNumerators) else CouplingNumerators(sys)
    if held is None:
        cn._require_square()
        held = list(zip([y for y in cn.outputs if y != output],
                        [u for u in cn.inputs if u != input], strict=True))
    hy = [h[0] for h in held]
    hu = [h[1] for h in held]
    if output in hy or input in hu:
        raise CouplingError(f"the pair ({output}, {input}) overlaps the held pairs {list(held)}")
    num = cn.numerator([output, *hy], [input, *hu])
    den = cn.numerator(hy, hu)
    if den.gain == 0.0:
        raise SingularPlantError(
            f"N^{{{' '.join(hy)}}}_{{{' '.join(hu)}}} is identically zero: "
            "those loops cannot be held"
        )
    return Rational(num, den).reduced()


# --------------------------------------------------------------------------- sub-plants


def select(sys: Any, outputs: Sequence[str] | None = None,
           inputs: Sequence[str] | None = None) -> ct.StateSpace:
    """The subsystem from the named inputs to the named outputs (names kept)."""
    g = as_statespace(sys)
    o = list(g.output_labels) if outputs is None else list(outputs)
    i = list(g.input_labels) if inputs is None else list(inputs)
    I, J = _index(list(g.output_labels), o, "output"), _index(list(g.input_labels), i, "input")
    return ct.ss(g.A, np.asarray(g.B)[:, J], np.asarray(g.C)[I, :],
                 np.asarray(g.D)[np.ix_(I, J)], states=list(g.state_labels), inputs=i, outputs=o)
