"""The forward model: an aircraft's linear terms at a trim to A, B, C, D.

The exact inverse of :func:`flightsim.analysis.identify.identify` (the same conventions), so
that an identification can be checked by rebuilding the state space it came from.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from flightsim.analysis.linear_source import (
    COLUMN_VAR,
    LATERAL_COEFS,
    LONGITUDINAL_COEFS,
    FlightPoint,
    IdentificationError,
    LinearSource,
    MassGeometry,
)
from flightsim.analysis.stability_terms import (
    body_rate_rows,
    given_terms,
    kinematics,
    lateral_stability_to_body,
    rate_dimensional,
    row_family,
    trim_coefficients,
)

__all__ = ["linear_model"]


def linear_model(terms: Mapping, point: FlightPoint, mass: MassGeometry, states: Sequence[str],
                 inputs: Sequence[str], outputs: Sequence[str] | None = None, *,
                 axes: str = "stability", moments: str = "primed", given: Mapping | None = None,
                 ay_sensor: tuple[float, float] = (0.0, 0.0)) -> tuple[np.ndarray, ...]:
    """The forward model: A, B, C, D of an aircraft's linear terms at a trim (exact inverse of
    :func:`flightsim.analysis.identify.identify`).

    Parameters
    ----------
    terms : mapping
        ``{coefficient: {variable: value}}`` in stability axes (the file's linear terms).
    point : FlightPoint
    mass : MassGeometry
    states, inputs, outputs : sequence of str
        Canonical states, control names, outputs (states or ``ay``; default: the states).
    axes : str
        Frame of p, r (``"stability"`` or ``"body"``).
    moments : str
        ``"primed"`` (p, r rows are angular accelerations) or ``"unprimed"`` (``L/Ixx``,
        ``N/Izz`` rows, the product of inertia left out).
    given : dict, optional
        Extra ``betadot_hat`` / ``alphadot_hat`` terms (those in ``terms`` count too).
    ay_sensor : (float, float)
        Accelerometer offset from the CG (x, z), ft.

    Returns
    -------
    (A, B, C, D) : numpy.ndarray
        Internal units.
    """
    pt, mg = point, mass
    outputs = list(states) if outputs is None else list(outputs)
    src = LinearSource(np.zeros((len(states), len(states))), np.zeros((len(states), len(inputs))),
                       np.zeros((len(outputs), len(states))), np.zeros((len(outputs), len(inputs))),
                       list(states), list(inputs), outputs, axes=axes, moments=moments,
                       label="forward model")
    gv = given_terms(given)
    steady = {c: {} for c in LATERAL_COEFS + LONGITUDINAL_COEFS}
    for c, dd in terms.items():
        if c not in steady:
            raise IdentificationError(f"terms: unknown coefficient {c!r}")
        for v, val in dd.items():
            if v in ("betadot_hat", "alphadot_hat"):
                gv[c][v] = gv[c].get(v, 0.0) + float(val)
            elif v == "const":
                continue
            else:
                steady[c][v] = float(val)
    rate = rate_dimensional(gv, pt, mg, axes)
    st = list(states)
    k = {s: i for i, s in enumerate(st)}
    cols = st + list(inputs)
    n, ncol = len(st), len(cols)
    kin = kinematics(st, axes, pt, mg.mass)
    qS, V = pt.qbar * mg.S, pt.V
    lat = {c: steady[c] for c in LATERAL_COEFS}
    if axes == "body":
        lat = lateral_stability_to_body(lat, pt.alpha)
    J2 = mg.lateral_inertia(axes, pt.alpha)
    norm = {"beta": 1.0, "p": mg.b / (2 * V), "r": mg.b / (2 * V), "alpha": 1.0,
            "q": mg.cbar / (2 * V)}
    fam = {c: (row_family(c) if c in st else "ctrl") for c in cols}

    def coef_row(coef_terms: dict, family: str, scale: float) -> np.ndarray:
        v = np.zeros(ncol)
        for j, c in enumerate(cols):
            if c in ("phi", "theta") or (fam[c] not in (family, "ctrl")):
                continue
            name = COLUMN_VAR.get(c, c)
            if c == "V":
                continue
            v[j] = scale * coef_terms.get(name, 0.0) * norm.get(c, 1.0)
        return v

    F: dict[str, np.ndarray] = {}
    Y = coef_row(lat["CY"], "lat", qS / mg.mass)
    Lm = coef_row(lat["Cl"], "lat", qS * mg.b)  # dimensional moments
    Nm = coef_row(lat["Cn"], "lat", qS * mg.b)
    F["beta"] = np.concatenate([kin["beta"], np.zeros(len(inputs))]) + Y / V
    if any(s in k for s in ("V", "alpha", "q")):
        CL0, CD0 = trim_coefficients(pt, mg)
    X = coef_row(steady["CD"], "lon", -qS / mg.mass)
    Z = coef_row(steady["CL"], "lon", -qS / mg.mass)
    M = coef_row(steady["Cm"], "lon", qS * mg.cbar / mg.Iyy)
    if "V" in k:
        j = k["V"]
        X[j] = -qS / mg.mass * (2 * CD0 / V + steady["CD"].get("mach", 0.0) / pt.a_sound)
        Z[j] = -qS / mg.mass * (2 * CL0 / V + steady["CL"].get("mach", 0.0) / pt.a_sound)
        M[j] = qS * mg.cbar / mg.Iyy * (steady["Cm"].get("mach", 0.0) / pt.a_sound)
    kz = {r: np.concatenate([kin[r], np.zeros(len(inputs))]) for r in kin}
    # Solve the implicit beta_dot / alpha_dot coupling: x_dot_i = F_i + e_i beta_dot.
    AB = np.zeros((n, ncol))
    if "beta" in k:
        bd = (kz["beta"] + Y / V) / (1.0 - rate["Y"] / V)
    else:
        bd = np.zeros(ncol)
    if "alpha" in k:
        ad = (kz["alpha"] + Z / V) / (1.0 - rate["Z"] / V)
    else:
        ad = np.zeros(ncol)
    if "beta" in k:
        AB[k["beta"]] = bd
    if "p" in k or "r" in k:
        if not ("p" in k and "r" in k):
            raise IdentificationError("the rolling and yawing equations come together: give both p "
                                      "and r states")
        mom = np.vstack([Lm + J2[0, 0] * rate["L"] * bd, Nm + J2[1, 1] * rate["N"] * bd])
        rows = np.linalg.solve(J2, mom) if moments == "primed" else mom / np.diag(J2)[:, None]
        AB[k["p"]], AB[k["r"]] = rows[0], rows[1]
    if "V" in k:
        AB[k["V"]] = kz["V"] + X + rate["X"] * ad
    if "alpha" in k:
        AB[k["alpha"]] = ad
    if "q" in k:
        AB[k["q"]] = M + rate["M"] * ad
    for r in ("phi", "theta"):
        if r in k:
            AB[k[r]] = kz[r]
    A, B = AB[:, :n], AB[:, n:]
    C = np.zeros((len(outputs), n))
    D = np.zeros((len(outputs), len(inputs)))
    for i, o in enumerate(outputs):
        if o == "ay":
            if "beta" not in k:
                raise IdentificationError("an a_y output needs the beta state")
            row = Y + rate["Y"] * bd
            pdb, rdb = body_rate_rows(src, AB, k, pt)
            row = row + ay_sensor[0] * rdb - ay_sensor[1] * pdb
            C[i], D[i] = row[:n], row[n:]
        elif o in k:
            C[i, k[o]] = 1.0
        else:
            raise IdentificationError(f"output {o!r}: expected a state or 'ay'")
    return A, B, C, D
