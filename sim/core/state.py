"""Building a state vector from flight-mechanics quantities, and reading them back.

The integrated state is Cartesian (NED position, body velocity, quaternion,
body rates on the flat Earth; ECEF position, body velocity, ECEF-to-body quaternion and
inertial body rates on a planet), which has no Euler-angle or longitude singularity; these
helpers convert to and from the quantities people specify (V, alpha, beta, phi, theta, psi,
latitude, longitude, ...). All functions accept complex arguments so that linearization can
use complex-step differentiation through them.
"""

from __future__ import annotations

import numpy as np
from flightsim.core import dynamics as dyn
from flightsim.core.earth import ecef_kernel, transport_rate_ned
from flightsim.core.params import Params, evaluate


def quaternion_from_euler(phi, theta, psi) -> np.ndarray:
    """Scalar-first quaternion (NED to body) from 3-2-1 Euler angles in rad."""
    cf, sf = np.cos(phi / 2), np.sin(phi / 2)
    ct, st = np.cos(theta / 2), np.sin(theta / 2)
    cp, sp = np.cos(psi / 2), np.sin(psi / 2)
    return np.array([
        cf * ct * cp + sf * st * sp,
        sf * ct * cp - cf * st * sp,
        cf * st * cp + sf * ct * sp,
        cf * ct * sp - sf * st * cp,
    ])


def quaternion_multiply(a, b) -> np.ndarray:
    """Hamilton product a b of scalar-first quaternions.

    With this module's convention (a quaternion q stands for the direction-cosine matrix
    :func:`dcm_from_quaternion`), ``C(a b) = C(b) C(a)``: ``a`` is the first rotation.
    """
    a0, a1, a2, a3 = a
    b0, b1, b2, b3 = b
    return np.array([
        a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
        a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
        a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
        a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0,
    ])


def quaternion_ecef_to_ned(latitude, longitude) -> np.ndarray:
    """Scalar-first quaternion of C_ne (ECEF to local NED) at a geodetic latitude and longitude (rad)."""
    qz = quaternion_from_euler(0.0, 0.0, longitude)
    qy = quaternion_from_euler(0.0, -(latitude + 0.5 * np.pi), 0.0)
    return quaternion_multiply(qz, qy)


def dcm_from_quaternion(q) -> np.ndarray:
    """C_bn (NED to body) from a scalar-first quaternion."""
    q0, q1, q2, q3 = q
    return np.array([
        [q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3, 2 * (q1 * q2 + q0 * q3), 2 * (q1 * q3 - q0 * q2)],
        [2 * (q1 * q2 - q0 * q3), q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3, 2 * (q2 * q3 + q0 * q1)],
        [2 * (q1 * q3 + q0 * q2), 2 * (q2 * q3 - q0 * q1), q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3],
    ])


def euler_from_quaternion(q) -> tuple[float, float, float]:
    """3-2-1 Euler angles (phi, theta, psi) in rad from a scalar-first quaternion."""
    c = dcm_from_quaternion(np.asarray(q, dtype=float))
    phi = np.arctan2(c[1, 2], c[2, 2])
    theta = -np.arcsin(np.clip(c[0, 2], -1.0, 1.0))
    psi = np.arctan2(c[0, 1], c[0, 0])
    return float(phi), float(theta), float(psi)


def body_velocity(V, alpha, beta) -> np.ndarray:
    """Body-axis velocity (u, v, w) from airspeed, angle of attack and sideslip."""
    return np.array([V * np.cos(alpha) * np.cos(beta), V * np.sin(beta),
                     V * np.sin(alpha) * np.cos(beta)])


