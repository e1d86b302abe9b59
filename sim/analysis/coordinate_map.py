"""The linear models' coordinates: named state sets, their slots, and the map to kernel states.

:class:`CoordinateMap` takes flight-mechanics coordinates (air data or body velocity, Euler
angles, body or stability-axis rates, position) about one trim to internal states and back to
values and exact rates; :mod:`flightsim.analysis.linearize` differentiates it by complex step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from flightsim.analysis.columns import internal_states
from flightsim.analysis.trim import TrimPoint
from flightsim.core import dynamics as dyn
from flightsim.core.earth import navigation_rate_ned, radii_of_curvature
from flightsim.core.params import Params
from flightsim.core.state import dcm_from_quaternion, quaternion_from_euler
from flightsim.daveml.complex_math import atan2_array

#: named state sets: (states, default axes)
STATE_SETS: dict[str, tuple[tuple[str, ...], str]] = {
    "full": (("V", "alpha", "beta", "p", "q", "r", "phi", "theta", "psi", "north", "east",
              "altitude"), "body"),
    "full_uvw": (("u", "v", "w", "p", "q", "r", "phi", "theta", "psi", "north", "east",
                  "altitude"), "body"),
    "longitudinal": (("V", "alpha", "q", "theta"), "body"),
    "lateral": (("beta", "p", "r", "phi"), "body"),
    # Darcy & Forbes (seed 000), eqs I-9..I-12: airspeed, angle of attack, glide-path angle, pitch rate
    "darcy": (("v_p", "alpha", "theta_w", "q"), "body"),
    # Parashar (seed 002), eq 2.44: lateral in stability axes
    "parashar": (("beta", "phi", "p", "r"), "stability"),
    # Hess (seed 001): lateral-directional states of the AFTI F-16 and HARV plants
    "hess": (("phi", "beta", "p", "r"), "body"),
}
#: other spellings of coordinates, as the source documents write them
ALIASES = {"v_p": "V", "theta_w": "gamma", "h": "altitude"}
SLOT = {"V": "speed", "u": "speed", "alpha": "normal", "w": "normal", "beta": "side", "v": "side",
        "p": "p", "q": "q", "r": "r", "phi": "phi", "theta": "pitch", "gamma": "pitch", "psi": "psi",
        "north": "north", "east": "east", "altitude": "altitude"}
UNITS = {"V": "ft/s", "u": "ft/s", "v": "ft/s", "w": "ft/s", "alpha": "rad", "beta": "rad",
         "p": "rad/s", "q": "rad/s", "r": "rad/s", "phi": "rad", "theta": "rad", "gamma": "rad",
         "psi": "rad", "north": "ft", "east": "ft", "altitude": "ft"}
AIR_DATA = {"V", "alpha", "beta"}
BODY_VELOCITY = {"u", "v", "w"}


class LinearizationError(ValueError):
    """A linearization request that cannot be honoured (unknown name, invalid coordinates...)."""


def canonical(name: str) -> str:
    return ALIASES.get(name, name)


# ----------------------------------------------------------------------------- state sets
def resolve_states(params: Params, states, axes: str | None, with_actuators: bool
                   ) -> tuple[list[str], str]:
    """Check a state request; return (names as given, axes).

    Raises
    ------
    LinearizationError
        Unknown names, two names for one slot, or a mix of air-data and body velocity.
    """
    if isinstance(states, str):
        if states not in STATE_SETS:
            raise LinearizationError(f"unknown state set {states!r}; known: {', '.join(STATE_SETS)} "
                                     f"(or give a list of state names)")
        names, default_axes = STATE_SETS[states]
        names = list(names)
    else:
        names = list(states)
        default_axes = "body"
    axes = axes or default_axes
    if axes not in ("body", "stability"):
        raise LinearizationError(f"axes {axes!r}: expected 'body' or 'stability'")
    aux_names = [s.name for s in params.states[dyn.N_RIGID:]]
    if with_actuators:
        names += [a for a in aux_names if a not in names]
    if not names:
        raise LinearizationError("no states requested")
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise LinearizationError(f"state names repeated: {dup}")
    slots: dict[str, str] = {}
    for n in names:
        c = canonical(n)
        if c in SLOT:
            s = SLOT[c]
            if s in slots:
                raise LinearizationError(f"states {slots[s]!r} and {n!r} are two coordinates for one "
                                         f"degree of freedom ({s}); choose one")
            slots[s] = n
        elif n not in aux_names:
            known = sorted(set(SLOT) | set(ALIASES)) + aux_names
            raise LinearizationError(f"unknown state {n!r}; known: {', '.join(known)}")
    canon = {canonical(n) for n in names}
    if canon & AIR_DATA and canon & BODY_VELOCITY:
        raise LinearizationError(f"states mix air-data velocity ({sorted(canon & AIR_DATA)}) and body "
                                 f"velocity ({sorted(canon & BODY_VELOCITY)}) coordinates; use "
                                 f"V, alpha, beta or u, v, w")
    return names, axes


# ----------------------------------------------------------------------------- the map z -> x
@dataclass
class CoordinateMap:
    """The coordinate map about one trim and its inverse (coordinate values and rates)."""

    params: Params
    trim: TrimPoint
    states: list[str]
    axes: str
    velocity: str  # "air" or "body"
    pitch: str  # "theta" or "gamma"
    base: dict = field(default_factory=dict)

    def __post_init__(self):
        tp = self.trim
        f = tp.flight
        b = {k: f[k] for k in ("V", "alpha", "beta", "p", "q", "r", "phi", "theta", "psi", "north",
                               "east", "altitude")}
        b["u"], b["v"], b["w"] = (float(v) for v in tp.x[dyn.X_VEL:dyn.X_VEL + 3])
        b["gamma"] = f["gamma"]
        ca, sa = math.cos(f["alpha"]), math.sin(f["alpha"])
        b["p_s"] = f["p"] * ca + f["r"] * sa
        b["r_s"] = f["r"] * ca - f["p"] * sa
        self.base = b
        self.wind = np.asarray(self.params.env.wind_ned_ft_s, dtype=float)
        self._dgamma = None
        self.planet = self.params.env.planet_model
        if self.planet is not None:  # north, east: arc lengths from the trim's position
            lat0, h0 = f["latitude"], f["altitude"]
            rn0, rm0 = radii_of_curvature(lat0, self.planet)
            self.lat0, self.lon0 = lat0, f["longitude"]
            self.k_north, self.k_east = rm0 + h0, (rn0 + h0) * math.cos(lat0)

    # -- forward
    def internal(self, Z: np.ndarray, U: np.ndarray) -> np.ndarray:
        """Internal states for rows of coordinates Z (in ``states`` order) and inputs U."""
        n = Z.shape[0]
        one = np.ones(n, dtype=Z.dtype)
        c = {k: v * one for k, v in self.base.items()}
        aux = {}
        stab = self.axes == "stability"
        for k, name in enumerate(self.states):
            cn = canonical(name)
            if cn in SLOT:
                if stab and cn in ("p", "r"):
                    cn += "_s"
                c[cn] = Z[:, k]
            else:
                aux[self.params.state_index(name)] = Z[:, k]
        if self.velocity == "air":
            vel = {"V": c["V"], "alpha": c["alpha"], "beta": c["beta"]}
        else:
            vel = {"u": c["u"], "v": c["v"], "w": c["w"]}
        theta = c["theta"] if self.pitch == "theta" else self._theta_from_gamma(c, vel)
        coords = dict(vel)
        coords.update(phi=c["phi"], theta=theta, psi=c["psi"], north=c["north"], east=c["east"],
                      altitude=c["altitude"])
        if stab:
            alpha = c["alpha"] if self.velocity == "air" else self._alpha_body(coords)
            ca, sa = np.cos(alpha), np.sin(alpha)
            coords["p"] = c["p_s"] * ca - c["r_s"] * sa
            coords["r"] = c["p_s"] * sa + c["r_s"] * ca
        else:
            coords["p"], coords["r"] = c["p"], c["r"]
        coords["q"] = c["q"]
        if self.planet is not None:
            coords["latitude"] = self.lat0 + c["north"] / self.k_north
            coords["longitude"] = self.lon0 + c["east"] / self.k_east
        return internal_states(self.params, coords, self.trim.x, U, aux)

    def _earth_velocity_body(self, vel, phi, theta, psi):
        if self.velocity == "body":
            return np.array([vel["u"], vel["v"], vel["w"]])
        V, a, b = vel["V"], vel["alpha"], vel["beta"]
        vb = np.array([V * np.cos(a) * np.cos(b), V * np.sin(b), V * np.sin(a) * np.cos(b)])
        if np.any(self.wind):
            cbn = dcm_from_quaternion(quaternion_from_euler(phi, theta, psi))
            vb = vb + np.einsum("ijk,j->ik", cbn, self.wind)
        return vb

    def _gamma_of(self, vel, phi, theta, psi):
        vb = self._earth_velocity_body(vel, phi, theta, psi)
        cbn = dcm_from_quaternion(quaternion_from_euler(phi, theta, psi))
        vn = np.einsum("jik,jk->ik", cbn, vb)
        return atan2_array(-vn[2], np.sqrt(vn[0] ** 2 + vn[1] ** 2))

    def _theta_from_gamma(self, c, vel):
        """Pitch angle giving flight-path angle c['gamma'] (complex-safe, exact)."""
        phi, psi, gam = c["phi"], c["psi"], c["gamma"]
        # closed form for a velocity fixed in body axes: sin g = dx sin th - (dy sin ph + dz cos ph) cos th
        # (with a wind the trim pitch gives the first guess, corrected below)
        vb = self._earth_velocity_body(vel, phi, c["theta"], psi)
        vmag = np.sqrt(vb[0] ** 2 + vb[1] ** 2 + vb[2] ** 2)
        a = vb[0] / vmag
        b = (vb[1] * np.sin(phi) + vb[2] * np.cos(phi)) / vmag
        theta = atan2_array(b, a) + np.arcsin(np.sin(gam) / np.sqrt(a * a + b * b))
        if self.velocity == "air" and np.any(self.wind):
            # the wind turns with the attitude: a fixed-point correction whose fixed point is the
            # exact (complex-analytic) root; the slope only sets the convergence rate
            if self._dgamma is None:
                t0 = np.real(theta)
                rv = {k: np.real(v) for k, v in vel.items()}
                rp, rs = np.real(phi), np.real(psi)
                e = 1e-6
                self._dgamma = (self._gamma_of(rv, rp, t0 + e, rs) - self._gamma_of(rv, rp, t0 - e, rs)
                                ) / (2 * e)
            for _ in range(12):
                theta = theta - (self._gamma_of(vel, phi, theta, psi) - gam) / self._dgamma
        return theta

    def _alpha_body(self, coords):
        vb = np.array([coords["u"], coords["v"], coords["w"]])
        if np.any(self.wind):
            cbn = dcm_from_quaternion(quaternion_from_euler(coords["phi"], coords["theta"],
                                                            coords["psi"]))
            vb = vb - np.einsum("ijk,j->ik", cbn, self.wind)
        return atan2_array(vb[2], vb[0])

    # -- inverse: coordinate values and rates from (x, xdot, y)
    def coordinates(self, X, XD, Y) -> tuple[dict, dict]:
        """Values and time derivatives of every coordinate, by canonical name (axes applied)."""
        val: dict = {}
        rate: dict = {}
        u, v, w = X[:, dyn.X_VEL], X[:, dyn.X_VEL + 1], X[:, dyn.X_VEL + 2]
        ud, vd, wd = XD[:, dyn.X_VEL], XD[:, dyn.X_VEL + 1], XD[:, dyn.X_VEL + 2]
        p, q, r = X[:, dyn.X_RATE], X[:, dyn.X_RATE + 1], X[:, dyn.X_RATE + 2]
        pd, qd, rd = XD[:, dyn.X_RATE], XD[:, dyn.X_RATE + 1], XD[:, dyn.X_RATE + 2]
        for k, s in zip(("u", "v", "w"), (0, 1, 2), strict=True):
            val[k] = X[:, dyn.X_VEL + s]
            rate[k] = XD[:, dyn.X_VEL + s]
        # the attitude's frame: NED on the flat Earth; on a planet local NED, which turns at the
        # navigation rate (Earth rate + transport rate): pn, qn, rn are the body rates relative
        # to it, the ones that move the Euler angles and the body-axis view of NED vectors
        if self.planet is None:
            cbn = dcm_from_quaternion(X[:, dyn.X_QUAT:dyn.X_QUAT + 4].T)
            vn = XD[:, dyn.X_POS:dyn.X_POS + 3].T
            pn, qn, rn = p, q, r
        else:
            cbn = dcm_from_quaternion(quaternion_from_euler(Y[:, dyn.Y_PHI], Y[:, dyn.Y_THETA],
                                                            Y[:, dyn.Y_PSI]))
            vn = np.array([Y[:, dyn.Y_VN], Y[:, dyn.Y_VE], Y[:, dyn.Y_VD]])
            w_b = np.einsum("ijk,jk->ik", cbn, navigation_rate_ned(vn, Y[:, dyn.Y_LAT],
                                                                    Y[:, dyn.Y_H], self.planet))
            pn, qn, rn = p - w_b[0], q - w_b[1], r - w_b[2]
        # air-relative velocity and its rate (steady wind: d/dt wind_b = -omega x wind_b)
        if np.any(self.wind):
            wb = np.einsum("ijk,j->ik", cbn, self.wind)
        else:
            wb = np.zeros((3, X.shape[0]))
        ua, va, wa = u - wb[0], v - wb[1], w - wb[2]
        uad = ud + (qn * wb[2] - rn * wb[1])
        vad = vd + (rn * wb[0] - pn * wb[2])
        wad = wd + (pn * wb[1] - qn * wb[0])
        V = Y[:, dyn.Y_V]
        val["V"] = V
        rate["V"] = (ua * uad + va * vad + wa * wad) / V
        alpha = Y[:, dyn.Y_ALPHA]
        val["alpha"], rate["alpha"] = alpha, Y[:, dyn.Y_ADOT]
        val["beta"], rate["beta"] = Y[:, dyn.Y_BETA], Y[:, dyn.Y_BDOT]
        phi, theta = Y[:, dyn.Y_PHI], Y[:, dyn.Y_THETA]
        sf, cf, tt, ct_ = np.sin(phi), np.cos(phi), np.tan(theta), np.cos(theta)
        val["phi"], rate["phi"] = phi, pn + (qn * sf + rn * cf) * tt
        val["theta"], rate["theta"] = theta, qn * cf - rn * sf
        val["psi"], rate["psi"] = Y[:, dyn.Y_PSI], (qn * sf + rn * cf) / ct_
        # flight-path angle from the NED velocity and its rate C_nb (vdot_b + omega x v_b)
        ab = np.array([ud + qn * w - rn * v, vd + rn * u - pn * w, wd + pn * v - qn * u])
        an = np.einsum("jik,jk->ik", cbn, ab)
        vh2 = vn[0] ** 2 + vn[1] ** 2
        vh = np.sqrt(vh2)
        vhd = (vn[0] * an[0] + vn[1] * an[1]) / vh
        val["gamma"] = Y[:, dyn.Y_GAMMA]
        rate["gamma"] = (-an[2] * vh + vn[2] * vhd) / (vh2 + vn[2] ** 2)
        if self.planet is None:
            val["north"], rate["north"] = X[:, dyn.X_POS], XD[:, dyn.X_POS]
            val["east"], rate["east"] = X[:, dyn.X_POS + 1], XD[:, dyn.X_POS + 1]
            val["altitude"], rate["altitude"] = -X[:, dyn.X_POS + 2], -XD[:, dyn.X_POS + 2]
        else:  # arc lengths at the trim's radii; lat_dot = v_n / (R_M + h), ...
            lat, h = Y[:, dyn.Y_LAT], Y[:, dyn.Y_H]
            r_n, r_m = radii_of_curvature(lat, self.planet)
            val["north"] = self.k_north * (lat - self.lat0)
            rate["north"] = self.k_north * vn[0] / (r_m + h)
            dlon = Y[:, dyn.Y_LON] - self.lon0
            val["east"] = self.k_east * (dlon - 2 * np.pi * np.round(np.real(dlon) / (2 * np.pi)))
            rate["east"] = self.k_east * vn[1] / ((r_n + h) * np.cos(lat))
            val["altitude"], rate["altitude"] = h, -vn[2]
        val["q"], rate["q"] = q, qd
        if self.axes == "stability":
            ca, sa, ad = np.cos(alpha), np.sin(alpha), Y[:, dyn.Y_ADOT]
            ps = p * ca + r * sa
            rs = r * ca - p * sa
            val["p"], rate["p"] = ps, pd * ca + rd * sa + ad * rs
            val["r"], rate["r"] = rs, rd * ca - pd * sa - ad * ps
        else:
            val["p"], rate["p"] = p, pd
            val["r"], rate["r"] = r, rd
        return val, rate
