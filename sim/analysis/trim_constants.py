"""Trim constants for aircraft built from a linear model at one point.

A published linear model gives the slopes, not the constants: :func:`level_trim_constants`
finds the lift and pitching-moment constants that make level flight trim at the source's
angle of attack, and :func:`local_longitudinal_terms` linearizes a body-axis aero model about a point.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from flightsim.analysis.linear_source import FlightPoint, IdentificationError
from flightsim.core.units import DEG


def level_trim_constants(aircraft, point: FlightPoint, *, elevator: str = "elevator",
                         elevator_value: float = 0.0, iterations: int = 50) -> dict:
    """Lift and pitching-moment constants that make a straight steady trim happen at ``point.alpha``.

    With the aircraft's linear terms and drag polar, the lift coefficient level flight needs
    (thrust along body x through the CG: ``L + T sin(alpha) = W cos(gamma)``,
    ``T cos(alpha) = D + W sin(gamma)``) is found by fixed-point iteration; ``CL const``
    is what the linear terms leave of it, ``Cm const`` cancels the pitching moment with the
    elevator at ``elevator_value``.

    Parameters
    ----------
    aircraft : flightsim.core.aircraft.Aircraft
        Stability-axis aerodynamics without tables; engines along body x at the CG height.
    point : FlightPoint
        The target (V, density, alpha, gamma).
    elevator : str
        The pitch control.
    elevator_value : float
        Its trim value, rad.
    iterations : int

    Returns
    -------
    dict
        ``CL_const``, ``Cm_const``, ``CL``, ``CD``, ``thrust`` (lbf).
    """
    ac = aircraft
    if ac.aero_axes != "stability" or ac.tables:
        raise IdentificationError(f"{ac.name}: level_trim_constants needs stability-axis linear "
                                  "terms (and a polar) without tables")
    for e in ac.engines:
        if abs(e.direction[1]) > 1e-12 or abs(e.direction[2]) > 1e-12 or \
                abs(e.position[2] - ac.cg[2]) > 1e-12:
            raise IdentificationError(f"{ac.name}: engine {e.name} must thrust along body x through "
                                      "the CG height")
    if elevator not in ac.controls:
        raise IdentificationError(f"{ac.name}: no control named {elevator!r}")
    vals = {"alpha": point.alpha, "mach": point.mach, elevator: elevator_value}

    def partial(coef: str) -> float:
        return sum(v * vals.get(var, 0.0) for var, v in ac.terms.get(coef, {}).items()
                   if var != "const")

    qS = point.qbar * ac.S
    W = ac.mass * point.g
    CL = W / qS
    CD = 0.0
    for _ in range(iterations):
        CD = ac.terms.get("CD", {}).get("const", 0.0) + partial("CD")
        if ac.polar is not None:
            CD0, kk, clm = ac.polar
            CD += CD0 + kk * (CL - clm) ** 2
        T = (qS * CD + W * math.sin(point.gamma)) / math.cos(point.alpha)
        CL_new = (W * math.cos(point.gamma) - T * math.sin(point.alpha)) / qS
        if abs(CL_new - CL) < 1e-15:
            CL = CL_new
            break
        CL = CL_new
    T = (qS * CD + W * math.sin(point.gamma)) / math.cos(point.alpha)
    return {"CL_const": CL - partial("CL"), "Cm_const": -partial("Cm"), "CL": CL, "CD": CD,
            "thrust": T}


def local_longitudinal_terms(coefficients, *, V: float, cbar: float, alpha: float,
                             elevator: float, cg_shift: float = 0.0, step: float = 1e-4,
                             polar_alphas: Sequence[float] | None = None) -> dict:
    """Local linear longitudinal terms (stability axes, about the CG) of a body-axis aero model.

    Parameters
    ----------
    coefficients : callable
        ``coefficients(alpha_rad, elevator_rad, q_rad_s) -> (CX, CZ, Cm)``, body axes, Cm
        about the model's moment reference point.
    V : float
        Airspeed, ft/s (for ``q_hat``).
    cbar : float
        ft.
    alpha, elevator : float
        The point, rad.
    cg_shift : float
        Distance the CG lies *forward* of the moment reference point, in chords:
        ``Cm_cg = Cm_ref + cg_shift * CZ`` (small-angle, CG on the reference waterline).
    step : float
        Central-difference step, rad (and rad/s scaled to ``q_hat`` = step).
    polar_alphas : sequence of float, optional
        Angles of attack (rad) at which to fit ``CD = CD0 + k (CL - CLmin)^2`` at the
        elevator of the point (default: alpha - 4 deg .. alpha + 4 deg).

    Returns
    -------
    dict
        ``CL`` and ``Cm``: ``{"const", "alpha", "q_hat", "elevator"}``; ``polar``:
        ``(CD0, k, CL_min_drag)``; ``CD_point``, ``CL_point``, ``Cm_point`` at the point.
    """
    def stab(a, e, q):
        cx, cz, cm = coefficients(a, e, q)
        ca, sa = math.cos(a), math.sin(a)
        return -cz * ca + cx * sa, -cx * ca - cz * sa, cm + cg_shift * cz

    h = step
    qs = 2 * V / cbar * h  # q (rad/s) that makes q_hat = h
    f0 = stab(alpha, elevator, 0.0)
    fa = [(stab(alpha + h, elevator, 0.0)[i] - stab(alpha - h, elevator, 0.0)[i]) / (2 * h)
          for i in range(3)]
    fe = [(stab(alpha, elevator + h, 0.0)[i] - stab(alpha, elevator - h, 0.0)[i]) / (2 * h)
          for i in range(3)]
    fq = [(stab(alpha, elevator, qs)[i] - stab(alpha, elevator, -qs)[i]) / (2 * h) for i in range(3)]
    out = {}
    for name, i in (("CL", 0), ("Cm", 2)):
        out[name] = {"alpha": fa[i], "q_hat": fq[i], "elevator": fe[i],
                     "const": f0[i] - fa[i] * alpha - fe[i] * elevator}
    alphas = polar_alphas if polar_alphas is not None else \
        [alpha + d * DEG for d in np.linspace(-4.0, 4.0, 17)]
    cl = np.array([stab(a, elevator, 0.0)[0] for a in alphas])
    cd = np.array([stab(a, elevator, 0.0)[1] for a in alphas])
    c2, c1, c0 = np.polyfit(cl, cd, 2)
    if c2 <= 0:
        raise IdentificationError("the drag polar fit is not convex over the chosen angles of attack")
    clmin = -c1 / (2 * c2)
    out["polar"] = (c0 - c1 * c1 / (4 * c2), c2, clmin)
    out["CL_point"], out["CD_point"], out["Cm_point"] = f0
    out["CD_elevator"] = fe[1]
    return out
