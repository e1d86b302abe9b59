"""Write an :class:`~flightsim.core.model.Aircraft` as a JSBSim aircraft (XML).

The exported model is the same problem in JSBSim's terms, so that JSBSim can
serve as an independent witness of flightsim's equations of motion
(:mod:`flightsim.jsbsim.crosscheck`):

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

import copy
import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from datetime import date
from pathlib import Path

import numpy as np
from flightsim.core.aircraft import Aircraft, Control, Engine, Table
from flightsim.core.atmosphere import RHO_SL_SLUG_FT3
from flightsim.core.units import G0_FT_S2

#: JSBSim's weight-to-mass constant (FGJSBBase::slugtolb), lbf per slug
JSBSIM_SLUGTOLB = 32.174049
#: default radius of the flat planet, ft (see :func:`export_jsbsim`)
FLAT_PLANET_RADIUS_FT = 1.0e10
#: property that holds every actuator and engine lag at equilibrium when 1
EQUILIBRIUM_PROPERTY = "flightsim/fcs-equilibrium"
#: JSBSim's standard command (and trim) properties for surfaces of these names
STANDARD_SURFACES = {
    "elevator": ("fcs/elevator-cmd-norm", "fcs/pitch-trim-cmd-norm"),
    "aileron": ("fcs/aileron-cmd-norm", "fcs/roll-trim-cmd-norm"),
    "rudder": ("fcs/rudder-cmd-norm", "fcs/yaw-trim-cmd-norm"),
}
_ACTUATOR_MODES = ("exact", "native")


class JSBSimExportError(ValueError):
    """An aircraft or an export option that cannot be written as a JSBSim model."""


@dataclass(frozen=True)
class ControlProperties:
    """Where one flightsim control lives in the exported JSBSim model.

    Attributes
    ----------
    name : str
        The flightsim control.
    kind : str
        ``"surface"`` (rad) or ``"throttle"`` (1).
    commands : tuple of str
        Properties whose sum is the command (the first one is the one to write).
    position : str
        The effector position property (after actuator and limits).
    state : str or None
        The actuator state property, None without an actuator.
    """

    name: str
    kind: str
    commands: tuple[str, ...]
    position: str
    state: str | None


@dataclass
class JSBSimModel:
    """An exported JSBSim aircraft: its files and its property map.

    Attributes
    ----------
    name : str
        JSBSim model name (the folder and file stem).
    root : pathlib.Path
        The aircraft path to give JSBSim (the folder that holds ``name/``).
    file : pathlib.Path
        The aircraft file, ``root/name/name.xml``.
    engine_dir : pathlib.Path
        Folder of the engine and thruster files.
    controls : dict of str to ControlProperties
        By flightsim control name, in input-vector order.
    engine_states : dict of str to str
        Engine lag state property by flightsim engine name (engines with a lag).
    thrust_forces : dict of str to str
        ``external_reactions`` force name by flightsim engine name (its magnitude is the
        property :func:`thrust_property`).
    planet : dict or None
        ``{"radius_ft", "GM_ft3_s2", "g_altitude_ft"}`` of the flat planet, or None.
    actuators : str
        ``"exact"`` or ``"native"``.
    """

    name: str
    root: Path
    file: Path
    engine_dir: Path
    controls: dict[str, ControlProperties]
    engine_states: dict[str, str] = field(default_factory=dict)
    thrust_forces: dict[str, str] = field(default_factory=dict)
    planet: dict | None = None
    actuators: str = "exact"

    def to_dict(self) -> dict:
        """Plain data (paths as strings)."""
        return {
            "name": self.name,
            "root": str(self.root),
            "file": str(self.file),
            "engine_dir": str(self.engine_dir),
            "controls": {k: {"kind": c.kind, "commands": list(c.commands), "position": c.position,
                             "state": c.state} for k, c in self.controls.items()},
            "engine_states": dict(self.engine_states),
            "thrust_forces": dict(self.thrust_forces),
            "planet": self.planet,
            "actuators": self.actuators,
        }

    def load(self, dt: float, integrators: tuple[int, int, int, int] | None = None, debug: int = 0):
        """A ``jsbsim.FGFDMExec`` with this model loaded.

        Parameters
        ----------
        dt : float
            Frame time, s (set before loading, as JSBSim needs).
        integrators : tuple of 4 int, optional
            ``simulation/integrator/{rate/rotational, rate/translational,
            position/rotational, position/translational}``; e.g. ``(5, 5, 5, 5)``
            for Adams-Bashforth 4. JSBSim's defaults when None.
        debug : int
            JSBSim debug level (0 is silent).

        Returns
        -------
        jsbsim.FGFDMExec
        """
        import jsbsim

        if not (dt > 0 and math.isfinite(dt)):
            raise JSBSimExportError(f"dt: expected a positive frame time in s, got {dt}")
        fdm = jsbsim.FGFDMExec(None)
        fdm.set_debug_level(debug)
        fdm.set_dt(dt)
        ok = fdm.load_model_with_paths(self.name, str(self.root), str(self.engine_dir),
                                       str(self.root / self.name / "Systems"))
        if not ok:
            raise JSBSimExportError(f"{self.file}: JSBSim could not load the exported model")
        if self.planet is not None:
            fdm["simulation/gravity-model"] = 0
        if integrators is not None:
            keys = ("rate/rotational", "rate/translational", "position/rotational",
                    "position/translational")
            for k, v in zip(keys, integrators, strict=True):
                fdm[f"simulation/integrator/{k}"] = v
        return fdm


# --- small XML builders --------------------------------------------------------
def _num(x: float) -> str:
    """A float written so that it reads back exactly."""
    x = float(x)
    if not math.isfinite(x):
        raise JSBSimExportError(f"cannot write the non-finite number {x} into a JSBSim file")
    return repr(x + 0.0)  # no "-0.0"


def _el(tag: str, *children: ET.Element, text: str | None = None, **attrib: str) -> ET.Element:
    e = ET.Element(tag, {k.rstrip("_"): v for k, v in attrib.items()})
    if text is not None:
        e.text = text
    # copies, so that one sub-expression may appear in several places of a function
    e.extend(copy.deepcopy(c) for c in children)
    return e


def P(name: str) -> ET.Element:
    """``<property>name</property>``."""
    return _el("property", text=name)


def V(x: float) -> ET.Element:
    """``<value>x</value>``."""
    return _el("value", text=_num(x))


def op(tag: str, *args: ET.Element) -> ET.Element:
    """A function operation (``sum``, ``product``, ``max`` ...) of its arguments."""
    return _el(tag, *args)


def _clamp(x: ET.Element, lo: float, hi: float) -> ET.Element:
    return op("max", V(lo), op("min", V(hi), x))


def _vector(tag: str, v, unit: str | None = None, name: str | None = None) -> ET.Element:
    attrib = {}
    if name is not None:
        attrib["name"] = name
    if unit is not None:
        attrib["unit"] = unit
    e = _el(tag, **attrib)
    for axis, comp in zip("xyz", v, strict=True):
        e.append(_el(axis, text=_num(comp)))
    return e


def structural_inches(p_body_ft) -> np.ndarray:
    """A body-axis position (x fwd, y right, z down; ft) in JSBSim's structural frame, inches."""
    p = np.asarray(p_body_ft, dtype=float)
    return np.array([-12.0 * p[0], 12.0 * p[1], -12.0 * p[2]])


