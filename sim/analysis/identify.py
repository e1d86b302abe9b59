"""From a published linear model to the non-dimensional derivatives of an aircraft file.

Papers give an aircraft as a state space at one flight condition (Hess's AFTI F-16 and HARV,
seed 001); the aircraft format wants stability-axis coefficients. Three layers, each usable
alone::

    state space --(remove kinematics, invert inertia)--> dimensional derivatives
                --(divide by qbar S / m, qbar S b / I, ...)--> coefficients (source axes)
                --(rotate body -> stability axes by alpha0)--> aircraft-file coefficients

:func:`identify` runs the three (its docstring states the conventions);
:func:`flightsim.analysis.forward_model.linear_model` is its exact inverse, so
``identify(linear_model(terms)) == terms`` to round-off.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from flightsim.analysis.forward_model import linear_model
from flightsim.analysis.linear_source import (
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
    lateral_body_to_stability,
    rate_dimensional,
    row_family,
    trim_coefficients,
)


# ----------------------------------------------------------------------------- results
@dataclass(frozen=True)
class EntryCheck:
    """A source entry the converter does not identify but compares with the nonlinear model.

    Attributes
    ----------
    what : str
        E.g. ``"A[phi, p]"`` (kinematics) or ``"D[ay, aileron]"`` (output consistency).
    source : float
        The source's value, internal units.
    model : float
        What the identified aircraft gives, internal units.
    note : str
    """

    what: str
    source: float
    model: float
    note: str = ""

    @property
    def relative_error(self) -> float:
        """``|model - source| / |source|`` (absolute difference when the source is 0)."""
        d = abs(self.model - self.source)
        return d / abs(self.source) if self.source != 0 else d

    def to_dict(self) -> dict:
        """Plain data."""
        return {"what": self.what, "source": self.source, "model": self.model,
                "relative_error": self.relative_error, "note": self.note}


@dataclass
class Identification:
    """What :func:`identify` found.

    Attributes
    ----------
    terms : dict
        ``{coefficient: {variable: value}}``: stability-axis coefficients of the aircraft
        format, per rad (``beta``, ``alpha``, surfaces), per unit hat rate (``p_hat``,
        ``r_hat``, ``q_hat``), per unit Mach (``mach``).
    given : dict
        The ``betadot_hat`` / ``alphadot_hat`` derivatives assumed (same layout).
    dimensional : dict of str to float
        Dimensional derivatives in the source's axes (module docstring names: ``Y_beta``,
        ``L_p``, ``L'_p``, ``M_q``, ...), internal units.
    checks : list of EntryCheck
        Kinematic entries and output consistency.
    source : LinearSource or None
    point : FlightPoint
    mass : MassGeometry
    notes : list of str
    """

    terms: dict
    given: dict
    dimensional: dict
    checks: list
    source: LinearSource | None
    point: FlightPoint
    mass: MassGeometry
    notes: list = field(default_factory=list)

    def linear_model(self, source: LinearSource | None = None) -> tuple[np.ndarray, ...]:
        """The forward model of the identified terms on the source's signals (internal units)."""
        src = source or self.source
        if src is None:
            raise IdentificationError("no source model to take the signals from")
        return linear_model(self.terms, self.point, self.mass, src.states, src.inputs, src.outputs,
                            axes=src.axes, moments=src.moments, given=self.given)

    def to_dict(self) -> dict:
        """Plain data (JSON-ready)."""
        return {
            "terms": self.terms,
            "given": self.given,
            "dimensional": self.dimensional,
            "checks": [c.to_dict() for c in self.checks],
            "notes": list(self.notes),
            "point": {"V": self.point.V, "rho": self.point.rho, "qbar": self.point.qbar,
                      "mach": self.point.mach, "alpha": self.point.alpha, "gamma": self.point.gamma,
                      "thrust": self.point.thrust},
            "source": None if self.source is None else {
                "label": self.source.label, "axes": self.source.axes,
                "moments": self.source.moments, "states": self.source.states,
                "inputs": self.source.inputs, "outputs": self.source.outputs},
        }


