"""Write an :class:`~flightsim.core.model.Aircraft` as a JSBSim aircraft (XML).

The exported model is the same problem in JSBSim's terms, so that JSBSim can
serve as an independent witness of flightsim's equations of motion
(:mod:`flightsim.jsbsim.crosscheck`). This module writes the document, the mass and geometry,
the thrust and the planet; the property map is :mod:`~flightsim.jsbsim.export_model`'s, the
actuators :mod:`~flightsim.jsbsim.export_fcs`'s and the aerodynamics
:mod:`~flightsim.jsbsim.export_aero`'s:

* **mass and inertia**: the mass, the CG and the inertia tensor about it. JSBSim
  turns a weight into a mass with its own constant (``slugtolb = 32.174049``), so
  the weight written is ``mass * 32.174049`` and JSBSim's mass is ours exactly.
  Products of inertia are written with ``negated_crossproduct_inertia="false"``,
  in JSBSim's structural frame (x aft, y right, z up): there ``ixz = ∫ x z dm``
  equals our body-axis Ixz (both axes flip), while ``ixy`` and ``iyz`` change sign.
* **geometry**: S, b, cbar; the aero reference point, CG, eye point and visual
  reference point in the structural frame, inches (``x_s = -12 x``, ``y_s = 12 y``,
  ``z_s = -12 z`` from our reference point).
* **aerodynamics**: one function per coefficient and axis, built from the same
  variables as flightsim's kernel: alpha, beta, alphadot c/2V, betadot b/2V,
  p b/2V, q c/2V, r b/2V (p and r in stability axes unless the aero axes are
  body), Mach, altitude and the effector positions; linear terms, 1-D/2-D tables
  (clamped at their ends, as ours) with their multipliers, and the drag polar on
  the steady lift coefficient (the kernel's polar leaves out the alphadot and
  betadot lift, and so does this one). Stability-axis coefficients use JSBSim's
  ``frame="STABILITY"`` axes, wind-axis forces its DRAG/SIDE/LIFT axes, body axes
  its X/Y/Z and ROLL/PITCH/YAW axes. Pre-functions use only quantities that are
  current when JSBSim evaluates them (``aero/bi2vel`` and ``aero/ci2vel`` are
  updated after the pre-functions, so b/2V and c/2V are computed here).
* **thrust**: an ``<external_reactions>`` force per engine, along the engine's
  axis at its position, of magnitude
  ``(idle + per_throttle * state) * (1 + mach_slope * Mach) * (rho / rho_SL)^n``,
  with ``state`` the engine's first-order lag of its throttle's position (an FCS
  component). None of JSBSim's engine types (piston, turbine, rocket, electric)
  is this model: each has its own internal dynamics (spool-up, propellant flow,
  propeller); a force whose magnitude is that expression is flightsim's engine
  term by term. JSBSim's FGLinearization wants at least one engine, so the file
  also has one zero-power electric engine with a direct thruster per throttle
  (thrustless; it gives the throttle command properties).
* **actuators**: FCS components. With ``actuators="exact"`` (the default) each
  first-order actuator is the exact solution of flightsim's continuous model,
  ``x' = clamp((clamp(cmd) - x) / tau, -rate, rate)``, over one frame with the
  command held (zero-order hold), including the rate-limited phase; a
  second-order actuator is the exact solution without rate limit, its position
  increment then clipped to ``rate * dt`` (approximate only while the rate
  limit acts); the engine lag is exact for a held throttle (and for an actuated
  throttle that moves linearly over the frame). The discretization therefore
  adds no error, and a cross-check measures the equations of motion, not a
  filter. With ``actuators="native"`` JSBSim's own ``<actuator>`` component is
  written instead (bilinear lag, then a rate limit on its output, then the clip),
  as a JSBSim modeller would; it differs from flightsim's model by the
  bilinear discretization and, when the rate limit acts, by its order.
  Whenever ``simulation/dt`` is 0 (``run_ic``, FGTrim, FGLinearization) or the
  property ``flightsim/fcs-equilibrium`` is 1, every actuator and engine lag sits
  at equilibrium with its command, which is what trim and linearization of the
  rigid body need.
* **commands**: a surface named elevator, aileron or rudder takes JSBSim's
  standard command plus its trim (``fcs/elevator-cmd-norm + fcs/pitch-trim-cmd-norm``,
  ``aileron``/``roll``, ``rudder``/``yaw``), in radians (the ``-norm`` in the
  name is JSBSim's, the unit is rad here), so that FGTrim and FGLinearization
  drive them; the k-th throttle takes ``fcs/throttle-cmd-norm[k]``; any other
  surface takes ``fcs/<name>-cmd-rad``. A command written before ``run()`` is held
  over the frame that starts where that ``run()`` ends (JSBSim integrates each frame
  with the derivatives of the one before, so a command shows in the state one frame
  after it is written; :mod:`flightsim.jsbsim.crosscheck` writes the command of the frame
  from t_k before the ``run()`` that ends at t_k).
  Effector positions are ``fcs/<name>-pos-rad`` (surfaces) and
  ``fcs/<name>-pos-norm`` (throttles).
* **planet** (``flat_planet=True``): a sphere of a very large radius, no rotation,
  no J2, with ``GM = g0 (R + h_g)^2`` so that gravity is standard gravity at the
  altitude ``h_g``; it still falls off as 1/r^2 (2 h / R relative) and is radial,
  so over a distance d the local vertical turns by d / R.

Usage::

    from flightsim.core.model import load_aircraft
    from flightsim.jsbsim.export import export_jsbsim

    exported = export_jsbsim(load_aircraft("f86"), "out")
    fdm = exported.load(dt=1 / 240)        # a jsbsim.FGFDMExec with the model loaded
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from datetime import date
from pathlib import Path

from flightsim.core.aircraft import Aircraft, Engine
from flightsim.core.atmosphere import RHO_SL_SLUG_FT3
from flightsim.core.units import G0_FT_S2
from flightsim.jsbsim.export_aero import aerodynamics
from flightsim.jsbsim.export_fcs import flight_control
from flightsim.jsbsim.export_model import (
    EQUILIBRIUM_PROPERTY,
    FLAT_PLANET_RADIUS_FT,
    JSBSIM_SLUGTOLB,
    JSBSimExportError,
    JSBSimModel,
    control_properties,
    safe_name,
    thrust_property,
)
from flightsim.jsbsim.export_xml import P, V, el, num, op, structural_inches, vector

_ACTUATOR_MODES = ("exact", "native")


# --- propulsion ------------------------------------------------------------------------
def _thrust_function(en: Engine, cprops, engine_states) -> ET.Element:
    if en.name in engine_states:
        thr = P(engine_states[en.name])
    else:
        thr = P(cprops[en.throttle].position)
    f = op("sum", V(en.thrust_idle), op("product", V(en.thrust_per_throttle), thr))
    factors = [f]
    if en.mach_slope != 0.0:
        factors.append(op("sum", V(1.0), op("product", V(en.mach_slope), P("velocities/mach"))))
    if en.density_exponent != 0.0:
        factors.append(op("pow", op("quotient", P("atmosphere/rho-slugs_ft3"), V(RHO_SL_SLUG_FT3)),
                          V(en.density_exponent)))
    return el("function", op("product", *factors, V(1.0)), name=thrust_property(en.name))


def _external_reactions(ac: Aircraft, cprops, engine_states) -> tuple[ET.Element, dict[str, str]]:
    ext = el("external_reactions")
    names: dict[str, str] = {}
    for en in ac.engines:
        n = f"thrust-{safe_name(en.name)}"
        if n in names.values():
            raise JSBSimExportError(f"engines: {en.name!r} clashes with another engine's JSBSim name")
        names[en.name] = n
        force = el("force", name=n, frame="BODY")
        force.append(ET.Comment(
            f" engine {en.name}: (idle + per_throttle * state) * (1 + mach_slope M) * (rho/rho_SL)^n,"
            " along its axis (body frame) at its position (structural frame) "))
        force.append(_thrust_function(en, cprops, engine_states))
        force.append(vector("location", structural_inches(en.position), unit="IN"))
        force.append(vector("direction", en.direction))
        ext.append(force)
    return ext, names


def _propulsion(ac: Aircraft, n_dummy: int) -> ET.Element:
    prop = el("propulsion")
    prop.append(ET.Comment(" thrustless engines: FGLinearization needs one; they give the throttle commands;"
                           " thrust is in external_reactions "))
    cg = structural_inches(ac.cg)
    for _ in range(n_dummy):
        eng = el("engine", file="flightsim_zero_thrust")
        thr = el("thruster", file="flightsim_direct")
        thr.append(vector("location", cg, unit="IN"))
        orient = el("orient", unit="DEG")
        for k in ("roll", "pitch", "yaw"):
            orient.append(el(k, text="0.0"))
        thr.append(orient)
        eng.append(thr)
        prop.append(eng)
    return prop


# --- the document ------------------------------------------------------------------------
def _metrics(ac: Aircraft) -> ET.Element:
    m = el("metrics")
    m.append(el("wingarea", text=num(ac.S), unit="FT2"))
    m.append(el("wingspan", text=num(ac.b), unit="FT"))
    m.append(el("chord", text=num(ac.cbar), unit="FT"))
    m.append(vector("location", structural_inches(ac.aero_ref), unit="IN", name="AERORP"))
    m.append(vector("location", structural_inches(ac.cg), unit="IN", name="EYEPOINT"))
    m.append(vector("location", structural_inches(ac.cg), unit="IN", name="VRP"))
    return m


def _mass_balance(ac: Aircraft) -> ET.Element:
    J = ac.inertia
    # J = [[Ixx, -Ixy, -Ixz], [-Ixy, Iyy, -Iyz], [-Ixz, -Iyz, Izz]] with products in body axes.
    ixy, ixz, iyz = -J[0, 1], -J[0, 2], -J[1, 2]
    mb = el("mass_balance", negated_crossproduct_inertia="false")
    mb.append(ET.Comment(" products in the structural frame (x aft, y right, z up): ixz = +Ixz_body,"
                         " ixy = -Ixy_body, iyz = -Iyz_body "))
    for tag, v in (("ixx", J[0, 0]), ("iyy", J[1, 1]), ("izz", J[2, 2]), ("ixy", -ixy), ("ixz", ixz),
                   ("iyz", -iyz)):
        mb.append(el(tag, text=num(v), unit="SLUG*FT2"))
    mb.append(ET.Comment(f" weight = mass x {JSBSIM_SLUGTOLB} (JSBSim's slugtolb), so JSBSim's mass is"
                         f" {num(ac.mass)} slug "))
    mb.append(el("emptywt", text=num(ac.mass * JSBSIM_SLUGTOLB), unit="LBS"))
    mb.append(vector("location", structural_inches(ac.cg), unit="IN", name="CG"))
    return mb


def _planet(radius_ft: float, g_altitude_ft: float) -> tuple[ET.Element, dict]:
    gm = G0_FT_S2 * (radius_ft + g_altitude_ft) ** 2
    pl = el("planet", name="flightsim flat planet")
    pl.append(ET.Comment(f" a sphere of radius {radius_ft:g} ft, not rotating, no J2; standard gravity"
                         f" at {g_altitude_ft:g} ft "))
    pl.append(el("semimajor_axis", text=num(radius_ft), unit="FT"))
    pl.append(el("semiminor_axis", text=num(radius_ft), unit="FT"))
    pl.append(el("rotation_rate", text="0.0", unit="RAD/SEC"))
    pl.append(el("GM", text=num(gm), unit="FT3/SEC2"))
    pl.append(el("J2", text="0.0"))
    return pl, {"radius_ft": radius_ft, "GM_ft3_s2": gm, "g_altitude_ft": g_altitude_ft}


def aircraft_document(aircraft: Aircraft, name: str, *, flat_planet: bool = True,
                      planet_radius_ft: float = FLAT_PLANET_RADIUS_FT, g_altitude_ft: float | None = None,
                      actuators: str = "exact") -> tuple[ET.ElementTree, JSBSimModel]:
    """The JSBSim aircraft document and its property map (nothing is written).

    Parameters
    ----------
    aircraft : Aircraft
    name : str
        Model name.
    flat_planet, planet_radius_ft, g_altitude_ft, actuators
        As :func:`export_jsbsim`.

    Returns
    -------
    (xml.etree.ElementTree.ElementTree, JSBSimModel)
        The document, and the model description with paths relative to ``.``.
    """
    if actuators not in _ACTUATOR_MODES:
        raise JSBSimExportError(f"actuators: expected one of {', '.join(_ACTUATOR_MODES)}, got {actuators!r}")
    if not (planet_radius_ft > 0 and math.isfinite(planet_radius_ft)):
        raise JSBSimExportError(f"planet_radius_ft: expected a positive radius in ft, got {planet_radius_ft}")
    ac = aircraft
    if ac.daveml is not None:  # its coefficients and thrust are DAVE-ML programs, not build-up terms
        raise JSBSimExportError(f"{ac.path}: the aircraft takes its aerodynamics or thrust from DAVE-ML "
                                "files ([daveml]); the JSBSim export writes only the [aero] build-up "
                                "and [[engines]]")
    cprops = control_properties(ac)
    root = el("fdm_config", name=name, version="2.0", release="ALPHA")
    hdr = el("fileheader")
    hdr.append(el("author", text="flightsim.jsbsim.export"))
    hdr.append(el("filecreationdate", text=date.today().isoformat()))
    hdr.append(el("version", text="1"))
    hdr.append(el("description", text=f"{ac.name}: {ac.description} (exported from {ac.path})"))
    for note in (
        "Generated from a flightsim aircraft file; every number's source is in that file.",
        "Surface commands and positions are in rad (fcs/elevator-cmd-norm is 1 rad per unit here).",
        f"Set {EQUILIBRIUM_PROPERTY} = 1 (or run with dt = 0) to hold actuators and engine lags at"
        " equilibrium.",
    ):
        hdr.append(el("note", text=note))
    root.append(hdr)
    root.append(_metrics(ac))
    root.append(_mass_balance(ac))
    root.append(el("ground_reactions"))
    fcs, engine_states = flight_control(ac, cprops, actuators)
    ext, thrust_names = _external_reactions(ac, cprops, engine_states)
    root.append(ext)
    n_thr = sum(1 for c in ac.controls.values() if c.kind == "throttle")
    root.append(_propulsion(ac, max(1, n_thr)))
    root.append(fcs)
    root.append(aerodynamics(ac, cprops))
    planet = None
    if flat_planet:
        g_alt = g_altitude_ft
        if g_alt is None:
            ref = ac.reference.get("altitude")
            g_alt = float(ref.value) if ref is not None else 0.0
        pl, planet = _planet(planet_radius_ft, g_alt)
        root.append(pl)
    ET.indent(root, space=" ")
    model = JSBSimModel(name=name, root=Path("."), file=Path(name) / f"{name}.xml",
                        engine_dir=Path(name) / "Engines", controls=cprops, engine_states=engine_states,
                        thrust_forces=thrust_names, planet=planet, actuators=actuators)
    return ET.ElementTree(root), model


def _write(tree: ET.ElementTree, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tree.write(path, encoding="utf-8", xml_declaration=True)
    with path.open("a") as f:
        f.write("\n")


def export_jsbsim(aircraft: Aircraft, out_dir: str | Path, name: str | None = None, *,
                  flat_planet: bool = True, planet_radius_ft: float = FLAT_PLANET_RADIUS_FT,
                  g_altitude_ft: float | None = None, actuators: str = "exact") -> JSBSimModel:
    """Write a JSBSim aircraft from a flightsim aircraft.

    Parameters
    ----------
    aircraft : Aircraft
    out_dir : str or Path
        The JSBSim aircraft path: ``out_dir/NAME/NAME.xml`` and ``out_dir/NAME/Engines/`` are written.
    name : str, optional
        Model name; default: the aircraft file's stem (``f86``), made safe for JSBSim.
    flat_planet : bool
        Add a ``<planet>``: a non-rotating sphere of radius ``planet_radius_ft`` without J2,
        with standard gravity at ``g_altitude_ft``.
    planet_radius_ft : float
        Radius of that planet, ft. Larger makes it flatter (the vertical turns by d / R over a
        distance d, a straight path rises d^2 / 2R) but coarsens JSBSim's position, which it
        keeps in ECEF coordinates of magnitude R (resolution about R x 1.1e-16 ft). The default,
        1e10 ft, gives a 2e-6 ft resolution and a 0.014 ft rise over 16,500 ft (a minute at
        275 ft/s); :func:`flightsim.jsbsim.session.planet_radius_for` picks one for a flight.
    g_altitude_ft : float, optional
        Altitude of standard gravity on that planet; default: the aircraft's reference
        altitude (0 without one).
    actuators : str
        ``"exact"`` or ``"native"`` (see the module docstring).

    Returns
    -------
    JSBSimModel
        Paths and property map of the written model.

    Raises
    ------
    JSBSimExportError
        On an option or aircraft that cannot be written.
    """
    out = Path(out_dir)
    stem = Path(aircraft.path).stem if aircraft.path and aircraft.path != "<dict>" else aircraft.name
    name = safe_name(name or stem)
    tree, model = aircraft_document(aircraft, name, flat_planet=flat_planet,
                                    planet_radius_ft=planet_radius_ft, g_altitude_ft=g_altitude_ft,
                                    actuators=actuators)
    adir = out / name
    _write(tree, adir / f"{name}.xml")
    eng = el("electric_engine", name="flightsim zero thrust")
    eng.append(ET.Comment(" no power: a placeholder engine (FGLinearization needs one) "))
    eng.append(el("power", text="0.0", unit="WATTS"))
    ET.indent(eng, space=" ")
    _write(ET.ElementTree(eng), adir / "Engines" / "flightsim_zero_thrust.xml")
    _write(ET.ElementTree(el("direct", name="flightsim direct")), adir / "Engines" / "flightsim_direct.xml")
    (adir / "Systems").mkdir(exist_ok=True)
    model.root = out.resolve()
    model.file = (adir / f"{name}.xml").resolve()
    model.engine_dir = (adir / "Engines").resolve()
    return model
