"""The dynamics kernel's small pieces: table lookup, complex-safe clamps, coefficient rotation.

Inlined into :func:`flightsim.core.dynamics.evaluate` (and compiled for float64 and
complex128 alike: every branch looks at the real part).
"""

# compiled into the kernels

from __future__ import annotations

import numpy as np
from flightsim.core import signals as sg
from flightsim.jit import numba

# columns of the packed tables (sg.TABLE_COLUMNS)
T_COEF = sg.T["coef"]
T_NDIM = sg.T["ndim"]
T_IN0 = sg.T["in0"]
T_IN1 = sg.T["in1"]
T_MULT = sg.T["mult"]
T_N0 = sg.T["n0"]
T_N1 = sg.T["n1"]
T_OFF0 = sg.T["off0"]
T_OFF1 = sg.T["off1"]
T_OFFV = sg.T["offv"]


@numba.njit(cache=True, inline="always", error_model="numpy")
def clamp(z, lo, hi):
    if z.real < lo:
        return lo + 0.0 * z
    if z.real > hi:
        return hi + 0.0 * z
    return z


@numba.njit(cache=True, inline="always", error_model="numpy")
def asin_clamped(z):
    if z.real >= 1.0:
        return 0.5 * np.pi + 0.0 * z
    if z.real <= -1.0:
        return -0.5 * np.pi + 0.0 * z
    return np.arcsin(z)


@numba.njit(cache=True, inline="always", error_model="numpy")
def interp_index(bp, off, n, v):
    """Segment index i (0..n-2) and fraction for value v (clamped to the ends)."""
    vr = v.real
    if vr <= bp[off]:
        return 0, 0.0 * v
    if vr >= bp[off + n - 1]:
        return n - 2, 1.0 + 0.0 * v
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) >> 1
        if bp[off + mid] <= vr:
            lo = mid
        else:
            hi = mid
    x0 = bp[off + lo]
    return lo, (v - x0) / (bp[off + lo + 1] - x0)


@numba.njit(cache=True, inline="always", error_model="numpy")
def table_value(tabi, tabf, k, y):
    """Value of table k at the current outputs y (linear, clamped at the ends)."""
    n0 = tabi[k, T_N0]
    i0, f0 = interp_index(tabf, tabi[k, T_OFF0], n0, y[tabi[k, T_IN0]])
    offv = tabi[k, T_OFFV]
    if tabi[k, T_NDIM] == 1:
        a = tabf[offv + i0]
        b = tabf[offv + i0 + 1]
        return a + f0 * (b - a)
    n1 = tabi[k, T_N1]
    i1, f1 = interp_index(tabf, tabi[k, T_OFF1], n1, y[tabi[k, T_IN1]])
    v00 = tabf[offv + i0 * n1 + i1]
    v01 = tabf[offv + i0 * n1 + i1 + 1]
    v10 = tabf[offv + (i0 + 1) * n1 + i1]
    v11 = tabf[offv + (i0 + 1) * n1 + i1 + 1]
    a = v00 + f1 * (v01 - v00)
    b = v10 + f1 * (v11 - v10)
    return a + f0 * (b - a)


@numba.njit(cache=True, inline="always", error_model="numpy")
def coef_to_body(c0, c1, c2, c3, c4, c5, axes, ca, sa, cb, sb, qs, b, cbar, rx, ry, rz):
    """Dimensional body-axis force and moment (about the CG) from six coefficients."""
    if axes == 2:  # body: CX, CY, CZ
        fx = qs * c0
        fy = qs * c1
        fz = qs * c2
    elif axes == 0:  # stability: -CD, CY, -CL along stability axes
        fx = qs * (-c0 * ca + c2 * sa)
        fy = qs * c1
        fz = qs * (-c0 * sa - c2 * ca)
    else:  # wind: drag, side, lift in wind axes
        xw = -c0
        yw = c1
        zw = -c2
        fx = qs * (ca * cb * xw - ca * sb * yw - sa * zw)
        fy = qs * (sb * xw + cb * yw)
        fz = qs * (sa * cb * xw - sa * sb * yw + ca * zw)
    ml = qs * b * c3
    mm = qs * cbar * c4
    mn = qs * b * c5
    if axes != 2:  # moments given about stability axes
        ml, mn = ml * ca - mn * sa, ml * sa + mn * ca
    # move from the aero reference point to the CG: M_cg = M_ref + r x F
    ml += ry * fz - rz * fy
    mm += rz * fx - rx * fz
    mn += rx * fy - ry * fx
    return fx, fy, fz, ml, mm, mn
