"""Checksums of what a recording holds, written beside it and verified when it is read.

A Rerun file carries no checksum of its own: a flipped bit inside a compressed Arrow payload
can still decode, to other numbers, which a replay would then take for non-determinism. The
recorder therefore logs, for every column it sends, a CRC-32 of its times, row lengths and
values (:func:`column_checksum`), and of each property it set (:func:`property_checksum`),
under the static entity ``/integrity``: each chunk's records as one JSON text, component
``bNNNNNN``, and each property's as component ``p_<name>``. :func:`verify` recomputes
them from what the reader decoded and names the first chunk that does not match.

zlib's CRC-32 is hand-picked over a cryptographic hash: it guards against damage, not
forgery, and costs well under a millisecond per chunk.
"""

from __future__ import annotations

import json
import zlib
from collections.abc import Mapping
from typing import Any

import numpy as np
from flightsim.recording import RecordingError

#: the entity that holds the checksums (static)
ENTITY = "/integrity"


def column_checksum(t_ns: np.ndarray, lengths: np.ndarray, values: np.ndarray) -> int:
    """CRC-32 of a column's row times (int64 ns), row lengths (primitive values per row) and
    primitive values (as sent: float64 scalars, float32 vectors and strips)."""
    crc = zlib.crc32(np.ascontiguousarray(t_ns, dtype="<i8"))
    crc = zlib.crc32(np.ascontiguousarray(lengths, dtype="<i8"), crc)
    return zlib.crc32(np.ascontiguousarray(values), crc)


def _canonical(v: Any) -> list:
    items = v if isinstance(v, list | tuple) else [v]
    out = []
    for x in items:
        if isinstance(x, list | tuple):
            out.append(_canonical(x))
        elif isinstance(x, str):
            out.append(x)
        else:
            out.append(float(x).hex())
    return out


def property_checksum(value: Any) -> int:
    """CRC-32 of a ``flightsim`` property's value as sent (a string, a number, a list of them) and
    as read back (a one-element list and its element the same)."""
    return zlib.crc32(json.dumps(_canonical(value)).encode())


def verify(path, props: Mapping[str, Any], columns: Mapping[tuple[str, str], Any],
           integrity: Mapping[str, str], complete: bool = True) -> None:
    """Check a recording read back against its ``/integrity`` records.

    ``columns`` maps (entity, component) to a column with ``t_ns``, ``offsets`` and ``values``
    (:class:`flightsim.recording.replay.Column`). Every record's rows must hash to its
    checksum, every recorded row must be under a record, and every property to its own. A
    recording without records (written before them) is not checked; in one whose writer was
    killed (``complete`` False) the rows and properties sent after the last records are not.

    Raises
    ------
    RecordingError
        ``<path>: damaged: chunk N (entity component, t = a to b s) ...``, naming the first that fails.
    """
    if not integrity:
        return
    n_batches = sum(1 for k in integrity if k.startswith("b"))
    want = props.get("checksums")
    if complete and isinstance(want, int | float) and not isinstance(want, bool) and int(want) != n_batches:
        raise RecordingError(f"{path}: damaged: {n_batches} checksum records, the recording says "
                             f"{int(want)}")
    covered: dict[tuple[str, str], int] = {}
    chunk = 0
    for key in sorted(k for k in integrity if k.startswith("b")):
        try:
            records = json.loads(integrity[key])
            if not isinstance(records, list):
                raise ValueError("not a list")
        except ValueError:
            raise RecordingError(f"{path}: damaged: checksum record {key} is unreadable") from None
        for rec in records:
            chunk += 1
            try:
                entity, component, t0, t1, rows, crc = rec
                t0, t1, rows, crc = int(t0), int(t1), int(rows), int(crc)
            except (TypeError, ValueError):
                raise RecordingError(f"{path}: damaged: checksum record {key} is unreadable") from None
            where = f"chunk {chunk} ({entity} {component}, t = {t0 / 1e9:.6g} to {t1 / 1e9:.6g} s)"
            col = columns.get((entity, component))
            if col is None:
                raise RecordingError(f"{path}: damaged: {where} is missing")
            i0 = int(np.searchsorted(col.t_ns, t0, side="left"))
            i1 = int(np.searchsorted(col.t_ns, t1, side="right"))
            if i1 - i0 != rows:
                raise RecordingError(f"{path}: damaged: {where} has {i1 - i0} rows, recorded {rows}")
            off = col.offsets
            got = column_checksum(col.t_ns[i0:i1], np.diff(off[i0:i1 + 1]), col.values[off[i0]:off[i1]])
            if got != crc:
                raise RecordingError(f"{path}: damaged: {where} does not match its checksum")
            covered[(entity, component)] = covered.get((entity, component), 0) + rows
    for key, col in columns.items():
        if complete and key[0] != ENTITY and covered.get(key, 0) != col.t_ns.size:
            raise RecordingError(f"{path}: damaged: {key[0]} {key[1]} holds {col.t_ns.size} rows, its "
                                 f"checksums cover {covered.get(key, 0)}")
    sums = {k[2:]: v for k, v in integrity.items() if k.startswith("p_")}
    for name in sorted(set(props) | set(sums)):
        if name not in props or (name not in sums and complete):
            raise RecordingError(f"{path}: damaged: property {name!r} "
                                 + ("is missing" if name not in props else "has no checksum"))
        try:
            ok = name not in sums or property_checksum(props[name]) == int(sums[name])
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise RecordingError(f"{path}: damaged: property {name!r} does not match its checksum")