# ----------------------------------------------------------------------------- layer 1


def dimensional_from_state_space(source: LinearSource, point: FlightPoint, mass: MassGeometry,
                                 given: Mapping | None = None, side_force_from: str = "dynamics",
                                 ay_sensor: tuple[float, float] = (0.0, 0.0)
                                 ) -> dict:
    """Layer 1: the aerodynamic dimensional derivatives of a state space, and the checks.

    Parameters
    ----------
    source : LinearSource
    point : FlightPoint
    mass : MassGeometry
    given : dict, optional
        ``{"CY": {"betadot_hat": ...}, "Cm": {"alphadot_hat": ...}, ...}`` (default 0).
    side_force_from : str
        ``"dynamics"`` (the beta row) or ``"ay"`` (the a_y output row).
    ay_sensor : (float, float)
        Accelerometer position (x forward, z down) from the CG, ft, body axes.

    Returns
    -------
    dict
        ``{"Y_beta": ..., "L_p": ..., "L'_p": ..., ...}`` in the source's axes.
    """
    src, pt, mg = source, point, mass
    gv = given_terms(given)
    rate = rate_dimensional(gv, pt, mg, src.axes)
    st = src.states
    k = {s: i for i, s in enumerate(st)}
    kin = kinematics(st, src.axes, pt, mg.mass)
    A, B = src.A, src.B
    AB = np.hstack([A, B])
    cols = list(st) + list(src.inputs)
    lat_rows = [s for s in ("beta", "p", "r") if s in k]
    lon_rows = [s for s in ("V", "alpha", "q") if s in k]
    if side_force_from not in ("dynamics", "ay"):
        raise IdentificationError(f"side_force_from {side_force_from!r}: expected 'dynamics' or 'ay'")
    if lon_rows:
        trim_coefficients(pt, mg)  # refuses a missing thrust early
    _check_coupling(src, lat_rows, lon_rows)
    kinAB = {r: np.concatenate([kin[r], np.zeros(len(src.inputs))]) for r in kin}
    beta_dot = AB[k["beta"]] if "beta" in k else None
    alpha_dot = AB[k["alpha"]] if "alpha" in k else None
    if beta_dot is None and any(rate[x] for x in "YLN"):
        raise IdentificationError("betadot_hat derivatives need the beta state in the source")
    if alpha_dot is None and any(rate[x] for x in "XZM"):
        raise IdentificationError("alphadot_hat derivatives need the alpha state in the source")
    zero = np.zeros(AB.shape[1])
    bd = beta_dot if beta_dot is not None else zero
    ad = alpha_dot if alpha_dot is not None else zero
    dim: dict[str, float] = {}

    family = {"Y": "lat", "L": "lat", "N": "lat", "L'": "lat", "N'": "lat", "X": "lon", "Z": "lon",
              "M": "lon"}

    def put(prefix: str, vec: np.ndarray) -> None:
        """Store a row's derivatives: its own motion's states and every control."""
        for j, c in enumerate(cols):
            if c in ("phi", "theta") or (c in k and row_family(c) != family[prefix]):
                continue
            dim[f"{prefix}_{c}"] = float(vec[j])

    # --- side force (beta row), from the dynamics or from a_y
    y_dyn = None
    if "beta" in k:
        y_dyn = pt.V * (AB[k["beta"]] - kinAB["beta"]) - rate["Y"] * bd
    y_out = None
    if "ay" in src.outputs:
        if not lat_rows:
            raise IdentificationError("an a_y output needs the lateral states beta, p, r")
        o = src.outputs.index("ay")
        CD_ay = np.concatenate([src.C[o], src.D[o]])
        # offset accelerometer: a_y = a_y,cg + x r_dot_b - z p_dot_b (body-axis rate derivatives)
        pdb, rdb = body_rate_rows(src, AB, k, pt)
        y_out = CD_ay - ay_sensor[0] * rdb + ay_sensor[1] * pdb - rate["Y"] * bd
    if side_force_from == "ay":
        if y_out is None:
            raise IdentificationError("side_force_from='ay' needs an 'ay' output in the source")
        y_use = y_out
    else:
        y_use = y_dyn
    if y_use is not None:
        put("Y", y_use)
    # --- rolling and yawing moments
    if "p" in k or "r" in k:
        if not ("p" in k and "r" in k):
            raise IdentificationError("the rolling and yawing equations come together: give both p "
                                      "and r states (the inertia coupling mixes their rows)")
        J2 = mg.lateral_inertia(src.axes, pt.alpha)
        rows = np.vstack([AB[k["p"]], AB[k["r"]]])
        if src.moments == "primed":
            mom = J2 @ rows
            primed = rows
        else:
            mom = np.diag(np.diag(J2)) @ rows
            primed = np.linalg.solve(J2, mom)
        Lrow = mom[0] / J2[0, 0] - rate["L"] * bd
        Nrow = mom[1] / J2[1, 1] - rate["N"] * bd
        put("L", Lrow)
        put("N", Nrow)
        put("L'", primed[0])
        put("N'", primed[1])
    # --- longitudinal rows
    if "V" in k:
        put("X", AB[k["V"]] - kinAB["V"] - rate["X"] * ad)
    if "alpha" in k:
        put("Z", pt.V * (AB[k["alpha"]] - kinAB["alpha"]) - rate["Z"] * ad)
    if "q" in k:
        put("M", AB[k["q"]] - rate["M"] * ad)
    return dim


