"""The exported flight control system: each control's total command, its actuator (the exact
solution of flightsim's continuous model over a frame, or JSBSim's native component) and its
limits, and the engine lags; all held at equilibrium while ``simulation/dt`` is 0 or the
equilibrium property is set.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

from flightsim.core.aircraft import Aircraft, Control
from flightsim.jsbsim.export_model import (
    EQUILIBRIUM_PROPERTY,
    ControlProperties,
    JSBSimExportError,
    safe_name,
)
from flightsim.jsbsim.export_xml import P, V, clamp, el, num, op


def _dt() -> ET.Element:
    return P("simulation/dt")


def _equilibrium() -> ET.Element:
    return op("or", op("eq", _dt(), V(0.0)), op("eq", P(EQUILIBRIUM_PROPERTY), V(1.0)))


def _fcs_function(name: str, fn: ET.Element, output: str) -> ET.Element:
    return el("fcs_function", el("function", fn), el("output", text=output), name=name)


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


def flight_control(aircraft: Aircraft, cprops: dict[str, ControlProperties],
                   actuators: str) -> tuple[ET.Element, dict[str, str]]:
    """The ``<flight_control>`` element, and the engine lag state property by engine name."""
    fcs = el("flight_control", name="flightsim")
    fcs.append(ET.Comment(" 1 holds every actuator and engine lag at equilibrium (also whenever dt = 0) "))
    fcs.append(el("property", text=EQUILIBRIUM_PROPERTY, value="0"))
    for cp in cprops.values():
        for c in cp.commands:
            if c.startswith("fcs/") and c.endswith("-cmd-rad"):
                fcs.append(el("property", text=c, value="0"))
    eq = _equilibrium
    ch = el("channel", name="Actuators")
    fcs.append(ch)
    engine_states: dict[str, str] = {}
    # 1. total command (held over the frame that starts now)
    for name, cp in cprops.items():
        s = safe_name(name)
        ch.append(_fcs_function(f"flightsim/{s}-command", _command_sum(cp), f"fcs/flightsim/{s}-cmd"))
    # 2. actuators: state over the frame that just ended, under the previous command
    for name, cp in cprops.items():
        c: Control = aircraft.controls[name]
        s = safe_name(name)
        now = clamp(P(f"fcs/flightsim/{s}-cmd"), c.min, c.max)
        prev = clamp(P(f"fcs/flightsim/{s}-cmd-prev"), c.min, c.max)
        a = c.actuator
        if a is None:
            ch.append(_fcs_function(f"flightsim/{s}-position", now, cp.position))
            continue
        if actuators == "native":
            if a.order != 1:
                raise JSBSimExportError(
                    f"controls.{name}.actuator: order {a.order} has no native JSBSim actuator here; "
                    "use actuators='exact'")
            act = el("actuator", name=f"flightsim/{s}-servo")
            act.append(el("input", text=f"fcs/flightsim/{s}-cmd"))
            act.append(el("lag", text=num(1.0 / a.time_constant)))
            if math.isfinite(a.rate_limit):
                act.append(el("rate_limit", text=num(a.rate_limit)))
            act.append(el("clipto", el("min", text=num(c.min)), el("max", text=num(c.max))))
            act.append(el("output", text=cp.state))
            ch.append(act)
            ch.append(_fcs_function(f"flightsim/{s}-position",
                                    clamp(P(cp.state), c.min, c.max), cp.position))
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
        ch.append(_fcs_function(f"flightsim/{s}-position", clamp(P(cp.state), c.min, c.max),
                                cp.position))
    # 3. engine lags, on the throttle position over the frame that just ended
    for en in aircraft.engines:
        if en.time_constant <= 0:
            continue
        e = safe_name(en.name)
        st = f"fcs/flightsim/{e}-engine-state"
        engine_states[en.name] = st
        tc = aircraft.controls[en.throttle]
        tp = cprops[en.throttle]
        ts = safe_name(en.throttle)
        if tc.actuator is None:
            p0 = clamp(P(f"fcs/flightsim/{ts}-cmd-prev"), tc.min, tc.max)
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
        s = safe_name(name)
        ch.append(_fcs_function(f"flightsim/{s}-command-hold", op("sum", P(f"fcs/flightsim/{s}-cmd"), V(0.0)),
                                f"fcs/flightsim/{s}-cmd-prev"))
        if cp.kind == "throttle" and aircraft.controls[name].actuator is not None:
            ch.append(_fcs_function(f"flightsim/{s}-position-hold", op("sum", P(cp.position), V(0.0)),
                                    f"fcs/flightsim/{s}-pos-prev"))
    return fcs, engine_states
