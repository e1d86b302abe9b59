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

Crossover-limit rule used by the pairing analysis
-------------------------------------------------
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
import scipy.linalg
from flightsim.autopilots.plots import magnitude_matrix_png, step_response_matrix_png
from slycot import ab08nd

from .. import validation as V

#: Relative tolerance for taking two roots as one common factor, and for the
#: sign of a real part (a root with ``|Re r| <= ROOT_TOL max(1, |r|)`` is on the axis).
ROOT_TOL = 1e-6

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

#: Default practical crossover limit in rad/s (see the module docstring).
OMEGA_MAX = 50.0

#: Crossover bounds per RHP zero / pole (see the module docstring).
RHP_ZERO_FACTOR = 0.5
RHP_POLE_FACTOR = 2.0


class CouplingError(ValueError):
    """Invalid input to a coupling-numerator or pairing computation."""


class SignalNameError(CouplingError):
    """A signal name that the system does not have."""


class NotSquareError(CouplingError):
    """An analysis that needs as many outputs as inputs got a non-square selection."""


class SingularPlantError(CouplingError):
    """``det P(s)`` is identically zero, so ``P^-1`` and the effective plants do not exist."""


class PseudoControlError(CouplingError):
    """A pseudo-control matrix K that is malformed or does not fit the plant."""


# --------------------------------------------------------------------------- polynomials


def _trim(c: np.ndarray, scale: float) -> np.ndarray:
    c = np.atleast_1d(np.asarray(c, dtype=float))
    k = 0
    while k < len(c) - 1 and abs(c[k]) <= 1e-12 * scale:
        k += 1
    return c[k:]


@dataclass(frozen=True, eq=False)
class Polynomial:
    """A real polynomial in s kept as ``gain * prod(s - r)``.

    Products join root lists (no rounding); sums go through coefficients.

    Attributes
    ----------
    gain : float
        Leading coefficient (0 for the zero polynomial).
    roots : numpy.ndarray
        Complex roots (empty for a constant).
    """

    gain: float
    roots: np.ndarray = field(default_factory=lambda: np.zeros(0, complex))

    @classmethod
    def from_coeffs(cls, coeffs: Sequence[float] | np.ndarray) -> Polynomial:
        """Build from descending coefficients (leading round-off zeros dropped)."""
        c = np.atleast_1d(np.asarray(coeffs, dtype=float))
        if c.size == 0:
            return cls(0.0)
        c = _trim(c, float(np.max(np.abs(c))) if np.any(c) else 1.0)
        if c[0] == 0.0:
            return cls(0.0)
        return cls(float(c[0]), np.roots(c).astype(complex))

    @property
    def coeffs(self) -> np.ndarray:
        """Descending coefficients."""
        if self.gain == 0.0:
            return np.zeros(1)
        return np.real(self.gain * np.poly(self.roots)) if self.roots.size else np.array(
            [self.gain]
        )

    @property
    def degree(self) -> int:
        """Degree (-1 for the zero polynomial)."""
        return -1 if self.gain == 0.0 else int(self.roots.size)

    def __call__(self, s: complex | np.ndarray) -> complex | np.ndarray:
        s = np.asarray(s, dtype=complex)
        out = np.full(s.shape, self.gain, dtype=complex)
        for r in self.roots:
            out = out * (s - r)
        return out if out.ndim else complex(out)

    def __mul__(self, other: Polynomial | float) -> Polynomial:
        if not isinstance(other, Polynomial):
            other = Polynomial(float(other))
        if self.gain == 0.0 or other.gain == 0.0:
            return Polynomial(0.0)
        return Polynomial(self.gain * other.gain, np.concatenate([self.roots, other.roots]))

    __rmul__ = __mul__

    def __neg__(self) -> Polynomial:
        return Polynomial(-self.gain, self.roots)

    def __add__(self, other: Polynomial) -> Polynomial:
        a, b = self.coeffs, other.coeffs
        n = max(a.size, b.size)
        c = np.pad(a, (n - a.size, 0)) + np.pad(b, (n - b.size, 0))
        scale = max(float(np.max(np.abs(a))), float(np.max(np.abs(b))), 1e-300)
        c = _trim(c, scale)
        return Polynomial(0.0) if c[0] == 0.0 else Polynomial.from_coeffs(c)

    def __sub__(self, other: Polynomial) -> Polynomial:
        return self + (-other)

    def to_dict(self) -> dict:
        """Plain data: descending ``coeffs``, ``zeros`` as [re, im], ``gain``."""
        return {"coeffs": self.coeffs.tolist(), "zeros": _roots_list(self.roots),
                "gain": self.gain}


def _roots_list(r: np.ndarray) -> list[list[float]]:
    return [[float(z.real), float(z.imag)] for z in _sorted_roots(r)]


