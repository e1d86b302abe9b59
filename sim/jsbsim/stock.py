"""JSBSim's stock aircraft as plants: ``jsbsim:NAME`` names, the edited X15, any other stock model.

A name ``jsbsim:NAME`` (:func:`parse_name`, :func:`resolve`) is one of the models the
installed jsbsim package ships (``<jsbsim root>/aircraft/NAME/NAME.xml``).
:func:`stock_plant` loads it as a :class:`~flightsim.jsbsim.plant.JSBSimPlant`:

* ``X15`` is :func:`stock_x15_plant`: JSBSim's X15 with the two edits
  :func:`write_stock_x15` documents (a trimmed stabilizer and a thrust throttleable
  from zero, without which it cannot trim near Mach 6), logged in the layout of
  ``aircraft/x15.toml`` with that file's control signs;
* any other model is loaded as shipped. Its signal table (:func:`signal_table`) is a
  flightsim aircraft made from the loaded model's own mass, inertia, reference
  geometry and controls (no aerodynamics: JSBSim computes them); its controls are
  JSBSim's effector positions in JSBSim's own signs (rad), each written through the
  standard command property with the gearing measured on the model
  (:func:`measure_gearing`).

A flight starts from a :class:`StockTrim` (:mod:`flightsim.jsbsim.stock_trim`) of the
same plant.
"""

from __future__ import annotations

import dataclasses
import math
import os
import shutil
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from flightsim.analysis.trim import trim
from flightsim.core.model import aircraft_from_dict, load_aircraft
from flightsim.core.params import Params, build, evaluate
from flightsim.jsbsim.plant import DT_MAX_DEFAULT, ControlChannel, JSBSimPlant, JSBSimPlantError, check_dt
from flightsim.jsbsim.session import HIGH_ORDER

#: the prefix of a stock JSBSim aircraft's name on the command line
PREFIX = "jsbsim:"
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


# ------------------------------------------------------------------------------ names
def parse_name(text: str) -> str | None:
    """``NAME`` of ``jsbsim:NAME``, or None when ``text`` is not such a name."""
    if not isinstance(text, str) or not text.lower().startswith(PREFIX):
        return None
    return text[len(PREFIX):]


def stock_root() -> Path:
    """The installed jsbsim package's data folder (holds ``aircraft/`` and ``engine/``)."""
    import jsbsim

    return Path(jsbsim.get_default_root_dir())


def stock_names() -> list[str]:
    """The stock models installed (folders of ``aircraft/`` holding ``NAME/NAME.xml``)."""
    adir = stock_root() / "aircraft"
    return sorted(p.name for p in adir.iterdir() if (p / f"{p.name}.xml").is_file())


def resolve(name: str) -> str:
    """The stock model's folder name for ``name`` (exact, else the one case-insensitive match).

    Raises
    ------
    JSBSimPlantError
        One line naming the folder looked in and the models there.
    """
    adir = stock_root() / "aircraft"
    if name and "/" not in name and "\\" not in name and (adir / name / f"{name}.xml").is_file():
        return name
    names = stock_names()
    match = [n for n in names if n.lower() == str(name).lower()]
    if len(match) == 1:
        return match[0]
    raise JSBSimPlantError(f"{PREFIX}{name}: no such JSBSim aircraft (looked for {adir}/{name}/{name}.xml; "
                           f"installed: {', '.join(names)})")


# ------------------------------------------------------------------------------ any stock model
#: flightsim control -> (JSBSim standard command, effector position) of a stock model
STOCK_CONTROLS = {
    "aileron": ("fcs/aileron-cmd-norm", "fcs/left-aileron-pos-rad"),
    "elevator": ("fcs/elevator-cmd-norm", "fcs/elevator-pos-rad"),
    "rudder": ("fcs/rudder-cmd-norm", "fcs/rudder-pos-rad"),
}


