"""The one declaration of the kernel's layouts: parameters, states, outputs and packed tables.

Every index the compiled kernel uses (``P_*``, ``X_*``, ``Y_*``, ``A_*``, ``E_*``, ``S_*``,
``T_*`` in :mod:`flightsim.core.dynamics`) is derived from the tables here, and so are the named
signal tables of :class:`flightsim.core.params.Params` (the per-aircraft states, inputs and
outputs follow these rigid-body and base rows: actuators, engines, sensors).
"""

from __future__ import annotations

# compiled into the kernels
from dataclasses import dataclass


@dataclass(frozen=True)
class Signal:
    """A named signal: a state, input or output.

    Attributes
    ----------
    name : str
    unit : str
    frame : str
        ``b`` body, ``n`` local NED, ``s`` stability, ``w`` wind, ``-`` none.
    description : str
    """

    name: str
    unit: str
    frame: str
    description: str


def offsets(fields: tuple[tuple[str, int, str], ...]) -> dict[str, int]:
    """First index of each ``(name, size, description)`` field laid end to end, plus ``"size"``."""
    out, k = {}, 0
    for name, size, _ in fields:
        out[name] = k
        k += size
    out["size"] = k
    return out


#: the scalar parameter vector ``pf``: (name, entries, meaning)
PARAMETERS = (
    ("mass", 1, "mass, slug"),
    ("S", 1, "reference area, ft^2"),
    ("b", 1, "span, ft"),
    ("cbar", 1, "mean aerodynamic chord, ft"),
    ("r_ref", 3, "aero reference point minus CG, body axes, ft"),
    ("J", 9, "inertia tensor, row-major, slug ft^2"),
    ("J_inv", 9, "its inverse"),
    ("g", 1, "gravity on the flat Earth, ft/s^2"),
    ("wind", 3, "steady wind, NED, ft/s (velocity of the air mass)"),
    ("axes", 1, "aerodynamic axes: 0 stability, 1 wind, 2 body"),
    ("has_polar", 1, "1 when a drag polar adds to CD"),
    ("cd0", 1, "polar: CD at CL_min"),
    ("k", 1, "polar: induced-drag factor"),
    ("cl_min", 1, "polar: CL of least drag"),
    ("planet", 1, "0 flat non-rotating; 1 round or ellipsoidal, rotating (ECEF state)"),
    ("c_alphadot", 6, "coefficient per unit alphadot_hat (linear terms)"),
    ("c_betadot", 6, "coefficient per unit betadot_hat"),
    ("g0", 1, "standard gravity for load factors, ft/s^2"),
    ("rho_sl", 1, "sea-level density, slug/ft^3"),
    ("omega", 1, "planet rotation rate, rad/s (about ECEF z)"),
    ("gm", 1, "gravitational parameter, ft^3/s^2"),
    ("j2", 1, "second zonal harmonic"),
    ("r_e", 1, "equatorial radius, ft"),
    ("e2", 1, "first eccentricity squared (0: sphere)"),
    ("wind_grad", 3, "d(wind NED)/d(altitude), (ft/s)/ft"),
    ("has_shear", 1, "1 when the wind gradient is not zero"),
    ("vmin_hat", 1, "airspeed floor (ft/s) of the rate normalisations p_hat, q_hat, r_hat"),
    ("f_ext", 6, "external force (lbf) and moment about the CG (ft lbf), body axes"),
    ("need_angles", 1, "1 when a sensor reads phi, theta, psi or gamma (the inner RK stages compute "
                       "them then)"),
)

#: the thirteen rigid-body states on the flat Earth (NED position)
RIGID_STATES = (
    Signal("north", "ft", "n", "position north of the origin"),
    Signal("east", "ft", "n", "position east of the origin"),
    Signal("down", "ft", "n", "position below sea level (altitude = -down)"),
    Signal("u", "ft/s", "b", "Earth-relative velocity, body x"),
    Signal("v", "ft/s", "b", "Earth-relative velocity, body y"),
    Signal("w", "ft/s", "b", "Earth-relative velocity, body z"),
    Signal("q0", "1", "n->b", "attitude quaternion, scalar part"),
    Signal("q1", "1", "n->b", "attitude quaternion, x"),
    Signal("q2", "1", "n->b", "attitude quaternion, y"),
    Signal("q3", "1", "n->b", "attitude quaternion, z"),
    Signal("p", "rad/s", "b", "roll rate"),
    Signal("q", "rad/s", "b", "pitch rate"),
    Signal("r", "rad/s", "b", "yaw rate"),
)
#: the same slots on a planet (ECEF position, ECEF-to-body quaternion, inertial rates)
PLANET_RIGID_STATES = (
    Signal("x_ecef", "ft", "e", "position, Earth-centred Earth-fixed x (latitude 0, longitude 0)"),
    Signal("y_ecef", "ft", "e", "position, Earth-centred Earth-fixed y (latitude 0, longitude 90 E)"),
    Signal("z_ecef", "ft", "e", "position, Earth-centred Earth-fixed z (North Pole)"),
    Signal("u", "ft/s", "b", "Earth-relative velocity, body x"),
    Signal("v", "ft/s", "b", "Earth-relative velocity, body y"),
    Signal("w", "ft/s", "b", "Earth-relative velocity, body z"),
    Signal("q0", "1", "e->b", "attitude quaternion ECEF to body, scalar part"),
    Signal("q1", "1", "e->b", "attitude quaternion ECEF to body, x"),
    Signal("q2", "1", "e->b", "attitude quaternion ECEF to body, y"),
    Signal("q3", "1", "e->b", "attitude quaternion ECEF to body, z"),
    Signal("p", "rad/s", "b", "roll rate relative to inertial space"),
    Signal("q", "rad/s", "b", "pitch rate relative to inertial space"),
    Signal("r", "rad/s", "b", "yaw rate relative to inertial space"),
)

