"""Controller files: a transfer-matrix controller entered in the document's own form.

A controller file (TOML) gives the elements ``c<i><j>`` (1-based, as Darcy & Forbes write
them: row = plant input, column = error of output j) of a square controller::

    source = "Darcy & Forbes (1958), chapter V, as printed"
    plant = "f86_darcy"                 # the plant it was designed for (informational)
    corrected = "darcy_corrected"       # optional: a controller to report beside this one

    # gain and time constants: K (T1 p + 1)(T2 p + 1) / ((T3 p + 1) ...)
    c22 = { gain = 7.5, lead = [1.2], lag = [0.02] }
    # gain and factors, each a polynomial in descending powers of p (the printed form):
    c12 = { gain = 2.045, num = [[1.2, 1], [0.91, 1], [2, 1]], den = [[1, -0.012], [0.288, 0.409, 1]] }
    # gain and roots (root-form gain: ratio of the leading coefficients):
    c11 = { gain = 5.0, zeros = [-0.5], poles = [-10] }
    # one numerator and one denominator polynomial:
    c11 = { num = [1.0, 0.5], den = [0.1, 1.0] }
    # an off-diagonal element from the non-interaction theory (c_ij = a_ij^-1 c_jj / a_jj^-1),
    # optionally simplified (eqs 4-1, 4-2): factors dropped at their DC value
    c21 = { exact = true, drop_poles = [8.5], drop_zeros = [-25] }

Every diagonal element is required; a missing off-diagonal element is the exact
non-interacting cross-feed.  Forms are not mixed within an element.  A bare name is a file
shipped in ``data/controllers/`` (``darcy_printed``, ``darcy_corrected``).
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from flightsim.autopilots.zpk import TransferMatrixError, Zpk

#: where the package keeps its controller files (``--controller NAME``)
CONTROLLERS_DIR = Path(__file__).parent / "data" / "controllers"

_ELEMENT = re.compile(r"^c([1-9])([1-9])$")
_FORMS = {"lead_lag": ("lead", "lag"), "factors": ("num", "den"), "roots": ("zeros", "poles")}


class ControllerFileError(ValueError):
    """A controller file is malformed; the message names the file, the element and the key."""


@dataclass(frozen=True)
class ExactCrossFeed:
    """An off-diagonal element taken from the non-interaction theory, with optional edits."""

    drop_zeros: tuple[complex, ...] = ()
    drop_poles: tuple[complex, ...] = ()
    omega_max: float | None = None


@dataclass
class ControllerFile:
    """A parsed controller file.

    Attributes
    ----------
    elements : dict
        ``(i, j) -> Zpk`` (0-based) for elements given as transfer functions, ``(i, j) ->
        ExactCrossFeed`` for the ones taken from the theory.
    n : int
        Size (largest index given).
    path, source, plant, corrected : str
        The file, its ``source`` text, its ``plant`` and ``corrected`` keys ("" if absent).
    notes : dict
        ``c<i><j> -> note`` where the element table has a ``note``.
    """

    elements: dict[tuple[int, int], Zpk | ExactCrossFeed]
    n: int
    path: str
    source: str = ""
    plant: str = ""
    corrected: str = ""
    notes: dict[str, str] = field(default_factory=dict)

    def diagonal(self) -> list[Zpk]:
        """The diagonal elements c_ii."""
        return [self.elements[(i, i)] for i in range(self.n)]  # type: ignore[misc]

    def given(self) -> dict[tuple[int, int], Zpk]:
        """Off-diagonal elements given as transfer functions."""
        return {k: v for k, v in self.elements.items() if k[0] != k[1] and isinstance(v, Zpk)}

    def exact(self) -> dict[tuple[int, int], ExactCrossFeed]:
        """Off-diagonal elements taken from the theory (missing ones are exact, unedited)."""
        return {k: v for k, v in self.elements.items() if isinstance(v, ExactCrossFeed)}


def _numbers(v: Any, where: str, key: str) -> list[float]:
    if isinstance(v, bool) or not isinstance(v, list) or not v or not all(
            isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x) for x in v):
        raise ControllerFileError(f"{where}: '{key}' must be a non-empty list of finite numbers, "
                                  f"got {v!r}")
    return [float(x) for x in v]


def _polynomial(v: Any, where: str, key: str) -> np.ndarray:
    """A polynomial: coefficients, or a list of factors (each coefficients) multiplied."""
    if isinstance(v, list) and v and all(isinstance(f, list) for f in v):
        out = np.array([1.0])
        for k, f in enumerate(v):
            out = np.polymul(out, _numbers(f, where, f"{key}[{k}]"))
        return out
    return np.asarray(_numbers(v, where, key))


def _roots(v: Any, where: str, key: str) -> list[complex]:
    if not isinstance(v, list):
        raise ControllerFileError(f"{where}: '{key}' must be a list of roots")
    out = []
    for x in v:
        if isinstance(x, int | float) and not isinstance(x, bool):
            out.append(complex(float(x)))
        elif isinstance(x, list) and len(x) == 2 and all(isinstance(y, int | float) for y in x):
            out.append(complex(float(x[0]), float(x[1])))
        else:
            raise ControllerFileError(f"{where}: '{key}': {x!r} is not a root (a number or "
                                      f"[re, im])")
    return out


def element_from_table(t: Any, where: str) -> Zpk | ExactCrossFeed:
    """One element: a number, or a table in one of the forms of the module docstring."""
    if isinstance(t, int | float) and not isinstance(t, bool):
        if not math.isfinite(t):
            raise ControllerFileError(f"{where}: must be finite, got {t!r}")
        return Zpk.const(float(t))
    if not isinstance(t, dict):
        raise ControllerFileError(f"{where}: expected a number or a table, got {t!r}")
    keys = set(t) - {"note"}
    if t.get("exact") is True:
        extra = keys - {"exact", "drop_zeros", "drop_poles", "omega_max"}
        if extra:
            raise ControllerFileError(f"{where}: an exact cross-feed takes drop_zeros, drop_poles "
                                      f"and omega_max only, not {sorted(extra)}")
        om = t.get("omega_max")
        if om is not None and not (isinstance(om, int | float) and om > 0):
            raise ControllerFileError(f"{where}: 'omega_max' must be a frequency > 0")
        return ExactCrossFeed(tuple(_roots(t.get("drop_zeros", []), where, "drop_zeros")),
                              tuple(_roots(t.get("drop_poles", []), where, "drop_poles")),
                              None if om is None else float(om))
    if "exact" in t:
        raise ControllerFileError(f"{where}: 'exact' must be true (or left out)")
    forms = [name for name, ks in _FORMS.items() if keys & set(ks)]
    if len(forms) != 1:
        raise ControllerFileError(
            f"{where}: give one form: gain with lead/lag time constants, gain with num/den "
            f"(coefficients or factors), or gain with zeros/poles; found keys {sorted(keys)}")
    unknown = keys - {"gain", *_FORMS[forms[0]]}
    if unknown:
        raise ControllerFileError(f"{where}: unknown keys {sorted(unknown)} for the "
                                  f"{forms[0].replace('_', '/')} form")
    gain = t.get("gain", 1.0)
    if isinstance(gain, bool) or not isinstance(gain, int | float) or not math.isfinite(gain):
        raise ControllerFileError(f"{where}: 'gain' must be a finite number, got {gain!r}")
    if gain == 0:
        raise ControllerFileError(f"{where}: the gain is zero")
    try:
        if forms[0] == "lead_lag":
            num, den = np.array([1.0]), np.array([1.0])
            for T in _numbers(t.get("lead", [0.0]), where, "lead"):
                num = np.polymul(num, [T, 1.0] if T else [1.0])
            for T in _numbers(t.get("lag", [0.0]), where, "lag"):
                den = np.polymul(den, [T, 1.0] if T else [1.0])
            return Zpk.from_coeffs(list(gain * num), list(den))
        if forms[0] == "factors":
            if "num" not in t and "den" not in t:
                raise ControllerFileError(f"{where}: 'num' or 'den' needed")
            num = _polynomial(t.get("num", [1.0]), where, "num")
            den = _polynomial(t.get("den", [1.0]), where, "den")
            if not np.any(den):
                raise ControllerFileError(f"{where}: 'den' is the zero polynomial")
            return Zpk.from_coeffs(list(gain * num), list(den))
        return Zpk.from_roots(_roots(t.get("zeros", []), where, "zeros"),
                              _roots(t.get("poles", []), where, "poles"), float(gain))
    except TransferMatrixError as exc:
        raise ControllerFileError(f"{where}: {exc}") from None


def resolve_controller_path(spec: str | Path) -> Path:
    """A controller file; a bare name that is not a file is looked up in :data:`CONTROLLERS_DIR`."""
    p = Path(spec)
    if p.is_file():
        return p
    for cand in (CONTROLLERS_DIR / f"{spec}.toml", CONTROLLERS_DIR / str(spec)):
        if cand.is_file():
            return cand
    shipped = sorted(x.stem for x in CONTROLLERS_DIR.glob("*.toml"))
    raise ControllerFileError(f"{spec}: no such controller file (shipped: "
                              f"{', '.join(shipped) or 'none'})")


def controller_from_dict(data: dict, where: str = "<dict>") -> ControllerFile:
    """Parse the plain-data form (see the module docstring)."""
    if not isinstance(data, dict):
        raise ControllerFileError(f"{where}: expected a table at the top level")
    elements: dict[tuple[int, int], Zpk | ExactCrossFeed] = {}
    notes = {}
    for key, val in data.items():
        m = _ELEMENT.match(key)
        if m is None:
            if key in ("source", "plant", "corrected", "variable"):
                if not isinstance(val, str):
                    raise ControllerFileError(f"{where}: '{key}' must be a string")
                continue
            raise ControllerFileError(f"{where}: unknown key '{key}' (elements are c11, c12, ...)")
        i, j = int(m.group(1)) - 1, int(m.group(2)) - 1
        e = element_from_table(val, f"{where}: {key}")
        if isinstance(e, ExactCrossFeed) and i == j:
            raise ControllerFileError(f"{where}: {key}: a diagonal element is the designer's "
                                      "choice, not 'exact'")
        elements[(i, j)] = e
        if isinstance(val, dict) and isinstance(val.get("note"), str):
            notes[key] = val["note"]
    if not elements:
        raise ControllerFileError(f"{where}: no elements c11, c12, ...")
    n = 1 + max(max(k) for k in elements)
    missing = [f"c{i + 1}{i + 1}" for i in range(n) if (i, i) not in elements]
    if missing:
        raise ControllerFileError(f"{where}: missing diagonal element(s) {', '.join(missing)}")
    return ControllerFile(elements, n, where, str(data.get("source", "")),
                          str(data.get("plant", "")), str(data.get("corrected", "")), notes)


def load_controller(spec: str | Path) -> ControllerFile:
    """Read a controller file, or a shipped one by its bare name."""
    p = resolve_controller_path(spec)
    try:
        data = tomllib.loads(p.read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ControllerFileError(f"{p}: cannot read as TOML ({exc})") from None
    return controller_from_dict(data, str(p))
