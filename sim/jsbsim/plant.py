"""JSBSim as a second plant: the same autopilot plugins fly a JSBSim aircraft.

:func:`fly_jsbsim` is :func:`flightsim.closedloop.flight.fly` with JSBSim integrating the
aircraft: the same arguments (trim point, autopilot, command profiles,
duration, step, measurement noise, linear prediction) and the same
:class:`~flightsim.closedloop.flight.Flight` record with the same signal names (a
:class:`~flightsim.core.simulate.FlightLog` in the layout of a flightsim aircraft), so
metrics, recordings and scripts read both plants alike.

Two kinds of JSBSim aircraft:

* **exported** (:func:`exported_plant`): a flightsim aircraft written by
  :mod:`flightsim.jsbsim.export` onto a flat planet and put at a flightsim trim
  point by :class:`flightsim.jsbsim.session.JSBSimSession` (matched atmosphere,
  settled alphadot). The same problem, solved by the other simulator.
* **JSBSim's stock X15** (:func:`stock_x15_plant`, :func:`trim_stock_x15`): a plant
  nobody here wrote, flown in the signal layout of ``aircraft/x15.toml``, with the
  two edits :func:`write_stock_x15` documents (a trimmed stabilizer and a thrust
  throttleable from zero) so that FGTrim can trim it near Parashar's condition.

How the loop runs (and what differs from flightsim's runner)
-------------------------------------------------------------
Every JSBSim frame (``dt``) the loop reads a fixed list of properties through
cached property nodes (``get_property_manager().get_node(...)``; a write by name
costs about ten times more) and checks the envelope; every control period it
measures, calls the autopilot and writes the effector commands through cached
nodes. JSBSim integrates a frame with the derivatives computed at the end of the
frame before, so a command written after the frame that ends at t_k acts from
t_{k+1}: **each command acts one JSBSim frame later** than in
:func:`flightsim.closedloop.flight.fly`, where it acts at once. This is JSBSim's (the
cross-check writes its open-loop commands one frame early for this reason; a
closed loop cannot know them early). Keep ``dt`` small: the difference to our
runner is of the order of that delay (first order in ``dt``; with the same delay
given to our runner, an exported X-15 or F-86 flight agrees with ours to about
1e-4 of its excursion, Adams-Bashforth 4 against RK4). The log's ``U`` rows are
the inputs in force over each frame (the delayed ones); ``controller_output``
holds what the autopilot returned. At the last row a control without an actuator
shows the command written for the frame after the end.

JSBSim runs on its highest-order integrators by default (Adams-Bashforth 4 for
all four, :data:`flightsim.jsbsim.session.HIGH_ORDER`) at a default step of at most
:data:`DT_MAX_DEFAULT`.

Signals: states and outputs are JSBSim's own numbers where JSBSim has them
(air data, attitude, rates, forces and moments about the CG, aero coefficients
from its aero forces and moments, effector and actuator positions); positions are
in a fixed NED frame at the start (the flat frame on the exported flat planet;
on JSBSim's round Earth the NED axes at the start, with ``down = -h``); Euler
angles are JSBSim's local ones. Sensor readings (first-order transducers of the
aircraft file, which JSBSim does not model) are computed here from the sampled
signal, exactly for a signal linear over each frame. :func:`lateral_model` gives
JSBSim's own linear lateral model (FGLinearization) in flightsim's form, for
designing on JSBSim's aircraft.

Usage::

    from flightsim.jsbsim.plant import fly_jsbsim, stock_x15_plant, trim_stock_x15
    flight = fly_jsbsim(params, tp, autopilot, {"phi": Step(0.0175, 1.0)}, 30.0, 1 / 400)
    x15 = stock_x15_plant(1 / 400)
    flight = fly_jsbsim(x15, trim_stock_x15(x15), autopilot, {"beta": Step(0.0175, 1.0)}, 30.0,
                        signals={"p": "p_s", "r": "r_s"})
"""

from __future__ import annotations

import dataclasses
import math
import os
import shutil
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import control as ct
import numpy as np
from flightsim.analysis.trim import trim
from flightsim.autopilots.base import Autopilot
from flightsim.closedloop.flight import (
    ST_CONTROLLER,
    STATUS,
    Flight,
    FlightError,
    check_autopilot_call,
    predict_linear,
    setup_flight,
    steps_per_frame,
    stop_reason,
    trim_vectors,
)
from flightsim.closedloop.profiles import Profile
from flightsim.core import dynamics as dyn
from flightsim.core.integrate import envelope_vector
from flightsim.core.model import Aircraft, load_aircraft
from flightsim.core.params import Params, build, evaluate
from flightsim.core.simulate import FlightLog
from flightsim.core.state import quaternion_from_euler
from flightsim.core.units import G0_FT_S2, wrap_angle
from flightsim.jsbsim.export import FLAT_PLANET_RADIUS_FT, _safe, export_jsbsim, thrust_property
from flightsim.jsbsim.session import HIGH_ORDER, JSBSimSession, _dcm_ned_ecef, planet_radius_for

#: the largest default JSBSim step, s (each command acts one step late: keep it small)
DT_MAX_DEFAULT = 0.0025

# --- JSBSim's stock X15 as flown here --------------------------------------------------
#: pitching-moment coefficient per unit ``fcs/pitch-trim-cmd-norm`` of the trimmed stabilizer
STABILIZER_CM_PER_UNIT = 0.5
#: thrust per unit throttle of the X15's engine stand-in, lbf (aircraft/x15.toml's XLR99)
X15_THRUST_PER_THROTTLE_LBF = 51142.0
#: the stand-in's thrust property, lbf
X15_THRUST_PROPERTY = "propulsion/flightsim/thrust-lbs"
#: the stock FCS components that feed body rates back (JSBSim X15.xml)
X15_DAMPERS = ("Pitch SAS Feedback", "Roll SAS Gain", "Yaw SAS Gain")
#: flightsim control -> (JSBSim command property, JSBSim position property, primary moment)
X15_CONTROLS = {
    "aileron": ("fcs/aileron-cmd-norm", "fcs/left-aileron-pos-rad", "moments/l-aero-lbsft"),
    "rudder": ("fcs/rudder-cmd-norm", "fcs/rudder-pos-rad", "moments/n-aero-lbsft"),
    "elevator": ("fcs/elevator-cmd-norm", "fcs/elevator-pos-rad", "moments/m-aero-lbsft"),
}


class JSBSimPlantError(FlightError):
    """A JSBSim plant that cannot be built, trimmed or flown as asked."""


@dataclass(frozen=True)
class ControlChannel:
    """How one flightsim control reaches a JSBSim aircraft.

    A perturbation ``du`` (flightsim units) about the trim is written as
    ``command = command_trim + gain * du``; the effector position in flightsim units
    is ``position_gain * <position property>``.

    Attributes
    ----------
    name : str
        The flightsim control.
    command : str
        The JSBSim property written.
    gain : float
        JSBSim command units per flightsim unit.
    position : str
        The JSBSim effector position property.
    position_gain : float
        flightsim units per JSBSim position unit.
    state : str or None
        The actuator state property (same units as ``position``), if it has one.
    rate : str or None
        The actuator rate property of a second-order actuator.
    others : tuple of str
        Further command properties summed into the command (JSBSim trims), held at
        their trim values.
    """

    name: str
    command: str
    gain: float
    position: str
    position_gain: float = 1.0
    state: str | None = None
    rate: str | None = None
    others: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        """Plain data."""
        return dataclasses.asdict(self)


@dataclass
class StockTrim:
    """A trim of JSBSim's stock X15 by FGTrim (:func:`trim_stock_x15`).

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
    """

    request: dict
    ic: dict
    commands: dict
    accelerations: dict
    flight: dict
    plant_id: int = 0

    def to_dict(self) -> dict:
        """Plain data."""
        return {"request": dict(self.request), "ic": dict(self.ic), "commands": dict(self.commands),
                "accelerations": dict(self.accelerations), "flight": dict(self.flight)}


