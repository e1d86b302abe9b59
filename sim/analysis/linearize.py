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
from flightsim.analysis.columns import H_STEP, evaluate_columns
from flightsim.analysis.coordinate_map import (
    ALIASES,
    BODY_VELOCITY,
    SLOT,
    UNITS,
    CoordinateMap,
    LinearizationError,
    canonical,
    resolve_states,
)
from flightsim.analysis.modes import identify_modes
from flightsim.analysis.trim import TrimPoint
from flightsim.core import dynamics as dyn
from flightsim.core.params import Params

#: the gravity the thesis (Parashar Table 4.1) uses, ft/s^2
G_PARASHAR = 32.2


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
        A named set (:data:`flightsim.analysis.coordinate_map.STATE_SETS`: ``full``,
        ``full_uvw``, ``longitudinal``, ``lateral``, ``darcy``, ``parashar``, ``hess``) or a
        list of coordinate names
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
    canon = {canonical(n) for n in names}
    velocity = "body" if canon & BODY_VELOCITY else "air"
    pitch = "gamma" if "gamma" in canon else "theta"
    cmap = CoordinateMap(params, trim_point, names, axes, velocity, pitch)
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
        cn = canonical(n)
        zdot[:, k] = rate[cn] if cn in SLOT else XD[:, params.state_index(n)]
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
        cn = canonical(n)
        units[n] = UNITS[cn] if cn in UNITS else params.states[params.state_index(n)].unit
    for n in in_names:
        units[n] = params.inputs[params.input_index(n)].unit
    for n, (kind, key) in zip(out_names, out_spec, strict=True):
        if kind == "coord":
            units[n] = UNITS[key]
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


def _state_value(cmap: CoordinateMap, name: str) -> float:
    cn = canonical(name)
    if cn in SLOT:
        if cmap.axes == "stability" and cn in ("p", "r"):
            cn += "_s"
        return cmap.base[cn]
    return float(cmap.trim.x[cmap.params.state_index(name)])


def _output_spec(params: Params, states: list[str], outputs: list[str]) -> list[tuple[str, object]]:
    """How to read each output: a coordinate, an internal state, or a dynamics output."""
    sensor_signal = {n: s.signal for n, s in params.aircraft.sensors.items()}
    spec = []
    for n in outputs:
        cn = canonical(n)
        if cn in SLOT:
            spec.append(("coord", cn))
        elif n in params.state_indices and params.state_indices[n] >= dyn.N_RIGID:
            spec.append(("state", params.state_indices[n]))
        elif n in sensor_signal and f"sens_{n}" in params.state_indices and f"sens_{n}" not in states:
            # without its transducer state a sensor reads its signal directly
            spec.append(("output", params.output_index(sensor_signal[n])))
        elif n in params.output_indices:
            spec.append(("output", params.output_indices[n]))
        else:
            known = sorted(set(SLOT) | set(ALIASES)) + params.output_names
            raise LinearizationError(f"unknown output {n!r}; known: {', '.join(known)}")
    return spec


# ----------------------------------------------------------------------------- thesis forms
def _apply_thesis(tp: TrimPoint, names, axes, inputs, outputs, A, B, C, D):
    if tp.params.env.planet_model is not None:
        raise LinearizationError(f"thesis approximations are of the flat Earth; this trim is on "
                                 f"planet {tp.params.env.planet_name!r}")
    canon = [canonical(n) for n in names]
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
    k = {canonical(n): i for i, n in enumerate(names)}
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
    k = {canonical(n): i for i, n in enumerate(names)}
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
