"""What changes when a scenario's reference condition is flown on the round, rotating Earth.

For the X-15 (``x15-lateral-decoupling``; issue 19): Parashar's thesis, like flightsim's default,
puts the aircraft on a flat Earth with constant gravity. At 123,000 ft and 6,000 ft/s the round
Earth's gravity is 1.2 % lower and the centrifugal relief V^2 / (R + h) 5.3 % of it, and on the
rotating Earth the Coriolis term 2 Omega V cos(lat) adds or takes 2.7 % more with the heading.
:func:`planet_comparison` trims at the same speed and altitude on each planet and place,
linearizes there, redoes the design there, flies its steps, flies the flat-Earth design there
too, and puts trim, modes and decoupling side by side in one table. The flights are flightsim's
own nonlinear model whatever plant the run chose (the JSBSim export flies a flat Earth only).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from flightsim.analysis.linearize import linearize
from flightsim.analysis.trim import TrimPoint
from flightsim.closedloop import metrics as mt
from flightsim.closedloop.flight import fly
from flightsim.closedloop.profiles import Step
from flightsim.core import dynamics as dyn
from flightsim.core.aircraft import Aircraft
from flightsim.core.units import G0_FT_S2
from flightsim.scenario.planet import Where
from flightsim.scenarios._common import pct, text_table

#: Edwards AFB, where the X-15 flights ended (deg)
EDWARDS = (34.905, -117.884)
#: the places compared when the scenario itself flies on the flat Earth
DEFAULT_PLACES = (Where("round"),
                  Where("wgs84", EDWARDS[0], EDWARDS[1], 90.0),
                  Where("wgs84", EDWARDS[0], EDWARDS[1], 270.0))
#: the states of the modes' model (stability-axis rates, as the design's)
MODE_STATES = ["V", "alpha", "beta", "p", "q", "r", "phi", "theta", "altitude"]


@dataclass
class Column:
    """One planet and place: its trim, modes and flights."""

    where: Where
    trim: TrimPoint
    values: dict


def _euler_dcm_nb(phi, theta, psi) -> np.ndarray:
    cf, sf, ct, st, cp, sp = (math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta),
                              math.cos(psi), math.sin(psi))
    c_bn = np.array([[ct * cp, ct * sp, -st],
                     [sf * st * cp - cf * sp, sf * st * sp + cf * cp, sf * ct],
                     [cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct]])
    return c_bn.T


def effective_gravity(tp: TrimPoint) -> float:
    """The trim's upward aerodynamic + thrust force per unit mass over standard gravity."""
    f = tp.flight
    f_b = np.array([tp.y[dyn.Y_AX], tp.y[dyn.Y_AY], tp.y[dyn.Y_AZ]])
    return float(-(_euler_dcm_nb(f["phi"], f["theta"], f["psi"]) @ f_b)[2] / G0_FT_S2)


def planet_comparison(aircraft: Aircraft, trim_at: Callable[..., TrimPoint],
                      design: Callable[[TrimPoint], tuple], channels: Sequence[str],
                      amplitude: float, t_step: float, duration: float, dt: float, signals: dict,
                      places: Sequence[Where], progress=None) -> tuple[list[Column], str, dict]:
    """Flat Earth against each place: trim, modes, decoupling (design redone there; flat design).

    Parameters
    ----------
    aircraft : Aircraft
    trim_at : callable
        ``trim_at(params, **where.trim_keywords())`` -> the scenario's reference trim.
    design : callable
        ``design(tp)`` -> ``(autopilot, plant)``: the scenario's law designed at that trim, and
        the linear plant its flights are predicted with.
    channels : sequence of str
        The two decoupled channels; each is stepped by ``amplitude`` at ``t_step`` for
        ``duration`` s at step ``dt``.
    places : sequence of Where
        Compared with the flat Earth (first column).

    Returns
    -------
    (columns, table, data)
        The columns, the text table, and its plain data (JSON-safe).
    """
    wheres = [Where("flat"), *[w for w in places if not w.flat]]
    flat_law = None
    cols = []
    for where in wheres:
        if progress is not None:
            progress.step(f"planet comparison: {where.label()}")
        params = where.build(aircraft)
        tp = trim_at(params, **where.trim_keywords())
        law, plant = design(tp)
        if flat_law is None:
            flat_law = law
        v: dict = {"alpha_deg": math.degrees(tp.flight["alpha"]),
                   "theta_deg": math.degrees(tp.flight["theta"]),
                   "phi_deg": math.degrees(tp.flight["phi"]),
                   "effective_gravity_g0": effective_gravity(tp),
                   "g_local_g0": (tp.output("g_local") if not where.flat else
                                  params.env.g_ft_s2) / G0_FT_S2,
                   "max_residual": tp.max_acceleration_residual}
        for s in params.inputs:
            val = tp.controls[s.name]
            v[f"{s.name}{'_deg' if s.unit == 'rad' else ''}"] = (math.degrees(val) if s.unit == "rad"
                                                                 else val)
        lm = linearize(tp, states=MODE_STATES, axes="stability")
        modes = [(m.name, complex(m.eigenvalue)) for m in lm.modes()]
        if not cols:
            reference = _unique_names(modes)
        v["modes"] = _matched(reference, modes)
        for tag, ap in (("here", law), ("flat_design", flat_law)):
            if tag == "flat_design" and where.flat:
                continue
            for ch in channels:
                off = [c for c in channels if c != ch][0]
                f = fly(params, tp, ap, {ch: Step(amplitude, t_step)}, duration, dt, linear=plant,
                        signals=signals)
                v[f"{tag}.{ch}_step.interaction"] = mt.peak_abs(f.t, f.response(off), t_step) / amplitude
                v[f"{tag}.{ch}_step.tracking_rms"] = mt.rms_difference(
                    f.response(ch), f.linear_response(ch), amplitude)
                v[f"{tag}.{ch}_step.completed"] = bool(f.completed)
        cols.append(Column(where, tp, v))
    return cols, _table(cols, channels, duration), {
        "columns": [c.where.to_dict() | {"label": c.where.label()} for c in cols],
        "values": [c.values for c in cols]}


