"""The kinematic rows and axis rotations that the identification and its forward model share.

A state space row mixes aerodynamics with kinematics (gravity, the rotation of the velocity);
these functions give the kinematic part at a trim, and rotate lateral coefficients between
body and stability axes by the trim angle of attack.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from flightsim.analysis.linear_source import (
    LATERAL_COEFS,
    LATERAL_STATES,
    LONGITUDINAL_COEFS,
    FlightPoint,
    IdentificationError,
    LinearSource,
    MassGeometry,
)


def kinematics(states: Sequence[str], axes: str, pt: FlightPoint, mass: float
                ) -> dict[str, np.ndarray]:
    """The non-aerodynamic part of every row of the exact linearization, by row name.

    Derived from the equations of motion at the straight steady trim (module docstring);
    thrust ``T`` along body x through the CG.
    """
    n = len(states)
    k = {s: i for i, s in enumerate(states)}
    ca, sa = math.cos(pt.alpha), math.sin(pt.alpha)
    th, ga, g, V = pt.theta, pt.gamma, pt.g, pt.V
    T = pt.thrust or 0.0
    rows: dict[str, np.ndarray] = {}

    def row(entries: dict[str, float]) -> np.ndarray:
        v = np.zeros(n)
        for s, val in entries.items():
            if s in k:
                v[k[s]] = val
        return v

    if axes == "stability":
        rows["beta"] = row({"phi": g * math.cos(th) / V, "r": -1.0})
        rows["phi"] = row({"p": ca + math.tan(th) * sa, "r": -sa + math.tan(th) * ca})
    else:
        rows["beta"] = row({"phi": g * math.cos(th) / V, "p": sa, "r": -ca})
        rows["phi"] = row({"p": 1.0, "r": math.tan(th)})
    rows["p"] = row({})
    rows["r"] = row({})
    rows["V"] = row({"alpha": -T * sa / mass + g * math.cos(ga), "theta": -g * math.cos(ga)})
    rows["alpha"] = row({"alpha": (-T * ca + mass * g * math.sin(ga)) / (mass * V), "q": 1.0,
                         "theta": -g * math.sin(ga) / V})
    rows["q"] = row({})
    rows["theta"] = row({"q": 1.0})
    return rows


def trim_coefficients(pt: FlightPoint, mg: MassGeometry) -> tuple[float, float]:
    """(CL0, CD0) of the straight steady trim; needs the trim thrust."""
    if pt.thrust is None:
        raise IdentificationError("longitudinal rows need the trim thrust: give FlightPoint.thrust "
                                  "(lbf)")
    W = mg.mass * pt.g
    qS = pt.qbar * mg.S
    CL0 = (W * math.cos(pt.gamma) - pt.thrust * math.sin(pt.alpha)) / qS
    CD0 = (pt.thrust * math.cos(pt.alpha) - W * math.sin(pt.gamma)) / qS
    return CL0, CD0


def given_terms(given: Mapping | None) -> dict:
    out = {c: {} for c in LATERAL_COEFS + LONGITUDINAL_COEFS}
    for c, d in (given or {}).items():
        if c not in out:
            raise IdentificationError(f"given: unknown coefficient {c!r}; expected one of "
                                      f"{', '.join(out)}")
        for v, val in d.items():
            if v not in ("betadot_hat", "alphadot_hat"):
                raise IdentificationError(f"given: {c}.{v}: only betadot_hat and alphadot_hat "
                                          "derivatives are given (the rest are identified)")
            if (v == "betadot_hat") != (c in LATERAL_COEFS):
                raise IdentificationError(f"given: {c}.{v}: betadot_hat belongs to CY, Cl, Cn and "
                                          "alphadot_hat to CL, CD, Cm")
            out[c][v] = float(val)
    return out


def rate_dimensional(given: dict, pt: FlightPoint, mg: MassGeometry, axes: str) -> dict:
    """Dimensional beta_dot / alpha_dot derivatives (source axes) from the given coefficients."""
    qS = pt.qbar * mg.S
    hb = mg.b / (2 * pt.V)
    hc = mg.cbar / (2 * pt.V)
    yb = given["CY"].get("betadot_hat", 0.0)
    lb_s = given["Cl"].get("betadot_hat", 0.0)
    nb_s = given["Cn"].get("betadot_hat", 0.0)
    if axes == "body":  # stability-axis coefficients rotated to body axes
        ca, sa = math.cos(pt.alpha), math.sin(pt.alpha)
        lb, nb = lb_s * ca - nb_s * sa, lb_s * sa + nb_s * ca
    else:
        lb, nb = lb_s, nb_s
    J2 = mg.lateral_inertia(axes, pt.alpha)
    return {
        "Y": qS * yb * hb / mg.mass,
        "L": qS * mg.b * lb * hb / J2[0, 0],
        "N": qS * mg.b * nb * hb / J2[1, 1],
        "X": -qS * given["CD"].get("alphadot_hat", 0.0) * hc / mg.mass,
        "Z": -qS * given["CL"].get("alphadot_hat", 0.0) * hc / mg.mass,
        "M": qS * mg.cbar * given["Cm"].get("alphadot_hat", 0.0) * hc / mg.Iyy,
    }


def row_family(name: str) -> str:
    return "lat" if name in LATERAL_STATES else "lon"


def body_rate_rows(src: LinearSource, AB: np.ndarray, k: dict, pt: FlightPoint):
    """Rows of the body-axis p_dot and r_dot (for an offset accelerometer)."""
    n = AB.shape[1]
    pd = AB[k["p"]] if "p" in k else np.zeros(n)
    rd = AB[k["r"]] if "r" in k else np.zeros(n)
    if src.axes == "stability":
        ca, sa = math.cos(pt.alpha), math.sin(pt.alpha)
        return pd * ca - rd * sa, pd * sa + rd * ca
    return pd, rd


def lateral_body_to_stability(lat: dict, alpha: float) -> dict:
    """Body-axis lateral coefficients (per body p, r) -> stability axes (per stability p, r)."""
    ca, sa = math.cos(alpha), math.sin(alpha)
    out = {c: {} for c in lat}
    # moments: Cl_s = Cl_b ca + Cn_b sa,  Cn_s = -Cl_b sa + Cn_b ca
    mom = {}
    for v in dict.fromkeys([*lat["Cl"], *lat["Cn"]]):
        lb, nb = lat["Cl"].get(v, 0.0), lat["Cn"].get(v, 0.0)
        mom[v] = (lb * ca + nb * sa, -lb * sa + nb * ca)
    rows = {"CY": {v: lat["CY"][v] for v in lat["CY"]},
            "Cl": {v: m[0] for v, m in mom.items()}, "Cn": {v: m[1] for v, m in mom.items()}}
    # rate columns: p_b = p_s ca - r_s sa, r_b = p_s sa + r_s ca
    for c, dd in rows.items():
        for v, val in dd.items():
            if v not in ("p", "r"):
                out[c][v] = val
        if "p" in dd or "r" in dd:
            cp, cr = dd.get("p", 0.0), dd.get("r", 0.0)
            out[c]["p"] = cp * ca + cr * sa
            out[c]["r"] = -cp * sa + cr * ca
    return out


def lateral_stability_to_body(terms: dict, alpha: float) -> dict:
    """Inverse of :func:`lateral_body_to_stability` (on file-variable names)."""
    ca, sa = math.cos(alpha), math.sin(alpha)
    lat = {c: dict(terms.get(c, {})) for c in LATERAL_COEFS}
    cols = {c: {} for c in lat}
    for c, dd in lat.items():
        for v, val in dd.items():
            if v not in ("p_hat", "r_hat"):
                cols[c][v] = val
        if "p_hat" in dd or "r_hat" in dd:
            cp, cr = dd.get("p_hat", 0.0), dd.get("r_hat", 0.0)
            cols[c]["p_hat"] = cp * ca - cr * sa
            cols[c]["r_hat"] = cp * sa + cr * ca
    out = {"CY": cols["CY"], "Cl": {}, "Cn": {}}
    for v in dict.fromkeys([*cols["Cl"], *cols["Cn"]]):
        ls, ns = cols["Cl"].get(v, 0.0), cols["Cn"].get(v, 0.0)
        out["Cl"][v] = ls * ca - ns * sa
        out["Cn"][v] = ls * sa + ns * ca
    return out
