"""Trimming a stock JSBSim aircraft: FGTrim, then a Newton polish to flightsim's residual level.

FGTrim (``do_trim(1)``, full mode) stops at its own tolerances (about 1e-3 ft/s^2 on
wdot for the X15 at Mach 6); flightsim's trim stops at 1e-10. :func:`trim_stock`
starts where FGTrim stops and solves the six body accelerations (udot, vdot, wdot in
ft/s^2, pdot, qdot, rdot in rad/s^2) for alpha, phi, the pitch trim, the throttle
(every engine alike), the aileron and the rudder commands by Newton's method with a
central-difference Jacobian through the property tree (each evaluation: the initial
condition written, ``run_ic()``, the FCS and the engines settled with integration
suspended and JSBSim's trim status on). Speed, altitude, flight-path angle, heading,
sideslip (FGTrim's) and position stay as asked; theta follows from alpha, phi and
gamma as JSBSim's initial condition computes it.
"""

from __future__ import annotations

import math

import numpy as np
from flightsim.jsbsim.plant import JSBSimPlant, JSBSimPlantError
from flightsim.jsbsim.stock_start import (
    ACCELERATIONS,
    STOCK_CMDS,
    STOCK_IC,
    StockTrim,
    steady,
    tank_properties,
)
from flightsim.jsbsim.stock_x15 import STABILIZER_CM_PER_UNIT, X15_THRUST_PROPERTY

#: the polish stops when the largest acceleration is at most this (flightsim's trim tolerance)
TOLERANCE = 1e-10
#: Newton iterations at most
MAX_ITERATIONS = 12
#: central-difference step of the polish's Jacobian (rad; command units)
JACOBIAN_STEP = 1e-6


def _altitude_for_qbar(fdm, speed: float, qbar: float, h0: float) -> float:
    """Altitude (ft) where JSBSim's atmosphere gives ``qbar`` at ``speed`` (secant on log qbar)."""
    fdm["ic/vt-fps"] = speed
    h = h0
    for _ in range(30):
        fdm["ic/h-sl-ft"] = h
        fdm.run_ic()
        q = fdm["aero/qbar-psf"]
        if abs(q / qbar - 1.0) < 1e-12:
            return h
        fdm["ic/h-sl-ft"] = h + 100.0
        fdm.run_ic()
        q2 = fdm["aero/qbar-psf"]
        h = h + 100.0 * math.log(qbar / q) / math.log(q2 / q)
    raise JSBSimPlantError(f"no altitude gives qbar {qbar} psf at {speed} ft/s in JSBSim's atmosphere")


def _commands(plant: JSBSimPlant) -> tuple[str, ...]:
    """Every command property a stock trim sets (the standard ones and each engine's throttle)."""
    extra = plant.channels["throttle"].others if "throttle" in plant.channels else ()
    return STOCK_CMDS + tuple(extra)


def _throttles(plant: JSBSimPlant) -> tuple[str, ...]:
    return ("fcs/throttle-cmd-norm[0]",) + tuple(plant.channels["throttle"].others)


class _Polish:
    """The six accelerations as a function of (alpha, phi, pitch trim, throttle, aileron, rudder)."""

    def __init__(self, plant: JSBSimPlant):
        f = plant.fdm
        self.f = f
        self.fixed = {"vt-fps": f["velocities/vt-fps"], "h-sl-ft": f["position/h-sl-ft"],
                      "lat-geod-rad": f["position/lat-geod-rad"], "long-gc-rad": f["position/long-gc-rad"],
                      "gamma-rad": f["flight-path/gamma-rad"], "beta-rad": f["aero/beta-rad"],
                      "psi-true-rad": f["attitude/psi-rad"]}
        self.throttles = _throttles(plant)
        self.cmds = ("fcs/pitch-trim-cmd-norm", None, "fcs/aileron-cmd-norm", "fcs/rudder-cmd-norm")

    def start(self) -> np.ndarray:
        f = self.f
        return np.array([f["aero/alpha-rad"], f["attitude/phi-rad"], f["fcs/pitch-trim-cmd-norm"],
                         f[self.throttles[0]], f["fcs/aileron-cmd-norm"], f["fcs/rudder-cmd-norm"]])

    def set(self, z: np.ndarray) -> None:
        f = self.f
        fx = self.fixed
        for k in ("lat-geod-rad", "long-gc-rad", "h-sl-ft", "vt-fps", "psi-true-rad", "gamma-rad"):
            f[f"ic/{k}"] = fx[k]
        f["ic/alpha-rad"] = float(z[0])
        f["ic/beta-rad"] = fx["beta-rad"]
        f["ic/phi-rad"] = float(z[1])
        for k in ("p", "q", "r"):
            f[f"ic/{k}-rad_sec"] = 0.0
        f["fcs/pitch-trim-cmd-norm"] = float(z[2])
        for t in self.throttles:
            f[t] = float(z[3])
        f["fcs/aileron-cmd-norm"] = float(z[4])
        f["fcs/rudder-cmd-norm"] = float(z[5])
        f.run_ic()
        steady(f)

    def __call__(self, z: np.ndarray) -> np.ndarray:
        self.set(z)
        return np.array([self.f[f"accelerations/{k}"] for k in ACCELERATIONS])