def _safe(name: str) -> str:
    s = re.sub(r"[^A-Za-z0-9_.-]", "_", name)
    if not s or not s[0].isalpha():
        s = "c_" + s
    return s


# --- property map ---------------------------------------------------------------
def control_properties(aircraft: Aircraft) -> dict[str, ControlProperties]:
    """The command, position and state properties of every control, by name."""
    out: dict[str, ControlProperties] = {}
    k_thr = 0
    seen: set[str] = set()
    for name, c in aircraft.controls.items():
        s = _safe(name)
        if s in seen:
            raise JSBSimExportError(f"controls: {name!r} clashes with another control as JSBSim name {s!r}")
        seen.add(s)
        if c.kind == "throttle":
            cmds: tuple[str, ...] = (f"fcs/throttle-cmd-norm[{k_thr}]",)
            k_thr += 1
            pos = f"fcs/{s}-pos-norm"
        elif name in STANDARD_SURFACES:
            cmds = STANDARD_SURFACES[name]
            pos = f"fcs/{s}-pos-rad"
        else:
            cmds = (f"fcs/{s}-cmd-rad",)
            pos = f"fcs/{s}-pos-rad"
        state = f"fcs/flightsim/{s}-actuator" if c.actuator is not None else None
        out[name] = ControlProperties(name, c.kind, cmds, pos, state)
    return out


