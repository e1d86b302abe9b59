"""DAVE-ML models compiled to a flat tape that a numba interpreter runs inside the dynamics kernel.

:mod:`flightsim.daveml.evaluate` evaluates a model with Python closures, one call per variable.
This module turns a loaded :class:`~flightsim.daveml.evaluate.DaveMLModel`, for chosen inputs
and outputs, into a *tape*: an int64 instruction array and a float64 data array (constants,
breakpoints, table values). :func:`run_tape` executes it on a register array of float64 or
complex128 (the dynamics kernel is compiled for both, for complex-step derivatives), so that a
DAVE-ML vehicle flies on the compiled kernel at compiled speed.

Example::

    from flightsim.daveml.parse import load_daveml
    from flightsim.daveml.tape import TapePart, compile_tape

    prop = load_daveml("aircraft/nesc/F16_prop.dml")
    tape = compile_tape([TapePart(prop, ["powerLeverAngle", "altitudeMSL", "mach"],
                                  ["thrustBodyForce_X"])])
    tape.run([42.3, 23507.0, 0.625])      # -> array([FEX])

Semantics (those of :mod:`flightsim.daveml.evaluate`, checked by the tests against its evaluator):

* variables in the model's evaluation order, only those the outputs need; ``minValue`` and
  ``maxValue`` limit inputs (after the input's scale) and computed variables;
* gridded tables: multilinear interpolation, the independent variable first limited to the
  reference's ``min``/``max``, then held at the end values or extrapolated per ``extrapolate``;
  only ``interpolate="linear"``;
* MathML: numbers, ``ci``, ``piecewise``, ``plus``, ``minus``, ``times``, ``divide``,
  ``power``, ``abs``, ``sin``, ``cos``, ``lt``, ``gt``, ``leq``, ``geq``, ``eq``, ``neq``;
  sub-expressions of numbers only are folded when compiled. Anything else is a
  :class:`TapeError` naming the file, the variable and the element. n-ary sums are added
  left to right (the Python evaluator uses ``math.fsum`` beyond three terms: the results may
  then differ in the last bits).

Complex-step safety: every comparison, table index and limit is decided on the real part;
``abs(x)`` is ``x`` when ``x.real >= 0`` and ``-x`` otherwise, so that at ``x = 0`` the
derivative is the right-hand one (an odd function built as ``sign(x) f(|x|)``, as the F-16's
rolling and yawing moments are, then keeps its slope through zero); a table lookup at exactly
an end breakpoint keeps the slope of the end segment.

The layout and the interpreter are in :mod:`flightsim.daveml.tape_run`.
"""

from __future__ import annotations

import functools
import heapq
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from flightsim.daveml.elements import DaveMLError
from flightsim.daveml.evaluate import DaveMLModel, dependency_closure
from flightsim.daveml.mathml import OPERATORS, MathMLError, parse_math, references
from flightsim.daveml.safe_xml import parse_xml_safely
from flightsim.daveml.table_lookup import EXTRAPOLATIONS
from flightsim.daveml.tape_run import (
    H_DBASE,
    H_NIN,
    H_NOUT,
    H_NREG,
    H_SIZE,
    H_START,
    OP_ABS,
    OP_ADD,
    OP_ATAN2,
    OP_AXIS,
    OP_CONST,
    OP_COS,
    OP_DIV,
    OP_EQ,
    OP_GE,
    OP_GT,
    OP_LE,
    OP_LIMIT,
    OP_LT,
    OP_MUL,
    OP_NE,
    OP_NEG,
    OP_POW,
    OP_SELECT,
    OP_SIN,
    OP_SUB,
    OP_TABLE,
    instruction_length,
    run_tape,
)

__all__ = ["Tape", "TapeError", "TapePart", "compile_tape", "required_inputs"]

