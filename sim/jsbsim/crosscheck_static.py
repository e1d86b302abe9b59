"""The cross-check's static questions: forces, moments and accelerations at random states, and
our trim against FGTrim (compared within the error FGTrim's own residual implies, and against
FGTrim's answer polished by Newton steps on JSBSim's accelerations).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from flightsim.analysis.trim import trim
from flightsim.core.aircraft import Aircraft, Quantity
from flightsim.core.params import Environment, Params, build, evaluate
from flightsim.core.state import make_state
from flightsim.core.units import DEG
from flightsim.jsbsim.crosscheck_report import Check
from flightsim.jsbsim.session import CrossCheckError, JSBSimSession

#: relative agreement of forces, moments and accelerations
TOL_FORCES = 1e-9
#: agreement of trims (alpha rad, throttle, elevator rad)
TOL_TRIM = 1e-6


def reference_condition(ac: Aircraft) -> tuple[float, float, float]:
    """Speed (ft/s), altitude (ft) and flight-path angle (deg) of the aircraft's reference condition."""
    ref = ac.reference
    if "speed" not in ref:
        raise CrossCheckError(f"{ac.name}: no [reference] speed; give the cross-check a speed (and "
                              "altitude, gamma)")
    alt = float(ref["altitude"].value) if "altitude" in ref else 0.0
    gam = math.degrees(float(ref["gamma"].value)) if "gamma" in ref else 0.0
    return float(ref["speed"].value), alt, gam


def with_condition(ac: Aircraft, speed_ft_s: float | None = None, altitude_ft: float | None = None,
                   gamma_deg: float | None = None) -> Aircraft:
    """The aircraft with its [reference] speed, altitude or gamma replaced (the checks' condition)."""
    ref = dict(ac.reference)
    for key, v, unit, factor in (("speed", speed_ft_s, "ft/s", 1.0), ("altitude", altitude_ft, "ft", 1.0),
                                 ("gamma", gamma_deg, "deg", DEG)):
        if v is None:
            continue
        if not math.isfinite(v) or (key == "speed" and v <= 0):
            raise CrossCheckError(f"{key}: expected a finite{' positive' if key == 'speed' else ''} "
                                  f"number, got {v}")
        ref[key] = Quantity(v * factor, unit, "given to the cross-check", v)
    return dataclasses.replace(ac, reference=ref)


def _our_trim(params: Params, speed: float, alt: float, gamma_deg: float):
    return trim(params, speed_ft_s=speed, altitude_ft=alt, gamma_deg=gamma_deg)


def _rel(a: np.ndarray, b: np.ndarray, floor: float) -> float:
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)) / max(np.linalg.norm(b), floor))


def _random_state(ac: Aircraft, rng: np.random.Generator, speed: float, alt: float) -> dict:
    env = ac.envelope
    vlo, vhi = env.get("V_min", 0.5 * speed), env.get("V_max", 1.5 * speed)
    hlo, hhi = env.get("altitude_min", alt - 5000.0), env.get("altitude_max", alt + 5000.0)
    amax = env.get("alpha_max", 15 * DEG)
    amin = env.get("alpha_min", -5 * DEG)
    bmax = env.get("beta_max", 10 * DEG)
    st = {
        "V": rng.uniform(max(vlo, 0.8 * speed), min(vhi, 1.2 * speed)),
        "altitude": rng.uniform(max(hlo, alt - 3000.0), min(hhi, alt + 3000.0)),
        "alpha": rng.uniform(amin, amax),
        "beta": rng.uniform(-bmax, bmax),
        "phi": rng.uniform(-1.0, 1.0),
        "theta": rng.uniform(-0.5, 0.5),
        "psi": rng.uniform(-3.0, 3.0),
    }
    w = 2.0 * st["V"] / max(ac.b, ac.cbar)  # rates up to 0.1 in p b / 2V
    for k in ("p", "q", "r"):
        st[k] = rng.uniform(-0.1, 0.1) * w
    st["controls"] = {n: rng.uniform(c.min, c.max) for n, c in ac.controls.items()}
    return st


