"""DAVE-ML (ANSI/AIAA S-119) importer: parse a model file safely, evaluate it, run its check cases.

A DAVE-ML file (``<DAVEfunc>``) is a static function from input variables to output variables:
variables (``variableDef``) computed by MathML ``calculation`` elements or by table ``function``
elements (``breakpointDef`` + ``griddedTableDef``/``griddedTableRef``), and embedded check cases
(``checkData``/``staticShot``) that say what the outputs must be for given inputs.

Example::

    model = load_daveml("aircraft/nesc/F16_prop.dml", self_test=True)  # runs its 9 checks
    model.inputs          # (Signal(var_id='PWR', name='powerLeverAngle', units='pct'), ...)
    model.evaluate({"powerLeverAngle": 42.3, "altitudeMSL": 23507.0, "mach": 0.625})["FEX"]
    f = model.evaluator(["PWR", "ALT", "RMACH"], ["FEX"])   # fast scalar path

Security: the file is parsed with :mod:`xml.parsers.expat` directly; any entity declaration
(internal, external or unparsed), any reference to an undeclared entity and any external DTD
loading is refused before an element is built, so neither an entity-expansion bomb nor an
external-entity read can happen. A ``<!DOCTYPE>`` naming the public DAVE-ML DTD, as every NESC file
does, is accepted (the DTD is never fetched).

Semantics implemented (and what is refused)
-------------------------------------------
- A variable is computed by its ``calculation`` or by the one ``function`` naming it as
  ``dependentVarRef``; a variable flagged ``isInput`` (or ``isState``) without either is an
  input (its ``initialValue`` is the default); any other variable without either is a constant
  (its ``initialValue``; missing is an error). ``minValue``/``maxValue`` limit the variable's
  value (inputs included), as the F-16 control laws rely on.
- Gridded tables are interpolated multilinearly; the last breakpoint set varies fastest in
  ``dataTable``. Per ``independentVarRef``: ``min``/``max`` limit the lookup input,
  ``extrapolate`` is ``neither`` (default: hold the end value), ``min``, ``max`` or ``both``;
  ``interpolate`` is ``linear`` (default), ``floor`` or ``ceiling``; splines and ``discrete``
  are refused. ``ungriddedTableDef`` is refused (no NESC file uses one).
- MathML: see :mod:`flightsim.daveml.mathml`.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from heapq import heapify, heappop, heappush
from pathlib import Path
from typing import Any, Literal
from xml.parsers import expat

import numpy as np
from flightsim.daveml.mathml import (
    EXTRAPOLATIONS,
    INTERPOLATIONS,
    MathMLError,
    compile_expression,
    compile_table_lookup,
    constant_fault,
    parse_math,
    references,
)
from flightsim.validation import MAX_XML_BYTES, MAX_XML_DEPTH

__all__ = [
    "CheckSignal",
    "DaveMLCheckError",
    "DaveMLError",
    "DaveMLModel",
    "FunctionDef",
    "GriddedTable",
    "ShotResult",
    "Signal",
    "SignalResult",
    "StaticShot",
    "VariableDef",
    "dependency_closure",
    "load_daveml",
    "parse_xml_safely",
]

DEFAULT_CHECK_TOL = 1e-6
"""Tolerance for a check output that gives no ``<tol>`` (DAVE-ML leaves it to the tool)."""


class DaveMLError(ValueError):
    """A DAVE-ML file is malformed, unsafe, inconsistent or uses something not supported.

    Parameters
    ----------
    message
        What was wrong and what was expected.
    file
        The file being read.
    element
        The DAVE-ML element concerned (``variableDef``, ``griddedTableDef``, ...).
    ident
        Its identifier (varID, gtID, bpID, function or check-case name).
    line
        Its line in the file.
    """

    def __init__(
        self,
        message: str,
        *,
        file: str | Path | None = None,
        element: str | None = None,
        ident: str | None = None,
        line: int | None = None,
    ) -> None:
        where = str(file) if file is not None else "<DAVE-ML>"
        if line is not None:
            where += f":{line}"
        what = f" <{element}>" + (f" {ident!r}" if ident else "") + ":" if element else ""
        super().__init__(f"{where}:{what} {message}")
        self.file = None if file is None else str(file)
        self.element = element
        self.ident = ident
        self.line = line
        self.detail = message


class DaveMLCheckError(DaveMLError):
    """One or more embedded check cases failed; ``results`` holds every shot's result."""

    def __init__(self, message: str, results: Sequence[ShotResult], file: str | None) -> None:
        super().__init__(message, file=file, element="checkData")
        self.results = tuple(results)