def _unique_names(modes: list[tuple[str, complex]]) -> list[tuple[str, complex]]:
    """The modes with repeated names numbered (``neutral (phi)``, ``neutral (phi) 2``)."""
    out, seen = [], {}
    for name, z in modes:
        seen[name] = seen.get(name, 0) + 1
        out.append((name if seen[name] == 1 else f"{name} {seen[name]}", z))
    return out


def _roots(modes: list[tuple[str, complex]]) -> list[tuple[str, complex]]:
    """Every eigenvalue with its mode's name (an oscillatory mode gives its pair)."""
    out = []
    for name, z in modes:
        out.append((name, z))
        if abs(z.imag) > 0:
            out.append((name, z.conjugate()))
    return out


def _matched(reference: list[tuple[str, complex]], modes: list[tuple[str, complex]]) -> dict:
    """Each reference (flat-Earth) mode's counterpart here: the eigenvalues are matched one to
    one, nearest first, by an optimal assignment over all of them (the names the mode
    identification gives may change between planets: the flat Earth's zero roots become the
    round Earth's height mode, two slow real roots may merge into a pair); each reference mode
    shows the root matched to its first (upper) eigenvalue, with that root's own name."""
    # lazy: scipy's assignment solver, for this table only
    from scipy.optimize import linear_sum_assignment

    ref, here = _roots(reference), _roots(modes)
    cost = np.array([[abs(zr - zh) for _, zh in here] for _, zr in ref])
    rows, cols = linear_sum_assignment(cost)
    out = {}
    for i, j in sorted(zip(rows, cols, strict=True)):
        name = ref[i][0]
        if name not in out:
            out[name] = [here[j][1].real, here[j][1].imag, here[j][0]]
    return out


def _table(cols: list[Column], channels, duration) -> str:
    def row(label, fmt):
        return [label, *[fmt(c) for c in cols]]

    def num(key, spec):
        return lambda c: format(c.values[key], spec) if key in c.values else "-"

    rows = [row("effective gravity / g0 (up force / m)", num("effective_gravity_g0", ".4f")),
            row("gravitation / g0", num("g_local_g0", ".4f")),
            row("trim alpha, deg", num("alpha_deg", ".3f")),
            row("trim theta, deg", num("theta_deg", ".3f")),
            row("trim phi (bank), deg", num("phi_deg", ".3f"))]
    for k in cols[0].values:
        if k.endswith("_deg") and k not in ("alpha_deg", "theta_deg", "phi_deg") or k == "throttle":
            rows.append(row(f"trim {k.replace('_deg', ', deg')}", num(k, ".4g")))
    rows.append(row("largest trim residual", num("max_residual", ".1e")))
    for n in cols[0].values["modes"]:
        def ev(c, n=n):
            z = c.values["modes"].get(n)
            if z is None:
                return "-"
            renamed = f" ({z[2]})" if z[2] != n and c is not cols[0] else ""
            return f"{z[0]:+.4g}{z[1]:+.4g}j{renamed}"
        rows.append(row(f"mode {n} (flat name)", ev))
    for tag, lab in (("here", "design redone here"), ("flat_design", "flat-Earth design")):
        for ch in channels:
            off = [c for c in channels if c != ch][0]
            key = f"{tag}.{ch}_step.interaction"
            rows.append(row(f"{lab}: {off} on {ch} step, %",
                            lambda c, key=key: pct(c.values[key]) if key in c.values else "-"))
            key = f"{tag}.{ch}_step.tracking_rms"
            rows.append(row(f"{lab}: {ch} rms vs linear, %",
                            lambda c, key=key: pct(c.values[key]) if key in c.values else "-"))
    return text_table(["", *[c.where.label() for c in cols]], rows,
                      title=f"Flat Earth (the thesis's) against the round and rotating Earth, same "
                            f"speed and altitude ({duration:g} s steps; interaction = peak off-axis "
                            f"/ step)")
