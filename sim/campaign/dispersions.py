"""Dispersion files: what a campaign varies, by how much, and on whose authority.

A dispersion file is TOML (``format = "flightsim-dispersions-1"``)::

    format = "flightsim-dispersions-1"
    scenario = "x15-lateral-decoupling"
    description = "..."

    [turbulence]                      # optional: gusts in every flight
    form = "dryden"                   # or "von_karman" (MIL-HDBK-1797)
    length_ft = 1750.0                # optional, default per form (1,750 / 2,500 ft)
    source = "MIL-HDBK-1797 ..."

    [[dispersion]]
    target = "aero.Cn.beta"           # what is varied (see TARGETS)
    distribution = "normal"           # normal | uniform | truncnormal | constant | integer
    mode = "relative"                 # relative: nominal * (1 + x); absolute: nominal + x
    std = 0.10                        # normal: mean (default 0), std; uniform: low, high;
                                      # truncnormal: mean, std, low, high; constant: value;
                                      # integer: low, high (whole, each equally likely)
    unit = "1"                        # of x (absolute mode): deg, rad, deg/s, s, frames, ft, ...
    source = "..."                    # or: assumed = "the reason"

Targets (``target``):

* ``aero.<coefficient>.<variable>``: a term of the aircraft's ``[aero]`` (``aero.Cl.beta``);
  ``aero.<coefficient>.tables[<i>]``: its i-th ``[[aero.<coefficient>.tables]]``, every value
  scaled (relative) or offset (absolute, in the table's units: per rad for a table multiplied by
  an angle);
* ``mass.mass``, ``mass.Ixx``, ``mass.Iyy``, ``mass.Izz``, ``mass.Ixz``; ``mass.cg_x|cg_y|cg_z``
  (absolute, ft: moves the CG against the aero reference point and the engines);
* ``actuator.<control>.time_constant`` (s), ``.rate_limit`` (deg/s), ``.position_limit``
  (relative: scales min and max; absolute: widens both, deg);
* ``engine.<name>.time_constant`` (s; an engine that has a lag);
* ``sensor.<measurement>.bias``, ``.noise_std`` (the autopilot's measurement units: rad, deg,
  rad/s, deg/s, ...), ``.lag`` (s, a first-order filter at the control rate);
  ``sensor.delay`` (s, frames or steps, every measurement; fractions interpolate between frames);
* ``computation.delay`` (s, frames or steps): the controller's output reaches the actuators this
  late (whole steps through a FIFO of outputs, fractions as a hold inside the step);

  (a delay's ``frames`` are control periods, its ``steps`` the simulation steps of the case's
  ``dt``: the same at one step a frame, half a frame on a stock JSBSim plant at 400 Hz);
* ``initial.<p|q|r|phi|theta|psi|alpha|beta|V|altitude>``: offsets from trim (absolute);
* ``wind.north|east|down`` (ft/s, steady, absolute);
* ``turbulence.sigma`` (ft/s), ``turbulence.length`` (ft; relative or absolute).

A case on a stock JSBSim plant (:func:`is_jsbsim`) takes only :data:`JSBSIM_TARGETS`
(``mass.fuel`` in lb or relative to the load; a computation delay whose every draw is whole
JSBSim steps, a fraction of a control period when there are several steps to one); any other
target is an error saying why (the model lives in its XML files).

Sample ``k`` of seed ``S`` draws its parameters, in file order, from
``numpy.random.default_rng([S, k, 0])`` and its flights' random inputs (noise, gusts) from
``default_rng([S, k, 1])``, the same for every leg of the sample (common random numbers): it
depends on (S, k) alone, whatever the chunking.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.stats
from flightsim import validation as V
from flightsim.campaign.turbulence import DEFAULT_LENGTH_FT, FORMS
from flightsim.core.units import DEG

FORMAT = "flightsim-dispersions-1"
DISTRIBUTIONS = {"normal": ("std",), "uniform": ("low", "high"), "truncnormal": ("std", "low", "high"),
                 "constant": ("value",), "integer": ("low", "high")}
_OPTIONAL = {"normal": ("mean",), "truncnormal": ("mean",), "uniform": (), "constant": (), "integer": ()}
#: the largest bound of an ``integer`` distribution (whole numbers a float holds exactly)
_INT_MAX = 2.0**52
#: unit -> (dimension, factor to internal units)
UNITS = {"1": ("1", 1.0), "rad": ("angle", 1.0), "deg": ("angle", DEG), "rad/s": ("rate", 1.0),
         "deg/s": ("rate", DEG), "s": ("time", 1.0), "ms": ("time", 1e-3), "frames": ("frames", 1.0),
         "steps": ("steps", 1.0), "ft": ("length", 1.0), "ft/s": ("speed", 1.0), "slug": ("mass", 1.0),
         "slug*ft^2": ("inertia", 1.0), "1/rad": ("1/angle", 1.0), "1/deg": ("1/angle", 1 / DEG),
         "lb": ("weight", 1.0)}
_INITIAL = {"p": "rate", "q": "rate", "r": "rate", "phi": "angle", "theta": "angle", "psi": "angle",
            "alpha": "angle", "beta": "angle", "V": "speed", "altitude": "length"}
_MEAS_DIM = {"rad": "angle", "rad/s": "rate", "ft/s": "speed", "ft": "length", "1": "1",
             "ft/s^2": "1", "psf": "1"}


class DispersionError(ValueError):
    """A dispersion file that does not parse or does not fit its scenario (one line)."""


@dataclass(frozen=True)
class Dispersion:
    """One dispersed parameter.

    ``x`` is drawn from the distribution (in internal units after ``unit``); the parameter is
    ``nominal * (1 + x)`` (relative) or ``nominal + x`` (absolute).
    """

    target: str
    distribution: str
    mode: str
    args: dict
    unit: str
    source: str

    @property
    def column(self) -> str:
        """Its column name in ``samples.parquet``."""
        return self.target

    def draw(self, rng: np.random.Generator) -> float:
        """One value of ``x`` (internal units), from ``rng``."""
        a = self.args
        f = UNITS[self.unit][1]
        if self.distribution == "normal":
            return f * (a.get("mean", 0.0) + a["std"] * rng.standard_normal())
        if self.distribution == "uniform":
            return f * (a["low"] + (a["high"] - a["low"]) * rng.random())
        if self.distribution == "truncnormal":
            m, s = a.get("mean", 0.0), a["std"]
            lo, hi = (a["low"] - m) / s, (a["high"] - m) / s
            z = scipy.stats.truncnorm.ppf(rng.random(), lo, hi)
            return f * (m + s * float(z))
        if self.distribution == "integer":
            return f * (a["low"] + float(rng.integers(0, int(a["high"] - a["low"]) + 1)))
        return f * a["value"]

    def describe(self) -> str:
        """One line, in the file's own terms: ``normal, std 0.1 deg`` (``relative`` when it is)."""
        args = ", ".join(f"{k} {v:g}" for k, v in self.args.items())
        unit = "" if self.mode == "relative" or self.unit == "1" else f" {self.unit}"
        return f"{self.distribution}, {args}{unit}" + (" (relative)" if self.mode == "relative" else "")