# ------------------------------------------------------------------------------ the plant
_BASE_PROPS = (
    ("V", "velocities/vt-fps"), ("alpha", "aero/alpha-rad"), ("beta", "aero/beta-rad"),
    ("p", "velocities/p-rad_sec"), ("q", "velocities/q-rad_sec"), ("r", "velocities/r-rad_sec"),
    ("phi", "attitude/phi-rad"), ("theta", "attitude/theta-rad"), ("psi", "attitude/psi-rad"),
    ("ex", "position/ecef-x-ft"), ("ey", "position/ecef-y-ft"), ("ez", "position/ecef-z-ft"),
    ("u", "velocities/u-fps"), ("v", "velocities/v-fps"), ("w", "velocities/w-fps"),
    ("h", "position/h-sl-ft"), ("qbar", "aero/qbar-psf"), ("mach", "velocities/mach"),
    ("gamma", "flight-path/gamma-rad"), ("alphadot", "aero/alphadot-rad_sec"),
    ("betadot", "aero/betadot-rad_sec"),
    ("Fx", "forces/fbx-total-lbs"), ("Fy", "forces/fby-total-lbs"), ("Fz", "forces/fbz-total-lbs"),
    ("L", "moments/l-total-lbsft"), ("M", "moments/m-total-lbsft"), ("N", "moments/n-total-lbsft"),
    ("mass", "inertia/mass-slugs"), ("rho", "atmosphere/rho-slugs_ft3"), ("a_sound", "atmosphere/a-fps"),
    ("temperature", "atmosphere/T-R"), ("pressure", "atmosphere/P-psf"), ("V_ground", "velocities/vg-fps"),
    ("chi", "flight-path/psi-gt-rad"), ("lat", "position/lat-geod-rad"), ("lon", "position/long-gc-rad"),
    ("v_north", "velocities/v-north-fps"), ("v_east", "velocities/v-east-fps"),
    ("v_down", "velocities/v-down-fps"), ("g_local", "accelerations/gravity-ft_sec2"),
)
#: aero forces and moments by aero axes (the aircraft's coefficients' axes)
_AERO_PROPS = {
    "stability": ("forces/fsx-aero-lbs", "forces/fsy-aero-lbs", "forces/fsz-aero-lbs",
                  "moments/roll-stab-aero-lbsft", "moments/pitch-stab-aero-lbsft",
                  "moments/yaw-stab-aero-lbsft"),
    "wind": ("forces/fwx-aero-lbs", "forces/fwy-aero-lbs", "forces/fwz-aero-lbs",
             "moments/roll-wind-aero-lbsft", "moments/pitch-wind-aero-lbsft",
             "moments/yaw-wind-aero-lbsft"),
    "body": ("forces/fbx-aero-lbs", "forces/fby-aero-lbs", "forces/fbz-aero-lbs",
             "moments/l-aero-lbsft", "moments/m-aero-lbsft", "moments/n-aero-lbsft"),
}
#: outputs read straight from one raw column
_DIRECT_OUTPUTS = ("V", "alpha", "beta", "qbar", "mach", "phi", "theta", "psi", "gamma", "p", "q", "r",
                   "alphadot", "betadot", "Fx", "Fy", "Fz", "L", "M", "N", "rho", "a_sound", "V_ground",
                   "chi", "v_north", "v_east", "v_down", "g_local", "temperature", "pressure")


