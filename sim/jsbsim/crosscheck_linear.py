"""The cross-check's linearization: ours against FGLinearization, which is predicted from our exact
model with JSBSim's effective perturbation steps (FGStateSpace's sequence replayed) and its
explicit alphadot; the remainder is compared with the round-off of its 5-point stencil.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from flightsim.core.aircraft import Aircraft
from flightsim.core.params import build
from flightsim.core.units import wrap_angle
from flightsim.jsbsim.crosscheck_report import Check
from flightsim.jsbsim.session import JSBSimSession

#: FGLinearization's step and stencil
FD_STEP = 1e-4
#: FGLinearization's states and the flightsim coordinates they are
JSBSIM_LIN_STATES = ("V", "alpha", "theta", "q", "beta", "phi", "p", "psi", "r", "north", "east",
                     "altitude")
JSBSIM_LIN_INPUTS = ("throttle", "aileron", "elevator", "rudder")


def without_rate_derivatives(ac: Aircraft, scale: float = 0.0) -> Aircraft:
    """The aircraft with its alphadot and betadot terms (and tables) multiplied by ``scale``."""
    terms = {c: {k: (v * scale if k in ("alphadot_hat", "betadot_hat") else v) for k, v in t.items()}
             for c, t in ac.terms.items()}
    if scale == 0.0:
        terms = {c: {k: v for k, v in t.items() if k not in ("alphadot_hat", "betadot_hat")}
                 for c, t in terms.items()}
    tables = []
    for t in ac.tables:
        if t.multiplier in ("alphadot_hat", "betadot_hat"):
            if scale == 0.0:
                continue
            t = dataclasses.replace(t, values=t.values * scale)
        tables.append(t)
    return dataclasses.replace(ac, terms=terms, tables=tables)


def has_rate_derivatives(ac: Aircraft) -> bool:
    """True when some coefficient depends on alphadot or betadot."""
    return any(k in ("alphadot_hat", "betadot_hat") for t in ac.terms.values() for k in t) or any(
        t.multiplier in ("alphadot_hat", "betadot_hat") for t in ac.tables)


#: how FGStateSpace sets each of its states (reading back is by the matching JSBSim property)
_FGSS_READ = ("velocities/vt-fps", "aero/alpha-rad", "attitude/theta-rad", "velocities/q-rad_sec",
              "aero/beta-rad", "attitude/phi-rad", "velocities/p-rad_sec", "attitude/psi-rad",
              "velocities/r-rad_sec", "position/lat-gc-rad", "position/long-gc-rad", "position/h-sl-ft")


def _fgss_set(f, i: int, val: float) -> None:
    """One FGStateSpace component's set(), as JSBSim 1.3 writes it (FGStateSpace.h)."""
    if i == 0:
        f["ic/vt-fps"] = val
    elif i == 1:  # keeps beta (read in deg, set as rad, as JSBSim does), psi and theta
        beta, psi, theta = f["ic/beta-deg"], f["ic/psi-true-rad"], f["ic/theta-rad"]
        f["ic/alpha-rad"] = val
        f["ic/beta-rad"] = beta
        f["ic/psi-true-rad"] = psi
        f["ic/theta-rad"] = theta
    elif i == 2:  # theta through the flight-path angle
        f["ic/gamma-rad"] = val - f["ic/alpha-rad"]
    elif i == 3:
        f["ic/q-rad_sec"] = val
    elif i == 4:
        psi = f["ic/psi-true-rad"]
        f["ic/beta-rad"] = val
        f["ic/psi-true-rad"] = psi
    elif i == 5:
        f["ic/phi-rad"] = val
    elif i == 6:
        f["ic/p-rad_sec"] = val
    elif i == 7:
        f["ic/psi-true-rad"] = val
    elif i == 8:
        f["ic/r-rad_sec"] = val
    elif i == 9:
        f["ic/lat-gc-rad"] = val
    elif i == 10:
        f["ic/long-gc-rad"] = val
    else:
        f["ic/h-sl-ft"] = val


