"""Mutations of valid input files, for the loader fuzz test (tests/test_fuzz_loaders.py).

Two families, both driven by a :class:`random.Random` (hypothesis hands a derandomized one):

* **value** mutations parse the file and replace (or delete, or misspell) one leaf or table
  with a value of another type or an absurd magnitude: a list, a table, a bool, a huge int,
  NaN, inf, a string, a negative or tiny or huge number, an array nested deep;
* **byte** mutations flip, insert, delete or zero bytes of the raw file, or truncate it.

Nothing here knows the loaders' rules: the test only asserts that whatever comes out is the
project's own error type (or a successful load).
"""

from __future__ import annotations

import copy
import json
import random
import re
import shutil
import tomllib
from pathlib import Path
from typing import Any

from flightsim.autopilots.plant import PlantFileError, load_plant, plant_from_dict
from flightsim.core.model import AircraftFileError, aircraft_from_dict, load_aircraft
from flightsim.daveml.elements import DaveMLError
from flightsim.daveml.parse import load_daveml
from hypothesis import HealthCheck

ROOT = Path(__file__).resolve().parents[1]
#: hypothesis settings of the fuzz tests: the same cases every run, no time limit per case, and
#: the health checks that only say the cases are big or slow (they are meant to be) switched off
#: (and the one for function-scoped fixtures: the fixtures they use hold no per-case state)
FUZZ_SETTINGS = dict(derandomize=True, database=None, deadline=None,
                     suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                            HealthCheck.function_scoped_fixture])

#: replacement values for a leaf, by name (kept in a fixed order: the fuzz is derandomized)
WEIRD_VALUES: tuple[tuple[str, Any], ...] = (
    ("list", ["throttle"]),
    ("empty list", []),
    ("list of numbers", [1.0, 2.0, 3.0]),
    ("nested list", [[1.0, 2.0], [3.0]]),
    ("table", {"value": 1.0}),
    ("empty table", {}),
    ("true", True),
    ("false", False),
    ("huge int", 10**400),
    ("huge negative int", -(10**400)),
    ("int64 max", 2**63 - 1),
    ("nan", float("nan")),
    ("inf", float("inf")),
    ("-inf", float("-inf")),
    ("string", "deg"),
    ("empty string", ""),
    ("negative", -1.0),
    ("zero", 0),
    ("tiny", 1e-300),
    ("huge", 1e300),
    ("minus huge", -1e308),
    ("list of bools", [True, False, True]),
    ("list of tables", [{"a": 1}]),
    ("list with nan", [float("nan"), 0.0, 0.0]),
    ("unit of another kind", "kt"),
    ("unknown unit", "furlong"),
)


def leaves(data: Any, prefix: tuple = ()) -> list[tuple]:
    """Every path (tuple of keys and list indices) to a node of ``data``, in document order."""
    out = [prefix] if prefix else []
    if isinstance(data, dict):
        for k, v in data.items():
            out.extend(leaves(v, prefix + (k,)))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            out.extend(leaves(v, prefix + (i,)))
    return out


def deep_list(depth: int) -> list:
    """A list nested ``depth`` deep, built without recursion."""
    x: list = []
    for _ in range(depth):
        x = [x]
    return x


def mutate_value(data: dict, rnd: random.Random) -> dict:
    """A copy of ``data`` with one node replaced, deleted or renamed."""
    d = copy.deepcopy(data)
    paths = leaves(d)
    if not paths:
        return {}
    path = paths[rnd.randrange(len(paths))]
    parent = d
    for k in path[:-1]:
        parent = parent[k]
    last = path[-1]
    action = rnd.random()
    if action < 0.1 and isinstance(parent, dict):
        del parent[last]
    elif action < 0.15 and isinstance(parent, dict) and isinstance(last, str) and last:
        i = rnd.randrange(len(last))
        parent[last[:i] + last[i + 1:] + "x"] = parent.pop(last)  # a typo of the key
    elif action < 0.2:
        parent[last] = deep_list(rnd.choice((50, 2000, 100_000)))
    elif action < 0.3:
        old = parent[last]
        if isinstance(old, bool) or not isinstance(old, int | float):
            parent[last] = rnd.choice((-1.0, 0.0, 1e-300, 1e300, -5000.0, 9000.0))
        else:
            parent[last] = rnd.choice((-old, old * 1e6, old * 1e-6, old + 1e4, old - 1e4, 0))
    else:
        parent[last] = copy.deepcopy(WEIRD_VALUES[rnd.randrange(len(WEIRD_VALUES))][1])
    return d


def mutate_bytes(raw: bytes, rnd: random.Random) -> bytes:
    """``raw`` with one to four byte-level edits."""
    b = bytearray(raw)
    for _ in range(rnd.randint(1, 4)):
        if not b:
            b = bytearray(rnd.randbytes(rnd.randint(1, 8)))
            continue
        op = rnd.randrange(7)
        i = rnd.randrange(len(b))
        if op == 0:
            b[i] ^= 1 << rnd.randrange(8)
        elif op == 1:
            b[i] = rnd.randrange(256)
        elif op == 2:
            b[i:i] = rnd.randbytes(rnd.randint(1, 16))
        elif op == 3:
            del b[i:i + rnd.randint(1, 64)]
        elif op == 4:
            del b[i:]
        elif op == 5:
            b[i:i + 4096] = bytes(min(4096, len(b) - i))
        else:
            b[i:i] = rnd.choice((b"[" * 5000, b"{a=" * 3000, b"\xff\xfe", b"\x00", b"\xc3(",
                                 b"= 1" + b"0" * 400, b"nan", b"inf", b"true"))
    return bytes(b)


