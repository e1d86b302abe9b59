"""NASA's NESC atmospheric check-cases: definitions, flights, NESC-format CSVs, comparison, plots.

The NASA Engineering and Safety Center compared six independent 6-DOF simulations on fifteen
atmospheric cases (NASA/TM-2015-218675, Murri, Jackson and Shelton, "Check-cases for
verification of 6-degree-of-freedom flight vehicle simulations", 2015). This module flies them
with flightsim's one dynamics function and compares the result with the participants' spread.

* :func:`load_cases` reads the case definitions (``aircraft/nesc/cases.toml``, the cases
  restated as data) into :class:`CaseDef` objects.
* :func:`fly_case` flies one case and returns a :class:`Trajectory` with the NESC column names
  and units at 10 Hz (:func:`write_csv`).
* :func:`load_reference` reads the participants' trajectories, :func:`compare` checks every
  shared signal against their mean with their own largest deviation as the band, and
  :func:`plot_overlay` draws one PNG per case.

Two flight paths, one set of equations
--------------------------------------
The sphere and brick cases (1 to 10) are aircraft the compiled kernel expresses directly
(:func:`kernel_vehicle`, built from the DAVE-ML models' constants): they fly with the compiled
RK4 of :func:`flightsim.core.simulate.simulate`.

The F-16 (cases 11 to 16) is a DAVE-ML package (aerodynamics, propulsion, inertia, control
laws). The cases fly it on the *same* dynamics function through the kernel's external
force/moment slot (``flightsim.core.dynamics.P_FEXT``), with its control law evaluated at every RK
stage as the package intends: at every RK4 stage :func:`fly_external` evaluates the kernel
for the air data and attitude, hands them to an :class:`ExternalForceModel` (here
:class:`F16Model`: control law, aero and thrust from the DAVE-ML files, compiled to tapes by
:mod:`flightsim.daveml.tape` where they compile, forces moved from the moment reference
centre to the CG), writes the force and moment into the slot, and evaluates the kernel again
for the state derivative. (The aircraft users fly, ``aircraft/f16.toml``, runs the same aero
and thrust tapes inside the kernel; its forces equal :class:`F16Model`'s.) The integrator is a
Python RK4 with the same tableau as the compiled one. :class:`DaveMLBrick` flies the brick the same way, which
tests check against the compiled path.

How the cases are set up (where the case file leaves a choice)
----------------------------------------------------------------
* Initial conditions are geodetic position, Earth-relative NED velocity, local Euler angles and
  inertial body rates, as the case file gives them (:func:`flightsim.core.state.make_geodetic_state`).
* Trimmed F-16 starts: the trim (:func:`trim_f16`: pitch, trimmed throttle and trimmed stick
  for zero body-axis u, w and q derivatives) starts the body at rest relative to the local
  horizon, i.e. with inertial rates equal to the Earth rate plus the transport rate (the
  participants 4 and 5 of case 11 start so; zero inertial rates, as cases.toml restates them,
  would start a 0.0016 deg/s pitch-up against the trim).
* The autopilot cases (13.x, 15, 16) re-trim with the autopilot engaged (its inputs at t = 0),
  so that the control law's fixed design point (trimmed alpha and theta 2.6538 deg, not this
  trim's 2.6389 deg) is absorbed into the trim inputs and the autopilot engages without a
  transient; keasCmd is the trim's equivalent airspeed, altCmd its altitude, the base course
  its heading. Commands step at exactly 5, 15 or 20 s and are held over each RK4 step; the
  static control law itself is evaluated at every RK4 stage (a continuous law).
* Case 12 (Mach 2) is not flown: the package's aerodynamics are subsonic.
* Steps (:data:`DEFAULT_DT`): 1 ms for the kernel cases, 5 ms for the F-16.

Comparison (:func:`compare`)
----------------------------
A signal passes when, over the whole case, our deviation from the participants' mean stays
within a band plus a round-off floor of 1e-9 times the signal's largest magnitude (at least
1e-9 in its unit). The verdict's band (``rule="others"``, leave-one-out) is each participant's
largest deviation from the mean of the *other* participants: our deviation is measured from a
mean we are not part of, and this measures them the same way. The data README's literal rule
(``rule="mean"``, each participant against the mean of all, itself included) shrinks a
participant's deviation by (n - 1)/n: where only two participants share a signal its band is
half their gap, and a simulation identical to either of them sits exactly on its edge (the F-16
cases 11, 13.1 and 13.3 fail it on such signals while tracking sim_05 to about a tenth of the
band; both rules are reported). Angles that wrap (yaw, roll, longitude) are compared modulo 360
deg; the comparison also names the participant our trajectory is closest to.
"""

from __future__ import annotations

import csv
import io
import lzma
import math
import re
import time
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np
from flightsim.core import dynamics as dyn
from flightsim.core import integrate
from flightsim.core.atmosphere import RHO_SL_SLUG_FT3
from flightsim.core.earth import Planet, eci_from_ecef
from flightsim.core.model import Aircraft, Control, aircraft_dir
from flightsim.core.params import Environment, Params, build
from flightsim.core.simulate import simulate
from flightsim.core.state import dcm_from_quaternion, make_geodetic_state
from flightsim.core.units import DEG, KT_TO_FT_S
from flightsim.daveml.parse import DaveMLModel, load_daveml
from flightsim.daveml.tape import TapeError, TapePart, compile_tape
from flightsim.jit import typed

__all__ = [
    "CASE_IDS",
    "FLOWN_CASES",
    "CaseComparison",
    "CaseDef",
    "DaveMLBrick",
    "ExternalForceModel",
    "F16Model",
    "InitialCondition",
    "NescError",
    "SignalComparison",
    "Trajectory",
    "Wind",
    "compare",
    "default_reference_dir",
    "reference_values",
    "fly_case",
    "fly_external",
    "kernel_vehicle",
    "load_cases",
    "load_reference",
    "nesc_dir",
    "plot_overlay",
    "trim_f16",
    "write_csv",
]


class NescError(ValueError):
    """A malformed case file, an unknown case, or a case that cannot be flown."""


def nesc_dir() -> Path:
    """The folder of the NESC models and case definitions shipped with flightsim."""
    return aircraft_dir() / "nesc"


def default_reference_dir() -> Path | None:
    """The participants' trajectories kept with the tests (a source checkout), or None."""
    p = Path(__file__).resolve().parents[2] / "tests" / "data" / "nesc" / "reference"
    return p if p.is_dir() else None


# --- case definitions ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Wind:
    """The wind of a case: ``ned_ft_s + shear_ned_1_s * altitude`` (NED, ft/s; shear per ft)."""

    ned_ft_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    shear_ned_1_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    description: str = "still air"


@dataclass(frozen=True)
class InitialCondition:
    """A case's initial state as the NESC data give it (deg, ft, ft/s, deg/s).

    ``pitch_deg`` is None for trimmed cases (the trim finds it).
    """

    latitude_deg: float
    longitude_deg: float
    altitude_msl_ft: float
    v_ned_ft_s: tuple[float, float, float]
    roll_deg: float
    pitch_deg: float | None
    yaw_deg: float
    rates_inertial_deg_s: tuple[float, float, float]


@dataclass(frozen=True)
class CaseDef:
    """One NESC check-case.

    Attributes
    ----------
    id : str
        ``"01"`` .. ``"11"``, ``"12"``, ``"13.1"`` .. ``"13.4"``, ``"15"``, ``"16"``.
    title, verifies, notes, control, trim : str
        As in the case file.
    planet : Planet
    planet_key : str
        The planet's key in the case file.
    wind : Wind
    vehicle : str
        ``"sphere"``, ``"dragless_sphere"``, ``"brick"`` or ``"f16"``.
    vehicle_data : dict
        The case file's vehicle table with this case's overrides applied.
    duration_s : float
    initial : InitialCondition
        Of this case, or of the case it starts from (``initial_from``).
    initial_from : str or None
    shared : bool
        True when the participants' trajectories are shared (``reference = "shared"``).
    """

    id: str
    title: str
    verifies: str
    planet: Planet
    planet_key: str
    wind: Wind
    vehicle: str
    vehicle_data: dict
    duration_s: float
    initial: InitialCondition
    initial_from: str | None = None
    shared: bool = False
    notes: str = ""
    control: str = ""
    trim: str = ""

    @property
    def reference_prefix(self) -> str:
        """The reference folder's prefix, e.g. ``Atmos_13p1_``."""
        return "Atmos_" + self.id.replace(".", "p") + "_"


#: every case of the data, in order
CASE_IDS = ("01", "02", "03", "04", "05", "06", "07", "08", "09", "10", "11", "12", "13.1", "13.2",
            "13.3", "13.4", "15", "16")
#: the cases flightsim flies (12 is Mach 2, beyond the F-16 package's subsonic aerodynamics)
FLOWN_CASES = tuple(c for c in CASE_IDS if c != "12")
_NOT_FLOWN = {"12": "case 12 is Mach 2; the NESC F-16 package's aerodynamics are subsonic "
                    "(Nguyen's low-speed data) and its README limits the envelope to about Mach 0.5"}


