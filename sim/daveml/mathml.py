"""DAVE-ML numerics: the MathML-content subset of ``calculation`` elements.

A ``<math>`` element is parsed into a small immutable expression tree (nested tuples) and the
tree is compiled into Python closures, once, when a model is loaded:

- the *scalar* backend uses the :mod:`math` module and Python floats (fastest for one point,
  which is what a simulator's derivative function asks for);
- the *array* backend uses numpy ufuncs and ``np.where`` so that the same model evaluates
  many points at once (batch checks, plots, table sweeps).

Only the elements below are accepted; anything else raises :class:`MathMLError` naming the
element and its line, so a model never silently computes something else than it says.

Tree nodes
----------
``("cn", value)``
    A number.
``("ci", var_id)``
    A reference to a variable.
``("op", name, args)``
    An operator applied to a tuple of argument nodes; ``name`` is a key of :data:`OPERATORS`
    (``log`` and ``root`` carry their base/degree as an extra leading argument).
``("pw", ((value, condition), ...), otherwise)``
    ``piecewise``; ``otherwise`` is ``None`` when absent (the result is then NaN when no
    condition holds, MathML leaves it undefined).
"""

from __future__ import annotations

import math
import operator
import xml.etree.ElementTree as ET
from collections.abc import Callable, Mapping, Sequence
from functools import reduce
from typing import Any

import numpy as np

__all__ = [
    "OPERATORS",
    "MathMLError",
    "Node",
    "compile_expression",
    "constant_fault",
    "parse_math",
    "references",
]

Node = tuple[Any, ...]
"""An expression-tree node (see the module docstring)."""

Evaluator = Callable[[Sequence[Any]], Any]
"""A compiled expression: takes the model's value vector, returns the expression's value."""


class MathMLError(ValueError):
    """A ``<math>`` element uses an element, arity or number this evaluator does not accept.

    Parameters
    ----------
    message
        What was wrong and what was expected.
    line
        Line of the offending element in its file, if known.
    """

    def __init__(self, message: str, line: int | None = None) -> None:
        super().__init__(message)
        self.line = line


def _scalar_rel(op: Callable[[Any, Any], bool]) -> Callable[..., float]:
    def rel(*args: float) -> float:
        return 1.0 if all(op(a, b) for a, b in zip(args, args[1:], strict=False)) else 0.0

    return rel


def _array_rel(op: Callable[[Any, Any], Any]) -> Callable[..., Any]:
    def rel(*args: Any) -> Any:
        ok = reduce(np.logical_and, (op(a, b) for a, b in zip(args, args[1:], strict=False)))
        return np.where(ok, 1.0, 0.0)

    return rel


def _scalar_minus(*args: float) -> float:
    return -args[0] if len(args) == 1 else args[0] - args[1]


def _scalar_quotient(a: float, b: float) -> float:
    # MathML "quotient" is the integer part of a/b; truncation toward zero, as C's integer
    # division and Fortran's AINT do (MathML does not specify negative operands).
    return float(math.trunc(a / b))


def _scalar_log(base: float, x: float) -> float:
    return math.log10(x) if base == 10.0 else math.log(x, base)


def _scalar_root(degree: float, x: float) -> float:
    return math.sqrt(x) if degree == 2.0 else math.pow(x, 1.0 / degree)