# --- flight control system -----------------------------------------------------------
def _dt() -> ET.Element:
    return P("simulation/dt")


def _equilibrium() -> ET.Element:
    return op("or", op("eq", _dt(), V(0.0)), op("eq", P(EQUILIBRIUM_PROPERTY), V(1.0)))


def _fcs_function(name: str, fn: ET.Element, output: str) -> ET.Element:
    return _el("fcs_function", _el("function", fn), _el("output", text=output), name=name)


def _exp_neg(dt_expr: ET.Element, tau: float) -> ET.Element:
    """exp(-dt / tau)."""
    return op("exp", op("product", V(-1.0 / tau), dt_expr))


def _first_order_update(x: str, c: ET.Element, tau: float, rate: float) -> ET.Element:
    """Exact solution over one frame of x' = clamp((c - x) / tau, -rate, rate), c held."""
    if not math.isfinite(rate):
        # x + (c - x)(1 - e^{-dt/tau})  ==  c - (c - x) e^{-dt/tau}
        return op("difference", c, op("product", op("difference", c, P(x)), _exp_neg(_dt(), tau)))
    d = op("difference", c, P(x))
    # time spent on the rate limit: t1 = clamp((|d| - rate tau) / rate, 0, dt), then the lag
    t1 = op("min", _dt(), op("max", V(0.0), op("difference", op("quotient", op("abs", d), V(rate)),
                                                   V(tau))))
    x_lim = op("sum", P(x), op("product", op("sign", d), V(rate), t1))
    rest = op("difference", _dt(), t1)
    return op("difference", c, op("product", op("difference", c, x_lim), _exp_neg(rest, tau)))


def _second_order_update(x: str, xd: str, c: ET.Element, wn: float, zeta: float,
                         which: str) -> ET.Element:
    """Exact new position (which="x") or rate ("xd") of x'' = wn^2 (c - x) - 2 zeta wn x', c held."""
    z = op("difference", P(x), c)
    zd = P(xd)
    sig = zeta * wn
    if abs(zeta - 1.0) < 1e-9:
        e = _exp_neg(_dt(), 1.0 / wn)
        k = op("sum", op("product", V(wn), z), zd)  # wn z + z'
        if which == "x":
            return op("sum", c, op("product", e, op("sum", z, op("product", k, _dt()))))
        return op("product", e, op("difference", zd, op("product", V(wn), k, _dt())))
    if zeta < 1.0:
        wd = wn * math.sqrt(1.0 - zeta * zeta)
        e = _exp_neg(_dt(), 1.0 / sig) if sig > 0 else V(1.0)
        cc = op("cos", op("product", V(wd), _dt()))
        ss = op("sin", op("product", V(wd), _dt()))
        if which == "x":
            k = op("sum", op("product", V(sig), z), zd)
            return op("sum", c, op("product", e, op("sum", op("product", cc, z),
                                                   op("product", V(1.0 / wd), k, ss))))
        k = op("sum", op("product", V(wn * wn), z), op("product", V(sig), zd))
        return op("product", e, op("difference", op("product", cc, zd), op("product", V(1.0 / wd), k, ss)))
    r = wn * math.sqrt(zeta * zeta - 1.0)
    l1, l2 = -sig + r, -sig - r
    a = op("quotient", op("difference", zd, op("product", V(l2), z)), V(l1 - l2))
    b = op("quotient", op("difference", op("product", V(l1), z), zd), V(l1 - l2))
    e1 = op("exp", op("product", V(l1), _dt()))
    e2 = op("exp", op("product", V(l2), _dt()))
    if which == "x":
        return op("sum", c, op("product", a, e1), op("product", b, e2))
    return op("sum", op("product", V(l1), a, e1), op("product", V(l2), b, e2))


def _command_sum(cp: ControlProperties) -> ET.Element:
    if len(cp.commands) == 1:
        return op("sum", P(cp.commands[0]), V(0.0))
    return op("sum", *(P(c) for c in cp.commands))


