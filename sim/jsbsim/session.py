"""A JSBSim instance of an exported aircraft, in flightsim's atmosphere and state conventions.

The one session the cross-check (:mod:`flightsim.jsbsim.crosscheck`) and the JSBSim plant
(:mod:`flightsim.jsbsim.plant`) both fly: our state set into JSBSim and read back, on a flat
planet of the radius :func:`planet_radius_for` picks.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from flightsim.core.aircraft import Aircraft
from flightsim.core.atmosphere import us76
from flightsim.core.params import Params
from flightsim.core.state import euler_from_quaternion, make_state
from flightsim.jsbsim.export_model import JSBSimModel, thrust_property

#: Adams-Bashforth 4 for all four of JSBSim's integrators
HIGH_ORDER = (5, 5, 5, 5)
#: the ratio of specific heats JSBSim's speed of sound uses
_GAMMA = 1.4


class CrossCheckError(ValueError):
    """A cross-check that cannot be run as asked (bad option, JSBSim refusing the model)."""


def _dcm_321(phi, theta, psi) -> np.ndarray:
    """C_b<-n from 3-2-1 Euler angles; arrays give a (..., 3, 3) stack."""
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    return np.stack([
        np.stack([ct * cp, ct * sp, -st], -1),
        np.stack([sf * st * cp - cf * sp, sf * st * sp + cf * cp, sf * ct], -1),
        np.stack([cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct], -1),
    ], -2)


def _dcm_ned_ecef(lat, lon) -> np.ndarray:
    """C_n<-e of the local North-East-Down frame on a sphere at (lat, lon)."""
    sl, cl = np.sin(lat), np.cos(lat)
    so, co = np.sin(lon), np.cos(lon)
    z = np.zeros_like(sl)
    return np.stack([
        np.stack([-sl * co, -sl * so, cl], -1),
        np.stack([-so, co, z], -1),
        np.stack([-cl * co, -cl * so, -sl], -1),
    ], -2)


class JSBSimSession:
    """A JSBSim instance of an exported aircraft, in flightsim's atmosphere and state conventions.

    Parameters
    ----------
    model : JSBSimModel
        The exported aircraft (with a flat planet).
    aircraft : Aircraft
    dt : float
        Frame time, s.
    integrators : tuple of 4 int
        JSBSim's integrator codes (:data:`HIGH_ORDER` by default).
    lat0, lon0 : float
        Where on the planet the flight starts, rad (the origin of the flat frame).
    """

    _STATE_PROPS = ("velocities/vt-fps", "aero/alpha-rad", "aero/beta-rad", "velocities/p-rad_sec",
                    "velocities/q-rad_sec", "velocities/r-rad_sec", "attitude/phi-rad",
                    "attitude/theta-rad", "attitude/psi-rad", "position/ecef-x-ft", "position/ecef-y-ft",
                    "position/ecef-z-ft")

    def __init__(self, model: JSBSimModel, aircraft: Aircraft, dt: float,
                 integrators: tuple[int, int, int, int] = HIGH_ORDER, lat0: float = 0.0, lon0: float = 0.0):
        if model.planet is None:
            raise CrossCheckError("the cross-check needs a model exported with flat_planet=True")
        self.model = model
        self.aircraft = aircraft
        self.dt = dt
        self.fdm = model.load(dt, integrators)
        self.radius = float(model.planet["radius_ft"])
        self.lat0, self.lon0 = lat0, lon0
        self._vapor_ppm: float | None = None
        self.atmosphere_raw: dict | None = None
        self._cmd = [(cp.commands, i) for i, cp in enumerate(model.controls.values())]

    def __getitem__(self, prop: str) -> float:
        return self.fdm[prop]

    # --- commands and initial conditions
    def write_commands(self, u: np.ndarray) -> None:
        """Write commands (flightsim's input vector) to the command properties; trims to 0."""
        f = self.fdm
        for cmds, i in self._cmd:
            f[cmds[0]] = float(u[i])
            for c in cmds[1:]:
                f[c] = 0.0

    def set_ic(self, x: np.ndarray, u: np.ndarray) -> None:
        """Write a flightsim state and inputs as JSBSim initial conditions (no run)."""
        f = self.fdm
        phi, theta, psi = euler_from_quaternion(x[6:10])
        h = -float(x[2])
        rr = self.radius + h
        f["ic/lat-gc-rad"] = self.lat0 + float(x[0]) / rr
        f["ic/long-gc-rad"] = self.lon0 + float(x[1]) / (rr * math.cos(self.lat0))
        f["ic/h-sl-ft"] = h
        f["ic/phi-rad"] = phi
        f["ic/theta-rad"] = theta
        f["ic/psi-true-rad"] = psi
        f["ic/u-fps"], f["ic/v-fps"], f["ic/w-fps"] = (float(v) for v in x[3:6])
        f["ic/p-rad_sec"], f["ic/q-rad_sec"], f["ic/r-rad_sec"] = (float(v) for v in x[10:13])
        self.write_commands(u)

    def run_ic(self) -> None:
        """JSBSim's ``run_ic()``; its failure raises CrossCheckError."""
        if not self.fdm.run_ic():
            raise CrossCheckError("JSBSim's run_ic() failed")

    def converge_alphadot(self, max_runs: int = 40) -> int:
        """Re-evaluate with integration suspended until JSBSim's alphadot and betadot settle.

        JSBSim computes alphadot from the previous frame's accelerations; repeating the
        frame at a fixed state iterates to flightsim's exact (implicit) value.

        Returns
        -------
        int
            Frames run.
        """
        f = self.fdm
        f.suspend_integration()
        try:
            prev = (f["aero/alphadot-rad_sec"], f["aero/betadot-rad_sec"])
            for k in range(1, max_runs + 1):
                f.run()
                cur = (f["aero/alphadot-rad_sec"], f["aero/betadot-rad_sec"])
                if all(abs(a - b) <= 1e-16 * max(1.0, abs(a)) for a, b in zip(cur, prev, strict=True)):
                    return k
                prev = cur
            return max_runs
        finally:
            f.resume_integration()

    def _calibrate_gas_constant(self) -> None:
        """Match JSBSim's gas constant to US76's with its water-vapour fraction (once)."""
        f = self.fdm
        h = f["position/h-sl-ft"]
        T, P, rho, a = us76(h)
        self.atmosphere_raw = {"altitude_ft": h, "rho": f["atmosphere/rho-slugs_ft3"] / rho - 1.0,
                               "a": f["atmosphere/a-fps"] / a - 1.0, "p": f["atmosphere/P-psf"] / P - 1.0,
                               "T": f["atmosphere/T-R"] / T - 1.0}
        f["atmosphere/vapor-fraction-ppm"] = 0.0
        self.run_ic()
        r_dry = f["atmosphere/a-fps"] ** 2 / (_GAMMA * f["atmosphere/T-R"])
        probe = 10.0  # ppm, under JSBSim's cap of 38 ppm above 16 km
        f["atmosphere/vapor-fraction-ppm"] = probe
        self.run_ic()
        r_probe = f["atmosphere/a-fps"] ** 2 / (_GAMMA * f["atmosphere/T-R"])
        m = probe * 1e-6
        r_water = (r_probe * (1.0 + m) - r_dry) / m
        r_us76 = a * a / (_GAMMA * T)
        ppm = (r_us76 - r_dry) / (r_water - r_us76) * 1e6
        if not 0.0 <= ppm < 38.0:
            raise CrossCheckError(f"cannot match JSBSim's gas constant to US76 (needs {ppm:.3g} ppm of "
                                  "water vapour; JSBSim allows 0 to 38)")
        self._vapor_ppm = ppm
        f["atmosphere/vapor-fraction-ppm"] = ppm

    def match_atmosphere(self) -> dict:
        """Make JSBSim's density, pressure and speed of sound US76's at the current altitude.

        Returns
        -------
        dict
            Remaining relative differences (``rho``, ``a``, ``p``, ``T``) and the altitude.
        """
        f = self.fdm
        if self._vapor_ppm is None:
            self._calibrate_gas_constant()
        self.run_ic()
        h = f["position/h-sl-ft"]
        # JSBSim's temperature breakpoints are rounded to 1e-4 ft (1e-10 in T): a bias removes it
        f["atmosphere/delta-T"] = f["atmosphere/delta-T"] + us76(h)[0] - f["atmosphere/T-R"]
        self.run_ic()
        P = us76(h)[1]
        f["atmosphere/P-sl-psf"] = f["atmosphere/P-sl-psf"] * P / f["atmosphere/P-psf"]
        self.run_ic()
        T, P, rho, a = us76(f["position/h-sl-ft"])
        return {"altitude_ft": f["position/h-sl-ft"], "rho": f["atmosphere/rho-slugs_ft3"] / rho - 1.0,
                "a": f["atmosphere/a-fps"] / a - 1.0, "p": f["atmosphere/P-psf"] / P - 1.0,
                "T": f["atmosphere/T-R"] / T - 1.0}

    def initialize(self, x: np.ndarray, u: np.ndarray, converge: bool = True) -> dict:
        """Put JSBSim at a flightsim state: initial conditions, matched atmosphere, settled alphadot.

        Returns
        -------
        dict
            The atmosphere residual (:meth:`match_atmosphere`).
        """
        self.set_ic(x, u)
        self.run_ic()
        atm = self.match_atmosphere()
        if converge:
            self.converge_alphadot()
            self.run_ic()  # starts the integrators' history from the settled derivatives
        return atm

    # --- reading JSBSim
    def gravity(self) -> float:
        """JSBSim's gravity at the current position, ft/s^2."""
        return self.fdm["accelerations/gravity-ft_sec2"]

    def state(self, params: Params, u: np.ndarray) -> np.ndarray:
        """The current JSBSim state as a flightsim state (auxiliary states in equilibrium with u)."""
        f = self.fdm
        return make_state(params, V=f["velocities/vt-fps"], altitude=f["position/h-sl-ft"],
                          alpha=f["aero/alpha-rad"], beta=f["aero/beta-rad"], phi=f["attitude/phi-rad"],
                          theta=f["attitude/theta-rad"], psi=f["attitude/psi-rad"],
                          p=f["velocities/p-rad_sec"], q=f["velocities/q-rad_sec"],
                          r=f["velocities/r-rad_sec"], controls=u)

    def accelerations(self) -> np.ndarray:
        """udot, vdot, wdot (ft/s^2) and pdot, qdot, rdot (rad/s^2), body axes."""
        f = self.fdm
        return np.array([f[f"accelerations/{c}dot-ft_sec2"] for c in "uvw"]
                        + [f[f"accelerations/{c}dot-rad_sec2"] for c in "pqr"])

    def forces(self) -> dict[str, np.ndarray]:
        """Total force (lbf) and moment about the CG (ft lbf), body axes, and thrust per engine."""
        f = self.fdm
        return {"F": np.array([f[f"forces/fb{c}-total-lbs"] for c in "xyz"]),
                "M": np.array([f[f"moments/{c}-total-lbsft"] for c in "lmn"]),
                "thrust": np.array([f[thrust_property(e.name)] for e in self.aircraft.engines])}

    # --- flying
    def fly(self, x0: np.ndarray, controls: Callable[[float], np.ndarray], duration: float) -> dict:
        """Fly from a flightsim state with commands ``controls(t)`` held over each frame.

        JSBSim applies a command one frame after it is written, so the command for the
        frame starting at t_k is written before the ``run()`` that ends at t_k.

        Returns
        -------
        dict
            ``t`` and every signal of :data:`TRAJ_STATES` in the flat frame of the start.
        """
        self.initialize(x0, controls(0.0))
        f = self.fdm
        n = int(round(duration / self.dt))
        props = self._STATE_PROPS
        rec = np.empty((n + 1, len(props)))
        rec[0] = [f[p] for p in props]
        for k in range(1, n + 1):
            self.write_commands(controls(k * self.dt))
            f.run()
            rec[k] = [f[p] for p in props]
        return self._flat_frame(rec, n)

    def _flat_frame(self, rec: np.ndarray, n: int) -> dict:
        """Positions and Euler angles in the fixed NED frame at the start (the flat frame)."""
        r = rec[:, 9:12]
        lat = np.arctan2(r[:, 2], np.hypot(r[:, 0], r[:, 1]))
        lon = np.arctan2(r[:, 1], r[:, 0])
        c0 = _dcm_ned_ecef(np.array(self.lat0), np.array(self.lon0))
        o = -self.radius * c0[2]  # the sea-level point under the start, ECEF
        d = r - o
        c = _dcm_321(rec[:, 6], rec[:, 7], rec[:, 8]) @ _dcm_ned_ecef(lat, lon) @ c0.T
        out = {"t": self.dt * np.arange(n + 1)}
        for i, s in enumerate(("V", "alpha", "beta", "p", "q", "r")):
            out[s] = rec[:, i]
        out["phi"] = np.arctan2(c[:, 1, 2], c[:, 2, 2])
        out["theta"] = -np.arcsin(np.clip(c[:, 0, 2], -1.0, 1.0))
        out["psi"] = np.arctan2(c[:, 0, 1], c[:, 0, 0])
        out["north"] = d @ c0[0]
        out["east"] = d @ c0[1]
        out["altitude"] = -(d @ c0[2])
        return out


def planet_radius_for(speed_ft_s: float, duration_s: float) -> float:
    """A flat-planet radius for a flight: about 1e6 times its length, as a power of ten.

    The radius trades the planet's curvature (a straight path rises d^2 / 2R, the
    vertical turns by d / R over a distance d) against JSBSim's position resolution
    (R x 1.1e-16 ft, since it integrates ECEF coordinates); near R = 1e6 d the two are
    of the same small size.
    """
    d = max(speed_ft_s * duration_s, 1.0)
    return float(10.0 ** min(13, max(8, round(math.log10(1e6 * d)))))
