"""Cross-checks of flightsim against JSBSim: the equations of motion have an independent witness.

The aircraft is exported (:mod:`flightsim.jsbsim.export`) onto a flat planet (a huge,
non-rotating sphere) and both simulators are asked the same questions:

1. **forces**: forces, moments, accelerations and alphadot/betadot at random states
   (JSBSim's state set through its initial-condition properties and ``run_ic()``, its
   alphadot iterated to convergence with integration suspended, ours evaluated at the
   state read back from JSBSim with JSBSim's local gravity);
2. **trim**: :func:`flightsim.analysis.trim.trim` against FGTrim (alpha, throttle, elevator).
   FGTrim stops at 1e-3 ft/s^2 (wdot) and 1e-4 deg/s^2 (qdot), so its answer is
   compared within the control error that its own residual implies; JSBSim's
   accelerations at our trim, and FGTrim's answer polished by Newton steps on
   JSBSim's own accelerations, are compared to 1e-6;
3. **linearization**: :func:`flightsim.analysis.linearize.linearize` against FGLinearization
   on its state set (Vt, alpha, theta, q, beta, phi, p, psi, r, latitude, longitude,
   altitude). FGLinearization is a 5-point central difference with step 1e-4 whose
   perturbations go through JSBSim's initial conditions; the check replays that
   sequence, reads the states JSBSim actually reached (an altitude step is rounded
   to the planet's position resolution; restoring theta through the flight-path
   angle before phi leaks a phi step into theta) and its alphadot (explicit: one
   fixed-point step from the trim, no implicit solution), and predicts
   FGLinearization's matrix from our exact one; the remainder is its round-off;
4. **trajectories**: a free response and a doublet response, JSBSim on Adams-Bashforth
   integrators at a small step, ours with RK4 at a quarter of it. Beside the largest
   state differences: JSBSim's integration error at its step (the change when the
   step is halved), ours (likewise), and the flat planet's residual curvature and
   position round-off (JSBSim re-run on a ten times smaller planet, and started at
   another latitude and longitude, where only round-off differs).

The atmosphere: JSBSim's standard atmosphere differs from flightsim's US76 by about
1e-5 (JSBSim uses 28.9645 kg/kmol for air, the standard 28.9644, and its own
sea-level pressure constant). That difference is reported; for the checks, JSBSim's
gas constant is matched through its water-vapour fraction (a few ppm) and its
pressure through its sea-level pressure at the state's altitude, so that density
and speed of sound agree to 1e-15 there.

Usage::

    from flightsim.jsbsim.crosscheck import crosscheck
    report = crosscheck("f86", short=True)
    print(report.table())
"""

from __future__ import annotations

import dataclasses
import math
import os
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from flightsim.analysis.trim import trim
from flightsim.core.aircraft import Aircraft, Quantity
from flightsim.core.model import load_aircraft
from flightsim.core.params import Environment, Params, build, evaluate
from flightsim.core.simulate import simulate
from flightsim.core.state import make_state
from flightsim.core.units import DEG, wrap_angle
from flightsim.jsbsim.export import (
    EQUILIBRIUM_PROPERTY,
    export_jsbsim,
)
from flightsim.jsbsim.session import HIGH_ORDER, CrossCheckError, JSBSimSession, planet_radius_for

#: relative agreement of forces, moments and accelerations
TOL_FORCES = 1e-9
#: agreement of trims (alpha rad, throttle, elevator rad)
TOL_TRIM = 1e-6
#: FGLinearization's step and stencil
FD_STEP = 1e-4
#: flat-planet radius of the force, trim and linearization checks, ft
CHECK_PLANET_RADIUS_FT = 1e10
#: FGLinearization's states and the flightsim coordinates they are
JSBSIM_LIN_STATES = ("V", "alpha", "theta", "q", "beta", "phi", "p", "psi", "r", "north", "east",
                     "altitude")
JSBSIM_LIN_INPUTS = ("throttle", "aileron", "elevator", "rudder")
#: compared trajectory signals and their units
TRAJ_STATES = ("V", "alpha", "beta", "p", "q", "r", "phi", "theta", "psi", "altitude", "north", "east")
TRAJ_UNITS = {"V": "ft/s", "alpha": "rad", "beta": "rad", "p": "rad/s", "q": "rad/s", "r": "rad/s",
              "phi": "rad", "theta": "rad", "psi": "rad", "altitude": "ft", "north": "ft", "east": "ft"}