def fgstatespace_perturbations(session: JSBSimSession, h: float = FD_STEP) -> tuple[np.ndarray, np.ndarray]:
    """Replay FGLinearization's perturbation sequence and read the states JSBSim reached.

    For each state column j FGStateSpace restores every state (in its order) and then
    sets state j to its value plus h, 2h, -h, -2h. Returns the effective step matrix
    ``S`` (12 x 12): ``S[k, j]`` is the 5-point stencil of the deviation of state k over
    the four evaluations of column j, divided by h (1 on the diagonal for an exact
    step), and the derivatives JSBSim returned (``F[j, e, i]``: column j, evaluation e,
    derivative i) for checking the replay against FGLinearization itself.
    """
    f = session.fdm
    x0 = np.array([f[p] for p in _FGSS_READ])
    S = np.zeros((12, 12))
    F = np.zeros((12, 4, 12))

    def restore():
        for i in range(12):
            _fgss_set(f, i, x0[i])
        session.run_ic()

    for j in range(12):
        dev = np.zeros((4, 12))
        for e, step in enumerate((h, 2 * h, -h, -2 * h)):
            restore()
            _fgss_set(f, j, f[_FGSS_READ[j]] + step)
            session.run_ic()
            xr = np.array([f[p] for p in _FGSS_READ])
            d = xr - x0
            for k in (1, 2, 4, 5, 7, 9, 10):
                d[k] = wrap_angle(np.asarray(d[k]))
            dev[e] = d
            F[j, e] = _fgss_derivatives(f)
        restore()  # FGStateSpace restores after each column too
        S[:, j] = (8 * (dev[0] - dev[2]) - (dev[1] - dev[3])) / (12 * h)
    return S, F


def _fgss_derivatives(f) -> np.ndarray:
    """FGStateSpace's getDeriv() of its 12 states."""
    uvw = np.array([f[f"velocities/{c}-fps"] for c in "uvw"])
    acc = np.array([f[f"accelerations/{c}dot-ft_sec2"] for c in "uvw"])
    rad = f["position/radius-to-vehicle-ft"]
    return np.array([
        uvw @ acc / f["velocities/vt-fps"], f["aero/alphadot-rad_sec"], f["velocities/thetadot-rad_sec"],
        f["accelerations/qdot-rad_sec2"], f["aero/betadot-rad_sec"], f["velocities/phidot-rad_sec"],
        f["accelerations/pdot-rad_sec2"], f["velocities/psidot-rad_sec"], f["accelerations/rdot-rad_sec2"],
        f["velocities/v-north-fps"] / rad,
        f["velocities/v-east-fps"] / (math.cos(f["position/lat-gc-rad"]) * rad),
        f["velocities/h-dot-fps"],
    ])