#: the outputs every aircraft has, in vector order (then one deflection per control, then one
#: reading per sensor); C0..C5 are named after the aircraft's aerodynamic axes
OUTPUT_BASE = (
    ("V", "ft/s", "true airspeed"),
    ("alpha", "rad", "angle of attack"),
    ("beta", "rad", "sideslip angle"),
    ("qbar", "psf", "dynamic pressure"),
    ("mach", "1", "Mach number"),
    ("h", "ft", "altitude above sea level"),
    ("phi", "rad", "roll angle"),
    ("theta", "rad", "pitch angle"),
    ("psi", "rad", "heading angle"),
    ("gamma", "rad", "flight-path angle (Earth-relative)"),
    ("p", "rad/s", "roll rate, body"),
    ("q", "rad/s", "pitch rate, body"),
    ("r", "rad/s", "yaw rate, body"),
    ("alphadot", "rad/s", "rate of angle of attack"),
    ("betadot", "rad/s", "rate of sideslip"),
    ("ax", "ft/s^2", "specific force at the CG, body x"),
    ("ay", "ft/s^2", "specific force at the CG, body y"),
    ("az", "ft/s^2", "specific force at the CG, body z"),
    ("nz", "1", "normal load factor, -az/g0"),
    ("Fx", "lbf", "aero + thrust force, body x"),
    ("Fy", "lbf", "aero + thrust force, body y"),
    ("Fz", "lbf", "aero + thrust force, body z"),
    ("L", "ft*lbf", "aero + thrust moment about the CG, body x"),
    ("M", "ft*lbf", "aero + thrust moment about the CG, body y"),
    ("N", "ft*lbf", "aero + thrust moment about the CG, body z"),
    ("thrust", "lbf", "total thrust"),
    ("C0", "1", "first aero coefficient (CD or CX)"),
    ("C1", "1", "CY"),
    ("C2", "1", "CL or CZ"),
    ("C3", "1", "Cl"),
    ("C4", "1", "Cm"),
    ("C5", "1", "Cn"),
    ("rho", "slug/ft^3", "air density"),
    ("a_sound", "ft/s", "speed of sound"),
    ("p_hat", "1", "p b / 2V (stability-axis p unless body axes)"),
    ("q_hat", "1", "q cbar / 2V"),
    ("r_hat", "1", "r b / 2V (stability-axis r unless body axes)"),
    ("V_ground", "ft/s", "Earth-relative speed"),
    ("chi", "rad", "track angle"),
    ("lat", "rad", "geodetic latitude (0 on the flat Earth)"),
    ("lon", "rad", "longitude (0 on the flat Earth)"),
    ("v_north", "ft/s", "Earth-relative velocity, local north"),
    ("v_east", "ft/s", "Earth-relative velocity, local east"),
    ("v_down", "ft/s", "Earth-relative velocity, local down"),
    ("g_local", "ft/s^2", "magnitude of the gravitation at the CG"),
    ("temperature", "degR", "ambient temperature"),
    ("pressure", "psf", "ambient pressure"),
    ("p_e", "rad/s", "roll rate relative to the Earth, body"),
    ("q_e", "rad/s", "pitch rate relative to the Earth, body"),
    ("r_e", "rad/s", "yaw rate relative to the Earth, body"),
)

#: columns of the packed tables: one row per control (``act``), engine (``eng``), sensor
#: (``sen``) and aerodynamic table (``tabi``, int64)
ACTUATOR_COLUMNS = (
    ("type", 1, "0 none, 1 first order, 2 second order"),
    ("tau", 1, "time constant, s"),
    ("wn", 1, "natural frequency, rad/s"),
    ("zeta", 1, "damping ratio"),
    ("rate", 1, "rate limit, per s"),
    ("min", 1, "lower position limit"),
    ("max", 1, "upper position limit"),
    ("state", 1, "index of its first state"),
)
ENGINE_COLUMNS = (
    ("ctrl", 1, "index of its throttle control"),
    ("tau", 1, "lag time constant, s (0: none)"),
    ("idle", 1, "thrust at zero throttle, lbf"),
    ("per", 1, "thrust per unit throttle, lbf"),
    ("dexp", 1, "density exponent"),
    ("mach", 1, "thrust change per unit Mach"),
    ("dir", 3, "thrust direction, body axes"),
    ("pos", 3, "thrust point minus CG, body axes, ft"),
    ("state", 1, "index of its lag state"),
)
SENSOR_COLUMNS = (
    ("signal", 1, "output index it reads"),
    ("tau", 1, "transducer time constant, s (0: none)"),
    ("state", 1, "index of its transducer state"),
)
TABLE_COLUMNS = (
    ("coef", 1, "coefficient row (0..5)"),
    ("ndim", 1, "1 or 2 inputs"),
    ("in0", 1, "variable of the first input"),
    ("in1", 1, "variable of the second input"),
    ("mult", 1, "multiplier variable (or a code)"),
    ("n0", 1, "breakpoints of the first input"),
    ("n1", 1, "breakpoints of the second input"),
    ("off0", 1, "offset of the first breakpoints in tabf"),
    ("off1", 1, "offset of the second breakpoints in tabf"),
    ("offv", 1, "offset of the values in tabf"),
)

#: name -> index, from the tables above
P = offsets(PARAMETERS)
X = {s.name: i for i, s in enumerate(RIGID_STATES)}
Y = {name: i for i, (name, _, _) in enumerate(OUTPUT_BASE)}
A = offsets(ACTUATOR_COLUMNS)
E = offsets(ENGINE_COLUMNS)
S = offsets(SENSOR_COLUMNS)
T = offsets(TABLE_COLUMNS)