# ------------------------------------------------------------------------ safe XML parsing


def _local(name: str) -> str:
    return name.rsplit(" ", 1)[-1]


def parse_xml_safely(
    data: bytes | str, source: str = "<DAVE-ML>"
) -> tuple[ET.Element, dict[ET.Element, int]]:
    """Parse XML with entity declarations, entity references and external DTDs refused.

    Parameters
    ----------
    data
        The document.
    source
        Name used in error messages (the file path).

    Returns
    -------
    root : xml.etree.ElementTree.Element
        The document element; tags and attribute names are local names (namespaces stripped,
        DAVE-ML and MathML names do not collide).
    lines : dict
        Line number of every element.

    Raises
    ------
    DaveMLError
        If the document declares an entity (the "billion laughs" bomb and XXE both need one),
        references an undeclared entity, or is not well-formed.
    """
    parser = expat.ParserCreate(namespace_separator=" ")
    parser.SetParamEntityParsing(expat.XML_PARAM_ENTITY_PARSING_NEVER)
    builder = ET.TreeBuilder()
    lines: dict[ET.Element, int] = {}

    def refuse(message: str) -> None:
        raise DaveMLError(message, file=source, line=parser.CurrentLineNumber)

    def entity_decl(name, is_param, value, base, system_id, public_id, notation):  # noqa: ANN001
        kind = "parameter entity" if is_param else "entity"
        if system_id is not None or public_id is not None:
            refuse(
                f"external {kind} {name!r} (SYSTEM {system_id!r}) declared; external entities "
                "are refused for safety (a DAVE-ML file needs none)"
            )
        refuse(
            f"internal {kind} {name!r} declared; entity declarations are refused for safety "
            "(entity expansion can exhaust memory, and a DAVE-ML file needs none)"
        )

    def unparsed_decl(name, base, system_id, public_id, notation):  # noqa: ANN001
        refuse(f"unparsed external entity {name!r} (SYSTEM {system_id!r}) refused for safety")

    def skipped(name: str, is_param: bool) -> None:
        refuse(f"reference to undeclared entity {name!r}; entities are refused for safety")

    def external_ref(context, base, system_id, public_id):  # noqa: ANN001
        refuse(f"external entity or DTD {system_id!r} would be loaded; refused for safety")

    depth = [0]

    def start(tag: str, attrs: dict[str, str]) -> None:
        depth[0] += 1
        if depth[0] > MAX_XML_DEPTH:  # before the tree is built: deep MathML cannot recurse
            refuse(f"elements nested deeper than {MAX_XML_DEPTH}; expected at most "
                   f"{MAX_XML_DEPTH} levels (a DAVE-ML file needs about 12)")
        el = builder.start(_local(tag), {_local(k): v for k, v in attrs.items()})
        lines[el] = parser.CurrentLineNumber

    def end(tag: str) -> None:
        depth[0] -= 1
        builder.end(_local(tag))

    parser.buffer_text = True
    parser.EntityDeclHandler = entity_decl
    parser.UnparsedEntityDeclHandler = unparsed_decl
    parser.SkippedEntityHandler = skipped
    parser.ExternalEntityRefHandler = external_ref
    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.CharacterDataHandler = builder.data
    try:
        if isinstance(data, str):
            parser.Parse(data.encode("utf-8"), True)
        else:
            parser.Parse(data, True)
    except expat.ExpatError as exc:
        raise DaveMLError(f"not well-formed XML: {exc}", file=source) from None
    except (LookupError, UnicodeError, ValueError) as exc:  # an unknown or lying encoding
        if isinstance(exc, DaveMLError):
            raise
        raise DaveMLError(f"not a readable XML file: {type(exc).__name__}: {exc}; expected UTF-8 "
                          "(or another encoding Python knows)", file=source) from None
    try:
        return builder.close(), lines
    except (AssertionError, SyntaxError) as exc:  # expat stopped before the end
        raise DaveMLError(f"not well-formed XML: {exc}", file=source) from None