def _planet_from_table(key: str, t: Mapping) -> Planet:
    a = t.get("equatorial_radius_ft", t.get("radius_ft"))
    if a is None or "GM_ft3_s2" not in t or "rotation_rate_rad_s" not in t:
        raise NescError(f"planets.{key}: expected radius_ft or equatorial_radius_ft, GM_ft3_s2 and "
                        "rotation_rate_rad_s")
    j2 = float(t.get("J2", 0.0)) if t.get("gravity") == "J2" else 0.0
    return Planet(name=key, description=str(t.get("model", key)), equatorial_radius_ft=float(a),
                  flattening=float(t.get("flattening", 0.0)),
                  rotation_rate_rad_s=float(t["rotation_rate_rad_s"]),
                  gm_ft3_s2=float(t["GM_ft3_s2"]), j2=j2)


_WIND_AT = re.compile(r"wind_(north|east|down)_ft_s_at_(-?\d+(?:\.\d+)?)_ft$")
_AXIS = {"north": 0, "east": 1, "down": 2}


def _wind(w, cid: str) -> Wind:
    if w == "still air":
        return Wind()
    if not isinstance(w, Mapping):
        raise NescError(f"cases.{cid}.winds: expected 'still air' or a table, got {w!r}")
    base = [float(w.get(f"wind_{k}_ft_s", 0.0)) for k in _AXIS]
    shear = [0.0, 0.0, 0.0]
    points: dict[int, list[tuple[float, float]]] = {}
    for k, v in w.items():
        m = _WIND_AT.match(k)
        if m:
            points.setdefault(_AXIS[m.group(1)], []).append((float(m.group(2)), float(v)))
    for axis, pts in points.items():
        if len(pts) != 2 or pts[0][0] == pts[1][0]:
            raise NescError(f"cases.{cid}.winds: a linear wind needs two altitudes per component")
        (h0, w0), (h1, w1) = pts
        shear[axis] = (w1 - w0) / (h1 - h0)
        base[axis] = w0 - shear[axis] * h0
    return Wind(tuple(base), tuple(shear), str(w.get("model", "wind")))


def _initial(t: Mapping, cid: str) -> InitialCondition:
    try:
        return InitialCondition(
            latitude_deg=float(t["latitude_deg"]), longitude_deg=float(t["longitude_deg"]),
            altitude_msl_ft=float(t["altitude_msl_ft"]),
            v_ned_ft_s=(float(t["v_north_ft_s"]), float(t["v_east_ft_s"]), float(t["v_down_ft_s"])),
            roll_deg=float(t["roll_deg"]),
            pitch_deg=None if "pitch_deg" not in t else float(t["pitch_deg"]),
            yaw_deg=float(t["yaw_deg"]),
            rates_inertial_deg_s=(float(t["p_inertial_deg_s"]), float(t["q_inertial_deg_s"]),
                                  float(t["r_inertial_deg_s"])))
    except KeyError as exc:
        raise NescError(f"cases.{cid}.initial: missing {exc.args[0]!r}") from None