_ANGLES = {"phi", "theta", "psi", "alpha", "beta"}


# ----------------------------------------------------------------------------- results
@dataclass
class Check:
    """One cross-check's outcome.

    Attributes
    ----------
    name : str
    status : str
        ``"pass"``, ``"fail"`` or ``"pending"`` (could not run; ``summary`` says why).
    summary : str
        One line for the table.
    numbers : dict
        Plain data: the measured agreement and the tolerances.
    """

    name: str
    status: str
    summary: str
    numbers: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """Plain data."""
        return {"name": self.name, "status": self.status, "summary": self.summary,
                "numbers": _plain(self.numbers)}


@dataclass
class CrossCheckReport:
    """All cross-checks of one aircraft.

    Attributes
    ----------
    aircraft : str
    checks : list of Check
    settings : dict
        Steps, integrators, planet radius, durations.
    png : str or None
        The trajectory overlay, if written.
    elapsed_s : float
    """

    aircraft: str
    checks: list[Check]
    settings: dict = field(default_factory=dict)
    png: str | None = None
    elapsed_s: float = 0.0

    @property
    def passed(self) -> bool:
        """True when no check failed (pending checks are listed, not failed)."""
        return all(c.status != "fail" for c in self.checks)

    @property
    def pending(self) -> list[str]:
        """Names of the checks that could not run."""
        return [c.name for c in self.checks if c.status == "pending"]

    def table(self) -> str:
        """A text table: one line per check, then the trajectory details."""
        w = max(len(c.name) for c in self.checks)
        lines = [f"flightsim vs JSBSim: {self.aircraft}  ({self.elapsed_s:.1f} s)", ""]
        for c in self.checks:
            lines.append(f"  {c.name:<{w}}  {c.status.upper():<7}  {c.summary}")
        for c in self.checks:
            rows = c.numbers.get("states") if c.name.startswith("trajectory") else None
            if not rows:
                continue
            lines += ["", f"  {c.name}: largest difference beside JSBSim's integration error "
                          "(step halved), ours, and the flat planet's residual",
                      f"    {'state':<9} {'unit':<6} {'|ours-JSBSim|':>13} {'JSBSim err':>11} "
                      f"{'ours err':>10} {'planet':>10} {'tolerance':>10}"]
            for s, r in rows.items():
                lines.append(f"    {s:<9} {TRAJ_UNITS[s]:<6} {r['difference']:13.3e} "
                             f"{r['jsbsim_error']:11.3e} {r['ours_error']:10.3e} {r['planet']:10.3e} "
                             f"{r['tolerance']:10.3e}"
                             + ("" if r["difference"] <= r["tolerance"] else "  <-- over"))
        if self.png:
            lines += ["", f"  overlay: {self.png}"]
        lines += ["", "  result: " + ("PASS" if self.passed else "FAIL")
                  + (f" (pending: {', '.join(self.pending)})" if self.pending else "")]
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """Plain data."""
        return {"aircraft": self.aircraft, "passed": self.passed, "pending": self.pending,
                "checks": [c.to_dict() for c in self.checks], "settings": _plain(self.settings),
                "png": self.png, "elapsed_s": self.elapsed_s}


def _plain(v):
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_plain(x) for x in v]
    if isinstance(v, np.ndarray):
        return _plain(v.tolist())
    if isinstance(v, np.floating | np.integer):
        return v.item()
    return v


# ----------------------------------------------------------------------------- JSBSim session
# ----------------------------------------------------------------------------- helpers
def _reference(ac: Aircraft) -> tuple[float, float, float]:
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


def _our_trim(params: Params, speed: float, alt: float, gamma_deg: float):
    return trim(params, speed_ft_s=speed, altitude_ft=alt, gamma_deg=gamma_deg)


def _rel(a: np.ndarray, b: np.ndarray, floor: float) -> float:
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)) / max(np.linalg.norm(b), floor))


# ----------------------------------------------------------------------------- 1. forces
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
    speed, alt, _ = _reference(ac)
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
        if "throttle" in params._uidx:
            u[params.input_index("throttle")] += dz[1]
        if "elevator" in params._uidx:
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
    speed, alt, gam = _reference(ac)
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


# ----------------------------------------------------------------------------- 3. linearization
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


