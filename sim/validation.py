"""One validation layer for flightsim's input files: aircraft TOML, plant TOML/JSON, DAVE-ML,
CSV inputs (:func:`read_csv_table`) and recordings (:func:`check_recording_file`).

Every loader reads its file through :func:`read_text` and :func:`parse_toml` /
:func:`parse_json` (size cap, encoding, nesting depth), and checks what it takes from the
parsed data with :func:`number`, :func:`number_array` and :func:`in_range` (types before
use, finite values, physical ranges). The checks raise the loader's own error type (given as
``error``), with one line that names the file, the key, what was expected and what was found::

    f86.toml: key 'mass.mass.value': expected a mass in [0.01, 1e+06] slug, found 1e-300

Why hand code and not a schema library (pydantic, msgspec, jsonschema): the aircraft format
is already a hand-written schema in :mod:`flightsim.core.model` (one reader per table, messages
with the file's dotted keys), and what it lacked were the checks a schema library does not
do either: unit *kinds* against each key's dimension, physical ranges in internal units,
and fields that must agree with each other. A library would have added a dependency and a
second description of the same format without removing any of that code.

Limits (documented in ``aircraft/README.md``):

* files: at most :data:`MAX_TEXT_BYTES` (TOML, JSON), :data:`MAX_XML_BYTES` (DAVE-ML),
  :data:`MAX_CSV_BYTES` (CSV) or :data:`MAX_RRD_BYTES` (recordings); text is UTF-8 without
  NUL bytes;
* nesting: tables and arrays at most :data:`MAX_DEPTH` deep, XML elements at most
  :data:`MAX_XML_DEPTH` deep;
* numbers: finite, never a bool; integers beyond a float's range are refused;
  :data:`RANGES` gives the physical range of each quantity, in internal units.
"""

from __future__ import annotations

import difflib
import json
import math
import tomllib
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import numpy as np

#: the largest TOML or JSON input file, bytes (the largest shipped one is 19 kB)
MAX_TEXT_BYTES = 4 * 2**20
#: the largest DAVE-ML file, bytes (NASA's F16_aero.dml is 175 kB)
MAX_XML_BYTES = 16 * 2**20
#: deepest nesting of tables and arrays (an aircraft file needs 5)
MAX_DEPTH = 32
#: deepest nesting of XML elements (NASA's F-16 files need 12)
MAX_XML_DEPTH = 100
#: the largest magnitude of any number in a file; beyond it sums and squares overflow
MAX_MAGNITUDE = 1e100
#: the shortest lag (time constant) that is not 0: shorter ones make the equations stiff
MIN_LAG_S = 1e-4

Error = Callable[[str], Exception]

#: rad per deg (the one definition, on the base floor; flightsim.core.units takes it from here)
DEG = math.pi / 180.0

#: physical range of a quantity by kind of key, in internal units (ft, slug, s, rad, lbf):
#: (low, high, unit to print in, factor from internal to that unit)
RANGES: dict[str, tuple[float, float, str, float]] = {
    "mass": (0.01, 1e6, "slug", 1.0),                 # 0.15 kg .. 14,600 t
    "moment of inertia": (1e-6, 1e10, "slug*ft^2", 1.0),
    "product of inertia": (-1e10, 1e10, "slug*ft^2", 1.0),
    "position": (-1e4, 1e4, "ft", 1.0),
    "area": (1e-4, 1e5, "ft^2", 1.0),                 # the A380's wing is 9,100 ft^2
    "length": (1e-3, 1e4, "ft", 1.0),
    "surface deflection": (-180 * DEG, 180 * DEG, "deg", 1 / DEG),
    "throttle": (-1.0, 2.0, "1", 1.0),                # 0..1 is idle..full; reverse, reheat
    "thrust": (0.0, 1e7, "lbf", 1.0),                 # the Saturn V's first stage: 7.6e6 lbf
    "idle thrust": (-1e7, 1e7, "lbf", 1.0),           # net: negative where ram drag wins
    "time constant": (0.0, 100.0, "s", 1.0),         # 0: no lag; else at least MIN_LAG_S
    "actuator time constant": (1e-4, 100.0, "s", 1.0),
    "natural frequency": (1e-3, 1e5, "rad/s", 1.0),
    "damping ratio": (1e-3, 100.0, "1", 1.0),
    "rate limit": (1e-6, 1e5, "per s", 1.0),
    "derivative": (-1e6, 1e6, "", 1.0),               # aerodynamic coefficients and slopes
    "exponent": (-10.0, 10.0, "1", 1.0),
    "angle of attack": (-90 * DEG, 90 * DEG, "deg", 1 / DEG),
    "sideslip": (0.01 * DEG, 90 * DEG, "deg", 1 / DEG),
    "flight-path angle": (-90 * DEG, 90 * DEG, "deg", 1 / DEG),
    "angle": (-360 * DEG, 360 * DEG, "deg", 1 / DEG),
    "speed": (0.0, 1e5, "ft/s", 1.0),                 # orbital speed is 26,000 ft/s
    "airspeed": (1e-3, 1e5, "ft/s", 1.0),             # a flight condition's: above 0
    "altitude": (-1e4, 1e7, "ft", 1.0),
    "mach": (0.0, 100.0, "1", 1.0),
    "pressure": (0.0, 1e7, "psf", 1.0),
    "force": (-1e8, 1e8, "lbf", 1.0),
    "time": (0.0, 1e6, "s", 1.0),
    "sensor noise": (0.0, 1e6, "", 1.0),
    "bias": (-1e6, 1e6, "", 1.0),
    "value": (-MAX_MAGNITUDE, MAX_MAGNITUDE, "", 1.0),
}


