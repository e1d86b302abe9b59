"""Exact rational transfer functions in factored form: gain, zeros and poles.

The transfer-matrix decoupling method (Boksenbom-Hood, Darcy & Forbes 1958) is
algebra on rational functions of the operator p: determinants, cofactors,
inverses and products of plant and controller matrices, with common factors
cancelled.  python-control's :class:`~control.TransferFunction` multiplies
denominators without cancelling them and has no determinant or inverse of a
transfer *matrix*; expanding products of polynomials and then looking for
their roots loses the accuracy of repeated roots (a four-fold root is found to
about eps**(1/4)).  So this module keeps every function as gain, zeros and
poles, multiplies by joining root lists (no rounding at all), and adds over the
least common denominator, so that a polynomial is only ever solved once, for
the numerator of a sum. :mod:`~flightsim.autopilots.transfer_matrix` builds matrices of them.

Cancellation tolerance
----------------------
A zero ``z`` and a pole ``r`` are taken as one common factor when
``|z - r| <= tol * max(1, |r|)``, with ``tol = CANCEL_TOL = 1e-6`` unless the
caller gives another.  This is the *exact* cancellation, meant for round-off.
The engineer's cancellation of "essentially equal" factors that the document
applies before compensating (e.g. eqs 5-8, 5-9) is a separate, explicit step,
:meth:`Zpk.approx_cancel`, which only cancels left-half-plane pairs.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import control as ct
import numpy as np
from flightsim.autopilots.polynomial import as_roots, clean_roots, match_roots, monic, remove_roots

#: Relative tolerance of exact pole-zero cancellation (see module docstring).
CANCEL_TOL = 1e-6

#: A coefficient of a sum is taken as exactly zero when it is below this
#: fraction of the magnitude of the terms that were added to form it.
SUM_CANCEL_TOL = 1e-10


class TransferMatrixError(ValueError):
    """A rational function or transfer matrix operation got invalid input."""


@dataclass(frozen=True)
class Zpk:
    """A real rational function ``gain * prod(p - zeros) / prod(p - poles)``.

    Build one with :meth:`from_coeffs`, :meth:`from_tf`, :meth:`const` or
    :meth:`from_roots`; combine with ``+ - * /`` (also with numbers).  Every
    result is returned with exact common factors cancelled (tolerance
    :data:`CANCEL_TOL`).  The zero function has ``gain == 0`` and no roots.

    Attributes
    ----------
    zeros : numpy.ndarray
        Complex zeros (complex ones in conjugate pairs).
    poles : numpy.ndarray
        Complex poles.
    gain : float
        The root-form (high-frequency) gain ``k``.
    """

    zeros: np.ndarray
    poles: np.ndarray
    gain: float

    # ----------------------------------------------------------------- builders
    @classmethod
    def from_roots(
        cls, zeros: Iterable[complex], poles: Iterable[complex], gain: float,
        tol: float = CANCEL_TOL,
    ) -> Zpk:
        """From zeros, poles and the root-form gain; common factors are cancelled.

        Parameters
        ----------
        zeros, poles : iterable of complex
            Roots of numerator and denominator (complex ones in conjugate pairs).
        gain : float
            Root-form gain (ratio of leading coefficients).
        tol : float
            Exact-cancellation tolerance.

        Returns
        -------
        Zpk
        """
        g = float(np.real(gain))
        if not math.isfinite(g):
            raise TransferMatrixError(f"gain must be finite, got {gain!r}")
        z, p = as_roots(zeros), as_roots(poles)
        if not (np.all(np.isfinite(z)) and np.all(np.isfinite(p))):
            raise TransferMatrixError("zeros and poles must be finite numbers")
        for name, r in (("zeros", z), ("poles", p)):
            if abs(np.sum(r.imag)) > 1e-6 * max(1.0, float(np.sum(np.abs(r)))):
                raise TransferMatrixError(f"{name} must come in conjugate pairs, got {r}")
        if g == 0.0:
            return cls(np.zeros(0, complex), np.zeros(0, complex), 0.0)
        iz, ip = match_roots(z, p, tol)
        return cls(clean_roots(remove_roots(z, iz)), clean_roots(remove_roots(p, ip)), g)

    @classmethod
    def const(cls, k: float) -> Zpk:
        """The constant function ``k``."""
        return cls.from_roots((), (), k)

    @classmethod
    def from_coeffs(
        cls, num: Sequence[float], den: Sequence[float], tol: float = CANCEL_TOL
    ) -> Zpk:
        """From numerator and denominator coefficients in descending powers of p.

        Parameters
        ----------
        num, den : sequence of float
            Polynomial coefficients, highest power first.
        tol : float
            Exact-cancellation tolerance.

        Returns
        -------
        Zpk

        Raises
        ------
        TransferMatrixError
            If a coefficient is not finite or the denominator is zero.
        """
        n = np.trim_zeros(np.atleast_1d(np.asarray(num, dtype=float)), "f")
        d = np.trim_zeros(np.atleast_1d(np.asarray(den, dtype=float)), "f")
        if not (np.all(np.isfinite(n)) and np.all(np.isfinite(d))):
            raise TransferMatrixError(f"coefficients must be finite, got num={num}, den={den}")
        if d.size == 0:
            raise TransferMatrixError(f"denominator must be a non-zero polynomial, got {den}")
        if n.size == 0:
            return cls.const(0.0)
        return cls.from_roots(np.roots(n), np.roots(d), n[0] / d[0], tol)

    @classmethod
    def from_tf(cls, g: ct.TransferFunction, tol: float = CANCEL_TOL) -> Zpk:
        """From a SISO python-control transfer function (continuous time)."""
        if not isinstance(g, ct.TransferFunction) or g.ninputs != 1 or g.noutputs != 1:
            raise TransferMatrixError(f"expected a SISO control.TransferFunction, got {g!r}")
        if not g.isctime():
            raise TransferMatrixError("expected a continuous-time transfer function")
        return cls.from_coeffs(g.num[0][0], g.den[0][0], tol)

    @classmethod
    def coerce(cls, x: Zpk | ct.TransferFunction | float | int, what: str = "value") -> Zpk:
        """Turn a number, a SISO TransferFunction or a Zpk into a Zpk."""
        if isinstance(x, Zpk):
            return x
        if isinstance(x, ct.TransferFunction):
            return cls.from_tf(x)
        if isinstance(x, (int, float, np.floating, np.integer)) and not isinstance(x, bool):
            return cls.const(float(x))
        raise TransferMatrixError(
            f"{what}: expected a number, a SISO control.TransferFunction or a Zpk, got {x!r}"
        )

    # --------------------------------------------------------------- properties
    @property
    def is_zero(self) -> bool:
        """True for the zero function."""
        return self.gain == 0.0

    @property
    def num(self) -> np.ndarray:
        """Numerator coefficients, descending powers (leading coefficient = gain)."""
        return self.gain * monic(self.zeros)

    @property
    def den(self) -> np.ndarray:
        """Monic denominator coefficients, descending powers."""
        return monic(self.poles)

    @property
    def relative_degree(self) -> int:
        """Number of poles minus number of zeros (0 for the zero function)."""
        return 0 if self.is_zero else int(self.poles.size - self.zeros.size)

    @property
    def is_proper(self) -> bool:
        """True when the function is finite at infinite frequency."""
        return self.relative_degree >= 0

    def dc_gain(self) -> float:
        """Value at p = 0 (``inf`` with the sign of the limit direction for a pole at 0)."""
        if self.is_zero:
            return 0.0
        return float(np.real(self(0.0))) if not np.any(self.poles == 0) else math.inf

    def rhp_poles(self, tol: float = 1e-9) -> np.ndarray:
        """Poles in the open right half plane (real part above ``tol*max(1,|pole|)``)."""
        return self.poles[self.poles.real > tol * np.maximum(1.0, np.abs(self.poles))]

    def rhp_zeros(self, tol: float = 1e-9) -> np.ndarray:
        """Zeros in the open right half plane (real part above ``tol*max(1,|zero|)``)."""
        return self.zeros[self.zeros.real > tol * np.maximum(1.0, np.abs(self.zeros))]

    def __call__(self, s: complex | np.ndarray) -> complex | np.ndarray:
        """Evaluate at complex frequency ``s`` (scalar or array)."""
        s = np.asarray(s, dtype=complex)
        out = np.full(s.shape, self.gain, dtype=complex)
        for z in self.zeros:
            out = out * (s - z)
        for r in self.poles:
            out = out / (s - r)
        return out if out.ndim else complex(out)

    # --------------------------------------------------------------- arithmetic
    def _k(self, other: Zpk | float | int) -> Zpk:
        return other if isinstance(other, Zpk) else Zpk.coerce(other)

    def __mul__(self, other: Zpk | float | int) -> Zpk:
        o = self._k(other)
        return Zpk.from_roots(
            np.concatenate([self.zeros, o.zeros]), np.concatenate([self.poles, o.poles]),
            self.gain * o.gain,
        )

    __rmul__ = __mul__

    def __truediv__(self, other: Zpk | float | int) -> Zpk:
        o = self._k(other)
        if o.is_zero:
            raise TransferMatrixError("division by the zero function")
        return self * o.inverse()

    def __rtruediv__(self, other: Zpk | float | int) -> Zpk:
        return self._k(other) / self

    def inverse(self) -> Zpk:
        """``1 / self``."""
        if self.is_zero:
            raise TransferMatrixError("the zero function has no inverse")
        return Zpk.from_roots(self.poles, self.zeros, 1.0 / self.gain)

    def __neg__(self) -> Zpk:
        return Zpk(self.zeros, self.poles, -self.gain)

    def __add__(self, other: Zpk | float | int) -> Zpk:
        o = self._k(other)
        if o.is_zero:
            return self
        if self.is_zero:
            return o
        # least common denominator: poles of self, plus those of o not matched in self
        ia, ib = match_roots(self.poles, o.poles, CANCEL_TOL)
        extra_for_self = remove_roots(o.poles, ib)   # factors self's numerator is multiplied by
        extra_for_o = remove_roots(self.poles, ia)
        lcd = np.concatenate([self.poles, extra_for_self])
        t1 = self.gain * monic(np.concatenate([self.zeros, extra_for_self]))
        t2 = o.gain * monic(np.concatenate([o.zeros, extra_for_o]))
        m = max(t1.size, t2.size)
        t1 = np.concatenate([np.zeros(m - t1.size), t1])
        t2 = np.concatenate([np.zeros(m - t2.size), t2])
        s = t1 + t2
        # a coefficient that is round-off of a cancellation is exactly zero
        s[np.abs(s) <= SUM_CANCEL_TOL * (np.abs(t1) + np.abs(t2))] = 0.0
        s = np.trim_zeros(s, "f")
        if s.size == 0:
            return Zpk.const(0.0)
        return Zpk.from_roots(np.roots(s), lcd, s[0])

    __radd__ = __add__

    def __sub__(self, other: Zpk | float | int) -> Zpk:
        return self + (-self._k(other))

    def __rsub__(self, other: Zpk | float | int) -> Zpk:
        return self._k(other) + (-self)

    def loop_roots(self) -> np.ndarray:
        """Zeros of ``1 + self`` with nothing cancelled: roots of ``den + num``.

        These are the closed-loop roots of a unity-feedback loop whose open loop is this
        function (realized with all its poles).  Unlike ``(1 + self).zeros`` no root is lost
        to the cancellation tolerance when it lies very close to an open-loop pole.
        """
        den = self.den
        num = self.num if not self.is_zero else np.zeros(1)
        m = max(den.size, num.size)
        c = np.concatenate([np.zeros(m - den.size), den]) + np.concatenate(
            [np.zeros(m - num.size), num])
        c = np.trim_zeros(c, "f")
        return clean_roots(np.roots(c)) if c.size > 1 else np.zeros(0, complex)

    # ----------------------------------------------------------- simplification
    def cancel(self, tol: float = CANCEL_TOL) -> Zpk:
        """Cancel common factors closer than ``tol`` (relative, see module docstring)."""
        return Zpk.from_roots(self.zeros, self.poles, self.gain, tol)

    def approx_cancel(self, rtol: float = 0.1) -> Zpk:
        """Cancel "essentially equal" left-half-plane zero/pole pairs, as an engineer would.

        A zero and a pole cancel when both have negative real part and
        ``|z - r| <= rtol * |r|``.  Right-half-plane and imaginary-axis factors are
        never cancelled (Darcy & Forbes, eqs 5-8, 5-9: "excepting terms in right
        half plane").  The root-form gain is kept, as the document does.

        Parameters
        ----------
        rtol : float
            Relative distance below which a pair is cancelled.

        Returns
        -------
        Zpk
        """
        if rtol < 0:
            raise TransferMatrixError(f"rtol must be >= 0, got {rtol}")
        z = self.zeros[self.zeros.real < 0]
        p = self.poles[self.poles.real < 0]
        used_p: set[int] = set()
        drop_z, drop_p = [], []
        for x in z:
            d = np.abs(p - x)
            for j in np.argsort(d):
                if j not in used_p and d[j] <= rtol * abs(p[j]):
                    used_p.add(int(j))
                    drop_z.append(x)
                    drop_p.append(p[j])
                break
        zz = list(self.zeros)
        pp = list(self.poles)
        for x in drop_z:
            zz.pop(int(np.argmin(np.abs(np.asarray(zz) - x))))
        for x in drop_p:
            pp.pop(int(np.argmin(np.abs(np.asarray(pp) - x))))
        return Zpk.from_roots(zz, pp, self.gain)

    def drop_roots(
        self, zeros: Iterable[complex] = (), poles: Iterable[complex] = (), rtol: float = 0.05
    ) -> Zpk:
        """Remove factors near the given roots, keeping the low-frequency (DC) behaviour.

        Each factor ``(p - r)`` removed is replaced by its value at p = 0, ``-r``, which
        is the document's way of neglecting a "high-frequency" term such as
        ``(.04p + 1)`` or ``(.1178p - 1)`` (eqs 5-12, 5-14).  A complex root also removes
        its conjugate.

        Parameters
        ----------
        zeros, poles : iterable of complex
            Approximate locations of the factors to remove.
        rtol : float
            A listed root picks the nearest actual root within ``rtol*max(1,|r|)``.

        Returns
        -------
        Zpk

        Raises
        ------
        TransferMatrixError
            If a listed root has no actual root near it, or is at the origin.
        """
        zz, pp, k = list(self.zeros), list(self.poles), self.gain
        for kind, want, have in (("zero", zeros, zz), ("pole", poles, pp)):
            for w in as_roots(want):
                targets = [w] if abs(w.imag) == 0 else [w, np.conj(w)]
                for t in targets:
                    if not have:
                        raise TransferMatrixError(f"no {kind} near {t} to drop (none left)")
                    arr = np.asarray(have)
                    j = int(np.argmin(np.abs(arr - t)))
                    if abs(arr[j] - t) > rtol * max(1.0, abs(t)):
                        raise TransferMatrixError(
                            f"no {kind} near {t} to drop; the {kind}s are {np.round(arr, 6)}"
                        )
                    r = have.pop(j)
                    if r == 0:
                        raise TransferMatrixError(f"cannot drop a {kind} at the origin")
                    k = k * (-r) if kind == "zero" else k / (-r)
        return Zpk.from_roots(zz, pp, float(np.real(k)))

    def drop_fast(self, omega: float) -> Zpk:
        """Drop every zero and pole with ``|root| > omega``, keeping the DC behaviour.

        Parameters
        ----------
        omega : float
            Break frequency (rad/s) above which factors are neglected.

        Returns
        -------
        Zpk
        """
        if not omega > 0:
            raise TransferMatrixError(f"omega must be > 0, got {omega}")
        return self.drop_roots(
            self.zeros[np.abs(self.zeros) > omega], self.poles[np.abs(self.poles) > omega],
            rtol=1e-12,
        )

    # ------------------------------------------------------------ conversions
    def to_tf(self) -> ct.TransferFunction:
        """As a python-control TransferFunction."""
        return ct.tf(self.num if not self.is_zero else [0.0], self.den)

    def to_dict(self) -> dict:
        """Plain data: ``num``/``den`` (descending), ``zeros``/``poles`` as [re, im], ``gain``."""
        return {
            "num": [float(v) for v in (self.num if not self.is_zero else [0.0])],
            "den": [float(v) for v in self.den],
            "zeros": [[float(r.real), float(r.imag)] for r in self.zeros],
            "poles": [[float(r.real), float(r.imag)] for r in self.poles],
            "gain": float(self.gain),
        }

    def __str__(self) -> str:
        return self.format("root")

    def format(self, style: str = "root", digits: int = 4) -> str:
        """Readable text.

        Parameters
        ----------
        style : {"root", "time"}
            ``"root"``: ``k (p + 1.1)(p^2 + 1.41p + 3.45) / (...)``;
            ``"time"``: the document's time-constant form ``K (.129p + 1)(.1165p - 1) / (...)``
            with K the DC-side gain.
        digits : int
            Significant digits.

        Returns
        -------
        str
        """
        if style not in ("root", "time"):
            raise TransferMatrixError(f"style must be 'root' or 'time', got {style!r}")
        if self.is_zero:
            return "0"
        g = f"{{:.{digits}g}}"

        def factors(roots: np.ndarray) -> tuple[list[str], float]:
            out: list[str] = []
            scale = 1.0
            seen = clean_roots(roots)
            i = 0
            while i < seen.size:
                r = seen[i]
                if r.imag > 0:
                    i += 1
                    continue
                if r.imag < 0:
                    a, b = -2 * r.real, abs(r) ** 2
                    if style == "root":
                        sign = "+" if a >= 0 else "-"
                        out.append(f"(p^2 {sign} {g.format(abs(a))}p + {g.format(b)})")
                    else:
                        out.append(
                            f"({g.format(1 / b)}p^2 {'+' if a >= 0 else '-'} "
                            f"{g.format(abs(a) / b)}p + 1)"
                        )
                        scale *= b
                elif r.real == 0:
                    out.append("p")
                elif style == "root":
                    out.append(f"(p {'-' if r.real > 0 else '+'} {g.format(abs(r.real))})")
                else:
                    tau = g.format(1 / abs(r.real))
                    tau = "" if tau == "1" else tau
                    out.append(f"({tau}p {'-' if r.real > 0 else '+'} 1)")
                    scale *= abs(r.real)
                i += 1
            return out, scale

        nf, ns = factors(self.zeros)
        df, dsc = factors(self.poles)
        k = self.gain * ns / dsc
        head = g.format(k)
        top = "".join(nf)
        text = f"{head} {top}".rstrip() if top else head
        if df:
            text += " / " + "".join(df)
        return text
