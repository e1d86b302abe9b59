"""Real polynomials in root form, and the root matching that cancels common factors: the one
polynomial algebra of the design library.

A polynomial is kept as ``gain * prod(s - r)``: products join root lists (no rounding, so a
repeated root stays exact), sums go through coefficients. Two roots are one factor when
``|a - b| <= tol * max(1, |b|)`` (:func:`match_roots`). :class:`~flightsim.autopilots.zpk.Zpk`
(cancelled rational functions) and the coupling numerators of :mod:`flightsim.autopilots.coupling`
(:class:`Rational`, a numerator and denominator kept with their own gains) are built on it.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import control as ct
import numpy as np

#: Relative tolerance for taking two roots as one common factor, and for the
#: sign of a real part (a root with ``|Re r| <= ROOT_TOL max(1, |r|)`` is on the axis).
ROOT_TOL = 1e-6


def as_roots(values: Iterable[complex] | np.ndarray) -> np.ndarray:
    r = np.asarray(list(values) if not isinstance(values, np.ndarray) else values, dtype=complex)
    return r.reshape(-1)


def clean_roots(r: np.ndarray) -> np.ndarray:
    """Make near-real roots real and sort, so that printing and matching are stable."""
    r = np.array(r, dtype=complex)
    small = np.abs(r.imag) <= 1e-9 * np.maximum(1.0, np.abs(r))
    r[small] = r[small].real
    order = np.lexsort((r.imag, r.real))
    return r[order]


def monic(roots: np.ndarray) -> np.ndarray:
    """Monic polynomial with the given roots, real coefficients, descending powers."""
    if roots.size == 0:
        return np.array([1.0])
    return np.real(np.poly(roots))


def match_roots(a: np.ndarray, b: np.ndarray, tol: float) -> tuple[list[int], list[int]]:
    """Greedy pairing of entries of ``a`` and ``b`` closer than tol*max(1,|b|); index lists."""
    used_b: set[int] = set()
    ia, ib = [], []
    if a.size == 0 or b.size == 0:
        return ia, ib
    for i, x in enumerate(a):
        dist = np.abs(b - x)
        for j in np.argsort(dist, kind="stable"):  # the nearest; the first of equals
            if j in used_b:
                continue
            if dist[j] <= tol * max(1.0, abs(b[j])):
                used_b.add(int(j))
                ia.append(i)
                ib.append(int(j))
            break
    return ia, ib


def remove_roots(r: np.ndarray, idx: Sequence[int]) -> np.ndarray:
    keep = np.ones(r.size, dtype=bool)
    keep[list(idx)] = False
    return r[keep]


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
        return self.gain * monic(self.roots)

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
        return {"coeffs": self.coeffs.tolist(), "zeros": roots_list(self.roots),
                "gain": self.gain}


def roots_list(r: np.ndarray) -> list[list[float]]:
    return [[float(z.real), float(z.imag)] for z in sorted_roots(r)]


def sorted_roots(r: np.ndarray) -> np.ndarray:
    r = np.asarray(r, dtype=complex)
    return r[np.lexsort((r.imag, -np.abs(r)))] if r.size else r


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
        ia, ib = match_roots(self.num.roots, self.den.roots, tol)
        keep_n = remove_roots(self.num.roots, ia)
        keep_d = remove_roots(self.den.roots, ib)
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
        return f"{self.gain:.4g} {factors_text(self.zeros)} / {factors_text(self.poles) or '1'}".strip()

    def to_dict(self) -> dict:
        """Plain data: ``num``, ``den`` (descending), ``zeros``, ``poles`` ([re, im]), ``gain``."""
        return {"num": self.num.coeffs.tolist(), "den": self.den.coeffs.tolist(),
                "zeros": roots_list(self.zeros), "poles": roots_list(self.poles),
                "gain": self.gain}


def factors_text(roots: np.ndarray) -> str:
    out = []
    for r in sorted_roots(roots):
        if abs(r.imag) <= ROOT_TOL * max(1.0, abs(r)):
            out.append(f"({-r.real:.4g})" if abs(r) > 1e-12 else "(0)")
        elif r.imag > 0:
            w = abs(r)
            out.append(f"[{-r.real / w:.3g}, {w:.4g}]")
    return "".join(out)
