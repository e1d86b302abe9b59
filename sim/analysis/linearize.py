"""Linearization about a trim point: named A, B, C, D from exact derivatives.

The linear model is the Jacobian of the one dynamics function, taken in the
flight-mechanics coordinates people use rather than in the internal state
(position, body velocity, quaternion, body rates):

    z --(coordinate map)--> x --(dynamics)--> (xdot, y) --(coordinate rates)--> zdot

The coordinate map (air data or body velocity, Euler angles, rates in body or
stability axes -> internal state) is built from :mod:`flightsim.core.state`'s
complex-safe pieces; the coordinate rates (``Vdot``, ``alphadot``, Euler-angle
rates, ``gammadot``, stability-axis rate derivatives) are exact functions of
``(x, xdot, y)``. Differentiating the whole composition by complex step (step
``1e-30 j``, one column per state and per input, all evaluated in one compiled
loop) applies the chain rule exactly, including the terms that do not vanish
when the trim is not an equilibrium of every coordinate (a turn, a descent).

Coordinates
-----------
A state set holds at most one name from each slot:

========  ====================  =================================================
slot      names                 meaning
========  ====================  =================================================
speed     ``V`` (``v_p``), ``u``  true airspeed / body x velocity (ft/s)
normal    ``alpha``, ``w``      angle of attack (rad) / body z velocity (ft/s)
side      ``beta``, ``v``       sideslip (rad) / body y velocity (ft/s)
rates     ``p``, ``q``, ``r``   rad/s, body axes or stability axes (``axes``)
attitude  ``phi``, ``psi``      3-2-1 Euler angles of the body (rad)
pitch     ``theta``,            pitch angle / flight-path angle (rad); with
          ``gamma``             ``gamma`` the pitch follows from it
          (``theta_w``)
position  ``north``, ``east``,  ft
          ``altitude``
========  ====================  =================================================

On a planet (:mod:`flightsim.core.earth`; the trim's definition is in
:mod:`flightsim.analysis.trim`) the same names mean: Euler angles relative to local NED
(``psi`` the true heading), ``p, q, r`` the state's body rates, relative to inertial space
(what a gyro measures; at the trim they hold the rotation of local NED), ``altitude`` the
geodetic altitude, and ``north``, ``east`` the arc lengths from the trim's position along the
meridian and the parallel at the trim's radii of curvature, ``(R_M + h)(lat - lat0)`` and
``(R_N + h) cos(lat0) (lon - lon0)``. The Euler-angle, flight-path and wind rates use the body
rates relative to local NED (the state's rates minus the Earth rate and the transport rate at
the perturbed state), so the model holds the Earth's rotation, the transport rate and the
gravity gradient exactly; as the radius grows and the rotation stops it tends to the
flat-Earth model.

The velocity is either air data (``V, alpha, beta``) or body components
(``u, v, w``), not a mix. A subset means the other coordinates are held at
their trim values: the model is the truncation of the full one (rows and
columns of the other states removed), not a residualization.
Actuator, engine and sensor states (``act_*``, ``eng_*``, ``sens_*``) are
included on request; without them an input is the effector position itself
(the actuator and engine states follow it exactly) and a sensor output is
the signal it measures.

Outputs are chosen by name: any coordinate above (in the model's axes), any
output of the dynamics function (``nz``, ``ay``, ``qbar``, ``CL``...), or a
sensor reading.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control as ct
import numpy as np
from flightsim.analysis.modes import identify_modes
from flightsim.analysis.trim import H_STEP, TrimPoint, evaluate_columns, internal_states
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
_SLOT = {"V": "speed", "u": "speed", "alpha": "normal", "w": "normal", "beta": "side", "v": "side",
         "p": "p", "q": "q", "r": "r", "phi": "phi", "theta": "pitch", "gamma": "pitch", "psi": "psi",
         "north": "north", "east": "east", "altitude": "altitude"}
_UNITS = {"V": "ft/s", "u": "ft/s", "v": "ft/s", "w": "ft/s", "alpha": "rad", "beta": "rad",
          "p": "rad/s", "q": "rad/s", "r": "rad/s", "phi": "rad", "theta": "rad", "gamma": "rad",
          "psi": "rad", "north": "ft", "east": "ft", "altitude": "ft"}
_AIR = {"V", "alpha", "beta"}
_BODY_VEL = {"u", "v", "w"}
#: the gravity the thesis (Parashar Table 4.1) uses, ft/s^2
G_PARASHAR = 32.2


class LinearizationError(ValueError):
    """A linearization request that cannot be honoured (unknown name, invalid coordinates...)."""


def _canonical(name: str) -> str:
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
        c = _canonical(n)
        if c in _SLOT:
            s = _SLOT[c]
            if s in slots:
                raise LinearizationError(f"states {slots[s]!r} and {n!r} are two coordinates for one "
                                         f"degree of freedom ({s}); choose one")
            slots[s] = n
        elif n not in aux_names:
            known = sorted(set(_SLOT) | set(ALIASES)) + aux_names
            raise LinearizationError(f"unknown state {n!r}; known: {', '.join(known)}")
    canon = {_canonical(n) for n in names}
    if canon & _AIR and canon & _BODY_VEL:
        raise LinearizationError(f"states mix air-data velocity ({sorted(canon & _AIR)}) and body "
                                 f"velocity ({sorted(canon & _BODY_VEL)}) coordinates; use "
                                 f"V, alpha, beta or u, v, w")
    return names, axes


# ----------------------------------------------------------------------------- the map z -> x
@dataclass
class _Map:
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
            cn = _canonical(name)
            if cn in _SLOT:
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


# ----------------------------------------------------------------------------- the result
@dataclass
class LinearModel:
    """A linear model about a trim point.

    Attributes
    ----------
    sys : control.StateSpace
        With named states, inputs and outputs.
    trim : TrimPoint
    axes : str
        ``"body"`` or ``"stability"`` (the frame of the rate states p, r).
    units : dict of str to str
        Unit of every state, input and output.
    approximations : list of str
        The source document's approximations applied (empty: exact).
    """

    sys: ct.StateSpace
    trim: TrimPoint
    axes: str
    units: dict
    approximations: list = field(default_factory=list)

    @property
    def A(self) -> np.ndarray:
        """State matrix."""
        return np.asarray(self.sys.A)

    @property
    def B(self) -> np.ndarray:
        """Input matrix."""
        return np.asarray(self.sys.B)

    @property
    def C(self) -> np.ndarray:
        """Output matrix."""
        return np.asarray(self.sys.C)

    @property
    def D(self) -> np.ndarray:
        """Feedthrough matrix."""
        return np.asarray(self.sys.D)

    @property
    def states(self) -> list[str]:
        """State names."""
        return list(self.sys.state_labels)

    @property
    def inputs(self) -> list[str]:
        """Input names."""
        return list(self.sys.input_labels)

    @property
    def outputs(self) -> list[str]:
        """Output names."""
        return list(self.sys.output_labels)

    def modes(self):
        """The dynamic modes (short period, phugoid, Dutch roll, roll, spiral, ...).

        Returns
        -------
        list of flightsim.analysis.modes.Mode
        """
        return identify_modes(self)

    def to_dict(self) -> dict:
        """Plain data, also a valid plant file (:func:`flightsim.autopilots.plant.plant_from_dict`)."""
        return {
            "A": self.A.tolist(),
            "B": self.B.tolist(),
            "C": self.C.tolist(),
            "D": self.D.tolist(),
            "states": self.states,
            "inputs": self.inputs,
            "outputs": self.outputs,
            "axes": self.axes,
            "units": dict(self.units),
            "approximations": list(self.approximations),
            "trim": self.trim.to_dict(),
            "modes": [m.to_dict() for m in self.modes()],
        }


# ----------------------------------------------------------------------------- linearize
def linearize(
    trim_point: TrimPoint,
    states: str | list[str] = "full",
    inputs: list[str] | None = None,
    outputs: list[str] | None = None,
    axes: str | None = None,
    with_actuators: bool = False,
    thesis_approximations: bool = False,
) -> LinearModel:
    """Linearize the nonlinear model about a trim point.

    Parameters
    ----------
    trim_point : TrimPoint
    states : str or list of str
        A named set (:data:`STATE_SETS`: ``full``, ``full_uvw``, ``longitudinal``,
        ``lateral``, ``darcy``, ``parashar``, ``hess``) or a list of coordinate names
        (see the module docstring), possibly with ``act_*``, ``eng_*``, ``sens_*``.
    inputs : list of str, optional
        Controls by name (default: all). Without their actuator states an input is
        the effector position; with them, the command.
    outputs : list of str, optional
        Output names (default: the states).
    axes : str, optional
        ``"body"`` or ``"stability"`` for the rate states p, r (default: the named
        set's, else body).
    with_actuators : bool
        Add every actuator, engine and sensor state (servo and transducer dynamics).
    thesis_approximations : bool
        Apply the source document's approximations to the exact model: for the
        ``parashar`` form the small-angle lateral model of Parashar eqs 2.43-2.48
        (see :func:`parashar_approximations`), for the ``darcy`` form the X force of
        Darcy & Forbes eq I-4 (see :func:`darcy_approximations`).

    Returns
    -------
    LinearModel

    Raises
    ------
    LinearizationError
        Unknown or invalid state, input or output names.
    """
    params = trim_point.params
    names, axes = resolve_states(params, states, axes, with_actuators)
    in_names = list(params.input_names) if inputs is None else list(inputs)
    for n in in_names:
        if n not in params.input_indices:
            raise LinearizationError(f"unknown input {n!r}; known: {', '.join(params.input_names)}")
    if len(set(in_names)) != len(in_names):
        raise LinearizationError(f"input names repeated: {in_names}")
    out_names = list(names) if outputs is None else list(outputs)
    canon = {_canonical(n) for n in names}
    velocity = "body" if canon & _BODY_VEL else "air"
    pitch = "gamma" if "gamma" in canon else "theta"
    cmap = _Map(params, trim_point, names, axes, velocity, pitch)
    out_spec = _output_spec(params, names, out_names)

    nz, nu = len(names), len(in_names)
    z0 = np.array([_state_value(cmap, n) for n in names])
    u_idx = [params.input_index(n) for n in in_names]
    ncol = nz + nu
    Z = np.tile(z0.astype(complex), (ncol, 1))
    Z[np.arange(nz), np.arange(nz)] += 1j * H_STEP
    U = np.tile(trim_point.u.astype(complex), (ncol, 1))
    U[nz + np.arange(nu), u_idx] += 1j * H_STEP
    X = cmap.internal(Z, U)
    XD, Y = evaluate_columns(params, X, U)
    val, rate = cmap.coordinates(X, XD, Y)
    zdot = np.empty((ncol, nz), dtype=complex)
    for k, n in enumerate(names):
        cn = _canonical(n)
        zdot[:, k] = rate[cn] if cn in _SLOT else XD[:, params.state_index(n)]
    yv = np.empty((ncol, len(out_names)), dtype=complex)
    for k, (kind, key) in enumerate(out_spec):
        if kind == "coord":
            yv[:, k] = val[key]
        elif kind == "state":
            yv[:, k] = X[:, key]
        else:
            yv[:, k] = Y[:, key]
    J = zdot.imag / H_STEP
    G = yv.imag / H_STEP
    A = J[:nz].T.copy()
    B = J[nz:].T.copy()
    C = G[:nz].T.copy()
    D = G[nz:].T.copy()

    A, B, C, D = (_clean(M) for M in (A, B, C, D))
    approximations: list[str] = []
    if thesis_approximations:
        A, B, C, D, approximations = _apply_thesis(trim_point, names, axes, in_names, out_names,
                                                   A, B, C, D)
    units = {}
    for n in names:
        cn = _canonical(n)
        units[n] = _UNITS[cn] if cn in _UNITS else params.states[params.state_index(n)].unit
    for n in in_names:
        units[n] = params.inputs[params.input_index(n)].unit
    for n, (kind, key) in zip(out_names, out_spec, strict=True):
        if kind == "coord":
            units[n] = _UNITS[key]
        elif kind == "state":
            units[n] = params.states[key].unit
        else:
            units[n] = params.outputs[key].unit
    sys = ct.ss(A, B, C, D, states=names, inputs=in_names, outputs=out_names)
    return LinearModel(sys=sys, trim=trim_point, axes=axes, units=units,
                       approximations=approximations)


def _clean(M: np.ndarray) -> np.ndarray:
    """Set to zero the entries below 1e-14 of the matrix's largest: round-off of structural
    zeros (left in, values like 1e-42 wreck the eigenvalue solvers' balancing)."""
    if M.size == 0:
        return M
    big = np.max(np.abs(M))
    M[np.abs(M) < 1e-14 * big] = 0.0
    return M


def _state_value(cmap: _Map, name: str) -> float:
    cn = _canonical(name)
    if cn in _SLOT:
        if cmap.axes == "stability" and cn in ("p", "r"):
            cn += "_s"
        return cmap.base[cn]
    return float(cmap.trim.x[cmap.params.state_index(name)])


def _output_spec(params: Params, states: list[str], outputs: list[str]) -> list[tuple[str, object]]:
    """How to read each output: a coordinate, an internal state, or a dynamics output."""
    sensor_signal = {n: s.signal for n, s in params.aircraft.sensors.items()}
    spec = []
    for n in outputs:
        cn = _canonical(n)
        if cn in _SLOT:
            spec.append(("coord", cn))
        elif n in params.state_indices and params.state_indices[n] >= dyn.N_RIGID:
            spec.append(("state", params.state_indices[n]))
        elif n in sensor_signal and f"sens_{n}" in params.state_indices and f"sens_{n}" not in states:
            # without its transducer state a sensor reads its signal directly
            spec.append(("output", params.output_index(sensor_signal[n])))
        elif n in params.output_indices:
            spec.append(("output", params.output_indices[n]))
        else:
            known = sorted(set(_SLOT) | set(ALIASES)) + params.output_names
            raise LinearizationError(f"unknown output {n!r}; known: {', '.join(known)}")
    return spec


# ----------------------------------------------------------------------------- thesis forms
def _apply_thesis(tp: TrimPoint, names, axes, inputs, outputs, A, B, C, D):
    if tp.params.env.planet_model is not None:
        raise LinearizationError(f"thesis approximations are of the flat Earth; this trim is on "
                                 f"planet {tp.params.env.planet_name!r}")
    canon = [_canonical(n) for n in names]
    if sorted(canon) == sorted(["beta", "phi", "p", "r"]) and axes == "stability":
        A, B = parashar_approximations(tp, names, A, B)
        return A, B, C, D, ["parashar"]
    if sorted(canon) == sorted(["V", "alpha", "gamma", "q"]):
        A, B = darcy_approximations(tp, names, inputs, A, B)
        return A, B, C, D, ["darcy"]
    raise LinearizationError("thesis approximations are defined for the 'parashar' states (beta, phi, "
                             "p, r in stability axes) and the 'darcy' states (v_p, alpha, theta_w, "
                             f"q); got {names} in {axes} axes")


def _require_wings_level(tp: TrimPoint, form: str) -> None:
    f = tp.flight
    if abs(f["turn_rate"]) > 1e-12 or abs(f["phi"]) > 1e-9 or abs(f["beta"]) > 1e-9 or \
            max(abs(f["p"]), abs(f["q"]), abs(f["r"])) > 1e-12:
        raise LinearizationError(f"the {form} approximations are for a straight, wings-level, "
                                 f"unyawed trim; this trim has phi = {f['phi']:.3g}, beta = "
                                 f"{f['beta']:.3g}, turn rate = {f['turn_rate']:.3g} rad/s")


def parashar_approximations(tp: TrimPoint, names: list[str], A: np.ndarray, B: np.ndarray
                            ) -> tuple[np.ndarray, np.ndarray]:
    """Parashar's small-angle lateral model (seed 002, eqs 2.42-2.48) from the exact one.

    Starting from the exact stability-axis model in (beta, phi, p, r), the thesis's
    approximations are applied, each to the entries it touches:

    1. the gravity term of the sideslip equation is ``g / U1`` with g = 32.2 ft/s^2
       (Table 4.1) and ``cos(Theta1) = 1`` (exact: ``g cos(theta1) / V``);
    2. the sideslip equation keeps the body-axis ``w p`` term, ``sin(alpha1) p``,
       with ``sin(alpha1) = alpha1`` (the footnote to A[0, 2]; exact in stability
       axes: 0);
    3. ``phi_dot = p`` (``cos(alpha1) = 1``, ``Theta1 = 0``; exact:
       ``p / cos(alpha1)`` when theta1 = alpha1);
    4. the rolling and yawing equations divide the stability-axis moments by the
       stability-axis Ixx and Izz, dropping the product of inertia.

    The aerodynamic entries (side force, rolling and yawing moments) stay exact.
    """
    _require_wings_level(tp, "Parashar")
    k = {_canonical(n): i for i, n in enumerate(names)}
    ib, iphi, ip, ir = k["beta"], k["phi"], k["p"], k["r"]
    A = A.copy()
    B = B.copy()
    alpha1 = tp.flight["alpha"]
    U1 = tp.flight["V"]
    A[ib, iphi] = G_PARASHAR / U1
    A[ib, ip] += alpha1
    A[iphi, :] = 0.0
    A[iphi, ip] = 1.0
    B[iphi, :] = 0.0
    J = np.asarray(tp.params.aircraft.inertia, dtype=float)
    ca, sa = math.cos(alpha1), math.sin(alpha1)
    R = np.array([[ca, 0.0, sa], [0.0, 1.0, 0.0], [-sa, 0.0, ca]])  # body -> stability
    Js = R @ J @ R.T
    if abs(Js[0, 1]) > 1e-9 * Js[0, 0] or abs(Js[1, 2]) > 1e-9 * Js[2, 2]:
        raise LinearizationError("Parashar's lateral form needs a symmetric aircraft (Ixy = Iyz = 0)")
    J2 = Js[np.ix_([0, 2], [0, 2])]
    rows = [ip, ir]
    moments_A = J2 @ A[rows, :]  # stability-axis moment derivatives (omega = 0 at the trim)
    moments_B = J2 @ B[rows, :]
    A[rows, :] = moments_A / np.diag(J2)[:, None]
    B[rows, :] = moments_B / np.diag(J2)[:, None]
    return A, B


def darcy_approximations(tp: TrimPoint, names: list[str], inputs: list[str], A: np.ndarray,
                         B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Darcy & Forbes's longitudinal equations (seed 000, eqs I-4, I-9) from the exact model.

    In (v_p, alpha, theta_w, q), the document's X force (eq I-4) depends on the
    airspeed and the angle of attack only: its pitch-rate and surface derivatives
    (here the drag polar's C_D_q and C_D_delta_e) are dropped from the airspeed
    equation, and its gravity term is ``g theta_w`` (b13 = 1, ``cos(theta_w1) = 1``).
    Everything else stays exact; the document's Z equation also omits C_L_alphadot,
    which this model keeps (it changes the alpha row by under 0.2 % for the F-86).
    """
    _require_wings_level(tp, "Darcy & Forbes")
    k = {_canonical(n): i for i, n in enumerate(names)}
    iV, iq, ig = k["V"], k["q"], k["gamma"]
    A = A.copy()
    B = B.copy()
    A[iV, iq] = 0.0
    A[iV, ig] = -tp.params.env.g_ft_s2
    ac = tp.params.aircraft
    for j, n in enumerate(inputs):
        if ac.controls[n].kind == "surface":
            B[iV, j] = 0.0
    return A, B