_BINARY = {"divide": OP_DIV, "power": OP_POW, "atan2": OP_ATAN2}
_RELATIONS = {"lt": OP_LT, "gt": OP_GT, "leq": OP_LE, "geq": OP_GE, "eq": OP_EQ, "neq": OP_NE}
_UNARY = {"abs": OP_ABS, "sin": OP_SIN, "cos": OP_COS}
#: MathML operators the tape compiles
SUPPORTED_OPERATORS = ("plus", "minus", "times", *_BINARY, *_UNARY, *_RELATIONS)
_NDEFS = {OP_AXIS: 2}


class TapeError(ValueError):
    """A DAVE-ML model (or the inputs and outputs asked of it) that the tape cannot compile."""


# ----------------------------------------------------------------------------- the tape


@dataclass(frozen=True)
class TapePart:
    """One DAVE-ML model's share of a tape.

    Attributes
    ----------
    model : DaveMLModel
    inputs : sequence of str
        Input variables (names or varIDs) whose values the caller writes, in order.
    outputs : sequence of str
        Variables (names or varIDs) the caller reads, in order.
    scales : sequence of float, optional
        Each input's value is multiplied by its scale before use (a unit conversion into the
        file's units, e.g. rad to deg); default 1.
    """

    model: DaveMLModel
    inputs: Sequence[str]
    outputs: Sequence[str]
    scales: Sequence[float] | None = None


@dataclass(frozen=True)
class Tape:
    """A compiled tape (see the module docstring for the layout).

    Attributes
    ----------
    code : numpy.ndarray
        int64 header, input and output records, instructions.
    data : numpy.ndarray
        float64 numbers the instructions refer to (``code[H_DBASE]`` is 0 here).
    inputs, outputs : tuple of str
        ``file:varID`` of each input and output, in register-record order.
    """

    code: np.ndarray
    data: np.ndarray
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]

    @property
    def n_registers(self) -> int:
        """Registers :func:`run_tape` needs."""
        return int(self.code[H_NREG])

    @property
    def input_registers(self) -> np.ndarray:
        """Register of each input."""
        return self.code[H_SIZE:H_SIZE + 2 * len(self.inputs):2].copy()

    @property
    def output_registers(self) -> np.ndarray:
        """Register of each output."""
        base = H_SIZE + 2 * len(self.inputs)
        return self.code[base:base + 2 * len(self.outputs):2].copy()

    @property
    def n_instructions(self) -> int:
        """Number of instructions."""
        pc, n = int(self.code[H_START]), 0
        while pc < self.code.size:
            op = int(self.code[pc])
            pc += instruction_length(op, self.code, pc)
            n += 1
        return n

    def run(self, values: Sequence) -> np.ndarray:
        """The outputs for one set of input values (float or complex), by :func:`run_tape`."""
        v = np.asarray(values)
        if v.shape != (len(self.inputs),):
            raise TapeError(f"expected {len(self.inputs)} input values ({', '.join(self.inputs)}), "
                            f"got shape {v.shape}")
        regs = np.zeros(max(self.n_registers, 1), dtype=np.result_type(v, np.float64))
        regs[self.input_registers] = v
        run_tape(self.code, self.data, regs)
        return regs[self.output_registers]

    def evaluator(self) -> Callable[[Sequence[float]], tuple[float, ...]]:
        """A fast float function ``f(input values) -> output values`` (the drop-in for
        :meth:`flightsim.daveml.evaluate.DaveMLModel.evaluator` where a Python caller evaluates a model
        per step: about a fifth of its time on the F-16 tables)."""
        regs = np.zeros(max(self.n_registers, 1))
        ins, outs = self.input_registers, self.output_registers
        code, data, n = self.code, self.data, len(self.inputs)

        def f(values: Sequence[float]) -> tuple[float, ...]:
            if len(values) != n:
                raise TapeError(f"expected {n} input values ({', '.join(self.inputs)}), got {len(values)}")
            regs[ins] = values
            run_tape(code, data, regs)
            return tuple(regs[outs].tolist())

        return f

    def bound(self, input_bindings: Sequence[int], output_bindings: Sequence[int],
              data_base: int) -> np.ndarray:
        """A copy of ``code`` with the binding words set and the data at ``data_base``.

        For a caller that appends :attr:`data` to a float array of its own at ``data_base``
        and keeps in the binding words where each input comes from and each output goes.
        """
        if len(input_bindings) != len(self.inputs) or len(output_bindings) != len(self.outputs):
            raise TapeError(f"expected {len(self.inputs)} input and {len(self.outputs)} output "
                            f"bindings, got {len(input_bindings)} and {len(output_bindings)}")
        code = self.code.copy()
        code[H_DBASE] = data_base
        code[H_SIZE + 1:H_SIZE + 2 * len(self.inputs):2] = input_bindings
        base = H_SIZE + 2 * len(self.inputs)
        code[base + 1:base + 2 * len(self.outputs):2] = output_bindings
        return code


