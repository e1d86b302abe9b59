"""A DAVE-ML model evaluated: variables in dependency order, limits, tables, check cases.

:class:`DaveMLModel` evaluates the whole model from named inputs (:meth:`~DaveMLModel.evaluate`)
or gives a fast scalar function of chosen inputs and outputs (:meth:`~DaveMLModel.evaluator`),
and runs the file's own check cases.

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
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import replace
from heapq import heapify, heappop, heappush
from pathlib import Path
from typing import Any, Literal

import numpy as np
from flightsim.daveml.elements import (
    DEFAULT_CHECK_TOL,
    CheckSignal,
    DaveMLCheckError,
    DaveMLError,
    FunctionDef,
    GriddedTable,
    ShotResult,
    Signal,
    SignalResult,
    StaticShot,
    VariableDef,
)
from flightsim.daveml.mathml import compile_expression, references
from flightsim.daveml.table_lookup import compile_table_lookup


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