def _fcs(aircraft: Aircraft, cprops: dict[str, ControlProperties], actuators: str) -> tuple[ET.Element,
                                                                                            dict[str, str]]:
    fcs = _el("flight_control", name="flightsim")
    fcs.append(ET.Comment(" 1 holds every actuator and engine lag at equilibrium (also whenever dt = 0) "))
    fcs.append(_el("property", text=EQUILIBRIUM_PROPERTY, value="0"))
    for cp in cprops.values():
        for c in cp.commands:
            if c.startswith("fcs/") and c.endswith("-cmd-rad"):
                fcs.append(_el("property", text=c, value="0"))
    eq = _equilibrium
    ch = _el("channel", name="Actuators")
    fcs.append(ch)
    engine_states: dict[str, str] = {}
    # 1. total command (held over the frame that starts now)
    for name, cp in cprops.items():
        s = _safe(name)
        ch.append(_fcs_function(f"flightsim/{s}-command", _command_sum(cp), f"fcs/flightsim/{s}-cmd"))
    # 2. actuators: state over the frame that just ended, under the previous command
    for name, cp in cprops.items():
        c: Control = aircraft.controls[name]
        s = _safe(name)
        now = _clamp(P(f"fcs/flightsim/{s}-cmd"), c.min, c.max)
        prev = _clamp(P(f"fcs/flightsim/{s}-cmd-prev"), c.min, c.max)
        a = c.actuator
        if a is None:
            ch.append(_fcs_function(f"flightsim/{s}-position", now, cp.position))
            continue
        if actuators == "native":
            if a.order != 1:
                raise JSBSimExportError(
                    f"controls.{name}.actuator: order {a.order} has no native JSBSim actuator here; "
                    "use actuators='exact'")
            act = _el("actuator", name=f"flightsim/{s}-servo")
            act.append(_el("input", text=f"fcs/flightsim/{s}-cmd"))
            act.append(_el("lag", text=_num(1.0 / a.time_constant)))
            if math.isfinite(a.rate_limit):
                act.append(_el("rate_limit", text=_num(a.rate_limit)))
            act.append(_el("clipto", _el("min", text=_num(c.min)), _el("max", text=_num(c.max))))
            act.append(_el("output", text=cp.state))
            ch.append(act)
            ch.append(_fcs_function(f"flightsim/{s}-position",
                                    _clamp(P(cp.state), c.min, c.max), cp.position))
            continue
        if a.order == 1:
            upd = _first_order_update(cp.state, prev, a.time_constant, a.rate_limit)
            ch.append(_fcs_function(f"flightsim/{s}-actuator-next", op("ifthen", eq(), now, upd),
                                    f"fcs/flightsim/{s}-actuator-next"))
            ch.append(_fcs_function(f"flightsim/{s}-actuator-state",
                                    op("sum", P(f"fcs/flightsim/{s}-actuator-next"), V(0.0)), cp.state))
        else:
            rate_p = f"fcs/flightsim/{s}-actuator-rate"
            xn = _second_order_update(cp.state, rate_p, prev, a.natural_frequency, a.damping, "x")
            xdn = _second_order_update(cp.state, rate_p, prev, a.natural_frequency, a.damping, "xd")
            if math.isfinite(a.rate_limit):
                step = op("product", V(a.rate_limit), _dt())
                xn = op("sum", P(cp.state), op("max", op("product", V(-1.0), step),
                                               op("min", step, op("difference", xn, P(cp.state)))))
            ch.append(_fcs_function(f"flightsim/{s}-actuator-next", op("ifthen", eq(), now, xn),
                                    f"fcs/flightsim/{s}-actuator-next"))
            ch.append(_fcs_function(f"flightsim/{s}-actuator-rate-next", op("ifthen", eq(), V(0.0), xdn),
                                    f"fcs/flightsim/{s}-actuator-rate-next"))
            ch.append(_fcs_function(f"flightsim/{s}-actuator-state",
                                    op("sum", P(f"fcs/flightsim/{s}-actuator-next"), V(0.0)), cp.state))
            ch.append(_fcs_function(f"flightsim/{s}-actuator-rate",
                                    op("sum", P(f"fcs/flightsim/{s}-actuator-rate-next"), V(0.0)), rate_p))
        ch.append(_fcs_function(f"flightsim/{s}-position", _clamp(P(cp.state), c.min, c.max),
                                cp.position))
    # 3. engine lags, on the throttle position over the frame that just ended
    for en in aircraft.engines:
        if en.time_constant <= 0:
            continue
        e = _safe(en.name)
        st = f"fcs/flightsim/{e}-engine-state"
        engine_states[en.name] = st
        tc = aircraft.controls[en.throttle]
        tp = cprops[en.throttle]
        ts = _safe(en.throttle)
        if tc.actuator is None:
            p0 = _clamp(P(f"fcs/flightsim/{ts}-cmd-prev"), tc.min, tc.max)
            p1 = p0
            now = P(tp.position)
        else:  # the actuated throttle, taken linear over the frame
            p0 = P(f"fcs/flightsim/{ts}-pos-prev")
            p1 = P(tp.position)
            now = P(tp.position)
        tau = en.time_constant
        # x(dt) = p1 - s tau + (x - p0 + s tau) e^{-dt/tau},  s = (p1 - p0) / dt
        stau = op("product", V(tau), op("quotient", op("difference", p1, p0),
                                        op("max", _dt(), V(1e-300))))
        upd = op("sum", op("difference", p1, stau),
                 op("product", op("sum", op("difference", P(st), p0), stau), _exp_neg(_dt(), tau)))
        ch.append(_fcs_function(f"flightsim/{e}-engine-next", op("ifthen", eq(), now, upd),
                                f"fcs/flightsim/{e}-engine-next"))
        ch.append(_fcs_function(f"flightsim/{e}-engine-lag",
                                op("sum", P(f"fcs/flightsim/{e}-engine-next"), V(0.0)), st))
    # 4. remember this frame's command (and actuated throttle positions) for the next frame
    for name, cp in cprops.items():
        s = _safe(name)
        ch.append(_fcs_function(f"flightsim/{s}-command-hold", op("sum", P(f"fcs/flightsim/{s}-cmd"), V(0.0)),
                                f"fcs/flightsim/{s}-cmd-prev"))
        if cp.kind == "throttle" and aircraft.controls[name].actuator is not None:
            ch.append(_fcs_function(f"flightsim/{s}-position-hold", op("sum", P(cp.position), V(0.0)),
                                    f"fcs/flightsim/{s}-pos-prev"))
    return fcs, engine_states