def polish(plant: JSBSimPlant) -> tuple[float, int]:
    """Newton on FGTrim's result (see the module docstring); leaves JSBSim at the best point.

    Returns
    -------
    (residual, iterations) : tuple
        The largest absolute acceleration reached and the Newton steps taken.
    """
    pr = _Polish(plant)
    z = pr.start()
    r = pr(z)
    best, best_z = float(np.max(np.abs(r))), z.copy()
    it = 0
    h = JACOBIAN_STEP
    while best > TOLERANCE and it < MAX_ITERATIONS:
        J = np.empty((6, 6))
        for j in range(6):
            e = np.zeros(6)
            e[j] = h
            J[:, j] = (pr(z + e) - pr(z - e)) / (2.0 * h)
        dz = np.linalg.lstsq(J, -r, rcond=None)[0]
        it += 1
        step = 1.0
        for _ in range(6):  # damped: keep a step that reduces the residual
            zt = z + step * dz
            rt = pr(zt)
            if np.max(np.abs(rt)) < best:
                break
            step *= 0.5
        else:
            break
        z, r = zt, rt
        best, best_z = float(np.max(np.abs(r))), z.copy()
    pr.set(best_z)
    return best, it


def trim_stock(plant: JSBSimPlant, speed_ft_s: float | None = None, *, mach: float | None = None,
               altitude_ft: float | None = None, qbar_psf: float | None = None, gamma_deg: float = 0.0,
               latitude_deg: float = 0.0, heading_deg: float = 0.0, alpha_guess_deg: float = 5.0,
               polish_trim: bool = True) -> StockTrim:
    """Trim a stock plant in steady straight flight: FGTrim (full mode), then :func:`polish`.

    Parameters
    ----------
    plant : JSBSimPlant
        From :func:`flightsim.jsbsim.stock.stock_plant`.
    speed_ft_s, mach : float
        True airspeed (ft/s) or Mach number (one of them).
    altitude_ft, qbar_psf : float
        Altitude above sea level (ft), or the dynamic pressure (psf) that picks it in
        JSBSim's atmosphere at the speed (one of them).
    gamma_deg, latitude_deg, heading_deg : float
        Flight-path angle, and where and which way on JSBSim's rotating WGS-84 Earth.
    alpha_guess_deg : float
        FGTrim's starting alpha.
    polish_trim : bool
        Run the Newton polish (else FGTrim's result as it stops).

    Returns
    -------
    StockTrim
        With ``flight["residual"]`` (largest acceleration), ``flight["fgtrim_residual"]``
        and ``flight["polish_iterations"]``.

    Raises
    ------
    JSBSimPlantError
        For a bad condition or when FGTrim fails.
    """
    if plant.kind != "stock":
        raise JSBSimPlantError(f"trim_stock: expected a stock plant, got a {plant.kind} one")
    if (speed_ft_s is None) == (mach is None):
        raise JSBSimPlantError("trim_stock: give one of speed_ft_s and mach")
    if (altitude_ft is None) == (qbar_psf is None):
        raise JSBSimPlantError("trim_stock: give one of altitude_ft and qbar_psf")
    for k, v in (("speed_ft_s", speed_ft_s), ("mach", mach), ("qbar_psf", qbar_psf)):
        if v is not None and not (math.isfinite(v) and v > 0):
            raise JSBSimPlantError(f"{k}: expected a positive number, got {v}")
    for k, v in (("altitude_ft", altitude_ft), ("gamma_deg", gamma_deg), ("latitude_deg", latitude_deg),
                 ("heading_deg", heading_deg), ("alpha_guess_deg", alpha_guess_deg)):
        if v is not None and not math.isfinite(v):
            raise JSBSimPlantError(f"{k}: expected a finite number, got {v}")
    f = plant.fdm
    if f.integration_suspended():
        f.resume_integration()
    if f.get_delta_t() != plant.dt:
        f.set_dt(plant.dt)
    for c in _commands(plant):
        f[c] = 0.0
    for k in ("p", "q", "r"):
        f[f"ic/{k}-rad_sec"] = 0.0
    f["ic/lat-geod-deg"] = latitude_deg
    f["ic/long-gc-deg"] = 0.0
    f["ic/psi-true-deg"] = heading_deg
    f["ic/gamma-deg"] = gamma_deg
    f["ic/alpha-deg"] = alpha_guess_deg
    f["ic/beta-deg"] = 0.0
    f["ic/phi-deg"] = 0.0
    if mach is not None:
        f["ic/h-sl-ft"] = altitude_ft if altitude_ft is not None else 30000.0
        f["ic/mach"] = mach
        f.run_ic()
        speed_ft_s = f["velocities/vt-fps"]
    if qbar_psf is not None:
        ref = plant.params.aircraft.reference
        h0 = ref["altitude"].value if "altitude" in ref else 30000.0
        altitude_ft = _altitude_for_qbar(f, speed_ft_s, qbar_psf, h0)
    f["ic/h-sl-ft"] = altitude_ft
    if mach is not None:
        f["ic/mach"] = mach
    else:
        f["ic/vt-fps"] = speed_ft_s
    f["ic/gamma-deg"] = gamma_deg
    f.run_ic()
    if plant.meta.get("engines"):  # after run_ic(), which leaves the engines as they were
        f["propulsion/set-running"] = -1
        f.run_ic()
    try:
        f.do_trim(1)
    except Exception as exc:  # JSBSim raises a bare runtime error
        what = f"mach {mach:g}" if mach is not None else f"{speed_ft_s:g} ft/s"
        raise JSBSimPlantError(f"FGTrim could not trim {plant.params.aircraft.name} at {what}, "
                               f"{altitude_ft:.6g} ft, gamma {gamma_deg:g} deg: {exc}") from None
    steady(f)
    fg_res = float(max(abs(f[f"accelerations/{k}"]) for k in ACCELERATIONS))
    res, iters = polish(plant) if polish_trim else (fg_res, 0)
    ic = {k: f[p] for k, p in STOCK_IC}
    cmds = {c: f[c] for c in _commands(plant)}
    acc = {k: f[f"accelerations/{k}"] for k in ACCELERATIONS}
    flight = {"V": f["velocities/vt-fps"], "V_ft_s": f["velocities/vt-fps"],
              "altitude_ft": f["position/h-sl-ft"], "qbar_psf": f["aero/qbar-psf"],
              "mach": f["velocities/mach"], "alpha_deg": f["aero/alpha-deg"],
              "beta_deg": f["aero/beta-deg"], "phi_deg": math.degrees(f["attitude/phi-rad"]),
              "theta_deg": math.degrees(f["attitude/theta-rad"]),
              "gamma_deg": f["flight-path/gamma-deg"], "throttle": f["fcs/throttle-cmd-norm[0]"],
              "pitch_trim": f["fcs/pitch-trim-cmd-norm"], "elevator_rad": f["fcs/elevator-pos-rad"],
              "aileron_rad": f["fcs/left-aileron-pos-rad"], "rudder_rad": f["fcs/rudder-pos-rad"],
              "weight_lbf": f["inertia/weight-lbs"], "residual": res, "fgtrim_residual": fg_res,
              "polish_iterations": iters}
    if plant.meta.get("model", "").startswith("JSBSim stock X15"):
        flight.update({"stabilizer_trim": f["fcs/pitch-trim-cmd-norm"],
                       "stabilizer_Cm": STABILIZER_CM_PER_UNIT * f["fcs/pitch-trim-cmd-norm"],
                       "thrust_lbf": f[X15_THRUST_PROPERTY]})
    else:
        flight["thrust_lbf"] = sum(f[p] for p in plant.properties if p.endswith("/thrust-lbs"))
    req = {"speed_ft_s": speed_ft_s, "mach": mach, "altitude_ft": altitude_ft, "qbar_psf": qbar_psf,
           "gamma_deg": gamma_deg, "latitude_deg": latitude_deg, "heading_deg": heading_deg}
    tanks = {t: f[t] for t in tank_properties(f)}
    return StockTrim(req, ic, cmds, acc, flight, id(plant), tanks=tanks)