# ----------------------------------------------------------------------------- 4. trajectories
def _doublets(ac: Aircraft, u_trim: np.ndarray, params: Params, amplitude: float = 1 * DEG,
              start: float = 1.0, width: float = 1.0, gap: float = 1.0) -> Callable[[float], np.ndarray]:
    """Commands: the trim, plus one doublet per surface in turn (+a for width s, -a for width s)."""
    plan = []
    t0 = start
    for name, c in ac.controls.items():
        if c.kind != "surface":
            continue
        a = min(amplitude, 0.25 * (c.max - c.min))
        plan.append((params.input_index(name), t0, a))
        t0 += 2 * width + gap

    def u(t: float) -> np.ndarray:
        v = u_trim.copy()
        tt = t + 1e-9
        for i, ts, a in plan:
            if ts <= tt < ts + width:
                v[i] += a
            elif ts + width <= tt < ts + 2 * width:
                v[i] -= a
        return v
    return u


def _free_start(params: Params, tp) -> np.ndarray:
    fl = tp.flight
    # small enough that the X-15's slowly divergent spiral keeps it in its envelope for 60 s
    return make_state(params, V=fl["V"], altitude=fl["altitude"], alpha=fl["alpha"] + 0.5 * DEG,
                      beta=fl["beta"] + 0.25 * DEG, phi=fl["phi"], theta=fl["theta"], psi=fl["psi"],
                      p=0.5 * DEG, q=0.25 * DEG, r=-0.25 * DEG, controls=tp.u)


def _ours(params: Params, x0, controls, duration, dt, log=None) -> dict:
    if log is None:
        log = simulate(params, x0, controls, duration, dt)
    if not log.completed:
        raise CrossCheckError(f"our flight stopped early: {log.status}")
    out = {"t": log.t, "altitude": log["h"]}
    for s in TRAJ_STATES:
        if s != "altitude":
            out[s] = log[s]
    return out


def _maxdiff(a: dict, b: dict, step_a: int = 1, step_b: int = 1) -> dict:
    out = {}
    for s in TRAJ_STATES:
        d = np.asarray(a[s])[::step_a] - np.asarray(b[s])[::step_b]
        if s in ("phi", "psi"):
            d = wrap_angle(np.asarray(d))
        out[s] = float(np.max(np.abs(d)))
    return out


def check_trajectory(name: str, ac: Aircraft, tp, x0: np.ndarray, controls, duration: float, dt: float,
                     workdir: Path, radius: float) -> tuple[Check, dict]:
    """One trajectory: ours against JSBSim, with JSBSim's and our integration errors and the planet's.

    Returns
    -------
    (Check, dict)
        The check and the traces (``ours``, ``jsbsim``) for plotting.
    """
    params = tp.params
    k = 4
    note = ""
    first = simulate(params, x0, controls, duration, dt / k)
    if not first.completed:  # compare up to where our flight left the envelope
        t_end = math.floor(first.t[-1] / dt) * dt
        if t_end < 10 * dt:
            raise CrossCheckError(f"{name}: our flight left the envelope at once ({first.status})")
        note = f" (stopped at {t_end:g} s: {first.status})"
        duration = t_end
        first = None
    model = export_jsbsim(ac, workdir / "main", planet_radius_ft=radius)
    small = export_jsbsim(ac, workdir / "small", planet_radius_ft=radius / 10)
    ctrl = controls

    def fly(m, step, lat0=0.0, lon0=0.0):
        return JSBSimSession(m, ac, step, lat0=lat0, lon0=lon0).fly(x0, ctrl, duration)

    j1 = fly(model, dt)
    j2 = fly(model, dt / 2)
    j_small = fly(small, dt)
    j_moved = fly(model, dt, lat0=0.7, lon0=1.1)
    o1 = _ours(params, x0, ctrl, duration, dt / k, first)
    o2 = _ours(params, x0, ctrl, duration, dt / (2 * k))
    d = _maxdiff(o1, j1, step_a=k)
    e = _maxdiff(j1, j2, step_b=2)
    o = _maxdiff(o1, o2, step_b=2)
    curv = _maxdiff(j1, j_small)
    moved = _maxdiff(j1, j_moved)
    rows = {}
    ok = True
    for s in TRAJ_STATES:
        planet = curv[s] / 9.0 + moved[s]
        tol = 3.0 * (e[s] + o[s] + planet) + 1e-12
        rows[s] = {"difference": d[s], "jsbsim_error": e[s], "ours_error": o[s], "planet": planet,
                   "planet_curvature": curv[s] / 9.0, "planet_roundoff": moved[s], "tolerance": tol}
        ok = ok and d[s] <= tol
    worst = max(TRAJ_STATES, key=lambda s: rows[s]["difference"] / rows[s]["tolerance"])
    r = rows[worst]
    summary = (f"{duration:g} s{note} at 1/{1 / dt:.0f} s: largest difference/tolerance {worst} "
               f"{r['difference']:.1e} / {r['tolerance']:.1e} (JSBSim err {r['jsbsim_error']:.1e}, "
               f"planet {r['planet']:.1e}); V {rows['V']['difference']:.1e} ft/s, alpha "
               f"{rows['alpha']['difference']:.1e} rad")
    return Check(f"trajectory {name}", "pass" if ok else "fail", summary,
                 {"states": rows, "dt_jsbsim": dt, "dt_ours": dt / k, "duration": duration,
                  "planet_radius_ft": radius}), {"ours": o1, "jsbsim": j1, "step": k}