# ----------------------------------------------------------------------------- compiler


class _Reg:
    """A virtual register (single assignment) before allocation."""

    __slots__ = ("v",)

    def __init__(self, v: int) -> None:
        self.v = v


class _Builder:
    def __init__(self) -> None:
        self.ins: list[list] = []  # opcode, then ints and _Reg tokens; the first defs are outputs
        self.nv = 0
        self.data: list[float] = []
        self._num: dict[bytes, int] = {}
        self._arr: dict[tuple, int] = {}
        self._const: dict[bytes, int] = {}
        self.const_value: dict[int, float] = {}
        self._axes: dict[tuple, tuple[int, int]] = {}

    def vreg(self) -> int:
        self.nv += 1
        return self.nv - 1

    def number(self, x: float) -> int:
        key = np.float64(x).tobytes()
        if key not in self._num:
            self._num[key] = len(self.data)
            self.data.append(float(x))
        return self._num[key]

    def array(self, xs) -> int:
        key = tuple(np.asarray(xs, dtype=float).ravel().tolist())
        if key not in self._arr:
            self._arr[key] = len(self.data)
            self.data.extend(key)
        return self._arr[key]

    def emit(self, op: int, defs: list[int], rest: list) -> None:
        self.ins.append([op, *(_Reg(d) for d in defs), *rest])

    def const(self, x: float) -> int:
        key = np.float64(x).tobytes()
        if key not in self._const:
            d = self.vreg()
            self.emit(OP_CONST, [d], [self.number(x)])
            self._const[key] = d
            self.const_value[d] = float(x)
        return self._const[key]

    def op(self, op: int, *args: int) -> int:
        d = self.vreg()
        self.emit(op, [d], [_Reg(a) for a in args])
        return d

    def limit(self, a: int, lo: float | None, hi: float | None) -> int:
        if lo is None and hi is None:
            return a
        d = self.vreg()
        self.emit(OP_LIMIT, [d], [_Reg(a), self.number(-math.inf if lo is None else lo),
                                  self.number(math.inf if hi is None else hi)])
        return d

    def axis(self, x: int, bp: tuple[float, ...], lo: float | None, hi: float | None,
             extrap: str) -> tuple[int, int]:
        ext_lo, ext_hi = EXTRAPOLATIONS[extrap]
        key = (x, bp, lo, hi, ext_lo, ext_hi)
        if key not in self._axes:
            inv = [1.0 / (b - a) for a, b in zip(bp, bp[1:], strict=False)]
            kbp = self.array(list(bp) + inv)
            di, dt = self.vreg(), self.vreg()
            self.emit(OP_AXIS, [di, dt], [_Reg(x), kbp, len(bp),
                                          self.number(-math.inf if lo is None else lo),
                                          self.number(math.inf if hi is None else hi),
                                          int(ext_lo) | (int(ext_hi) << 1)])
            self._axes[key] = (di, dt)
        return self._axes[key]


def _calculations(model: DaveMLModel) -> dict[str, tuple]:
    """The expression tree of every calculated variable, read again from the model's file.

    :class:`~flightsim.daveml.evaluate.DaveMLModel` keeps its calculations as compiled closures only;
    the trees come from the same safe parser and MathML reader it used.
    """
    path = Path(model.path)
    try:
        st = path.stat()
        trees = _read_calculations(str(path.resolve()), st.st_mtime_ns, st.st_size)
    except OSError as exc:
        raise TapeError(f"{model.path}: cannot read the model's file again for its calculations "
                        f"({exc})") from None
    out = {k: t for k, t in trees.items() if k in model.variables}
    missing = [k for k, v in model.variables.items() if v.kind == "calculation" and k not in out]
    if missing:
        raise TapeError(f"{model.path}: the file no longer holds the calculations of {missing}")
    return out