@dataclass
class Dispersions:
    """A parsed, checked dispersion file."""

    path: str
    scenario: str
    description: str
    items: list[Dispersion]
    turbulence: dict | None = None
    raw: dict = field(default_factory=dict, repr=False)

    @property
    def columns(self) -> list[str]:
        return [d.column for d in self.items]

    def sample(self, seed: int, k: int) -> dict[str, float]:
        """The drawn ``x`` of every dispersion of sample ``k`` (file order), by column."""
        rng = np.random.default_rng([int(seed), int(k), 0])
        return {d.column: d.draw(rng) for d in self.items}


def _fail(path, where: str, why: str):
    raise DispersionError(f"{path}: {where}: {why}")


def _number(path, where, key, v) -> float:
    try:
        ok = not isinstance(v, bool) and isinstance(v, int | float) and math.isfinite(v)
    except OverflowError:  # an int too big for a float
        ok = False
    if not ok:
        _fail(path, where, f"'{key}' must be a finite number, got {V.describe(v)}")
    return float(v)


def _shown(v) -> str:
    """A value for a message: a string quoted, anything else described (a list, a table, ...)."""
    return repr(v) if isinstance(v, str) and len(v) <= 80 else V.describe(v)


def _text(v) -> bool:
    return isinstance(v, str) and bool(v.strip())


