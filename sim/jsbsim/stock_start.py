"""Starting a stock JSBSim plant at its trim: the :class:`StockTrim` record, the model's state read
and written as initial conditions, the FCS and engines settled, and a start's disturbance.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from flightsim.jsbsim.plant import JSBSimPlant, JSBSimPlantError

#: the initial-condition properties of a trim and the properties they are read from
STOCK_IC = (("vt-fps", "velocities/vt-fps"), ("alpha-rad", "aero/alpha-rad"), ("beta-rad", "aero/beta-rad"),
             ("phi-rad", "attitude/phi-rad"), ("theta-rad", "attitude/theta-rad"),
             ("psi-true-rad", "attitude/psi-rad"), ("h-sl-ft", "position/h-sl-ft"),
             ("lat-geod-rad", "position/lat-geod-rad"), ("long-gc-rad", "position/long-gc-rad"))
STOCK_CMDS = ("fcs/pitch-trim-cmd-norm", "fcs/roll-trim-cmd-norm", "fcs/yaw-trim-cmd-norm",
               "fcs/throttle-cmd-norm[0]", "fcs/elevator-cmd-norm", "fcs/aileron-cmd-norm",
               "fcs/rudder-cmd-norm")
ACCELERATIONS = ("udot-ft_sec2", "vdot-ft_sec2", "wdot-ft_sec2", "pdot-rad_sec2", "qdot-rad_sec2",
                 "rdot-rad_sec2")


@dataclass
class StockTrim:
    """A trim of a stock JSBSim aircraft by FGTrim (:mod:`flightsim.jsbsim.stock_trim`).

    Attributes
    ----------
    request : dict
        Speed (ft/s), dynamic pressure (psf), flight-path angle, latitude and heading (deg).
    ic : dict
        The trimmed state as JSBSim initial-condition properties (to start a flight there).
    commands : dict
        The trimmed command properties (stabilizer trim, throttle, surfaces).
    accelerations : dict
        udot, vdot, wdot (ft/s^2), pdot, qdot, rdot (rad/s^2) at the trim.
    flight : dict
        V, altitude, qbar, mach, alpha (deg), theta (deg), throttle, stabilizer trim,
        elevator, aileron and rudder positions (rad), thrust (lbf).
    plant_id : int
        ``id`` of the plant trimmed (a trim starts only that plant).
    tanks : dict
        Contents of every propellant tank at the trim, lb (a flight burns fuel; each
        start refills them).
    disturbance : dict
        What a start adds after restarting at the trim (:meth:`disturbed`): offsets of
        ``beta``, ``phi`` (rad), ``p``, ``r`` (body, rad/s), a constant wind ``wind_ned``
        (ft/s) and ``fuel_lb`` added to the tanks (spread by their contents).
    """

    request: dict
    ic: dict
    commands: dict
    accelerations: dict
    flight: dict
    plant_id: int = 0
    tanks: dict = field(default_factory=dict)
    disturbance: dict = field(default_factory=dict)

    def disturbed(self, **disturbance) -> StockTrim:
        """This trim with a disturbance applied at each start (see :attr:`disturbance`)."""
        bad = [k for k in disturbance if k not in DISTURBANCES]
        if bad:
            raise JSBSimPlantError(f"disturbance {bad}: expected some of {', '.join(DISTURBANCES)}")
        return dataclasses.replace(self, disturbance=dict(disturbance))

    def to_dict(self) -> dict:
        """Plain data."""
        return {"request": dict(self.request), "ic": dict(self.ic), "commands": dict(self.commands),
                "accelerations": dict(self.accelerations), "flight": dict(self.flight),
                "tanks": dict(self.tanks)}


def settle(fdm, runs: int = 6) -> None:
    """Run the FCS a few frames with integration suspended (its filters settle; the state stays)."""
    fdm.suspend_integration()
    try:
        for _ in range(runs):
            fdm.run()
    finally:
        fdm.resume_integration()


#: what a :class:`StockTrim` disturbance may hold
DISTURBANCES = ("beta", "phi", "p", "r", "wind_ned", "fuel_lb")
#: the wind (``run_ic()`` resets it to the initial condition's, calm here: it is written after)
_WIND = ("atmosphere/wind-north-fps", "atmosphere/wind-east-fps", "atmosphere/wind-down-fps")


def read_state(fdm) -> dict:
    """The motion of a loaded model as V, alpha, beta, p, q, r (body), phi, theta, psi and position."""
    return {"V": fdm["velocities/vt-fps"], "alpha": fdm["aero/alpha-rad"], "beta": fdm["aero/beta-rad"],
            "p": fdm["velocities/p-rad_sec"], "q": fdm["velocities/q-rad_sec"],
            "r": fdm["velocities/r-rad_sec"], "phi": fdm["attitude/phi-rad"],
            "theta": fdm["attitude/theta-rad"], "psi": fdm["attitude/psi-rad"],
            "pos": (fdm["position/lat-geod-rad"], fdm["position/long-gc-rad"], fdm["position/h-sl-ft"])}


def write_state(fdm, x: dict) -> None:
    """Write a state of :func:`read_state`'s form as initial conditions: Euler angles first, then
    the body velocities (from V, alpha, beta) and body rates, which JSBSim then keeps as given."""
    V, a, b = x["V"], x["alpha"], x["beta"]
    fdm["ic/lat-geod-rad"], fdm["ic/long-gc-rad"], fdm["ic/h-sl-ft"] = x["pos"]
    fdm["ic/phi-rad"], fdm["ic/theta-rad"], fdm["ic/psi-true-rad"] = x["phi"], x["theta"], x["psi"]
    fdm["ic/u-fps"] = V * math.cos(a) * math.cos(b)
    fdm["ic/v-fps"] = V * math.sin(b)
    fdm["ic/w-fps"] = V * math.sin(a) * math.cos(b)
    fdm["ic/p-rad_sec"], fdm["ic/q-rad_sec"], fdm["ic/r-rad_sec"] = x["p"], x["q"], x["r"]


def _disturb(plant: JSBSimPlant, d: dict) -> None:
    """Apply a :class:`StockTrim` disturbance to a plant just restarted at its trim."""
    f = plant.fdm
    x = read_state(f)
    for k in ("beta", "phi", "p", "r"):
        x[k] += float(d.get(k, 0.0))
    fuel = float(d.get("fuel_lb", 0.0))
    if fuel:
        tanks = tank_properties(f)
        total = sum(f[t] for t in tanks)
        if total <= 0.0 or total + fuel < 0.0:
            raise JSBSimPlantError(f"fuel_lb {fuel:g}: the tanks hold {total:g} lb")
        for t in tanks:
            f[t] = f[t] * (1.0 + fuel / total)
    write_state(f, x)
    f.run_ic()
    steady(f)
    f.run_ic()
    for p, w in zip(_WIND, d.get("wind_ned", (0.0, 0.0, 0.0)), strict=True):
        f[p] = float(w)  # felt from the first frame on (the aircraft starts at its motion over ground)


def tank_properties(fdm) -> list[str]:
    """The contents property (lb) of every propellant tank of a loaded model."""
    pm = fdm.get_property_manager()
    out, i = [], 0
    while pm.get_node(f"propulsion/tank[{i}]/contents-lbs") is not None:
        out.append(f"propulsion/tank[{i}]/contents-lbs")
        i += 1
    return out


def steady(fdm) -> None:
    """:func:`settle` with JSBSim's trim status on: engines go to their steady state for
    the throttle (turbine spools, propeller speed), the aircraft's state stays."""
    fdm.set_trim_status(True)
    try:
        settle(fdm)
    finally:
        fdm.set_trim_status(False)