def _check_coupling(src: LinearSource, lat_rows, lon_rows) -> None:
    """Refuse a model whose lateral and longitudinal parts are coupled (not identifiable here)."""
    k = {s: i for i, s in enumerate(src.states)}
    for r in lat_rows:
        for c in src.states:
            if row_family(c) == "lon" and src.A[k[r], k[c]] != 0.0:
                raise IdentificationError(f"{src.label}: A[{r}, {c}] = {src.A[k[r], k[c]]:.6g} couples "
                                          "the lateral and longitudinal motions; the converter needs "
                                          "them decoupled (a straight, wings-level trim)")
    for r in lon_rows:
        for c in src.states:
            if row_family(c) == "lat" and src.A[k[r], k[c]] != 0.0:
                raise IdentificationError(f"{src.label}: A[{r}, {c}] = {src.A[k[r], k[c]]:.6g} couples "
                                          "the longitudinal and lateral motions; the converter needs "
                                          "them decoupled (a straight, wings-level trim)")


# ----------------------------------------------------------------------------- layer 2
def nondimensional(dimensional: Mapping[str, float], point: FlightPoint, mass: MassGeometry,
                   axes: str = "stability", controls: Sequence[str] | None = None) -> dict:
    """Layer 2 and 3: dimensional derivatives -> stability-axis coefficients of the file format.

    Parameters
    ----------
    dimensional : mapping
        Keys ``<force>_<variable>``: force ``Y``, ``L``, ``N`` (unprimed) or ``L'``, ``N'``
        (primed; used when the unprimed one is absent), ``X``, ``Z``, ``M``; variable
        ``beta``, ``p``, ``r``, ``alpha``, ``q``, ``V`` or a control name. Source axes, internal
        units, aerodynamic part only (module docstring).
    point : FlightPoint
    mass : MassGeometry
    axes : str
        Axes of the dimensional derivatives (``"stability"`` or ``"body"``).
    controls : sequence of str, optional
        Control names (default: every variable that is not a state).

    Returns
    -------
    dict
        ``{coefficient: {variable: value}}``, stability axes.
    """
    pt, mg = point, mass
    if axes not in ("stability", "body"):
        raise IdentificationError(f"axes {axes!r}: expected 'stability' or 'body'")
    d = dict(dimensional)
    pat = re.compile(r"^(Y|L'|N'|L|N|X|Z|M)_(.+)$")
    parsed: dict[str, dict[str, float]] = {}
    for key, val in d.items():
        m = pat.match(key)
        if not m:
            raise IdentificationError(f"dimensional derivative {key!r}: expected <Y|L|N|L'|N'|X|Z|M>_"
                                      "<variable>")
        if not math.isfinite(float(val)):
            raise IdentificationError(f"dimensional derivative {key!r} is not finite: {val!r}")
        parsed.setdefault(m.group(1), {})[m.group(2)] = float(val)
    J2 = mg.lateral_inertia(axes, pt.alpha)
    # unprimed moments: from the primed ones where only those are given
    for v in dict.fromkeys([*parsed.get("L'", {}), *parsed.get("N'", {})]):
        if v in parsed.get("L", {}) and v in parsed.get("N", {}):
            continue
        lp = parsed.get("L'", {}).get(v, 0.0)
        np_ = parsed.get("N'", {}).get(v, 0.0)
        mom = J2 @ np.array([lp, np_])
        parsed.setdefault("L", {})[v] = mom[0] / J2[0, 0]
        parsed.setdefault("N", {})[v] = mom[1] / J2[1, 1]
    qS = pt.qbar * mg.S
    V = pt.V
    lat_norm = {"beta": 1.0, "p": mg.b / (2 * V), "r": mg.b / (2 * V)}
    lon_norm = {"alpha": 1.0, "q": mg.cbar / (2 * V)}
    state_vars = {"beta", "p", "r", "alpha", "q", "V", "phi", "theta"}

    def var_name(v: str) -> str:
        return {"beta": "beta", "p": "p_hat", "r": "r_hat", "alpha": "alpha", "q": "q_hat",
                "V": "mach"}.get(v, v)

    def check_control(v: str, force: str):
        if v in state_vars:
            if v in ("phi", "theta"):
                raise IdentificationError(f"{force}_{v}: {v} has no aerodynamic derivative")
            return
        if controls is not None and v not in controls:
            raise IdentificationError(f"{force}_{v}: unknown variable {v!r}; controls are "
                                      f"{list(controls)}")

    out: dict[str, dict[str, float]] = {c: {} for c in LATERAL_COEFS + LONGITUDINAL_COEFS}
    # --- lateral, in source axes
    lat = {"CY": {}, "Cl": {}, "Cn": {}}
    for force, coef, scale in (("Y", "CY", qS / mg.mass), ("L", "Cl", qS * mg.b / J2[0, 0]),
                               ("N", "Cn", qS * mg.b / J2[1, 1])):
        for v, val in parsed.get(force, {}).items():
            check_control(v, force)
            if v in ("alpha", "q", "V"):
                raise IdentificationError(f"{force}_{v}: a lateral force of a longitudinal variable "
                                          "(the converter needs decoupled motions)")
            lat[coef][v] = val / (scale * lat_norm.get(v, 1.0))
    if axes == "body":
        lat = lateral_body_to_stability(lat, pt.alpha)
    for coef, dd in lat.items():
        for v, val in dd.items():
            out[coef][var_name(v)] = val
    # --- longitudinal
    need_trim = any(parsed.get(f) for f in ("X", "Z", "M"))
    if need_trim:
        CL0, CD0 = trim_coefficients(pt, mg)
    for force, coef, scale, c0 in (("X", "CD", -qS / mg.mass, "CD0"), ("Z", "CL", -qS / mg.mass, "CL0"),
                                   ("M", "Cm", qS * mg.cbar / mg.Iyy, "Cm0")):
        for v, val in parsed.get(force, {}).items():
            check_control(v, force)
            if v in ("beta", "p", "r"):
                raise IdentificationError(f"{force}_{v}: a longitudinal force of a lateral variable "
                                          "(the converter needs decoupled motions)")
            if v == "V":  # d(qbar S C)/dV = qbar S (2 C0 / V + C_mach / a)
                trim_c = {"CD0": CD0, "CL0": CL0, "Cm0": 0.0}[c0]
                out[coef]["mach"] = pt.a_sound * (val / scale - 2.0 * trim_c / V)
            else:
                out[coef][var_name(v)] = val / (scale * lon_norm.get(v, 1.0))
    return {c: dd for c, dd in out.items() if dd}