def make_state(
    params: Params,
    V: float,
    altitude: float = 0.0,
    alpha: float = 0.0,
    beta: float = 0.0,
    phi: float = 0.0,
    theta: float | None = None,
    psi: float = 0.0,
    p: float = 0.0,
    q: float = 0.0,
    r: float = 0.0,
    north: float = 0.0,
    east: float = 0.0,
    controls: dict[str, float] | np.ndarray | None = None,
    latitude: float = 0.0,
    longitude: float = 0.0,
) -> np.ndarray:
    """A full state vector from flight-mechanics quantities.

    Parameters
    ----------
    params : Params
        The packed aircraft (its state table gives the layout).
    V : float
        True airspeed, ft/s (air-relative; the wind of ``params.env`` is added).
    altitude : float
        ft above sea level.
    alpha, beta, phi, theta, psi : float
        rad. ``theta`` defaults to ``alpha`` (level flight path with no wind).
    p, q, r : float
        Body rates, rad/s: the state's (relative to inertial space on a planet).
    north, east : float
        ft, on the flat Earth (must be 0 on a planet).
    controls : dict or ndarray, optional
        Effector positions (internal units); actuator and engine states start
        there, in equilibrium. Sensor states start at their signal's value.
    latitude, longitude : float
        Geodetic position, rad, on a planet (must be 0 on the flat Earth). The
        Euler angles are then relative to local NED.

    Returns
    -------
    numpy.ndarray
    """
    if theta is None:
        theta = alpha
    dtype = np.result_type(V, altitude, alpha, beta, phi, theta, psi, p, q, r, latitude,
                           longitude, np.float64)
    x = np.zeros(params.nx, dtype=dtype)
    qv = quaternion_from_euler(phi, theta, psi)
    c_bn = dcm_from_quaternion(qv)
    env = params.env
    wind_n = (np.asarray(env.wind_ned_ft_s, dtype=float)
              + np.asarray(env.wind_shear_ned_1_s, dtype=float) * altitude)
    x[dyn.X_VEL:dyn.X_VEL + 3] = body_velocity(V, alpha, beta) + c_bn @ wind_n
    x[dyn.X_RATE:dyn.X_RATE + 3] = [p, q, r]
    _place(params, x, qv, altitude, north, east, latitude, longitude)
    u = controls_vector(params, controls, dtype)
    set_auxiliary_states(params, x, u)
    return x


def _place(params: Params, x: np.ndarray, q_bn, altitude, north, east, latitude, longitude) -> None:
    """Position and attitude states from NED attitude and a flat or geodetic position."""
    planet = params.env.planet_model
    if planet is None:
        if np.any(np.asarray([latitude, longitude]) != 0):
            raise ValueError("latitude/longitude: the flat Earth has none (use north, east), "
                             f"got {latitude}, {longitude}")
        x[dyn.X_POS:dyn.X_POS + 3] = [north, east, -altitude]
        x[dyn.X_QUAT:dyn.X_QUAT + 4] = q_bn
        return
    if np.any(np.asarray([north, east]) != 0):
        raise ValueError("north/east: on a planet give latitude and longitude, got "
                         f"north={north}, east={east}")
    a, e2 = planet.equatorial_radius_ft, planet.e2
    x[dyn.X_POS:dyn.X_POS + 3] = ecef_kernel(np.sin(latitude), np.cos(latitude), np.sin(longitude),
                                             np.cos(longitude), altitude, a, e2)
    x[dyn.X_QUAT:dyn.X_QUAT + 4] = quaternion_multiply(quaternion_ecef_to_ned(latitude, longitude),
                                                       q_bn)


#: what the body rates of :func:`make_geodetic_state` are relative to
RATE_FRAMES = ("inertial", "earth", "ned")


