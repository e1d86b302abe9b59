"""The exported aerodynamics: one JSBSim function per coefficient and axis, built from the same
variables, terms, tables and drag polar as flightsim's kernel.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

from flightsim.core.aircraft import Aircraft, Table
from flightsim.jsbsim.export_model import ControlProperties, JSBSimExportError
from flightsim.jsbsim.export_xml import P, V, el, num, op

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
    tab = el("table")
    tab.append(el("independentVar", text=_variable(t.inputs[0], cprops).text, lookup="row"))
    if len(t.inputs) == 1:
        rows = "\n".join(f"{num(b)} {num(v)}" for b, v in zip(t.breakpoints[0], t.values, strict=True))
    else:
        tab.append(el("independentVar", text=_variable(t.inputs[1], cprops).text, lookup="column"))
        head = " ".join(num(b) for b in t.breakpoints[1])
        body = [f"{num(b)} " + " ".join(num(v) for v in row)
                for b, row in zip(t.breakpoints[0], t.values, strict=True)]
        rows = "\n".join([head, *body])
    tab.append(el("tableData", text="\n" + rows + "\n"))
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
        f = el("function", el("description", text=desc), expr, name=f"{_PREFIX}/{name}")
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


def aerodynamics(ac: Aircraft, cprops) -> ET.Element:
    """The ``<aerodynamics>`` element: every coefficient on its axis."""
    aero = el("aerodynamics")
    lo, hi = ac.envelope.get("alpha_min"), ac.envelope.get("alpha_max")
    if lo is not None and hi is not None:
        aero.append(ET.Comment(" alpha range FGTrim searches (the aircraft's envelope) "))
        aero.append(el("alphalimits", el("min", text=num(lo)), el("max", text=num(hi)), unit="RAD"))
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
            aero.append(el("function", el("description", text=f"{coef}: {desc}"),
                            op("sum", *terms, V(0.0)) if len(terms) == 1 else op("sum", *terms),
                            name=f"{_PREFIX}/{coef}-{part}"))
        total = op("sum", P(f"{_PREFIX}/{coef}-steady"),
                   op("product", P(f"{_PREFIX}/{coef}-adot"), P(f"{_PREFIX}/alphadot-hat")),
                   op("product", P(f"{_PREFIX}/{coef}-bdot"), P(f"{_PREFIX}/betadot-hat")))
        aero.append(el("function", el("description", text=f"{coef}, total"), total,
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
        ax = el("axis", **attrib)
        ax.append(el("function", op("product", *factors), name=f"aero/force-moment/{coef}"))
        aero.append(ax)
    return aero