# name: (minimum arity, maximum arity or None for n-ary, scalar implementation, array one)
OPERATORS: Mapping[str, tuple[int, int | None, Callable[..., Any], Callable[..., Any]]] = {
    "plus": (1, None, lambda *a: math.fsum(a) if len(a) > 3 else sum(a), lambda *a: sum(a)),
    "minus": (1, 2, _scalar_minus, lambda *a: -a[0] if len(a) == 1 else a[0] - a[1]),
    "times": (1, None, lambda *a: reduce(operator.mul, a), lambda *a: reduce(np.multiply, a)),
    "divide": (2, 2, operator.truediv, np.divide),
    "power": (2, 2, math.pow, np.power),
    "abs": (1, 1, abs, np.abs),
    "sin": (1, 1, math.sin, np.sin),
    "cos": (1, 1, math.cos, np.cos),
    "tan": (1, 1, math.tan, np.tan),
    "arcsin": (1, 1, math.asin, np.arcsin),
    "arccos": (1, 1, math.acos, np.arccos),
    "arctan": (1, 1, math.atan, np.arctan),
    # atan2(y, x), first argument y: the F-16 GNC model's circle navigator needs this order
    # to command a counter-clockwise tangent course (see tests/test_daveml.py).
    "atan2": (2, 2, math.atan2, np.arctan2),
    "exp": (1, 1, math.exp, np.exp),
    "ln": (1, 1, math.log, np.log),
    "log": (2, 2, _scalar_log, lambda b, x: np.log(x) / np.log(b)),
    "root": (2, 2, _scalar_root, lambda d, x: np.power(x, 1.0 / d)),
    "floor": (1, 1, lambda x: float(math.floor(x)), np.floor),
    "ceiling": (1, 1, lambda x: float(math.ceil(x)), np.ceil),
    "min": (1, None, min, lambda *a: reduce(np.minimum, a)),
    "max": (1, None, max, lambda *a: reduce(np.maximum, a)),
    "quotient": (2, 2, _scalar_quotient, lambda a, b: np.trunc(a / b)),
    "rem": (2, 2, math.fmod, np.fmod),
    "eq": (2, None, _scalar_rel(operator.eq), _array_rel(np.equal)),
    "neq": (2, 2, _scalar_rel(operator.ne), _array_rel(np.not_equal)),
    "gt": (2, None, _scalar_rel(operator.gt), _array_rel(np.greater)),
    "lt": (2, None, _scalar_rel(operator.lt), _array_rel(np.less)),
    "geq": (2, None, _scalar_rel(operator.ge), _array_rel(np.greater_equal)),
    "leq": (2, None, _scalar_rel(operator.le), _array_rel(np.less_equal)),
    "and": (1, None, lambda *a: 1.0 if all(a) else 0.0,
            lambda *a: np.where(reduce(np.logical_and, a), 1.0, 0.0)),
    "or": (1, None, lambda *a: 1.0 if any(a) else 0.0,
           lambda *a: np.where(reduce(np.logical_or, a), 1.0, 0.0)),
    "xor": (1, None, lambda *a: 1.0 if sum(bool(x) for x in a) % 2 else 0.0,
            lambda *a: np.where(reduce(np.logical_xor, a), 1.0, 0.0)),
    "not": (1, 1, lambda a: 0.0 if a else 1.0, lambda a: np.where(a, 0.0, 1.0)),
}

_CONSTANTS = {
    "pi": math.pi,
    "exponentiale": math.e,
    "true": 1.0,
    "false": 0.0,
    "notanumber": math.nan,
    "infinity": math.inf,
}

# "sqrt" is not MathML-content (that is <root/>) but some DAVE-ML writers emit it.
_ALIASES = {"sqrt": "root", "arctan2": "atan2"}


# ----------------------------------------------------------------------------- parsing


def _tag(el: ET.Element) -> str:
    return el.tag.rsplit("}", 1)[-1].rsplit(" ", 1)[-1]


def _children(el: ET.Element) -> list[ET.Element]:
    return list(el)


def _number(text: str | None, what: str, line: int | None) -> float:
    try:
        x = float((text or "").strip())
    except ValueError:
        raise MathMLError(f"{what}: expected a number, found {text!r}", line) from None
    if not math.isfinite(x):  # <notanumber/> and <infinity/> say so; a number must be finite
        raise MathMLError(f"{what}: expected a finite number, found {text!r}", line)
    return x