def one_line(text: str) -> str:
    """``text`` with its line breaks and runs of blanks folded into single spaces."""
    return " ".join(str(text).split())


def describe(value: Any) -> str:
    """A short, one-line description of a parsed value, for "found ..." in messages."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        if abs(value) > 10**15:
            return f"an integer of {len(str(abs(value)))} digits"
        return str(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, dict):
        return "a table" if value else "an empty table"
    if isinstance(value, list):
        return f"a list of {len(value)}" if value else "an empty list"
    if isinstance(value, str):
        r = repr(value)
        return f"the string {r if len(r) <= 40 else r[:37] + '...'}"
    return type(value).__name__


def fail(error: Error, file: str, key: str, expected: str, found: Any = ...) -> Exception:
    """The error ``FILE: key 'KEY': expected EXPECTED[, found FOUND]`` as one line."""
    tail = "" if found is ... else f", found {found if isinstance(found, _Found) else describe(found)}"
    return error(one_line(f"{file}: key '{key}': expected {expected}{tail}"))


class _Found(str):
    """A "found" text already worded (not a value to describe)."""


def found(text: str) -> _Found:
    """Mark ``text`` as the "found" part of a message, as written."""
    return _Found(text)


# ----------------------------------------------------------------------------- files


def read_bytes(path: str | Path, error: Error, what: str, max_bytes: int) -> bytes:
    """The bytes of a file of at most ``max_bytes``; ``error`` when missing or too big."""
    p = Path(path)
    try:
        if not p.is_file():
            raise error(f"{p}: no such {what} file")
        size = p.stat().st_size
        if size > max_bytes:
            raise error(f"{p}: {size} bytes; expected a {what} file of at most {max_bytes} bytes")
        with p.open("rb") as f:
            raw = f.read(max_bytes + 1)
    except OSError as exc:
        raise error(f"{p}: cannot read the {what} file ({exc.strerror or exc})") from None
    if len(raw) > max_bytes:
        raise error(f"{p}: expected a {what} file of at most {max_bytes} bytes")
    return raw


def read_text(path: str | Path, error: Error, what: str = "TOML",
              max_bytes: int = MAX_TEXT_BYTES) -> str:
    """A text file's content, checked: size, no NUL byte, UTF-8 (a BOM is dropped).

    Raises ``error("FILE: not a text TOML file (...)")`` for binary or non-UTF-8 input.
    """
    raw = read_bytes(path, error, what, max_bytes)
    nul = raw.find(b"\x00")
    if nul >= 0:
        raise error(f"{path}: not a text {what} file (a NUL byte at offset {nul}); expected "
                    "UTF-8 text")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not a text {what} file (byte {raw[exc.start]:#04x} at offset "
                    f"{exc.start} is not UTF-8); expected UTF-8 text") from None
    return text[1:] if text.startswith("\ufeff") else text


def parse_toml(text: str, file: str, error: Error) -> dict:
    """Parse TOML text; syntax errors, too-deep nesting and oversized numbers are ``error``."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{file}: not valid TOML ({one_line(exc)})") from None
    except RecursionError:
        raise error(f"{file}: not a usable TOML file: arrays or tables nested deeper than "
                    f"{MAX_DEPTH}") from None
    except (ValueError, OverflowError) as exc:  # a number tomllib cannot convert
        raise error(f"{file}: not valid TOML ({one_line(exc)[:200]})") from None
    check_depth(data, file, error)
    return data


