"""Small builders of JSBSim XML: elements, properties, values, function operations and vectors,
with numbers written so that they read back exactly.
"""

from __future__ import annotations

import copy
import math
import xml.etree.ElementTree as ET

import numpy as np
from flightsim.jsbsim.export_model import JSBSimExportError


def num(x: float) -> str:
    """A float written so that it reads back exactly."""
    x = float(x)
    if not math.isfinite(x):
        raise JSBSimExportError(f"cannot write the non-finite number {x} into a JSBSim file")
    return repr(x + 0.0)  # no "-0.0"


def el(tag: str, *children: ET.Element, text: str | None = None, **attrib: str) -> ET.Element:
    e = ET.Element(tag, {k.rstrip("_"): v for k, v in attrib.items()})
    if text is not None:
        e.text = text
    # copies, so that one sub-expression may appear in several places of a function
    e.extend(copy.deepcopy(c) for c in children)
    return e


def P(name: str) -> ET.Element:
    """``<property>name</property>``."""
    return el("property", text=name)


def V(x: float) -> ET.Element:
    """``<value>x</value>``."""
    return el("value", text=num(x))


def op(tag: str, *args: ET.Element) -> ET.Element:
    """A function operation (``sum``, ``product``, ``max`` ...) of its arguments."""
    return el(tag, *args)


def clamp(x: ET.Element, lo: float, hi: float) -> ET.Element:
    return op("max", V(lo), op("min", V(hi), x))


def vector(tag: str, v, unit: str | None = None, name: str | None = None) -> ET.Element:
    attrib = {}
    if name is not None:
        attrib["name"] = name
    if unit is not None:
        attrib["unit"] = unit
    e = el(tag, **attrib)
    for axis, comp in zip("xyz", v, strict=True):
        e.append(el(axis, text=num(comp)))
    return e


def structural_inches(p_body_ft) -> np.ndarray:
    """A body-axis position (x fwd, y right, z down; ft) in JSBSim's structural frame, inches."""
    p = np.asarray(p_body_ft, dtype=float)
    return np.array([-12.0 * p[0], 12.0 * p[1], -12.0 * p[2]])