#: what a stock JSBSim plant takes (its model lives in its XML files; the rest is refused)
JSBSIM_TARGETS = ("computation.delay, sensor.<measurement>.bias|noise_std|lag, sensor.delay, "
                  "initial.beta|phi|p|r, wind.north|east|down, mass.fuel")
_JSBSIM_WHY = {"aero": "its aerodynamic coefficients and tables live in its XML files",
               "mass": "its mass, inertia and CG live in its XML files (mass.fuel changes the tanks' "
                       "contents)",
               "actuator": "its actuators live in its FCS XML files",
               "engine": "its engines live in its XML files",
               "turbulence": "the campaign does not drive JSBSim's own turbulence models",
               "sensor": "sensor targets are sensor.<measurement>.bias|noise_std|lag and sensor.delay",
               "initial": "its trim restarts with offsets of beta, phi, p and r only"}
#: a stock model whose tanks hold less than this (lb) has no fuel to disperse (the X15 carries 6 lb)
JSBSIM_FUEL_MIN_LB = 100.0


def is_jsbsim(case) -> bool:
    """A case flown on a stock JSBSim plant (:class:`flightsim.scenario.campaign.JSBSimCampaignCase`)."""
    return getattr(case, "plant", "kernel") == "jsbsim"


def _jsbsim_target(target: str, case) -> tuple[str, tuple[str, ...]]:
    parts = target.split(".")
    head = parts[0]
    if head == "computation" and parts[1:] == ["delay"]:
        return "delay", ("absolute",)
    if head == "sensor" and parts[1:] == ["delay"]:
        return "delay", ("absolute",)
    if head == "sensor" and len(parts) == 3 and parts[2] in ("bias", "noise_std", "lag"):
        meas = case.autopilot.measurements
        if parts[1] not in meas:
            raise KeyError(f"the law measures no {parts[1]!r}; it measures {', '.join(meas)}")
        return ("time" if parts[2] == "lag" else f"measurement:{parts[1]}"), ("absolute",)
    if head == "initial" and len(parts) == 2 and parts[1] in ("beta", "phi", "p", "r"):
        return _INITIAL[parts[1]], ("absolute",)
    if head == "wind" and len(parts) == 2 and parts[1] in ("north", "east", "down"):
        return "speed", ("absolute",)
    if target == "mass.fuel":
        if case.fuel_lb < JSBSIM_FUEL_MIN_LB:
            raise KeyError(f"the stock {case.stock}'s tanks hold {case.fuel_lb:g} lb at the trim: no fuel "
                           f"to disperse (at least {JSBSIM_FUEL_MIN_LB:g} lb)")
        return "weight", ("relative", "absolute")
    why = _JSBSIM_WHY.get(head, "unknown target")
    raise KeyError(f"a stock JSBSim plant (jsbsim:{case.stock}) cannot take {target}: {why}; it takes "
                   f"{JSBSIM_TARGETS}")