def parse_json(text: str, file: str, error: Error) -> Any:
    """Parse JSON text (NaN and Infinity refused); errors as :func:`parse_toml`."""
    def constant(name: str) -> Any:
        raise ValueError(f"{name} is not a JSON number")

    try:
        data = json.loads(text, parse_constant=constant)
    except RecursionError:
        raise error(f"{file}: not a usable JSON file: arrays or objects nested deeper than "
                    f"{MAX_DEPTH}") from None
    except ValueError as exc:  # JSONDecodeError, a NaN constant, an int of too many digits
        raise error(f"{file}: not valid JSON ({one_line(exc)[:200]})") from None
    check_depth(data, file, error)
    return data


def check_depth(data: Any, file: str, error: Error, limit: int = MAX_DEPTH) -> None:
    """``error`` when lists and tables nest deeper than ``limit`` (checked without recursion)."""
    stack = [(data, 0)]
    while stack:
        node, depth = stack.pop()
        if depth > limit:
            raise error(f"{file}: arrays or tables nested deeper than {limit}; expected at most "
                        f"{limit} levels")
        if isinstance(node, dict):
            stack.extend((v, depth + 1) for v in node.values())
        elif isinstance(node, list):
            stack.extend((v, depth + 1) for v in node)


# ----------------------------------------------------------------------------- values


def is_number(x: Any) -> bool:
    """An int or float that is not a bool."""
    return isinstance(x, int | float) and not isinstance(x, bool)


def number(raw: Any, file: str, key: str, error: Error, what: str = "a number") -> float:
    """``raw`` as a finite float of magnitude at most :data:`MAX_MAGNITUDE`."""
    if not is_number(raw):
        raise fail(error, file, key, what, raw)
    try:
        x = float(raw)
    except OverflowError:
        raise fail(error, file, key, f"{what} of magnitude at most {MAX_MAGNITUDE:g}", raw) from None
    if not math.isfinite(x):
        raise fail(error, file, key, f"a finite {what.removeprefix('a ')}", raw)
    if abs(x) > MAX_MAGNITUDE:
        raise fail(error, file, key, f"{what} of magnitude at most {MAX_MAGNITUDE:g}", raw)
    return x


def number_array(raw: Any, file: str, key: str, error: Error, ndim: int,
                 shape: tuple[int | None, ...] | None = None) -> np.ndarray:
    """``raw`` as an ``ndim``-dimensional array of finite numbers (rows of equal length).

    ``shape`` (optional) fixes some sizes (``None`` leaves one free). Every element is
    checked with :func:`number` before numpy sees it, so a bool, a string, a table or a
    ragged row is an error naming its index (``key[2][0]``).
    """
    def walk(x: Any, dim: int, where: str) -> Any:
        if dim == ndim:
            return number(x, file, where, error)
        if not isinstance(x, list):
            want = "a list of numbers" if dim == ndim - 1 else "a list of rows of numbers"
            raise fail(error, file, where, want, x)
        return [walk(v, dim + 1, f"{where}[{i}]") for i, v in enumerate(x)]

    vals = walk(raw, 0, key)
    # rectangular: every row as long as the first
    sizes: list[int] = []
    level = [vals]
    for d in range(ndim):
        lens = {len(v) for v in level}
        if len(lens) > 1:
            raise fail(error, file, key, "rows of equal length", found(f"lengths {sorted(lens)}"))
        sizes.append(lens.pop() if lens else 0)
        if d + 1 < ndim:
            level = [w for v in level for w in v]
    if shape is not None:
        for d, (have, want) in enumerate(zip(sizes, shape, strict=True)):
            if want is not None and have != want:
                what = "numbers" if ndim == 1 else ("rows" if d == 0 else "columns")
                raise fail(error, file, key, f"{want} {what}", found(f"{have}"))
    import numpy as np  # (lazy: the command line's option checks import this module before numpy)

    return np.array(vals, dtype=float).reshape(sizes)