def check_forces(session: JSBSimSession, n_states: int = 20, seed: int = 0) -> Check:
    """Forces, moments, accelerations and alphadot/betadot at random states.

    Returns
    -------
    Check
        Largest relative differences over the states (vector norms: force against the
        force's magnitude, and so on); passes under :data:`TOL_FORCES`.
    """
    ac = session.aircraft
    speed, alt, _ = reference_condition(ac)
    rng = np.random.default_rng(seed)
    base = build(ac)
    worst = {"force": 0.0, "moment": 0.0, "accel_linear": 0.0, "accel_angular": 0.0, "alphadot": 0.0,
             "thrust": 0.0}
    atm_res = 0.0
    weight = ac.mass * 32.174
    for _ in range(n_states):
        st = _random_state(ac, rng, speed, alt)
        u = base.input_vector(st["controls"])
        x = make_state(base, V=st["V"], altitude=st["altitude"], alpha=st["alpha"], beta=st["beta"],
                       phi=st["phi"], theta=st["theta"], psi=st["psi"], p=st["p"], q=st["q"], r=st["r"],
                       controls=u)
        atm = session.initialize(x, u, converge=False)
        session.converge_alphadot()
        atm_res = max(atm_res, abs(atm["rho"]), abs(atm["a"]))
        params = build(ac, Environment(g_ft_s2=session.gravity()))
        xs = session.state(params, u)
        xd, y = evaluate(0.0, xs, u, params)
        Y = {n: y[params.output_index(n)] for n in ("Fx", "Fy", "Fz", "L", "M", "N", "alphadot", "betadot")}
        jf = session.forces()
        ja = session.accelerations()
        worst["force"] = max(worst["force"], _rel(jf["F"], [Y["Fx"], Y["Fy"], Y["Fz"]], 1e-3 * weight))
        worst["moment"] = max(worst["moment"], _rel(jf["M"], [Y["L"], Y["M"], Y["N"]],
                                                    1e-3 * weight * ac.cbar))
        worst["accel_linear"] = max(worst["accel_linear"], _rel(ja[:3], xd[3:6], 1e-3 * params.env.g_ft_s2))
        worst["accel_angular"] = max(worst["accel_angular"], _rel(ja[3:], xd[10:13], 1e-6))
        jd = [session["aero/alphadot-rad_sec"], session["aero/betadot-rad_sec"]]
        worst["alphadot"] = max(worst["alphadot"], _rel(jd, [Y["alphadot"], Y["betadot"]], 1e-6))
        if ac.engines:
            ours_t = [float(y[params.output_index("thrust")])]
            worst["thrust"] = max(worst["thrust"], _rel([jf["thrust"].sum()], ours_t, 1e-3 * weight))
    status = "pass" if max(worst.values()) <= TOL_FORCES else "fail"
    raw = session.atmosphere_raw or {}
    summary = (f"{n_states} states: force {worst['force']:.1e}, moment {worst['moment']:.1e}, "
               f"accel {worst['accel_linear']:.1e} / {worst['accel_angular']:.1e}, alphadot "
               f"{worst['alphadot']:.1e} (tol {TOL_FORCES:.0e}); atmosphere matched to {atm_res:.0e} "
               f"(raw rho {raw.get('rho', float('nan')):+.1e}, a {raw.get('a', float('nan')):+.1e})")
    return Check("forces", status, summary, {"relative": worst, "tolerance": TOL_FORCES,
                                             "states": n_states, "atmosphere_matched": atm_res,
                                             "atmosphere_raw": raw})


# ----------------------------------------------------------------------------- 2. trim
def _trim_jacobian(params: Params, tp, gamma: float) -> np.ndarray:
    """d(udot, wdot, qdot) / d(alpha, throttle, elevator) at fixed V, h, gamma (complex step)."""
    h = 1e-30
    fl = tp.flight
    jac = np.zeros((3, 3))
    names = ("alpha", "throttle", "elevator")
    for j in range(len(names)):
        dz = np.zeros(3, dtype=complex)
        dz[j] = 1j * h
        alpha = fl["alpha"] + dz[0]
        u = tp.u.astype(complex)
        if "throttle" in params.input_indices:
            u[params.input_index("throttle")] += dz[1]
        if "elevator" in params.input_indices:
            u[params.input_index("elevator")] += dz[2]
        x = make_state(params, V=fl["V"], altitude=fl["altitude"], alpha=alpha, beta=fl["beta"],
                       phi=fl["phi"], theta=alpha + gamma, psi=fl["psi"], controls=u)
        xd = evaluate(0.0, x, u, params)[0]
        jac[:, j] = xd[[3, 5, 11]].imag / h
    return jac


def _jsbsim_trim_values(session: JSBSimSession) -> np.ndarray:
    f = session.fdm
    return np.array([f["aero/alpha-rad"], f["fcs/throttle-cmd-norm"],
                     f["fcs/elevator-cmd-norm"] + f["fcs/pitch-trim-cmd-norm"]])


