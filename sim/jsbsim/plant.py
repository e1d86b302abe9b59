"""JSBSim as a second plant: the plant object the runner flies, and flightsim aircraft exported to it.

A :class:`JSBSimPlant` is a loaded JSBSim aircraft with a signal table (the flightsim
:class:`~flightsim.core.params.Params` whose states, inputs and outputs its flights are
logged as), one :class:`ControlChannel` per flightsim control and a starter that puts
JSBSim at a trim point. :func:`flightsim.jsbsim.runner.fly_jsbsim` flies autopilots on it.

Three kinds of JSBSim aircraft:

* **exported** (:func:`exported_plant`, here): a flightsim aircraft written by
  :mod:`flightsim.jsbsim.export` onto a flat planet and put at a flightsim trim
  point by :class:`flightsim.jsbsim.session.JSBSimSession` (matched atmosphere,
  settled alphadot). The same problem, solved by the other simulator.
* **JSBSim's stock X15** (:func:`flightsim.jsbsim.stock_x15.stock_x15_plant`): a plant
  nobody here wrote, flown in the signal layout of ``aircraft/x15.toml``, with the
  two edits :func:`flightsim.jsbsim.stock_x15.write_stock_x15` documents (a trimmed
  stabilizer and a thrust throttleable from zero) so that FGTrim can trim it near
  Parashar's condition.
* **any other stock model** (:func:`flightsim.jsbsim.stock.stock_plant`, the
  ``jsbsim:NAME`` aircraft of the command line): loaded as shipped, with a signal
  table made from its own mass, geometry and controls.

Signals: states and outputs are JSBSim's own numbers where JSBSim has them
(air data, attitude, rates, forces and moments about the CG, aero coefficients
from its aero forces and moments, effector and actuator positions); positions are
in a fixed NED frame at the start (the flat frame on the exported flat planet;
on JSBSim's round Earth the NED axes at the start, with ``down = -h``); Euler
angles are JSBSim's local ones. Sensor readings (first-order transducers of the
aircraft file, which JSBSim does not model) are computed by the runner from the
sampled signal.
"""

from __future__ import annotations

import dataclasses
import math
import os
import tempfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from flightsim.closedloop.preflight import FlightError, trim_vectors
from flightsim.core import dynamics as dyn
from flightsim.core.aircraft import Aircraft
from flightsim.core.integrate import envelope_vector
from flightsim.core.model import load_aircraft
from flightsim.core.params import Params, build
from flightsim.core.state import quaternion_from_euler
from flightsim.core.units import G0_FT_S2
from flightsim.jsbsim.export import export_jsbsim
from flightsim.jsbsim.export_model import FLAT_PLANET_RADIUS_FT, safe_name, thrust_property
from flightsim.jsbsim.session import HIGH_ORDER, JSBSimSession, _dcm_ned_ecef

#: the largest default JSBSim step, s (each command acts one step late: keep it small)
DT_MAX_DEFAULT = 0.0025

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
    """A loaded JSBSim aircraft that flightsim's autopilots can fly (``runner.fly_jsbsim``).

    Build one with :func:`exported_plant` or :mod:`flightsim.jsbsim.stock`; reuse it for many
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
        psi = -((math.pi - psi) % (2.0 * math.pi) - math.pi)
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
            Y[:, yi[k]] = -((math.pi - Y[:, yi[k]]) % (2.0 * math.pi) - math.pi)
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
    check_dt(dt)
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
            rate = f"fcs/flightsim/{safe_name(name)}-actuator-rate"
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



def check_dt(dt) -> None:
    """Refuse a JSBSim step that is not a positive finite number of seconds."""
    if not (isinstance(dt, int | float) and math.isfinite(dt) and dt > 0):
        raise JSBSimPlantError(f"dt: expected a positive step in s, got {dt!r}")