def _sorted_roots(r: np.ndarray) -> np.ndarray:
    r = np.asarray(r, dtype=complex)
    return r[np.lexsort((r.imag, -np.abs(r)))] if r.size else r


def _common(a: np.ndarray, b: np.ndarray, tol: float) -> tuple[list[int], list[int]]:
    used: set[int] = set()
    ia, ib = [], []
    for i, z in enumerate(a):
        best, dist = -1, math.inf
        for j, p in enumerate(b):
            d = abs(z - p)
            if j not in used and d < dist:
                best, dist = j, d
        if best >= 0 and dist <= tol * max(1.0, abs(b[best])):
            used.add(best)
            ia.append(i)
            ib.append(best)
    return ia, ib


@dataclass(frozen=True, eq=False)
class Rational:
    """A SISO rational function ``num(s) / den(s)``.

    Attributes
    ----------
    num, den : Polynomial
        Numerator and denominator.
    """

    num: Polynomial
    den: Polynomial

    def reduced(self, tol: float = ROOT_TOL) -> Rational:
        """Cancel common roots (within ``tol`` relative): round-off cancellation only."""
        ia, ib = _common(self.num.roots, self.den.roots, tol)
        keep_n = np.delete(self.num.roots, ia)
        keep_d = np.delete(self.den.roots, ib)
        return Rational(Polynomial(self.num.gain, keep_n), Polynomial(self.den.gain, keep_d))

    @property
    def zeros(self) -> np.ndarray:
        """Roots of the numerator."""
        return self.num.roots

    @property
    def poles(self) -> np.ndarray:
        """Roots of the denominator."""
        return self.den.roots

    @property
    def gain(self) -> float:
        """Ratio of leading coefficients (the zpk gain)."""
        return self.num.gain / self.den.gain

    def __call__(self, s: complex | np.ndarray) -> complex | np.ndarray:
        return self.num(s) / self.den(s)

    def tf(self, inputs: str | None = None, outputs: str | None = None) -> ct.TransferFunction:
        """As a python-control transfer function."""
        kw = {k: v for k, v in (("inputs", inputs), ("outputs", outputs)) if v is not None}
        return ct.tf(self.num.coeffs, self.den.coeffs, **kw)

    def shorthand(self) -> str:
        """Hess's notation: ``K (a)[zeta, w] / (b)`` with ``(a) = (s + a)``."""
        return f"{self.gain:.4g} {_factors(self.zeros)} / {_factors(self.poles) or '1'}".strip()

    def to_dict(self) -> dict:
        """Plain data: ``num``, ``den`` (descending), ``zeros``, ``poles`` ([re, im]), ``gain``."""
        return {"num": self.num.coeffs.tolist(), "den": self.den.coeffs.tolist(),
                "zeros": _roots_list(self.zeros), "poles": _roots_list(self.poles),
                "gain": self.gain}


def _factors(roots: np.ndarray) -> str:
    out = []
    for r in _sorted_roots(roots):
        if abs(r.imag) <= ROOT_TOL * max(1.0, abs(r)):
            out.append(f"({-r.real:.4g})" if abs(r) > 1e-12 else "(0)")
        elif r.imag > 0:
            w = abs(r)
            out.append(f"[{-r.real / w:.3g}, {w:.4g}]")
    return "".join(out)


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
            kept, _ = _common(z, by_size[:z.size], ROOT_TOL)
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
            return _sorted_roots(full.roots)
    return _sorted_roots(np.asarray(ct.zeros(g), dtype=complex))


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


def _label(output: str, input: str, held: Sequence[tuple[str, str]]) -> str:
    tail = ", ".join(f"{y}->{u}" for y, u in held)
    return f"{output}/{input}" + (f" | {tail}" if tail else "")


# --------------------------------------------------------------------------- pseudo-controls


@dataclass
class PseudoControl:
    """A static control distribution ``u = K v`` (Hess's K, ``P_E = P K``).

    Attributes
    ----------
    K : numpy.ndarray
        Effectors x pseudo-controls.
    names : list of str
        Pseudo-control names (the columns of K).
    """

    K: np.ndarray
    names: list[str]

    def __post_init__(self) -> None:
        self.K = np.atleast_2d(np.asarray(self.K, dtype=float))
        if self.K.ndim != 2 or not np.all(np.isfinite(self.K)):
            raise PseudoControlError(f"K must be a finite 2-D matrix, got {self.K!r}")
        if len(self.names) != self.K.shape[1] or len(set(self.names)) != len(self.names):
            raise PseudoControlError(
                f"K has {self.K.shape[1]} columns but {len(self.names)} distinct names were given"
            )

    def apply(self, sys: Any) -> ct.StateSpace:
        """``P_E = P K`` as a state space with the pseudo-controls as inputs."""
        g = as_statespace(sys)
        if self.K.shape[0] != g.ninputs:
            raise PseudoControlError(
                f"K has {self.K.shape[0]} rows, expected one per plant input ({g.ninputs}: "
                f"{list(g.input_labels)})"
            )
        return ct.ss(g.A, np.asarray(g.B) @ self.K, g.C, np.asarray(g.D) @ self.K,
                     states=list(g.state_labels), inputs=self.names,
                     outputs=list(g.output_labels))

    def to_dict(self) -> dict:
        """Plain data."""
        return {"K": self.K.tolist(), "names": list(self.names)}


