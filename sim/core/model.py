"""Aircraft as data: the TOML format of ``aircraft/README.md``, read and checked.

:func:`load_aircraft` turns a file into an :class:`~flightsim.core.aircraft.Aircraft` in internal
units; every problem is an :class:`AircraftFileError` whose message names the file, the key and
what was expected. The ``[daveml]`` tables are read by :mod:`flightsim.core.aircraft_daveml`.
"""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from flightsim import validation as V
from flightsim.core import aircraft_checks as checks
from flightsim.core.aircraft import COEFFICIENTS, Actuator, Aircraft, Control, Engine, Quantity, Sensor, Table
from flightsim.core.aircraft_daveml import read_daveml
from flightsim.core.units import UNITS, kind_of

FORMAT = "flightsim-aircraft-1"

#: aerodynamic variables a linear term or a table may use, besides control names
AERO_VARIABLES = (
    "const",
    "alpha",
    "beta",
    "alphadot_hat",
    "betadot_hat",
    "p_hat",
    "q_hat",
    "r_hat",
    "mach",
    "altitude",
)
#: the unit kind expected of a linear term's derivative, by variable
_TERM_KIND = {
    "const": "dimensionless",
    "alpha": "per angle",
    "beta": "per angle",
    "alphadot_hat": "dimensionless",
    "betadot_hat": "dimensionless",
    "p_hat": "dimensionless",
    "q_hat": "dimensionless",
    "r_hat": "dimensionless",
    "mach": "dimensionless",
}
#: table input variables and the unit kind of their breakpoints
_TABLE_INPUT_KIND = {"alpha": "angle", "beta": "angle", "mach": "dimensionless", "altitude": "length"}
#: signals a sensor may measure
SENSOR_SIGNALS = (
    "V",
    "alpha",
    "beta",
    "p",
    "q",
    "r",
    "phi",
    "theta",
    "psi",
    "gamma",
    "h",
    "nz",
    "ay",
    "qbar",
    "mach",
)


class AircraftFileError(ValueError):
    """An aircraft file is malformed; the message names the file, the key and what was expected."""


class AircraftReader:
    """Reads one file's tables with error messages that name the file and key."""

    def __init__(self, path: str):
        self.path = path
        self.quantities: dict[str, Quantity] = {}

    def fail(self, key: str, expected: str) -> AircraftFileError:
        return AircraftFileError(V.one_line(f"{self.path}: key '{key}': {expected}"))

    def string(self, data: dict, key: str, dotted: str, what: str = "a string") -> str:
        """``data[key]``, a non-empty string (a list or table there is an error, not a crash)."""
        return V.text(data.get(key), self.path, dotted, AircraftFileError, what)

    def table(self, data: dict, key: str, required: bool = True) -> dict:
        if key not in data:
            if required:
                raise self.fail(key, "missing; expected a table")
            return {}
        v = data[key]
        if not isinstance(v, dict):
            raise self.fail(key, f"expected a table, got {type(v).__name__}")
        return v

    def check_keys(self, data: dict, prefix: str, allowed: set[str], required: set[str] = frozenset()):
        for k in data:
            if k not in allowed:
                raise self.fail(
                    f"{prefix}{k}", f"unknown key{V.did_you_mean(k, sorted(allowed))}; expected "
                                    f"one of {', '.join(sorted(allowed))}"
                )
        # declaration order when given as a tuple, else sorted: never set order (it varies by run)
        for k in required if isinstance(required, tuple | list) else sorted(required):
            if k not in data:
                raise self.fail(f"{prefix}{k}", "missing")

    def quantity(
        self,
        data: dict,
        key: str,
        kinds: tuple[str, ...],
        dotted: str,
        required: bool = True,
        default: Any = None,
        shape: int | None = None,
    ) -> Any:
        """Read ``data[key]`` as a quantity of one of ``kinds``; return its internal value."""
        if key not in data:
            if required:
                raise self.fail(dotted, "missing; expected { value, unit, source }")
            return default
        q = data[key]
        if not isinstance(q, dict):
            raise self.fail(
                dotted, f"expected a quantity {{ value, unit, source }}, got {type(q).__name__}"
            )
        for k in q:
            if k not in ("value", "unit", "source"):
                raise self.fail(f"{dotted}.{k}", "unknown key; a quantity has value, unit, source")
        if "value" not in q:
            raise self.fail(f"{dotted}.value", "missing")
        if "unit" not in q:
            raise self.fail(f"{dotted}.unit", f"missing; expected a unit of kind {' or '.join(kinds)}")
        if "source" not in q or not isinstance(q["source"], str) or not q["source"].strip():
            raise self.fail(f"{dotted}.source", "missing; every number must say where it comes from")
        unit = q["unit"]
        kind = kind_of(unit) if isinstance(unit, str) else None
        want = " or ".join(kinds)
        if kind is None:
            raise self.fail(f"{dotted}.unit", f"unknown unit {V.describe(unit)}; expected a {want} "
                                              f"unit, one of {', '.join(UNITS)}")
        if kind not in kinds:
            same = [u for u, (k, _) in UNITS.items() if k in kinds]
            an = "an" if kind[0] in "aeiou" else "a"
            raise self.fail(f"{dotted}.unit", f"unit {unit!r} is {an} {kind}; expected a {want} "
                                              f"unit ({', '.join(same)})")
        raw = q["value"]
        factor = UNITS[unit][1]
        rkind = checks.range_kind(dotted, kinds)
        if shape is None:
            val: Any = V.number(raw, self.path, f"{dotted}.value", AircraftFileError) * factor
            checks.in_range(val, rkind, self.path, dotted, AircraftFileError)
        else:
            arr = V.number_array(raw, self.path, f"{dotted}.value", AircraftFileError, 1, (shape,))
            val = arr * factor
            for i, x in enumerate(val):
                checks.in_range(float(x), rkind, self.path, f"{dotted}[{i}]", AircraftFileError)
        self.quantities[dotted] = Quantity(val, unit, q["source"], raw)
        return val


