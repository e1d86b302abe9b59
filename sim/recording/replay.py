"""Reading recordings back, and re-flying them bit for bit.

Reading uses the Rerun SDK's own reader (:class:`rerun.chunk.RrdReader`);
nothing here parses the file format.

:func:`replay` re-flies a recording through the re-flyer its ``replay_entry``
property names (looked up in :mod:`flightsim.recording.reflyers`, where each
producer registers its own), reads both recordings and compares every time
history (every temporal component of every entity: the flight log, the display
series, the pose and the path) bit for bit, naming the first signal and time
that differ.
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
import tempfile
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from flightsim.recording import RecordingError
from flightsim.recording import compat as rerun_compat
from flightsim.recording.integrity import ENTITY as INTEGRITY
from flightsim.recording.integrity import verify
from flightsim.recording.process import RecordingProcess
from flightsim.recording.reflyers import UnknownReflyer, reflyer
from flightsim.recording.view import TIMELINE
from flightsim.validation import check_recording_file

#: properties that hold lists (every other property value is a scalar)
LIST_PROPERTIES = ("state_names", "output_names", "input_names", "x0", "u0")
# ----------------------------------------------------------------------------------- reading
@dataclass
class Column:
    """One temporal component of one entity, every row of the recording.

    Attributes
    ----------
    t_ns : numpy.ndarray
        Row times, int64 ns on the ``time`` timeline.
    offsets : numpy.ndarray
        Row ``i`` holds ``values[offsets[i]:offsets[i + 1]]`` (length rows + 1).
    values : numpy.ndarray
        Every primitive value of every row, flattened.
    """

    t_ns: np.ndarray
    offsets: np.ndarray
    values: np.ndarray


@dataclass
class Recording:
    """A recording as read back.

    Attributes
    ----------
    path : Path
    properties : dict
        The ``flightsim`` recording properties.
    columns : dict
        ``(entity, component) -> Column`` for every temporal component.
    names : dict
        Entity -> series names (from its ``SeriesLines``).
    texts : dict
        Entity -> text of its ``TextDocument`` (``"/summary"``).
    complete : bool
        False when the file has no footer (its writer was killed, not closed).
    """

    path: Path
    properties: dict[str, Any]
    columns: dict[tuple[str, str], Column]
    names: dict[str, list[str]] = field(default_factory=dict)
    texts: dict[str, str] = field(default_factory=dict)
    complete: bool = True

    def series(self, entity: str) -> tuple[np.ndarray, np.ndarray]:
        """Times (s) and values (rows x series) of a ``Scalars`` entity."""
        key = (_entity(entity), "Scalars:scalars")
        if key not in self.columns:
            known = sorted(e for e, c in self.columns if c == "Scalars:scalars")
            raise RecordingError(f"{self.path}: no series {entity!r}; has {', '.join(known)}")
        c = self.columns[key]
        n = c.t_ns.size
        return c.t_ns / 1e9, c.values.reshape(n, -1) if n else c.values.reshape(0, 0)

    def log(self) -> dict[str, np.ndarray]:
        """The flight log's columns by name (states, ``<input>_cmd``, outputs if recorded) and ``"t"``, s."""
        out = {}
        for entity, key, suffix in (("/log/outputs", "output_names", ""), ("/log/states", "state_names", ""),
                                    ("/log/inputs", "input_names", "_cmd")):
            if (entity, "Scalars:scalars") not in self.columns:
                continue
            t, v = self.series(entity)
            out["t"] = t
            for j, n in enumerate(self.properties.get(key, [])):
                out.setdefault(n + suffix, v[:, j])
        return out


def _entity(path: str) -> str:
    return path if path.startswith("/") else "/" + path


def _flatten(arr) -> tuple[np.ndarray, np.ndarray]:
    """Row offsets and flattened primitive values of a list array (nested lists allowed)."""
    import pyarrow as pa

    n = len(arr)
    rows = np.arange(n + 1, dtype=np.int64)
    while True:
        t = arr.type
        if pa.types.is_list(t) or pa.types.is_large_list(t):
            off = arr.offsets.to_numpy().astype(np.int64)
            rows = off[rows]
            arr = arr.values
        elif pa.types.is_fixed_size_list(t):
            s = t.list_size
            rows = (rows + arr.offset) * s
            arr = arr.values
        else:
            break
    if pa.types.is_floating(arr.type) or pa.types.is_integer(arr.type) or pa.types.is_boolean(arr.type):
        vals = arr.to_numpy(zero_copy_only=False)
    else:
        vals = np.array([json.dumps(v, default=str) for v in arr.to_pylist()], dtype=object)
    return rows - rows[0], vals[rows[0]:rows[-1]]