@functools.lru_cache(maxsize=32)
def _read_calculations(path: str, mtime_ns: int, size: int) -> dict[str, tuple]:
    root, lines = parse_xml_safely(Path(path).read_bytes(), path)
    out = {}
    for el in root.findall("variableDef"):
        calc = el.find("calculation")
        if calc is not None and calc.find("math") is not None:
            try:
                out[el.get("varID")] = parse_math(calc.find("math"), lines)
            except MathMLError as exc:  # the model loaded, so only if the file changed since
                raise TapeError(f"{path}: variableDef {el.get('varID')!r}: {exc}") from None
    return out


def _dependencies(model: DaveMLModel, calcs: dict[str, tuple], outs: Sequence[str]) -> set[str]:
    deps = {k: references(t) for k, t in calcs.items()}
    deps.update({k: {i[0] for i in fn.independent} for k, fn in model.functions.items()})
    return dependency_closure(deps, outs)


def required_inputs(model: DaveMLModel, outputs: Sequence[str]) -> list[str]:
    """The varIDs of the inputs that ``outputs`` (names or varIDs) depend on, in file order.

    Raises
    ------
    TapeError
        If an output is not a variable of the model.
    """
    outs = []
    for k in outputs:
        try:
            outs.append(model.var_id(k))
        except DaveMLError:
            raise TapeError(f"{model.path}: output {k!r} is not a variable of the model") from None
    needed = _dependencies(model, _calculations(model), outs)
    return [s.var_id for s in model.inputs if s.var_id in needed]