def in_range(x: float, kind: str, file: str, key: str, error: Error,
             low: float | None = None, high: float | None = None,
             open_low: bool = False) -> float:
    """``x`` (internal units), checked against ``RANGES[kind]`` (or the bounds given)."""
    lo, hi, unit, f = RANGES[kind]
    lo = lo if low is None else low
    hi = hi if high is None else high
    if not (lo < x if open_low else lo <= x) or not x <= hi:
        u = f" {unit}" if unit else ""
        lo_b = "(" if open_low else "["
        what = f"positive {kind}" if lo > 0 or (open_low and lo == 0) else kind
        raise fail(error, file, key, f"a {what} in {lo_b}{lo * f:.6g}, {hi * f:.6g}]{u}",
                   found(f"{x * f:.6g}{u}"))
    return x


def in_range_all(values: Iterable[float], kind: str, file: str, key: str, error: Error) -> None:
    """:func:`in_range` for each element (the first one out names its index)."""
    import numpy as np

    for i, v in enumerate(np.ravel(np.asarray(list(values) if not isinstance(values, np.ndarray)
                                               else values, dtype=float))):
        in_range(float(v), kind, file, f"{key}[{i}]" if np.ndim(values) else key, error)


def text(raw: Any, file: str, key: str, error: Error, what: str = "a string") -> str:
    """``raw`` as a non-empty string."""
    if not isinstance(raw, str) or not raw.strip():
        raise fail(error, file, key, what, raw)
    return raw


def choice(raw: Any, options: Iterable[str], file: str, key: str, error: Error) -> str:
    """``raw``, one of ``options`` (strings only: a list or table is refused before lookup)."""
    opts = list(options)
    if not isinstance(raw, str) or raw not in opts:
        raise fail(error, file, key, f"one of {', '.join(opts)}{did_you_mean(raw, opts)}", raw)
    return raw