def _unwrap(key: str, v):
    v = v[0] if isinstance(v, list) and len(v) == 1 and isinstance(v[0], list) else v
    if key in LIST_PROPERTIES:
        return list(v) if isinstance(v, list) else [v]
    return v[0] if isinstance(v, list) and len(v) == 1 else v


def open_recordings(path: str | Path) -> list[Recording]:
    """Read every flightsim recording in a file (a merged file holds several) with the Rerun SDK.

    Raises
    ------
    RecordingError
        The file is missing, truncated, not a Rerun file, or holds no flightsim recording.
    """
    from rerun.chunk import RrdReader

    path = Path(path)
    check_recording_file(path, RecordingError)  # there, bounded, Rerun's, whole (or one line)
    with warnings.catch_warnings(record=True) as caught, _rust_stderr() as panicked:
        warnings.simplefilter("always")
        try:
            reader = RrdReader(path)
            stores = reader.recordings()
            if not stores:
                raise RecordingError(f"{path}: a Rerun file without any recording in it")
            streams = [list(reader.stream(store=s)) for s in stores]
        except RecordingError:
            raise
        except (RuntimeError, ValueError, OSError) as exc:
            other = rerun_compat.version_mismatch(path)
            if other is not None:
                raise RecordingError(other) from None
            raise RecordingError(f"{path}: damaged: a Rerun recording its reader cannot read "
                                 f"({' '.join(str(exc).split())})") from None
        except BaseException as exc:  # the reader's Rust code panicked (pyo3's PanicException)
            if type(exc).__name__ != "PanicException":
                raise
            panicked.append(exc)
            raise RecordingError(f"{path}: damaged: the Rerun reader failed on it "
                                 f"({' '.join(str(exc).split())})") from None
    complete = not any("no footer" in str(w.message) for w in caught)
    recs = [_read_store(path, chunks, complete) for chunks in streams]
    recs = [r for r in recs if r is not None]
    if not recs and not complete:
        raise RecordingError(f"{path}: damaged or cut short: a Rerun recording without its end, and no "
                             "flightsim properties in what is there")
    if not recs:
        raise RecordingError(f"{path}: a Rerun recording, but not a flightsim one (no flightsim properties)")
    return recs


@contextlib.contextmanager
def _rust_stderr():
    """Hold what the reader's Rust code writes to stderr (a panic's message and backtrace): it
    goes out after the read, unless the read panicked (the error then says it in one line)."""
    panicked: list[BaseException] = []
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):  # no file descriptor 2 to hold
        yield panicked
        return
    with tempfile.TemporaryFile() as held:
        os.dup2(held.fileno(), 2)
        try:
            yield panicked
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            if not panicked:
                held.seek(0)
                text = held.read()
                if text:
                    sys.stderr.write(text.decode(errors="replace"))


def open_recordings_apart(path: str | Path) -> list[Recording]:
    """:func:`open_recordings` in a recording process of its own (:mod:`flightsim.recording.process`):
    some damage makes the Rerun reader abort the process that reads it, past any handler.

    Raises
    ------
    RecordingError
        As :func:`open_recordings`, and ``damaged`` when the reader took its process down.
    """
    try:
        proc = RecordingProcess()
    except OSError:  # no second process: read here
        return open_recordings(path)
    try:
        return proc.call(open_recordings, str(path))
    except RecordingError as exc:
        if proc.alive:  # it raised: its own message
            raise RecordingError(str(exc).removeprefix("RecordingError: ")) from None
        raise RecordingError(f"{path}: damaged: the Rerun reader crashed on it") from None
    finally:
        if proc.alive:
            proc.close()
        else:
            proc.kill()


def open_recording(path: str | Path) -> Recording:
    """Read a flightsim recording (the first, when the file holds several) with the Rerun SDK's reader.

    Raises
    ------
    RecordingError
        The file is missing, truncated, not a Rerun recording, or not a flightsim one.
    """
    return open_recordings(path)[0]