class _PartCompiler:
    def __init__(self, bld: _Builder, part: TapePart) -> None:
        self.b = bld
        self.m = part.model
        self.file = Path(self.m.path).name
        self.part = part

    def fail(self, var_id: str, msg: str) -> TapeError:
        line = self.m.variables[var_id].line if var_id in self.m.variables else None
        where = f"{self.m.path}:{line}" if line else self.m.path
        return TapeError(f"{where}: <variableDef> {var_id!r}: {msg}")

    def var_id(self, key: str, what: str) -> str:
        try:
            return self.m.var_id(key)
        except DaveMLError:
            raise TapeError(f"{self.m.path}: {what} {key!r} is not a variable of the model") from None

    def compile(self) -> tuple[list[int], list[str], list[int], list[str]]:
        m, b, part = self.m, self.b, self.part
        ins = [self.var_id(k, "input") for k in part.inputs]
        for k, vid in zip(part.inputs, ins, strict=True):
            if m.variables[vid].kind != "input":
                raise TapeError(f"{m.path}: input {k!r} is a {m.variables[vid].kind} variable, not "
                                f"an input; inputs are {[s.name for s in m.inputs]}")
        if len(set(ins)) != len(ins):
            raise TapeError(f"{m.path}: an input is listed twice in {list(part.inputs)}")
        scales = [1.0] * len(ins) if part.scales is None else [float(s) for s in part.scales]
        if len(scales) != len(ins):
            raise TapeError(f"{m.path}: {len(scales)} scales for {len(ins)} inputs")
        outs = [self.var_id(k, "output") for k in part.outputs]
        needed = self._needed(outs)
        in_regs = []
        self.val: dict[str, int] = {}
        for vid, s in zip(ins, scales, strict=True):
            r = b.vreg()
            in_regs.append(r)
            v = r if s == 1.0 else b.op(OP_MUL, r, b.const(s))
            d = m.variables[vid]
            self.val[vid] = b.limit(v, d.min_value, d.max_value)
        consts = m.constants
        for vid in needed:
            d = m.variables[vid]
            if vid in self.val:
                continue
            if d.kind == "constant":
                self.val[vid] = b.const(consts[vid])
            elif d.kind == "input":
                if d.initial_value is None:
                    raise self.fail(vid, "the outputs need this input, which is neither listed "
                                         "nor has an initialValue")
                lo, hi = d.min_value, d.max_value
                x = d.initial_value
                x = lo if lo is not None and x < lo else (hi if hi is not None and x > hi else x)
                self.val[vid] = b.const(x)
        for vid in m.evaluation_order:
            if vid not in needed:
                continue
            d = m.variables[vid]
            if vid in self.calcs:
                r = self.expr(self.calcs[vid], vid)
            else:
                r = self.table(vid)
            self.val[vid] = b.limit(r, d.min_value, d.max_value)
        out_regs = [self.val[vid] for vid in outs]
        tag = f"{self.file}:"
        return in_regs, [tag + v for v in ins], out_regs, [tag + v for v in outs]

    def _needed(self, outs: list[str]) -> set[str]:
        self.calcs = _calculations(self.m)
        return _dependencies(self.m, self.calcs, outs)

    def expr(self, node: tuple, vid: str) -> int:
        b = self.b
        kind = node[0]
        if kind == "cn":
            return b.const(node[1])
        if kind == "ci":
            return self.val[node[1]]
        if kind == "pw":
            out = b.const(math.nan) if node[2] is None else self.expr(node[2], vid)
            for value, cond in reversed(node[1]):
                c = self.expr(cond, vid)
                v = self.expr(value, vid)
                if c in b.const_value:  # a constant condition picks its branch now
                    cv = b.const_value[c]
                    out = v if (cv != 0.0 or math.isnan(cv)) else out
                else:
                    out = b.op(OP_SELECT, c, v, out)
            return out
        name = node[1]
        if name not in SUPPORTED_OPERATORS:
            raise self.fail(vid, f"MathML <{name}/> is not supported by the compiled tape "
                                 f"(flightsim.daveml.tape); supported: {', '.join(SUPPORTED_OPERATORS)}")
        args = [self.expr(a, vid) for a in node[2]]
        if all(a in b.const_value for a in args):
            try:
                return b.const(float(OPERATORS[name][2](*(b.const_value[a] for a in args))))
            except (ArithmeticError, ValueError):
                pass  # as the Python evaluator: leave it to give inf or nan at run time
        if name in ("plus", "times"):
            op = OP_ADD if name == "plus" else OP_MUL
            r = args[0]
            for a in args[1:]:
                r = b.op(op, r, a)
            return r
        if name == "minus":
            return b.op(OP_NEG, args[0]) if len(args) == 1 else b.op(OP_SUB, args[0], args[1])
        if name in _UNARY:
            return b.op(_UNARY[name], args[0])
        if name in _BINARY:
            return b.op(_BINARY[name], args[0], args[1])
        rel = _RELATIONS[name]
        r = b.op(rel, args[0], args[1])
        for x, y in zip(args[1:], args[2:], strict=False):
            r = b.op(OP_MUL, r, b.op(rel, x, y))
        return r

    def table(self, vid: str) -> int:
        b = self.b
        fn = self.m.functions[vid]
        data = np.asarray(fn.table.data, dtype=float)
        shape = data.shape
        strides = [int(np.prod(shape[k + 1:])) for k in range(len(shape))]
        ups = [s if n > 1 else 0 for s, n in zip(strides, shape, strict=True)]
        operands: list = [len(shape), b.array(data)]
        for (x_id, lo, hi, extrap, interp), bp, s, u in zip(fn.independent, fn.table.breakpoints,
                                                             strides, ups, strict=True):
            if interp != "linear":
                raise self.fail(vid, f"function {fn.name!r}: interpolate={interp!r} is not supported "
                                     "by the compiled tape; expected 'linear'")
            di, dt = b.axis(self.val[x_id], tuple(float(v) for v in bp), lo, hi, extrap)
            operands += [_Reg(di), _Reg(dt), s, u]
        d = b.vreg()
        b.emit(OP_TABLE, [d], operands)
        return d