def _jsbsim_delay_whole(d: dict, dist: str, unit: str, period: float, step: float) -> bool:
    """Every draw of a computation delay is a whole number of JSBSim steps (the runner writes the
    law's output before a step; anything between would need rounding, which the campaign never
    does). ``period``: the control period; ``step``: JSBSim's, s."""
    f = delay_seconds(unit, UNITS[unit][1], period, step) / step  # one unit of the file, in steps

    def whole(v: float) -> bool:
        return abs(v - round(v)) <= 1e-9 * max(1.0, abs(v))

    if dist == "constant":
        return whole(d["value"] * f)
    if dist == "integer":
        return whole(f) and whole(d["low"] * f)
    return False


def delay_seconds(unit: str, x: float, period: float, step: float) -> float:
    """A drawn delay ``x`` (in its entry's ``unit``: s or ms, already in s; ``frames``, control
    periods of ``period`` s; ``steps``, simulation steps of ``step`` s) in seconds."""
    if unit == "frames":
        return x * period
    if unit == "steps":
        return x * step
    return x


@dataclass(frozen=True)
class SensorDraw:
    """A sample's ``sensor.*`` values, per measurement of the law: ``bias`` and ``noise_std``
    (its units), the first-order lags as per-frame gains ``lag_a`` (1: none), and the delay of
    every measurement, control frames."""

    bias: np.ndarray
    noise_std: np.ndarray
    lag_a: np.ndarray
    delay_frames: float


def sensor_draw(disp: Dispersions, x: dict, measurements, period: float, step: float,
                longest_s: float) -> SensorDraw:
    """The ``sensor.*`` entries of ``disp`` with the drawn ``x``, for a law measuring
    ``measurements`` every ``period`` s over simulation steps of ``step`` s; a delay is at most
    ``longest_s`` (a longer one acts as that one: the sensors never report). A lag of tau is
    sampled at the control rate, exactly for a measurement held over the frame:
    ``a = 1 - exp(-period / tau)``. The compiled kernel and a stock JSBSim plant share it."""
    meas = list(measurements)
    bias, std, lag = np.zeros(len(meas)), np.zeros(len(meas)), np.zeros(len(meas))
    delay = 0.0
    for d in disp.items:
        p = d.target.split(".")
        if p[0] != "sensor":
            continue
        v = x[d.column]
        if p[1] == "delay":
            delay = min(max(delay_seconds(d.unit, v, period, step), 0.0), longest_s) / period
            continue
        j = meas.index(p[1])
        if p[2] == "bias":
            bias[j] = v
        elif p[2] == "noise_std":
            std[j] = abs(v)
        else:
            lag[j] = max(v, 0.0)
    lag_a = np.where(lag > 0, 1.0 - np.exp(-period / np.maximum(lag, 1e-300)), 1.0)
    return SensorDraw(bias, std, lag_a, delay)


def _a(word: str) -> str:
    return "an" if word[:1] in "aeiou" else "a"


def _n_tables(ac, coef: str) -> int:
    return sum(t.coefficient == coef for t in ac.tables)


def aero_table(ac, coef: str, var: str):
    """The aircraft's table ``aero.<coef>.tables[<i>]`` (its i-th table of ``coef``, as its file
    names it), or None when ``var`` is no ``tables[i]``; KeyError for an index it does not have."""
    m = re.fullmatch(r"tables\[(\d+)\]", var)
    if m is None:
        return None
    mine = [t for t in ac.tables if t.coefficient == coef]
    i = int(m.group(1))
    if i >= len(mine):
        raise KeyError(f"{ac.name} has {len(mine)} table(s) of {coef}: aero.{coef}.tables[0] to "
                       f"[{len(mine) - 1}]" if mine else f"{ac.name} has no table of {coef}")
    return mine[i]