def parse_math(
    math_el: ET.Element, lines: Mapping[ET.Element, int] | None = None
) -> Node:
    """Parse a ``<math>`` (or any single MathML-content) element into an expression tree.

    Parameters
    ----------
    math_el
        The ``math`` element (namespaces already stripped or present; only local names count).
    lines
        Optional map from element to its line in the source file, used in error messages.

    Returns
    -------
    Node
        The expression tree.

    Raises
    ------
    MathMLError
        On any element, arity or number outside the supported subset.
    """
    lines = lines or {}

    def line_of(el: ET.Element) -> int | None:
        return lines.get(el)

    def parse(el: ET.Element) -> Node:
        tag = _tag(el)
        kids = _children(el)
        if tag in ("math", "semantics"):
            exprs = [k for k in kids if _tag(k) not in ("annotation", "annotation-xml")]
            if len(exprs) != 1:
                raise MathMLError(
                    f"<{tag}> must hold exactly one expression, found {len(exprs)}", line_of(el)
                )
            return parse(exprs[0])
        if tag == "cn":
            return ("cn", _parse_cn(el, line_of(el)))
        if tag == "ci":
            name = (el.text or "").strip()
            if not name or kids:
                raise MathMLError("<ci> must hold a variable's varID as plain text", line_of(el))
            return ("ci", name)
        if tag in _CONSTANTS:
            return ("cn", _CONSTANTS[tag])
        if tag == "piecewise":
            return _parse_piecewise(el)
        if tag == "apply":
            return _parse_apply(el)
        raise MathMLError(f"unsupported MathML element <{tag}>", line_of(el))

    def _parse_piecewise(el: ET.Element) -> Node:
        pieces: list[tuple[Node, Node]] = []
        otherwise: Node | None = None
        for k in _children(el):
            ktag = _tag(k)
            if ktag == "piece":
                parts = _children(k)
                if len(parts) != 2:
                    raise MathMLError(
                        f"<piece> needs a value and a condition, found {len(parts)} children",
                        line_of(k),
                    )
                pieces.append((parse(parts[0]), parse(parts[1])))
            elif ktag == "otherwise" and otherwise is None:
                parts = _children(k)
                if len(parts) != 1:
                    raise MathMLError("<otherwise> must hold exactly one expression", line_of(k))
                otherwise = parse(parts[0])
            else:
                raise MathMLError(
                    f"<piecewise> may hold <piece> elements and one <otherwise>, found <{ktag}>",
                    line_of(k),
                )
        if not pieces and otherwise is None:
            raise MathMLError("empty <piecewise>", line_of(el))
        return ("pw", tuple(pieces), otherwise)

    def _parse_apply(el: ET.Element) -> Node:
        kids = _children(el)
        if not kids:
            raise MathMLError("empty <apply>", line_of(el))
        head, rest = kids[0], kids[1:]
        htag = _tag(head)
        # DAVE-ML files wrap a bare <piecewise> in <apply> (F16_gnc.dml, F16_prop.dml).
        if htag == "piecewise" and not rest:
            return parse(head)
        if htag == "csymbol":
            text = (head.text or "").strip()
            url = head.get("definitionURL", "")
            name = text if text else url.rsplit("#", 1)[-1]
            if name not in ("atan2",):
                raise MathMLError(
                    f"unsupported <csymbol> {text or url!r}; only atan2 is defined", line_of(head)
                )
            op = "atan2"
        else:
            op = _ALIASES.get(htag, htag)
            if op not in OPERATORS:
                raise MathMLError(f"unsupported MathML operator <{htag}/>", line_of(head))
            if _children(head):
                raise MathMLError(f"operator <{htag}/> must be an empty element", line_of(head))
        qualifier: Node | None = None
        args: list[Node] = []
        for k in rest:
            ktag = _tag(k)
            if ktag in ("logbase", "degree"):
                if {"logbase": "log", "degree": "root"}[ktag] != op:
                    raise MathMLError(f"<{ktag}> is not a qualifier of <{htag}/>", line_of(k))
                parts = _children(k)
                if len(parts) != 1:
                    raise MathMLError(f"<{ktag}> must hold exactly one expression", line_of(k))
                qualifier = parse(parts[0])
            else:
                args.append(parse(k))
        lo, hi, _, _ = OPERATORS[op]
        if op in ("log", "root"):
            # the base/degree qualifier is the implementation's first argument
            lo = hi = 1
        n = len(args)
        if n < lo or (hi is not None and n > hi):
            want = f"{lo}" if hi == lo else (f"{lo} to {hi}" if hi else f"at least {lo}")
            raise MathMLError(f"<{htag}/> takes {want} argument(s), found {n}", line_of(el))
        if op == "log":
            args.insert(0, qualifier or ("cn", 10.0))
        elif op == "root":
            args.insert(0, qualifier or ("cn", 2.0))
        return ("op", op, tuple(args))

    return parse(math_el)


