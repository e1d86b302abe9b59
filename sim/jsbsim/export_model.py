"""An exported JSBSim aircraft (:class:`JSBSimModel`): its files, its property map (where each
control's command, position and actuator state live, each engine's thrust) and its loader.

Apart from the writer so that a session or a plant that flies an exported model needs only this.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from flightsim.core.aircraft import Aircraft

#: JSBSim's weight-to-mass constant (FGJSBBase::slugtolb), lbf per slug
JSBSIM_SLUGTOLB = 32.174049
#: default radius of the flat planet, ft (see :func:`flightsim.jsbsim.export.export_jsbsim`)
FLAT_PLANET_RADIUS_FT = 1.0e10
#: property that holds every actuator and engine lag at equilibrium when 1
EQUILIBRIUM_PROPERTY = "flightsim/fcs-equilibrium"
#: JSBSim's standard command (and trim) properties for surfaces of these names
STANDARD_SURFACES = {
    "elevator": ("fcs/elevator-cmd-norm", "fcs/pitch-trim-cmd-norm"),
    "aileron": ("fcs/aileron-cmd-norm", "fcs/roll-trim-cmd-norm"),
    "rudder": ("fcs/rudder-cmd-norm", "fcs/yaw-trim-cmd-norm"),
}


class JSBSimExportError(ValueError):
    """An aircraft or an export option that cannot be written as a JSBSim model."""


@dataclass(frozen=True)
class ControlProperties:
    """Where one flightsim control lives in the exported JSBSim model.

    Attributes
    ----------
    name : str
        The flightsim control.
    kind : str
        ``"surface"`` (rad) or ``"throttle"`` (1).
    commands : tuple of str
        Properties whose sum is the command (the first one is the one to write).
    position : str
        The effector position property (after actuator and limits).
    state : str or None
        The actuator state property, None without an actuator.
    """

    name: str
    kind: str
    commands: tuple[str, ...]
    position: str
    state: str | None


@dataclass
class JSBSimModel:
    """An exported JSBSim aircraft: its files and its property map.

    Attributes
    ----------
    name : str
        JSBSim model name (the folder and file stem).
    root : pathlib.Path
        The aircraft path to give JSBSim (the folder that holds ``name/``).
    file : pathlib.Path
        The aircraft file, ``root/name/name.xml``.
    engine_dir : pathlib.Path
        Folder of the engine and thruster files.
    controls : dict of str to ControlProperties
        By flightsim control name, in input-vector order.
    engine_states : dict of str to str
        Engine lag state property by flightsim engine name (engines with a lag).
    thrust_forces : dict of str to str
        ``external_reactions`` force name by flightsim engine name (its magnitude is the
        property :func:`thrust_property`).
    planet : dict or None
        ``{"radius_ft", "GM_ft3_s2", "g_altitude_ft"}`` of the flat planet, or None.
    actuators : str
        ``"exact"`` or ``"native"``.
    """

    name: str
    root: Path
    file: Path
    engine_dir: Path
    controls: dict[str, ControlProperties]
    engine_states: dict[str, str] = field(default_factory=dict)
    thrust_forces: dict[str, str] = field(default_factory=dict)
    planet: dict | None = None
    actuators: str = "exact"

    def to_dict(self) -> dict:
        """Plain data (paths as strings)."""
        return {
            "name": self.name,
            "root": str(self.root),
            "file": str(self.file),
            "engine_dir": str(self.engine_dir),
            "controls": {k: {"kind": c.kind, "commands": list(c.commands), "position": c.position,
                             "state": c.state} for k, c in self.controls.items()},
            "engine_states": dict(self.engine_states),
            "thrust_forces": dict(self.thrust_forces),
            "planet": self.planet,
            "actuators": self.actuators,
        }

    def load(self, dt: float, integrators: tuple[int, int, int, int] | None = None, debug: int = 0):
        """A ``jsbsim.FGFDMExec`` with this model loaded.

        Parameters
        ----------
        dt : float
            Frame time, s (set before loading, as JSBSim needs).
        integrators : tuple of 4 int, optional
            ``simulation/integrator/{rate/rotational, rate/translational,
            position/rotational, position/translational}``; e.g. ``(5, 5, 5, 5)``
            for Adams-Bashforth 4. JSBSim's defaults when None.
        debug : int
            JSBSim debug level (0 is silent).

        Returns
        -------
        jsbsim.FGFDMExec
        """
        import jsbsim

        if not (dt > 0 and math.isfinite(dt)):
            raise JSBSimExportError(f"dt: expected a positive frame time in s, got {dt}")
        fdm = jsbsim.FGFDMExec(None)
        fdm.set_debug_level(debug)
        fdm.set_dt(dt)
        ok = fdm.load_model_with_paths(self.name, str(self.root), str(self.engine_dir),
                                       str(self.root / self.name / "Systems"))
        if not ok:
            raise JSBSimExportError(f"{self.file}: JSBSim could not load the exported model")
        if self.planet is not None:
            fdm["simulation/gravity-model"] = 0
        if integrators is not None:
            keys = ("rate/rotational", "rate/translational", "position/rotational",
                    "position/translational")
            for k, v in zip(keys, integrators, strict=True):
                fdm[f"simulation/integrator/{k}"] = v
        return fdm


def safe_name(name: str) -> str:
    s = re.sub(r"[^A-Za-z0-9_.-]", "_", name)
    if not s or not s[0].isalpha():
        s = "c_" + s
    return s


def thrust_property(engine: str) -> str:
    """The property holding one engine's thrust, lbf."""
    return f"propulsion/flightsim/{safe_name(engine)}-thrust-lbs"


def control_properties(aircraft: Aircraft) -> dict[str, ControlProperties]:
    """The command, position and state properties of every control, by name."""
    out: dict[str, ControlProperties] = {}
    k_thr = 0
    seen: set[str] = set()
    for name, c in aircraft.controls.items():
        s = safe_name(name)
        if s in seen:
            raise JSBSimExportError(f"controls: {name!r} clashes with another control as JSBSim name {s!r}")
        seen.add(s)
        if c.kind == "throttle":
            cmds: tuple[str, ...] = (f"fcs/throttle-cmd-norm[{k_thr}]",)
            k_thr += 1
            pos = f"fcs/{s}-pos-norm"
        elif name in STANDARD_SURFACES:
            cmds = STANDARD_SURFACES[name]
            pos = f"fcs/{s}-pos-rad"
        else:
            cmds = (f"fcs/{s}-cmd-rad",)
            pos = f"fcs/{s}-pos-rad"
        state = f"fcs/flightsim/{s}-actuator" if c.actuator is not None else None
        out[name] = ControlProperties(name, c.kind, cmds, pos, state)
    return out