def target_dimension(target: str, case) -> tuple[str, tuple[str, ...]]:
    """``(dimension, modes allowed)`` of a target on a campaign case; raises KeyError with why."""
    if is_jsbsim(case):
        return _jsbsim_target(target, case)
    parts = target.split(".")
    head = parts[0]
    ac = case.params.aircraft
    if head == "aero" and len(parts) == 3:
        coef, var = parts[1], parts[2]
        table = aero_table(ac, coef, var)
        if table is not None:  # its values scaled (relative) or offset (absolute), every one alike
            var = table.multiplier
        elif coef not in ac.terms or var not in ac.terms[coef]:
            known = [f"aero.{c}.{v}" for c, b in ac.terms.items() for v in b]
            known += [f"aero.{c}.tables[{i}]" for c in ac.terms for i in range(_n_tables(ac, c))]
            raise KeyError(f"{ac.name} has no aero term {coef}.{var}; its terms: {', '.join(known)}")
        dim = "1/angle" if var in ("alpha", "beta") or var in ac.controls else "1"
        return dim, ("relative", "absolute")
    if head == "mass" and len(parts) == 2:
        if parts[1] == "mass":
            return "mass", ("relative", "absolute")
        if parts[1] in ("Ixx", "Iyy", "Izz", "Ixz"):
            return "inertia", ("relative", "absolute")
        if parts[1] in ("cg_x", "cg_y", "cg_z"):
            return "length", ("absolute",)
        raise KeyError("mass targets: mass, Ixx, Iyy, Izz, Ixz, cg_x, cg_y, cg_z")
    if head == "actuator" and len(parts) == 3:
        c = ac.controls.get(parts[1])
        if c is None or c.actuator is None:
            with_act = [n for n, cc in ac.controls.items() if cc.actuator is not None]
            raise KeyError(f"{ac.name} has no actuator on {parts[1]!r}; actuators: {', '.join(with_act)}")
        dims = {"time_constant": "time", "rate_limit": "rate", "position_limit": "angle"}
        if parts[2] not in dims:
            raise KeyError(f"actuator targets: {', '.join(dims)}")
        if parts[2] == "time_constant" and c.actuator.order != 1:
            raise KeyError(f"actuator {parts[1]} is of order {c.actuator.order}: only first-order "
                           "time constants can be dispersed")
        return dims[parts[2]], ("relative", "absolute")
    if head == "engine" and len(parts) == 3:
        names = [e.name for e in ac.engines if e.time_constant > 0]
        if parts[1] not in names or parts[2] != "time_constant":
            raise KeyError(f"engine targets: engine.<name>.time_constant for engines with a lag "
                           f"({', '.join(names) or 'none'})")
        return "time", ("relative", "absolute")
    if head == "sensor":
        if parts[1:] == ["delay"]:
            return "delay", ("absolute",)
        if len(parts) == 3:
            meas = case.autopilot.measurements
            if parts[1] not in meas:
                raise KeyError(f"the law measures no {parts[1]!r}; it measures {', '.join(meas)}")
            if parts[2] == "lag":
                return "time", ("absolute",)
            if parts[2] in ("bias", "noise_std"):
                return f"measurement:{parts[1]}", ("absolute",)
            raise KeyError("sensor targets: sensor.<measurement>.bias|noise_std|lag, sensor.delay")
        raise KeyError("sensor targets: sensor.<measurement>.bias|noise_std|lag, sensor.delay")
    if head == "computation" and parts[1:] == ["delay"]:
        return "delay", ("absolute",)
    if head == "initial" and len(parts) == 2 and parts[1] in _INITIAL:
        return _INITIAL[parts[1]], ("absolute",)
    if head == "wind" and len(parts) == 2 and parts[1] in ("north", "east", "down"):
        return "speed", ("absolute",)
    if head == "turbulence" and len(parts) == 2 and parts[1] in ("sigma", "length"):
        return ("speed" if parts[1] == "sigma" else "length"), ("relative", "absolute")
    raise KeyError("unknown target; expected aero.C.var, mass.*, actuator.CONTROL.*, engine.NAME."
                   "time_constant, sensor.*, computation.delay, initial.*, wind.*, turbulence.*")


def _unit_fits(unit: str, dim: str, case, target: str) -> bool:
    udim = UNITS[unit][0]
    if dim == "delay":
        return udim in ("time", "frames", "steps")
    if dim.startswith("measurement:"):
        name = target.split(".")[1]
        mu = case.measurement_units.get(name, "1")
        return udim == _MEAS_DIM.get(mu, "1")
    return udim == dim


