"""Plain data (what ``tomllib`` reads) as TOML text: the one TOML writer of the package.

The standard library reads TOML but does not write it, and the writers on PyPI lay quantity
tables (``{ value, unit, source }``) out as sections; here they stay inline, one per line, as in
the shipped files. It sits in the base floor so that autopilots/ could use it too.
"""

from __future__ import annotations

import json
import math
import re
import tomllib
from collections.abc import Mapping
from typing import Any

import numpy as np

_BARE = re.compile(r"^[A-Za-z0-9_-]+$")


def _key(k: str) -> str:
    return k if _BARE.match(k) else json.dumps(k, ensure_ascii=False)


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"cannot write a non-finite number {v!r} to TOML")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + " }"
    if isinstance(v, np.floating | np.integer):
        return _value(v.item())
    raise ValueError(f"cannot write {type(v).__name__} to TOML")


def _is_inline(v: Any) -> bool:
    """Quantities and small tables of scalars go inline; tables of tables do not."""
    if not isinstance(v, dict):
        return not (isinstance(v, list) and v and all(isinstance(x, dict) for x in v))
    if set(v) <= {"value", "unit", "source"}:
        return True
    return False


def _emit(lines: list[str], path: list[str], table: dict) -> None:
    simple = [(k, v) for k, v in table.items() if _is_inline(v)]
    nested = [(k, v) for k, v in table.items() if not _is_inline(v)]
    for k, v in simple:
        lines.append(f"{_key(k)} = {_value(v)}")
    for k, v in nested:
        if isinstance(v, dict):
            if not v or any(_is_inline(x) for x in v.values()):  # a header only where it holds keys
                lines.append("")
                lines.append("[" + ".".join(_key(p) for p in [*path, k]) + "]")
            _emit(lines, [*path, k], v)
        else:
            for item in v:
                lines.append("")
                lines.append("[[" + ".".join(_key(p) for p in [*path, k]) + "]]")
                _emit(lines, [*path, k], item)


def dumps(data: Mapping, header: str = "") -> str:
    """``data`` as TOML text after a comment header (each line written with a leading ``# ``);
    quantities and tables of scalars inline. Raises ValueError for what TOML cannot hold
    (a non-finite number, an object); the text is read back before it is returned."""
    lines = [("# " + ln).rstrip() for ln in header.splitlines()] if header else []
    if lines:
        lines.append("")
    _emit(lines, [], dict(data))
    text = "\n".join(lines).replace("\n\n\n", "\n\n") + "\n"
    tomllib.loads(text)  # what we write must read back
    return text
