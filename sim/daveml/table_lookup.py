"""DAVE-ML gridded-table lookup, compiled into Python closures once when a model loads.

Multilinear interpolation (``linear``) or the ``floor``/``ceiling`` breakpoint per axis, each
independent variable limited to its ``min``/``max`` and then held or extrapolated per
``extrapolate``; a scalar backend (``bisect``, Python floats) and an array backend (numpy)
as in :mod:`flightsim.daveml.mathml`.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from itertools import product
from typing import Any

import numpy as np
from flightsim.daveml.mathml import Evaluator

__all__ = ["EXTRAPOLATIONS", "INTERPOLATIONS", "compile_table_lookup"]

INTERPOLATIONS = ("linear", "floor", "ceiling")
EXTRAPOLATIONS = {"neither": (False, False), "min": (True, False), "max": (False, True),
                   "both": (True, True)}


@dataclass(frozen=True)
class _Axis:
    index: int
    bp: tuple[float, ...]
    inv: tuple[float, ...]
    lo: float
    hi: float
    ext_lo: bool
    ext_hi: bool
    mode: str

    def scalar(self) -> Callable[[Sequence[float]], tuple[int, float]]:
        k, bp, inv, lo, hi = self.index, self.bp, self.inv, self.lo, self.hi
        ext_lo, ext_hi, mode, top = self.ext_lo, self.ext_hi, self.mode, len(self.bp) - 2
        if top < 0:
            return lambda v: (0, 0.0)

        def pos(v: Sequence[float]) -> tuple[int, float]:
            x = v[k]
            if x < lo:
                x = lo
            elif x > hi:
                x = hi
            i = bisect_right(bp, x) - 1
            if i < 0:
                i = 0
            elif i > top:
                i = top
            t = (x - bp[i]) * inv[i]
            if t < 0.0:
                if not ext_lo:
                    t = 0.0
            elif t > 1.0 and not ext_hi:
                t = 1.0
            if mode != "linear":
                t = (1.0 if t >= 1.0 else 0.0) if mode == "floor" else (0.0 if t <= 0.0 else 1.0)
            return i, t

        return pos

    def array(self, v: Sequence[Any]) -> tuple[np.ndarray, np.ndarray]:
        x = np.clip(np.asarray(v[self.index], dtype=float), self.lo, self.hi)
        if len(self.bp) == 1:
            return np.zeros(x.shape, dtype=np.intp), np.zeros(x.shape)
        bp = np.asarray(self.bp)
        i = np.clip(np.searchsorted(bp, x, side="right") - 1, 0, len(bp) - 2)
        t = (x - bp[i]) * np.asarray(self.inv)[i]
        if not self.ext_lo:
            t = np.maximum(t, 0.0)
        if not self.ext_hi:
            t = np.minimum(t, 1.0)
        if self.mode == "floor":
            t = np.where(t >= 1.0, 1.0, 0.0)
        elif self.mode == "ceiling":
            t = np.where(t <= 0.0, 0.0, 1.0)
        return i, t


def compile_table_lookup(
    independent: Sequence[tuple[str, float | None, float | None, str, str]],
    breakpoints: Sequence[Sequence[float]],
    data: np.ndarray,
    index: Mapping[str, int],
    array: bool = False,
) -> Evaluator:
    """Compile a gridded-table lookup into ``f(values) -> value`` (multilinear interpolation).

    Parameters
    ----------
    independent
        Per dimension ``(varID, min, max, extrapolate, interpolate)``: the input variable,
        optional limits on it, one of :data:`EXTRAPOLATIONS` and one of
        :data:`INTERPOLATIONS` (validated by the caller).
    breakpoints
        Strictly increasing breakpoints per dimension (validated by the caller).
    data
        Table of shape ``tuple(len(b) for b in breakpoints)``.
    index
        Position of each variable in the value vector.
    array
        ``False`` for the scalar (``bisect``) backend, ``True`` for numpy.

    Returns
    -------
    Callable
        ``f(values) -> value``. Outside the breakpoints the end value is held unless that side
        may extrapolate (then the end segment's slope continues).
    """
    axes = []
    for (var_id, lo, hi, extrap, mode), bp in zip(independent, breakpoints, strict=True):
        bp = tuple(float(x) for x in bp)
        inv = tuple(1.0 / (b - a) for a, b in zip(bp, bp[1:], strict=False))
        ext_lo, ext_hi = EXTRAPOLATIONS[extrap]
        axes.append(_Axis(index[var_id], bp, inv, -math.inf if lo is None else lo,
                          math.inf if hi is None else hi, ext_lo, ext_hi, mode))
    shape = data.shape
    strides = [int(np.prod(shape[k + 1:])) for k in range(len(shape))]
    # offset of the "upper" corner along each axis (0 for a one-point axis: never read past it)
    ups = [s if n > 1 else 0 for s, n in zip(strides, shape, strict=True)]
    flat = np.asarray(data, dtype=float).ravel()
    if array:
        return _array_lookup(axes, strides, ups, flat)
    d = [float(x) for x in flat]
    pos = [a.scalar() for a in axes]
    if len(axes) == 1:
        (p0,), (u0,) = pos, ups

        def lookup1(v: Sequence[float]) -> float:
            i, t = p0(v)
            a = d[i]
            return a + t * (d[i + u0] - a)

        return lookup1
    if len(axes) == 2:
        p0, p1 = pos
        s0 = strides[0]
        u0, u1 = ups

        def lookup2(v: Sequence[float]) -> float:
            i0, t0 = p0(v)
            i1, t1 = p1(v)
            b = i0 * s0 + i1
            a0 = d[b]
            a1 = d[b + u0]
            lo_ = a0 + t1 * (d[b + u1] - a0)
            hi_ = a1 + t1 * (d[b + u0 + u1] - a1)
            return lo_ + t0 * (hi_ - lo_)

        return lookup2
    corners = list(product((0, 1), repeat=len(axes)))

    def lookupn(v: Sequence[float]) -> float:
        its = [p(v) for p in pos]
        base = sum(i * s for (i, _), s in zip(its, strides, strict=True))
        total = 0.0
        for bits in corners:
            w = 1.0
            off = base
            for bit, (_, t), u in zip(bits, its, ups, strict=True):
                if bit:
                    w *= t
                    off += u
                else:
                    w *= 1.0 - t
            if w:
                total += w * d[off]
        return total

    return lookupn


def _array_lookup(
    axes: list[_Axis], strides: list[int], ups: list[int], flat: np.ndarray
) -> Evaluator:
    corners = list(product((0, 1), repeat=len(axes)))

    def lookup(v: Sequence[Any]) -> Any:
        parts = np.broadcast_arrays(*[x for a in axes for x in a.array(v)])
        ii, tt = parts[0::2], parts[1::2]
        base = sum(i * s for i, s in zip(ii, strides, strict=True))
        total: Any = 0.0
        for bits in corners:
            w: Any = 1.0
            off = base
            for bit, t, u in zip(bits, tt, ups, strict=True):
                if bit:
                    w = w * t
                    off = off + u
                else:
                    w = w * (1.0 - t)
            total = total + w * flat[off]
        return total

    return lookup