def load_cases(path: str | Path | None = None) -> dict[str, CaseDef]:
    """Read the case definitions.

    Parameters
    ----------
    path : str or Path, optional
        A cases TOML file; default the shipped ``aircraft/nesc/cases.toml``.

    Returns
    -------
    dict of str to CaseDef
        By case id, in file order.

    Raises
    ------
    NescError
        On a missing or malformed entry (the message names it).
    """
    p = Path(path) if path is not None else nesc_dir() / "cases.toml"
    try:
        data = tomllib.loads(p.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise NescError(f"{p}: cannot read the case file ({exc})") from None
    planets = {k: _planet_from_table(k, t) for k, t in data.get("planets", {}).items()}
    vehicles = data.get("vehicles", {})
    raw = data.get("cases", {})
    out: dict[str, CaseDef] = {}
    for cid, c in raw.items():
        for key in ("title", "planet", "vehicle", "duration_s", "reference"):
            if key not in c:
                raise NescError(f"{p}: cases.{cid}.{key} missing")
        if c["planet"] not in planets:
            raise NescError(f"{p}: cases.{cid}.planet {c['planet']!r}: expected one of "
                            f"{', '.join(planets)}")
        if c["vehicle"] not in vehicles:
            raise NescError(f"{p}: cases.{cid}.vehicle {c['vehicle']!r}: expected one of "
                            f"{', '.join(vehicles)}")
        src = c
        if "initial_from" in c:
            src = raw.get(c["initial_from"])
            if src is None or "initial" not in src:
                raise NescError(f"{p}: cases.{cid}.initial_from {c['initial_from']!r} has no initial")
        elif "initial" not in c:
            raise NescError(f"{p}: cases.{cid}: expected initial or initial_from")
        vdata = dict(vehicles[c["vehicle"]])
        vdata.update(c.get("vehicle_overrides", {}))
        out[cid] = CaseDef(
            id=cid, title=c["title"], verifies=c.get("verifies", ""), planet=planets[c["planet"]],
            planet_key=c["planet"], wind=_wind(c.get("winds", "still air"), cid),
            vehicle=c["vehicle"], vehicle_data=vdata, duration_s=float(c["duration_s"]),
            initial=_initial(src["initial"], cid), initial_from=c.get("initial_from"),
            shared=c["reference"] == "shared", notes=c.get("notes", ""),
            control=c.get("control", ""), trim=c.get("trim", src.get("trim", "")))
    return out


def _case(case: str | CaseDef, cases: Mapping[str, CaseDef] | None) -> CaseDef:
    if isinstance(case, CaseDef):
        return case
    cases = cases if cases is not None else load_cases()
    key = str(case)
    if key not in cases and key.isdigit() and len(key) == 1:
        key = "0" + key
    if key not in cases:
        raise NescError(f"unknown case {case!r}; expected one of {', '.join(cases)}")
    return cases[key]


# --- vehicles ------------------------------------------------------------------------------------

def _dml(name: str, self_test: bool = False) -> DaveMLModel:
    return load_daveml(nesc_dir() / name, self_test=self_test)


def _check_same(what: str, ours: float, theirs, rel: float = 1e-9) -> None:
    if theirs is not None and abs(ours - float(theirs)) > rel * max(abs(ours), 1e-30):
        raise NescError(f"{what}: the DAVE-ML model gives {ours!r}, the case file {theirs!r}")


def _mass_properties(inertia_file: str, cg_pct: float | None = None) -> dict[str, float]:
    m = _dml(inertia_file)
    ins = {} if cg_pct is None else {"vrsPositionOfCM": cg_pct}
    v = m.evaluate(ins, keys="name")
    return v


def _inertia_tensor(v: Mapping[str, float]) -> np.ndarray:
    ixx, iyy, izz = v["bodyMomentOfInertia_Roll"], v["bodyMomentOfInertia_Pitch"], v[
        "bodyMomentOfInertia_Yaw"]
    ixz, ixy, iyz = v["bodyProductOfInertia_ZX"], v["bodyProductOfInertia_XY"], v[
        "bodyProductOfInertia_YZ"]
    return np.array([[ixx, -ixy, -ixz], [-ixy, iyy, -iyz], [-ixz, -iyz, izz]], dtype=float)


def kernel_vehicle(case: str | CaseDef, cases: Mapping[str, CaseDef] | None = None) -> Aircraft:
    """The sphere or brick of a case as an :class:`Aircraft` the compiled kernel flies.

    Mass, inertia and reference geometry come from the DAVE-ML models
    (``cannonball_*.dml``, ``brick_*.dml``); the drag coefficient and the brick's damping
    derivatives from the case (cases.toml's vehicle table and overrides; the released brick
    model carries CD 0.01 and damping -1, which cases 2 and 3 replace). The file's mass
    properties are checked against the DAVE-ML values.

    Raises
    ------
    NescError
        For the F-16 (see :class:`F16Model`) or a brick with drag (its body-axis damping and a
        wind-axis drag are not one axis system of the kernel's build-up).
    """
    c = _case(case, cases)
    vd = c.vehicle_data
    if c.vehicle in ("sphere", "dragless_sphere"):
        aero_file, inertia_file, axes = "cannonball_aero.dml", "cannonball_inertia.dml", "wind"
    elif c.vehicle == "brick":
        aero_file, inertia_file, axes = "brick_aero.dml", "brick_inertia.dml", "body"
    else:
        raise NescError(f"case {c.id}: vehicle {c.vehicle!r} is not a kernel vehicle (use F16Model)")
    mp = _mass_properties(inertia_file)
    am = _dml(aero_file)
    aero = am.evaluate({s.name: 100.0 if s.name == "trueAirspeed" else 0.0 for s in am.inputs},
                       keys="name")
    mass = float(mp["totalMass"])
    J = _inertia_tensor(mp)
    _check_same(f"case {c.id} mass_slug", mass, vd.get("mass_slug"))
    for k, i in (("Ixx", 0), ("Iyy", 1), ("Izz", 2)):
        _check_same(f"case {c.id} {k}_slug_ft2", J[i, i], vd.get(f"{k}_slug_ft2"))
    S = float(aero["referenceWingArea"])
    _check_same(f"case {c.id} reference_area_ft2", S, vd.get("reference_area_ft2"))
    cd = float(vd.get("CD", aero["totalCoefficientOfDrag"]))
    src = f"NESC {aero_file}/{inertia_file} (NASA/TM-2015-218675), case {c.id} of cases.toml"
    if axes == "wind":
        terms = {"CD": {"const": cd}, "CY": {}, "CL": {}, "Cl": {}, "Cm": {}, "Cn": {}}
        b = cbar = 1.0
    else:
        if cd != 0.0:
            raise NescError(f"case {c.id}: a brick with drag (CD {cd}) is not expressible in the "
                            "kernel's body-axis build-up; fly DaveMLBrick instead")
        b = float(aero["referenceWingSpan"])
        cbar = float(aero["referenceWingChord"])
        terms = {"CX": {}, "CY": {}, "CZ": {}, "Cl": {"p_hat": float(vd.get("Clp", 0.0))},
                 "Cm": {"q_hat": float(vd.get("Cmq", 0.0))}, "Cn": {"r_hat": float(vd.get("Cnr", 0.0))}}
    cg = np.array([mp["bodyPositionOfCmWrtMrc_X"], mp["bodyPositionOfCmWrtMrc_Y"],
                   mp["bodyPositionOfCmWrtMrc_Z"]], dtype=float)
    return Aircraft(name=f"nesc_{c.vehicle}", description=f"NESC {c.vehicle} ({src})", path=src,
                    mass=mass, inertia=J, cg=cg, aero_ref=np.zeros(3), S=S, b=b, cbar=cbar,
                    controls={}, aero_axes=axes, terms=terms, tables=[], polar=None, engines=[],
                    sensors={}, envelope={"V_min": 0.0})


def _rate_floor(case: CaseDef) -> float:
    """The brick model's airspeed floor (``minValue`` of trueAirspeed) for its rate terms."""
    if case.vehicle != "brick":
        return 1e-6
    m = _dml("brick_aero.dml")
    return float(m.variables[m.var_id("trueAirspeed")].min_value or 1e-6)


class ExternalForceModel(Protocol):
    """A vehicle whose forces are computed outside the kernel, for :func:`fly_external`.

    To implement one:

    1. ``aircraft`` is an :class:`Aircraft` with the mass, inertia and controls (effectors to
       log) and no aerodynamic terms or engines;
    2. ``aux0`` is the initial vector of any extra states the model integrates (may be empty);
    3. ``__call__(t, y, aux)`` receives the time at the start of the current step (commands
       are sampled there and held over the step, as the compiled loop holds its inputs), the
       kernel's outputs ``y`` at the RK stage (air data, attitude, position; layout of
       ``params.outputs``) and returns ``(u, fm, aux_dot, record)``: the
       effector positions ``u`` (internal units, for the log), ``fm`` the body-axis force (lbf)
       and moment about the CG (ft lbf) as six numbers, the extra states' derivatives, and a
       tuple of numbers to log (named by ``record_names``).
    """

    aircraft: Aircraft
    aux0: np.ndarray
    record_names: tuple[str, ...]

    def __call__(self, t: float, y: np.ndarray, aux: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[float, ...]]: ...


@dataclass
class ExternalFlight:
    """What :func:`fly_external` logged (at its log interval)."""

    t: np.ndarray
    X: np.ndarray
    Y: np.ndarray
    U: np.ndarray
    aux: np.ndarray
    records: np.ndarray
    params: Params
    status: str
    steps: int


def fly_external(params: Params, x0: np.ndarray, model: ExternalForceModel, duration: float,
                 dt: float, log_dt: float = 0.1) -> ExternalFlight:
    """Fly a vehicle whose forces come from ``model`` with RK4 on the one dynamics function.

    At each RK4 stage the kernel is evaluated for the outputs, ``model`` turns them into
    forces, which enter the kernel's external force/moment slot for the state derivative.
    The model's time argument is the step's start (a zero-order hold on its commands).

    Parameters
    ----------
    params : Params
        ``build(model.aircraft, env)``; its ``pf`` is copied, never modified.
    x0 : numpy.ndarray
    model : ExternalForceModel
    duration, dt : float
        s; ``log_dt`` must be a whole number of steps.
    log_dt : float
        Log interval, s.

    Returns
    -------
    ExternalFlight
        Stops at the first non-finite state or envelope exit (``status`` says which).
    """
    if not (dt > 0 and duration > 0):
        raise NescError(f"dt and duration must be positive, got {dt}, {duration}")
    every = int(round(log_dt / dt))
    n = int(round(duration / dt))
    if every < 1 or abs(every * dt - log_dt) > 1e-9 * log_dt or n % every:
        raise NescError(f"log_dt {log_dt} must be a whole number of steps dt {dt} dividing the "
                        f"duration {duration}")
    pf = params.arrays.pf.copy()
    packed = params.arrays._replace(pf=pf)
    nx, ny, nu = params.nx, params.ny, params.nu
    cw = np.zeros(dyn.N_SCRATCH)
    y = np.zeros(ny)
    xd = np.zeros(nx)
    env = integrate.envelope_vector(params.aircraft.envelope)
    u0 = np.zeros(nu)
    fe = slice(dyn.P_FEXT, dyn.P_FEXT + 6)

    kernel = typed(dyn.evaluate, 0.0, u0, u0, packed, xd, y, cw)  # every call: float64 vectors

    def f(t: float, x: np.ndarray, z: np.ndarray):
        pf[fe] = 0.0
        kernel(float(t), x, u0, packed, xd, y, cw)
        u, fm, zd, rec = model(t, y, z)
        pf[fe] = fm
        u = np.ascontiguousarray(u, dtype=float)
        kernel(float(t), x, u, packed, xd, y, cw)
        return xd.copy(), np.asarray(zd, dtype=float), y.copy(), u, rec

    nlog = n // every + 1
    X = np.empty((nlog, nx))
    Y = np.empty((nlog, ny))
    U = np.empty((nlog, nu))
    Z = np.empty((nlog, len(model.aux0)))
    R = np.empty((nlog, len(model.record_names)))
    x = np.array(x0, dtype=float)
    z = np.array(model.aux0, dtype=float)
    status = 0
    rows = 0
    k = 0
    for k in range(n + 1):
        t = k * dt
        k1, z1, yk, uk, rec = f(t, x, z)
        if k % every == 0:
            X[rows], Y[rows], U[rows], Z[rows], R[rows] = x, yk, uk, z, rec
            rows += 1
            status = integrate.check(x, yk, env)
            if status:
                break
        if k == n:
            break
        h = 0.5 * dt
        k2, z2, *_ = f(t, x + h * k1, z + h * z1)
        k3, z3, *_ = f(t, x + h * k2, z + h * z2)
        k4, z4, *_ = f(t, x + dt * k3, z + dt * z3)
        x = x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        z = z + dt / 6.0 * (z1 + 2.0 * z2 + 2.0 * z3 + z4)
        x[dyn.X_QUAT:dyn.X_QUAT + 4] /= np.linalg.norm(x[dyn.X_QUAT:dyn.X_QUAT + 4])
    return ExternalFlight(t=every * dt * np.arange(rows), X=X[:rows], Y=Y[:rows], U=U[:rows],
                          aux=Z[:rows], records=R[:rows], params=params,
                          status=integrate.STATUS[status], steps=k)


class DaveMLBrick:
    """The tumbling brick with its moments from ``brick_aero.dml`` (an :class:`ExternalForceModel`).

    Only rate damping (the cases fly it without drag): the cross-check of the external-force
    path against the compiled build-up of :func:`kernel_vehicle`.
    """

    record_names = ("aero_L", "aero_M", "aero_N")

    def __init__(self, case: CaseDef) -> None:
        vd = case.vehicle_data
        if float(vd.get("CD", 0.0)) != 0.0:
            raise NescError("DaveMLBrick models the drag-free cases only")
        ac = kernel_vehicle(case)
        ac.terms = {k: {} for k in ac.terms}  # every moment comes from the DAVE-ML model
        self.aircraft = ac
        model = _dml("brick_aero.dml").with_constants(
            {"CLP_DAMPING": float(vd.get("Clp", 0.0)), "CMQ_DAMPING": float(vd.get("Cmq", 0.0)),
             "CNR_DAMPING": float(vd.get("Cnr", 0.0)), "CD": 0.0})
        self._f = model.evaluator(["trueAirspeed", "bodyAngularRate_Roll", "bodyAngularRate_Pitch",
                                   "bodyAngularRate_Yaw"],
                                  ["aeroBodyMomentCoefficient_Roll", "aeroBodyMomentCoefficient_Pitch",
                                   "aeroBodyMomentCoefficient_Yaw", "referenceWingArea",
                                   "referenceWingSpan", "referenceWingChord"])
        self.aux0 = np.zeros(0)
        self._idx: list[int] | None = None

    def __call__(self, t, y, aux):
        if self._idx is None:
            self._idx = [dyn.Y_V, dyn.Y_QBAR, dyn.Y_PE, dyn.Y_QE, dyn.Y_RE]
        i = self._idx
        cl, cm, cn, s, b, c = self._f([y[i[0]], y[i[2]], y[i[3]], y[i[4]]])
        qs = y[i[1]] * s
        m = (qs * b * cl, qs * c * cm, qs * b * cn)
        return np.zeros(0), np.array([0.0, 0.0, 0.0, *m]), np.zeros(0), m


# --- the F-16 --------------------------------------------------------------------------------------

_F16_CONTROLS = {  # effector, DAVE-ML output, unit scale to internal, limits in the file's units
    "elevator": ("elevatorDeflection", DEG, 25.0),
    "aileron": ("aileronDeflection", DEG, 21.5),
    "rudder": ("rudderDeflection", DEG, 30.0 + 0.008 * 21.5),
}
_CMD_INPUTS = ("stabilityAugmentationOn_disc", "autopilotOn_disc", "equivalentAirspeedCommand",
               "altitudeMslCommand", "lateralDeviationError", "trueBaseCourseCommand",
               "selectCircumnavigator_disc")


class F16Model:
    """The NESC F-16 flown from its DAVE-ML package (an :class:`ExternalForceModel`).

    Aerodynamics (``F16_aero.dml``), thrust (``F16_prop.dml``), mass properties
    (``F16_inertia.dml`` at 25 % MAC) and one control model: ``F16_control.dml`` (SAS and
    altitude/speed/heading/course autopilot) or ``F16_gnc.dml`` (the circling navigator).
    Forces and moments act about the moment reference centre and are moved to the CG. The
    control law is evaluated at every RK stage (a static law: LQR state feedback, no states),
    fed with geodetic altitude, equivalent airspeed, angles of attack and sideslip, local
    Euler angles, inertial body rates (what rate gyros measure) and, for the navigator,
    latitude and longitude; the aerodynamic rates are those relative to the air mass.

    Parameters
    ----------
    law : {"control", "gnc"}
        Which control model.
    commands : callable, optional
        ``commands(t, y, aux) -> dict`` of control-model inputs by name (autopilot switches and
        commands; ``lateralDeviationError`` may use the cross-track state ``aux[0]``).
    trim : tuple of float
        ``(trimmedPilotControl_throttle, trimmedPilotControl_long)``.
    cross_track_course_deg : float, optional
        Integrate the cross-track distance (ft, + right) from this true course as ``aux[0]``.
    tapes : bool
        Evaluate the models compiled (:mod:`flightsim.daveml.tape`: the same arithmetic, to
        1e-13, in a fifth to an eighth of the time); False: the DAVE-ML evaluator throughout.
    """

    record_names = ("aero_Fx", "aero_Fy", "aero_Fz", "aero_L", "aero_M", "aero_N", "thrust",
                    "elevator_deg", "aileron_deg", "rudder_deg", "pla_pct", "keas")

    def __init__(self, law: str = "control", commands: Callable | None = None,
                 trim: tuple[float, float] | None = None,
                 cross_track_course_deg: float | None = None, tapes: bool = True) -> None:
        if law not in ("control", "gnc"):
            raise NescError(f"law {law!r}: expected 'control' or 'gnc'")
        self.law = law
        aero = _dml("F16_aero.dml")
        prop = _dml("F16_prop.dml")
        ctrl = _dml("F16_control.dml" if law == "control" else "F16_gnc.dml")
        mp = _mass_properties("F16_inertia.dml", 25.0)
        ref = aero.evaluate({s.name: 0.0 for s in aero.inputs} | {"trueAirspeed": 500.0},
                            keys="name")
        self.S = float(ref["referenceWingArea"])
        self.b = float(ref["referenceWingSpan"])
        self.cbar = float(ref["referenceWingChord"])
        #: CG relative to the moment reference centre, body axes, ft
        self.cg_wrt_mrc = np.array([mp["bodyPositionOfCmWrtMrc_X"], mp["bodyPositionOfCmWrtMrc_Y"],
                                    mp["bodyPositionOfCmWrtMrc_Z"]], dtype=float)
        controls = {n: Control(n, "surface", -lim * s, lim * s) for n, (_, s, lim) in
                    _F16_CONTROLS.items()}
        controls["throttle"] = Control("throttle", "throttle", 0.0, 1.0)
        src = "NESC F16_*.dml (NASA/TM-2015-218675), CG at 25 % MAC"
        self.aircraft = Aircraft(
            name="nesc_f16", description=f"NESC F-16 from its DAVE-ML package ({src})", path=src,
            mass=float(mp["totalMass"]), inertia=_inertia_tensor(mp), cg=self.cg_wrt_mrc.copy(),
            aero_ref=np.zeros(3), S=self.S, b=self.b, cbar=self.cbar, controls=controls,
            aero_axes="body", terms={k: {} for k in ("CX", "CY", "CZ", "Cl", "Cm", "Cn")},
            tables=[], polar=None, engines=[], sensors={},
            envelope={"V_min": 100.0, "altitude_min": 0.0})
        self._aero = _fast_evaluator(
            aero, ["trueAirspeed", "angleOfAttack", "angleOfSideslip", "bodyAngularRate_Roll",
                   "bodyAngularRate_Pitch", "bodyAngularRate_Yaw", "elevatorDeflection",
                   "aileronDeflection", "rudderDeflection"],
            ["aeroBodyForceCoefficient_X", "aeroBodyForceCoefficient_Y", "aeroBodyForceCoefficient_Z",
             "aeroBodyMomentCoefficient_Roll", "aeroBodyMomentCoefficient_Pitch",
             "aeroBodyMomentCoefficient_Yaw"], tapes)
        self._prop = _fast_evaluator(prop, ["powerLeverAngle", "altitudeMSL", "mach"],
                                     ["thrustBodyForce_X", "thrustBodyForce_Y", "thrustBodyForce_Z",
                                      "thrustBodyMoment_Roll", "thrustBodyMoment_Pitch",
                                      "thrustBodyMoment_Yaw"], tapes)
        self._ctrl_model = ctrl
        feedback = ["altitudeMsl", "equivalentAirspeed", "angleOfAttack", "angleOfSideslip",
                    "eulerAngle_Roll", "eulerAngle_Pitch", "eulerAngle_Yaw", "bodyAngularRate_Roll",
                    "bodyAngularRate_Pitch", "bodyAngularRate_Yaw"]
        if law == "gnc":
            feedback += ["geLatitude", "geLongitude"]
        self._cmd_names = [n for n in _CMD_INPUTS if any(s.name == n for s in ctrl.inputs)]
        self._ctrl_inputs = feedback + self._cmd_names + ["trimmedPilotControl_throttle",
                                                          "trimmedPilotControl_long",
                                                          "pilotControl_throttle", "pilotControl_long",
                                                          "pilotControl_lat", "pilotControl_yaw"]
        self._ctrl = _fast_evaluator(ctrl, self._ctrl_inputs, ["elevatorDeflection", "aileronDeflection",
                                                               "rudderDeflection", "powerLeverAngle"], tapes)
        self.trim = trim if trim is not None else (
            float(ctrl.variables[ctrl.var_id("trimmedPilotControl_throttle")].initial_value),
            float(ctrl.variables[ctrl.var_id("trimmedPilotControl_long")].initial_value))
        self.commands = commands or (lambda t, y, aux: {})
        self.course_deg = cross_track_course_deg
        self.aux0 = np.zeros(0 if cross_track_course_deg is None else 1)
        self._no_aux = np.zeros(0)
        self._r_mrc = tuple(float(v) for v in -self.cg_wrt_mrc)  # MRC relative to the CG
        self._iy: list[int] | None = None

    def design_point(self) -> dict[str, float]:
        """The control law's design constants (trimmed alpha, theta, KEAS)."""
        c = self._ctrl_model.constants
        return {"trimmedAlpha": c["trimmedAlpha"], "trimmedTheta": c["trimmedTheta"],
                "trimmedKEAS": c["trimmedKEAS"]}

    def _indices(self) -> list[int]:
        if self._iy is None:
            self._iy = [dyn.Y_V, dyn.Y_ALPHA, dyn.Y_BETA, dyn.Y_PE, dyn.Y_QE, dyn.Y_RE, dyn.Y_H,
                        dyn.Y_MACH, dyn.Y_RHO, dyn.Y_QBAR, dyn.Y_PHI, dyn.Y_THETA, dyn.Y_PSI,
                        dyn.Y_P, dyn.Y_Q, dyn.Y_R, dyn.Y_LAT, dyn.Y_LON, dyn.Y_VN, dyn.Y_VE]
        return self._iy

    def control(self, t: float, y: np.ndarray, aux: np.ndarray) -> tuple[float, float, float, float]:
        """Elevator, aileron, rudder (deg) and power lever angle (%) from the control model."""
        (vt, alpha, beta, _pe, _qe, _re, h, _mach, rho, _qbar, phi, theta, psi, p, q, r, lat, lon,
         _vn, _ve) = (y[i] for i in self._indices())
        keas = vt * math.sqrt(rho / RHO_SL_SLUG_FT3) / KT_TO_FT_S
        vals = [h, keas, alpha / DEG, beta / DEG, phi / DEG, theta / DEG, psi / DEG, p, q, r]
        if self.law == "gnc":
            vals += [lat / DEG, lon / DEG]
        cmd = self.commands(t, y, aux)
        unknown = set(cmd) - set(self._cmd_names)
        if unknown:
            raise NescError(f"commands {sorted(unknown)}: the {self.law} law's command inputs are "
                            f"{self._cmd_names}")
        vals += [float(cmd.get(n, 0.0)) for n in self._cmd_names]
        vals += [self.trim[0], self.trim[1], 0.0, 0.0, 0.0, 0.0]
        el, ail, rdr, pla = self._ctrl(vals)
        return el, ail, rdr, pla

    def __call__(self, t, y, aux):
        (vt, alpha, beta, pe, qe, re_, h, mach, rho, qbar, *_r, vn, ve) = (y[i] for i in
                                                                          self._indices())
        el, ail, rdr, pla = self.control(t, y, aux)
        cx, cy, cz, cl, cm, cn = self._aero([vt, alpha / DEG, beta / DEG, pe, qe, re_, el, ail, rdr])
        qs = qbar * self.S
        fx, fy, fz = qs * cx, qs * cy, qs * cz
        tx, ty, tz, tl, tm, tn = self._prop([pla, h, mach])
        # moments about the CG: M_cg = M_mrc + r x F with r the MRC relative to the CG
        rx, ry, rz = self._r_mrc
        ml = qs * self.b * cl + ry * fz - rz * fy
        mm = qs * self.cbar * cm + rz * fx - rx * fz
        mn = qs * self.b * cn + rx * fy - ry * fx
        fm = np.array([fx + tx, fy + ty, fz + tz, ml + tl + ry * tz - rz * ty,
                       mm + tm + rz * tx - rx * tz, mn + tn + rx * ty - ry * tx])
        u = np.array([el * DEG, ail * DEG, rdr * DEG, pla / 100.0])
        if self.course_deg is None:
            zd = self._no_aux
        else:  # cross-track rate from the course: ground speed x sin(track - course)
            c = self.course_deg * DEG
            zd = np.array([ve * math.cos(c) - vn * math.sin(c)])
        keas = vt * math.sqrt(rho / RHO_SL_SLUG_FT3) / KT_TO_FT_S
        return u, fm, zd, (fx, fy, fz, ml, mm, mn, tx, el, ail, rdr, pla, keas)


def _fast_evaluator(model: DaveMLModel, inputs: Sequence[str], outputs: Sequence[str], tapes: bool):
    """``model.evaluator(inputs, outputs)``, compiled to a tape when ``tapes`` and it compiles."""
    if tapes:
        try:
            return compile_tape(TapePart(model, list(inputs), list(outputs))).evaluator()
        except TapeError:
            pass  # an element the tape does not have: the evaluator runs it
    return model.evaluator(inputs, outputs)


def _f16_initial_state(params: Params, ic: InitialCondition, theta: float) -> np.ndarray:
    return make_geodetic_state(params, ic.latitude_deg * DEG, ic.longitude_deg * DEG,
                               ic.altitude_msl_ft, ic.v_ned_ft_s, ic.roll_deg * DEG, theta,
                               ic.yaw_deg * DEG, (0.0, 0.0, 0.0), rates_relative_to="ned")


def trim_f16(model: F16Model, params: Params, ic: InitialCondition,
             commands: Mapping[str, float] | None = None) -> dict:
    """Trim the F-16 for steady level flight at a case's initial condition.

    The unknowns are the pitch angle, the trimmed throttle and the trimmed longitudinal stick
    (the control model's ``trimmedPilotControl_*`` inputs, as NASA's package README
    recommends). The body starts at rest relative to the local horizon (body rates = Earth
    rate + transport rate), so that "steady" means a constant Earth-relative velocity in local
    NED; the residual is the body-axis u, w and q derivatives of the one dynamics function.

    ``commands`` are the control model's switch and command inputs during the trim: None
    (stability augmentation and autopilot off, as for case 11), or the engaged autopilot's
    inputs at t = 0, so that the law's feedback terms at the trim state (its design point,
    trimmed alpha and theta of 2.6538 deg, is not this trim's) are absorbed into the trim
    inputs and the autopilot engages without a transient.

    Returns
    -------
    dict
        ``theta_rad``, ``throttle``, ``long_stick``, ``x0`` (the trimmed state), ``keas``,
        ``residual`` (the three derivatives at the solution), ``elevator_deg``, ``pla_pct``.

    Raises
    ------
    NescError
        If the trim does not converge.
    """
    from scipy.optimize import root

    saved = model.commands, model.trim
    fixed = dict(commands or {})
    model.commands = lambda t, y, aux: fixed
    pf = params.arrays.pf.copy()
    packed = params.arrays._replace(pf=pf)
    xd = np.zeros(params.nx)
    y = np.zeros(params.ny)
    cw = np.zeros(dyn.N_SCRATCH)
    aux = np.array(model.aux0, dtype=float)
    idx = [dyn.X_VEL, dyn.X_VEL + 2, dyn.X_RATE + 1]
    scale = np.array([1.0, 1.0, 10.0])

    def accel(v):
        theta, thr, stk = v
        model.trim = (thr, stk)
        x = _f16_initial_state(params, ic, theta)
        pf[dyn.P_FEXT:dyn.P_FEXT + 6] = 0.0
        dyn.evaluate(0.0, x, np.zeros(params.nu), packed, xd, y, cw)
        u, fm, _, rec = model(0.0, y, aux)
        pf[dyn.P_FEXT:dyn.P_FEXT + 6] = fm
        dyn.evaluate(0.0, x, u, packed, xd, y, cw)
        return x, rec

    def resid(v):
        accel(v)
        return xd[idx] * scale

    try:
        guess = [2.65 * DEG, *saved[1]]
        sol = root(resid, guess, method="hybr", options={"xtol": 1e-13})
        res = resid(sol.x)
        if not sol.success or np.max(np.abs(res)) > 1e-8:
            raise NescError(f"F-16 trim did not converge ({sol.message}; residual {res})")
        x0, rec = accel(sol.x)
        res = xd[idx].copy()
        keas = y[dyn.Y_V] * math.sqrt(y[dyn.Y_RHO] / RHO_SL_SLUG_FT3) / KT_TO_FT_S
        return {"theta_rad": float(sol.x[0]), "throttle": float(sol.x[1]),
                "long_stick": float(sol.x[2]), "x0": x0, "keas": keas, "residual": res,
                "elevator_deg": rec[7], "pla_pct": rec[10]}
    finally:
        model.commands = saved[0]
        model.trim = saved[1]


def _step(t: float, at: float, before: float, after: float) -> float:
    return after if t >= at - 1e-9 else before


def _f16_setup(c: CaseDef) -> tuple[F16Model, Callable[[dict], Callable]]:
    """The F-16 model of a case and a maker of its command schedule (given the trim)."""
    ic = c.initial
    if c.id == "11":
        return F16Model("control"), lambda tr: (
            lambda t, y, aux: {"stabilityAugmentationOn_disc": 0.0, "autopilotOn_disc": 0.0})
    if c.id in ("15", "16"):
        pole = 1.0 if c.id == "15" else 0.0
        return F16Model("gnc"), lambda tr: (
            lambda t, y, aux: {"stabilityAugmentationOn_disc": 1.0, "autopilotOn_disc": 1.0,
                               "selectCircumnavigator_disc": pole,
                               "equivalentAirspeedCommand": tr["keas"],
                               "altitudeMslCommand": ic.altitude_msl_ft})
    if c.id.startswith("13."):
        course = ic.yaw_deg
        model = F16Model("control", cross_track_course_deg=course if c.id == "13.4" else None)

        def schedule(tr):
            alt0, keas0 = ic.altitude_msl_ft, tr["keas"]

            def cmd(t, y, aux):
                d = {"stabilityAugmentationOn_disc": 1.0, "autopilotOn_disc": 1.0,
                     "equivalentAirspeedCommand": keas0, "altitudeMslCommand": alt0,
                     "trueBaseCourseCommand": course, "lateralDeviationError": 0.0}
                if c.id == "13.1":
                    d["altitudeMslCommand"] = _step(t, 5.0, alt0, alt0 + 100.0)
                elif c.id == "13.2":
                    d["equivalentAirspeedCommand"] = _step(t, 5.0, keas0, keas0 - 5.0)
                elif c.id == "13.3":
                    d["trueBaseCourseCommand"] = _step(t, 15.0, course, course + 15.0)
                else:  # 13.4: the desired course moves 2000 ft to the right at t = 20 s
                    d["lateralDeviationError"] = aux[0] - _step(t, 20.0, 0.0, 2000.0)
                return d
            return cmd
        return model, schedule
    raise NescError(f"case {c.id}: {_NOT_FLOWN.get(c.id, 'not an F-16 case flightsim flies')}")


# --- trajectories ----------------------------------------------------------------------------------

#: the NESC output columns, in the data's order
NESC_COLUMNS = (
    "time", "gePosition_ft_X", "gePosition_ft_Y", "gePosition_ft_Z", "eiPosition_ft_X",
    "eiPosition_ft_Y", "eiPosition_ft_Z", "eiVelocity_ft_s_X", "eiVelocity_ft_s_Y",
    "eiVelocity_ft_s_Z", "feVelocity_ft_s_X", "feVelocity_ft_s_Y", "feVelocity_ft_s_Z",
    "altitudeMsl_ft", "longitude_deg", "latitude_deg", "localGravity_ft_s2", "eulerAngle_deg_Yaw",
    "eulerAngle_deg_Pitch", "eulerAngle_deg_Roll", "bodyAngularRateWrtEi_deg_s_Roll",
    "bodyAngularRateWrtEi_deg_s_Pitch", "bodyAngularRateWrtEi_deg_s_Yaw",
    "altitudeRateWrtMsl_ft_min", "speedOfSound_ft_s", "airDensity_slug_ft3",
    "ambientPressure_lbf_ft2", "ambientTemperature_dgR", "aero_bodyForce_lbf_X",
    "aero_bodyForce_lbf_Y", "aero_bodyForce_lbf_Z", "aero_bodyMoment_ftlbf_L",
    "aero_bodyMoment_ftlbf_M", "aero_bodyMoment_ftlbf_N", "mach", "dynamicPressure_lbf_ft2",
    "trueAirspeed_nmi_h",
)
#: extra columns of the F-16 cases (DAVE-ML variable names with their units)
F16_COLUMNS = ("angleOfAttack_deg", "angleOfSideslip_deg", "equivalentAirspeed_nmi_h",
               "elevatorDeflection_deg", "aileronDeflection_deg", "rudderDeflection_deg",
               "powerLeverAngle_pct", "thrustBodyForce_lbf_X")
#: columns that are angles wrapping at +/-180 deg
WRAPPED = frozenset({"eulerAngle_deg_Yaw", "eulerAngle_deg_Roll", "longitude_deg"})


@dataclass
class Trajectory:
    """A flown case in the NESC format.

    Attributes
    ----------
    case : CaseDef
    columns : dict of str to numpy.ndarray
        NESC column name -> values at 10 Hz (``columns["time"]`` in s).
    status : str
        ``"completed"`` or why the flight stopped early.
    wall_time_s : float
        Wall-clock time of the flight (trim included).
    dt : float
        Integration step, s.
    integrator : str
    info : dict
        Trim results and other facts of the flight.
    """

    case: CaseDef
    columns: dict[str, np.ndarray]
    status: str
    wall_time_s: float
    dt: float
    integrator: str
    info: dict = field(default_factory=dict)

    @property
    def t(self) -> np.ndarray:
        """Time, s."""
        return self.columns["time"]

    @property
    def completed(self) -> bool:
        """True when the whole duration was flown."""
        return self.status == "completed"

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.columns[name]
        except KeyError:
            raise KeyError(f"no column {name!r}; columns: {', '.join(self.columns)}") from None


def _nesc_columns(params: Params, t: np.ndarray, X: np.ndarray, Y: np.ndarray,
                  aero: np.ndarray | None) -> dict[str, np.ndarray]:
    planet = params.env.planet_model
    yi = params.output_index

    def col(name: str) -> np.ndarray:
        return Y[:, yi(name)]

    out: dict[str, np.ndarray] = {"time": t}
    r = X[:, dyn.X_POS:dyn.X_POS + 3]
    c_be = np.array([dcm_from_quaternion(q) for q in X[:, dyn.X_QUAT:dyn.X_QUAT + 4]])
    v_e = np.einsum("kji,kj->ki", c_be, X[:, dyn.X_VEL:dyn.X_VEL + 3])
    ri, vi = eci_from_ecef(t, r, v_e, planet)
    for k, ax in enumerate("XYZ"):
        out[f"gePosition_ft_{ax}"] = r[:, k]
    for k, ax in enumerate("XYZ"):
        out[f"eiPosition_ft_{ax}"] = ri[:, k]
    for k, ax in enumerate("XYZ"):
        out[f"eiVelocity_ft_s_{ax}"] = vi[:, k]
    out["feVelocity_ft_s_X"] = col("v_north")
    out["feVelocity_ft_s_Y"] = col("v_east")
    out["feVelocity_ft_s_Z"] = col("v_down")
    out["altitudeMsl_ft"] = col("h")
    out["longitude_deg"] = col("lon") / DEG
    out["latitude_deg"] = col("lat") / DEG
    out["localGravity_ft_s2"] = col("g_local")
    out["eulerAngle_deg_Yaw"] = col("psi") / DEG
    out["eulerAngle_deg_Pitch"] = col("theta") / DEG
    out["eulerAngle_deg_Roll"] = col("phi") / DEG
    out["bodyAngularRateWrtEi_deg_s_Roll"] = col("p") / DEG
    out["bodyAngularRateWrtEi_deg_s_Pitch"] = col("q") / DEG
    out["bodyAngularRateWrtEi_deg_s_Yaw"] = col("r") / DEG
    out["altitudeRateWrtMsl_ft_min"] = -60.0 * col("v_down")
    out["speedOfSound_ft_s"] = col("a_sound")
    out["airDensity_slug_ft3"] = col("rho")
    out["ambientPressure_lbf_ft2"] = col("pressure")
    out["ambientTemperature_dgR"] = col("temperature")
    fm = aero if aero is not None else np.column_stack([col(n) for n in ("Fx", "Fy", "Fz", "L", "M",
                                                                          "N")])
    for k, n in enumerate(("aero_bodyForce_lbf_X", "aero_bodyForce_lbf_Y", "aero_bodyForce_lbf_Z",
                           "aero_bodyMoment_ftlbf_L", "aero_bodyMoment_ftlbf_M",
                           "aero_bodyMoment_ftlbf_N")):
        out[n] = fm[:, k]
    out["mach"] = col("mach")
    out["dynamicPressure_lbf_ft2"] = col("qbar")
    out["trueAirspeed_nmi_h"] = col("V") / KT_TO_FT_S
    return out


#: default RK4 steps (s): the compiled kernel cases at 1 ms, because the body-axis velocity of
#: the tumbling brick (up to 40 deg/s) carries an RK4 truncation error of ~1e-6 ft into the
#: ECEF position at 10 ms, where the participants agree to round-off (e.g. its zero z); the
#: F-16 at 5 ms, where the autopilot's saturated roll transient of case 13.3 has converged to
#: 0.05 deg/s (0.6 deg/s at 10 ms)
DEFAULT_DT = {"kernel": 0.001, "f16": 0.005}


def _environment(c: CaseDef) -> Environment:
    return Environment(planet=c.planet, wind_ned_ft_s=c.wind.ned_ft_s,
                       wind_shear_ned_1_s=c.wind.shear_ned_1_s)


def _kernel_state(params: Params, ic: InitialCondition) -> np.ndarray:
    return make_geodetic_state(params, ic.latitude_deg * DEG, ic.longitude_deg * DEG,
                               ic.altitude_msl_ft, ic.v_ned_ft_s, ic.roll_deg * DEG,
                               (ic.pitch_deg or 0.0) * DEG, ic.yaw_deg * DEG,
                               tuple(w * DEG for w in ic.rates_inertial_deg_s), "inertial")


def fly_case(case: str | CaseDef, *, dt: float | None = None,
             cases: Mapping[str, CaseDef] | None = None, duration: float | None = None,
             external: bool = False) -> Trajectory:
    """Fly one NESC case.

    Parameters
    ----------
    case : str or CaseDef
        A case id (``"1"``, ``"01"``, ``"13.3"``, ...) or definition.
    dt : float, optional
        RK4 step, s, dividing the 0.1 s output interval (default :data:`DEFAULT_DT`).
    cases : mapping, optional
        Case definitions (default :func:`load_cases`).
    duration : float, optional
        Fly this long instead of the case's duration (a multiple of 0.1 s).
    external : bool
        Fly a brick case through the DAVE-ML external-force path (:class:`DaveMLBrick`)
        instead of the compiled kernel.

    Returns
    -------
    Trajectory

    Raises
    ------
    NescError
        For an unknown case or one flightsim does not fly (12).
    """
    c = _case(case, cases)
    if c.id in _NOT_FLOWN:
        raise NescError(_NOT_FLOWN[c.id])
    if dt is None:  # the F-16 turns slowly; the tumbling brick needs 1 ms (see DEFAULT_DT)
        dt = DEFAULT_DT["f16" if c.vehicle == "f16" else "kernel"]
    dt = float(dt)
    T = c.duration_s if duration is None else float(duration)
    every = int(round(0.1 / dt))
    if every < 1 or abs(every * dt - 0.1) > 1e-12:
        raise NescError(f"dt {dt}: expected a step that divides the 0.1 s output interval")
    env = _environment(c)
    t0 = time.perf_counter()
    info: dict = {}
    if c.vehicle == "f16":
        model, schedule = _f16_setup(c)
        params = build(model.aircraft, env)
        trim_model = F16Model("control")
        tr = trim_f16(trim_model, build(trim_model.aircraft, env), c.initial)
        commands = schedule(tr)
        info = {"trim_off": {k: v for k, v in tr.items() if k != "x0"}}
        model.trim = (tr["throttle"], tr["long_stick"])
        if c.id != "11":  # the autopilot is on from t = 0: engage it in the trim
            tr = trim_f16(model, params, c.initial, commands=commands(0.0, None, model.aux0))
            model.trim = (tr["throttle"], tr["long_stick"])
        model.commands = commands
        info.update({k: v for k, v in tr.items() if k != "x0"})
        info["residual"] = [float(v) for v in tr["residual"]]
        fl = fly_external(params, tr["x0"], model, T, dt)
        cols = _nesc_columns(params, fl.t, fl.X, fl.Y, fl.records[:, :6])
        rec = dict(zip(model.record_names, fl.records.T, strict=True))
        cols["angleOfAttack_deg"] = fl.Y[:, dyn.Y_ALPHA] / DEG
        cols["angleOfSideslip_deg"] = fl.Y[:, dyn.Y_BETA] / DEG
        cols["equivalentAirspeed_nmi_h"] = rec["keas"]
        cols["elevatorDeflection_deg"] = rec["elevator_deg"]
        cols["aileronDeflection_deg"] = rec["aileron_deg"]
        cols["rudderDeflection_deg"] = rec["rudder_deg"]
        cols["powerLeverAngle_pct"] = rec["pla_pct"]
        cols["thrustBodyForce_lbf_X"] = rec["thrust"]
        status, integrator = fl.status, "rk4 (Python, DAVE-ML forces through the kernel's slot)"
    elif external:
        model = DaveMLBrick(c)
        params = build(model.aircraft, env, rate_airspeed_floor_ft_s=_rate_floor(c))
        fl = fly_external(params, _kernel_state(params, c.initial), model, T, dt)
        cols = _nesc_columns(params, fl.t, fl.X, fl.Y, None)
        status, integrator = fl.status, "rk4 (Python, DAVE-ML forces through the kernel's slot)"
    else:
        ac = kernel_vehicle(c)
        params = build(ac, env, rate_airspeed_floor_ft_s=_rate_floor(c))
        log = simulate(params, _kernel_state(params, c.initial), None, T, dt)
        k = slice(None, None, every)
        cols = _nesc_columns(params, log.t[k], log.X[k], log.Y[k], None)
        status, integrator = log.status, "rk4 (compiled)"
    cols["time"] = np.round(cols["time"], 9)
    return Trajectory(case=c, columns=cols, status=status, wall_time_s=time.perf_counter() - t0,
                      dt=dt, integrator=integrator, info=info)


def write_csv(traj: Trajectory, path: str | Path) -> Path:
    """Write a trajectory as a CSV with the NESC column names and units (10 Hz)."""
    path = Path(path)
    names = list(traj.columns)
    data = np.column_stack([traj.columns[n] for n in names])
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(names)
        for row in data:
            w.writerow([repr(float(v)) for v in row])
    return path


# --- the participants' trajectories and the comparison ------------------------------------------

def _read_table(path: Path) -> dict[str, np.ndarray]:
    raw = lzma.open(path, "rt") if path.suffix == ".xz" else path.open()
    with raw as f:
        rows = list(csv.reader(io.StringIO(f.read())))
    head = [h.strip() for h in rows[0]]
    body = [r for r in rows[1:] if r]
    arr = np.array([[float(v) if v.strip() else np.nan for v in r] for r in body], dtype=float)
    out: dict[str, np.ndarray] = {}
    for i, n in enumerate(head):
        if n not in out:  # a repeated column name keeps its first occurrence
            out[n] = arr[:, i]
    return out


def load_reference(case: str | CaseDef, reference_dir: str | Path | None = None,
                   cases: Mapping[str, CaseDef] | None = None) -> dict[str, dict[str, np.ndarray]]:
    """The participants' trajectories of a case, by sim name (``"sim_01"``...).

    Parameters
    ----------
    case : str or CaseDef
    reference_dir : str or Path, optional
        A folder holding ``Atmos_NN_<name>/Atmos_NN_sim_MM.csv`` (or ``.csv.xz``); default
        :func:`default_reference_dir`.

    Returns
    -------
    dict
        Empty when the case's trajectories are not there (held back).

    Raises
    ------
    NescError
        When no reference folder is available at all.
    """
    c = _case(case, cases)
    root = Path(reference_dir) if reference_dir is not None else default_reference_dir()
    if root is None or not root.is_dir():
        raise NescError(f"no reference folder {root} (give one with the participants' "
                        "Atmos_NN_* folders)")
    out = {}
    for d in sorted(root.glob(c.reference_prefix + "*")):
        for f in sorted(d.glob("*.csv*")):
            m = re.search(r"(sim_\d+)\.csv", f.name)
            if m:
                out[m.group(1)] = _read_table(f)
    return out


#: band rules of :func:`compare`
BAND_RULES = ("others", "mean")
#: the verdict's band (see :func:`compare`): leave-one-out, the like-for-like measure
DEFAULT_RULE = "others"


@dataclass(frozen=True)
class SignalComparison:
    """One signal of a case against the participants.

    Attributes
    ----------
    name : str
    deviation : float
        Our largest deviation from the participants' mean over the case.
    band : float
        The participants' largest deviation from the mean of all of them (``rule="mean"``).
    band_others : float
        The participants' largest deviation from the mean of the *other* participants
        (leave-one-out): what a participant would have to pass as the newcomer.
    floor : float
        The round-off floor added to either band.
    n_sims : int
        Participants with this signal.
    worst_time : float
        When our deviation is largest, s.
    rule : str
        ``"mean"`` or ``"others"``: which band decides :attr:`passed`.
    """

    name: str
    deviation: float
    band: float
    band_others: float
    floor: float
    n_sims: int
    worst_time: float
    rule: str = DEFAULT_RULE

    @property
    def limit(self) -> float:
        """The band of the rule plus the floor."""
        return (self.band if self.rule == "mean" else self.band_others) + self.floor

    @property
    def passed(self) -> bool:
        """True when the deviation is within the limit."""
        return bool(self.deviation <= self.limit)

    @property
    def ratio(self) -> float:
        """deviation / limit: at most 1 passes."""
        return self.deviation / self.limit

    def by_rule(self) -> dict[str, dict[str, float | bool]]:
        """Both band rules, each with its band (floor included), ratio and verdict (JSON-safe)."""
        out = {}
        for rule, band in (("others", self.band_others), ("mean", self.band)):
            limit = band + self.floor
            out[rule] = {"band": limit, "ratio": self.deviation / limit,
                         "passed": bool(self.deviation <= limit)}
        return out


@dataclass(frozen=True)
class CaseComparison:
    """A case's comparison: every signal two or more participants share, judged.

    A shared signal missing from our output fails the case (:attr:`missing`); a signal only one
    participant has is not judged, and is listed so (:attr:`not_judged`); a case without any
    participants' data (no :attr:`sims`) is not compared and does not pass.
    """

    case_id: str
    signals: tuple[SignalComparison, ...]
    sims: tuple[str, ...]
    t_end: float
    rule: str = DEFAULT_RULE
    #: per participant: the median over the signals it has of max|ours - its| / the signal's limit
    closeness: Mapping[str, float] = field(default_factory=dict)
    #: signals two or more participants share that our output lacks (each fails the case)
    missing: tuple[str, ...] = ()
    #: signal -> why it is not judged ("one participant", "no time two participants share")
    not_judged: Mapping[str, str] = field(default_factory=dict)

    @property
    def compared(self) -> bool:
        """Whether there were participants' data to compare against."""
        return bool(self.sims)

    @property
    def verdict(self) -> str:
        """``"passed"``, ``"failed"`` or ``"no reference data"``."""
        if not self.compared:
            return "no reference data"
        return "passed" if self.passed else "failed"

    @property
    def closest(self) -> tuple[str, float] | None:
        """The participant our trajectory is nearest to, and its :attr:`closeness`."""
        if not self.closeness:
            return None
        k = min(self.closeness, key=self.closeness.get)
        return k, self.closeness[k]

    @property
    def passed(self) -> bool:
        """True when there was reference data, no shared signal is missing from ours, and every
        judged signal passes (a case with nothing judged does not pass)."""
        return self.compared and bool(self.signals) and not self.missing and all(
            s.passed for s in self.signals)

    @property
    def worst(self) -> SignalComparison | None:
        """The signal closest to (or furthest beyond) its limit."""
        return max(self.signals, key=lambda s: s.ratio, default=None)

    @property
    def failed(self) -> tuple[SignalComparison, ...]:
        """The signals beyond their limit."""
        return tuple(s for s in self.signals if not s.passed)

    def to_dict(self) -> dict:
        """Plain data."""
        w = self.worst
        return {"case": self.case_id, "passed": self.passed, "verdict": self.verdict,
                "compared": self.compared, "rule": self.rule,
                "sims": list(self.sims), "t_end": self.t_end, "closeness": dict(self.closeness),
                "worst": None if w is None else {"name": w.name, "ratio": w.ratio},
                "missing": list(self.missing),
                "not_judged": [{"name": k, "why": v} for k, v in self.not_judged.items()],
                "signals": [{"name": s.name, "deviation": s.deviation, "band": s.band,
                             "band_others": s.band_others, "floor": s.floor, "ratio": s.ratio,
                             "passed": s.passed, "n_sims": s.n_sims, "worst_time": s.worst_time,
                             "rules": s.by_rule()}
                            for s in self.signals]}

    def table(self) -> str:
        """A text table, one row per signal (the ratio is against this comparison's rule)."""
        rule = {"mean": "band = largest deviation from the mean",
                "others": "band = largest deviation from the others' mean"}[self.rule]
        near = self.closest
        if not self.compared:
            return f"case {self.case_id}: NOT COMPARED (no reference data): does not count as passed"
        lines = [f"case {self.case_id}: {'PASS' if self.passed else 'FAIL'} "
                 f"({len(self.signals)} signals, {rule}; sims {', '.join(self.sims)}; "
                 f"0-{self.t_end:g} s)"
                 + ("" if near is None else f"; closest {near[0]}, median max|ours - it| = "
                    f"{near[1]:.3g} of the band"),
                 f"  {'signal':34s} {'n':>2s} {'deviation':>11s} {'band':>11s} {'ratio':>7s} "
                 f"{'band(oth)':>11s} {'at t':>6s}"]
        for s in self.signals:
            flag = "" if s.passed else "  FAIL"
            lines.append(f"  {s.name:34s} {s.n_sims:2d} {s.deviation:11.4g} {s.band + s.floor:11.4g} "
                         f"{s.ratio:7.3f} {s.band_others + s.floor:11.4g} {s.worst_time:6.1f}{flag}")
        for name in self.missing:
            lines.append(f"  {name:34s} shared by the participants, missing from ours  FAIL")
        for name, why in self.not_judged.items():
            lines.append(f"  {name:34s} not judged ({why})")
        return "\n".join(lines)

    def summary(self) -> str:
        """One line: the verdict, the signals judged and beyond the band, missing, not judged."""
        if not self.compared:
            return "NOT COMPARED: no reference data (does not count as passed)"
        w = self.worst
        text = (f"{'PASS' if self.passed else 'FAIL'}: {len(self.signals)} signals, {len(self.failed)} "
                "beyond the band")
        if w is not None:
            text += f"; worst {w.name} at {w.ratio:.3f} of its band"
        if self.missing:
            text += f"; missing from ours: {', '.join(self.missing)}"
        if self.not_judged:
            text += f"; not judged: {', '.join(f'{k} ({v})' for k, v in self.not_judged.items())}"
        return text


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + 180.0) % 360.0 - 180.0