class JSBSimPlant:
    """A loaded JSBSim aircraft that flightsim's autopilots can fly (:func:`fly_jsbsim`).

    Build one with :func:`exported_plant` or :func:`stock_x15_plant`; reuse it for many
    flights (each starts from its trim point again).

    Parameters
    ----------
    fdm : jsbsim.FGFDMExec
        Loaded, at its step.
    params : Params
        The signal table: the flightsim aircraft whose states, inputs and outputs the
        flights are logged as (and whose envelope stops them).
    channels : dict of str to ControlChannel
        One per flightsim control, in the aircraft's input order.
    dt : float
        JSBSim's step, s.
    integrators : tuple of 4 int
    kind : str
        ``"exported"`` or ``"stock"``.
    flat_radius_ft : float or None
        The exported flat planet's radius (positions in its flat frame), None on JSBSim's Earth.
    thrust : sequence of str
        Thrust properties (lbf), summed into the ``thrust`` output.
    engine_states : dict of str to str
        Engine state property by flightsim engine (in throttle units).
    starter : callable
        ``starter(plant, trim_point) -> (x0, u0, commands)``: puts JSBSim at the trim
        point and returns flightsim's state and inputs there and the trim value of
        every command property.
    meta : dict
        Description (model, files, edits, control map), copied into each flight.
    keep : object, optional
        Kept alive with the plant (a temporary folder of the model files).
    """

    def __init__(self, fdm, params: Params, channels: Mapping[str, ControlChannel], dt: float,
                 integrators: tuple[int, int, int, int], kind: str, flat_radius_ft: float | None,
                 thrust: tuple[str, ...], engine_states: Mapping[str, str],
                 starter: Callable, meta: dict | None = None, keep=None, session=None):
        missing = [c for c in params.input_names if c not in channels]
        if missing:
            raise JSBSimPlantError(f"controls {missing} of {params.aircraft.name} have no JSBSim channel")
        self.fdm = fdm
        self.params = params
        self.channels = {c: channels[c] for c in params.input_names}
        self.dt = float(dt)
        self.integrators = tuple(integrators)
        self.kind = kind
        self.flat_radius_ft = flat_radius_ft
        self.engine_states = dict(engine_states)
        self.meta = dict(meta or {})
        self.session = session
        self._starter = starter
        self._keep = keep
        self.origin: tuple[float, float] = (0.0, 0.0)  # lat, lon of the NED origin, rad
        self.r0 = np.zeros(3)  # ECEF start position, ft
        cols: list[tuple[str, str]] = list(_BASE_PROPS)
        for j, p in enumerate(_AERO_PROPS[params.aircraft.aero_axes]):
            cols.append((f"aero{j}", p))
        for i, p in enumerate(thrust):
            cols.append((f"thrust{i}", p))
        for name, ch in self.channels.items():
            cols.append((f"pos:{name}", ch.position))
            if ch.state:
                cols.append((f"state:{name}", ch.state))
            if ch.rate:
                cols.append((f"rate:{name}", ch.rate))
        for e, p in self.engine_states.items():
            cols.append((f"eng:{e}", p))
        self.columns = tuple(k for k, _ in cols)
        self.properties = tuple(p for _, p in cols)
        self.col = {k: i for i, k in enumerate(self.columns)}
        self.n_thrust = len(thrust)
        pm = fdm.get_property_manager()
        nodes = []
        for p in self.properties:
            node = pm.get_node(p)
            if node is None:
                raise JSBSimPlantError(f"{self.meta.get('model', 'JSBSim model')}: no property {p!r}")
            nodes.append(node)
        self._getters = tuple(n.get_double_value for n in nodes)
        self._cmd_nodes = {}
        for name, ch in self.channels.items():
            node = pm.get_node(ch.command)
            if node is None:
                raise JSBSimPlantError(f"control {name}: JSBSim has no command property {ch.command!r}")
            self._cmd_nodes[name] = node
        self.params_env = envelope_vector(params.aircraft.envelope)

    # --- reading and writing
    def read(self) -> list[float]:
        """One raw row: every property of :attr:`properties`, through cached nodes."""
        return [g() for g in self._getters]

    def command_setters(self) -> dict[str, Callable[[float], None]]:
        """The cached command nodes' setters, by control."""
        return {k: n.set_double_value for k, n in self._cmd_nodes.items()}

    def start(self, trim_point) -> tuple[np.ndarray, np.ndarray, dict[str, float]]:
        """Put JSBSim at ``trim_point``; flightsim's state and inputs there and the trim commands.

        Raises
        ------
        JSBSimPlantError
            If the trim point does not fit this plant.
        """
        if self.fdm.integration_suspended():  # FGLinearization leaves it suspended, at dt = 0
            self.fdm.resume_integration()
        if self.fdm.get_delta_t() != self.dt:
            self.fdm.set_dt(self.dt)
        x0, u0, cmd = self._starter(self, trim_point)
        f = self.fdm
        self.r0 = np.array([f["position/ecef-x-ft"], f["position/ecef-y-ft"], f["position/ecef-z-ft"]])
        if self.flat_radius_ft is None:
            self.origin = (f["position/lat-geod-rad"], f["position/long-gc-rad"])
        return x0, u0, cmd

    # --- conversion to flightsim's layout
    def _ned_axes(self) -> tuple[np.ndarray, np.ndarray]:
        """The start's NED axes in ECEF (rows) and the ECEF point positions are measured from."""
        lat0, lon0 = self.origin
        c0 = _dcm_ned_ecef(np.array(lat0), np.array(lon0))
        if self.flat_radius_ft is not None:
            return c0, -self.flat_radius_ft * c0[2]  # the sea-level point under the origin
        return c0, self.r0

    def positions(self, raw: np.ndarray) -> np.ndarray:
        """North, east, down (ft) of raw rows in the fixed NED frame at the start.

        On the exported flat planet: the flat frame (down from its sea level); on JSBSim's
        Earth: north and east along the start's NED axes, down = -h (above sea level).
        """
        c = self.col
        c0, o = self._ned_axes()
        d = raw[:, [c["ex"], c["ey"], c["ez"]]] - o
        down = d @ c0[2] if self.flat_radius_ft is not None else -raw[:, c["h"]]
        return np.column_stack([d @ c0[0], d @ c0[1], down])

    def _position(self, row, k: int) -> float:
        """North (0), east (1) or down (2) of one raw row, as :meth:`positions`."""
        c = self.col
        if k == 2 and self.flat_radius_ft is None:
            return -row[c["h"]]
        c0, o = self._ned_axes()
        return float(sum((row[c[e]] - o[i]) * c0[k][i] for i, e in enumerate(("ex", "ey", "ez"))))

    def effector(self, raw: np.ndarray, name: str) -> np.ndarray:
        """A control's effector position (flightsim units) in raw rows."""
        ch = self.channels[name]
        return ch.position_gain * raw[:, self.col[f"pos:{name}"]]

    def convert(self, raw: np.ndarray, sensors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """flightsim states and outputs of raw rows (and the sensor states computed alongside).

        Parameters
        ----------
        raw : numpy.ndarray
            Rows of :meth:`read`.
        sensors : numpy.ndarray
            Sensor states per row (one column per sensor of the aircraft, in file order).

        Returns
        -------
        X, Y : numpy.ndarray
        """
        p = self.params
        ac = p.aircraft
        c = self.col
        n = raw.shape[0]
        col = lambda k: raw[:, c[k]]  # noqa: E731
        X = np.zeros((n, p.nx))
        Y = np.zeros((n, p.ny))
        ned = self.positions(raw)
        phi, theta, psi = col("phi"), col("theta"), col("psi")
        psi = -wrap_angle(-psi)  # into (-pi, pi]
        quat = np.asarray(quaternion_from_euler(phi, theta, psi)).reshape(4, n).T
        si = p.state_indices
        X[:, si["north"]], X[:, si["east"]], X[:, si["down"]] = ned.T
        for k in ("u", "v", "w", "p", "q", "r"):
            X[:, si[k]] = col(k)
        X[:, si["q0"]:si["q0"] + 4] = quat
        for name, ch in self.channels.items():
            pos = self.effector(raw, name)
            if f"act_{name}" in si:
                X[:, si[f"act_{name}"]] = (ch.position_gain * col(f"state:{name}") if ch.state else pos)
            if f"act_{name}_rate" in si:
                X[:, si[f"act_{name}_rate"]] = ch.position_gain * col(f"rate:{name}") if ch.rate else 0.0
            Y[:, p.output_indices[name]] = pos
        for en in ac.engines:
            k = f"eng_{en.name}"
            if k in si:
                if en.name in self.engine_states:
                    X[:, si[k]] = col(f"eng:{en.name}")
                else:
                    X[:, si[k]] = self.effector(raw, en.throttle)
        yi = p.output_indices
        for k in _DIRECT_OUTPUTS:
            Y[:, yi[k]] = col(k)
        for k in ("psi", "chi"):  # JSBSim's 0..2 pi as flightsim's (-pi, pi]
            Y[:, yi[k]] = -wrap_angle(-Y[:, yi[k]])
        Y[:, yi["h"]] = -ned[:, 2]
        mass = col("mass")
        for k, f in (("ax", "Fx"), ("ay", "Fy"), ("az", "Fz")):
            Y[:, yi[k]] = col(f) / mass
        Y[:, yi["nz"]] = -Y[:, yi["az"]] / G0_FT_S2
        Y[:, yi["thrust"]] = sum(col(f"thrust{i}") for i in range(self.n_thrust)) if self.n_thrust else 0.0
        qs = col("qbar") * ac.S
        V = np.maximum(col("V"), 1e-9)
        a = col("alpha")
        pb, qb, rb = col("p"), col("q"), col("r")
        if ac.aero_axes == "body":
            ph, rh = pb, rb
            coef = [col(f"aero{j}") / qs for j in range(3)]
        else:
            ph, rh = pb * np.cos(a) + rb * np.sin(a), rb * np.cos(a) - pb * np.sin(a)
            # JSBSim gives drag and lift positive in its stability and wind axes
            coef = [col("aero0") / qs, col("aero1") / qs, col("aero2") / qs]
        coef += [col("aero3") / (qs * ac.b), col("aero4") / (qs * ac.cbar), col("aero5") / (qs * ac.b)]
        for j, v in enumerate(coef):
            Y[:, dyn.Y_C + j] = v
        Y[:, yi["p_hat"]] = ph * ac.b / (2 * V)
        Y[:, yi["q_hat"]] = qb * ac.cbar / (2 * V)
        Y[:, yi["r_hat"]] = rh * ac.b / (2 * V)
        if self.flat_radius_ft is None:
            Y[:, yi["lat"]], Y[:, yi["lon"]] = col("lat"), col("lon")
        for k, src in (("p_e", "p"), ("q_e", "q"), ("r_e", "r")):
            Y[:, yi[k]] = col(src)
        for j, (name, s) in enumerate(ac.sensors.items()):
            if s.time_constant > 0:
                X[:, si[f"sens_{name}"]] = sensors[:, j]
            Y[:, yi[name]] = sensors[:, j]
        return X, Y

    def signal_reader(self, name: str) -> Callable[[list, np.ndarray], float] | None:
        """A fast reader of one signal from a raw row (and the sensor states), or None."""
        c = self.col
        if name in ("p_s", "r_s"):
            ia, ip, ir = c["alpha"], c["p"], c["r"]
            if name == "p_s":
                return lambda row, s: row[ip] * math.cos(row[ia]) + row[ir] * math.sin(row[ia])
            return lambda row, s: row[ir] * math.cos(row[ia]) - row[ip] * math.sin(row[ia])
        if name in _DIRECT_OUTPUTS or name in ("u", "v", "w"):
            i = c[name]
            return lambda row, s: row[i]
        if name in ("ax", "ay", "az", "nz"):
            i, im = c[{"ax": "Fx", "ay": "Fy"}.get(name, "Fz")], c["mass"]
            g = -1.0 / G0_FT_S2 if name == "nz" else 1.0
            return lambda row, s: g * row[i] / row[im]
        if name in ("north", "east", "down", "h"):
            k = {"north": 0, "east": 1}.get(name, 2)
            sign = -1.0 if name == "h" else 1.0
            return lambda row, s: sign * self._position(row, k)
        sensors = list(self.params.aircraft.sensors)
        if name in sensors or (name.startswith("sens_") and name[5:] in sensors):
            j = sensors.index(name[5:] if name.startswith("sens_") else name)
            return lambda row, s: s[j]
        ctrl = name[4:] if name.startswith("act_") else name
        if ctrl in self.channels and not name.endswith("_rate"):
            ch = self.channels[ctrl]
            i = c[f"state:{ctrl}"] if (name.startswith("act_") and ch.state) else c[f"pos:{ctrl}"]
            g = ch.position_gain
            return lambda row, s: g * row[i]
        return None

    def to_dict(self) -> dict:
        """Plain data: what the plant is."""
        return {"kind": self.kind, "dt": self.dt, "integrators": list(self.integrators),
                "aircraft": self.params.aircraft.name, "flat_radius_ft": self.flat_radius_ft,
                "channels": {k: ch.to_dict() for k, ch in self.channels.items()}, **self.meta}

    def close(self) -> None:
        """Release the model files (a temporary folder, when it made one)."""
        keep, self._keep = self._keep, None
        if keep is not None and hasattr(keep, "cleanup"):
            keep.cleanup()


# ------------------------------------------------------------------------------ exported aircraft
def exported_plant(aircraft: str | Path | Aircraft | Params, dt: float = DT_MAX_DEFAULT, *,
                   integrators: tuple[int, int, int, int] = HIGH_ORDER,
                   planet_radius_ft: float = FLAT_PLANET_RADIUS_FT, g_altitude_ft: float | None = None,
                   actuators: str = "exact", workdir: str | Path | None = None) -> JSBSimPlant:
    """A flightsim aircraft exported to JSBSim (flat planet) as a plant.

    Parameters
    ----------
    aircraft : str, Path, Aircraft or Params
        A shipped aircraft's name, a file, an Aircraft, or its packed Params (the signal table).
    dt : float
        JSBSim's step, s.
    integrators : tuple of 4 int
        JSBSim's integrator codes (Adams-Bashforth 4 by default).
    planet_radius_ft : float
        The flat planet's radius (:func:`flightsim.jsbsim.session.planet_radius_for` picks one
        for a flight).
    g_altitude_ft : float, optional
        Where gravity is standard on that planet (default: the aircraft's reference altitude).
    actuators : str
        ``"exact"`` or ``"native"`` (:func:`flightsim.jsbsim.export.export_jsbsim`).
    workdir : str or Path, optional
        Where to write the model (a temporary folder, removed by :meth:`JSBSimPlant.close`).

    Returns
    -------
    JSBSimPlant
        Its trim points are flightsim's (a :class:`flightsim.analysis.trim.TrimPoint` or
        ``(state, controls)``).
    """
    os.environ.setdefault("JSBSIM_DEBUG", "0")
    params = aircraft if isinstance(aircraft, Params) else build(
        aircraft if isinstance(aircraft, Aircraft) else load_aircraft(aircraft))
    env = params.env
    if env.planet_name != "flat" or any(env.wind_ned_ft_s) or any(env.wind_shear_ned_1_s):
        raise JSBSimPlantError("the exported JSBSim plant flies the flat, calm Earth only; got planet "
                               f"{params.env.planet_name!r} with wind {params.env.wind_ned_ft_s}")
    _check_dt(dt)
    ac = params.aircraft
    tmp = None
    if workdir is None:
        tmp = tempfile.TemporaryDirectory(prefix="flightsim-jsbsim-plant-")
        workdir = tmp.name
    model = export_jsbsim(ac, Path(workdir), planet_radius_ft=planet_radius_ft,
                          g_altitude_ft=g_altitude_ft, actuators=actuators)
    session = JSBSimSession(model, ac, dt, integrators)
    channels = {}
    for name, cp in model.controls.items():
        rate = None
        if ac.controls[name].actuator is not None and ac.controls[name].actuator.order == 2:
            rate = f"fcs/flightsim/{_safe(name)}-actuator-rate"
        channels[name] = ControlChannel(name, cp.commands[0], 1.0, cp.position, 1.0, cp.state, rate,
                                        tuple(cp.commands[1:]))
    meta = {"model": f"exported {ac.name} ({model.file.name})", "file": str(model.file),
            "planet": model.planet, "actuators": actuators}
    return JSBSimPlant(session.fdm, params, channels, dt, integrators, "exported",
                       float(model.planet["radius_ft"]), tuple(thrust_property(e.name) for e in ac.engines),
                       model.engine_states, _start_exported, meta, keep=tmp, session=session)


def _start_exported(plant: JSBSimPlant, trim_point) -> tuple[np.ndarray, np.ndarray, dict]:
    x0, u0 = trim_vectors(plant.params, trim_point)
    plant.session.initialize(x0, u0)
    cmd = {}
    for i, ch in enumerate(plant.channels.values()):
        cmd[ch.command] = float(u0[i])
        for o in ch.others:
            cmd[o] = 0.0
    return x0, u0, cmd


# ------------------------------------------------------------------------------ JSBSim's X15
def write_stock_x15(out_dir: str | Path, dampers: bool = True) -> tuple[Path, Path]:
    """Copy JSBSim's stock X15 with the two edits that let it trim at Parashar's condition.

    JSBSim's X15 (``aircraft/X15/X15.xml`` of the jsbsim package) cannot hold that
    condition as shipped: its pitching moment has no Cm0 (within its elevator clips it
    trims at Mach 6 only near alpha = 0), and its XLR99 rocket has no propellant and a
    minimum throttle of 0.4 (about 20,000 lbf, far above the drag). The copy changes
    only these, as ``aircraft/x15.toml`` assumes the same:

    1. ``fcs/pitch-trim-cmd-norm`` moves a trimmed stabilizer: a pitching moment
       ``qbar S cbar STABILIZER_CM_PER_UNIT * pitch-trim`` (the input is taken out of
       the elevator channel's "Pitch Trim Sum"). FGTrim trims with it, and the
       elevator stays a deflection about that setting. (Through the stock pitch channel,
       whose "Pitch Scheduled Gain 1" is scheduled on the elevator's own position, the
       trim is not reachable: that loop runs away to the clips beyond a small command.)
    2. The XLR99 is replaced by a thrust throttleable from zero along body x at its
       nozzle, ``X15_THRUST_PER_THROTTLE_LBF * fcs/throttle-cmd-norm[0]`` (an
       ``<external_reactions>`` force; a zero-power placeholder engine keeps FGTrim's
       throttle axis at 0..1). The propellant tanks (6 lb) stay.

    Everything else (mass, inertia, geometry, all aerodynamics, the roll and yaw
    channels with their dampers) is JSBSim's. With ``dampers=False`` the three rate
    feedbacks of its FCS (:data:`X15_DAMPERS`) are set to zero gain as well.

    Parameters
    ----------
    out_dir : str or Path
        Gets ``X15/`` (the aircraft) and ``engine/`` (the placeholder engine).
    dampers : bool

    Returns
    -------
    (aircraft_root, engine_dir) : tuple of Path
    """
    import jsbsim

    src = Path(jsbsim.get_default_root_dir()) / "aircraft" / "X15"
    if not (src / "X15.xml").is_file():
        raise JSBSimPlantError(f"JSBSim's stock X15 is not installed ({src / 'X15.xml'} is missing)")
    out = Path(out_dir)
    adir = out / "X15"
    if adir.exists():
        shutil.rmtree(adir)
    shutil.copytree(src, adir)
    tree = ET.parse(adir / "X15.xml")
    root = tree.getroot()
    # 1. the stabilizer trim
    summers = [s for s in root.iter("summer") if s.get("name") == "Pitch Trim Sum"]
    if len(summers) != 1:
        raise JSBSimPlantError("JSBSim's X15.xml has changed: no single 'Pitch Trim Sum'")
    for i in list(summers[0].findall("input")):
        if i.text and i.text.strip() == "fcs/pitch-trim-cmd-norm":
            summers[0].remove(i)
    pitch = [a for a in root.find("aerodynamics").findall("axis") if a.get("name") == "PITCH"][0]
    fn = ET.SubElement(pitch, "function", name="aero/coefficient/flightsim-stabilizer-trim")
    ET.SubElement(fn, "description").text = ("flightsim: trimmed stabilizer, Cm = "
                                             f"{STABILIZER_CM_PER_UNIT} per unit pitch trim")
    prod = ET.SubElement(fn, "product")
    for prop in ("aero/qbar-psf", "metrics/Sw-sqft", "metrics/cbarw-ft", "fcs/pitch-trim-cmd-norm"):
        ET.SubElement(prod, "property").text = prop
    ET.SubElement(prod, "value").text = repr(STABILIZER_CM_PER_UNIT)
    # 2. the engine stand-in
    prop = root.find("propulsion")
    engines = prop.findall("engine")
    nozzle = engines[0].find("thruster/location") if engines else None
    loc = [float(nozzle.find(k).text) for k in "xyz"] if nozzle is not None else [0.0, 0.0, 0.0]
    for e in engines:
        prop.remove(e)
    eng = ET.Element("engine", file="flightsim_zero_thrust")
    thr = ET.SubElement(eng, "thruster", file="flightsim_direct")
    tl = ET.SubElement(thr, "location", unit="IN")
    for k, v in zip("xyz", loc, strict=True):
        ET.SubElement(tl, k).text = repr(v)
    prop.insert(0, eng)
    ext = ET.Element("external_reactions")
    force = ET.SubElement(ext, "force", name="flightsim-thrust", frame="BODY")
    f2 = ET.SubElement(force, "function", name=X15_THRUST_PROPERTY)
    p2 = ET.SubElement(f2, "product")
    ET.SubElement(p2, "property").text = "fcs/throttle-cmd-norm[0]"
    ET.SubElement(p2, "value").text = repr(X15_THRUST_PER_THROTTLE_LBF)
    fl = ET.SubElement(force, "location", unit="IN")
    for k, v in zip("xyz", loc, strict=True):
        ET.SubElement(fl, k).text = repr(v)
    fd = ET.SubElement(force, "direction")
    for k, v in zip("xyz", (1.0, 0.0, 0.0), strict=True):
        ET.SubElement(fd, k).text = repr(v)
    children = list(root)
    root.insert(children.index(root.find("aerodynamics")) + 1, ext)
    # 3. optionally, no dampers
    if not dampers:
        for g in root.iter("pure_gain"):
            if g.get("name") in X15_DAMPERS:
                g.find("gain").text = "0.0"
    tree.write(adir / "X15.xml")
    edir = out / "engine"
    edir.mkdir(parents=True, exist_ok=True)
    (edir / "flightsim_zero_thrust.xml").write_text(
        '<?xml version="1.0"?>\n<electric_engine name="flightsim zero thrust">\n'
        ' <power unit="WATTS">0.0</power>\n</electric_engine>\n')
    (edir / "flightsim_direct.xml").write_text('<?xml version="1.0"?>\n<direct name="flightsim direct"/>\n')
    return out, edir


def stock_x15_plant(dt: float = DT_MAX_DEFAULT, *, integrators: tuple[int, int, int, int] = HIGH_ORDER,
                    dampers: bool = True, workdir: str | Path | None = None) -> JSBSimPlant:
    """JSBSim's stock X15 (with :func:`write_stock_x15`'s two edits) as a plant.

    Flights are logged in the layout of ``aircraft/x15.toml`` (its controls aileron,
    rudder, elevator, throttle and its envelope). Control map: each flightsim control
    writes one stock command property (:data:`X15_CONTROLS`) with a gearing measured on
    the loaded model (surface position per unit command at a level state without rates,
    the FCS settled with integration suspended: roll ``0.42 * 0.027 * 20`` rad, yaw
    ``0.082 * 0.04 * 250`` rad, pitch the local slope of the stock elevator's scheduled
    gain at zero deflection), and a sign that gives each surface's primary moment the
    sign it has in flightsim's X-15: positive aileron rolls left (JSBSim's positive
    ``fcs/left-aileron-pos-rad`` rolls right), positive rudder yaws left, positive
    elevator pitches down. The dampers of the stock FCS add their rate feedbacks on
    top of the commands (``dampers=False`` removes them). The throttle writes
    ``fcs/throttle-cmd-norm[0]`` of the thrust stand-in.

    Parameters
    ----------
    dt : float
        JSBSim's step, s.
    integrators : tuple of 4 int
    dampers : bool
        Keep the stock roll, yaw and pitch dampers.
    workdir : str or Path, optional
        Where to write the copy (a temporary folder, removed by :meth:`JSBSimPlant.close`).

    Returns
    -------
    JSBSimPlant
        Its trim points are :class:`StockTrim` from :func:`trim_stock_x15` on this plant.
    """
    import jsbsim

    os.environ.setdefault("JSBSIM_DEBUG", "0")
    _check_dt(dt)
    tmp = None
    if workdir is None:
        tmp = tempfile.TemporaryDirectory(prefix="flightsim-jsbsim-x15-")
        workdir = tmp.name
    root, edir = write_stock_x15(workdir, dampers)
    fdm = jsbsim.FGFDMExec(None)
    fdm.set_debug_level(0)
    fdm.set_dt(dt)
    if not fdm.load_model_with_paths("X15", str(root), str(edir), str(root / "X15")):
        raise JSBSimPlantError(f"JSBSim could not load its X15 from {root}")
    for k, v in zip(("rate/rotational", "rate/translational", "position/rotational",
                     "position/translational"), integrators, strict=True):
        fdm[f"simulation/integrator/{k}"] = v
    params = build(load_aircraft("x15"))
    gearing = _x15_gearing(fdm, params)
    channels = {}
    for name, (cmd, pos, _) in X15_CONTROLS.items():
        sign, gain_pos = gearing[name]
        channels[name] = ControlChannel(name, cmd, 1.0 / (sign * gain_pos), pos, sign)
    channels["throttle"] = ControlChannel("throttle", "fcs/throttle-cmd-norm[0]", 1.0,
                                          "fcs/throttle-pos-norm[0]", 1.0)
    meta = {"model": "JSBSim stock X15 (Jon Berndt), trimmed-stabilizer and thrust edits",
            "file": str(root / "X15" / "X15.xml"), "dampers": dampers,
            "edits": ["fcs/pitch-trim-cmd-norm drives a trimmed stabilizer, Cm "
                      f"{STABILIZER_CM_PER_UNIT} per unit (out of the elevator channel)",
                      f"XLR99 replaced by {X15_THRUST_PER_THROTTLE_LBF:g} lbf x throttle along body x "
                      "at its nozzle (throttleable from zero)"]
                     + ([] if dampers else [f"dampers {', '.join(X15_DAMPERS)} at zero gain"]),
            "gearing_rad_per_unit_command": {k: v[1] for k, v in gearing.items()},
            "sign": {k: v[0] for k, v in gearing.items()}}
    return JSBSimPlant(fdm, params, channels, dt, integrators, "stock", None, (X15_THRUST_PROPERTY,),
                       {}, _start_stock, meta, keep=tmp)


def _settle(fdm, runs: int = 6) -> None:
    """Run the FCS a few frames with integration suspended (its filters settle; the state stays)."""
    fdm.suspend_integration()
    try:
        for _ in range(runs):
            fdm.run()
    finally:
        fdm.resume_integration()


def _x15_gearing(fdm, params: Params, delta: float = 1e-3) -> dict[str, tuple[float, float]]:
    """``{control: (sign, |position per unit command|)}`` measured on the loaded stock X15."""
    ref = params.aircraft.reference
    fdm["ic/h-sl-ft"] = ref["altitude"].value
    fdm["ic/vt-fps"] = ref["speed"].value
    fdm["ic/alpha-rad"] = ref["alpha"].value
    fdm["ic/gamma-rad"] = 0.0
    for k in ("p", "q", "r"):
        fdm[f"ic/{k}-rad_sec"] = 0.0
    out = {}
    # flightsim's primary-moment signs (dL/d aileron, dN/d rudder, dM/d elevator) at its reference trim

    tp = trim(params, speed_ft_s=ref["speed"].value, altitude_ft=ref["altitude"].value, gamma_deg=0.0)
    for name, (cmd, pos, moment) in X15_CONTROLS.items():
        slopes, moments = [], []
        for d in (delta, -delta):
            for c in X15_CONTROLS.values():
                fdm[c[0]] = 0.0
            fdm[cmd] = d
            fdm.run_ic()
            _settle(fdm)
            slopes.append(fdm[pos] / d)
            moments.append(fdm[moment])
        fdm[cmd] = 0.0
        gain = 0.5 * (slopes[0] + slopes[1])
        dm_jsb = (moments[0] - moments[1]) / (2 * delta * gain)
        out_name = {"aileron": "L", "rudder": "N", "elevator": "M"}[name]
        u = tp.u.copy()
        i = params.input_index(name)
        h = 1e-4
        ys = []
        for s in (h, -h):
            u2 = u.copy()
            u2[i] += s
            x2 = tp.x.copy()
            st = params.state_index(f"act_{name}") if f"act_{name}" in params.state_indices else None
            if st is not None:
                x2[st] += s
            ys.append(evaluate(0.0, x2, u2, params)[1][params.output_index(out_name)])
        dm_ours = (ys[0] - ys[1]) / (2 * h)
        if gain == 0 or dm_jsb == 0 or dm_ours == 0:
            raise JSBSimPlantError(f"stock X15: the {name} channel does not move its surface or moment "
                                   f"(gearing {gain}, dMoment {dm_jsb}, ours {dm_ours})")
        out[name] = (math.copysign(1.0, dm_ours / dm_jsb), abs(gain))
    fdm.run_ic()
    return out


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


_STOCK_IC = (("vt-fps", "velocities/vt-fps"), ("alpha-rad", "aero/alpha-rad"), ("beta-rad", "aero/beta-rad"),
             ("phi-rad", "attitude/phi-rad"), ("theta-rad", "attitude/theta-rad"),
             ("psi-true-rad", "attitude/psi-rad"), ("h-sl-ft", "position/h-sl-ft"),
             ("lat-geod-rad", "position/lat-geod-rad"), ("long-gc-rad", "position/long-gc-rad"))
_STOCK_CMDS = ("fcs/pitch-trim-cmd-norm", "fcs/roll-trim-cmd-norm", "fcs/yaw-trim-cmd-norm",
               "fcs/throttle-cmd-norm[0]", "fcs/elevator-cmd-norm", "fcs/aileron-cmd-norm",
               "fcs/rudder-cmd-norm")
_ACC = ("udot-ft_sec2", "vdot-ft_sec2", "wdot-ft_sec2", "pdot-rad_sec2", "qdot-rad_sec2", "rdot-rad_sec2")


def trim_stock_x15(plant: JSBSimPlant, speed_ft_s: float = 6000.0, qbar_psf: float = 200.0,
                   gamma_deg: float = 0.0, latitude_deg: float = 0.0, heading_deg: float = 0.0,
                   alpha_guess_deg: float = 15.0) -> StockTrim:
    """Trim JSBSim's X15 with FGTrim (full mode) near Parashar's condition.

    The altitude is where JSBSim's standard atmosphere gives ``qbar_psf`` at
    ``speed_ft_s``; FGTrim (``do_trim(1)``) then finds alpha, throttle, the stabilizer
    trim and the lateral trims with the rates at zero. The angle of attack is the
    stock lift curve's, not the thesis's 20 deg. On JSBSim's rotating WGS-84 Earth,
    the default start (equator, heading north) has no horizontal Coriolis force.

    Parameters
    ----------
    plant : JSBSimPlant
        From :func:`stock_x15_plant`.
    speed_ft_s, qbar_psf, gamma_deg : float
        The condition (Parashar's Table 4.1: 6,000 ft/s, 200 psf, level).
    latitude_deg, heading_deg : float
        Where and which way.
    alpha_guess_deg : float
        FGTrim's starting alpha.

    Returns
    -------
    StockTrim

    Raises
    ------
    JSBSimPlantError
        If FGTrim fails, or the plant is not the stock X15.
    """
    if plant.kind != "stock":
        raise JSBSimPlantError(f"trim_stock_x15: expected a stock X15 plant, got a {plant.kind} one")
    for k, v in (("speed_ft_s", speed_ft_s), ("qbar_psf", qbar_psf)):
        if not (math.isfinite(v) and v > 0):
            raise JSBSimPlantError(f"{k}: expected a positive number, got {v}")
    f = plant.fdm
    for c in _STOCK_CMDS:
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
    h = _altitude_for_qbar(f, speed_ft_s, qbar_psf, plant.params.aircraft.reference["altitude"].value)
    f["ic/h-sl-ft"] = h
    f["ic/vt-fps"] = speed_ft_s
    f["ic/gamma-deg"] = gamma_deg
    f.run_ic()
    try:
        f.do_trim(1)
    except Exception as exc:  # JSBSim raises a bare runtime error
        raise JSBSimPlantError(f"FGTrim could not trim the stock X15 at {speed_ft_s:g} ft/s, "
                               f"{qbar_psf:g} psf, gamma {gamma_deg:g} deg: {exc}") from None
    _settle(f)
    ic = {k: f[p] for k, p in _STOCK_IC}
    cmds = {c: f[c] for c in _STOCK_CMDS}
    acc = {k: f[f"accelerations/{k}"] for k in _ACC}
    flight = {"V_ft_s": f["velocities/vt-fps"], "altitude_ft": f["position/h-sl-ft"],
              "qbar_psf": f["aero/qbar-psf"], "mach": f["velocities/mach"],
              "alpha_deg": f["aero/alpha-deg"], "theta_deg": math.degrees(f["attitude/theta-rad"]),
              "gamma_deg": f["flight-path/gamma-deg"], "throttle": f["fcs/throttle-cmd-norm[0]"],
              "stabilizer_trim": f["fcs/pitch-trim-cmd-norm"],
              "stabilizer_Cm": STABILIZER_CM_PER_UNIT * f["fcs/pitch-trim-cmd-norm"],
              "elevator_rad": f["fcs/elevator-pos-rad"], "aileron_rad": f["fcs/left-aileron-pos-rad"],
              "rudder_rad": f["fcs/rudder-pos-rad"], "thrust_lbf": f[X15_THRUST_PROPERTY],
              "weight_lbf": f["inertia/weight-lbs"]}
    req = {"speed_ft_s": speed_ft_s, "qbar_psf": qbar_psf, "gamma_deg": gamma_deg,
           "latitude_deg": latitude_deg, "heading_deg": heading_deg}
    return StockTrim(req, ic, cmds, acc, flight, id(plant))


def _start_stock(plant: JSBSimPlant, trim_point) -> tuple[np.ndarray, np.ndarray, dict]:
    if not isinstance(trim_point, StockTrim):
        raise JSBSimPlantError(f"the stock X15 starts from a StockTrim (trim_stock_x15), got "
                               f"{type(trim_point).__name__}")
    if trim_point.plant_id != id(plant):
        raise JSBSimPlantError("this StockTrim was made on another plant; trim this one "
                               "(trim_stock_x15(plant, ...))")
    f = plant.fdm
    for k, v in trim_point.ic.items():
        f[f"ic/{k}"] = v
    for k in ("p", "q", "r"):
        f[f"ic/{k}-rad_sec"] = 0.0
    for c, v in trim_point.commands.items():
        f[c] = v
    f.run_ic()
    _settle(f)
    f.run_ic()
    acc = np.array([f[f"accelerations/{k}"] for k in _ACC])
    want = np.array([trim_point.accelerations[k] for k in _ACC])
    if np.max(np.abs(acc - want)) > 1e-6 * max(1.0, np.max(np.abs(want))):
        raise JSBSimPlantError(f"the stock X15 did not restart at its trim: accelerations {acc} "
                               f"against {want}")
    raw = np.array([plant.read()])
    params = plant.params
    u0 = np.array([plant.effector(raw, c)[0] for c in params.input_names])
    cmd = {ch.command: float(f[ch.command]) for ch in plant.channels.values()}
    return None, u0, cmd


# ------------------------------------------------------------------------------ JSBSim's linear model
#: FGLinearization's lateral states and inputs (JSBSim 1.3 FGStateSpace names)
_FGL_LATERAL = ("Beta", "Phi", "P", "R")
_FGL_INPUTS = {"fcs/aileron-cmd-norm": "DaCmd", "fcs/rudder-cmd-norm": "DrCmd",
               "fcs/elevator-cmd-norm": "DeCmd", "fcs/throttle-cmd-norm[0]": "ThtlCmd"}


def lateral_model(plant: JSBSimPlant, trim_point, axes: str = "stability",
                  inputs: tuple[str, ...] = ("aileron", "rudder")) -> ct.StateSpace:
    """JSBSim's own lateral linear model at a trim point, from FGLinearization.

    FGLinearization differentiates the whole JSBSim aircraft (its FCS, dampers
    included) in its states (Vt, alpha, theta, q, beta, phi, p, psi, r, position) and
    its standard commands; this keeps beta, phi, p, r, turns p and r into stability
    axes (``axes="stability"``, at the trim's alpha) and the commands into flightsim
    controls through the plant's channels. The result is in the form a flightsim
    linearization has (``linearize(tp, "parashar", ...)``), so a design method can be
    given JSBSim's aircraft instead of ours.

    Parameters
    ----------
    plant : JSBSimPlant
    trim_point : object
        The plant's trim point (see :meth:`JSBSimPlant.start`).
    axes : {"stability", "body"}
    inputs : tuple of str
        flightsim controls whose command FGLinearization perturbs (aileron, rudder,
        elevator or throttle channels on JSBSim's standard commands).

    Returns
    -------
    control.StateSpace
        States and outputs beta, phi, p, r (rad, rad/s); inputs the controls.

    Raises
    ------
    JSBSimPlantError
        For an unknown axes name, or a control whose channel is not a standard command.
    """
    import jsbsim

    if axes not in ("stability", "body"):
        raise JSBSimPlantError(f"axes {axes!r}: expected 'stability' or 'body'")
    cols, gains = [], []
    for name in inputs:
        ch = plant.channels.get(name)
        if ch is None or ch.command not in _FGL_INPUTS:
            raise JSBSimPlantError(f"lateral_model: {name!r} is not a control on one of JSBSim's standard "
                                   f"commands ({', '.join(_FGL_INPUTS)})")
        cols.append(_FGL_INPUTS[ch.command])
        gains.append(ch.gain)
    plant.start(trim_point)
    alpha = plant.fdm["aero/alpha-rad"]
    lin = jsbsim.FGLinearization(plant.fdm)
    plant.start(trim_point)  # FGLinearization leaves integration suspended
    xi = [list(lin.x_names).index(n) for n in _FGL_LATERAL]
    ui = [list(lin.u_names).index(n) for n in cols]
    A = np.asarray(lin.system_matrix)[np.ix_(xi, xi)]
    B = np.asarray(lin.input_matrix)[np.ix_(xi, ui)] * np.array(gains)
    if axes == "stability":
        ca, sa = math.cos(alpha), math.sin(alpha)
        T = np.eye(4)
        T[2:, 2:] = [[ca, sa], [-sa, ca]]
        A = T @ A @ np.linalg.inv(T)
        B = T @ B
    names = ["beta", "phi", "p", "r"]
    return ct.ss(A, B, np.eye(4), np.zeros((4, len(inputs))), states=names, outputs=names,
                 inputs=list(inputs), name=f"jsbsim-{plant.kind}-lateral")


# ------------------------------------------------------------------------------ the runner
def _check_dt(dt) -> None:
    if not (isinstance(dt, int | float) and math.isfinite(dt) and dt > 0):
        raise JSBSimPlantError(f"dt: expected a positive step in s, got {dt!r}")


_CACHE: dict[tuple, JSBSimPlant] = {}


def _plant_for(aircraft, trim_point, duration: float, dt: float, integrators) -> JSBSimPlant:
    """An exported plant for a flight (cached per aircraft, step, integrators, planet, gravity)."""
    params = aircraft if isinstance(aircraft, Params) else build(aircraft)
    x0, _ = trim_vectors(params, trim_point)
    speed = float(np.linalg.norm(x0[3:6]))
    radius = planet_radius_for(speed, duration)
    h = -float(x0[2])
    key = (id(params.aircraft), dt, tuple(integrators), radius, h)
    plant = _CACHE.get(key)
    if plant is None or plant.params.aircraft is not params.aircraft:
        if len(_CACHE) >= 8:
            _CACHE.pop(next(iter(_CACHE))).close()
        plant = exported_plant(params, dt, integrators=integrators, planet_radius_ft=radius, g_altitude_ft=h)
        _CACHE[key] = plant
    return plant


def fly_jsbsim(
    plant: JSBSimPlant | Aircraft | Params,
    trim_point,
    autopilot: Autopilot,
    commands: Mapping[str, Profile | float] | None = None,
    duration: float = 10.0,
    dt: float | None = None,
    *,
    linear=None,
    signals: Mapping[str, str] | None = None,
    path: str = "auto",
    noise: Mapping[str, float] | None = None,
    bias: Mapping[str, float] | None = None,
    sensor_errors: bool = True,
    seed: int | np.random.Generator | None = 0,
    t0: float = 0.0,
    integrators: tuple[int, int, int, int] = HIGH_ORDER,
) -> Flight:
    """Fly an autopilot on a JSBSim aircraft, as :func:`flightsim.closedloop.flight.fly` flies ours.

    Parameters
    ----------
    plant : JSBSimPlant, Aircraft or Params
        A plant, or a flightsim aircraft to export (onto a flat planet sized for the
        flight, with standard gravity at the trim altitude; cached per aircraft and step).
    trim_point : TrimPoint, (state, controls) or StockTrim
        A flightsim trim point for an exported aircraft; a :class:`StockTrim` of the plant
        for JSBSim's X15.
    autopilot : Autopilot
        Called from Python every control period (JSBSim has no compiled path here).
    commands : dict of str to Profile or float, optional
        Perturbations about trim, as in :func:`~flightsim.closedloop.flight.fly`.
    duration : float
        s.
    dt : float, optional
        JSBSim's step, s: a whole fraction of the control period. Default: the control
        period in steps of at most :data:`DT_MAX_DEFAULT` (a plant's own step when a
        plant is given; a different one is refused).
    linear : LinearModel or control.StateSpace, optional
        A linear plant for the linear prediction (:func:`flightsim.closedloop.flight.predict_linear`).
    signals : dict of str to str, optional
        Autopilot name -> signal, as in :func:`~flightsim.closedloop.flight.fly` (``{"p": "p_s"}``).
    path : {"auto", "python"}
        Accepted for the same call as :func:`~flightsim.closedloop.flight.fly`; ``"compiled"`` is refused.
    noise, bias : dict of str to float, optional
    sensor_errors : bool
    seed : int, numpy.random.Generator or None
        As in :func:`~flightsim.closedloop.flight.fly`: the same draws, so both plants see the same noise.
    t0 : float
        Start time, s.
    integrators : tuple of 4 int
        JSBSim's integrators when an aircraft is exported here.

    Returns
    -------
    Flight
        Its ``meta["plant"]`` is ``"jsbsim"`` (with the plant's description and the
        command delay, one step).

    Raises
    ------
    FlightError
        As :func:`~flightsim.closedloop.flight.fly` (names, step, ...); :class:`JSBSimPlantError`
        for what only the JSBSim plant refuses.
    """
    check_autopilot_call(autopilot, duration)
    if path not in ("auto", "python"):
        raise JSBSimPlantError(f"path: the JSBSim plant runs the autopilot from Python ('auto' or "
                               f"'python'), got {path!r}")
    period = autopilot.dt
    if isinstance(plant, JSBSimPlant):
        if dt is not None and not math.isclose(dt, plant.dt, rel_tol=1e-12):
            raise JSBSimPlantError(f"dt: this plant was loaded at {plant.dt:g} s (JSBSim sets its step "
                                   f"before loading); got {dt:g}")
        dt = plant.dt
    elif dt is None:
        dt = period / math.ceil(period / DT_MAX_DEFAULT - 1e-9)
    _check_dt(dt)
    spf = steps_per_frame(autopilot, dt)
    if not isinstance(plant, JSBSimPlant):
        if not isinstance(plant, Aircraft | Params):
            raise FlightError(f"plant: expected a JSBSimPlant, an Aircraft or Params, got "
                              f"{type(plant).__name__}")
        plant = _plant_for(plant, trim_point, duration, dt, integrators)
    params = plant.params

    x_start, u0, cmd_trim = plant.start(trim_point)
    sensors = list(params.aircraft.sensors.values())
    row0 = plant.read()
    s0 = np.array([_sensor_start(plant, s, row0, x_start) for s in sensors])
    X0, Y0 = plant.convert(np.array([row0]), s0.reshape(1, -1))
    z0 = np.concatenate([Y0[0], X0[0], [_ps(Y0[0], "p_s"), _ps(Y0[0], "r_s")]])
    su = setup_flight(params, autopilot, trim_point, z0, u0, commands, signals, duration, dt, spf, t0,
                      noise, bias, sensor_errors, seed)
    sig, midx, eidx, R, NZ, n = su.sig, list(su.midx), list(su.eidx), su.R, su.NZ, su.n
    mtrim, mwrap = su.mtrim, list(su.mwrap)
    lin = None
    if linear is not None:
        lin = predict_linear(linear, autopilot, su.op, R, NZ, dt, spf, n, t0)

    readers = [plant.signal_reader(sig[m]) for m in autopilot.measurements]
    autopilot.reset(su.op)
    raw, U, E, M, S, status = _loop(plant, autopilot, params, n, spf, dt, t0, u0, cmd_trim, eidx, readers,
                                    midx, mtrim, mwrap, R, NZ, row0, s0, sensors)
    rows = raw.shape[0]
    X, Y = plant.convert(raw, S)
    t = t0 + dt * np.arange(rows)
    reason = stop_reason(params, status, float(t[-1]), Y[rows - 1], plant.params_env, E[rows - 1],
                          autopilot.effectors)
    meta = {"aircraft": params.aircraft.name, "dt": dt, "integrator": "jsbsim", "duration": duration,
            "planet": "jsbsim-flat" if plant.flat_radius_ft else "jsbsim-wgs84", "plant": "jsbsim"}
    log = FlightLog(t=t, X=X, Y=Y, U=U, params=params, status=STATUS[status], meta=dict(meta))
    if lin is not None and rows < n + 1:
        lin = dataclasses.replace(lin, t=lin.t[:rows], Y=lin.Y[:rows], X=lin.X[:rows], U=lin.U[:rows])
    meta.update(su.meta(autopilot, seed, spf, "python", getattr(autopilot, "method", "python")))
    meta.update({"jsbsim": plant.to_dict(), "command_delay_s": dt})
    return su.flight(autopilot, log, spf, M, E, lin, reason, meta)


def _ps(y: np.ndarray, name: str) -> float:
    a, p, r = y[dyn.Y_ALPHA], y[dyn.Y_P], y[dyn.Y_R]
    return p * math.cos(a) + r * math.sin(a) if name == "p_s" else r * math.cos(a) - p * math.sin(a)


def _sensor_signal(plant: JSBSimPlant, sensor) -> Callable:
    reader = plant.signal_reader(sensor.signal)
    if reader is None:
        raise JSBSimPlantError(f"sensor {sensor.name}: its signal {sensor.signal!r} is not read from "
                               "JSBSim by this plant")
    return reader


def _sensor_start(plant: JSBSimPlant, sensor, row0, x_start) -> float:
    """A sensor's state at the start: the trim point's, else in equilibrium with its signal."""
    if x_start is not None and sensor.time_constant > 0:
        return float(x_start[plant.params.state_index(f"sens_{sensor.name}")])
    return float(_sensor_signal(plant, sensor)(row0, None))


def _loop(plant, autopilot, params, n, spf, dt, t0, u0, cmd_trim, eidx, readers, midx, mtrim, mwrap,
          R, NZ, row0, s0, sensors):
    """The frame loop: read, check, (measure, update, write), run.

    Returns raw rows, the inputs in force (U), controller outputs (E) and measurements (M)
    per row, the sensor states per row and the stop status. A command written at frame
    start k acts from row k + 1 (JSBSim's one-frame delay): U is built from the frames
    after the loop, so the loop itself does per step only what JSBSim needs.
    """
    ne, nm = len(eidx), len(readers)
    names = params.input_names
    setters = plant.command_setters()
    chans = [plant.channels[names[i]] for i in eidx]
    eset = [setters[names[i]] for i in eidx]
    ebase = [cmd_trim[ch.command] for ch in chans]
    egain = [ch.gain for ch in chans]
    # the trim command on every channel (the autopilot's perturbations go on top of these)
    for name in names:
        ch = plant.channels[name]
        setters[name](cmd_trim[ch.command])
        for o in ch.others:
            plant.fdm[o] = cmd_trim.get(o, 0.0)
    slow = [j for j, r in enumerate(readers) if r is None]
    ns = len(sensors)
    sens_sig = [_sensor_signal(plant, s) for s in sensors]
    sens_coef = []
    for s in sensors:
        if s.time_constant > 0:
            a = math.exp(-dt / s.time_constant)
            k = s.time_constant / dt * (1.0 - a)
            sens_coef.append((a, 1.0 - k, k - a))
        else:
            sens_coef.append((0.0, 1.0, 0.0))
    env = plant.params_env
    c = plant.col
    ia, ib, iv, ih = c["alpha"], c["beta"], c["V"], c["h"]
    a_lo, a_hi, b_max, v_lo, v_hi, h_lo, h_hi = (float(v) for v in env)
    run = plant.fdm.run
    read = plant.read
    raw = [row0]
    S = np.empty((n + 1, ns))
    s = np.array(s0, dtype=float).reshape(ns)
    S[0] = s
    n_frames = NZ.shape[0]
    Ef = np.zeros((n_frames, ne))
    Mf = np.zeros((n_frames, nm))
    sig_prev = [sg(row0, s) for sg in sens_sig]
    m = np.zeros(nm)
    status = 0
    k = 0
    f = 0
    isfinite = math.isfinite
    while k < n:
        if k % spf == 0:
            row = raw[k]
            for j, rd in enumerate(readers):
                if rd is not None:
                    m[j] = rd(row, s)
            if slow:
                Xs, Ys = plant.convert(np.array([row]), s.reshape(1, -1))
                z = np.concatenate([Ys[0], Xs[0], [_ps(Ys[0], "p_s"), _ps(Ys[0], "r_s")]])
                for j in slow:
                    m[j] = z[midx[j]]
            mm = m - mtrim
            for j in range(nm):
                if mwrap[j]:
                    mm[j] = wrap_angle(mm[j])
            mm += NZ[f]
            Mf[f] = mm
            e = np.asarray(autopilot.update(t0 + k * dt, mm.copy(), R[f].copy()), dtype=np.float64)
            if e.shape != (ne,):
                raise FlightError(f"{autopilot.name}.update returned shape {e.shape}; expected ({ne},) "
                                  f"for effectors {autopilot.effectors}")
            Ef[f] = e
            f += 1
            el = e.tolist()
            if not all(isfinite(v) for v in el):
                status = ST_CONTROLLER
                break
            for i in range(ne):
                eset[i](ebase[i] + egain[i] * el[i])
        run()
        row = read()
        raw.append(row)
        k += 1
        if ns:
            for j, sg in enumerate(sens_sig):
                sv = sg(row, s)
                a, b0, b1 = sens_coef[j]
                s[j] = a * s[j] + b0 * sv + b1 * sig_prev[j]
                sig_prev[j] = sv
            S[k] = s
        V, al, be, hh = row[iv], row[ia], row[ib], row[ih]
        if not (isfinite(V) and isfinite(al) and isfinite(be) and isfinite(hh)):
            status = 1
        elif al < a_lo:
            status = 2
        elif al > a_hi:
            status = 3
        elif abs(be) > b_max:
            status = 4
        elif V < v_lo:
            status = 5
        elif V > v_hi:
            status = 6
        elif hh < h_lo:
            status = 7
        elif hh > h_hi:
            status = 8
        if status:
            break
    rows = len(raw)
    # per row: the frame in force (measurements, outputs) and the input in force (one row later)
    kk = np.arange(rows)
    fr = np.minimum(kk // spf, max(f - 1, 0))
    E, M = Ef[fr], Mf[fr]
    U = np.tile(np.asarray(u0, dtype=float), (rows, 1))
    Uf = np.tile(np.asarray(u0, dtype=float), (max(f, 1), 1))
    Uf[:f, eidx] += Ef[:f]
    if rows > 1:
        fu = np.minimum((kk[1:] - 1) // spf, max(f - 1, 0))
        U[1:] = Uf[fu]
    if status != ST_CONTROLLER and rows > 1:  # the last row: the state reached, under the last inputs
        U[rows - 1], E[rows - 1], M[rows - 1] = U[rows - 2], E[rows - 2], M[rows - 2]
    return np.array(raw), U, E, M, S[:rows], status