#: replacements for a number in an XML file
WEIRD_XML_NUMBERS = ("NaN", "inf", "-Infinity", "1e999", "-1e999", "1e-320", "0", "-0", "",
                     "true", "1,2", "0x10", "1" + "0" * 400, "1e308", "-1e308", "&amp;", "]]>")
_XML_NUMBER = re.compile(rb"-?\d+\.?\d*(?:[eE][-+]?\d+)?")
_XML_NAME = re.compile(rb'(?:varID|bpID|gtID|name|units)="([^"]*)"')


def mutate_xml(raw: bytes, rnd: random.Random) -> bytes:
    """``raw`` (an XML file) with one to three numbers, identifiers or tags replaced."""
    b = raw
    for _ in range(rnd.randint(1, 3)):
        op = rnd.randrange(4)
        if op < 2:
            spans = [m.span() for m in _XML_NUMBER.finditer(b)]
            new = WEIRD_XML_NUMBERS[rnd.randrange(len(WEIRD_XML_NUMBERS))].encode()
        elif op == 2:
            spans = [m.span(1) for m in _XML_NAME.finditer(b)]
            new = rnd.choice((b"", b"x", b"alpha", b"nd", b"deg", b"PWR", b"CX"))
        else:  # an element's tag renamed (an unsupported operator, a misspelt element)
            spans = [m.span(1) for m in re.finditer(rb"<([a-zA-Z]+)", b)]
            new = rnd.choice((b"divide", b"power", b"apply", b"ci", b"cn", b"exp", b"plus",
                              b"piecewise", b"bogus", b"variableDef", b"math"))
        if spans:
            i, j = spans[rnd.randrange(len(spans))]
            b = b[:i] + new + b[j:]
    return b


# ----------------------------------------------------------------------------- the corpus

SAFETY_NET = "unexpected"  # the loaders' last-resort wording; a hit is a missing check


def corpus(tmp: Path) -> list[tuple[str, Path]]:
    """(kind, path) of every file mutated; plants also as JSON, written into ``tmp``."""
    out = [("aircraft", p) for p in sorted((ROOT / "aircraft").glob("*.toml"))]
    for p in sorted((ROOT / "autopilots" / "data" / "plants").glob("*.toml")):
        out.append(("plant", p))
        j = tmp / f"{p.stem}.json"
        j.write_text(json.dumps(tomllib.loads(p.read_text())))
        out.append(("plant", j))
    for name in ("brick_aero.dml", "cannonball_aero.dml", "F16_inertia.dml", "F16_prop.dml"):
        out.append(("daveml", ROOT / "aircraft" / "nesc" / name))
    # the F-16's propulsion model mutated, loaded through the aircraft file (tape compile)
    out.append(("daveml-aircraft", ROOT / "aircraft" / "nesc" / "F16_prop.dml"))
    return out


def run_case(kind: str, path: Path, by_value: bool, rnd: random.Random, tmp: Path) -> None:
    """Load one mutation; raises whatever the loader raises."""
    if kind == "daveml-aircraft":
        (tmp / "viaf16" / "nesc" / path.name).write_bytes(mutate_xml(path.read_bytes(), rnd)
                                                         if by_value else
                                                         mutate_bytes(path.read_bytes(), rnd))
        load_aircraft(tmp / "viaf16" / "f16.toml")
        return
    if kind == "daveml" and by_value:
        target = tmp / "cases" / path.name
        target.write_bytes(mutate_xml(path.read_bytes(), rnd))
        load_daveml(target)
        return
    if by_value:
        text = path.read_text()
        data = json.loads(text) if path.suffix == ".json" else tomllib.loads(text)
        d = mutate_value(data, rnd)
        if kind == "aircraft":
            aircraft_from_dict(d, path=str(path))
        else:
            plant_from_dict(d, source=str(path))
        return
    raw = mutate_bytes(path.read_bytes(), rnd)
    target = tmp / "cases" / path.name
    target.write_bytes(raw)
    {"aircraft": load_aircraft, "plant": load_plant, "daveml": load_daveml}[kind](target)


ERRORS = {"aircraft": AircraftFileError, "plant": PlantFileError, "daveml": DaveMLError,
          "daveml-aircraft": AircraftFileError}


def setup(tmp: Path) -> list[tuple[str, Path]]:
    """The corpus, with the DAVE-ML files an aircraft names copied next to its mutations."""
    shutil.copytree(ROOT / "aircraft" / "nesc", tmp / "cases" / "nesc")
    shutil.copytree(ROOT / "aircraft" / "nesc", tmp / "viaf16" / "nesc")
    shutil.copy(ROOT / "aircraft" / "f16.toml", tmp / "viaf16" / "f16.toml")
    return corpus(tmp)