def check_trim(session: JSBSimSession) -> tuple[Check, object | None]:
    """Our trim against FGTrim at the aircraft's reference condition.

    Returns
    -------
    (Check, TrimPoint or None)
        The check, and our trim point (None when the check cannot be made).
    """
    ac = session.aircraft
    speed, alt, gam = reference_condition(ac)
    for n in ("throttle", "elevator"):
        if n not in ac.controls:
            return Check("trim", "pending", f"FGTrim needs controls named throttle and elevator; {ac.name} "
                         f"has {', '.join(ac.controls)}"), None
    base = build(ac)
    # JSBSim's gravity at the reference altitude (standard gravity by the planet's GM)
    x_guess = make_state(base, V=speed, altitude=alt, alpha=5 * DEG, theta=5 * DEG + gam * DEG)
    session.initialize(x_guess, np.zeros(base.nu), converge=False)
    params = build(ac, Environment(g_ft_s2=session.gravity()))
    tp = _our_trim(params, speed, alt, gam)
    z_ours = np.array([tp.flight["alpha"], tp.controls["throttle"], tp.controls["elevator"]])
    # JSBSim at our trim
    session.initialize(tp.x, tp.u)
    res_ours = session.accelerations()
    # FGTrim from a neutral start
    f = session.fdm
    session.write_commands(np.zeros(params.nu))
    f["ic/vt-fps"] = speed
    f["ic/h-sl-ft"] = alt
    f["ic/gamma-deg"] = gam
    f["ic/alpha-deg"] = 0.0
    f["ic/beta-deg"] = 0.0
    f["ic/phi-deg"] = 0.0
    f["ic/psi-true-deg"] = 0.0
    f["ic/p-rad_sec"] = f["ic/q-rad_sec"] = f["ic/r-rad_sec"] = 0.0
    session.run_ic()
    session.match_atmosphere()
    try:
        f.do_trim(0)
    except Exception as exc:  # JSBSim raises a bare runtime error on failure
        return Check("trim", "fail", f"FGTrim failed: {exc}", {"ours": z_ours}), tp
    z_fg = _jsbsim_trim_values(session)
    acc = session.accelerations()
    res_fg = acc[[0, 2, 4]]
    jac = _trim_jacobian(params, tp, gam * DEG)
    implied = np.abs(np.linalg.solve(jac, res_fg))
    # Newton steps on JSBSim's own accelerations from FGTrim's answer
    z_pol, res_pol = _polish(session, params, z_fg, speed, alt, gam * DEG)
    d_fg = np.abs(z_fg - z_ours)
    d_pol = np.abs(z_pol - z_ours)
    ok = (np.all(d_fg <= 2.0 * implied + 1e-9) and np.all(d_pol <= TOL_TRIM)
          and np.max(np.abs(res_ours)) <= 1e-8)
    names = ("alpha", "throttle", "elevator")
    diffs = ", ".join(f"{n} {v:+.1e}" for n, v in zip(names, z_fg - z_ours, strict=True))
    implied_s = ", ".join(f"{v:.1e}" for v in implied)
    summary = (f"FGTrim - ours: {diffs} (FGTrim's residual implies {implied_s}); polished on "
               f"JSBSim: {d_pol.max():.1e} (tol {TOL_TRIM:.0e}); JSBSim's accelerations at ours "
               f"{np.max(np.abs(res_ours)):.1e}")
    return Check("trim", "pass" if ok else "fail", summary, {
        "ours": dict(zip(names, z_ours, strict=True)), "fgtrim": dict(zip(names, z_fg, strict=True)),
        "fgtrim_residual_udot_wdot_qdot": res_fg,
        "fgtrim_implied_error": dict(zip(names, implied, strict=True)),
        "polished": dict(zip(names, z_pol, strict=True)), "polished_residual": res_pol,
        "polished_difference": dict(zip(names, d_pol, strict=True)),
        "jsbsim_accelerations_at_ours": res_ours,
        "tolerance": TOL_TRIM}), tp


def _polish(session: JSBSimSession, params: Params, z0: np.ndarray, speed: float, alt: float, gamma: float,
            iterations: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Newton steps on JSBSim's (udot, wdot, qdot) in (alpha, throttle, elevator) from FGTrim's answer.

    Residuals and Jacobian (central differences, step 1e-6) are JSBSim's own: the result is
    JSBSim's trim of its model, to its round-off, with no input from flightsim.
    """
    def resid(z):
        u = np.zeros(params.nu)
        u[params.input_index("throttle")] = z[1]
        u[params.input_index("elevator")] = z[2]
        x = make_state(params, V=speed, altitude=alt, alpha=z[0], theta=z[0] + gamma, controls=u)
        session.initialize(x, u)
        return session.accelerations()[[0, 2, 4]]

    z = z0.copy()
    r = resid(z)
    steps = np.array([1e-6, 1e-6, 1e-6])
    for _ in range(iterations):
        J = np.empty((3, 3))
        for j in range(3):
            e = np.zeros(3)
            e[j] = steps[j]
            J[:, j] = (resid(z + e) - resid(z - e)) / (2 * steps[j])
        z = z - np.linalg.solve(J, r)
        r = resid(z)
        if np.max(np.abs(r)) < 1e-11:
            break
    return z, r
