"""DAVE-ML (ANSI/AIAA S-119) importer: read a model file into a :class:`~.evaluate.DaveMLModel`.

A DAVE-ML file (``<DAVEfunc>``) is a static function from input variables to output variables:
variables computed by MathML ``calculation`` elements or by table ``function`` elements, and
embedded check cases (``checkData``/``staticShot``) that say what the outputs must be. The file is
parsed by :func:`flightsim.daveml.safe_xml.parse_xml_safely` (no entity, no external DTD).

Example::

    model = load_daveml("aircraft/nesc/F16_prop.dml", self_test=True)  # runs its 9 checks
    model.evaluate({"powerLeverAngle": 42.3, "altitudeMSL": 23507.0, "mach": 0.625})["FEX"]
    f = model.evaluator(["PWR", "ALT", "RMACH"], ["FEX"])   # fast scalar path
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from flightsim.daveml.elements import (
    DEFAULT_CHECK_TOL,
    CheckSignal,
    DaveMLError,
    FunctionDef,
    GriddedTable,
    StaticShot,
    VariableDef,
)
from flightsim.daveml.evaluate import DaveMLModel
from flightsim.daveml.mathml import MathMLError, constant_fault, parse_math, references
from flightsim.daveml.safe_xml import parse_xml_safely
from flightsim.daveml.table_lookup import EXTRAPOLATIONS, INTERPOLATIONS
from flightsim.validation import MAX_XML_BYTES

__all__ = ["load_daveml"]

"""Tolerance for a check output that gives no ``<tol>`` (DAVE-ML leaves it to the tool)."""


# ------------------------------------------------------------------------ reading a file

_SEPARATORS = re.compile(r"[\s,;]+")
_FLAGS = {"isInput": "is_input", "isOutput": "is_output", "isState": "is_state",
          "isStateDeriv": "is_state_deriv", "isStdAIAA": "is_std_aiaa"}
_TOP_LEVEL = ("fileHeader", "variableDef", "breakpointDef", "griddedTableDef", "function",
              "checkData")


class _Reader:
    """Turns a parsed ``DAVEfunc`` tree into a :class:`DaveMLModel` (one use per file)."""

    def __init__(self, root: ET.Element, lines: Mapping[ET.Element, int], file: str) -> None:
        self.root, self.lines, self.file = root, lines, file

    # -- helpers
    def error(self, message: str, el: ET.Element | None = None, ident: str | None = None,
              element: str | None = None) -> DaveMLError:
        return DaveMLError(message, file=self.file,
                           element=element or (el.tag if el is not None else None),
                           ident=ident, line=self.lines.get(el) if el is not None else None)

    def attr(self, el: ET.Element, name: str, ident: str | None = None) -> str:
        value = el.get(name)
        if value is None or not value.strip():
            raise self.error(f"missing required attribute {name!r}", el, ident)
        return value.strip()

    def number_attr(self, el: ET.Element, name: str, ident: str | None) -> float | None:
        text = el.get(name)
        if text is None:
            return None
        try:
            x = float(text)
        except ValueError:
            raise self.error(f"attribute {name}={text!r} is not a number", el, ident) from None
        if math.isnan(x) or (math.isinf(x) and name not in ("minValue", "maxValue", "min", "max")):
            raise self.error(f"attribute {name}={text!r}: expected a finite number", el, ident)
        return x

    def numbers(self, el: ET.Element, ident: str | None, what: str) -> list[float]:
        tokens = [t for t in _SEPARATORS.split("".join(el.itertext())) if t]
        out = []
        for k, tok in enumerate(tokens):
            try:
                x = float(tok)
            except ValueError:
                where = "" if what == el.tag else f"{what}: "
                raise self.error(f"{where}entry {k + 1} {tok!r} is not a number", el,
                                 ident) from None
            if not math.isfinite(x):
                where = "" if what == el.tag else f"{what}: "
                raise self.error(f"{where}entry {k + 1} is {tok!r}; expected a finite number",
                                 el, ident)
            out.append(x)
        return out

    # -- the file
    def read(self) -> DaveMLModel:
        if self.root.tag != "DAVEfunc":
            raise self.error(f"root element is <{self.root.tag}>, expected <DAVEfunc>",
                             self.root)
        header = self.root.find("fileHeader")
        title = header.get("name", "") if header is not None else ""
        var_els: list[ET.Element] = []
        breakpoints: dict[str, tuple[float, ...]] = {}
        tables: dict[str, GriddedTable] = {}
        fn_els: list[ET.Element] = []
        check_els: list[ET.Element] = []
        for el in self.root:
            if el.tag == "variableDef":
                var_els.append(el)
            elif el.tag == "breakpointDef":
                bp_id = self.attr(el, "bpID")
                if bp_id in breakpoints:
                    raise self.error("duplicate bpID", el, bp_id)
                breakpoints[bp_id] = self.breakpoint_values(el, bp_id, "bpVals")
            elif el.tag == "griddedTableDef":
                gt = self.gridded_table(el, breakpoints, require_id=True)
                if gt.gt_id in tables:
                    raise self.error("duplicate gtID", el, gt.gt_id)
                tables[gt.gt_id] = gt
            elif el.tag == "function":
                fn_els.append(el)
            elif el.tag == "checkData":
                check_els.append(el)
            elif el.tag != "fileHeader":
                raise self.error(
                    "unsupported element; expected one of " + ", ".join(_TOP_LEVEL), el)
        variables, calcs = self.variables(var_els)
        functions = [self.function(el, variables, breakpoints, tables) for el in fn_els]
        by_dep: dict[str, FunctionDef] = {}
        for el, fn in zip(fn_els, functions, strict=True):
            if fn.dependent in by_dep:
                raise self.error(f"variable {fn.dependent!r} is already the output of "
                                 f"function {by_dep[fn.dependent].name!r}", el, fn.name)
            if fn.dependent in calcs:
                raise self.error(f"variable {fn.dependent!r} has a <calculation> and is also "
                                 "this function's dependentVarRef; expected one of the two",
                                 el, fn.name)
            by_dep[fn.dependent] = fn
        variables = {k: self.classify(v, k in calcs, k in by_dep) for k, v in variables.items()}
        constants = {k: v.initial_value for k, v in variables.items() if v.kind == "constant"}
        for var_id, tree in calcs.items():
            fault = constant_fault(tree, constants)
            if fault:
                raise DaveMLError(f"calculation {fault}; expected a divisor that is not always 0",
                                  file=self.file, element="variableDef", ident=var_id,
                                  line=variables[var_id].line)
        shots = [s for el in check_els for s in self.check_data(el, variables)]
        return DaveMLModel._build(self.file, title, variables, calcs, by_dep, tables, shots,
                                  self.lines_of(var_els))

    def lines_of(self, els: Iterable[ET.Element]) -> dict[str, int | None]:
        return {el.get("varID", ""): self.lines.get(el) for el in els}

    def breakpoint_values(self, el: ET.Element, ident: str, child: str) -> tuple[float, ...]:
        vals_el = el.find(child) if child else el
        if vals_el is None:
            raise self.error(f"missing <{child}>", el, ident)
        vals = self.numbers(vals_el, ident, "breakpoints")
        if not vals:
            raise self.error("no breakpoint values", el, ident)
        if not all(math.isfinite(x) for x in vals):
            raise self.error("breakpoints must be finite numbers", el, ident)
        for k, (a, b) in enumerate(zip(vals, vals[1:], strict=False)):
            if not b > a:
                raise self.error(f"breakpoints must be strictly increasing; value {k + 2} "
                                 f"({b!r}) follows {a!r}", el, ident)
        return tuple(vals)

    def gridded_table(self, el: ET.Element, breakpoints: Mapping[str, tuple[float, ...]],
                      require_id: bool) -> GriddedTable:
        gt_id = self.attr(el, "gtID") if require_id else el.get("gtID", "")
        ident = gt_id or el.get("name")
        refs = el.find("breakpointRefs")
        if refs is None:
            raise self.error("missing <breakpointRefs>", el, ident)
        bp_ids = []
        for ref in refs.findall("bpRef"):
            bp_id = self.attr(ref, "bpID", ident)
            if bp_id not in breakpoints:
                raise self.error(f"bpRef names unknown bpID {bp_id!r}; known: "
                                 f"{sorted(breakpoints)}", ref, ident, "griddedTableDef")
            bp_ids.append(bp_id)
        if not bp_ids:
            raise self.error("<breakpointRefs> holds no <bpRef>", el, ident)
        table_el = el.find("dataTable")
        if table_el is None:
            raise self.error("missing <dataTable>", el, ident)
        data = self.numbers(table_el, ident, "dataTable")
        bps = tuple(breakpoints[b] for b in bp_ids)
        shape = tuple(len(b) for b in bps)
        if len(data) != math.prod(shape):
            raise self.error(
                f"dataTable has {len(data)} values, expected {math.prod(shape)} = "
                + " x ".join(f"{n} ({b})" for n, b in zip(shape, bp_ids, strict=True)),
                el, ident, "griddedTableDef")
        return GriddedTable(gt_id, el.get("name", ""), tuple(bp_ids), bps,
                            np.asarray(data, dtype=float).reshape(shape))

    def variables(self, els: list[ET.Element]) -> tuple[dict[str, VariableDef], dict[str, Any]]:
        variables: dict[str, VariableDef] = {}
        calcs: dict[str, Any] = {}
        for el in els:
            var_id = self.attr(el, "varID")
            if var_id in variables:
                raise self.error("duplicate varID", el, var_id)
            flags = {field: el.find(tag) is not None for tag, field in _FLAGS.items()}
            desc = el.find("description")
            vdef = VariableDef(
                var_id=var_id, name=self.attr(el, "name", var_id),
                units=self.attr(el, "units", var_id), kind="",
                initial_value=self.number_attr(el, "initialValue", var_id),
                min_value=self.number_attr(el, "minValue", var_id),
                max_value=self.number_attr(el, "maxValue", var_id),
                description=" ".join((desc.text or "").split()) if desc is not None else "",
                line=self.lines.get(el), **flags)
            if (vdef.min_value is not None and vdef.max_value is not None
                    and vdef.min_value > vdef.max_value):
                raise self.error(f"minValue {vdef.min_value} exceeds maxValue "
                                 f"{vdef.max_value}", el, var_id)
            variables[var_id] = vdef
            calc = el.find("calculation")
            if calc is not None:
                math_el = calc.find("math")
                if math_el is None:
                    raise self.error("<calculation> holds no <math>", el, var_id)
                try:
                    calcs[var_id] = parse_math(math_el, self.lines)
                except MathMLError as exc:
                    raise DaveMLError(str(exc), file=self.file, element="variableDef",
                                      ident=var_id, line=exc.line) from None
        for var_id, tree in calcs.items():
            # membership per reference, not a set difference with variables.keys() (which copies
            # every key for every calculation: quadratic in a long chain; tools/bench_daveml.py)
            unknown = sorted(r for r in references(tree) if r not in variables)
            if unknown:
                raise DaveMLError(f"calculation references unknown varID(s) {unknown}",
                                  file=self.file, element="variableDef", ident=var_id,
                                  line=variables[var_id].line)
        return variables, calcs

    def classify(self, v: VariableDef, calculated: bool, tabulated: bool) -> VariableDef:
        if calculated or tabulated:
            if v.is_input:
                raise DaveMLError("flagged <isInput/> but also computed by a "
                                  + ("calculation" if calculated else "function"),
                                  file=self.file, element="variableDef", ident=v.var_id,
                                  line=v.line)
            return replace(v, kind="calculation" if calculated else "function")
        if v.is_input or v.is_state:
            return replace(v, kind="input")
        if v.initial_value is None:
            raise DaveMLError("has no calculation, no function, no initialValue and is not "
                              "flagged <isInput/>; expected one of them", file=self.file,
                              element="variableDef", ident=v.var_id, line=v.line)
        return replace(v, kind="constant")

    def function(self, el: ET.Element, variables: Mapping[str, VariableDef],
                 breakpoints: Mapping[str, tuple[float, ...]],
                 tables: Mapping[str, GriddedTable]) -> FunctionDef:
        name = el.get("name", "")
        ident = name or None

        def var_ref(ref: ET.Element) -> str:
            var_id = self.attr(ref, "varID", ident)
            if var_id not in variables:
                raise self.error(f"<{ref.tag}> names unknown varID {var_id!r}", ref, ident,
                                 "function")
            return var_id

        def indep(ref: ET.Element) -> tuple[str, float | None, float | None, str, str]:
            var_id = var_ref(ref)
            extrap = ref.get("extrapolate", "neither")
            interp = ref.get("interpolate", "linear")
            if extrap not in EXTRAPOLATIONS:
                raise self.error(f"extrapolate={extrap!r}; expected one of "
                                 f"{list(EXTRAPOLATIONS)}", ref, ident, "function")
            if interp not in INTERPOLATIONS:
                raise self.error(f"interpolate={interp!r} is not supported; expected one of "
                                 f"{list(INTERPOLATIONS)}", ref, ident, "function")
            return (var_id, self.number_attr(ref, "min", ident),
                    self.number_attr(ref, "max", ident), extrap, interp)

        pts = el.findall("independentVarPts")
        if pts:  # DAVE-ML "simple" function: breakpoints and values inline
            dep_el = el.find("dependentVarPts")
            if dep_el is None:
                raise self.error("has <independentVarPts> but no <dependentVarPts>", el, ident)
            bps = {f"{name}#{k}": self.breakpoint_values(p, ident or "", "")
                   for k, p in enumerate(pts)}
            data = self.numbers(dep_el, ident, "dependentVarPts")
            shape = tuple(len(b) for b in bps.values())
            if len(data) != math.prod(shape):
                raise self.error(f"dependentVarPts has {len(data)} values, expected "
                                 f"{math.prod(shape)} for breakpoints of sizes {shape}", el,
                                 ident)
            table = GriddedTable("", name, tuple(bps), tuple(bps.values()),
                                 np.asarray(data, dtype=float).reshape(shape))
            return FunctionDef(name, var_ref(dep_el), tuple(indep(p) for p in pts), table)

        refs = el.findall("independentVarRef")
        dep = el.find("dependentVarRef")
        defn = el.find("functionDefn")
        if dep is None or defn is None or not refs:
            raise self.error("expected <independentVarRef>s, a <dependentVarRef> and a "
                             "<functionDefn> (or independentVarPts/dependentVarPts)", el, ident)
        inner = [k for k in defn if k.tag != "description"]
        if len(inner) != 1:
            raise self.error("<functionDefn> must hold one griddedTableDef or griddedTableRef",
                             defn, ident, "function")
        kind = inner[0].tag
        if kind == "griddedTableDef":
            table = self.gridded_table(inner[0], breakpoints, require_id=False)
        elif kind == "griddedTableRef":
            gt_id = self.attr(inner[0], "gtID", ident)
            if gt_id not in tables:
                raise self.error(f"griddedTableRef names unknown gtID {gt_id!r} (tables must be "
                                 f"defined before use); known: {sorted(tables)}", inner[0],
                                 ident, "function")
            table = tables[gt_id]
        else:
            raise self.error(f"<{kind}> is not supported; expected griddedTableDef or "
                             "griddedTableRef", inner[0], ident, "function")
        if len(refs) != len(table.bp_ids):
            raise self.error(f"{len(refs)} independentVarRef(s) but the table has "
                             f"{len(table.bp_ids)} breakpoint set(s) {list(table.bp_ids)}",
                             el, ident)
        return FunctionDef(name, var_ref(dep), tuple(indep(r) for r in refs), table)

    def check_data(self, el: ET.Element, variables: Mapping[str, VariableDef]
                   ) -> list[StaticShot]:
        by_name: dict[str, list[str]] = {}
        for v in variables.values():
            by_name.setdefault(v.name, []).append(v.var_id)
        shots = []
        for shot in el:
            if shot.tag != "staticShot":
                raise self.error("only <staticShot> check cases are supported", shot)
            name = shot.get("name", f"shot {len(shots) + 1}")

            def signals(group: str, need_tol: bool, shot: ET.Element = shot,
                        name: str = name) -> tuple[CheckSignal, ...]:
                g = shot.find(group)
                out = []
                for sig in [] if g is None else g.findall("signal"):
                    out.append(self.check_signal(sig, name, variables, by_name, need_tol))
                return tuple(out)

            shots.append(StaticShot(name, signals("checkInputs", False),
                                    signals("checkOutputs", True),
                                    signals("internalValues", False), self.lines.get(shot)))
        return shots

    def check_signal(self, sig: ET.Element, shot: str, variables: Mapping[str, VariableDef],
                     by_name: Mapping[str, list[str]], need_tol: bool) -> CheckSignal:
        def text(tag: str) -> str | None:
            e = sig.find(tag)
            return None if e is None else (e.text or "").strip()

        var_id, sname, units = text("varID"), text("signalName"), text("signalUnits")
        if var_id:
            if var_id not in variables:
                raise self.error(f"check signal names unknown varID {var_id!r}", sig, shot,
                                 "staticShot")
        elif sname:
            ids = by_name.get(sname, [])
            if len(ids) != 1:
                raise self.error(f"check signal {sname!r} matches "
                                 + ("no variable name" if not ids else f"several: {ids}"),
                                 sig, shot, "staticShot")
            var_id = ids[0]
        else:
            raise self.error("check signal has neither <varID> nor <signalName>", sig, shot,
                             "staticShot")
        v = variables[var_id]
        if units and units != v.units:
            raise self.error(f"check signal {v.name!r} in {units!r} but the variable is in "
                             f"{v.units!r}; expected the same units", sig, shot, "staticShot")
        value = text("signalValue")
        try:
            x = float(value or "")
            if not math.isfinite(x):
                raise ValueError(value)
        except ValueError:
            raise self.error(f"check signal {v.name!r}: signalValue {value!r} is not a number",
                             sig, shot, "staticShot") from None
        tol_text = text("tol")
        tol = None
        if tol_text is not None:
            try:
                tol = float(tol_text)
                if not tol >= 0 or math.isinf(tol):
                    raise ValueError(tol_text)
            except ValueError:
                raise self.error(f"check signal {v.name!r}: tol {tol_text!r} is not a finite number >= 0",
                                 sig, shot, "staticShot") from None
        elif need_tol:
            tol = DEFAULT_CHECK_TOL
        return CheckSignal(var_id, v.name, v.units, x, tol)


# ------------------------------------------------------------------------ the model


def load_daveml(path: str | Path, *, self_test: bool = False) -> DaveMLModel:
    """Read a DAVE-ML file into a compiled model.

    Parameters
    ----------
    path
        The ``.dml``/``.xml`` file.
    self_test
        Run the embedded check cases after loading and raise if any fails.

    Returns
    -------
    DaveMLModel

    Raises
    ------
    DaveMLError
        If the file is unsafe, malformed, inconsistent or uses something unsupported.
    DaveMLCheckError
        If ``self_test`` and a check case fails.
    OSError
        If the file cannot be read.
    """
    file = str(path)
    p = Path(path)
    size = p.stat().st_size  # OSError when missing, as documented
    if size > MAX_XML_BYTES:
        raise DaveMLError(f"{size} bytes; expected a DAVE-ML file of at most {MAX_XML_BYTES} bytes",
                          file=file)
    data = p.read_bytes()
    root, lines = parse_xml_safely(data, file)
    model = _Reader(root, lines, file).read()
    if self_test:
        model.run_check_cases(raise_on_failure=True)
    return model