_TOP_KEYS = {
    "format",
    "name",
    "description",
    "mass",
    "geometry",
    "controls",
    "aero",
    "engines",
    "sensors",
    "envelope",
    "reference",
    "daveml",
}


def _read_mass(r: AircraftReader, data: dict) -> tuple[float, np.ndarray, np.ndarray]:
    m = r.table(data, "mass")
    r.check_keys(m, "mass.", {"mass", "Ixx", "Iyy", "Izz", "Ixz", "Ixy", "Iyz", "cg"})
    mass = r.quantity(m, "mass", ("mass",), "mass.mass")
    if mass <= 0:
        raise r.fail("mass.mass", f"expected a positive mass, got {r.quantities['mass.mass'].raw}")
    ixx = r.quantity(m, "Ixx", ("inertia",), "mass.Ixx")
    iyy = r.quantity(m, "Iyy", ("inertia",), "mass.Iyy")
    izz = r.quantity(m, "Izz", ("inertia",), "mass.Izz")
    ixz = r.quantity(m, "Ixz", ("inertia",), "mass.Ixz", required=False, default=0.0)
    ixy = r.quantity(m, "Ixy", ("inertia",), "mass.Ixy", required=False, default=0.0)
    iyz = r.quantity(m, "Iyz", ("inertia",), "mass.Iyz", required=False, default=0.0)
    inertia = np.array([[ixx, -ixy, -ixz], [-ixy, iyy, -iyz], [-ixz, -iyz, izz]])
    eig = np.linalg.eigvalsh(inertia)
    if eig.min() <= 0:
        raise r.fail("mass", f"inertia tensor is not positive definite (principal moments {eig})")
    e = np.sort(eig)
    if e[0] + e[1] < e[2] * (1 - 1e-12):
        raise r.fail(
            "mass",
            "principal moments of inertia violate the triangle inequality "
            f"({e[0]:.6g} + {e[1]:.6g} < {e[2]:.6g})",
        )
    cg = r.quantity(m, "cg", ("length",), "mass.cg", required=False, default=np.zeros(3), shape=3)
    return mass, inertia, cg


def _read_actuator(r: AircraftReader, a: Any, key: str) -> Actuator:
    if not isinstance(a, dict):
        raise r.fail(key, "expected a table { order, time_constant | natural_frequency, damping, "
                          "rate_limit }")
    r.check_keys(a, f"{key}.", {"order", "time_constant", "natural_frequency", "damping", "rate_limit"})
    order = a.get("order")
    if not V.is_number(order) or order not in (1, 2):
        raise r.fail(f"{key}.order", f"expected 1 or 2, found {V.describe(order)}")
    order = int(order)
    rate = r.quantity(a, "rate_limit", ("angular rate", "dimensionless"), f"{key}.rate_limit",
                      required=False, default=math.inf)
    if rate <= 0:
        raise r.fail(f"{key}.rate_limit", "expected a positive rate limit")
    if order == 1:
        tau = r.quantity(a, "time_constant", ("time",), f"{key}.time_constant")
        if tau <= 0:
            raise r.fail(f"{key}.time_constant", "expected a positive time constant")
        return Actuator(order=1, time_constant=tau, rate_limit=rate)
    wn = r.quantity(a, "natural_frequency", ("angular rate",), f"{key}.natural_frequency")
    zeta = r.quantity(a, "damping", ("dimensionless",), f"{key}.damping")
    if wn <= 0 or zeta <= 0:
        raise r.fail(key, "expected a positive natural frequency and damping")
    return Actuator(order=2, natural_frequency=wn, damping=zeta, rate_limit=rate)