def load(path: str | Path, case) -> Dispersions:
    """Read and check a dispersion file against a campaign case (its aircraft and law).

    Raises
    ------
    DispersionError
        One line naming the file and the key at fault.
    """
    path = Path(path)
    text = V.read_text(path, DispersionError, "dispersion")
    return from_dict(V.parse_toml(text, str(path), DispersionError), case, path)


def from_dict(raw, case, path: str | Path) -> Dispersions:
    """:func:`load` of data already parsed from the file ``path`` (named in the errors)."""
    if not isinstance(raw, dict):
        _fail(path, "(top level)", f"expected a table, found {V.describe(raw)}")
    V.check_depth(raw, str(path), DispersionError)
    try:
        return _from_dict(raw, case, Path(path))
    except DispersionError:
        raise
    except (ArithmeticError, LookupError, TypeError, ValueError, AttributeError, RecursionError) as exc:
        # the last resort: a check is missing somewhere (the fuzz test fails on this wording)
        raise DispersionError(V.one_line(
            f"{path}: unexpected malformed input ({type(exc).__name__}: {str(exc)[:200]}); "
            "expected a file as scenarios/CAMPAIGNS.md describes")) from None


def _from_dict(raw: dict, case, path: Path) -> Dispersions:
    allowed_top = {"format", "scenario", "description", "turbulence", "dispersion"}
    for k in raw:
        if k not in allowed_top:
            _fail(path, k, f"unknown key; expected {', '.join(sorted(allowed_top))}")
    if raw.get("format") != FORMAT:
        _fail(path, "format", f"expected {FORMAT!r}, got {_shown(raw.get('format'))}")
    scen = raw.get("scenario")
    if scen != case.scenario:
        _fail(path, "scenario", f"the file is for {_shown(scen)}, the campaign flies {case.scenario!r}")
    turb = raw.get("turbulence")
    if turb is not None:
        if not isinstance(turb, dict):
            _fail(path, "turbulence", "expected a table")
        for k in turb:
            if k not in ("form", "length_ft", "sigma_ft_s", "source", "assumed"):
                _fail(path, f"turbulence.{k}", "unknown key; expected form, length_ft, sigma_ft_s, "
                                               "source or assumed")
        if not isinstance(turb.get("form"), str) or turb["form"] not in FORMS:
            _fail(path, "turbulence.form", f"expected one of {', '.join(FORMS)}, got {turb.get('form')!r}")
        turb = dict(turb)
        turb["length_ft"] = _number(path, "turbulence", "length_ft",
                                    turb.get("length_ft", DEFAULT_LENGTH_FT[turb["form"]]))
        turb["sigma_ft_s"] = _number(path, "turbulence", "sigma_ft_s", turb.get("sigma_ft_s", 0.0))
        if turb["length_ft"] <= 0 or turb["sigma_ft_s"] < 0:
            _fail(path, "turbulence", "length_ft must be > 0 and sigma_ft_s >= 0")
        if not (_text(turb.get("source")) or _text(turb.get("assumed"))):
            _fail(path, "turbulence", "needs 'source' or 'assumed' (with the reason)")
        if is_jsbsim(case):
            _fail(path, "turbulence", f"a stock JSBSim plant (jsbsim:{case.stock}) cannot take it: "
                                      f"{_JSBSIM_WHY['turbulence']}; it takes {JSBSIM_TARGETS}")
    items = []
    seen = set()
    entries = raw.get("dispersion", [])
    if not isinstance(entries, list):
        _fail(path, "dispersion", "expected an array of tables ([[dispersion]])")
    for i, d in enumerate(entries):
        where = f"dispersion[{i}]"
        if not isinstance(d, dict):
            _fail(path, where, "expected a table")
        target = d.get("target")
        if not isinstance(target, str):
            _fail(path, where, "'target' is missing")
        where = f"dispersion[{i}] ({target})"
        if target in seen:
            _fail(path, where, "target dispersed twice")
        seen.add(target)
        try:
            dim, modes = target_dimension(target, case)
        except KeyError as exc:
            _fail(path, f"{where}.target", exc.args[0])
        if target.startswith("turbulence.") and turb is None:
            _fail(path, f"{where}.target", "a turbulence target needs a [turbulence] table (its form)")
        dist = d.get("distribution")
        if not isinstance(dist, str) or dist not in DISTRIBUTIONS:
            _fail(path, f"{where}.distribution", f"expected one of {', '.join(DISTRIBUTIONS)}, got {dist!r}")
        mode = d.get("mode", "absolute")
        if mode not in modes:
            _fail(path, f"{where}.mode", f"expected {' or '.join(modes)}, got {mode!r}")
        unit = d.get("unit", "1")
        if not isinstance(unit, str) or unit not in UNITS:
            _fail(path, f"{where}.unit", f"unknown unit {unit!r}; known: {', '.join(UNITS)}")
        if mode == "relative" and unit != "1":
            _fail(path, f"{where}.unit", "a relative dispersion is a fraction: unit '1'")
        if mode == "absolute" and not _unit_fits(unit, dim, case, target):
            _fail(path, f"{where}.unit", f"{unit!r} does not measure {target} ({dim})")
        if unit == "frames" and case.autopilot is None:
            _fail(path, f"{where}.unit", "frames need a control rate")
        allowed = {"target", "distribution", "mode", "unit", "source", "assumed",
                   *DISTRIBUTIONS[dist], *_OPTIONAL[dist]}
        for k in d:
            if k not in allowed:
                _fail(path, f"{where}.{k}", f"unknown key for a {dist} distribution; expected "
                                            f"{', '.join(sorted(allowed))}")
        args = {}
        for k in DISTRIBUTIONS[dist]:
            if k not in d:
                _fail(path, where, f"a {dist} distribution needs '{k}'")
            args[k] = _number(path, where, k, d[k])
        for k in _OPTIONAL[dist]:
            if k in d:
                args[k] = _number(path, where, k, d[k])
        if "std" in args and args["std"] <= 0:
            _fail(path, f"{where}.std", "must be > 0")
        if dist == "integer":
            if not all(abs(args[k]) <= _INT_MAX and args[k] == math.floor(args[k]) for k in ("low", "high")):
                _fail(path, where, f"an integer distribution needs whole 'low' and 'high' within "
                                   f"+-2^52, got {args['low']:g} and {args['high']:g}")
            if not args["low"] <= args["high"]:
                _fail(path, where, "'low' must not exceed 'high'")
        elif "low" in args and not args["low"] < args["high"]:
            _fail(path, where, "'low' must be below 'high'")
        if dist == "truncnormal" and not args["low"] <= args.get("mean", 0.0) <= args["high"]:
            _fail(path, where, "the mean must lie within [low, high]")
        if target == "computation.delay" and is_jsbsim(case) and not _jsbsim_delay_whole(
                args, dist, unit, case.autopilot.dt, case.dt):
            spf = round(case.autopilot.dt / case.dt)
            _fail(path, where, f"a stock JSBSim plant delays the law's output by whole JSBSim steps "
                               f"({1e3 * case.dt:g} ms, {spf} per control period): {_a(dist)} {dist} delay "
                               f"in {unit} draws fractions of one; use a constant, or an integer "
                               "distribution of whole frames or steps")
        src = d.get("source")
        assumed = d.get("assumed")
        if not _text(src) and not _text(assumed):
            _fail(path, where, "needs 'source', or 'assumed' with the reason (text)")
        source = src if _text(src) else f"assumed: {assumed}"
        items.append(Dispersion(target, dist, mode, args, unit, source))
    return Dispersions(str(path), scen, str(raw.get("description", "")), items, turb, raw)