def _ours_in_jsbsim_coordinates(tp, inputs: list[str], radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Our exact A, B in FGLinearization's states (latitude, longitude in rad) and inputs."""
    # lazy: python-control, for the linearization check only
    from flightsim.analysis.linearize import linearize

    present = [n for n in inputs if n is not None]
    lm = linearize(tp, states="full", inputs=present)
    idx = [lm.states.index(s) for s in JSBSIM_LIN_STATES]
    A = lm.A[np.ix_(idx, idx)].copy()
    Bp = lm.B[idx, :]
    B = np.zeros((12, len(inputs)))
    k = 0
    for j, n in enumerate(inputs):
        if n is not None:
            B[:, j] = Bp[:, k]
            k += 1
    rr = radius + tp.flight["altitude"]
    T = np.ones(12)
    T[9] = 1.0 / rr
    T[10] = 1.0 / (rr * math.cos(0.0))
    A = (T[:, None] * A) / T[None, :]
    B = T[:, None] * B
    return A, B


def _explicit_alphadot(ac: Aircraft, tp, inputs, radius, s: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """Our linear model with alphadot and betadot evaluated explicitly, as FGStateSpace does.

    FGStateSpace evaluates each perturbed state after a restore to the trim, and JSBSim
    computes alphadot from the previous frame's accelerations: its alphadot is one
    fixed-point step from the trim's (zero), the forces it drives use that step, and
    the implicit 1 / (1 - k) of the exact solution is missing. With the alphadot terms
    scaled by s the force they add is s F alphadot_0 (1 + O(s k)), so the explicit model is
    A_0 + lim (A_s - A_0) / s in the acceleration rows (the limit by Richardson
    extrapolation over s, 2s, 4s, error O((4 s k)^3)) and A_0 in the alphadot and betadot rows.
    """
    def lin(aircraft):
        params = build(aircraft, tp.params.env)
        tps = dataclasses.replace(tp, params=params)
        return _ours_in_jsbsim_coordinates(tps, inputs, radius)

    A0, B0 = lin(without_rate_derivatives(ac))
    D = []
    for m in (1, 2, 4):
        As, Bs = lin(without_rate_derivatives(ac, m * s))
        D.append(((As - A0) / (m * s), (Bs - B0) / (m * s)))
    A = A0 + (8 * D[0][0] - 6 * D[1][0] + D[2][0]) / 3
    B = B0 + (8 * D[0][1] - 6 * D[1][1] + D[2][1]) / 3
    for i in (1, 4):  # alpha and beta rows: JSBSim's alphadot, betadot are the explicit ones
        A[i] = A0[i]
        B[i] = B0[i]
    return A, B


def check_linearization(session: JSBSimSession, tp) -> Check:
    """Our linearization against FGLinearization at our trim.

    Returns
    -------
    Check
        Raw differences; FGLinearization predicted from our exact model with its own
        effective steps and its explicit alphadot; the remainder against the round-off
        of its 5-point stencil (a derivative's noise times 1.5 / h).
    """
    import jsbsim

    ac = session.aircraft
    if tp is None:
        return Check("linearization", "pending", "needs our trim (see the trim check)")
    inputs = [n if n in ac.controls else None for n in JSBSIM_LIN_INPUTS]
    session.initialize(tp.x, tp.u)
    lin = jsbsim.FGLinearization(session.fdm)
    A_j = np.array(lin.system_matrix)
    B_j = np.array(lin.input_matrix)
    A_o, B_o = _ours_in_jsbsim_coordinates(tp, inputs, session.radius)
    if has_rate_derivatives(ac):
        A_x, B_x = _explicit_alphadot(ac, tp, inputs, session.radius)
    else:
        A_x, B_x = A_o, B_o
    session.initialize(tp.x, tp.u)
    S, F = fgstatespace_perturbations(session)
    A_pred = A_x @ S
    # replay check: the stencil over the replayed derivatives is FGLinearization's matrix
    replay = (8 * (F[:, 0] - F[:, 2]) - (F[:, 1] - F[:, 3])) / (12 * FD_STEP)
    replay_err = float(np.max(np.abs(replay.T - A_j)))
    # round-off of the stencil: a derivative made of terms of size g carries about 100 ulps
    # of noise, which the stencil multiplies by (16 + 2) / 12 / h
    term_scale = np.array([_row_scale(A_o[i], session) for i in range(12)])
    noise = 1.5 * 100 * np.finfo(float).eps * term_scale / FD_STEP
    tol_A = noise[:, None] + 1e-9 * np.abs(A_j)
    tol_B = noise[:, None] + 1e-9 * np.abs(B_j)
    rem_A = np.abs(A_j - A_pred)
    rem_B = np.abs(B_j - B_x)
    raw_A = np.abs(A_j - A_o)
    raw_B = np.abs(B_j - B_o)
    ok = bool(np.all(rem_A <= tol_A) and np.all(rem_B <= tol_B))
    big = _largest(raw_A, A_o, JSBSIM_LIN_STATES, JSBSIM_LIN_STATES, 4)
    summary = (f"FGLinearization - ours: max |dA| {raw_A.max():.1e}, |dB| {raw_B.max():.1e} "
               f"(largest: {'; '.join(big)}); after JSBSim's effective steps and explicit alphadot: "
               f"{(rem_A / tol_A).max():.2f} x, B {(rem_B / tol_B).max():.2f} x the stencil's round-off "
               f"bound; replay of FGStateSpace {replay_err:.0e}")
    return Check("linearization", "pass" if ok else "fail", summary, {
        "states": list(JSBSIM_LIN_STATES), "inputs": list(JSBSIM_LIN_INPUTS),
        "A_jsbsim": A_j, "B_jsbsim": B_j, "A_ours": A_o, "B_ours": B_o, "A_predicted": A_pred,
        "effective_steps": S, "raw_max_abs_dA": float(raw_A.max()), "raw_max_abs_dB": float(raw_B.max()),
        "remainder_over_bound_A": float((rem_A / tol_A).max()), "remainder_over_bound_B": float(
            (rem_B / tol_B).max()), "replay_error": replay_err, "roundoff_bound_rows": noise,
        "altitude_step_factor": float(S[11, 11]), "explicit_alphadot": has_rate_derivatives(ac)})


def _row_scale(row: np.ndarray, session: JSBSimSession) -> float:
    """Size of the terms that make one derivative (for its round-off): gravity and |A| row."""
    return max(session.gravity(), float(np.max(np.abs(row))))


def _largest(diff: np.ndarray, ref: np.ndarray, rows, cols, n: int) -> list[str]:
    out = []
    for k in np.argsort(diff, axis=None)[::-1][:n]:
        i, j = np.unravel_index(k, diff.shape)
        out.append(f"{rows[i]}/{cols[j]} {diff[i, j]:.1e} of {abs(ref[i, j]):.1e}")
    return out