# ------------------------------------------------------------------------ data model


@dataclass(frozen=True)
class Signal:
    """A model variable as seen from outside: identifier, AIAA name and units."""

    var_id: str
    name: str
    units: str


@dataclass(frozen=True)
class VariableDef:
    """One ``variableDef``.

    Attributes
    ----------
    kind
        ``"input"``, ``"constant"``, ``"calculation"`` or ``"function"``: how its value is
        obtained.
    initial_value
        ``initialValue`` (the default for an input, the value of a constant), or ``None``.
    min_value, max_value
        ``minValue``/``maxValue`` limits, or ``None``.
    """

    var_id: str
    name: str
    units: str
    kind: str
    initial_value: float | None = None
    min_value: float | None = None
    max_value: float | None = None
    is_input: bool = False
    is_output: bool = False
    is_state: bool = False
    is_state_deriv: bool = False
    is_std_aiaa: bool = False
    description: str = ""
    line: int | None = None

    @property
    def signal(self) -> Signal:
        """This variable as a :class:`Signal`."""
        return Signal(self.var_id, self.name, self.units)


@dataclass(frozen=True)
class GriddedTable:
    """A ``griddedTableDef``: data on the grid of its breakpoint sets, last one fastest.

    Attributes
    ----------
    breakpoints
        One strictly increasing tuple per dimension, in ``bpRef`` order.
    data
        The table, shape ``tuple(len(b) for b in breakpoints)``.
    """

    gt_id: str
    name: str
    bp_ids: tuple[str, ...]
    breakpoints: tuple[tuple[float, ...], ...]
    data: np.ndarray


@dataclass(frozen=True)
class FunctionDef:
    """A ``function``: a table lookup of ``independent`` variables giving ``dependent``.

    Attributes
    ----------
    independent
        ``(varID, min, max, extrapolate, interpolate)`` for each dimension.
    """

    name: str
    dependent: str
    independent: tuple[tuple[str, float | None, float | None, str, str], ...]
    table: GriddedTable


@dataclass(frozen=True)
class CheckSignal:
    """A ``signal`` of a check case; ``tol`` is ``None`` for inputs and internal values."""

    var_id: str
    name: str
    units: str
    value: float
    tol: float | None = None


@dataclass(frozen=True)
class StaticShot:
    """A ``staticShot`` check case."""

    name: str
    inputs: tuple[CheckSignal, ...]
    outputs: tuple[CheckSignal, ...]
    internal: tuple[CheckSignal, ...]
    line: int | None = None


@dataclass(frozen=True)
class SignalResult:
    """Comparison of one checked signal: ``error = |actual - expected|``."""

    var_id: str
    expected: float
    actual: float
    error: float
    tol: float
    passed: bool