def _read_controls(r: AircraftReader, data: dict) -> dict[str, Control]:
    cs = r.table(data, "controls")
    if not cs:
        raise r.fail("controls", "expected at least one control")
    out: dict[str, Control] = {}
    for name, c in cs.items():
        key = f"controls.{name}"
        if name in AERO_VARIABLES:
            raise r.fail(key, f"a control may not be named like an aerodynamic variable ({name})")
        if not isinstance(c, dict):
            raise r.fail(key, "expected a table")
        r.check_keys(c, f"{key}.", {"kind", "min", "max", "actuator"}, {"kind"})
        kind = V.choice(c["kind"], ("surface", "throttle"), r.path, f"{key}.kind", AircraftFileError)
        kinds = ("angle",) if kind == "surface" else ("dimensionless",)
        lo = r.quantity(c, "min", kinds, f"{key}.min")
        hi = r.quantity(c, "max", kinds, f"{key}.max")
        if not lo < hi:
            raise r.fail(key, f"expected min < max, got {lo} >= {hi}")
        act = _read_actuator(r, c["actuator"], f"{key}.actuator") if "actuator" in c else None
        out[name] = Control(name=name, kind=kind, min=lo, max=hi, actuator=act)
    return out


def _read_breakpoints(r: AircraftReader, raw: Any, unit: str, key: str, var: str, controls) -> np.ndarray:
    if var in _TABLE_INPUT_KIND:
        want = _TABLE_INPUT_KIND[var]
    else:
        want = "angle" if controls[var].kind == "surface" else "dimensionless"
    kind = kind_of(unit) if isinstance(unit, str) else None
    if kind != want:
        raise r.fail(key, f"breakpoint unit {unit!r} for {var}: expected a unit of kind {want}")
    bp = V.number_array(raw, r.path, key, AircraftFileError, 1) * UNITS[unit][1]
    rkind = checks.BREAKPOINT_RANGE.get(var) or ("surface deflection" if want == "angle" else "throttle")
    for i, x in enumerate(bp):
        checks.in_range(float(x), rkind, r.path, f"{key}[{i}]", AircraftFileError)
    if bp.ndim != 1 or bp.size < 2:
        raise r.fail(key, "expected at least two breakpoints")
    if not np.all(np.isfinite(bp)):
        raise r.fail(key, "breakpoints must be finite")
    if not np.all(np.diff(bp) > 0):
        raise r.fail(key, f"breakpoints must be strictly increasing, got {list(raw)}")
    return bp


def _read_table(r: AircraftReader, t: Any, coef: str, idx: int, controls) -> Table:
    key = f"aero.{coef}.tables[{idx}]"
    if not isinstance(t, dict):
        raise r.fail(key, "expected a table")
    r.check_keys(t, f"{key}.", {"inputs", "input_units", "breakpoints", "values", "multiplier", "source"},
                 {"inputs", "input_units", "breakpoints", "values", "source"})
    inputs = t["inputs"]
    allowed = set(_TABLE_INPUT_KIND) | set(controls)
    if (not isinstance(inputs, list) or len(inputs) not in (1, 2)
            or not all(isinstance(i, str) and i in allowed for i in inputs)):
        raise r.fail(f"{key}.inputs", f"expected one or two of {', '.join(sorted(allowed))}, got {inputs!r}")
    units = t["input_units"]
    bps = t["breakpoints"]
    if not isinstance(units, list) or len(units) != len(inputs):
        raise r.fail(f"{key}.input_units", f"expected {len(inputs)} units")
    if not isinstance(bps, list) or len(bps) != len(inputs):
        raise r.fail(f"{key}.breakpoints", f"expected {len(inputs)} lists of breakpoints")
    bp = tuple(
        _read_breakpoints(r, bps[i], units[i], f"{key}.breakpoints[{i}]", inputs[i], controls)
        for i in range(len(inputs))
    )
    vals = V.number_array(t["values"], r.path, f"{key}.values", AircraftFileError, len(inputs))
    V.in_range_all(vals, "derivative", r.path, f"{key}.values", AircraftFileError)
    want = tuple(b.size for b in bp)
    if vals.shape != want:
        raise r.fail(f"{key}.values", f"expected shape {want} to match the breakpoints, got {vals.shape}")
    if not np.all(np.isfinite(vals)):
        raise r.fail(f"{key}.values", "values must be finite")
    mult = t.get("multiplier")
    if mult is not None and (not isinstance(mult, str) or mult not in AERO_VARIABLES[1:8] + tuple(controls)):
        raise r.fail(f"{key}.multiplier", f"unknown variable {mult!r}")
    src = t["source"]
    if not isinstance(src, str) or not src.strip():
        raise r.fail(f"{key}.source", "missing; every table must say where it comes from")
    return Table(coef, tuple(inputs), bp, vals, mult, src)