def plot_overlay(traces: dict[str, dict], path: str | Path, title: str) -> Path:
    """Write a PNG: ours (lines) over JSBSim (dashes) for each trajectory, with the differences."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sig = (("V", "ft/s", 1.0), ("alpha", "deg", 1 / DEG), ("beta", "deg", 1 / DEG), ("p", "deg/s", 1 / DEG),
           ("q", "deg/s", 1 / DEG), ("r", "deg/s", 1 / DEG), ("phi", "deg", 1 / DEG),
           ("theta", "deg", 1 / DEG), ("altitude", "ft", 1.0))
    names = list(traces)
    fig, axes = plt.subplots(len(sig), 2 * len(names), figsize=(6.5 * len(names), 2.0 * len(sig)),
                             sharex=True, squeeze=False)
    for c, n in enumerate(names):
        tr = traces[n]
        o, j, k = tr["ours"], tr["jsbsim"], tr["step"]
        for r, (s, unit, scale) in enumerate(sig):
            ax = axes[r, 2 * c]
            ax.plot(o["t"], o[s] * scale, lw=1.6, color="C0", label="flightsim (RK4)")
            ax.plot(j["t"], j[s] * scale, lw=1.0, ls="--", color="C3", label="JSBSim (AB4)")
            ax.set_ylabel(f"{s} [{unit}]", fontsize=8)
            ax.tick_params(labelsize=7)
            dd = np.abs(np.asarray(o[s])[::k] - np.asarray(j[s])) * scale
            if s in ("phi", "psi"):
                dd = np.abs(wrap_angle(np.asarray(o[s])[::k] - np.asarray(j[s]))) * scale
            ax2 = axes[r, 2 * c + 1]
            ax2.semilogy(j["t"], np.maximum(dd, 1e-16), lw=0.8, color="k")
            ax2.set_ylabel(f"|diff| [{unit}]", fontsize=8)
            ax2.tick_params(labelsize=7)
            if r == 0:
                ax.set_title(f"{n}", fontsize=10)
                ax2.set_title(f"{n}: |flightsim - JSBSim|", fontsize=10)
                ax.legend(fontsize=7, loc="best")
        axes[-1, 2 * c].set_xlabel("t [s]")
        axes[-1, 2 * c + 1].set_xlabel("t [s]")
    fig.suptitle(title, fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.985))
    path = Path(path)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


# ----------------------------------------------------------------------------- all together
def crosscheck(aircraft: str | Path | Aircraft, *, short: bool = False, png: str | Path | None = None,
               workdir: str | Path | None = None, duration: float | None = None, dt: float | None = None,
               n_states: int | None = None, seed: int = 0, speed_ft_s: float | None = None,
               altitude_ft: float | None = None, gamma_deg: float | None = None) -> CrossCheckReport:
    """Run every cross-check of one aircraft against JSBSim.

    Parameters
    ----------
    aircraft : str, Path or Aircraft
        A shipped aircraft's name, a file, or an Aircraft.
    speed_ft_s, altitude_ft, gamma_deg : float, optional
        The condition to trim and fly at; default: the aircraft's [reference] speed,
        altitude (else 0) and gamma (else 0). A speed is needed from one or the other.
    short : bool
        The CI version: 5 states, 5 s trajectories at 1/120 s (defaults otherwise:
        20 states, 60 s at 1/240 s).
    png : str or Path, optional
        Where to write the trajectory overlay (none when None).
    workdir : str or Path, optional
        Where to write the exported JSBSim models (a temporary folder by default).
    duration, dt, n_states : optional
        Override the trajectory length (s), JSBSim's step (s) and the number of random states.
    seed : int
        Random states' seed.

    Returns
    -------
    CrossCheckReport
    """
    t_start = time.perf_counter()
    os.environ.setdefault("JSBSIM_DEBUG", "0")
    ac = aircraft if isinstance(aircraft, Aircraft) else load_aircraft(aircraft)
    ac = with_condition(ac, speed_ft_s, altitude_ft, gamma_deg)
    duration = duration if duration is not None else (5.0 if short else 60.0)
    dt = dt if dt is not None else (1 / 120 if short else 1 / 240)
    n_states = n_states if n_states is not None else (5 if short else 20)
    if not (duration > 0 and dt > 0 and n_states > 0):
        raise CrossCheckError(f"duration, dt and n_states must be positive (got {duration}, {dt}, "
                              f"{n_states})")
    speed, alt, gam = _reference(ac)
    radius = planet_radius_for(speed, duration)
    tmp = None
    if workdir is None:
        tmp = tempfile.TemporaryDirectory(prefix="flightsim-jsbsim-")
        workdir = tmp.name
    work = Path(workdir)
    try:
        # states, trims and linearizations want JSBSim's position resolution (R x 1.1e-16 ft) fine:
        # a 1e10 ft planet resolves 2e-6 ft; only the trajectories need a flatter one
        model = export_jsbsim(ac, work / "checks", planet_radius_ft=CHECK_PLANET_RADIUS_FT)
        session = JSBSimSession(model, ac, dt)
        checks = [check_forces(session, n_states, seed)]
        trim_check, tp = check_trim(session)
        checks.append(trim_check)
        checks.append(check_linearization(session, tp))
        traces = {}
        if tp is None:
            checks.append(Check("trajectories", "pending", "need our trim (flightsim.analysis.trim)"))
        else:
            for name, x0, ctrl in (
                ("free", _free_start(tp.params, tp), lambda t, u=tp.u: u),
                ("doublet", tp.x, _doublets(ac, tp.u, tp.params)),
            ):
                c, tr = check_trajectory(name, ac, tp, x0, ctrl, duration, dt, work / name, radius)
                checks.append(c)
                traces[name] = tr
        png_path = None
        if png is not None and traces:
            png_path = str(plot_overlay(traces, png, f"{ac.name}: flightsim vs JSBSim"))
    finally:
        if tmp is not None:
            tmp.cleanup()
    settings = {"dt_jsbsim": dt, "integrators": HIGH_ORDER, "duration": duration, "n_states": n_states,
                "trajectory_planet_radius_ft": radius, "check_planet_radius_ft": CHECK_PLANET_RADIUS_FT,
                "short": short,
                "equilibrium_property": EQUILIBRIUM_PROPERTY}
    return CrossCheckReport(ac.name, checks, settings, png_path, time.perf_counter() - t_start)


# ----------------------------------------------------------------------------- benchmark helper
def jsbsim_steps_per_second(model: str = "f16", dt: float = 1 / 120, seconds: float = 10.0) -> float:
    """Frames per second of JSBSim's stock ``model`` in free flight with its default integrators.

    Parameters
    ----------
    model : str
        A stock JSBSim aircraft (``jsbsim.get_default_root_dir()``).
    dt : float
        Frame time, s.
    seconds : float
        Simulated time to run (after ``run_ic``).

    Returns
    -------
    float
        Frames per wall-clock second (``run()`` only; no property reads).
    """
    import jsbsim

    if not (dt > 0 and seconds > 0):
        raise CrossCheckError(f"dt and seconds must be positive (got {dt}, {seconds})")
    os.environ.setdefault("JSBSIM_DEBUG", "0")
    fdm = jsbsim.FGFDMExec(None)
    fdm.set_debug_level(0)
    fdm.set_dt(dt)
    if not fdm.load_model(model):
        raise CrossCheckError(f"JSBSim has no stock aircraft {model!r}")
    fdm["ic/h-sl-ft"] = 10000.0
    fdm["ic/vc-kts"] = 300.0
    fdm["ic/gamma-deg"] = 0.0
    fdm.run_ic()
    n = max(1, int(round(seconds / dt)))
    t = time.perf_counter()
    for _ in range(n):
        fdm.run()
    return n / (time.perf_counter() - t)