# --- aerodynamics --------------------------------------------------------------------
_AXIS_NAMES = {
    "stability": {"CD": ("X", "STABILITY"), "CY": ("Y", "STABILITY"), "CL": ("Z", "STABILITY"),
                  "Cl": ("ROLL", "STABILITY"), "Cm": ("PITCH", "STABILITY"), "Cn": ("YAW", "STABILITY")},
    "wind": {"CD": ("DRAG", None), "CY": ("SIDE", None), "CL": ("LIFT", None),
             "Cl": ("ROLL", "STABILITY"), "Cm": ("PITCH", "STABILITY"), "Cn": ("YAW", "STABILITY")},
    "body": {"CX": ("X", "BODY"), "CY": ("Y", "BODY"), "CZ": ("Z", "BODY"),
             "Cl": ("ROLL", "BODY"), "Cm": ("PITCH", "BODY"), "Cn": ("YAW", "BODY")},
}
_PREFIX = "aero/flightsim"


def _variable(name: str, cprops: dict[str, ControlProperties]) -> ET.Element:
    """The JSBSim expression of one aerodynamic variable of flightsim's kernel."""
    fixed = {
        "alpha": "aero/alpha-rad",
        "beta": "aero/beta-rad",
        "mach": "velocities/mach",
        "altitude": "position/h-sl-ft",
        "p_hat": f"{_PREFIX}/p-hat",
        "q_hat": f"{_PREFIX}/q-hat",
        "r_hat": f"{_PREFIX}/r-hat",
        "alphadot_hat": f"{_PREFIX}/alphadot-hat",
        "betadot_hat": f"{_PREFIX}/betadot-hat",
    }
    if name in fixed:
        return P(fixed[name])
    if name in cprops:
        return P(cprops[name].position)
    raise JSBSimExportError(f"aerodynamic variable {name!r} has no JSBSim counterpart")


def _table(t: Table, cprops) -> ET.Element:
    tab = _el("table")
    tab.append(_el("independentVar", text=_variable(t.inputs[0], cprops).text, lookup="row"))
    if len(t.inputs) == 1:
        rows = "\n".join(f"{_num(b)} {_num(v)}" for b, v in zip(t.breakpoints[0], t.values, strict=True))
    else:
        tab.append(_el("independentVar", text=_variable(t.inputs[1], cprops).text, lookup="column"))
        head = " ".join(_num(b) for b in t.breakpoints[1])
        body = [f"{_num(b)} " + " ".join(_num(v) for v in row)
                for b, row in zip(t.breakpoints[0], t.values, strict=True)]
        rows = "\n".join([head, *body])
    tab.append(_el("tableData", text="\n" + rows + "\n"))
    return tab