def _read_aero(r: AircraftReader, data: dict, controls: dict[str, Control]):
    a = r.table(data, "aero")
    axes = V.choice(a.get("axes"), COEFFICIENTS, r.path, "aero.axes", AircraftFileError)
    names = COEFFICIENTS[axes]
    r.check_keys(a, "aero.", {"axes", *names})
    terms: dict[str, dict[str, float]] = {c: {} for c in names}
    tables: list[Table] = []
    polar = None
    for coef in names:
        block = r.table(a, coef, required=False)
        for var, q in block.items():
            key = f"aero.{coef}.{var}"
            if var == "tables":
                if not isinstance(q, list):
                    raise r.fail(key, "expected an array of tables ([[aero.X.tables]])")
                tables.extend(_read_table(r, t, coef, i, controls) for i, t in enumerate(q))
            elif var == "polar":
                if coef != "CD":
                    raise r.fail(key, "a polar belongs to CD")
                if not isinstance(q, dict):
                    raise r.fail(key, "expected a table { CD0, k, CL_min_drag }")
                r.check_keys(q, f"{key}.", {"CD0", "k", "CL_min_drag"}, {"CD0", "k"})
                polar = (
                    r.quantity(q, "CD0", ("dimensionless",), f"{key}.CD0"),
                    r.quantity(q, "k", ("dimensionless",), f"{key}.k"),
                    r.quantity(q, "CL_min_drag", ("dimensionless",), f"{key}.CL_min_drag",
                               required=False, default=0.0),
                )
            elif var in _TERM_KIND:
                terms[coef][var] = r.quantity(block, var, (_TERM_KIND[var],), key)
            elif var in controls:
                kind = "per angle" if controls[var].kind == "surface" else "dimensionless"
                terms[coef][var] = r.quantity(block, var, (kind,), key)
            else:
                allowed = [*(_TERM_KIND), *controls, "tables"] + (["polar"] if coef == "CD" else [])
                raise r.fail(key, f"unknown term; expected one of {', '.join(allowed)}")
    return axes, terms, tables, polar


def _read_engines(r: AircraftReader, data: dict, controls: dict[str, Control]) -> list[Engine]:
    es = data.get("engines", [])
    if not isinstance(es, list):
        raise r.fail("engines", "expected an array of tables ([[engines]])")
    out = []
    for i, e in enumerate(es):
        key = f"engines[{i}]"
        if not isinstance(e, dict):
            raise r.fail(key, "expected a table")
        r.check_keys(e, f"{key}.", {"name", "throttle", "time_constant", "thrust_idle",
                                   "thrust_per_throttle", "density_exponent", "mach_slope",
                                   "direction", "position"},
                     {"name", "throttle", "thrust_per_throttle"})
        V.text(e["name"], r.path, f"{key}.name", AircraftFileError, "the engine's name (a string)")
        thr = e["throttle"]
        if not isinstance(thr, str) or thr not in controls or controls[thr].kind != "throttle":
            throttles = [n for n, c in controls.items() if c.kind == "throttle"]
            raise r.fail(f"{key}.throttle", f"expected the name of a throttle control "
                                            f"({', '.join(throttles) or 'none declared'}), found "
                                            f"{V.describe(thr)}")
        d = r.quantity(e, "direction", ("dimensionless",), f"{key}.direction", required=False,
                       default=np.array([1.0, 0.0, 0.0]), shape=3)
        nd = float(np.linalg.norm(d))
        if nd == 0:
            raise r.fail(f"{key}.direction", "expected a non-zero vector")
        tau = r.quantity(e, "time_constant", ("time",), f"{key}.time_constant", required=False, default=0.0)
        if tau < 0:
            raise r.fail(f"{key}.time_constant", "expected a non-negative time constant")
        out.append(
            Engine(
                name=str(e["name"]),
                throttle=thr,
                time_constant=tau,
                thrust_idle=r.quantity(e, "thrust_idle", ("force",), f"{key}.thrust_idle",
                                       required=False, default=0.0),
                thrust_per_throttle=r.quantity(e, "thrust_per_throttle", ("force",),
                                               f"{key}.thrust_per_throttle"),
                density_exponent=r.quantity(e, "density_exponent", ("dimensionless",),
                                            f"{key}.density_exponent", required=False, default=0.0),
                mach_slope=r.quantity(e, "mach_slope", ("dimensionless",), f"{key}.mach_slope",
                                      required=False, default=0.0),
                direction=d / nd,
                position=r.quantity(e, "position", ("length",), f"{key}.position", required=False,
                                    default=np.zeros(3), shape=3),
            )
        )
    return out


