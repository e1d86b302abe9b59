"""Aircraft files out: identified derivatives into aircraft data, and that data as TOML.

:func:`apply_identification` writes each identified term as a quantity with its source;
:func:`write_aircraft` writes the file (in the aircraft format's key order, through
:mod:`flightsim.toml_writer`) and loads it back so that only a valid aircraft is written.
"""

from __future__ import annotations

import copy
import tomllib
from collections.abc import Mapping
from pathlib import Path

from flightsim import toml_writer
from flightsim.analysis.identify import Identification
from flightsim.analysis.linear_source import IdentificationError
from flightsim.core.model import aircraft_from_dict
from flightsim.core.units import DEG


def _variable_unit(var: str, controls: Mapping[str, str] | None) -> str:
    if var in ("beta", "alpha"):
        return "1/rad"
    if var in ("p_hat", "q_hat", "r_hat", "betadot_hat", "alphadot_hat", "mach", "const"):
        return "1"
    kind = (controls or {}).get(var, "surface")
    return "1/rad" if kind == "surface" else "1"


def apply_identification(data: dict, ident: Identification, source_text: str | None = None,
                         digits: int = 10) -> dict:
    """Put identified terms into parsed aircraft-file data (a copy is returned).

    Every identified ``aero.<coefficient>.<variable>`` becomes a quantity whose source
    names the model, the converter and the assumptions; other keys are kept.

    Parameters
    ----------
    data : dict
        A parsed aircraft file (``tomllib``) with ``aero.axes = "stability"``.
    ident : Identification
    source_text : str, optional
        Overrides the generated source description.
    digits : int
        Significant digits written.
    """
    out = copy.deepcopy(data)
    aero = out.setdefault("aero", {})
    if aero.get("axes", "stability") != "stability":
        raise IdentificationError("apply_identification: the aircraft's aero.axes must be "
                                  f"'stability', got {aero.get('axes')!r}")
    aero["axes"] = "stability"
    controls = {n: c.get("kind", "surface") for n, c in out.get("controls", {}).items()}
    src = ident.source
    for ctrl in (src.inputs if src else []):
        if ctrl not in controls:
            raise IdentificationError(f"apply_identification: the aircraft has no control {ctrl!r} "
                                      f"(controls: {', '.join(controls)}); map it with control_map")
    pt = ident.point
    text = source_text or (
        f"identified: {src.label if src else 'dimensional derivatives'}; converted by "
        f"flightsim.analysis.identify ({src.axes if src else 'given'} axes, "
        f"{src.moments if src else ''} moments) at V = {pt.V:.6g} ft/s, qbar = {pt.qbar:.6g} psf, "
        f"alpha0 = {pt.alpha / DEG:.6g} deg")
    for coef, dd in ident.terms.items():
        block = aero.setdefault(coef, {})
        for var, val in dd.items():
            block[var] = {"value": float(f"{val:.{digits}g}"), "unit": _variable_unit(var, controls),
                          "source": text}
    for coef, dd in ident.given.items():
        block = aero.setdefault(coef, {})
        for var, val in dd.items():
            block[var] = {"value": float(val), "unit": "1",
                          "source": "assumed: given to the converter (a state space cannot "
                                    "separate it)"}
    return out


_TOP_ORDER = ("format", "name", "description", "mass", "geometry", "controls", "aero", "engines",
              "sensors", "envelope", "reference")


def dumps_aircraft(data: Mapping, header: str = "") -> str:
    """Aircraft-file data as TOML text (quantities inline), after a comment header.

    Parameters
    ----------
    data : mapping
        Parsed aircraft data (what ``tomllib`` gives for an aircraft file).
    header : str
        Comment text; each line is written with a leading ``# ``.
    """
    ordered = {k: data[k] for k in _TOP_ORDER if k in data}
    ordered.update({k: v for k, v in data.items() if k not in ordered})
    if isinstance(ordered.get("aero"), dict):  # coefficients in a fixed order
        aero = ordered["aero"]
        keys = [k for k in ("axes", "CL", "CD", "Cm", "CX", "CZ", "CY", "Cl", "Cn") if k in aero]
        ordered["aero"] = {**{k: aero[k] for k in keys}, **{k: v for k, v in aero.items()
                                                             if k not in keys}}
    return toml_writer.dumps(ordered, header)


def write_aircraft(path: str | Path, data: Mapping, header: str = "", check: bool = True) -> Path:
    """Write aircraft-file data as TOML and (by default) load it back with the aircraft loader.

    Parameters
    ----------
    path : str or Path
    data : mapping
    header : str
        Comment header.
    check : bool
        Load the written file with :func:`flightsim.core.model.load_aircraft` (raises
        :class:`flightsim.core.model.AircraftFileError` if it is not a valid aircraft).
    """
    text = dumps_aircraft(data, header)
    if check:
        aircraft_from_dict(tomllib.loads(text), path=str(path))
    p = Path(path)
    p.write_text(text)
    return p


def read_header(path: str | Path) -> str:
    """The leading comment block of a TOML file, without the ``#`` marks."""
    out = []
    for ln in Path(path).read_text().splitlines():
        if ln.startswith("#"):
            out.append(ln[2:] if ln.startswith("# ") else ln[1:])
        elif ln.strip() == "" and out:
            break
        elif ln.strip():
            break
    return "\n".join(out)