def _rate_functions(axes: str, b: float, cbar: float) -> list[ET.Element]:
    """b/2V, c/2V, the nondimensional rates and alphadot c/2V, betadot b/2V as named functions."""
    two_v = op("product", V(2.0), P("velocities/vt-fps"))
    b2v = op("quotient", V(b), two_v)
    c2v = op("quotient", V(cbar), two_v)
    p, r = P("velocities/p-aero-rad_sec"), P("velocities/r-aero-rad_sec")
    if axes == "body":
        ps, rs = p, r
    else:
        ca, sa = op("cos", P("aero/alpha-rad")), op("sin", P("aero/alpha-rad"))
        ps = op("sum", op("product", p, ca), op("product", r, sa))
        rs = op("difference", op("product", P("velocities/r-aero-rad_sec"), op("cos", P("aero/alpha-rad"))),
                op("product", P("velocities/p-aero-rad_sec"), op("sin", P("aero/alpha-rad"))))
    out = []
    for name, expr, desc in (
        ("b-over-2v", b2v, "b / 2V, s (computed here: aero/bi2vel is updated after the pre-functions)"),
        ("c-over-2v", c2v, "cbar / 2V, s"),
        ("p-hat", op("product", P(f"{_PREFIX}/b-over-2v"), ps),
         "p b / 2V" + ("" if axes == "body" else ", p in stability axes")),
        ("q-hat", op("product", P(f"{_PREFIX}/c-over-2v"), P("velocities/q-aero-rad_sec")), "q cbar / 2V"),
        ("r-hat", op("product", P(f"{_PREFIX}/b-over-2v"), rs),
         "r b / 2V" + ("" if axes == "body" else ", r in stability axes")),
        ("alphadot-hat", op("product", P(f"{_PREFIX}/c-over-2v"), P("aero/alphadot-rad_sec")),
         "alphadot cbar / 2V"),
        ("betadot-hat", op("product", P(f"{_PREFIX}/b-over-2v"), P("aero/betadot-rad_sec")),
         "betadot b / 2V"),
    ):
        f = _el("function", _el("description", text=desc), expr, name=f"{_PREFIX}/{name}")
        out.append(f)
    return out


def _coefficient_parts(ac: Aircraft, coef: str, cprops) -> dict[str, list[ET.Element]]:
    """Terms of one coefficient: steady, per alphadot_hat and per betadot_hat."""
    parts: dict[str, list[ET.Element]] = {"steady": [], "adot": [], "bdot": []}
    for var, val in ac.terms.get(coef, {}).items():
        if var == "const":
            parts["steady"].append(V(val))
        elif var == "alphadot_hat":
            parts["adot"].append(V(val))
        elif var == "betadot_hat":
            parts["bdot"].append(V(val))
        else:
            parts["steady"].append(op("product", V(val), _variable(var, cprops)))
    for t in ac.tables:
        if t.coefficient != coef:
            continue
        tab = _table(t, cprops)
        if t.multiplier is None:
            parts["steady"].append(tab)
        elif t.multiplier == "alphadot_hat":
            parts["adot"].append(tab)
        elif t.multiplier == "betadot_hat":
            parts["bdot"].append(tab)
        else:
            parts["steady"].append(op("product", tab, _variable(t.multiplier, cprops)))
    return parts