def measure_gearing(fdm, channels: dict[str, tuple[str, str]], delta: float = 1e-3) -> dict[str, float]:
    """Effector position (rad) per unit command of each channel, at the current initial
    condition with no body rates (central difference of the settled FCS; the FCS of the
    stock models is linear about zero command)."""
    out = {}
    for name, (cmd, pos) in channels.items():
        vals = []
        for d in (delta, -delta):
            for c, _ in channels.values():
                fdm[c] = 0.0
            fdm[cmd] = d
            fdm.run_ic()
            settle(fdm)
            vals.append(fdm[pos])
        fdm[cmd] = 0.0
        g = (vals[0] - vals[1]) / (2.0 * delta)
        if g == 0.0 or not math.isfinite(g):
            raise JSBSimPlantError(f"{name}: {cmd} does not move {pos} (gearing {g})")
        out[name] = g
    fdm.run_ic()
    return out


def _q(value, unit: str, source: str) -> dict:
    return {"value": value, "unit": unit, "source": source}


def signal_table(fdm, name: str, file: Path, gearing: dict[str, float]) -> Params:
    """A flightsim aircraft in the layout of a stock JSBSim model (what its flights are logged as).

    Mass, inertia and reference geometry are the loaded model's (they scale the
    coefficient outputs); the controls are the measured channels (limits: the effector
    positions at full command) and the throttle; there are no aerodynamics, engines or
    sensors (JSBSim flies the aircraft); the envelope is wide (a flight stops where the
    numbers stop being finite, below the ground or above 400,000 ft).
    """
    src = f"JSBSim {file.name} as loaded"
    ax = {}
    for k in ("ixx", "iyy", "izz", "ixz"):
        ax[k] = float(fdm[f"inertia/{k}-slugs_ft2"])
    controls = {}
    for c, g in gearing.items():
        lim = abs(g)
        controls[c] = {"kind": "surface", "min": _q(-lim, "rad", f"{src}: position at full command"),
                       "max": _q(lim, "rad", f"{src}: position at full command")}
    controls["throttle"] = {"kind": "throttle", "min": _q(0.0, "1", "JSBSim normalized throttle"),
                            "max": _q(1.0, "1", "JSBSim normalized throttle")}
    wide = "assumed: a signal table only; JSBSim's model has its own validity"
    data = {
        "format": "flightsim-aircraft-1", "name": f"{PREFIX}{name}",
        "description": f"signal table of JSBSim's stock {name} ({file})",
        "mass": {"mass": _q(float(fdm["inertia/mass-slugs"]), "slug", f"{src} (inertia/mass-slugs)"),
                 "Ixx": _q(ax["ixx"], "slug*ft^2", src), "Iyy": _q(ax["iyy"], "slug*ft^2", src),
                 "Izz": _q(ax["izz"], "slug*ft^2", src), "Ixz": _q(ax["ixz"], "slug*ft^2", src)},
        "geometry": {"S": _q(float(fdm["metrics/Sw-sqft"]), "ft^2", src),
                     "b": _q(float(fdm["metrics/bw-ft"]), "ft", src),
                     "cbar": _q(float(fdm["metrics/cbarw-ft"]), "ft", src)},
        "controls": controls,
        "aero": {"axes": "stability"},
        "envelope": {"alpha_min": _q(-60.0, "deg", wide), "alpha_max": _q(60.0, "deg", wide),
                     "beta_max": _q(45.0, "deg", wide), "V_min": _q(1.0, "ft/s", wide),
                     "V_max": _q(1.0e5, "ft/s", wide), "altitude_min": _q(0.0, "ft", wide),
                     "altitude_max": _q(4.0e5, "ft", wide)},
    }
    return build(aircraft_from_dict(data, str(file)))


def copy_without_io(name: str, out_dir: Path) -> Path:
    """Copy the stock model ``name`` into ``out_dir/name`` without its ``<input>`` and ``<output>``
    directives (network sockets and data files: a plant must open neither); returns the copy."""
    src = stock_root() / "aircraft" / name
    adir = out_dir / name
    shutil.copytree(src, adir)
    tree = ET.parse(adir / f"{name}.xml")
    root = tree.getroot()
    for tag in ("input", "output"):
        for el in root.findall(tag):
            root.remove(el)
    tree.write(adir / f"{name}.xml")
    return adir


