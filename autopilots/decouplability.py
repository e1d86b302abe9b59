"""Is a square system decouplable by state feedback? The Falb-Wolovich test.

For S = {A, B, C} (n states, m inputs, m outputs, y = C x) and u = F x + G v: the relative
degrees d_i (the smallest k with C_i A^k B != 0), the matrices D* (rows C_i A^{d_i} B) and
A* (rows C_i A^{d_i + 1}), and the test det D* != 0, in the notation of Parashar (1981,
chapter III) after Gilbert (1969, SIAM J. Control 7). Also the errors of the decoupling
theory and the normalisation of a plant to (A, B, C). Tolerances: :mod:`~flightsim.autopilots.subspaces`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from flightsim.autopilots.subspaces import DEFAULT_RTOL


class DecouplingInputError(ValueError):
    """The system or the design request is malformed (shapes, names, D != 0, ...)."""


class NotDecouplableError(ValueError):
    """No state feedback u = F x + G v decouples the system.

    Attributes
    ----------
    outputs : tuple of str
        The outputs whose rows of D* are linearly dependent (or that no input reaches).
    reason : str
        ``"dependent-rows"`` or ``"unreachable-output"``.
    Dstar : numpy.ndarray or None
        D* (None when an output is unreachable and D* is undefined).
    singular_values : numpy.ndarray or None
        Singular values of the row-normalised D*.
    """

    def __init__(
        self,
        message: str,
        outputs: Sequence[str],
        reason: str,
        Dstar: np.ndarray | None = None,
        singular_values: np.ndarray | None = None,
    ) -> None:
        super().__init__(message)
        self.outputs = tuple(outputs)
        self.reason = reason
        self.Dstar = Dstar
        self.singular_values = singular_values


class DecouplingNumericsError(ValueError):
    """The structure computation is numerically unreliable at the requested tolerance."""


def check_rtol(rtol: float) -> float:
    """``rtol`` as a float, checked to lie in (0, 1e-2)."""
    if not (isinstance(rtol, (int, float)) and 0.0 < float(rtol) < 1e-2):
        raise DecouplingInputError(f"rtol must be a number in (0, 1e-2), got {rtol!r}")
    return float(rtol)


def consistency_tol(rtol: float) -> float:
    """The relative limit of the internal consistency checks at ``rtol``."""
    return max(1e-6, 1e3 * rtol)


def as_system(plant: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, list, list, list]:
    """Normalise a plant to (A, B, C, states, inputs, outputs).

    Parameters
    ----------
    plant : flightsim.autopilots.plant.Plant, control.StateSpace, or (A, B, C) tuple
        A continuous-time square system with D = 0. A transfer-matrix ``Plant`` is
        realised as a state space first.

    Returns
    -------
    tuple
        ``(A, B, C, states, inputs, outputs)``.

    Raises
    ------
    DecouplingInputError
        Non-square, D != 0, discrete time, non-finite or inconsistent shapes.
    """
    if hasattr(plant, "as_ss") and callable(plant.as_ss):
        plant = plant.as_ss()
    if isinstance(plant, tuple):
        if len(plant) != 3:
            raise DecouplingInputError(f"expected a tuple (A, B, C), got {len(plant)} items")
        A, B, C = (np.atleast_2d(np.asarray(M, dtype=float)) for M in plant)
        D = np.zeros((C.shape[0], B.shape[1]))
        states = [f"x{i}" for i in range(A.shape[0])]
        inputs = [f"u{i}" for i in range(B.shape[1])]
        outputs = [f"y{i}" for i in range(C.shape[0])]
    elif hasattr(plant, "A") and hasattr(plant, "state_labels"):
        if getattr(plant, "dt", 0) not in (0, None):
            raise DecouplingInputError(
                f"expected a continuous-time system, got dt = {plant.dt}; the stability "
                "classification here is for the s-plane"
            )
        A, B, C, D = (np.asarray(M, dtype=float) for M in (plant.A, plant.B, plant.C, plant.D))
        states = list(plant.state_labels)
        inputs = list(plant.input_labels)
        outputs = list(plant.output_labels)
    else:
        raise DecouplingInputError(
            f"expected a Plant, a control.StateSpace or an (A, B, C) tuple, got {type(plant)!r}"
        )
    n = A.shape[0]
    if A.shape != (n, n) or B.shape[0] != n or C.shape[1] != n:
        raise DecouplingInputError(
            f"inconsistent shapes: A {A.shape}, B {B.shape}, C {C.shape} (expected n x n, "
            "n x m, m x n)"
        )
    if B.shape[1] != C.shape[0]:
        raise DecouplingInputError(
            f"decoupling needs as many inputs as outputs, got {B.shape[1]} inputs and "
            f"{C.shape[0]} outputs"
        )
    if n == 0 or B.shape[1] == 0:
        raise DecouplingInputError("the system needs at least one state and one input")
    if not all(np.all(np.isfinite(M)) for M in (A, B, C, D)):
        raise DecouplingInputError("A, B, C and D must be finite")
    if np.any(D != 0):
        raise DecouplingInputError(
            "the plant has direct feedthrough (D != 0); this theory needs y = C x "
            f"(max |D| = {np.abs(D).max():.3g})"
        )
    return A, B, C, states, inputs, outputs


def relative_degrees(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, outputs: Sequence[str] | None = None,
    rtol: float = DEFAULT_RTOL,
) -> tuple[int, ...]:
    """The relative degrees d_i: the smallest k in 0..n-1 with C_i A^k B != 0.

    Parameters
    ----------
    A, B, C : numpy.ndarray
        The system (n x n, n x m, m x n).
    outputs : sequence of str, optional
        Output names for messages.
    rtol : float
        C_i A^k B counts as zero when its norm is <= rtol ||C_i|| ||A^k|| ||B||.

    Returns
    -------
    tuple of int

    Raises
    ------
    NotDecouplableError
        When an output is reached by no input (C_i A^k B = 0 for all k < n).
    """
    rtol = check_rtol(rtol)
    n, m = A.shape[0], C.shape[0]
    names = list(outputs) if outputs is not None else [f"y{i}" for i in range(m)]
    nb = np.linalg.norm(B, 2)
    d: list[int] = []
    dead: list[str] = []
    for i in range(m):
        row = C[i].copy()
        ci = np.linalg.norm(row)
        Ak = np.eye(n)
        found = None
        for k in range(n):
            if np.linalg.norm(row @ B) > rtol * ci * np.linalg.norm(Ak, 2) * nb and ci > 0:
                found = k
                break
            row = row @ A
            Ak = Ak @ A
        if found is None:
            dead.append(names[i])
        else:
            d.append(found)
    if dead:
        raise NotDecouplableError(
            f"output(s) {', '.join(map(repr, dead))} are not affected by any input "
            f"(C_i A^k B = 0 for k = 0..{n - 1}, rtol = {rtol:g}); no state feedback can "
            "decouple a system with an unreachable output",
            dead,
            "unreachable-output",
        )
    return tuple(d)


def decoupling_matrices(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, outputs: Sequence[str] | None = None,
    rtol: float = DEFAULT_RTOL,
) -> tuple[tuple[int, ...], np.ndarray, np.ndarray]:
    """Relative degrees, D* and A*, with the Falb-Wolovich decouplability test.

    Parameters
    ----------
    A, B, C : numpy.ndarray
        The system.
    outputs : sequence of str, optional
        Output names for messages.
    rtol : float
        Relative tolerance (:mod:`~flightsim.autopilots.subspaces`).

    Returns
    -------
    d : tuple of int
        Relative degrees.
    Dstar : numpy.ndarray
        m x m, rows C_i A^{d_i} B.
    Astar : numpy.ndarray
        m x n, rows C_i A^{d_i + 1}.

    Raises
    ------
    NotDecouplableError
        When D* is singular; the message names the outputs whose rows are dependent
        and the dependency found.
    """
    m = C.shape[0]
    names = list(outputs) if outputs is not None else [f"y{i}" for i in range(m)]
    d = relative_degrees(A, B, C, names, rtol)
    rows = []
    for i in range(m):
        rows.append(C[i] @ np.linalg.matrix_power(A, d[i]))
    Cd = np.array(rows)
    Dstar = Cd @ B
    Astar = Cd @ A
    scaled = Dstar / np.linalg.norm(Dstar, axis=1, keepdims=True)
    U, s, _ = np.linalg.svd(scaled)
    null = s <= rtol * s[0]
    if np.any(null):
        Un = U[:, null]
        weight = np.max(np.abs(Un), axis=1)
        involved = [names[i] for i in range(m) if weight[i] > 1e-6 * weight.max()]
        u = Un[:, 0] / Un[np.argmax(np.abs(Un[:, 0])), 0]
        terms = " + ".join(
            f"({u[i]:.4g})*row[{names[i]!r}]" for i in range(m) if abs(u[i]) > 1e-6
        )
        raise NotDecouplableError(
            f"not decouplable: D* (rows C_i A^d_i B, d = {list(d)}) is singular; the rows of "
            f"output(s) {', '.join(map(repr, involved))} are linearly dependent "
            f"(unit-scaled rows: {terms} = 0; singular values {np.array2string(s, precision=3)},"
            f" smallest <= rtol * largest with rtol = {rtol:g})",
            involved,
            "dependent-rows",
            Dstar,
            s,
        )
    return d, Dstar, Astar