def _on_grid(grid: np.ndarray, t: np.ndarray, v: np.ndarray, wrapped: bool) -> np.ndarray:
    ok = np.isfinite(v) & np.isfinite(t)
    t, v = t[ok], v[ok]
    if wrapped:  # unwrap before interpolating (the data are 10 Hz or finer)
        v = np.degrees(np.unwrap(np.radians(v)))
    out = np.interp(grid, t, v, left=np.nan, right=np.nan)
    return _wrap(out) if wrapped else out


def reference_values(refs: Mapping[str, Mapping[str, np.ndarray]], name: str, grid: np.ndarray
                     ) -> np.ndarray:
    """The participants' values of one signal on a time grid, shape ``(n_sims, n_t)``.

    NaN where a participant has no data; angles that wrap are expressed about the first
    available participant's value, so that they can be averaged.
    """
    wrapped = name in WRAPPED
    vals = np.array([_on_grid(grid, r["time"], r[name], wrapped) for r in refs.values()
                     if name in r]).reshape(-1, grid.size)
    if wrapped and vals.shape[0]:
        first = np.argmax(np.isfinite(vals), axis=0)
        base = vals[first, np.arange(grid.size)]
        vals = base + _wrap(vals - base)
    return vals


def compare(traj: Trajectory, refs: Mapping[str, Mapping[str, np.ndarray]],
            rule: str = DEFAULT_RULE) -> CaseComparison:
    """Check every signal two or more participants share against their spread.

    A shared signal our trajectory lacks fails the case (:attr:`CaseComparison.missing`); one
    only a single participant has is listed as not judged (:attr:`CaseComparison.not_judged`).
    Without any participants (``refs`` empty) the comparison is "no reference data": not passed.

    At each 10 Hz time where two or more participants have the signal, the mean is taken over
    them; our deviation is ours from that mean, largest over the case. Two bands are computed,
    each the largest over the case and the participants:

    * ``rule="others"`` (the default): each participant's deviation from the mean of the
      *other* participants. This is how our deviation is measured (from a mean we are not
      part of), so it is the same test applied to a participant as to us: a participant
      joining the others would pass it by construction.
    * ``rule="mean"``: each participant's deviation from the mean of all of them, themselves
      included (the literal reading of the data README). A participant pulls that mean toward
      itself, which shrinks its deviation by (n - 1)/n: with two participants the band is half
      their gap, and a simulation identical to either of them sits exactly on its edge.

    The floor is 1e-9 times the largest magnitude of the mean (at least 1e-9): round-off of
    the printed data. The comparison also says which participant we are nearest to
    (:attr:`CaseComparison.closest`).

    Raises
    ------
    NescError
        For an unknown rule.
    """
    if rule not in BAND_RULES:
        raise NescError(f"rule {rule!r}: expected one of {', '.join(BAND_RULES)}")
    t = traj.t
    signals = []
    t_end = 0.0
    near: dict[str, list[float]] = {k: [] for k in refs}
    # every signal of the participants', in their order (not ours: a signal we lack must be seen)
    shared = list(dict.fromkeys(n for r in refs.values() for n in r if n != "time"))
    missing, not_judged = [], {}
    for name in shared:
        holders = sum(1 for r in refs.values() if name in r)
        if holders < 2:
            not_judged[name] = "one participant"
            continue
        if name not in traj.columns:
            missing.append(name)
            continue
        vals = reference_values(refs, name, t)
        fin = np.isfinite(vals)
        count = fin.sum(axis=0)
        ok = count >= 2
        if not np.any(ok):
            not_judged[name] = "no time two participants share"
            continue
        v = vals[:, ok]
        f = fin[:, ok]
        n = count[ok]
        total = np.where(f, v, 0.0).sum(axis=0)
        m = total / n
        others = np.where(f, (total - np.where(f, v, 0.0)) / np.maximum(n - 1, 1), np.nan)
        d_ref, d_oth, d_ours = v - m, v - others, traj.columns[name][ok] - m
        if name in WRAPPED:
            d_ref, d_oth, d_ours = _wrap(d_ref), _wrap(d_oth), _wrap(d_ours)
        band = float(np.nanmax(np.abs(d_ref)))
        band_others = float(np.nanmax(np.abs(d_oth)))
        dev = np.abs(d_ours)
        if np.all(np.isfinite(dev)):
            k = int(np.argmax(dev))
            deviation = float(dev[k])
        else:
            k = int(np.argmax(~np.isfinite(dev)))
            deviation = math.inf
        floor = 1e-9 * max(1.0, float(np.max(np.abs(m))))
        sc = SignalComparison(name, deviation, band, band_others, floor, int(vals.shape[0]),
                              float(t[ok][k]), rule)
        signals.append(sc)
        t_end = max(t_end, float(t[ok][-1]))
        with_it = [sim for sim, r in refs.items() if name in r]
        ours = traj.columns[name][ok]
        for row, sim in enumerate(with_it):
            d = ours - v[row]
            d = _wrap(d) if name in WRAPPED else d
            if np.any(np.isfinite(d)):
                near[sim].append(float(np.nanmax(np.abs(d))) / sc.limit)
    closeness = {k: float(np.median(x)) for k, x in near.items() if x}
    return CaseComparison(traj.case.id, tuple(signals), tuple(refs), t_end, rule, closeness,
                          tuple(missing), not_judged)


