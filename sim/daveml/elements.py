"""What a DAVE-ML file holds once read: its variables, tables, functions and check cases, and
the errors of reading and checking it (each naming the file, the element and its line).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

DEFAULT_CHECK_TOL = 1e-6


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


class DaveMLCheckError(DaveMLError):
    """One or more embedded check cases failed; ``results`` holds every shot's result."""

    def __init__(self, message: str, results: Sequence[ShotResult], file: str | None) -> None:
        super().__init__(message, file=file, element="checkData")
        self.results = tuple(results)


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