_SIGNAL_KIND = {
    "V": "speed", "alpha": "angle", "beta": "angle", "p": "angular rate", "q": "angular rate",
    "r": "angular rate", "phi": "angle", "theta": "angle", "psi": "angle", "gamma": "angle",
    "h": "length", "nz": "dimensionless", "ay": "speed", "qbar": "pressure", "mach": "dimensionless",
}


def _read_sensors(r: AircraftReader, data: dict) -> dict[str, Sensor]:
    ss = r.table(data, "sensors", required=False)
    out = {}
    for name, s in ss.items():
        key = f"sensors.{name}"
        if not isinstance(s, dict):
            raise r.fail(key, "expected a table")
        r.check_keys(s, f"{key}.", {"signal", "time_constant", "noise_std", "bias"}, {"signal"})
        sig = V.choice(s["signal"], SENSOR_SIGNALS, r.path, f"{key}.signal", AircraftFileError)
        tau = r.quantity(s, "time_constant", ("time",), f"{key}.time_constant", required=False, default=0.0)
        if tau < 0:
            raise r.fail(f"{key}.time_constant", "expected a non-negative time constant")
        kinds = (_SIGNAL_KIND[sig], "dimensionless") if sig == "ay" else (_SIGNAL_KIND[sig],)
        noise = r.quantity(s, "noise_std", kinds, f"{key}.noise_std", required=False, default=0.0)
        bias = r.quantity(s, "bias", kinds, f"{key}.bias", required=False, default=0.0)
        out[name] = Sensor(name=name, signal=sig, time_constant=tau, noise_std=noise, bias=bias)
    return out


_ENVELOPE_KIND = {"alpha_min": "angle", "alpha_max": "angle", "beta_max": "angle", "V_min": "speed",
                  "V_max": "speed", "altitude_min": "length", "altitude_max": "length"}


def aircraft_from_dict(data: dict, path: str = "<dict>") -> Aircraft:
    """Build an :class:`Aircraft` from parsed TOML data, checked (see :mod:`flightsim.validation`).

    Parameters
    ----------
    data : dict
        The parsed file.
    path : str
        Name used in error messages.

    Returns
    -------
    Aircraft

    Raises
    ------
    AircraftFileError
        On any malformed input.
    """
    if not isinstance(data, dict):
        raise AircraftFileError(f"{path}: expected a table at the top level, found {V.describe(data)}")
    V.check_depth(data, path, AircraftFileError)
    try:
        return _aircraft_from_dict(data, path)
    except AircraftFileError:
        raise
    except (ArithmeticError, LookupError, TypeError, ValueError, AttributeError, RecursionError,
            np.linalg.LinAlgError) as exc:
        # the last resort: a check is missing somewhere (the fuzz test fails on this wording)
        raise AircraftFileError(V.one_line(
            f"{path}: unexpected malformed input ({type(exc).__name__}: {str(exc)[:200]}); "
            "expected a file as aircraft/README.md describes")) from None


