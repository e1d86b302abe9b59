"""Flight-mechanics coordinates to kernel states, and the kernel evaluated column by column.

The complex-safe pieces trim and linearization share: each row (column of a complex-step
Jacobian) is a perturbed state, built from V/alpha/beta or u/v/w, rates, Euler angles and position.
"""

from __future__ import annotations

import numpy as np
from flightsim.core import dynamics as dyn
from flightsim.core.earth import ecef_position, navigation_rate_ned
from flightsim.core.params import Params
from flightsim.core.state import (
    body_velocity,
    dcm_from_quaternion,
    quaternion_ecef_to_ned,
    quaternion_from_euler,
    quaternion_multiply,
)

__all__ = ["H_STEP", "evaluate_columns", "internal_states", "ned_frame_rates", "turn_rates"]

#: complex step: derivatives are ``imag(f(x + i h)) / h``, exact to round-off
H_STEP = 1e-30


# ----------------------------------------------------------------------------- many columns
def evaluate_columns(params: Params, X: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(XD, Y)`` of the one dynamics function for each row of ``X`` (states) and ``U`` (inputs).

    Used for complex-step Jacobians (one row per perturbed variable). The compiled
    kernel :func:`flightsim.core.dynamics.evaluate` is called directly on preallocated
    rows, through the model's entry point for this dtype (:meth:`Params.evaluate_kernel`).
    It is deliberately not wrapped in a compiled loop: that loop would compile the whole
    kernel once more.
    """
    dtype = np.result_type(X, U, np.float64)
    X = np.ascontiguousarray(X, dtype=dtype)
    U = np.ascontiguousarray(U, dtype=dtype)
    n = X.shape[0]
    XD = np.zeros((n, params.nx), dtype=dtype)
    Y = np.zeros((n, params.ny), dtype=dtype)
    CW = np.zeros((n, params.scratch_size), dtype=dtype)
    if n == 0:
        return XD, Y
    model = params.arrays
    kernel = params.evaluate_kernel(dtype)
    for k in range(n):
        kernel(0.0, X[k], U[k], model, XD[k], Y[k], CW[k], 1.0)
    return XD, Y


# ----------------------------------------------------------------------------- coordinate map
def internal_states(params: Params, c: dict, base: np.ndarray, U: np.ndarray,
                    aux: dict | None = None) -> np.ndarray:
    """Internal states from flight-mechanics coordinates, one row per column (complex-safe).

    Parameters
    ----------
    params : Params
    c : dict of str to ndarray
        Equal-length arrays: the velocity as ``V, alpha, beta`` (air-relative) or
        ``u, v, w`` (body, Earth-relative), body rates ``p, q, r``, Euler angles
        ``phi, theta, psi`` and ``north, east, altitude`` (on a planet ``latitude,
        longitude, altitude``, geodetic, with the Euler angles relative to local NED and
        the rates those of the state: relative to inertial space).
    base : ndarray
        A full state whose auxiliary (actuator, engine, sensor) entries fill any
        not set otherwise.
    U : ndarray
        Inputs, one row per column. Actuator and engine states not given in ``aux``
        are put at equilibrium with them (positions = commands, engine = throttle).
    aux : dict of int to ndarray, optional
        Values of auxiliary states by state index.

    Returns
    -------
    ndarray
        ``(ncol, params.nx)``. The same map as :func:`flightsim.core.state.make_state`
        (it uses its building blocks), vectorized over columns.
    """
    phi, theta, psi = c["phi"], c["theta"], c["psi"]
    n = np.broadcast(phi, theta, psi, c["p"]).shape[0]
    dtype = np.result_type(*[np.asarray(v) for v in c.values()], U, np.float64)
    X = np.empty((n, params.nx), dtype=dtype)
    X[:] = base
    qv = quaternion_from_euler(phi, theta, psi)
    if "V" in c:
        vel = body_velocity(c["V"], c["alpha"], c["beta"])
        wind = np.asarray(params.env.wind_ned_ft_s, dtype=float)
        if np.any(wind):
            cbn = dcm_from_quaternion(qv)
            vel = vel + np.einsum("ijk,j->ik", cbn, wind)
    else:
        vel = np.array([c["u"], c["v"], c["w"]])
    planet = params.env.planet_model
    if planet is None:
        X[:, dyn.X_POS] = c["north"]
        X[:, dyn.X_POS + 1] = c["east"]
        X[:, dyn.X_POS + 2] = -c["altitude"]
        X[:, dyn.X_QUAT:dyn.X_QUAT + 4] = qv.T
    else:
        lat, lon = c["latitude"], c["longitude"]
        X[:, dyn.X_POS:dyn.X_POS + 3] = ecef_position(lat, lon, c["altitude"], planet).T
        X[:, dyn.X_QUAT:dyn.X_QUAT + 4] = quaternion_multiply(quaternion_ecef_to_ned(lat, lon), qv).T
    X[:, dyn.X_VEL:dyn.X_VEL + 3] = vel.T
    X[:, dyn.X_RATE] = c["p"]
    X[:, dyn.X_RATE + 1] = c["q"]
    X[:, dyn.X_RATE + 2] = c["r"]
    act, eng = params.arrays.act, params.arrays.eng
    aux = aux or {}
    for i in range(params.nu):
        if act[i, dyn.A_TYPE] > 0:
            si = int(act[i, dyn.A_STATE])
            if si not in aux:
                X[:, si] = U[:, i]
                if act[i, dyn.A_TYPE] == 2:
                    X[:, si + 1] = 0.0
    for e in range(eng.shape[0]):
        if eng[e, dyn.E_TAU] > 0:
            si = int(eng[e, dyn.E_STATE])
            if si not in aux:
                X[:, si] = U[:, int(eng[e, dyn.E_CTRL])]
    for si, v in aux.items():
        X[:, si] = v
    return X


def turn_rates(omega, phi, theta):
    """Body rates (p, q, r) of a steady turn at heading rate ``omega`` (complex-safe)."""
    return (-omega * np.sin(theta), omega * np.sin(phi) * np.cos(theta),
            omega * np.cos(phi) * np.cos(theta))


def ned_frame_rates(params: Params, c: dict):
    """Body rates (p, q, r) of the rotation of local NED relative to inertial space on a planet.

    ``C_bn (omega_ie + omega_en)`` at the coordinates ``c`` (arrays: ``V, alpha, beta, phi,
    theta, psi, latitude, altitude``), with the Earth-relative NED velocity that the airspeed,
    the attitude and the wind make (complex-safe). Zero on the flat Earth.
    """
    planet = params.env.planet_model
    if planet is None:
        z = 0.0 * c["theta"]
        return z, z, z
    cbn = dcm_from_quaternion(quaternion_from_euler(c["phi"], c["theta"], c["psi"]))
    vb = body_velocity(c["V"], c["alpha"], c["beta"])
    v_n = np.einsum("jik,jk->ik", cbn, vb)
    wind = np.asarray(params.env.wind_ned_ft_s, dtype=float)
    v_n = v_n + wind[:, None]
    w_n = navigation_rate_ned(v_n, c["latitude"], c["altitude"], planet)
    w_b = np.einsum("ijk,jk->ik", cbn, w_n)
    return w_b[0], w_b[1], w_b[2]
