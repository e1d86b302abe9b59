"""Flying a recorded control history: ``flightsim replay --inputs FILE.csv AIRCRAFT``.

Drives an aircraft open loop with the control columns of a CSV file and
overlays the file's states on the flown ones (under ``/recorded`` in the
recording, in the same plots). Two kinds of CSV are read:

* ``flightsim simulate --csv``: columns ``name [unit]``; the inputs are the
  ``<control>_cmd`` columns; every state column present gives the exact
  initial state.
* a JSBSim CSV log (first column ``Time``) with property-name columns,
  mapped by :data:`JSBSIM_SIGNALS` (states) and :func:`jsbsim_control_columns`
  (controls): ``fcs/<control>-pos-rad``, ``fcs/<control>-pos-deg``,
  ``fcs/<control>-pos-norm`` (throttles also ``fcs/throttle-pos-norm[0]`` and
  ``fcs/throttle-cmd-norm[0]``), and for an ``aileron`` also
  ``fcs/left-aileron-pos-rad``. JSBSim's surface *positions* become our
  *commands*, so our actuator models act on them once more; sign conventions
  are taken as they are. ``mapping`` (``--map COLUMN=NAME[*SCALE]``) adds or
  overrides any column, e.g. ``fcs/elevator-pos-rad=elevator*-1``.

The controls are sampled with a zero-order hold at each step's start; the
initial state comes from the file's first row (V, α, β, φ, θ, ψ, p, q, r, h,
north, east where present; otherwise the aircraft's reference values). A
recording of such a flight re-flies (``flightsim replay``) through
:func:`refly_inputs`, from the same file (checked by its SHA-256).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from flightsim.core.model import load_aircraft
from flightsim.core.params import build
from flightsim.core.simulate import FlightLog, simulate
from flightsim.core.state import make_state, set_auxiliary_states
from flightsim.core.units import DEG, wrap_angle
from flightsim.recording import RecordingError
from flightsim.recording.layout import file_sha256
from flightsim.recording.recorder import COLORS, Recorder
from flightsim.recording.reflyers import register_reflyer
from flightsim.recording.view import STATE_GROUPS, flight_summary_markdown
from flightsim.validation import did_you_mean, read_csv_table

#: JSBSim property -> (flightsim signal, factor to internal units)
JSBSIM_SIGNALS = {
    "velocities/vt-fps": ("V", 1.0),
    "aero/alpha-rad": ("alpha", 1.0), "aero/alpha-deg": ("alpha", DEG),
    "aero/beta-rad": ("beta", 1.0), "aero/beta-deg": ("beta", DEG),
    "attitude/phi-rad": ("phi", 1.0), "attitude/phi-deg": ("phi", DEG),
    "attitude/theta-rad": ("theta", 1.0), "attitude/theta-deg": ("theta", DEG),
    "attitude/psi-rad": ("psi", 1.0), "attitude/psi-deg": ("psi", DEG),
    "velocities/p-rad_sec": ("p", 1.0), "velocities/p-deg_sec": ("p", DEG),
    "velocities/q-rad_sec": ("q", 1.0), "velocities/q-deg_sec": ("q", DEG),
    "velocities/r-rad_sec": ("r", 1.0), "velocities/r-deg_sec": ("r", DEG),
    "position/h-sl-ft": ("h", 1.0),
    "flight-path/gamma-rad": ("gamma", 1.0), "flight-path/gamma-deg": ("gamma", DEG),
}



class FlightFileError(ValueError):
    """A CSV flight file that cannot be read or mapped onto the aircraft."""


@dataclass
class FlightFile:
    """A recorded flight read from a CSV file.

    Attributes
    ----------
    path : Path
    kind : str
        ``"flightsim"`` or ``"jsbsim"``.
    t : numpy.ndarray
        s.
    columns : dict
        Header -> values as in the file.
    """

    path: Path
    kind: str
    t: np.ndarray
    columns: dict[str, np.ndarray]


def read_flight_csv(path: str | Path) -> FlightFile:
    """Read a ``flightsim simulate --csv`` file or a JSBSim CSV log (checked by
    :func:`flightsim.validation.read_csv_table`: encoding, size, finite numbers, time increasing)."""
    path = Path(path)
    head, data = read_csv_table(path, FlightFileError, {"t [s]": "a flightsim CSV",
                                                          "Time": "a JSBSim CSV log"})
    kind = "flightsim" if head[0] == "t [s]" else "jsbsim"
    return FlightFile(path, kind, data[:, 0], {h: data[:, i] for i, h in enumerate(head[1:], start=1)})


def jsbsim_control_columns(control: str, kind: str) -> list[tuple[str, float]]:
    """JSBSim columns (with their factor to internal units) that can drive a control, in preference order."""
    if kind == "throttle":
        return [(f"fcs/{control}-pos-norm", 1.0), (f"fcs/{control}-pos-norm[0]", 1.0),
                (f"fcs/{control}-cmd-norm[0]", 1.0), (f"fcs/{control}-cmd-norm", 1.0)]
    cols = [(f"fcs/{control}-pos-rad", 1.0), (f"fcs/{control}-pos-deg", DEG)]
    if control == "aileron":
        cols += [("fcs/left-aileron-pos-rad", 1.0), ("fcs/left-aileron-pos-deg", DEG)]
    return cols


def parse_mapping(items: list[str] | None) -> dict[str, tuple[str, float]]:
    """``COLUMN=NAME[*SCALE]`` items to ``{column: (name, scale)}``."""
    out = {}
    for item in items or []:
        col, sep, rhs = item.rpartition("=")
        name, _, scale = rhs.partition("*")
        try:
            k = float(scale) if scale else 1.0
        except ValueError:
            k = math.nan
        if not sep or not col or not name or not math.isfinite(k):
            raise FlightFileError(f"--map {item!r}: expected COLUMN=NAME or COLUMN=NAME*SCALE")
        out[col.strip()] = (name.strip(), k)
    return out


def map_flight_file(ff: FlightFile, params, mapping: dict[str, tuple[str, float]] | None = None):
    """The file's control columns and state columns in flightsim names and internal units.

    Returns
    -------
    controls : dict
        Control name -> values (rad, or 0..1), one per file row.
    states : dict
        Signal name (an output or state name) -> values, internal units.
    """
    ac = params.aircraft
    controls, states = {}, {}
    source: dict[str, str] = {}  # control -> the column it comes from
    if ff.kind == "flightsim":
        units = _flightsim_units(params)
        for h, v in ff.columns.items():
            if h in (mapping or {}):
                continue
            name, unit = _name_and_unit(h)
            if name not in units:
                hint = did_you_mean(name, units)
                raise FlightFileError(f"{ff.path}: line 1, column {h!r}: expected a column of {ac.name}'s "
                                      f"flight log (a signal, a state or a <control>_cmd){hint}, found an "
                                      "unknown name")
            if unit != units[name]:
                raise FlightFileError(f"{ff.path}: line 1, column {h!r}: expected {name} in "
                                      f"[{units[name]}], found [{unit}]")
            if name.endswith("_cmd") and name[:-4] in ac.controls:
                controls[name[:-4]], source[name[:-4]] = v, h
            else:
                states[name] = v
    else:
        for h, (name, k) in JSBSIM_SIGNALS.items():
            if h in ff.columns:
                states.setdefault(name, ff.columns[h] * k)
        for c, ctl in ac.controls.items():
            for h, k in jsbsim_control_columns(c, ctl.kind):
                if h in ff.columns:
                    controls[c], source[c] = ff.columns[h] * k, h
                    break
    for h, (name, k) in (mapping or {}).items():
        if h not in ff.columns:
            raise FlightFileError(f"--map {h}: no such column in {ff.path}")
        if name in ac.controls:
            controls[name], source[name] = ff.columns[h] * k, h
        elif name in params.output_indices or name in params.state_indices:
            states[name] = ff.columns[h] * k
        else:
            raise FlightFileError(f"--map {h}={name}: {name!r} is neither a control "
                                  f"({', '.join(ac.controls)}) nor a flightsim signal")
    if not controls:
        raise FlightFileError(f"{ff.path}: no control columns found for {', '.join(ac.controls)} "
                              "(use --map COLUMN=CONTROL)")
    for c, v in controls.items():  # inside the limits the command line holds a control to
        ctl = ac.controls[c]
        bad = np.flatnonzero((v < ctl.min - 1e-9 * max(1.0, abs(ctl.min)))
                             | (v > ctl.max + 1e-9 * max(1.0, abs(ctl.max))))
        if bad.size:
            i = int(bad[0])
            f, unit = (math.degrees, " deg") if ctl.kind == "surface" else (float, "")
            raise FlightFileError(f"{ff.path}: line {i + 2}, column {source[c]!r}: expected {c} within its "
                                  f"limits [{f(ctl.min):.6g}, {f(ctl.max):.6g}]{unit} ({ac.path}), found "
                                  f"{f(float(v[i])):.6g}{unit}")
    return controls, states


def _name_and_unit(header: str) -> tuple[str, str]:
    """``"alpha [rad]"`` -> ``("alpha", "rad")`` (no brackets: no unit)."""
    name, sep, rest = header.rpartition(" [")
    if not sep or not rest.endswith("]"):
        return header, ""
    return name, rest[:-1]


def _flightsim_units(params) -> dict[str, str]:
    """The unit of every column ``flightsim simulate --csv`` writes for this aircraft."""
    units = {s.name: s.unit for s in params.states}
    units.update({s.name: s.unit for s in params.outputs})
    units.update({f"{s.name}_cmd": s.unit for s in params.inputs})
    return units


def _initial_state(params, states: dict[str, np.ndarray], u0: np.ndarray) -> np.ndarray:
    if all(s in states for s in params.state_names):
        return np.array([states[s][0] for s in params.state_names])
    ref = params.aircraft.reference

    def first(name, default):
        return float(states[name][0]) if name in states else default

    V = first("V", ref["speed"].value if "speed" in ref else math.nan)
    if not math.isfinite(V):
        raise FlightFileError("the file has no airspeed (V) and the aircraft no [reference] speed")
    alpha = first("alpha", ref["alpha"].value if "alpha" in ref else 0.0)
    gamma = first("gamma", ref["gamma"].value if "gamma" in ref else 0.0)
    x0 = make_state(params, V=V, altitude=first("h", ref["altitude"].value if "altitude" in ref else 0.0),
                    alpha=alpha, beta=first("beta", 0.0), phi=first("phi", 0.0),
                    theta=first("theta", alpha + gamma), psi=first("psi", 0.0), p=first("p", 0.0),
                    q=first("q", 0.0), r=first("r", 0.0), north=first("north", 0.0),
                    east=first("east", 0.0), controls=u0)
    set_auxiliary_states(params, x0, u0)
    return x0


@dataclass
class InputsFlight:
    """A flight driven by a recorded control history, beside the recorded states.

    Attributes
    ----------
    log : FlightLog
    file : FlightFile
    controls, held : list of str
        Controls driven from the file, and those held at their reference value.
    overlay : dict
        Signal -> (file times, recorded values, internal units).
    max_difference : dict
        Signal -> largest |flown - recorded| over the flight (the recorded values
        interpolated at the flown times), internal units.
    """

    log: FlightLog
    file: FlightFile
    controls: list[str]
    held: list[str]
    overlay: dict[str, np.ndarray]
    max_difference: dict[str, float]


def fly_inputs(csv_path: str | Path, aircraft: str, dt: float | None = None,
               mapping: dict[str, tuple[str, float]] | None = None) -> InputsFlight:
    """Fly ``aircraft`` open loop with the control history of a CSV file (zero-order hold).

    Parameters
    ----------
    csv_path : str or Path
    aircraft : str
        Shipped aircraft name or TOML path.
    dt : float, optional
        RK4 step, s (default: the file's median sample interval).
    mapping : dict, optional
        Extra or overriding ``{column: (name, scale)}`` (see :func:`parse_mapping`).
    """
    ff = read_flight_csv(csv_path)
    params = build(load_aircraft(aircraft))
    controls, states = map_flight_file(ff, params, mapping)
    step = float(np.median(np.diff(ff.t))) if dt is None else float(dt)
    if not (step > 0 and math.isfinite(step)):
        raise FlightFileError(f"dt: expected a positive step in s, got {step}")
    n = int(round((ff.t[-1] - ff.t[0]) / step))
    if n < 1:
        raise FlightFileError(f"{ff.path}: spans {ff.t[-1] - ff.t[0]:g} s, less than one step of {step:g} s")
    tk = ff.t[0] + step * np.arange(n)
    rows = np.clip(np.searchsorted(ff.t, tk + 1e-9 * step, side="right") - 1, 0, ff.t.size - 1)
    ref = params.aircraft.reference
    U = np.empty((n, params.nu))
    held = []
    for i, c in enumerate(params.input_names):
        if c in controls:
            U[:, i] = controls[c][rows]
        else:
            U[:, i] = ref[c].value if c in ref else 0.0
            held.append(c)
    x0 = _initial_state(params, states, U[0])
    log = simulate(params, x0, U, n * step, step, t0=float(ff.t[0]))
    log.meta["initial_condition"] = f"first row of {ff.path.name}"
    overlay, maxdiff = {}, {}
    for name, v in states.items():
        overlay[name] = v
        flown = log[name]
        rec = np.interp(log.t, ff.t, v)
        if name in ("phi", "psi", "chi"):
            dv = wrap_angle(flown - rec)
        else:
            dv = flown - rec
        maxdiff[name] = float(np.max(np.abs(dv))) if dv.size else 0.0
    return InputsFlight(log, ff, [c for c in params.input_names if c in controls], held, overlay, maxdiff)


def record_inputs_flight(fl: InputsFlight, path: str | Path | None = None, *, spawn: bool = False,
                         connect: str | None = None, args: dict[str, Any] | None = None,
                         command: str = "") -> Recorder:
    """Record a :func:`fly_inputs` flight with the file's states overlaid under ``/recorded``."""
    log, p = fl.log, fl.log.params
    props = {"kind": "inputs", "replay_entry": "inputs",
             "args": json.dumps(args or {}), "command": command or "flightsim replay --inputs",
             "seed": "none (no random inputs)", "inputs_file": str(fl.file.path.resolve()),
             "inputs_sha256": file_sha256(fl.file.path),
             "aircraft_file": str(Path(p.aircraft.path).resolve()),
             "dt": float(log.meta["dt"]), "x0": log.X[0], "u0": log.U[0]}
    md = flight_summary_markdown(log, title=f"{p.aircraft.name} flown with the controls of "
                                 f"{fl.file.path.name}")
    md += (f"\nControls from the file ({fl.file.kind} CSV): {', '.join(fl.controls) or 'none'}; "
           f"held at their reference value: {', '.join(fl.held) or 'none'}.\n\n"
           "| signal | largest difference, flown - recorded | unit |\n|---|---:|---|\n")
    units = log.units()
    for name, d in fl.max_difference.items():
        deg = units.get(name, "").startswith("rad")
        unit = units.get(name, "").replace("rad", "deg")
        md += f"| {name} | {math.degrees(d) if deg else d:.6g} | {unit} |\n"
    rec = Recorder(path, spawn=spawn, connect=connect,
                   name=f"{p.aircraft.name} inputs from {fl.file.path.name}")
    si = p.state_indices
    ned = log.X[:, [si["north"], si["east"], si["down"]]]
    with rec:
        rec.begin(p, properties=props, summary=md, overlay=True, path_ned=ned - ned[0])
        rec.log_flight_log(log)
        for name, v in fl.overlay.items():
            group = next((g for g in STATE_GROUPS if name in g[1]), None)
            if group is not None:  # a lighter shade of the flown series' colour
                entity, names, deg, labels, _unit = group
                i = names.index(name)
                label, colour = labels[i], COLORS["multi"][i]
                entity = f"recorded/{entity.split('/', 1)[1]}/{name}"
            elif name in p.aircraft.controls:
                deg = p.aircraft.controls[name].kind == "surface"
                label, colour, entity = "position", COLORS["response"], f"recorded/controls/{name}"
            else:
                continue
            rec.style_series(entity, [f"{label} (recorded)"],
                             [tuple(int(c + 0.55 * (255 - c)) for c in colour)], [1.5])
            rec.log_series(entity, fl.file.t, np.degrees(v) if deg else v)
        rec.status = log.status
    return rec


def refly_inputs(props: dict[str, Any], out: Path, allow_scripts: frozenset[Path] = frozenset()) -> None:
    """Re-fly a recorded :func:`fly_inputs` flight (the same file and arguments) to ``out``.

    The recorded arguments are data, checked for type before use; runs no script."""
    try:
        a = json.loads(props["args"]) if isinstance(props.get("args"), str) else None
    except ValueError:
        a = None
    f = props.get("inputs_file")
    mapping_raw = a.get("mapping", {}) if isinstance(a, dict) else None
    if (not isinstance(a, dict) or not isinstance(f, str) or not isinstance(a.get("aircraft"), str)
            or not isinstance(a.get("dt"), float | int | type(None)) or isinstance(a.get("dt"), bool)
            or not isinstance(mapping_raw, dict)
            or not all(isinstance(v, list) and len(v) == 2 and isinstance(v[0], str)
                       and isinstance(v[1], float | int) for v in mapping_raw.values())):
        raise RecordingError("properties args / inputs_file: expected the recorded replay --inputs arguments "
                             "(aircraft, dt, mapping as a JSON object; the inputs file's path)")
    if props.get("inputs_sha256") and file_sha256(f) != props["inputs_sha256"]:
        raise RecordingError(f"{f}: the inputs file changed since the recording (SHA-256 differs)")
    ac_file = props.get("aircraft_file", "")
    aircraft = ac_file if isinstance(ac_file, str) and ac_file and Path(ac_file).is_file() else a["aircraft"]
    mapping = {k: (v[0], float(v[1])) for k, v in mapping_raw.items()}
    fl = fly_inputs(f, aircraft, dt=a.get("dt"), mapping=mapping)
    record_inputs_flight(fl, out, args=a, command=str(props.get("command", "")))


register_reflyer("inputs", refly_inputs)
