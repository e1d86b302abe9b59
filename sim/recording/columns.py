"""Arrow columns for Rerun's ``send_columns``: numpy buffers wrapped without copies, each with its
row lengths and flat values for its checksum (:mod:`flightsim.recording.integrity`).

Hand-written because ``rr.Scalars.columns`` and its kin copy and re-partition their input in
Python; a recorder sends every step of a flight through these.
"""

from __future__ import annotations

import functools

import numpy as np


def ns(t: np.ndarray) -> np.ndarray:
    """Times in s to int64 nanoseconds (rounded; Rerun itself truncates floats)."""
    return np.rint(np.asarray(t, dtype=np.float64) * 1e9).astype(np.int64)


class _Arrow:
    """A ready Arrow array as a component batch (Rerun's ``ComponentBatchLike`` protocol)."""

    def __init__(self, array):
        self._array = array

    def as_arrow_array(self):
        return self._array


@functools.cache
def _arrow_types() -> dict:
    """Rerun's own Arrow types of a 3-vector, a quaternion and a line strip (read off its converters)."""
    import rerun as rr

    c = rr.components
    return {3: c.Translation3DBatch([[0.0, 0.0, 0.0]]).as_arrow_array().type,
            4: c.RotationQuatBatch([[0.0, 0.0, 0.0, 1.0]]).as_arrow_array().type,
            "strip": c.LineStrip3DBatch([[[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]]]).as_arrow_array().type}


def scalar_column(values: np.ndarray):
    """A ``Scalars`` column, one row per row of ``values``, straight from the numpy buffer, with
    its row lengths and flat values (for its checksum, :mod:`flightsim.recording.integrity`).

    ``rr.Scalars.columns`` copies and re-partitions its input in Python; this wraps the
    contiguous buffer as Arrow without a copy.
    """
    import pyarrow as pa
    import rerun as rr

    v = np.ascontiguousarray(values, dtype=np.float64)
    n = v.shape[0]
    k = v.size // n if n else 1
    flat = v.reshape(-1)
    return (rr.ComponentColumn(rr.Scalars.descriptor_scalars(), _Arrow(pa.array(flat)),
                               offsets=np.arange(0, n * k + 1, k, dtype=np.int32)),
            np.full(n, k, dtype=np.int64), flat)


def vector_column(descriptor, values: np.ndarray):
    """A column of fixed-size float32 vectors (translations, quaternions), one per row (with its
    row lengths and flat values, as :func:`scalar_column`)."""
    import pyarrow as pa
    import rerun as rr

    v = np.ascontiguousarray(values, dtype=np.float32)
    flat = v.reshape(-1)
    arr = pa.FixedSizeListArray.from_arrays(pa.array(flat), type=_arrow_types()[v.shape[1]])
    return rr.ComponentColumn(descriptor, _Arrow(arr)), np.full(v.shape[0], v.shape[1], dtype=np.int64), flat


def strips_column(strips: list[np.ndarray]):
    """A ``LineStrips3D`` column with one strip per row (with its row lengths and flat values,
    as :func:`scalar_column`)."""
    import pyarrow as pa
    import rerun as rr

    pts = np.ascontiguousarray(np.vstack(strips), dtype=np.float32)
    flat = pts.reshape(-1)
    t = _arrow_types()["strip"]
    inner = pa.FixedSizeListArray.from_arrays(pa.array(flat), type=t.value_type)
    sizes = np.array([len(s) for s in strips], dtype=np.int64)
    off = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int32)
    arr = pa.ListArray.from_arrays(pa.array(off), inner, type=t)
    return rr.ComponentColumn(rr.LineStrips3D.descriptor_strips(), _Arrow(arr)), 3 * sizes, flat


@functools.lru_cache(maxsize=512)
def series_lines(names, colors, widths):
    """A ``SeriesLines`` style, built once per process (its Arrow conversion is not free)."""
    import rerun as rr

    kw = {k: list(v) for k, v in (("names", names), ("colors", colors), ("widths", widths)) if v is not None}
    return rr.SeriesLines(**kw)
