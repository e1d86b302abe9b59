"""NASA's NESC atmospheric check-cases (NASA/TM-2015-218675, Murri, Jackson and Shelton, 2015).

The NESC compared six independent 6-DOF simulations on fifteen atmospheric cases; flightsim flies
them on its one dynamics function and compares the result with the participants' spread. This
module reads the case definitions (``aircraft/nesc/cases.toml``, the cases restated as data);
:mod:`~flightsim.nesc.vehicles`, :mod:`~flightsim.nesc.f16`, :mod:`~flightsim.nesc.flights` and
:mod:`~flightsim.nesc.comparison` fly and judge them.
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from flightsim.core.earth import Planet
from flightsim.core.model import aircraft_dir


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
NOT_FLOWN = {"12": "case 12 is Mach 2; the NESC F-16 package's aerodynamics are subsonic "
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


def case_def(case: str | CaseDef, cases: Mapping[str, CaseDef] | None) -> CaseDef:
    if isinstance(case, CaseDef):
        return case
    cases = cases if cases is not None else load_cases()
    key = str(case)
    if key not in cases and key.isdigit() and len(key) == 1:
        key = "0" + key
    if key not in cases:
        raise NescError(f"unknown case {case!r}; expected one of {', '.join(cases)}")
    return cases[key]