def plot_overlay(traj: Trajectory, refs: Mapping[str, Mapping[str, np.ndarray]],
                 path: str | Path, comparison: CaseComparison | None = None) -> Path:
    """One PNG: every compared signal (or, without participants, the main ones) over time.

    The participants are thin coloured lines, flightsim a black dashed line; a signal outside
    its band has its title in red.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    comparison = comparison or (compare(traj, refs) if refs else None)
    if comparison is not None and comparison.signals:
        names = [s.name for s in comparison.signals]
        by_name = {s.name: s for s in comparison.signals}
    else:
        names = [n for n in ("altitudeMsl_ft", "latitude_deg", "longitude_deg", "feVelocity_ft_s_X",
                             "feVelocity_ft_s_Y", "feVelocity_ft_s_Z", "eulerAngle_deg_Roll",
                             "eulerAngle_deg_Pitch", "eulerAngle_deg_Yaw",
                             "bodyAngularRateWrtEi_deg_s_Roll", "bodyAngularRateWrtEi_deg_s_Pitch",
                             "bodyAngularRateWrtEi_deg_s_Yaw", "mach", "localGravity_ft_s2",
                             "aero_bodyForce_lbf_X", "aero_bodyForce_lbf_Z") if n in traj.columns]
        by_name = {}
    ncol = 4 if len(names) > 9 else 3
    nrow = max(1, math.ceil(len(names) / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 2.3 * nrow), squeeze=False)
    fig.subplots_adjust(left=0.06, right=0.98, bottom=0.3 / (2.3 * nrow),
                        top=1.0 - 1.0 / (2.3 * nrow), wspace=0.3, hspace=0.5)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, name in zip(axes.flat, names, strict=False):
        for i, (sim, r) in enumerate(refs.items()):
            if name in r:
                ax.plot(r["time"], r[name], color=colors[i % len(colors)], lw=1.0, alpha=0.8,
                        label=sim)
        ax.plot(traj.t, traj.columns[name], "k--", lw=1.2, label="flightsim")
        ax.set_xlim(0.0, traj.case.duration_s)
        s = by_name.get(name)
        title = name if s is None else f"{name}  ({s.ratio:.2f} of band)"
        ax.set_title(title, fontsize=8, color="k" if s is None or s.passed else "r")
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.3)
    for ax in list(axes.flat)[len(names):]:
        ax.axis("off")
    handles = {}
    for ax in axes.flat:
        for line in ax.get_lines():
            handles.setdefault(line.get_label(), line)
    if handles:
        fig.legend(list(handles.values()), list(handles), loc="upper right", fontsize=8,
                   ncol=len(handles), frameon=False)
    verdict = "" if comparison is None else (" - PASS" if comparison.passed else " - FAIL")
    fig.suptitle(f"NESC case {traj.case.id}: {traj.case.title}{verdict}", fontsize=11,
                 y=1.0 - 0.15 / (2.3 * nrow), va="top")
    path = Path(path)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
