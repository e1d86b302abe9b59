"""JSBSim's stock aircraft as plants: :func:`stock_plant` loads any model the installed jsbsim
package ships as a :class:`~flightsim.jsbsim.plant.JSBSimPlant`.

* ``X15`` is :func:`~flightsim.jsbsim.stock_x15.stock_x15_plant`: JSBSim's X15 with two edits (a
  trimmed stabilizer and a thrust throttleable from zero, without which it cannot trim near
  Mach 6), logged in the layout of ``aircraft/x15.toml`` with that file's control signs;
* any other model is loaded as shipped. Its signal table (:func:`signal_table`) is a
  flightsim aircraft made from the loaded model's own mass, inertia, reference
  geometry and controls (no aerodynamics: JSBSim computes them); its controls are
  JSBSim's effector positions in JSBSim's own signs (rad), each written through the
  standard command property with the gearing measured on the model
  (:func:`measure_gearing`).

Names (``jsbsim:NAME``) are :mod:`~flightsim.jsbsim.stock_names`'s. A flight starts from a
:class:`~flightsim.jsbsim.stock_start.StockTrim` (:mod:`flightsim.jsbsim.stock_trim`) of the same
plant.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

from flightsim.core.model import aircraft_from_dict
from flightsim.core.params import Params, build
from flightsim.jsbsim.plant import DT_MAX_DEFAULT, ControlChannel, JSBSimPlant, JSBSimPlantError, check_dt
from flightsim.jsbsim.session import HIGH_ORDER
from flightsim.jsbsim.stock_names import PREFIX, resolve, stock_root
from flightsim.jsbsim.stock_start import settle, start_stock
from flightsim.jsbsim.stock_x15 import stock_x15_plant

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

    ``X15`` is :func:`~flightsim.jsbsim.stock_x15.stock_x15_plant` (edited, see its module); any other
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
