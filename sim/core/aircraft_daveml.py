"""The ``[daveml]`` tables of an aircraft file: aerodynamics and thrust from DAVE-ML files.

Each DAVE-ML input is mapped to a kernel signal (with its unit) and each output to a coefficient
or a thrust component; the mapping is checked against the file's declared units, and the
models are compiled into one tape (:mod:`flightsim.daveml.tape`) that the dynamics kernel runs.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from flightsim import validation as V
from flightsim.core.aircraft import COEFFICIENTS, DAVEML_THRUST, Control, DaveML, DaveMLFile, DaveMLInput
from flightsim.core.units import UNITS, kind_of
from flightsim.daveml.elements import DaveMLError
from flightsim.daveml.parse import load_daveml
from flightsim.daveml.tape import TapeError, TapePart, compile_tape, required_inputs

if TYPE_CHECKING:  # the reader is passed in: model imports this module
    from flightsim.core.model import AircraftReader

#: kernel signals a DAVE-ML input may read (besides control positions), with their unit kind
DAVEML_SIGNALS = {
    "V": "speed",
    "alpha": "angle",
    "beta": "angle",
    "p": "angular rate",
    "q": "angular rate",
    "r": "angular rate",
    "p_e": "angular rate",
    "q_e": "angular rate",
    "r_e": "angular rate",
    "h": "length",
    "mach": "dimensionless",
    "qbar": "pressure",
}


#: unit spellings of DAVE-ML files (AIAA S-119 style) and the flightsim unit they mean
DAVEML_UNITS = {"ft_s": "ft/s", "m_s": "m/s", "kts": "kt", "deg": "deg", "rad": "rad",
                "deg_s": "deg/s", "rad_s": "rad/s", "ft": "ft", "m": "m", "ft2": "ft^2", "m2": "m^2",
                "nd": "1", "pct": "percent", "lbf": "lbf", "ftlbf": "ft*lbf", "lbf_ft": "ft*lbf",
                "ft_lbf": "ft*lbf", "lbf_ft2": "psf", "psf": "psf"}


#: a dimensionless signal read in percent (a throttle 0..1 as a power lever 0..100 %)
PERCENT = 0.01


# AIAA standard names of the reference geometry, checked against [geometry] when a model has them
_DAVEML_GEOMETRY = {"referenceWingArea": ("S", "ft^2"), "referenceWingSpan": ("b", "ft"),
                    "referenceWingChord": ("cbar", "ft")}


def _read_daveml_file(r: AircraftReader, t: Any, role: str, base: Path, axes: str,
                      controls: dict[str, Control], geometry: dict[str, float]) -> DaveMLFile:
    key = f"daveml.{role}"
    if not isinstance(t, dict):
        raise r.fail(key, "expected a table { file, source, inputs, outputs }")
    r.check_keys(t, f"{key}.", {"file", "source", "inputs", "outputs"},
                 {"file", "source", "inputs", "outputs"})
    f = t["file"]
    if not isinstance(f, str) or not f.strip() or "\0" in f:
        raise r.fail(f"{key}.file", "expected the path of a DAVE-ML file (relative to the aircraft "
                                    f"file's folder), found {V.describe(f)}")
    # data names files only inside its own folder: no absolute path, no way out through '..'
    # or a link (issue 16: a file must not reach outside unless the user passes the path)
    if Path(f).is_absolute():
        raise r.fail(f"{key}.file", f"expected a path relative to the aircraft file's folder {base}, "
                                    f"found the absolute path {f!r}")
    fp = (base / f).resolve()
    if not fp.is_relative_to(base):
        raise r.fail(f"{key}.file", f"expected a file inside the aircraft file's folder {base}, "
                                    f"found {f!r}, which resolves to {fp}")
    if not fp.is_file():
        raise r.fail(f"{key}.file", f"no such file {fp}; expected a DAVE-ML file")
    try:
        model = load_daveml(fp)
    except (DaveMLError, OSError) as exc:
        raise r.fail(f"{key}.file", f"not a usable DAVE-ML model: {exc}") from None
    src = t["source"]
    if not isinstance(src, str) or not src.strip():
        raise r.fail(f"{key}.source", "missing; every model must say where it comes from")
    name = fp.name
    inputs_t, outputs_t = t["inputs"], t["outputs"]
    if not isinstance(inputs_t, dict):
        raise r.fail(f"{key}.inputs", "expected a table: DAVE-ML input = { signal, unit }")
    if not isinstance(outputs_t, dict) or not outputs_t:
        raise r.fail(f"{key}.outputs", "expected a table: destination = \"DAVE-ML variable\"")
    dml_inputs = [s.name for s in model.inputs]
    signals = [*DAVEML_SIGNALS, *controls]
    inputs: list[DaveMLInput] = []
    seen: dict[str, str] = {}
    for iname, spec in inputs_t.items():
        ikey = f"{key}.inputs.{iname}"
        try:
            vid = model.var_id(iname)
        except DaveMLError:
            raise r.fail(ikey, f"not a variable of {name}; its inputs are {dml_inputs}") from None
        v = model.variables[vid]
        if v.kind != "input":
            raise r.fail(ikey, f"a {v.kind} variable of {name}, not an input; its inputs are "
                               f"{dml_inputs}")
        if vid in seen:
            raise r.fail(ikey, f"the same DAVE-ML input as {seen[vid]!r}")
        seen[vid] = iname
        if not isinstance(spec, dict):
            raise r.fail(ikey, "expected { signal, unit }")
        r.check_keys(spec, f"{ikey}.", {"signal", "unit"}, {"signal", "unit"})
        sig = spec["signal"]
        if not isinstance(sig, str):
            raise r.fail(f"{ikey}.signal", f"expected one of {', '.join(signals)}, found "
                                           f"{V.describe(sig)}")
        if sig in DAVEML_SIGNALS:
            kind = DAVEML_SIGNALS[sig]
        elif sig in controls:
            kind = "angle" if controls[sig].kind == "surface" else "dimensionless"
        else:
            raise r.fail(f"{ikey}.signal", f"expected one of {', '.join(signals)}, got {sig!r}")
        unit = spec["unit"]
        if unit == "percent" and kind == "dimensionless":
            factor = PERCENT
        elif isinstance(unit, str) and kind_of(unit) == kind:
            factor = UNITS[unit][1]
        else:
            extra = " or 'percent'" if kind == "dimensionless" else ""
            raise r.fail(f"{ikey}.unit", f"signal {sig} is of kind {kind!r}: expected a unit of that "
                                         f"kind{extra}, got {unit!r}")
        declared = DAVEML_UNITS.get(v.units)
        if declared is None:
            raise r.fail(f"{ikey}.unit", f"{name} declares {v.name} in {v.units!r}, which flightsim "
                                         f"cannot check; known DAVE-ML units: {', '.join(DAVEML_UNITS)}")
        if declared != unit:
            raise r.fail(f"{ikey}.unit", f"{name} declares {v.name} in {v.units!r}: expected unit "
                                         f"{declared!r}, got {unit!r}")
        inputs.append(DaveMLInput(iname, sig, unit, 1.0 / factor))
    allowed = COEFFICIENTS[axes] if role == "aero" else DAVEML_THRUST
    outputs = []
    for dest, var in outputs_t.items():
        okey = f"{key}.outputs.{dest}"
        if dest not in allowed:
            what = f"a coefficient of {axes} axes" if role == "aero" else "a body-axis thrust component"
            raise r.fail(okey, f"unknown destination; expected {what}: {', '.join(allowed)}")
        if not isinstance(var, str):
            raise r.fail(okey, f"expected the name or varID of a variable of {name}")
        try:
            vid = model.var_id(var)
        except DaveMLError:
            raise r.fail(okey, f"{var!r} is not a variable of {name}; its outputs are "
                               f"{[s.name for s in model.outputs]}") from None
        v = model.variables[vid]
        want = "1" if role == "aero" else ("lbf" if dest in ("Fx", "Fy", "Fz") else "ft*lbf")
        if DAVEML_UNITS.get(v.units) != want:
            raise r.fail(okey, f"{name} gives {v.name} in {v.units!r}; expected {want!r}")
        outputs.append((dest, var))
    try:
        need = required_inputs(model, [o[1] for o in outputs])
    except TapeError as exc:
        raise r.fail(f"{key}.outputs", str(exc)) from None
    missing = [model.variables[k].name for k in need if k not in seen]
    if missing:
        raise r.fail(f"{key}.inputs", f"the outputs need the input(s) {missing} of {name}; map each "
                                      "to { signal, unit }")
    for std, (gkey, gunit) in _DAVEML_GEOMETRY.items():
        ids = [k for k, v in model.variables.items() if v.name == std and v.kind == "constant"]
        if len(ids) == 1 and DAVEML_UNITS.get(model.variables[ids[0]].units) == gunit:
            theirs = model.constants[ids[0]]
            ours = geometry[gkey]
            if abs(ours - theirs) > 1e-9 * abs(theirs):
                raise r.fail(f"geometry.{gkey}", f"{ours:.10g} {gunit} differs from {name}'s {std} = "
                                                 f"{theirs:.10g}; expected the same reference geometry")
    return DaveMLFile(role, str(fp), src, tuple(inputs), tuple(outputs), model)


def read_daveml(r: AircraftReader, data: dict, axes: str, controls: dict[str, Control],
                geometry: dict[str, float], base: Path) -> DaveML | None:
    """The ``[daveml]`` tables of ``data`` (None without one); DAVE-ML paths are relative to ``base``."""
    if "daveml" not in data:
        return None
    d = r.table(data, "daveml")
    r.check_keys(d, "daveml.", {"aero", "propulsion"})
    if not d:
        raise r.fail("daveml", "expected [daveml.aero] and/or [daveml.propulsion]")
    files = tuple(_read_daveml_file(r, d[role], role, base, axes, controls, geometry)
                  for role in ("aero", "propulsion") if role in d)
    try:
        tape = compile_tape([TapePart(f.model, [i.name for i in f.inputs], [o[1] for o in f.outputs],
                                      [i.scale for i in f.inputs]) for f in files])
    except TapeError as exc:
        raise r.fail("daveml", f"cannot compile the DAVE-ML models: {exc}") from None
    return DaveML(files, tape)