def _aircraft_from_dict(data: dict, path: str) -> Aircraft:
    r = AircraftReader(path)
    r.check_keys(data, "", _TOP_KEYS, ("format", "name", "mass", "geometry", "controls", "aero"))
    if data["format"] != FORMAT:
        raise r.fail("format", f"expected {FORMAT!r}, found {V.describe(data['format'])}")
    r.string(data, "name", "name", "the aircraft's name (a string)")
    if not isinstance(data.get("description", ""), str):
        raise r.fail("description", f"expected a string, found {V.describe(data['description'])}")
    mass, inertia, cg = _read_mass(r, data)
    g = r.table(data, "geometry")
    r.check_keys(g, "geometry.", {"S", "b", "cbar", "aero_ref"}, {"S", "b", "cbar"})
    S = r.quantity(g, "S", ("area",), "geometry.S")
    b = r.quantity(g, "b", ("length",), "geometry.b")
    cbar = r.quantity(g, "cbar", ("length",), "geometry.cbar")
    for k, v in (("S", S), ("b", b), ("cbar", cbar)):
        if v <= 0:
            raise r.fail(f"geometry.{k}", "expected a positive value")
    aero_ref = r.quantity(g, "aero_ref", ("length",), "geometry.aero_ref", required=False,
                          default=cg.copy(), shape=3)
    controls = _read_controls(r, data)
    axes, terms, tables, polar = _read_aero(r, data, controls)
    if polar is not None and axes == "body":
        raise r.fail("aero.CD.polar", "a drag polar needs stability or wind axes (CL and CD)")
    engines = _read_engines(r, data, controls)
    sensors = _read_sensors(r, data)
    daveml = read_daveml(r, data, axes, controls, {"S": S, "b": b, "cbar": cbar}, _daveml_base(r.path))
    env_t = r.table(data, "envelope", required=False)
    r.check_keys(env_t, "envelope.", set(_ENVELOPE_KIND))
    envelope = {k: r.quantity(env_t, k, (_ENVELOPE_KIND[k],), f"envelope.{k}") for k in env_t}
    ref_t = r.table(data, "reference", required=False)
    reference = {}
    for k in ref_t:  # each key declared, with its unit kind (aircraft_checks.REFERENCE_KINDS)
        kind = checks.reference_kind(k, controls)
        if kind is None:
            raise checks.unknown_reference(k, controls, path, AircraftFileError)
        r.quantity(ref_t, k, (kind,), f"reference.{k}")
        reference[k] = r.quantities[f"reference.{k}"]
    ac = Aircraft(
        name=data["name"],
        description=str(data.get("description", "")),
        path=path,
        mass=mass,
        inertia=inertia,
        cg=cg,
        aero_ref=aero_ref,
        S=S,
        b=b,
        cbar=cbar,
        controls=controls,
        aero_axes=axes,
        terms=terms,
        tables=tables,
        polar=polar,
        engines=engines,
        sensors=sensors,
        envelope=envelope,
        reference=reference,
        quantities=r.quantities,
        daveml=daveml,
    )
    checks.check_consistency(ac, path, AircraftFileError)
    return ac


def _daveml_base(path: str) -> Path:
    """The folder DAVE-ML paths are relative to: the aircraft file's (the shipped aircraft's
    for data that names no file)."""
    return aircraft_dir().resolve() if path == "<dict>" else Path(path).resolve().parent


def aircraft_dir() -> Path:
    """The folder of the aircraft shipped with flightsim."""
    return Path(str(resources.files("flightsim.aircraft")))


def list_aircraft() -> list[str]:
    """Names (file stems) of the shipped aircraft."""
    return sorted(p.stem for p in aircraft_dir().glob("*.toml"))


def resolve_aircraft_path(name_or_path: str | Path) -> Path:
    """A shipped aircraft's name, or a path to a TOML file, as a path."""
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        return p
    cand = aircraft_dir() / f"{name_or_path}.toml"
    if cand.exists():
        return cand
    raise AircraftFileError(
        f"{name_or_path}: no such aircraft file or shipped aircraft; shipped: {', '.join(list_aircraft())}"
    )


def load_aircraft(name_or_path: str | Path) -> Aircraft:
    """Read and check an aircraft file.

    Parameters
    ----------
    name_or_path : str or Path
        A shipped aircraft's name (``"f86"``) or a path to a TOML file.

    Returns
    -------
    Aircraft

    Raises
    ------
    AircraftFileError
        When the file is missing, not TOML, or malformed; the message names the
        file, the key and what was expected.
    """
    p = resolve_aircraft_path(name_or_path)
    if not p.is_file():
        raise AircraftFileError(f"{p}: no such file")
    text = V.read_text(p, AircraftFileError, "TOML")
    data = V.parse_toml(text, str(p), AircraftFileError)
    return aircraft_from_dict(data, path=str(p))