def _aerodynamics(ac: Aircraft, cprops) -> ET.Element:
    aero = _el("aerodynamics")
    lo, hi = ac.envelope.get("alpha_min"), ac.envelope.get("alpha_max")
    if lo is not None and hi is not None:
        aero.append(ET.Comment(" alpha range FGTrim searches (the aircraft's envelope) "))
        aero.append(_el("alphalimits", _el("min", text=_num(lo)), _el("max", text=_num(hi)), unit="RAD"))
    aero.extend(_rate_functions(ac.aero_axes, ac.b, ac.cbar))
    names = _AXIS_NAMES[ac.aero_axes]
    lift = "CZ" if ac.aero_axes == "body" else "CL"
    order = [lift] + [c for c in names if c != lift]  # the polar needs the steady lift first
    for coef in order:
        parts = _coefficient_parts(ac, coef, cprops)
        if coef == "CD" and ac.polar is not None:
            cd0, k, clmin = ac.polar
            d = op("difference", P(f"{_PREFIX}/CL-steady"), V(clmin))
            d2 = op("difference", P(f"{_PREFIX}/CL-steady"), V(clmin))
            parts["steady"] += [V(cd0), op("product", V(k), d, d2)]
        for part, desc in (("steady", "steady part"), ("adot", "per unit alphadot cbar / 2V"),
                           ("bdot", "per unit betadot b / 2V")):
            terms = parts[part] or [V(0.0)]
            aero.append(_el("function", _el("description", text=f"{coef}: {desc}"),
                            op("sum", *terms, V(0.0)) if len(terms) == 1 else op("sum", *terms),
                            name=f"{_PREFIX}/{coef}-{part}"))
        total = op("sum", P(f"{_PREFIX}/{coef}-steady"),
                   op("product", P(f"{_PREFIX}/{coef}-adot"), P(f"{_PREFIX}/alphadot-hat")),
                   op("product", P(f"{_PREFIX}/{coef}-bdot"), P(f"{_PREFIX}/betadot-hat")))
        aero.append(_el("function", _el("description", text=f"{coef}, total"), total,
                        name=f"{_PREFIX}/{coef}"))
    ref_len = {"Cl": ac.b, "Cm": ac.cbar, "Cn": ac.b}
    for coef in names:
        axis, frame = names[coef]
        factors = [P("aero/qbar-psf"), V(ac.S), P(f"{_PREFIX}/{coef}")]
        if coef in ref_len:
            factors.insert(2, V(ref_len[coef]))
        attrib = {"name": axis}
        if frame is not None:
            attrib["frame"] = frame
        ax = _el("axis", **attrib)
        ax.append(_el("function", op("product", *factors), name=f"aero/force-moment/{coef}"))
        aero.append(ax)
    return aero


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
    return _el("function", op("product", *factors, V(1.0)), name=thrust_property(en.name))


def thrust_property(engine: str) -> str:
    """The property holding one engine's thrust, lbf."""
    return f"propulsion/flightsim/{_safe(engine)}-thrust-lbs"


def _external_reactions(ac: Aircraft, cprops, engine_states) -> tuple[ET.Element, dict[str, str]]:
    ext = _el("external_reactions")
    names: dict[str, str] = {}
    for en in ac.engines:
        n = f"thrust-{_safe(en.name)}"
        if n in names.values():
            raise JSBSimExportError(f"engines: {en.name!r} clashes with another engine's JSBSim name")
        names[en.name] = n
        force = _el("force", name=n, frame="BODY")
        force.append(ET.Comment(
            f" engine {en.name}: (idle + per_throttle * state) * (1 + mach_slope M) * (rho/rho_SL)^n,"
            " along its axis (body frame) at its position (structural frame) "))
        force.append(_thrust_function(en, cprops, engine_states))
        force.append(_vector("location", structural_inches(en.position), unit="IN"))
        force.append(_vector("direction", en.direction))
        ext.append(force)
    return ext, names


def _propulsion(ac: Aircraft, n_dummy: int) -> ET.Element:
    prop = _el("propulsion")
    prop.append(ET.Comment(" thrustless engines: FGLinearization needs one; they give the throttle commands;"
                           " thrust is in external_reactions "))
    cg = structural_inches(ac.cg)
    for _ in range(n_dummy):
        eng = _el("engine", file="flightsim_zero_thrust")
        thr = _el("thruster", file="flightsim_direct")
        thr.append(_vector("location", cg, unit="IN"))
        orient = _el("orient", unit="DEG")
        for k in ("roll", "pitch", "yaw"):
            orient.append(_el(k, text="0.0"))
        thr.append(orient)
        eng.append(thr)
        prop.append(eng)
    return prop


# --- the document ------------------------------------------------------------------------
def _metrics(ac: Aircraft) -> ET.Element:
    m = _el("metrics")
    m.append(_el("wingarea", text=_num(ac.S), unit="FT2"))
    m.append(_el("wingspan", text=_num(ac.b), unit="FT"))
    m.append(_el("chord", text=_num(ac.cbar), unit="FT"))
    m.append(_vector("location", structural_inches(ac.aero_ref), unit="IN", name="AERORP"))
    m.append(_vector("location", structural_inches(ac.cg), unit="IN", name="EYEPOINT"))
    m.append(_vector("location", structural_inches(ac.cg), unit="IN", name="VRP"))
    return m