def parse_pseudo_control(spec: str | Path | dict, n_effectors: int | None = None) -> PseudoControl:
    """Read a pseudo-control matrix.

    Parameters
    ----------
    spec : str, Path or dict
        A TOML/JSON file holding ``K`` (rows) and optional ``names``, either at the
        top level or in a ``[pseudo_control]`` table (so a plant file that carries
        its K can be given); or an inline matrix, rows separated by ``;`` and
        entries by ``,`` or spaces (``"0,0.6; 0,1; 1,0; 0,0.6; 0.6,0"``); or the
        parsed table itself.
    n_effectors : int, optional
        Expected number of rows.

    Returns
    -------
    PseudoControl
        Pseudo-controls named ``v1..vm`` unless the file names them.
    """
    if isinstance(spec, dict):
        data, where = spec, "<dict>"
    elif Path(spec).suffix.lower() in (".toml", ".json") or Path(spec).is_file():
        p = Path(spec)
        if not p.is_file():
            raise PseudoControlError(f"{p}: no such pseudo-control file")
        is_json = p.suffix.lower() == ".json"
        text = V.read_text(p, PseudoControlError, "JSON" if is_json else "TOML")
        data = (V.parse_json if is_json else V.parse_toml)(text, str(p), PseudoControlError)
        if not isinstance(data, dict):
            raise PseudoControlError(f"{p}: expected a table/object at the top level")
        where = str(p)
    else:
        try:
            rows = [[float(x) for x in r.replace(",", " ").split()]
                    for r in str(spec).split(";") if r.strip()]
        except ValueError:
            raise PseudoControlError(
                f"pseudo-control '{spec}' is neither a file nor a matrix like '0,0.6; 0,1'"
            ) from None
        data, where = {"K": rows}, "inline matrix"
    if "K" not in data and isinstance(data.get("pseudo_control"), dict):
        data = data["pseudo_control"]
    if "K" not in data:
        raise PseudoControlError(f"{where}: no key 'K' (nor a [pseudo_control] table with one)")
    K = V.number_array(data["K"], where, "K", PseudoControlError, 2)
    if K.ndim != 2 or K.size == 0:
        raise PseudoControlError(f"{where}: 'K' must be a non-empty matrix, got shape {K.shape}")
    if n_effectors is not None and K.shape[0] != n_effectors:
        raise PseudoControlError(
            f"{where}: K has {K.shape[0]} rows, expected {n_effectors} (one per effector)")
    names = data.get("names") or [f"v{k + 1}" for k in range(K.shape[1])]
    if not isinstance(names, list) or not all(isinstance(x, str) for x in names):
        raise PseudoControlError(f"{where}: 'names' must be a list of strings")
    return PseudoControl(K, list(names))


def select(sys: Any, outputs: Sequence[str] | None = None,
           inputs: Sequence[str] | None = None) -> ct.StateSpace:
    """The subsystem from the named inputs to the named outputs (names kept)."""
    g = as_statespace(sys)
    o = list(g.output_labels) if outputs is None else list(outputs)
    i = list(g.input_labels) if inputs is None else list(inputs)
    I, J = _index(list(g.output_labels), o, "output"), _index(list(g.input_labels), i, "input")
    return ct.ss(g.A, np.asarray(g.B)[:, J], np.asarray(g.C)[I, :],
                 np.asarray(g.D)[np.ix_(I, J)], states=list(g.state_labels), inputs=i, outputs=o)


# --------------------------------------------------------------------------- pairing analysis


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
        for z in _sorted_roots(self.rhp_zeros):
            parts.append(f"RHP zero {z.real:.4g}{'' if z.imag == 0 else f'{z.imag:+.4g}j'}")
        for p in _sorted_roots(self.rhp_poles):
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
                "rhp_zeros": _roots_list(self.rhp_zeros), "rhp_poles": _roots_list(self.rhp_poles),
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
            "transmission_zeros": _roots_list(self.transmission_zeros),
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
        L += [f"Delta(s) = {_factors(self.delta.roots)}",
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


# --------------------------------------------------------------------------- plots and CLI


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
