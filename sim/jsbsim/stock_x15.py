"""JSBSim's stock X15 as a plant: the copy with the two edits that let it trim near Mach 6, and
its channels in ``aircraft/x15.toml``'s layout and control signs (gearings measured on it).
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

from flightsim.analysis.trim import trim
from flightsim.core.model import load_aircraft
from flightsim.core.params import Params, build, evaluate
from flightsim.jsbsim.plant import DT_MAX_DEFAULT, ControlChannel, JSBSimPlant, JSBSimPlantError, check_dt
from flightsim.jsbsim.session import HIGH_ORDER
from flightsim.jsbsim.stock_start import settle, start_stock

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