def _mass_balance(ac: Aircraft) -> ET.Element:
    J = ac.inertia
    # J = [[Ixx, -Ixy, -Ixz], [-Ixy, Iyy, -Iyz], [-Ixz, -Iyz, Izz]] with products in body axes.
    ixy, ixz, iyz = -J[0, 1], -J[0, 2], -J[1, 2]
    mb = _el("mass_balance", negated_crossproduct_inertia="false")
    mb.append(ET.Comment(" products in the structural frame (x aft, y right, z up): ixz = +Ixz_body,"
                         " ixy = -Ixy_body, iyz = -Iyz_body "))
    for tag, v in (("ixx", J[0, 0]), ("iyy", J[1, 1]), ("izz", J[2, 2]), ("ixy", -ixy), ("ixz", ixz),
                   ("iyz", -iyz)):
        mb.append(_el(tag, text=_num(v), unit="SLUG*FT2"))
    mb.append(ET.Comment(f" weight = mass x {JSBSIM_SLUGTOLB} (JSBSim's slugtolb), so JSBSim's mass is"
                         f" {_num(ac.mass)} slug "))
    mb.append(_el("emptywt", text=_num(ac.mass * JSBSIM_SLUGTOLB), unit="LBS"))
    mb.append(_vector("location", structural_inches(ac.cg), unit="IN", name="CG"))
    return mb


def _planet(radius_ft: float, g_altitude_ft: float) -> tuple[ET.Element, dict]:
    gm = G0_FT_S2 * (radius_ft + g_altitude_ft) ** 2
    pl = _el("planet", name="flightsim flat planet")
    pl.append(ET.Comment(f" a sphere of radius {radius_ft:g} ft, not rotating, no J2; standard gravity"
                         f" at {g_altitude_ft:g} ft "))
    pl.append(_el("semimajor_axis", text=_num(radius_ft), unit="FT"))
    pl.append(_el("semiminor_axis", text=_num(radius_ft), unit="FT"))
    pl.append(_el("rotation_rate", text="0.0", unit="RAD/SEC"))
    pl.append(_el("GM", text=_num(gm), unit="FT3/SEC2"))
    pl.append(_el("J2", text="0.0"))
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
    root = _el("fdm_config", name=name, version="2.0", release="ALPHA")
    hdr = _el("fileheader")
    hdr.append(_el("author", text="flightsim.jsbsim.export"))
    hdr.append(_el("filecreationdate", text=date.today().isoformat()))
    hdr.append(_el("version", text="1"))
    hdr.append(_el("description", text=f"{ac.name}: {ac.description} (exported from {ac.path})"))
    for note in (
        "Generated from a flightsim aircraft file; every number's source is in that file.",
        "Surface commands and positions are in rad (fcs/elevator-cmd-norm is 1 rad per unit here).",
        f"Set {EQUILIBRIUM_PROPERTY} = 1 (or run with dt = 0) to hold actuators and engine lags at"
        " equilibrium.",
    ):
        hdr.append(_el("note", text=note))
    root.append(hdr)
    root.append(_metrics(ac))
    root.append(_mass_balance(ac))
    root.append(_el("ground_reactions"))
    fcs, engine_states = _fcs(ac, cprops, actuators)
    ext, thrust_names = _external_reactions(ac, cprops, engine_states)
    root.append(ext)
    n_thr = sum(1 for c in ac.controls.values() if c.kind == "throttle")
    root.append(_propulsion(ac, max(1, n_thr)))
    root.append(fcs)
    root.append(_aerodynamics(ac, cprops))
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
    name = _safe(name or stem)
    tree, model = aircraft_document(aircraft, name, flat_planet=flat_planet,
                                    planet_radius_ft=planet_radius_ft, g_altitude_ft=g_altitude_ft,
                                    actuators=actuators)
    adir = out / name
    _write(tree, adir / f"{name}.xml")
    eng = _el("electric_engine", name="flightsim zero thrust")
    eng.append(ET.Comment(" no power: a placeholder engine (FGLinearization needs one) "))
    eng.append(_el("power", text="0.0", unit="WATTS"))
    ET.indent(eng, space=" ")
    _write(ET.ElementTree(eng), adir / "Engines" / "flightsim_zero_thrust.xml")
    _write(ET.ElementTree(_el("direct", name="flightsim direct")), adir / "Engines" / "flightsim_direct.xml")
    (adir / "Systems").mkdir(exist_ok=True)
    model.root = out.resolve()
    model.file = (adir / f"{name}.xml").resolve()
    model.engine_dir = (adir / "Engines").resolve()
    return model
