"""Transfer matrices of exact rational functions: products, determinants, cofactors, inverses.

The transfer-matrix decoupling method (Boksenbom-Hood, Darcy & Forbes 1958) is algebra on
matrices of rational functions of the operator p with common factors cancelled;
python-control has no determinant or inverse of a transfer *matrix*. Each element is a
:class:`~flightsim.autopilots.zpk.Zpk`, so products and cofactors are exact.
"""

from __future__ import annotations

from collections.abc import Sequence

import control as ct
import numpy as np
from flightsim.autopilots.zpk import CANCEL_TOL, TransferMatrixError, Zpk


class TransferMatrix:
    """A matrix of :class:`Zpk` elements with optional signal names.

    Parameters
    ----------
    elements : sequence of sequences
        Rows of elements (numbers, SISO TransferFunctions or Zpk).
    inputs, outputs : sequence of str, optional
        Column (input) and row (output) names.
    """

    def __init__(
        self,
        elements: Sequence[Sequence[Zpk | ct.TransferFunction | float]],
        inputs: Sequence[str] | None = None,
        outputs: Sequence[str] | None = None,
    ) -> None:
        rows = [list(r) for r in elements]
        if not rows or not rows[0] or any(len(r) != len(rows[0]) for r in rows):
            raise TransferMatrixError("a transfer matrix needs equal-length, non-empty rows")
        self.rows: list[list[Zpk]] = [
            [Zpk.coerce(e, f"element [{i}][{j}]") for j, e in enumerate(r)]
            for i, r in enumerate(rows)
        ]
        self.inputs = [f"u{j}" for j in range(self.ncols)] if inputs is None else list(inputs)
        self.outputs = [f"y{i}" for i in range(self.nrows)] if outputs is None else list(outputs)
        if len(self.inputs) != self.ncols or len(self.outputs) != self.nrows:
            raise TransferMatrixError(
                f"names do not fit a {self.nrows}x{self.ncols} matrix: "
                f"{len(self.outputs)} outputs, {len(self.inputs)} inputs"
            )

    # ---------------------------------------------------------------- builders
    @classmethod
    def identity(cls, n: int, names: Sequence[str] | None = None) -> TransferMatrix:
        """The n x n identity."""
        return cls.diag([1.0] * n, names, names)

    @classmethod
    def diag(
        cls, elems: Sequence[Zpk | ct.TransferFunction | float],
        inputs: Sequence[str] | None = None, outputs: Sequence[str] | None = None,
    ) -> TransferMatrix:
        """A diagonal matrix."""
        n = len(elems)
        return cls([[elems[i] if i == j else 0.0 for j in range(n)] for i in range(n)],
                   inputs, outputs)

    @classmethod
    def from_lti(cls, sys: ct.LTI, tol: float = CANCEL_TOL) -> TransferMatrix:
        """From a continuous-time python-control StateSpace or TransferFunction.

        For a state space, each element's zeros are the invariant zeros of its SISO
        subsystem (slycot), its poles the eigenvalues of A, and its gain is fitted at a
        point away from all roots; uncontrollable or unobservable modes of the element
        are then cancelled exactly (they are invariant zeros too).

        Parameters
        ----------
        sys : control.StateSpace or control.TransferFunction
            The system, with named signals.
        tol : float
            Exact-cancellation tolerance.

        Returns
        -------
        TransferMatrix
        """
        if not isinstance(sys, (ct.StateSpace, ct.TransferFunction)) or not sys.isctime():
            raise TransferMatrixError(
                f"expected a continuous-time StateSpace or TransferFunction, got {type(sys)}"
            )
        ins, outs = list(sys.input_labels), list(sys.output_labels)
        if isinstance(sys, ct.TransferFunction):
            rows = [[Zpk.from_coeffs(sys.num[i][j], sys.den[i][j], tol)
                     for j in range(sys.ninputs)] for i in range(sys.noutputs)]
            return cls(rows, ins, outs)
        A, B, C, D = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
        poles = np.linalg.eigvals(A) if A.size else np.zeros(0, complex)
        rows = [[_ss_element(A, B[:, [j]], C[[i], :], D[i, j], poles, tol)
                 for j in range(sys.ninputs)] for i in range(sys.noutputs)]
        return cls(rows, ins, outs)

    # ------------------------------------------------------------------ access
    @property
    def nrows(self) -> int:
        """Number of rows (outputs)."""
        return len(self.rows)

    @property
    def ncols(self) -> int:
        """Number of columns (inputs)."""
        return len(self.rows[0])

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, columns)."""
        return self.nrows, self.ncols

    def __getitem__(self, ij: tuple[int, int]) -> Zpk:
        i, j = ij
        return self.rows[i][j]

    def with_names(self, inputs: Sequence[str], outputs: Sequence[str]) -> TransferMatrix:
        """The same matrix with other signal names."""
        return TransferMatrix(self.rows, inputs, outputs)

    def permute_columns(self, order: Sequence[int]) -> TransferMatrix:
        """Columns reordered: new column k is old column ``order[k]`` (input interchange)."""
        if sorted(order) != list(range(self.ncols)):
            raise TransferMatrixError(
                f"column order must be a permutation of 0..{self.ncols - 1}, got {list(order)}"
            )
        return TransferMatrix([[r[k] for k in order] for r in self.rows],
                              [self.inputs[k] for k in order], self.outputs)

    # -------------------------------------------------------------- operations
    def __matmul__(self, other: TransferMatrix) -> TransferMatrix:
        if self.ncols != other.nrows:
            raise TransferMatrixError(f"cannot multiply {self.shape} by {other.shape}")
        rows = []
        for i in range(self.nrows):
            row = []
            for j in range(other.ncols):
                acc = Zpk.const(0.0)
                for k in range(self.ncols):
                    acc = acc + self.rows[i][k] * other.rows[k][j]
                row.append(acc)
            rows.append(row)
        return TransferMatrix(rows, other.inputs, self.outputs)

    def __add__(self, other: TransferMatrix) -> TransferMatrix:
        if self.shape != other.shape:
            raise TransferMatrixError(f"cannot add {self.shape} and {other.shape}")
        return TransferMatrix(
            [[a + b for a, b in zip(r, s, strict=True)]
             for r, s in zip(self.rows, other.rows, strict=True)],
            self.inputs, self.outputs,
        )

    def __neg__(self) -> TransferMatrix:
        return TransferMatrix([[-a for a in r] for r in self.rows], self.inputs, self.outputs)

    def scale(self, k: Zpk | float) -> TransferMatrix:
        """Every element times ``k``."""
        return TransferMatrix([[a * k for a in r] for r in self.rows], self.inputs, self.outputs)

    def _square(self, what: str) -> None:
        if self.nrows != self.ncols:
            raise TransferMatrixError(f"{what} needs a square matrix, got {self.shape}")

    def minor(self, i: int, j: int) -> TransferMatrix:
        """The matrix without row ``i`` and column ``j``."""
        return TransferMatrix(
            [[e for c, e in enumerate(r) if c != j] for rr, r in enumerate(self.rows) if rr != i]
        )

    def det(self) -> Zpk:
        """Determinant by cofactor expansion along the first row (exact rational)."""
        self._square("det")
        n = self.nrows
        if n == 1:
            return self.rows[0][0]
        acc = Zpk.const(0.0)
        for j in range(n):
            e = self.rows[0][j]
            if e.is_zero:
                continue
            term = e * self.minor(0, j).det()
            acc = acc + (term if j % 2 == 0 else -term)
        return acc

    def cofactor(self, i: int, j: int) -> Zpk:
        """Cofactor ``(-1)^(i+j) * det(minor(i, j))``."""
        self._square("cofactor")
        if self.nrows == 1:
            return Zpk.const(1.0)
        m = self.minor(i, j).det()
        return m if (i + j) % 2 == 0 else -m

    def inv(self) -> TransferMatrix:
        """The inverse ``adj(M) / |M|``; names swap (rows named by the inputs).

        Raises
        ------
        TransferMatrixError
            If the determinant is identically zero.
        """
        self._square("inverse")
        d = self.det()
        if d.is_zero:
            raise TransferMatrixError("the determinant is identically zero: no inverse exists")
        n = self.nrows
        return TransferMatrix(
            [[self.cofactor(j, i) / d for j in range(n)] for i in range(n)],
            self.outputs, self.inputs,
        )

    def to_tf(self) -> ct.TransferFunction:
        """As a MIMO python-control TransferFunction with the signal names."""
        num = [[list(e.num) if not e.is_zero else [0.0] for e in r] for r in self.rows]
        den = [[list(e.den) for e in r] for r in self.rows]
        return ct.tf(num, den, inputs=self.inputs, outputs=self.outputs)

    def is_proper(self) -> bool:
        """True when every element is proper."""
        return all(e.is_proper for r in self.rows for e in r)

    def to_dict(self) -> list[list[dict]]:
        """Rows of element dicts (see :meth:`Zpk.to_dict`)."""
        return [[e.to_dict() for e in r] for r in self.rows]

    def __repr__(self) -> str:
        body = "\n".join(
            f"  [{self.outputs[i]} / {self.inputs[j]}] {e}"
            for i, r in enumerate(self.rows) for j, e in enumerate(r)
        )
        return f"TransferMatrix {self.nrows}x{self.ncols}\n{body}"


def _ss_element(
    A: np.ndarray, b: np.ndarray, c: np.ndarray, d: float, poles: np.ndarray, tol: float
) -> Zpk:
    """The transfer function c (pI - A)^-1 b + d as a Zpk (see TransferMatrix.from_lti)."""
    n = A.shape[0]
    # identically zero?  all Markov parameters vanish
    scale = max(1.0, float(np.linalg.norm(A, 2))) if n else 1.0
    norm = max(1e-300, float(np.linalg.norm(c) * np.linalg.norm(b)))
    markov, x = [], b.copy()
    for _ in range(n):      # scaled Markov parameters c (A/scale)^k b
        markov.append(abs(float((c @ x)[0, 0])) / norm)
        x = A @ x / scale
    if d == 0 and max(markov, default=0.0) <= 1e-12:
        return Zpk.const(0.0)
    if n == 0:
        return Zpk.const(d)
    zeros = np.asarray(ct.ss(A, b, c, [[d]]).zeros(), dtype=complex)
    zeros = zeros[np.isfinite(zeros)]
    roots = np.concatenate([zeros, poles])
    s0 = complex(0.37, 1.13) * (1.0 + (np.max(np.abs(roots)) if roots.size else 0.0))
    gs0 = complex((c @ np.linalg.solve(s0 * np.eye(n) - A, b))[0, 0] + d)
    k = gs0 * np.prod(s0 - poles) / np.prod(s0 - zeros)
    return Zpk.from_roots(zeros, poles, float(np.real(k)), tol)