def _parse_cn(el: ET.Element, line: int | None) -> float:
    kind = el.get("type", "real")
    base = el.get("base", "10")
    if base.strip() != "10":
        raise MathMLError(f"<cn base={base!r}> is not supported; only base 10", line)
    parts = [el.text] + [k.tail for k in el if _tag(k) == "sep"]
    if any(_tag(k) != "sep" for k in el):
        raise MathMLError("<cn> may only hold a number (and <sep/>)", line)
    if kind in ("real", "integer", "double"):
        if len(parts) != 1:
            raise MathMLError(f"<cn type={kind!r}> must not hold <sep/>", line)
        return _number(parts[0], "<cn>", line)
    if kind in ("e-notation", "rational") and len(parts) == 2:
        a = _number(parts[0], f"<cn type={kind!r}>", line)
        b = _number(parts[1], f"<cn type={kind!r}>", line)
        try:
            x = a * 10.0**b if kind == "e-notation" else a / b
        except (OverflowError, ZeroDivisionError):
            x = math.nan
        if not math.isfinite(x):
            raise MathMLError(f"<cn type={kind!r}>: expected a finite number, found "
                              f"{parts[0]!r} and {parts[1]!r}", line)
        return x
    raise MathMLError(f"unsupported <cn type={kind!r}> (or wrong number of <sep/>)", line)


def constant_fault(node: Node, constants: Mapping[str, float]) -> str | None:
    """What in an expression always fails, or None: a division whose divisor is a constant 0.

    ``constants`` gives the values of the model's constants (a ``ci`` of one counts as a
    number). Checked when a model is loaded, so that a divide by zero is an error naming the
    variable there, not a ZeroDivisionError (complex division in the compiled kernel raises)
    later, when the aircraft trims.
    """
    def value(n: Node) -> float | None:
        kind = n[0]
        if kind == "cn":
            return n[1]
        if kind == "ci":
            return constants.get(n[1])
        if kind == "op":
            args = [value(a) for a in n[2]]
            if any(a is None for a in args):
                return None
            try:
                return float(OPERATORS[n[1]][2](*args))
            except (ArithmeticError, ValueError, TypeError):
                return math.nan
        return None

    def walk(n: Node) -> str | None:
        kind = n[0]
        if kind == "op":
            name, args = n[1], n[2]
            if name in ("divide", "quotient", "rem") and value(args[1]) == 0.0:
                return f"<{name}/> divides by zero (its divisor is always 0)"
            if name == "power":
                base, exp = value(args[0]), value(args[1])
                if base == 0.0 and exp is not None and exp < 0:
                    return "<power/> raises 0 to a negative power (a division by zero)"
            for a in args:
                found = walk(a)
                if found:
                    return found
        elif kind == "pw":
            for v, c in n[1]:
                found = walk(v) or walk(c)
                if found:
                    return found
            if n[2] is not None:
                return walk(n[2])
        return None

    return walk(node)