def _read_store(path: Path, chunks, complete: bool) -> Recording | None:
    import pyarrow as pa

    parts: dict[tuple[str, str], list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = {}
    props: dict[str, Any] = {}
    names: dict[str, list[str]] = {}
    texts: dict[str, str] = {}
    static = []
    for ch in chunks:
        rb = ch.to_record_batch()
        ent = ch.entity_path
        cols = [c for c in rb.schema.names if not c.startswith("rerun.controls")]
        if ch.is_static:
            # static data: the last write wins; row ids (TUIDs) order the writes
            static.append((max(rb.column(0).to_pylist()), ent, cols, rb.to_pydict()))
            continue
        if TIMELINE not in cols:
            continue
        t_ns = rb.column(TIMELINE).cast(pa.int64()).to_numpy()
        for c in cols:
            if c == TIMELINE or rb.schema.field(c).metadata.get(b"rerun:kind") == b"index":
                continue
            off, vals = _flatten(rb.column(c))
            parts.setdefault((ent, c), []).append((t_ns, off, vals))
    integrity: dict[str, str] = {}
    for _row, ent, cols, d in sorted(static, key=lambda s: s[0]):
        if ent == INTEGRITY:  # rows merged by the batcher: each component where it is set
            for k in cols:
                for v in d[k]:
                    if v is not None:
                        integrity[k] = v[0] if isinstance(v, list) and v else v
            continue
        if ent == "/__properties/flightsim":
            props.update({k: _unwrap(k, d[k][-1]) for k in cols})
        if "SeriesLines:names" in d:
            names[ent] = list(d["SeriesLines:names"][-1])
        if "TextDocument:text" in d:
            texts[ent] = d["TextDocument:text"][-1][0]
    if "format" not in props:
        return None
    columns = {}
    for key, pieces in parts.items():
        pieces.sort(key=lambda p: p[0][0] if p[0].size else 0)
        t = np.concatenate([p[0] for p in pieces])
        base = np.cumsum([0] + [p[1][-1] for p in pieces[:-1]])
        off = np.concatenate([pieces[0][1][:1]] + [p[1][1:] + b for p, b in zip(pieces, base, strict=True)])
        columns[key] = Column(t, off, np.concatenate([p[2] for p in pieces]))
    verify(path, props, columns, integrity, complete)
    return Recording(path, props, columns, names, texts, complete)


def blueprint_views(path: str | Path) -> list[tuple[str, str]]:
    """(kind, name) of every view in a recording's default blueprint (``"TimeSeries"``, ``"3D"``, ...)."""
    from rerun.chunk import RrdReader

    reader = RrdReader(path)
    out = []
    for store in reader.blueprints():
        for ch in reader.stream(store=store):
            rb = ch.to_record_batch()
            if "ViewBlueprint:class_identifier" in rb.schema.names:
                kind = rb.column("ViewBlueprint:class_identifier").to_pylist()[-1][0]
                name = rb.column("ViewBlueprint:display_name").to_pylist()[-1][0] if (
                    "ViewBlueprint:display_name" in rb.schema.names) else ""
                out.append((kind, name))
    return sorted(out)


# ----------------------------------------------------------------------------------- comparing
@dataclass
class Difference:
    """Where two recordings first differ.

    Attributes
    ----------
    signal : str
        The first signal that differs (a flight-log column where it is one).
    entity, component : str
    t : float or None
        Time of the first differing row, s (None when a whole signal is missing).
    recorded, reflown : object
        The two values there (None where a row or signal is missing).
    """

    signal: str
    entity: str
    component: str
    t: float | None
    recorded: Any
    reflown: Any

    def __str__(self) -> str:
        at = "" if self.t is None else f" at t = {self.t:.9g} s"
        return f"{self.signal}{at}: recorded {self.recorded!r}, re-flown {self.reflown!r}"


def _signal_name(rec: Recording, entity: str, component: str, j: int | None) -> str:
    prop = {"/log/states": "state_names", "/log/outputs": "output_names", "/log/inputs": "input_names"}
    names = rec.properties.get(prop[entity], []) if entity in prop else rec.names.get(entity, [])
    if j is not None and j < len(names):
        return f"{names[j]}{'_cmd' if entity == '/log/inputs' else ''}" + (
            "" if entity in prop else f" ({entity})")
    return f"{entity} {component}" + ("" if j is None else f"[{j}]")


def _first_row_difference(a: Column, b: Column) -> tuple[int, int | None] | None:
    """(row, instance) of the first difference of two columns, or None when identical."""
    n = min(a.t_ns.size, b.t_ns.size)
    bad = np.flatnonzero(a.t_ns[:n] != b.t_ns[:n])
    first = int(bad[0]) if bad.size else n
    la, lb = np.diff(a.offsets[: first + 1]), np.diff(b.offsets[: first + 1])
    bad = np.flatnonzero(la != lb)
    if bad.size:
        first = int(bad[0])
    m = int(a.offsets[first])
    va, vb = a.values[:m], b.values[:m]
    if va.dtype != vb.dtype:
        return 0, None
    if va.dtype == object:
        neq = np.flatnonzero(va != vb)
    else:
        neq = np.flatnonzero(va.view(f"u{va.itemsize}") != vb.view(f"u{vb.itemsize}"))
    if neq.size:
        row = int(np.searchsorted(a.offsets, neq[0], side="right") - 1)
        return row, int(neq[0] - a.offsets[row])
    if first < n or a.t_ns.size != b.t_ns.size:
        return first, None
    return None


def compare_recordings(recorded: Recording, reflown: Recording,
                       upto_ns: int | None = None) -> Difference | None:
    """The earliest difference between two recordings' time histories, or None if bit-identical.

    Every temporal component of every entity is compared (times and values,
    bit for bit); among differences at the same time a flight-log column is
    named first. ``upto_ns`` limits the comparison to rows up to that time
    (the replay of an interrupted flight).
    """
    found = []
    for key in sorted(set(recorded.columns) | set(reflown.columns)):
        ent, comp = key
        a, b = recorded.columns.get(key), reflown.columns.get(key)
        if a is None or b is None:
            found.append((-1, 0, Difference(_signal_name(recorded, ent, comp, None), ent, comp, None,
                                            None if a is None else "present",
                                            None if b is None else "present")))
            continue
        if upto_ns is not None:  # what is shown ends with the flight's last row (which a re-flight
            sparse = not ent.startswith("/log/")  # going on past it need not show): compared before it
            a, b = _upto(a, upto_ns - sparse), _upto(b, upto_ns - sparse)
        d = _first_row_difference(a, b)
        if d is None:
            continue
        row, j = d
        t_ns = a.t_ns[row] if row < a.t_ns.size else b.t_ns[row]

        def value(c, row=row, j=j):
            if row >= c.t_ns.size:
                return None
            v = c.values[c.offsets[row]:c.offsets[row + 1]]
            if j is None or j >= v.size:
                return v.tolist()
            return v[j].item() if hasattr(v[j], "item") else v[j]

        diff = Difference(_signal_name(recorded, ent, comp, j), ent, comp, t_ns / 1e9, value(a), value(b))
        found.append((int(t_ns), 0 if ent.startswith("/log/") else 1, diff))
    if not found:
        return None
    return min(found, key=lambda f: (f[0], f[1], f[2].entity))[2]


def _upto(c: Column, upto_ns: int) -> Column:
    k = int(np.searchsorted(c.t_ns, upto_ns, side="right"))
    return Column(c.t_ns[:k], c.offsets[: k + 1], c.values[: c.offsets[k]])


# ----------------------------------------------------------------------------------- replay
@dataclass
class ReplayResult:
    """What :func:`replay` found.

    Attributes
    ----------
    identical : bool
        Every compared time history is bit-for-bit identical.
    difference : Difference or None
        The first difference.
    signals, rows : int
        Temporal components compared, and rows of the flight log.
    aircraft_changed : bool
        The aircraft file's SHA-256 differs from the recorded one.
    prefix_only : bool
        The recorded flight ended early (interrupted); only its span was compared.
    reflown_path : Path or None
        Where the re-flown recording was kept, if asked.
    recordings : int
        Recordings (flights) in the file, all compared.
    """

    identical: bool
    difference: Difference | None
    signals: int
    rows: int
    aircraft_changed: bool
    prefix_only: bool
    reflown_path: Path | None = None
    recordings: int = 1

    def to_dict(self) -> dict:
        """Plain data."""
        d = self.difference
        return {"identical": self.identical, "signals": self.signals, "rows": self.rows,
                "recordings": self.recordings,
                "aircraft_changed": self.aircraft_changed, "prefix_only": self.prefix_only,
                "reflown_path": None if self.reflown_path is None else str(self.reflown_path),
                "difference": None if d is None else {"signal": d.signal, "entity": d.entity,
                                                      "component": d.component, "t": d.t,
                                                      "recorded": d.recorded, "reflown": d.reflown}}


def _reflyer(entry: str):
    try:
        return reflyer(entry)
    except UnknownReflyer as exc:
        raise RecordingError(str(exc)) from None


def replay(path: str | Path, keep: str | Path | None = None,
           allow_scripts: Sequence[str | Path] = ()) -> ReplayResult:
    """Re-fly a recorded flight from its properties and compare it bit for bit.

    A file holding several recordings (the flights of one scenario) is re-flown
    once per distinct ``replay_entry`` and arguments; recordings are matched by
    their ``flight`` property (else by order) and all compared.

    Parameters
    ----------
    path : str or Path
        The recording.
    keep : str or Path, optional
        Keep the re-flown recording there (else it goes to a temporary file).
    allow_scripts : sequence of paths, optional
        Scenario scripts the user allows the re-flight to run (``--allow-script``). A script the
        recording names runs only when it is one of these; nothing else it names ever runs.

    Raises
    ------
    RecordingError
        The recording cannot be read or does not say how to re-fly it.
    """
    allowed = frozenset(Path(p).resolve() for p in allow_scripts)
    recs = open_recordings_apart(path)  # a file from anywhere: read where a crash cannot take us down
    groups: dict[tuple[str, str], list[Recording]] = {}
    for rec in recs:
        if "replay_entry" not in rec.properties:
            raise RecordingError(f"{path}: the recording does not say how to re-fly it (no replay_entry)")
        key = (rec.properties["replay_entry"], str(rec.properties.get("args", "")))
        if not isinstance(key[0], str):
            raise RecordingError(f"{path}: property replay_entry: expected a re-flyer name, found "
                                 f"{type(key[0]).__name__}")
        groups.setdefault(key, []).append(rec)
    diffs, prefix, changed = [], False, False
    with tempfile.TemporaryDirectory() as tmp:
        for g, ((entry, _args), olds) in enumerate(groups.items()):
            out = Path(keep) if keep is not None and len(groups) == 1 else Path(tmp) / f"reflown-{g}.rrd"
            _reflyer(entry)(olds[0].properties, out, allowed)
            news = open_recordings(out)
            by_label = {str(r.properties.get("flight", k)): r for k, r in enumerate(news)}
            for k, old in enumerate(olds):
                new = by_label.get(str(old.properties.get("flight", k)))
                if new is None:
                    raise RecordingError(f"{path}: the re-flight has no flight "
                                         f"{old.properties.get('flight', k)!r}")
                # the file the re-flight flew against the one recorded (the recorded path may be gone:
                # a re-flight by aircraft name, another install)
                sha = old.properties.get("aircraft_sha256")
                changed |= bool(sha) and new.properties.get("aircraft_sha256") != sha
                upto = _recorded_span(old)
                prefix |= upto is not None
                d = compare_recordings(old, new, upto_ns=upto)
                if d is not None:
                    if len(recs) > 1:
                        d.signal = f"{d.signal} [flight {old.properties.get('flight', k)!r}]"
                    diffs.append(d)
    first = min(diffs, key=lambda d: (d.t is not None, d.t or 0.0), default=None)
    rows = sum(int(r.columns[("/log/states", "Scalars:scalars")].t_ns.size) for r in recs
               if ("/log/states", "Scalars:scalars") in r.columns)
    return ReplayResult(first is None, first, sum(len(r.columns) for r in recs), rows, changed, prefix,
                        Path(keep) if keep is not None and len(groups) == 1 else None, len(recs))


def _recorded_span(rec: Recording) -> int | None:
    """The last recorded time (ns) of a flight that ended early (interrupted), else None."""
    status = str(rec.properties.get("status", ""))
    key = ("/log/states", "Scalars:scalars")
    if status.startswith(("interrupted", "stopped by", "flying")) and key in rec.columns:
        return int(rec.columns[key].t_ns[-1])
    return None