def stock_plant(name: str, dt: float = DT_MAX_DEFAULT, *,
                integrators: tuple[int, int, int, int] = HIGH_ORDER) -> JSBSimPlant:
    """The stock JSBSim model ``name`` (``"X15"``, ``"737"``, ...) as a plant.

    ``X15`` is :func:`stock_x15_plant` (edited, see :func:`write_stock_x15`); any other
    model is loaded as shipped, all engines running, with the signal table of
    :func:`signal_table` and a channel per standard command that moves its effector
    (:data:`STOCK_CONTROLS`; the throttle writes engine 0's command, the other engines
    hold their trim).

    Raises
    ------
    JSBSimPlantError
        For a name that is not installed (one line listing where it looked) or a model
        that does not load.
    """
    import jsbsim

    name = resolve(name)
    if name == "X15":
        return stock_x15_plant(dt, integrators=integrators)
    os.environ.setdefault("JSBSIM_DEBUG", "0")
    check_dt(dt)
    root = stock_root()
    tmp = tempfile.TemporaryDirectory(prefix=f"flightsim-jsbsim-{name}-")
    adir = copy_without_io(name, Path(tmp.name))
    fdm = jsbsim.FGFDMExec(None)
    fdm.set_debug_level(0)
    fdm.set_dt(dt)
    if not fdm.load_model_with_paths(name, str(adir.parent), str(root / "engine"), str(adir / "Systems")):
        tmp.cleanup()
        raise JSBSimPlantError(f"{PREFIX}{name}: JSBSim could not load "
                               f"{root / 'aircraft' / name / (name + '.xml')}")
    for k, v in zip(("rate/rotational", "rate/translational", "position/rotational",
                     "position/translational"), integrators, strict=True):
        fdm[f"simulation/integrator/{k}"] = v
    fdm["ic/h-sl-ft"] = 10000.0
    fdm["ic/vt-fps"] = 400.0
    for k in ("p", "q", "r"):
        fdm[f"ic/{k}-rad_sec"] = 0.0
    fdm.run_ic()
    pm = fdm.get_property_manager()
    found = {c: v for c, v in STOCK_CONTROLS.items() if pm.get_node(v[0]) is not None
             and pm.get_node(v[1]) is not None}
    gearing = measure_gearing(fdm, found)
    file = root / "aircraft" / name / f"{name}.xml"
    params = signal_table(fdm, name, file, gearing)
    n_eng = 0
    while pm.get_node(f"propulsion/engine[{n_eng}]/thrust-lbs") is not None:
        n_eng += 1
    channels = {c: ControlChannel(c, found[c][0], 1.0 / g, found[c][1], 1.0) for c, g in gearing.items()}
    channels["throttle"] = ControlChannel("throttle", "fcs/throttle-cmd-norm[0]", 1.0,
                                          "fcs/throttle-pos-norm[0]", 1.0,
                                          others=tuple(f"fcs/throttle-cmd-norm[{i}]"
                                                       for i in range(1, n_eng)))
    meta = {"model": f"JSBSim stock {name}, as shipped (no sockets or files)", "file": str(file),
            "gearing_rad_per_unit_command": gearing, "engines": n_eng}
    thrust = tuple(f"propulsion/engine[{i}]/thrust-lbs" for i in range(n_eng))
    return JSBSimPlant(fdm, params, channels, dt, integrators, "stock", None, thrust, {}, start_stock,
                       meta, keep=tmp)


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
        Its trim points are :class:`StockTrim` from
        :func:`flightsim.jsbsim.stock_trim.trim_stock_x15` on this plant.
    """
    import jsbsim

    os.environ.setdefault("JSBSIM_DEBUG", "0")
    check_dt(dt)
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
                       {}, start_stock, meta, keep=tmp)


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
            settle(fdm)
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
            st = params.state_index(f"act_{name}") if f"act_{name}" in params._sidx else None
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