def references(node: Node) -> set[str]:
    """Return the varIDs an expression tree reads.

    Parameters
    ----------
    node
        An expression tree from :func:`parse_math`.

    Returns
    -------
    set of str
        Every ``ci`` name in the tree.
    """
    kind = node[0]
    if kind == "ci":
        return {node[1]}
    if kind == "cn":
        return set()
    if kind == "op":
        return set().union(*(references(a) for a in node[2]))
    out: set[str] = set()
    for value, cond in node[1]:
        out |= references(value) | references(cond)
    if node[2] is not None:
        out |= references(node[2])
    return out


# ----------------------------------------------------------------------------- compiling


def compile_expression(node: Node, index: Mapping[str, int], array: bool = False) -> Evaluator:
    """Compile an expression tree into a closure over the model's value vector.

    Parameters
    ----------
    node
        An expression tree from :func:`parse_math`.
    index
        Position of each variable in the value vector.
    array
        ``False`` for the scalar (``math``) backend, ``True`` for the numpy backend.

    Returns
    -------
    Callable
        ``f(values) -> value``. Sub-expressions made only of numbers are folded at compile
        time.

    Raises
    ------
    KeyError
        If a ``ci`` names a variable missing from ``index`` (callers validate references
        before compiling, with a better message).
    """
    folded = _fold(node)
    return _compile(folded, index, 1 if array else 0)


def _fold(node: Node) -> Node:
    kind = node[0]
    if kind == "op":
        args = tuple(_fold(a) for a in node[2])
        if all(a[0] == "cn" for a in args):
            try:
                return ("cn", float(OPERATORS[node[1]][2](*(a[1] for a in args))))
            except (ArithmeticError, ValueError):
                pass  # leave it to fail (or give inf/nan) at run time, as written
        return ("op", node[1], args)
    if kind == "pw":
        pieces = tuple((_fold(v), _fold(c)) for v, c in node[1])
        other = None if node[2] is None else _fold(node[2])
        return ("pw", pieces, other)
    return node


def _compile(node: Node, index: Mapping[str, int], backend: int) -> Evaluator:
    kind = node[0]
    if kind == "cn":
        c = node[1]
        return lambda v: c
    if kind == "ci":
        return operator.itemgetter(index[node[1]])
    if kind == "pw":
        return _compile_piecewise(node, index, backend)
    impl = OPERATORS[node[1]][2 + backend]
    fs = [_compile(a, index, backend) for a in node[2]]
    if backend == 0 and node[1] in ("plus", "times") and len(fs) in (2, 3):
        impl = operator.add if node[1] == "plus" else operator.mul
        if len(fs) == 3:
            f0, f1, f2 = fs
            return lambda v: impl(impl(f0(v), f1(v)), f2(v))
    if len(fs) == 1:
        (f0,) = fs
        return lambda v: impl(f0(v))
    if len(fs) == 2:
        f0, f1 = fs
        return lambda v: impl(f0(v), f1(v))
    return lambda v: impl(*[f(v) for f in fs])


def _compile_piecewise(node: Node, index: Mapping[str, int], backend: int) -> Evaluator:
    pieces = [(_compile(v, index, backend), _compile(c, index, backend)) for v, c in node[1]]
    nan: Evaluator = lambda v: math.nan  # noqa: E731
    other = nan if node[2] is None else _compile(node[2], index, backend)
    if backend == 1:

        def select(v: Sequence[Any]) -> Any:
            out = other(v)
            for val, cond in reversed(pieces):
                out = np.where(np.asarray(cond(v)) != 0, val(v), out)
            return out

        return select
    if len(pieces) == 1:
        (val, cond), = pieces
        return lambda v: val(v) if cond(v) else other(v)

    def first(v: Sequence[Any]) -> Any:
        for val, cond in pieces:
            if cond(v):
                return val(v)
        return other(v)

    return first