@dataclass(frozen=True)
class ShotResult:
    """Result of one static check case.

    Attributes
    ----------
    passed
        Every output within its tolerance.
    max_error, worst
        Largest output error and its varID.
    max_ratio
        Largest ``error / tol`` over the outputs (below 1 when passed).
    internal_max_error
        Largest error over the ``internalValues`` (diagnostic; no tolerance is given there).
    """

    name: str
    passed: bool
    max_error: float
    worst: str
    max_ratio: float
    outputs: tuple[SignalResult, ...]
    internal: tuple[SignalResult, ...]
    internal_max_error: float

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form (for ``--json`` and reports)."""
        return {
            "name": self.name,
            "passed": self.passed,
            "max_error": self.max_error,
            "worst": self.worst,
            "max_ratio": self.max_ratio,
            "internal_max_error": self.internal_max_error,
        }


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


def _limited(f: Callable[[Sequence[Any]], Any], lo: float | None, hi: float | None,
             array: bool) -> Callable[[Sequence[Any]], Any]:
    if lo is None and hi is None:
        return f
    lo_ = -math.inf if lo is None else lo
    hi_ = math.inf if hi is None else hi
    if array:
        return lambda v: np.clip(f(v), lo_, hi_)
    return lambda v: min(max(f(v), lo_), hi_)


def _clamp(x: float, v: VariableDef) -> float:
    if v.min_value is not None and x < v.min_value:
        return v.min_value
    if v.max_value is not None and x > v.max_value:
        return v.max_value
    return x


def _topological_order(deps: Mapping[str, set[str]], rank: Mapping[str, int],
                       file: str, lines: Mapping[str, int | None]) -> list[str]:
    """Kahn's algorithm, ties broken by document order; a cycle is a :class:`DaveMLError`."""
    pending = {k: set(d) for k, d in deps.items()}
    users: dict[str, list[str]] = {k: [] for k in deps}
    for k, d in pending.items():
        for dep in d:
            users[dep].append(k)
    ready = [(rank[k], k) for k, d in pending.items() if not d]
    heapify(ready)
    order = []
    while ready:
        _, k = heappop(ready)
        order.append(k)
        for u in users[k]:
            pending[u].discard(k)
            if not pending[u]:
                heappush(ready, (rank[u], u))
    if len(order) != len(deps):
        stuck = sorted((k for k in deps if k not in set(order)), key=rank.__getitem__)
        raise DaveMLError(f"variables depend on each other in a cycle: {stuck}", file=file,
                          element="variableDef", ident=stuck[0], line=lines.get(stuck[0]))
    return order


def dependency_closure(deps: Mapping[str, Iterable[str]], roots: Iterable[str]) -> set[str]:
    """The variables ``roots`` need: themselves and, transitively, what ``deps`` says each uses."""
    needed: set[str] = set()
    stack = list(roots)
    while stack:
        k = stack.pop()
        if k not in needed:
            needed.add(k)
            stack.extend(deps.get(k, ()))
    return needed


