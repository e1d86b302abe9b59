"""The inputs of the identification: a published linear model, its flight condition and the aircraft's mass.

:class:`LinearSource` holds a state space with named signals (read from a plant file by
:func:`source_from_plant`, units taken from the signal names by :func:`parse_signal`);
:class:`FlightPoint` and :class:`MassGeometry` the trim and the mass properties it was taken at.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from flightsim.core.atmosphere import atmosphere
from flightsim.core.units import G0_FT_S2, UNITS

LATERAL_STATES = ("beta", "p", "r", "phi")


LONGITUDINAL_STATES = ("V", "alpha", "q", "theta")


#: aircraft-file variable of each state column
COLUMN_VAR = {"beta": "beta", "p": "p_hat", "r": "r_hat", "alpha": "alpha", "q": "q_hat", "V": "mach"}


LATERAL_COEFS = ("CY", "Cl", "Cn")


LONGITUDINAL_COEFS = ("CL", "CD", "Cm")


#: signal suffixes and their units (longest first)
_SUFFIXES = (("_deg_s", "deg/s"), ("_rad_s", "rad/s"), ("_ft_s2", "ft/s^2"), ("_ft_s", "ft/s"),
             ("_deg", "deg"), ("_rad", "rad"), ("_g", "g"))


_CANONICAL = {"phi": "phi", "beta": "beta", "p": "p", "r": "r", "q": "q", "alpha": "alpha",
              "theta": "theta", "V": "V", "v_p": "V", "a_y": "ay", "ay": "ay"}


_SIGNAL_UNIT_KIND = {"phi": "angle", "beta": "angle", "alpha": "angle", "theta": "angle",
                     "p": "angular rate", "q": "angular rate", "r": "angular rate", "V": "speed",
                     "ay": "acceleration"}


_ACCEL_UNITS = {"ft/s^2": 1.0, "g": G0_FT_S2}


class IdentificationError(ValueError):
    """A source model, flight condition or request the converter cannot use; the message
    says what was wrong and what was expected."""


@dataclass(frozen=True)
class FlightPoint:
    """The trim condition of the source model.

    Attributes
    ----------
    V : float
        True airspeed, ft/s.
    rho : float
        Air density, slug/ft^3.
    a_sound : float
        Speed of sound, ft/s (for Mach derivatives).
    alpha : float
        Trim angle of attack, rad.
    gamma : float
        Trim flight-path angle, rad (theta0 = alpha + gamma).
    g : float
        Gravity, ft/s^2.
    thrust : float or None
        Trim thrust, lbf (along body x through the CG); needed for longitudinal rows.
    """

    V: float
    rho: float
    a_sound: float
    alpha: float = 0.0
    gamma: float = 0.0
    g: float = G0_FT_S2
    thrust: float | None = None

    def __post_init__(self):
        for k in ("V", "rho", "a_sound", "g"):
            v = getattr(self, k)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise IdentificationError(f"flight point: {k} must be a positive number, got {v!r}")
        for k in ("alpha", "gamma"):
            v = getattr(self, k)
            if not (math.isfinite(v) and abs(v) < 0.5 * math.pi):
                raise IdentificationError(f"flight point: {k} must be finite and within +-90 deg "
                                          f"(rad), got {v!r}")

    @property
    def theta(self) -> float:
        """Trim pitch angle, rad."""
        return self.alpha + self.gamma

    @property
    def qbar(self) -> float:
        """Dynamic pressure, psf."""
        return 0.5 * self.rho * self.V * self.V

    @property
    def mach(self) -> float:
        """Mach number."""
        return self.V / self.a_sound

    @classmethod
    def at(cls, altitude_ft: float, *, mach: float | None = None, speed_ft_s: float | None = None,
           alpha: float = 0.0, gamma: float = 0.0, thrust: float | None = None,
           g: float = G0_FT_S2) -> FlightPoint:
        """A point in the US76 atmosphere at a Mach number or a true airspeed (give one).

        Parameters
        ----------
        altitude_ft : float
        mach, speed_ft_s : float, optional
        alpha, gamma : float
            rad.
        thrust : float, optional
            lbf.
        g : float
            ft/s^2.
        """
        if (mach is None) == (speed_ft_s is None):
            raise IdentificationError("flight point: give exactly one of mach, speed_ft_s")
        atm = atmosphere(float(altitude_ft))
        V = mach * atm.a_ft_s if mach is not None else float(speed_ft_s)
        return cls(V=V, rho=atm.rho_slug_ft3, a_sound=atm.a_ft_s, alpha=alpha, gamma=gamma,
                   thrust=thrust, g=g)

    @classmethod
    def from_trim(cls, trim_point) -> FlightPoint:
        """The point of a :class:`flightsim.analysis.trim.TrimPoint` (straight, wings level)."""
        f = trim_point.flight
        if abs(f["phi"]) > 1e-9 or abs(f["beta"]) > 1e-9 or abs(f.get("turn_rate", 0.0)) > 1e-12:
            raise IdentificationError("flight point: the trim must be straight, wings level and "
                                      f"unyawed (phi = {f['phi']:.3g}, beta = {f['beta']:.3g} rad)")
        return cls(V=f["V"], rho=trim_point.output("rho"), a_sound=trim_point.output("a_sound"),
                   alpha=f["alpha"], gamma=f["gamma"], thrust=trim_point.output("thrust"),
                   g=trim_point.params.env.g_ft_s2)


@dataclass(frozen=True)
class MassGeometry:
    """Mass, body-axis inertia about the CG (Etkin's Ixz sign) and reference geometry.

    Attributes
    ----------
    mass : float
        slug.
    Ixx, Iyy, Izz, Ixz : float
        slug ft^2, body axes; ``Ixz = integral of x z dm``.
    S, b, cbar : float
        ft^2, ft, ft.
    """

    mass: float
    Ixx: float
    Iyy: float
    Izz: float
    Ixz: float
    S: float
    b: float
    cbar: float

    def __post_init__(self):
        for k in ("mass", "Ixx", "Iyy", "Izz", "S", "b", "cbar"):
            v = getattr(self, k)
            if not (math.isfinite(v) and v > 0):
                raise IdentificationError(f"mass and geometry: {k} must be positive, got {v!r}")
        if not (math.isfinite(self.Ixz) and self.Ixz ** 2 < self.Ixx * self.Izz):
            raise IdentificationError(f"mass and geometry: Ixz = {self.Ixz!r} must satisfy "
                                      f"Ixz^2 < Ixx Izz ({self.Ixx * self.Izz:.6g})")

    @classmethod
    def from_aircraft(cls, aircraft) -> MassGeometry:
        """From a :class:`flightsim.core.aircraft.Aircraft` (refuses Ixy, Iyz: not symmetric)."""
        J = np.asarray(aircraft.inertia, dtype=float)
        if abs(J[0, 1]) > 0 or abs(J[1, 2]) > 0:
            raise IdentificationError(f"{aircraft.name}: the converter needs a symmetric aircraft "
                                      "(Ixy = Iyz = 0)")
        return cls(aircraft.mass, J[0, 0], J[1, 1], J[2, 2], -J[0, 2], aircraft.S, aircraft.b,
                   aircraft.cbar)

    def lateral_inertia(self, axes: str, alpha: float) -> np.ndarray:
        """The roll-yaw block ``[[Ixx, -Ixz], [-Ixz, Izz]]`` in body or stability axes at alpha."""
        J = np.array([[self.Ixx, 0.0, -self.Ixz], [0.0, self.Iyy, 0.0], [-self.Ixz, 0.0, self.Izz]])
        if axes == "stability":
            ca, sa = math.cos(alpha), math.sin(alpha)
            R = np.array([[ca, 0.0, sa], [0.0, 1.0, 0.0], [-sa, 0.0, ca]])  # body -> stability
            J = R @ J @ R.T
        elif axes != "body":
            raise IdentificationError(f"axes {axes!r}: expected 'stability' or 'body'")
        return J[np.ix_([0, 2], [0, 2])]


@dataclass
class LinearSource:
    """A published linear model in internal units, with canonical signal names.

    Attributes
    ----------
    A, B, C, D : numpy.ndarray
        ``x_dot = A x + B u``, ``y = C x + D u`` (rad, rad/s, ft/s, ft/s^2).
    states : list of str
        Canonical state names (:data:`LATERAL_STATES`, :data:`LONGITUDINAL_STATES`).
    inputs : list of str
        Control names (as they will be named in the aircraft file).
    outputs : list of str
        Canonical output names (states, or ``ay``).
    axes : str
        ``"stability"`` or ``"body"``: the frame of the source's p, r and moments.
    moments : str
        ``"primed"`` or ``"unprimed"``: what the p and r rows hold (module docstring).
    label : str
        Where the model comes from, for the ``source`` of each identified number.
    units : dict of str to str
        The source unit of every signal (for reports).
    scale : dict of str to float
        Factor from the source unit to the internal one, per signal.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: list[str]
    inputs: list[str]
    outputs: list[str]
    axes: str = "stability"
    moments: str = "primed"
    label: str = "source model"
    units: dict = field(default_factory=dict)
    scale: dict = field(default_factory=dict)

    def __post_init__(self):
        n, m, p = len(self.states), len(self.inputs), len(self.outputs)
        try:
            mats = [np.asarray(M, dtype=float) for M in (self.A, self.B, self.C, self.D)]
        except (TypeError, ValueError):
            raise IdentificationError(f"{self.label}: A, B, C, D must be matrices of numbers") from None
        for name, M, shape in zip("ABCD", mats, ((n, n), (n, m), (p, n), (p, m)), strict=True):
            if M.size == 0 and 0 in shape:
                M.shape = shape
            if M.shape != shape:
                raise IdentificationError(f"{self.label}: {name} must be {shape[0]}x{shape[1]} for "
                                          f"states {self.states}, inputs {self.inputs} and outputs "
                                          f"{self.outputs}; got {M.shape}")
        self.A, self.B, self.C, self.D = mats
        for name, M in (("A", self.A), ("B", self.B), ("C", self.C), ("D", self.D)):
            if not np.all(np.isfinite(M)):
                raise IdentificationError(f"{self.label}: {name} has non-finite entries")
        allowed = set(LATERAL_STATES) | set(LONGITUDINAL_STATES)
        for s in self.states:
            if s not in allowed:
                raise IdentificationError(f"{self.label}: state {s!r} is not supported; expected "
                                          f"some of {', '.join(LATERAL_STATES + LONGITUDINAL_STATES)}")
        if len(set(self.states)) != n:
            raise IdentificationError(f"{self.label}: repeated state names {self.states}")
        for o in self.outputs:
            if o not in self.states and o != "ay":
                raise IdentificationError(f"{self.label}: output {o!r} must be a state or 'ay'")
        if len(set(self.inputs)) != m:
            raise IdentificationError(f"{self.label}: repeated input names {self.inputs}")
        for u in self.inputs:
            if u in COLUMN_VAR or u in allowed or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", u):
                raise IdentificationError(f"{self.label}: input name {u!r} cannot be a control name "
                                          "(it must be an identifier unlike a state or aerodynamic "
                                          "variable; map it with control_map)")
        if self.axes not in ("stability", "body"):
            raise IdentificationError(f"{self.label}: axes {self.axes!r}: expected 'stability' or "
                                      "'body'")
        if self.moments not in ("primed", "unprimed"):
            raise IdentificationError(f"{self.label}: moments {self.moments!r}: expected 'primed' "
                                      "or 'unprimed'")

    def index(self, name: str) -> int:
        """Position of a state."""
        return self.states.index(name)

    def to_source_units(self, A, B, C, D) -> tuple[np.ndarray, ...]:
        """Matrices in internal units (ordered like this source) converted to the source's units."""
        sx = np.array([self.scale.get(s, 1.0) for s in self.states])
        su = np.array([self.scale.get(u, 1.0) for u in self.inputs])
        sy = np.array([self.scale.get(f"out:{o}", self.scale.get(o, 1.0)) for o in self.outputs])
        A = np.asarray(A) / sx[:, None] * sx[None, :]
        B = np.asarray(B) / sx[:, None] * su[None, :]
        C = np.asarray(C) / sy[:, None] * sx[None, :]
        D = np.asarray(D) / sy[:, None] * su[None, :]
        return A, B, C, D


def parse_signal(name: str, default_units: Mapping[str, str] | None = None) -> tuple[str, str]:
    """Canonical name and unit of a signal named like ``p_deg_s``, ``a_y_ft_s2`` or ``delta_a_deg``.

    Parameters
    ----------
    name : str
        The source's signal name; a known unit suffix (``_deg_s``, ``_rad_s``, ``_ft_s2``,
        ``_ft_s``, ``_deg``, ``_rad``, ``_g``) gives its unit.
    default_units : mapping, optional
        Units of signals without a suffix, by kind: ``{"angle": "rad", "angular rate":
        "rad/s", "speed": "ft/s", "acceleration": "ft/s^2", "control": "rad"}`` (the defaults).

    Returns
    -------
    (str, str)
        Canonical name (a state, ``ay``, or the control's name without its suffix) and unit.
    """
    units = {"angle": "rad", "angular rate": "rad/s", "speed": "ft/s", "acceleration": "ft/s^2",
             "control": "rad"}
    units.update(default_units or {})
    base, unit = name, None
    for suf, u in _SUFFIXES:
        if name.endswith(suf) and len(name) > len(suf):
            base, unit = name[: -len(suf)], u
            break
    canon = _CANONICAL.get(base)
    if canon is None:  # a control
        return base, unit or units["control"]
    return canon, unit or units[_SIGNAL_UNIT_KIND[canon]]


def _unit_factor(unit: str, kind: str, what: str) -> float:
    if kind == "acceleration":
        if unit not in _ACCEL_UNITS:
            raise IdentificationError(f"{what}: unit {unit!r} is not an acceleration (ft/s^2 or g)")
        return _ACCEL_UNITS[unit]
    if unit not in UNITS:
        raise IdentificationError(f"{what}: unknown unit {unit!r}")
    ukind = UNITS[unit][0]
    if kind == "control":
        if ukind not in ("angle", "dimensionless"):
            raise IdentificationError(f"{what}: unit {unit!r} is not an angle or dimensionless")
    elif ukind != kind:
        raise IdentificationError(f"{what}: unit {unit!r} is a {ukind}; expected a {kind}")
    return UNITS[unit][1]


def source_from_plant(plant, *, axes: str = "stability", moments: str = "primed",
                      control_map: Mapping[str, str] | None = None,
                      default_units: Mapping[str, str] | None = None,
                      label: str | None = None) -> LinearSource:
    """A :class:`LinearSource` from a plant file (or :class:`flightsim.autopilots.plant.Plant`).

    Parameters
    ----------
    plant : str, Path or Plant
        A state-space plant file (``states``, ``inputs``, ``outputs``, ``A``, ``B``, ``C``, ``D``).
    axes, moments : str
        See :class:`LinearSource`.
    control_map : mapping, optional
        Source control name (without its unit suffix) -> aircraft control name.
    default_units : mapping, optional
        Units of signals without a unit suffix (:func:`parse_signal`).
    label : str, optional
        Where it comes from (default: the file's ``source`` key, else its path).
    """
    # lazy: python-control, for plant files only
    from flightsim.autopilots.plant import Plant, load_plant

    if isinstance(plant, Plant):
        p = plant
    else:
        p = load_plant(plant)
    if p.kind != "ss":
        raise IdentificationError(f"{p.source}: a state space is needed (states, A, B, C, D), not a "
                                  "transfer matrix")
    sys_ = p.sys
    cmap = dict(control_map or {})
    states, inputs, outputs, units, scale = [], [], [], {}, {}
    sx, su, sy = [], [], []
    for n in sys_.state_labels:
        c, u = parse_signal(n, default_units)
        if c not in _SIGNAL_UNIT_KIND or c == "ay":
            raise IdentificationError(f"{p.source}: state {n!r} is not one of "
                                      f"{', '.join(LATERAL_STATES + LONGITUDINAL_STATES)} "
                                      "(with an optional unit suffix)")
        f = _unit_factor(u, _SIGNAL_UNIT_KIND[c], f"{p.source}: state {n!r}")
        states.append(c)
        units[c], scale[c] = u, f
        sx.append(f)
    unused = set(cmap)
    for n in sys_.input_labels:
        c, u = parse_signal(n, {**(default_units or {})})
        if c in _SIGNAL_UNIT_KIND:
            raise IdentificationError(f"{p.source}: input {n!r} looks like a state, not a control")
        f = _unit_factor(u, "control", f"{p.source}: input {n!r}")
        name = cmap.get(c, cmap.get(n, c))
        unused -= {c, n}
        inputs.append(name)
        units[name], scale[name] = u, f
        su.append(f)
    if unused:
        raise IdentificationError(f"{p.source}: control_map names unknown inputs {sorted(unused)}; "
                                  f"the inputs are {list(sys_.input_labels)}")
    for n in sys_.output_labels:
        c, u = parse_signal(n, default_units)
        if c not in _SIGNAL_UNIT_KIND:
            raise IdentificationError(f"{p.source}: output {n!r} is neither a state nor a_y")
        f = _unit_factor(u, _SIGNAL_UNIT_KIND[c], f"{p.source}: output {n!r}")
        outputs.append(c)
        units[f"out:{c}"], scale[f"out:{c}"] = u, f
        sy.append(f)
    sx, su, sy = np.array(sx), np.array(su), np.array(sy)
    A = np.asarray(sys_.A) * sx[:, None] / sx[None, :]
    B = np.asarray(sys_.B) * sx[:, None] / su[None, :]
    C = np.asarray(sys_.C) * sy[:, None] / sx[None, :]
    D = np.asarray(sys_.D) * sy[:, None] / su[None, :]
    lab = label or str(p.extra.get("source", p.source))
    return LinearSource(A, B, C, D, states, inputs, outputs, axes=axes, moments=moments, label=lab,
                        units=units, scale=scale)