def compile_tape(parts: Sequence[TapePart] | TapePart) -> Tape:
    """Compile one or more DAVE-ML models, for the given inputs and outputs, into one tape.

    Parameters
    ----------
    parts : TapePart or sequence of TapePart
        Each model with its inputs (written by the caller, in order) and outputs. The tape's
        inputs and outputs are those of the parts, concatenated.

    Returns
    -------
    Tape

    Raises
    ------
    TapeError
        An unknown or non-input variable, an output needing an input that is neither listed
        nor defaulted, or an element the tape does not support (the message names the file,
        the variable and the element).
    """
    if isinstance(parts, TapePart):
        parts = [parts]
    if not parts:
        raise TapeError("compile_tape: expected at least one TapePart")
    b = _Builder()
    in_regs: list[int] = []
    out_regs: list[int] = []
    in_names: list[str] = []
    out_names: list[str] = []
    for part in parts:
        ir, iname, orr, oname = _PartCompiler(b, part).compile()
        in_regs += ir
        in_names += iname
        out_regs += orr
        out_names += oname
    ins = _live_instructions(b.ins, out_regs)
    phys, nreg = _allocate(ins, in_regs, out_regs)
    body: list[int] = []
    for t in ins:
        body.extend(phys[x.v] if isinstance(x, _Reg) else int(x) for x in t)
    head = [0] * H_SIZE
    head[H_NREG] = nreg
    head[H_NIN] = len(in_regs)
    head[H_NOUT] = len(out_regs)
    head[H_START] = H_SIZE + 2 * (len(in_regs) + len(out_regs))
    head[H_DBASE] = 0
    for r in in_regs:
        head += [phys[r], -1]
    for r in out_regs:
        head += [phys[r], -1]
    code = np.array(head + body, dtype=np.int64)
    data = np.array(b.data if b.data else [0.0], dtype=np.float64)
    return Tape(code=code, data=data, inputs=tuple(in_names), outputs=tuple(out_names))


def _live_instructions(ins: list[list], out_regs: list[int]) -> list[list]:
    """The instructions the outputs depend on (constants folded away leave dead loads)."""
    live = set(out_regs)
    keep = []
    for t in reversed(ins):
        nd = _NDEFS.get(t[0], 1)
        regs = [x for x in t[1:] if isinstance(x, _Reg)]
        if any(r.v in live for r in regs[:nd]):
            keep.append(t)
            live.update(r.v for r in regs[nd:])
    return keep[::-1]


def _allocate(ins: list[list], in_regs: list[int], out_regs: list[int]) -> tuple[dict[int, int], int]:
    """Map virtual registers to as few physical ones as their lifetimes allow (linear scan).

    A register is free again after the last instruction that reads it; inputs live from
    the start, outputs to the end. An instruction's destinations never share a register
    with its own operands.
    """
    last: dict[int, int] = {}
    for k, t in enumerate(ins):
        nd = _NDEFS.get(t[0], 1)
        for tok in [x for x in t[1:] if isinstance(x, _Reg)][nd:]:
            last[tok.v] = k
    keep = set(out_regs)
    free: list[int] = []
    top = 0
    phys: dict[int, int] = {}

    def alloc() -> int:
        nonlocal top
        if free:
            return heapq.heappop(free)
        top += 1
        return top - 1

    for r in in_regs:
        if r not in phys:
            phys[r] = alloc()
    for r in set(in_regs):
        if r not in last and r not in keep:
            heapq.heappush(free, phys[r])
    for k, t in enumerate(ins):
        nd = _NDEFS.get(t[0], 1)
        regs = [x for x in t[1:] if isinstance(x, _Reg)]
        for tok in regs[:nd]:
            phys[tok.v] = alloc()
        for v in {tok.v for tok in regs[nd:]}:
            if last[v] == k and v not in keep:
                heapq.heappush(free, phys[v])
        for tok in regs[:nd]:
            if tok.v not in last and tok.v not in keep:
                heapq.heappush(free, phys[tok.v])
    return phys, max(top, 1)