def did_you_mean(word: Any, options: Iterable[str]) -> str:
    """``" (did you mean 'x'?)"`` for the closest option, or ``""``."""
    if not isinstance(word, str):
        return ""
    close = difflib.get_close_matches(word, list(options), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


# ------------------------------------------------------------------------------ CSV tables
#: the largest CSV flight log read, bytes (a 60 s flight at 120 Hz is 1.5 MB)
MAX_CSV_BYTES = 512 * 2**20


def _cell(text: str) -> str:
    """A CSV cell as a message shows it: quoted, at most 24 characters."""
    return repr(text if len(text) <= 24 else text[:21] + "...")


def read_csv_table(path: str | Path, error: Error, first_columns: Mapping[str, str],
                   max_bytes: int = MAX_CSV_BYTES) -> tuple[list[str], np.ndarray]:
    """A CSV file of numbers under one header line, checked: size and encoding
    (:func:`read_text`), a first column among ``first_columns`` (column name -> the kind of file
    it starts; otherwise the first line is not shown: the file may be anything), unique column
    names, the same number of values on every line, every value a finite number, and the first
    column (time) increasing.

    Returns the header's names (stripped) and the values, one row per data line. Every error
    names the file, the line and the column, what was expected and what was found.
    """
    import csv  # lazy: the parser needs neither csv nor numpy
    import io

    import numpy as np

    text = read_text(path, error, "CSV", max_bytes)
    try:
        rows = list(csv.reader(io.StringIO(text, newline="")))
    except csv.Error as exc:
        raise error(f"{path}: not a readable CSV file ({exc})") from None
    if not rows or not rows[0]:
        raise error(f"{path}: line 1: expected a header line of column names, found an empty line")
    head = [h.strip() for h in rows[0]]
    if head[0] not in first_columns:
        kinds = " or ".join(f"{kind} (first column {col!r})" for col, kind in first_columns.items())
        raise error(f"{path}: line 1: expected {kinds}, found a first line that is neither (not shown)")
    seen: dict[str, int] = {}
    for j, h in enumerate(head, start=1):
        if not h:
            raise error(f"{path}: line 1, column {j}: expected a column name, found an empty one")
        if h in seen:
            raise error(f"{path}: line 1, column {j}: expected unique column names, found {h!r} "
                        f"again (column {seen[h]})")
        seen[h] = j
    data = np.empty((len(rows) - 1, len(head)))
    n = 0
    for i, r in enumerate(rows[1:], start=2):
        if not r:
            continue
        if len(r) != len(head):
            raise error(f"{path}: line {i}: expected {len(head)} values (one per column), found {len(r)}")
        for j, v in enumerate(r):
            try:
                x = float(v)
            except ValueError:
                raise error(f"{path}: line {i}, column {head[j]!r}: expected a number, found "
                            f"{_cell(v.strip())}") from None
            if not math.isfinite(x):
                raise error(f"{path}: line {i}, column {head[j]!r}: expected a finite number, found {x}")
            data[n, j] = x
        if n and not data[n, 0] > data[n - 1, 0]:
            raise error(f"{path}: line {i}, column {head[0]!r}: expected a time after the previous "
                        f"line's {data[n - 1, 0]:.9g}, found {data[n, 0]:.9g}")
        n += 1
    if n < 2:
        raise error(f"{path}: expected a header and at least two lines of data, found {n}")
    return head, data[:n]


# ------------------------------------------------------------------------------ recordings
#: the largest recording read, bytes (reading holds all of it in memory)
MAX_RRD_BYTES = 4 * 2**30
#: an .rrd stream: a 12-byte header (the magic, the writer's version, options), then messages,
#: each a 16-byte header (kind and length, little-endian u64) and its payload; kind 0 ends the
#: stream, and its payload (the manifest) may be followed by a 32-byte trailer with ``RRF2FOOT``
RRD_MAGIC = b"RRF2"
_RRD_KINDS = (0, 1, 2, 3)
_RRD_TRAILER = 32


def check_recording_file(path: str | Path, error: Error, max_bytes: int = MAX_RRD_BYTES) -> None:
    """A recording file, checked before the Rerun reader sees it: there, at most ``max_bytes``,
    a Rerun file (its header), and whole (its message framing, :func:`rrd_framing_problem`).
    A foreign file (not Rerun's) and a damaged one (Rerun's, cut or garbled) get different lines."""
    p = Path(path)
    try:
        if not p.is_file():
            raise error(f"{p}: no such recording file" if not p.exists() else
                        f"{p}: expected a recording file, found a folder or a device")
        size = p.stat().st_size
        with p.open("rb") as f:
            head = f.read(4)
    except OSError as exc:
        raise error(f"{p}: cannot read the recording ({exc.strerror or exc})") from None
    if size > max_bytes:
        raise error(f"{p}: {size} bytes; expected a recording of at most {max_bytes} bytes")
    if size == 0:
        raise error(f"{p}: expected a Rerun recording (.rrd), found an empty file")
    if head != RRD_MAGIC:
        older = head[:3] == b"RRF" and head[3:4] in (b"0", b"1")
        raise error(f"{p}: expected a Rerun recording (.rrd, starting {RRD_MAGIC.decode()}), found "
                    + (f"one in an older Rerun format ({head.decode()})" if older else
                       "a file of another kind (not a recording)"))
    problem = rrd_framing_problem(p)
    if problem is not None:
        raise error(f"{p}: damaged: a Rerun recording, but {problem}")


def rrd_framing_problem(path: str | Path) -> str | None:
    """What is wrong with an ``.rrd`` file's message framing, or None when every message is whole.

    Rerun's own reader skips an incomplete last message with a log line and reads what comes
    before; a damaged file must be reported as damaged, naming the message, before anything
    compares its contents. A file that ends on a message boundary without an end marker (a
    writer that was killed) is whole as far as it goes: None.
    """
    import struct

    data = Path(path).read_bytes()
    off, k, size = 0, 0, len(data)
    while off < size:
        if data[off:off + 4] != RRD_MAGIC or size - off < 12:
            return f"byte {off}: expected an RRF2 stream header, found {data[off:off + 4]!r}"
        off += 12
        while True:
            if off == size:
                return None
            if size - off < 16:
                return f"message {k} at byte {off}: its header is cut off ({size - off} of 16 bytes)"
            kind, length = struct.unpack_from("<QQ", data, off)
            if kind not in _RRD_KINDS:
                return f"message {k} at byte {off}: unknown kind {kind} (damaged)"
            if off + 16 + length > size:
                return (f"message {k} at byte {off}: {length} bytes long, past the end of the file "
                        f"({size} bytes): truncated")
            off += 16 + length
            k += 1
            if kind == 0:
                if size - off >= _RRD_TRAILER and data[off + 20:off + 28] == b"RRF2FOOT":
                    off += _RRD_TRAILER
                break
    return None
