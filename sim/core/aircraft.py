"""The aircraft model as the loader gives it: an :class:`Aircraft` in internal units (ft, slug, s,
rad, lbf) and its parts, each number kept with its unit and source (:class:`Quantity`).

:mod:`flightsim.core.model` reads a file into these; :mod:`flightsim.core.params` packs one
into the kernel's arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from flightsim.core.units import G0_FT_S2
from flightsim.daveml.evaluate import DaveMLModel
from flightsim.daveml.tape import Tape

#: coefficients by aerodynamic axes, in the order the kernel stores them
COEFFICIENTS = {
    "stability": ("CD", "CY", "CL", "Cl", "Cm", "Cn"),
    "wind": ("CD", "CY", "CL", "Cl", "Cm", "Cn"),
    "body": ("CX", "CY", "CZ", "Cl", "Cm", "Cn"),
}


#: DAVE-ML propulsion outputs the kernel takes: body-axis force and moment
DAVEML_THRUST = ("Fx", "Fy", "Fz", "L", "M", "N")


@dataclass(frozen=True)
class Quantity:
    """A number as written in an aircraft file, with its internal value.

    Attributes
    ----------
    value : float or numpy.ndarray
        The value in internal units (ft, slug, s, rad, lbf).
    unit : str
        The unit it was written in.
    source : str
        Where it comes from, or ``assumed: <reason>``.
    raw : float or list
        The value as written.
    """

    value: Any
    unit: str
    source: str
    raw: Any = None


@dataclass(frozen=True)
class Actuator:
    """An effector's actuator: first or second order, with a rate limit.

    Attributes
    ----------
    order : int
        1 (lag ``time_constant``) or 2 (``natural_frequency``, ``damping``).
    time_constant : float
        s, for order 1.
    natural_frequency : float
        rad/s, for order 2.
    damping : float
        Damping ratio, for order 2.
    rate_limit : float
        Rate limit in the effector's unit per second (``inf`` when none).
    """

    order: int
    time_constant: float = 0.0
    natural_frequency: float = 0.0
    damping: float = 0.0
    rate_limit: float = math.inf


@dataclass(frozen=True)
class Control:
    """An effector input (a surface or a throttle).

    Attributes
    ----------
    name : str
        The control's name, also the aerodynamic variable of its deflection.
    kind : str
        ``"surface"`` (internal unit rad) or ``"throttle"`` (dimensionless).
    min, max : float
        Position limits (internal units).
    actuator : Actuator or None
        Its actuator; None means it follows its command at once.
    """

    name: str
    kind: str
    min: float
    max: float
    actuator: Actuator | None = None


@dataclass(frozen=True)
class Table:
    """A nonlinear aerodynamic term: a 1-D or 2-D table added to a coefficient.

    Attributes
    ----------
    coefficient : str
        The coefficient it adds to.
    inputs : tuple of str
        One or two variables.
    breakpoints : tuple of numpy.ndarray
        Breakpoints in internal units, strictly increasing.
    values : numpy.ndarray
        Values, shape ``(len(bp0),)`` or ``(len(bp0), len(bp1))``.
    multiplier : str or None
        A variable the table value multiplies, or None.
    source : str
        Where the table comes from.
    """

    coefficient: str
    inputs: tuple[str, ...]
    breakpoints: tuple[np.ndarray, ...]
    values: np.ndarray
    multiplier: str | None
    source: str


@dataclass(frozen=True)
class Engine:
    """A thrust-producing engine following one throttle control.

    Attributes
    ----------
    name : str
    throttle : str
        The throttle control it follows.
    time_constant : float
        First-order engine lag, s (0 for none).
    thrust_idle, thrust_per_throttle : float
        lbf at throttle 0, and per unit throttle.
    density_exponent : float
        Thrust scales with (rho / rho_SL) ** n.
    mach_slope : float
        Thrust scales with 1 + mach_slope * Mach.
    direction : numpy.ndarray
        Unit thrust axis in body axes.
    position : numpy.ndarray
        Thrust point in body axes, ft (same reference as the CG).
    """

    name: str
    throttle: str
    time_constant: float
    thrust_idle: float
    thrust_per_throttle: float
    density_exponent: float
    mach_slope: float
    direction: np.ndarray
    position: np.ndarray


@dataclass(frozen=True)
class Sensor:
    """A first-order transducer on a named signal.

    Attributes
    ----------
    name : str
    signal : str
        One of :data:`SENSOR_SIGNALS`.
    time_constant : float
        s (0 means no lag).
    noise_std, bias : float
        In the signal's internal unit.
    """

    name: str
    signal: str
    time_constant: float
    noise_std: float = 0.0
    bias: float = 0.0


@dataclass(frozen=True)
class DaveMLInput:
    """How one DAVE-ML input is fed: a kernel signal, converted to the file's unit.

    Attributes
    ----------
    name : str
        The DAVE-ML input (name or varID, as the aircraft file writes it).
    signal : str
        A key of :data:`DAVEML_SIGNALS` or a control name.
    unit : str
        The unit the file wants (a flightsim unit, or ``percent``).
    scale : float
        Internal value times ``scale`` is the value in ``unit``.
    """

    name: str
    signal: str
    unit: str
    scale: float


@dataclass(frozen=True)
class DaveMLFile:
    """One ``[daveml.aero]`` or ``[daveml.propulsion]`` table.

    Attributes
    ----------
    role : str
        ``"aero"`` (outputs: coefficients) or ``"propulsion"`` (outputs: thrust force and
        moment, body axes, about the aero reference point).
    file : str
        The DAVE-ML file, resolved.
    source : str
        Where it comes from.
    inputs : tuple of DaveMLInput
    outputs : tuple of (str, str)
        ``(destination, DAVE-ML variable)``: a coefficient name of the aircraft's aero axes,
        or one of :data:`DAVEML_THRUST`.
    model : DaveMLModel
        The loaded file.
    """

    role: str
    file: str
    source: str
    inputs: tuple[DaveMLInput, ...]
    outputs: tuple[tuple[str, str], ...]
    model: DaveMLModel = field(compare=False, repr=False)


@dataclass(frozen=True)
class DaveML:
    """An aircraft's DAVE-ML models and their compiled tape (inputs and outputs in file order).

    Attributes
    ----------
    files : tuple of DaveMLFile
    tape : Tape
        One tape for all files: its inputs and outputs are the files', concatenated.
    """

    files: tuple[DaveMLFile, ...]
    tape: Tape = field(compare=False, repr=False)


@dataclass
class Aircraft:
    """An aircraft in internal units, as read from its file.

    Attributes
    ----------
    name, description : str
    path : str
        The file it was read from.
    mass : float
        slug.
    inertia : numpy.ndarray
        3x3 inertia tensor about the CG in body axes, slug ft^2.
    cg, aero_ref : numpy.ndarray
        Body-axis positions, ft.
    S, b, cbar : float
        Reference area (ft^2), span and mean chord (ft).
    controls : dict of str to Control
        In file order; this is the order of the input vector.
    aero_axes : str
        ``"stability"``, ``"wind"`` or ``"body"``.
    terms : dict
        ``{coefficient: {variable: derivative}}`` in internal units.
    tables : list of Table
    polar : tuple or None
        ``(CD0, k, CL_min_drag)``.
    engines : list of Engine
    sensors : dict of str to Sensor
    envelope : dict of str to float
    reference : dict of str to Quantity
    quantities : dict of str to Quantity
        Every quantity of the file by its dotted key, with its source.
    daveml : DaveML or None
        Coefficients and thrust from DAVE-ML files (added to the terms, tables and engines).
    """

    name: str
    description: str
    path: str
    mass: float
    inertia: np.ndarray
    cg: np.ndarray
    aero_ref: np.ndarray
    S: float
    b: float
    cbar: float
    controls: dict[str, Control]
    aero_axes: str
    terms: dict[str, dict[str, float]]
    tables: list[Table]
    polar: tuple[float, float, float] | None
    engines: list[Engine]
    sensors: dict[str, Sensor]
    envelope: dict[str, float] = field(default_factory=dict)
    reference: dict[str, Quantity] = field(default_factory=dict)
    quantities: dict[str, Quantity] = field(default_factory=dict)
    daveml: DaveML | None = None

    @property
    def control_names(self) -> list[str]:
        """Names of the inputs, in input-vector order."""
        return list(self.controls)

    @property
    def weight_lbf(self) -> float:
        """Weight at standard gravity, lbf."""
        return self.mass * G0_FT_S2

    def to_dict(self) -> dict:
        """A plain-data summary in the file's units, with sources."""
        return {
            "name": self.name,
            "description": self.description,
            "path": self.path,
            "aero_axes": self.aero_axes,
            "controls": {
                c.name: {
                    "kind": c.kind,
                    "min": c.min,
                    "max": c.max,
                    "actuator": None if c.actuator is None else vars(c.actuator),
                }
                for c in self.controls.values()
            },
            "engines": [e.name for e in self.engines],
            "daveml": None if self.daveml is None else {
                f.role: {"file": f.file, "source": f.source,
                         "inputs": {i.name: {"signal": i.signal, "unit": i.unit} for i in f.inputs},
                         "outputs": dict(f.outputs)}
                for f in self.daveml.files},
            "sensors": {s.name: s.signal for s in self.sensors.values()},
            "quantities": {
                k: {"value": q.raw, "unit": q.unit, "source": q.source}
                for k, q in self.quantities.items()
            },
        }