def trim_stock_x15(plant: JSBSimPlant, speed_ft_s: float = 6000.0, qbar_psf: float = 200.0,
                   gamma_deg: float = 0.0, latitude_deg: float = 0.0, heading_deg: float = 0.0,
                   alpha_guess_deg: float = 15.0, polish_trim: bool = True) -> StockTrim:
    """Trim JSBSim's X15 near Parashar's condition (:func:`trim_stock` at 6,000 ft/s, 200 psf).

    The altitude is where JSBSim's standard atmosphere gives ``qbar_psf`` at
    ``speed_ft_s``; FGTrim finds alpha, throttle, the stabilizer trim and the lateral
    trims with the rates at zero, and the polish takes the accelerations to 1e-10. The
    angle of attack is the stock lift curve's (about 15.5 deg), not the thesis's 20 deg.
    On JSBSim's rotating WGS-84 Earth, the default start (equator, heading north) has no
    horizontal Coriolis force.

    Raises
    ------
    JSBSimPlantError
        If FGTrim fails, or the plant is not the stock X15.
    """
    if plant.kind != "stock" or not plant.meta.get("model", "").startswith("JSBSim stock X15"):
        raise JSBSimPlantError(f"trim_stock_x15: expected a stock X15 plant, got {plant.meta.get('model')!r}")
    return trim_stock(plant, speed_ft_s, qbar_psf=qbar_psf, gamma_deg=gamma_deg, latitude_deg=latitude_deg,
                      heading_deg=heading_deg, alpha_guess_deg=alpha_guess_deg, polish_trim=polish_trim)