def make_geodetic_state(
    params: Params,
    latitude: float,
    longitude: float,
    altitude: float,
    v_ned: tuple[float, float, float] = (0.0, 0.0, 0.0),
    phi: float = 0.0,
    theta: float = 0.0,
    psi: float = 0.0,
    omega_b: tuple[float, float, float] = (0.0, 0.0, 0.0),
    rates_relative_to: str = "inertial",
    controls: dict[str, float] | np.ndarray | None = None,
) -> np.ndarray:
    """A state from a geodetic position, an Earth-relative NED velocity and local Euler angles.

    The form in which the NESC check-cases give their initial conditions.

    Parameters
    ----------
    params : Params
        The packed aircraft; its environment's planet (or the flat Earth, where latitude
        and longitude must be 0).
    latitude, longitude : float
        Geodetic, rad.
    altitude : float
        Above the ellipsoid (sea level), ft.
    v_ned : tuple of float
        Earth-relative velocity in local NED, ft/s.
    phi, theta, psi : float
        3-2-1 Euler angles of the body relative to local NED, rad.
    omega_b : tuple of float
        Body rates (body axes), rad/s, relative to ``rates_relative_to``.
    rates_relative_to : {"inertial", "earth", "ned"}
        ``"inertial"``: omega_b is the state's rate; ``"earth"``: relative to the Earth
        (the Earth rate is added); ``"ned"``: relative to local NED (the Earth rate and
        the transport rate of NED over the Earth at ``v_ned`` are added, so that zero
        rates keep the attitude to the local horizon: a trimmed start).
    controls : dict or ndarray, optional
        Effector positions, as in :func:`make_state`.

    Returns
    -------
    numpy.ndarray

    Raises
    ------
    ValueError
        For an unknown ``rates_relative_to``, or latitude/longitude on the flat Earth.
    """
    if rates_relative_to not in RATE_FRAMES:
        raise ValueError(f"rates_relative_to: expected one of {', '.join(RATE_FRAMES)}, got "
                         f"{rates_relative_to!r}")
    dtype = np.result_type(latitude, longitude, altitude, phi, theta, psi, *v_ned, *omega_b,
                           np.float64)
    x = np.zeros(params.nx, dtype=dtype)
    qv = quaternion_from_euler(phi, theta, psi)
    c_bn = dcm_from_quaternion(qv)
    v_n = np.asarray(v_ned, dtype=dtype)
    x[dyn.X_VEL:dyn.X_VEL + 3] = c_bn @ v_n
    w = np.asarray(omega_b, dtype=dtype)
    planet = params.env.planet_model
    if planet is not None and rates_relative_to != "inertial":
        om = planet.rotation_rate_rad_s
        w_n = np.array([om * np.cos(latitude), 0.0 * latitude, -om * np.sin(latitude)])
        if rates_relative_to == "ned":
            w_n = w_n + transport_rate_ned(v_n.real, np.real(latitude), np.real(altitude), planet)
        w = w + c_bn @ w_n
    x[dyn.X_RATE:dyn.X_RATE + 3] = w
    _place(params, x, qv, altitude, 0.0, 0.0, latitude, longitude)
    u = controls_vector(params, controls, dtype)
    set_auxiliary_states(params, x, u)
    return x


def controls_vector(params: Params, controls, dtype=np.float64) -> np.ndarray:
    """An input vector from a dict by name, an array, or None (all zero)."""
    if controls is None:
        return np.zeros(params.nu, dtype=dtype)
    if isinstance(controls, dict):
        u = np.zeros(params.nu, dtype=dtype)
        for k, v in controls.items():
            u[params.input_index(k)] = v
        return u
    u = np.asarray(controls, dtype=dtype)
    if u.shape != (params.nu,):
        raise ValueError(f"controls: expected {params.nu} values ({params.input_names}), got {u.shape}")
    return u


def set_auxiliary_states(params: Params, x: np.ndarray, u: np.ndarray) -> None:
    """Put actuator, engine and sensor states in equilibrium with inputs u and the rigid state."""
    act, eng, sen = params.arrays.act, params.arrays.eng, params.arrays.sen
    for i in range(params.nu):
        if act[i, dyn.A_TYPE] > 0:
            si = int(act[i, dyn.A_STATE])
            x[si] = np.clip(u[i].real, act[i, dyn.A_MIN], act[i, dyn.A_MAX]) + (u[i] - u[i].real)
            if act[i, dyn.A_TYPE] == 2:
                x[si + 1] = 0.0
    for e in range(eng.shape[0]):
        if eng[e, dyn.E_TAU] > 0:
            ic = int(eng[e, dyn.E_CTRL])
            x[int(eng[e, dyn.E_STATE])] = np.clip(u[ic].real, act[ic, dyn.A_MIN],
                                                  act[ic, dyn.A_MAX]) + (u[ic] - u[ic].real)
    if sen.shape[0]:
        _, y = evaluate(0.0, x, u, params)
        for s in range(sen.shape[0]):
            if sen[s, dyn.S_TAU] > 0:
                x[int(sen[s, dyn.S_STATE])] = y[int(sen[s, dyn.S_SIGNAL])]