# ----------------------------------------------------------------------------- all layers
def identify(source: LinearSource, point: FlightPoint, mass: MassGeometry, *,
             given: Mapping | None = None, side_force_from: str = "dynamics",
             ay_sensor: tuple[float, float] = (0.0, 0.0)) -> Identification:
    """Identify the aircraft-file coefficients that reproduce a published state space.

    Parameters
    ----------
    source : LinearSource
        The published model (:func:`source_from_plant`).
    point : FlightPoint
        Its trim condition (alpha0 and, for longitudinal rows, the thrust).
    mass : MassGeometry
    given : dict, optional
        ``betadot_hat`` / ``alphadot_hat`` derivatives (not identifiable from A; default 0).
    side_force_from : str
        ``"dynamics"`` (the beta row, default) or ``"ay"`` (the a_y output row).
    ay_sensor : (float, float)
        Accelerometer x (forward) and z (down) from the CG, ft.

    Returns
    -------
    Identification
        With :attr:`~Identification.checks` comparing every entry the converter does not
        identify (kinematics, the a_y row) with what the identified aircraft gives.

    Raises
    ------
    IdentificationError
        Unsupported states, coupled lateral/longitudinal motion, missing thrust, ...

    Conventions
    -----------
    * Internal units: ft, slug, s, rad, lbf. Source matrices are converted by the units
      of their signals (:func:`parse_signal`: ``p_deg_s`` is p in deg/s).
    * Trim: straight, wings-level, unyawed steady flight (beta = p = q = r = phi = 0)
      at angle of attack ``alpha0``, pitch ``theta0`` and flight path
      ``gamma0 = theta0 - alpha0``; thrust along body x through the CG, independent of
      speed and angle of attack.
    * Dimensional derivatives are the aerodynamic part only, per unit of the variable
      (per rad, per rad/s, per ft/s):

      - ``Y_x``: side force / m (ft/s^2 per unit x);
      - ``L_x``, ``N_x`` (unprimed): rolling / yawing moment divided by Ixx / Izz of the
        source's axes; ``L'_x``, ``N'_x`` (primed): the angular accelerations,
        ``[L'; N'] = J2^-1 [Ixx L; Izz N]`` with ``J2 = [[Ixx, -Ixz], [-Ixz, Izz]]``
        (Etkin's Ixz = integral of x z dm), i.e. McRuer's primed derivatives;
      - ``X_x``, ``Z_x``: force along stability x, z / m (``X = -D/m``, ``Z = -L/m``);
      - ``M_x``: pitching moment / Iyy.

      McRuer tabulates some side-force derivatives divided by the speed (``Y_beta/U0``,
      1/s): multiply those by V before passing them here.
    * A state-space model's p and r rows are angular accelerations, so they hold
      *primed* derivatives whenever the source's aircraft has a product of inertia
      (``moments="primed"``, the default, and what Hess's models are). A source that
      neglected Ixz, or printed unprimed ``L/Ixx``, ``N/Izz`` rows, is
      ``moments="unprimed"``; the nonlinear aircraft (which has its Ixz) then reproduces
      the primed rows, not the printed ones.
    * ``axes``: the frame of the source's p, r and moments: ``"stability"`` (x along the
      trim velocity) or ``"body"``. The kinematic terms differ: in stability axes the
      sideslip equation is ``beta_dot = Y/V + (g cos theta0 / V) phi - r``; in body axes
      ``beta_dot = Y/V + (g cos theta0 / V) phi + sin(alpha0) p - cos(alpha0) r``.
      Output coefficients are always stability-axis (the aircraft file's
      ``axes = "stability"``), rotated from body axes by alpha0 when needed.
    * Rates of sideslip and angle of attack: a state space cannot separate ``M_alpha_dot``
      from ``M_alpha`` and ``M_q`` (alpha_dot is a combination of the states), so the
      ``betadot_hat`` and ``alphadot_hat`` derivatives are inputs (``given``, default 0)
      and are removed from the rows before identification.
    * Speed derivatives: ``X_V``, ``Z_V``, ``M_V`` include the dynamic-pressure terms
      (``2 C / V``); the Mach derivatives follow with the trim coefficients
      ``CL0 = (W cos gamma0 - T sin alpha0) / (qbar S)`` and
      ``CD0 = (T cos alpha0 - W sin gamma0) / (qbar S)`` (T: the trim thrust, needed
      for the longitudinal rows) and ``Cm0 = 0``.

    Lateral states are ``beta, p, r, phi``; longitudinal ``V, alpha, q, theta`` (``u``,
    ``v``, ``w`` are not supported); any subset and any controls. ``phi`` and ``theta``
    rows are pure kinematics: they are compared with what the nonlinear model gives
    (:attr:`Identification.checks`), not identified. An output ``ay`` (specific force at
    the CG, or at a sensor offset ``ay_sensor``) is checked against the side-force row,
    and may be used instead of it (``side_force_from="ay"``).
    """
    dim = dimensional_from_state_space(source, point, mass, given, side_force_from, ay_sensor)
    unprimed = {k: v for k, v in dim.items() if not k.startswith(("L'", "N'"))}
    terms = nondimensional(unprimed, point, mass, source.axes, controls=source.inputs)
    gv = {c: d for c, d in given_terms(given).items() if d}
    ident = Identification(terms, gv, dim, [], source, point, mass)
    ident.checks = _checks(source, ident, side_force_from, ay_sensor)
    ident.notes.append(f"source axes {source.axes}, moments {source.moments}; coefficients in "
                       "stability axes")
    return ident