class DaveMLModel:
    """A loaded DAVE-ML model: a dependency-ordered, compiled function of its inputs.

    Build one with :func:`load_daveml`. Values are in the file's own units (``units`` of each
    variable); nothing is converted.

    Attributes
    ----------
    path : str
        The file read.
    title : str
        ``fileHeader`` name.
    variables : dict of str to VariableDef
        Every variable, by varID, in document order.
    functions : dict of str to FunctionDef
        Table functions, by dependent varID.
    tables : dict of str to GriddedTable
        Named (top-level) gridded tables, by gtID.
    check_cases : tuple of StaticShot
        The embedded ``staticShot`` check cases.
    """

    def __init__(self) -> None:  # use load_daveml (or DaveMLModel._build)
        self.path = ""
        self.title = ""
        self.variables: dict[str, VariableDef] = {}
        self.functions: dict[str, FunctionDef] = {}
        self.tables: dict[str, GriddedTable] = {}
        self.check_cases: tuple[StaticShot, ...] = ()
        self._index: dict[str, int] = {}
        self._defs: list[VariableDef] = []
        self._ids: list[str] = []
        self._keys: dict[str, int] = {}
        self._template: list[float] = []
        self._required: frozenset[int] = frozenset()
        self._order: list[str] = []
        self._deps: dict[str, set[str]] = {}
        self._steps: list[tuple[int, Callable[[Sequence[Any]], Any]]] = []
        self._array_steps: list[tuple[int, Callable[[Sequence[Any]], Any]]] = []

    @classmethod
    def _build(cls, file: str, title: str, variables: dict[str, VariableDef],
               calcs: Mapping[str, Any], functions: Mapping[str, FunctionDef],
               tables: Mapping[str, GriddedTable], shots: Sequence[StaticShot],
               lines: Mapping[str, int | None]) -> DaveMLModel:
        m = cls()
        m.path, m.title, m.variables = file, title, dict(variables)
        m.functions, m.tables, m.check_cases = dict(functions), dict(tables), tuple(shots)
        m._index = {k: n for n, k in enumerate(variables)}
        m._defs, m._ids = list(variables.values()), list(variables)
        deps = {k: references(t) for k, t in calcs.items()}
        deps.update({k: {i[0] for i in fn.independent} for k, fn in functions.items()})
        m._deps = deps
        computed = {k: {d for d in ds if d in deps} for k, ds in deps.items()}
        m._order = _topological_order(computed, m._index, file, lines)
        for array, steps in ((False, m._steps), (True, m._array_steps)):
            for k in m._order:
                v = variables[k]
                f = (compile_expression(calcs[k], m._index, array) if k in calcs
                     else compile_table_lookup(functions[k].independent,
                                            functions[k].table.breakpoints,
                                            functions[k].table.data, m._index, array))
                steps.append((m._index[k], _limited(f, v.min_value, v.max_value, array)))
        m._template = [
            _clamp(v.initial_value, v) if v.kind in ("constant", "input")
            and v.initial_value is not None else math.nan for v in variables.values()]
        m._required = frozenset(m._index[k] for k, v in variables.items()
                                if v.kind == "input" and v.initial_value is None)
        names: dict[str, list[str]] = {}
        for v in variables.values():
            if v.kind == "input":
                names.setdefault(v.name, []).append(v.var_id)
        m._keys = {k: m._index[k] for k, v in variables.items() if v.kind == "input"}
        m._keys.update({n: m._index[ids[0]] for n, ids in names.items() if len(ids) == 1})
        return m

    # -- description
    def _signals(self, pred: Callable[[VariableDef], bool]) -> tuple[Signal, ...]:
        return tuple(v.signal for v in self.variables.values() if pred(v))

    @property
    def inputs(self) -> tuple[Signal, ...]:
        """Variables set by the caller (``isInput``/``isState`` and not computed)."""
        return self._signals(lambda v: v.kind == "input")

    @property
    def outputs(self) -> tuple[Signal, ...]:
        """Variables flagged ``isOutput``."""
        return self._signals(lambda v: v.is_output)

    @property
    def states(self) -> tuple[Signal, ...]:
        """Variables flagged ``isState``."""
        return self._signals(lambda v: v.is_state)

    @property
    def state_derivatives(self) -> tuple[Signal, ...]:
        """Variables flagged ``isStateDeriv``."""
        return self._signals(lambda v: v.is_state_deriv)

    @property
    def constants(self) -> dict[str, float]:
        """Constant variables (``initialValue`` only), by varID."""
        return {k: self._template[self._index[k]] for k, v in self.variables.items()
                if v.kind == "constant"}

    @property
    def evaluation_order(self) -> tuple[str, ...]:
        """The computed variables' varIDs in the order they are evaluated."""
        return tuple(self._order)

    def var_id(self, key: str) -> str:
        """Return the varID of a variable given its varID or its (unique) name.

        Raises
        ------
        DaveMLError
            If no variable, or several, match.
        """
        if key in self.variables:
            return key
        ids = [k for k, v in self.variables.items() if v.name == key]
        if len(ids) != 1:
            raise DaveMLError(("no variable" if not ids else f"several variables {ids}")
                              + f" named {key!r}", file=self.path)
        return ids[0]

    def __repr__(self) -> str:
        return (f"DaveMLModel({Path(self.path).name!r}, {len(self.variables)} variables, "
                f"{len(self.inputs)} inputs, {len(self.outputs)} outputs, "
                f"{len(self.functions)} tables, {len(self.check_cases)} check cases)")

    # -- evaluation
    def _input_index(self, key: str) -> int:
        try:
            return self._keys[key]
        except KeyError:
            what = "is not an input" if key in self.variables or any(
                v.name == key for v in self.variables.values()) else "is not a variable"
            raise DaveMLError(f"{key!r} {what}; inputs are "
                              f"{[s.name for s in self.inputs]} (by name or varID)",
                              file=self.path) from None

    def evaluate(self, inputs: Mapping[str, Any], *,
                 keys: Literal["varID", "name"] = "varID") -> dict[str, Any]:
        """Evaluate every variable from the inputs.

        Parameters
        ----------
        inputs
            Input values by varID or name, in the file's units. Inputs with an
            ``initialValue`` may be omitted. Values may be numpy arrays (broadcast together):
            the model is then evaluated with the vectorised (numpy) backend.
        keys
            Key the result by ``"varID"`` (default) or by variable ``"name"``.

        Returns
        -------
        dict
            Every variable's value (inputs after their ``minValue``/``maxValue`` limits,
            constants, computed values).

        Raises
        ------
        DaveMLError
            On an unknown or non-input key, a missing input, or an arithmetic failure (the
            message names the variable being computed).
        """
        v = self._template.copy()
        given = set()
        vectorised = False
        for key, x in inputs.items():
            i = self._input_index(key)
            given.add(i)
            if np.ndim(x) > 0:
                vectorised = True
            v[i] = x
        missing = self._required - given
        if missing:
            names = [s.name for s in self.inputs if self._index[s.var_id] in missing]
            raise DaveMLError(f"missing input(s) {names} (they have no initialValue)",
                              file=self.path)
        defs = self._defs
        if vectorised:
            shape = np.broadcast_shapes(*(np.shape(v[i]) for i in given))
            for i in given:
                d = defs[i]
                v[i] = np.clip(np.asarray(v[i], dtype=float),
                               -math.inf if d.min_value is None else d.min_value,
                               math.inf if d.max_value is None else d.max_value)
            self._run(self._array_steps, v)
            out = [np.broadcast_to(np.asarray(x, dtype=float), shape) for x in v]
        else:
            for i in given:
                v[i] = _clamp(float(v[i]), defs[i])
            self._run(self._steps, v)
            out = v
        if keys == "name":
            return dict(zip([d.name for d in defs], out, strict=True))
        if keys != "varID":
            raise DaveMLError(f"keys={keys!r}; expected 'varID' or 'name'", file=self.path)
        return dict(zip(self._ids, out, strict=True))

    def _run(self, steps: Sequence[tuple[int, Callable[[Sequence[Any]], Any]]],
             v: list[Any]) -> None:
        i = -1
        try:
            for i, f in steps:
                v[i] = f(v)
        except (ArithmeticError, ValueError, TypeError) as exc:
            var_id = self._ids[i]
            raise DaveMLError(f"evaluation failed: {type(exc).__name__}: {exc}",
                              file=self.path, element="variableDef", ident=var_id,
                              line=self.variables[var_id].line) from exc

    def evaluator(self, inputs: Sequence[str], outputs: Sequence[str]
                  ) -> Callable[[Sequence[float]], list[float]]:
        """Return a fast scalar function ``f(input_values) -> output_values``.

        Only the variables the outputs depend on are computed. This is the path for a
        simulator's derivative function (no dicts, no key lookups per call).

        Parameters
        ----------
        inputs
            Input names or varIDs, in the order ``f`` receives their values. Inputs not
            listed keep their ``initialValue`` (a listed input is required).
        outputs
            Names or varIDs of the variables ``f`` returns, in that order.

        Returns
        -------
        Callable
            ``f(values: Sequence[float]) -> list[float]``.

        Raises
        ------
        DaveMLError
            On an unknown name, or if an output needs an input that is neither listed nor
            defaulted.
        """
        in_idx = [self._input_index(k) for k in inputs]
        out_ids = [self.var_id(k) for k in outputs]
        needed = dependency_closure(self._deps, out_ids)
        lacking = [self.variables[k].name for k in needed
                   if self._index[k] in self._required and self._index[k] not in in_idx]
        if lacking:
            raise DaveMLError(f"outputs need input(s) {lacking}, which are not listed and have "
                              "no initialValue", file=self.path)
        order = {self._index[k] for k in needed}
        steps = [(i, f) for i, f in self._steps if i in order]
        defs = self._defs
        limits = [(i, defs[i]) for i in in_idx
                  if defs[i].min_value is not None or defs[i].max_value is not None]
        out_idx = [self._index[k] for k in out_ids]
        template = self._template
        run = self._run

        def f(values: Sequence[float]) -> list[float]:
            v = template.copy()
            for i, x in zip(in_idx, values, strict=True):
                v[i] = x
            for i, d in limits:
                v[i] = _clamp(v[i], d)
            run(steps, v)
            return [v[i] for i in out_idx]

        return f

    def with_constants(self, values: Mapping[str, float]) -> DaveMLModel:
        """Return a copy with some constants (``initialValue``-only variables) changed.

        Parameters
        ----------
        values
            New values by varID or name (e.g. a check case's damping derivative override).

        Raises
        ------
        DaveMLError
            If a key is not a constant of this model.
        """
        m = DaveMLModel()
        m.__dict__.update(self.__dict__)
        m._template = self._template.copy()
        m.variables = dict(self.variables)
        for key, x in values.items():
            k = self.var_id(key)
            v = self.variables[k]
            if v.kind != "constant":
                raise DaveMLError(f"{key!r} is a {v.kind} variable, not a constant",
                                  file=self.path, element="variableDef", ident=k, line=v.line)
            m.variables[k] = replace(v, initial_value=float(x))
            m._template[self._index[k]] = _clamp(float(x), v)
        m._defs = list(m.variables.values())
        return m

    # -- check cases
    def run_check_cases(self, *, raise_on_failure: bool = False) -> list[ShotResult]:
        """Run every embedded ``staticShot`` and compare outputs with their tolerances.

        Parameters
        ----------
        raise_on_failure
            Raise :class:`DaveMLCheckError` (listing the failing shots) if any output is out
            of tolerance.

        Returns
        -------
        list of ShotResult
            One per shot, in file order. ``internal`` compares the file's ``internalValues``
            (diagnostic; judged with the shot's smallest output tolerance).
        """
        results = []
        for shot in self.check_cases:
            values = self.evaluate({s.var_id: s.value for s in shot.inputs})
            outs = tuple(_compare(s, values[s.var_id], s.tol or DEFAULT_CHECK_TOL)
                         for s in shot.outputs)
            tol_int = min((s.tol for s in shot.outputs if s.tol), default=DEFAULT_CHECK_TOL)
            ints = tuple(_compare(s, values[s.var_id], tol_int) for s in shot.internal)
            worst = max(outs, key=lambda r: (math.isnan(r.error), r.error), default=None)
            results.append(ShotResult(
                name=shot.name, passed=all(r.passed for r in outs),
                max_error=worst.error if worst else 0.0, worst=worst.var_id if worst else "",
                max_ratio=max((r.error / r.tol if r.tol else math.inf for r in outs),
                              default=0.0),
                outputs=outs, internal=ints,
                internal_max_error=max((r.error for r in ints), default=0.0)))
        failed = [r for r in results if not r.passed]
        if failed and raise_on_failure:
            lines = []
            for r in failed:
                bad = [o for o in r.outputs if not o.passed]
                lines.append(f"{r.name!r}: " + ", ".join(
                    f"{o.var_id} = {o.actual!r}, expected {o.expected!r} +/- {o.tol!r}"
                    for o in bad))
            raise DaveMLCheckError(f"{len(failed)} of {len(results)} check case(s) failed: "
                                   + "; ".join(lines), results, self.path)
        return results


def _compare(s: CheckSignal, actual: float, tol: float) -> SignalResult:
    err = abs(float(actual) - s.value)
    return SignalResult(s.var_id, s.value, float(actual), err, tol, bool(err <= tol))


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