def start_stock(plant: JSBSimPlant, trim_point) -> tuple[np.ndarray, np.ndarray, dict]:
    """Put a stock plant at its StockTrim: initial conditions, commands, settled FCS and engines."""
    if not isinstance(trim_point, StockTrim):
        raise JSBSimPlantError(f"a stock plant starts from a StockTrim (flightsim.jsbsim.stock_trim), got "
                               f"{type(trim_point).__name__}")
    if trim_point.plant_id != id(plant):
        raise JSBSimPlantError("this StockTrim was made on another plant; trim this one "
                               "(flightsim.jsbsim.stock_trim.trim_stock(plant, ...))")
    f = plant.fdm
    for k, v in trim_point.ic.items():
        f[f"ic/{k}"] = v
    for k in ("p", "q", "r"):
        f[f"ic/{k}-rad_sec"] = 0.0
    for c, v in trim_point.commands.items():
        f[c] = v
    for c, v in trim_point.tanks.items():
        f[c] = v
    f.run_ic()
    for w in _WIND:
        f[w] = 0.0
    if plant.meta.get("engines"):
        f["propulsion/set-running"] = -1
    steady(f)
    f.run_ic()
    acc = np.array([f[f"accelerations/{k}"] for k in ACCELERATIONS])
    want = np.array([trim_point.accelerations[k] for k in ACCELERATIONS])
    if np.max(np.abs(acc - want)) > 1e-6 * max(1.0, np.max(np.abs(want))):
        raise JSBSimPlantError(f"the stock aircraft did not restart at its trim: accelerations {acc} "
                               f"against {want}")
    if trim_point.disturbance:
        _disturb(plant, trim_point.disturbance)
    raw = np.array([plant.read()])
    params = plant.params
    u0 = np.array([plant.effector(raw, c)[0] for c in params.input_names])
    cmd = {c: float(f[c]) for ch in plant.channels.values() for c in (ch.command, *ch.others)}
    return None, u0, cmd