def _checks(source: LinearSource, ident: Identification, side_force_from: str,
            ay_sensor: tuple[float, float]) -> list[EntryCheck]:
    """Every source entry the identification does not fit, against the identified aircraft.

    Those are the kinematic entries (rows phi and theta, columns phi and theta), the output
    rows that are states, and the side-force information not used (the a_y row, or the beta
    row when the side force came from a_y). Every other entry is reproduced exactly.
    """
    src = source
    A, B, C, D = linear_model(ident.terms, ident.point, ident.mass, src.states, src.inputs,
                              src.outputs, axes=src.axes, moments=src.moments, given=ident.given,
                              ay_sensor=ay_sensor)
    out: list[EntryCheck] = []
    names = src.states + src.inputs

    def add(kind: str, row: str, j: int, s_val: float, m_val: float, note: str):
        col = names[j]
        out.append(EntryCheck(f"{kind}[{row}, {col}]", float(s_val), float(m_val), note))

    n = len(src.states)
    for i, r in enumerate(src.states):
        for j in range(len(names)):
            c = names[j]
            kinematic = r in ("phi", "theta") or c in ("phi", "theta")
            side = (r == "beta" and side_force_from == "ay" and
                    (c not in src.states or row_family(c) == "lat"))
            if not (kinematic or side):
                continue
            isx = j < n
            s_val = src.A[i, j] if isx else src.B[i, j - n]
            m_val = A[i, j] if isx else B[i, j - n]
            note = "kinematics (not identified)" if kinematic else \
                "beta row implied by the side force identified from the a_y row"
            add("A" if isx else "B", r, j, s_val, m_val, note)
    for o, out_name in enumerate(src.outputs):
        if out_name == "ay" and side_force_from == "ay":
            continue
        for j in range(len(names)):
            isx = j < n
            s_val = src.C[o, j] if isx else src.D[o, j - n]
            m_val = C[o, j] if isx else D[o, j - n]
            note = "output equals its state" if out_name != "ay" else \
                "a_y row implied by the side force identified from the beta row"
            add("C" if isx else "D", out_name, j, s_val, m_val, note)
    return out
