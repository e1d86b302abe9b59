"""The packed model: an :class:`Aircraft` and its environment as flat arrays.

:func:`build` makes, once per aircraft and environment, the float64 arrays the
compiled kernel reads, and the tables of named states, inputs and outputs
(name, unit, frame, description) from which every index, label and column
name in flightsim is derived.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from flightsim.core import dynamics as dyn
from flightsim.core import lookup
from flightsim.core.aircraft import DAVEML_THRUST, Aircraft
from flightsim.core.atmosphere import RHO_SL_SLUG_FT3
from flightsim.core.earth import PLANETS, Planet, PlanetError
from flightsim.core.signals import PLANET_RIGID_STATES, RIGID_STATES, Signal
from flightsim.core.units import G0_FT_S2
from flightsim.daveml.tape_run import H_NREG
from flightsim.jit import typed

#: planet names an :class:`Environment` accepts
PLANET_NAMES = ("flat", *PLANETS)


@dataclass(frozen=True)
class Environment:
    """Where the aircraft flies.

    Attributes
    ----------
    planet : str or Planet
        ``"flat"``: a flat, non-rotating Earth with constant gravity, NED position
        from an origin at sea level. ``"wgs84"`` (rotating WGS-84 ellipsoid, J2
        gravitation), ``"round_rotating"`` or ``"round_nonrotating"`` (spheres with
        inverse-square gravitation), or a :class:`flightsim.core.earth.Planet`: the state
        then holds ECEF position, the ECEF-to-body quaternion and inertial body rates
        (:mod:`flightsim.core.dynamics`).
    g_ft_s2 : float
        Gravity on the flat Earth, ft/s^2 (standard gravity by default; planets compute
        their own).
    wind_ned_ft_s : tuple of float
        Wind (velocity of the air mass) in local NED at altitude 0, ft/s.
    wind_shear_ned_1_s : tuple of float
        Its change per foot of altitude, (ft/s)/ft: the wind at altitude h is
        ``wind_ned_ft_s + wind_shear_ned_1_s * h``. Zero (a steady wind) by default.
    """

    planet: str | Planet = "flat"
    g_ft_s2: float = G0_FT_S2
    wind_ned_ft_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    wind_shear_ned_1_s: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self):
        if not isinstance(self.planet, Planet) and self.planet not in PLANET_NAMES:
            raise PlanetError(f"planet {self.planet!r}: expected one of {', '.join(PLANET_NAMES)} "
                              "or a flightsim.core.earth.Planet")
        if not (math.isfinite(self.g_ft_s2) and self.g_ft_s2 > 0):
            raise ValueError(f"g_ft_s2: expected a positive number, got {self.g_ft_s2}")
        for key in ("wind_ned_ft_s", "wind_shear_ned_1_s"):
            v = getattr(self, key)
            if len(v) != 3 or not all(isinstance(c, int | float) and math.isfinite(c) for c in v):
                raise ValueError(f"{key}: expected three finite numbers (north, east, down), got {v!r}")

    @property
    def planet_model(self) -> Planet | None:
        """The :class:`flightsim.core.earth.Planet`, or None on the flat Earth."""
        if isinstance(self.planet, Planet):
            return self.planet
        return None if self.planet == "flat" else PLANETS[self.planet]

    @property
    def planet_name(self) -> str:
        """The planet's name (``"flat"``, ``"wgs84"``, ...)."""
        return self.planet.name if isinstance(self.planet, Planet) else self.planet


_PLANET_OUTPUT_NOTE = {"p": "relative to inertial space", "q": "relative to inertial space",
                       "r": "relative to inertial space", "h": "geodetic, above the ellipsoid",
                       "phi": "relative to local NED", "theta": "relative to local NED",
                       "psi": "from true north", "g_local": "gravitation, J2 where the planet has it"}
_FRAME_OF_OUTPUT = {"ax": "b", "ay": "b", "az": "b", "Fx": "b", "Fy": "b", "Fz": "b", "L": "b",
                    "M": "b", "N": "b", "p": "b", "q": "b", "r": "b", "p_hat": "s", "r_hat": "s",
                    "v_north": "n", "v_east": "n", "v_down": "n", "p_e": "b", "q_e": "b", "r_e": "b"}
_SIGNAL_OUTPUT = {"V": dyn.Y_V, "alpha": dyn.Y_ALPHA, "beta": dyn.Y_BETA, "p": dyn.Y_P, "q": dyn.Y_Q,
                  "r": dyn.Y_R, "phi": dyn.Y_PHI, "theta": dyn.Y_THETA, "psi": dyn.Y_PSI,
                  "gamma": dyn.Y_GAMMA, "h": dyn.Y_H, "nz": dyn.Y_NZ, "ay": dyn.Y_AY,
                  "qbar": dyn.Y_QBAR, "mach": dyn.Y_MACH}
#: row of each aerodynamic coefficient in the kernel's six (CD or CX, CY, CL or CZ, Cl, Cm, Cn)
COEF_ROW = {"CD": 0, "CX": 0, "CY": 1, "CL": 2, "CZ": 2, "Cl": 3, "Cm": 4, "Cn": 5}
#: kernel outputs a DAVE-ML input may read (they are computed before the program runs)
_PROGRAM_SIGNAL = {"V": dyn.Y_V, "alpha": dyn.Y_ALPHA, "beta": dyn.Y_BETA, "p": dyn.Y_P, "q": dyn.Y_Q,
                   "r": dyn.Y_R, "p_e": dyn.Y_PE, "q_e": dyn.Y_QE, "r_e": dyn.Y_RE, "h": dyn.Y_H,
                   "mach": dyn.Y_MACH, "qbar": dyn.Y_QBAR}
_AXES_CODE = {"stability": 0, "wind": 1, "body": 2}


@dataclass
class Params:
    """An aircraft and its environment, packed for the compiled kernel.

    Attributes
    ----------
    aircraft : Aircraft
    env : Environment
    arrays : flightsim.core.dynamics.Model
        ``(pf, terms, tabi, tabf, act, eng, sen, prg)``, the kernel's model argument (``prg``: the
        DAVE-ML program, int64, empty without one; its numbers follow the tables' in ``tabf``).
    states, inputs, outputs : tuple of Signal
        The signal tables; vector indices follow their order.
    state_indices, input_indices, output_indices : Mapping of str to int
        Name -> vector index, for ``name in ...`` tests and look-ups (not to be changed).
    """

    aircraft: Aircraft
    env: Environment
    arrays: dyn.Model
    states: tuple[Signal, ...]
    inputs: tuple[Signal, ...]
    outputs: tuple[Signal, ...]
    state_indices: dict = field(init=False, repr=False)
    input_indices: dict = field(init=False, repr=False)
    output_indices: dict = field(init=False, repr=False)
    _evaluate_kernels: dict = field(init=False, repr=False, compare=False, default_factory=dict)

    def __post_init__(self):
        self.state_indices = {s.name: i for i, s in enumerate(self.states)}
        self.input_indices = {s.name: i for i, s in enumerate(self.inputs)}
        self.output_indices = {s.name: i for i, s in enumerate(self.outputs)}

    def __getstate__(self):
        """Pickled (to campaign workers) and deep-copied without the compiled entry points."""
        state = self.__dict__.copy()
        state["_evaluate_kernels"] = {}
        return state

    def evaluate_kernel(self, dtype):
        """The compiled :func:`flightsim.core.dynamics.evaluate` of this model for states of
        ``dtype`` (float64, or complex128 for complex-step derivatives), to call from Python with
        C-contiguous 1-d ``x``, ``u``, ``xdot``, ``y`` and scratch of that dtype.

        Kept per model: a trim calls it a few times, and looking the entry up by its argument
        types (:func:`flightsim.jit.typed`, eight arrays in the model) was 6 % of a trim's
        instructions (tools/bench_instructions.py).
        """
        dtype = np.dtype(dtype)
        fn = self._evaluate_kernels.get(dtype)
        if fn is None:
            x = np.zeros(self.nx, dtype=dtype)
            fn = self._evaluate_kernels[dtype] = typed(
                dyn.evaluate, 0.0, x, np.zeros(self.nu, dtype=dtype), self.arrays, x.copy(),
                np.zeros(self.ny, dtype=dtype), np.zeros(self.scratch_size, dtype=dtype), 1.0)
        return fn

    @property
    def nx(self) -> int:
        """Number of states."""
        return len(self.states)

    @property
    def nu(self) -> int:
        """Number of inputs."""
        return len(self.inputs)

    @property
    def ny(self) -> int:
        """Number of outputs."""
        return len(self.outputs)

    @property
    def scratch_size(self) -> int:
        """Entries of kernel scratch ``cw`` this model needs (at most :data:`dynamics.N_SCRATCH`)."""
        prg = self.arrays.prg
        return dyn.N_COEF_SCRATCH + (int(prg[H_NREG]) if prg.size else 0)

    @property
    def state_names(self) -> list[str]:
        """State names in vector order."""
        return [s.name for s in self.states]

    @property
    def input_names(self) -> list[str]:
        """Input names in vector order (the aircraft's controls)."""
        return [s.name for s in self.inputs]

    @property
    def output_names(self) -> list[str]:
        """Output names in vector order."""
        return [s.name for s in self.outputs]

    @staticmethod
    def _lookup(table, name: str, what: str) -> int:
        try:
            return table[name]
        except KeyError:
            raise KeyError(f"unknown {what} {name!r}; known: {', '.join(table)}") from None

    def state_index(self, name: str) -> int:
        """Index of a state by name (KeyError naming the known ones)."""
        return self._lookup(self.state_indices, name, "state")

    def input_index(self, name: str) -> int:
        """Index of an input by name."""
        return self._lookup(self.input_indices, name, "input")

    def output_index(self, name: str) -> int:
        """Index of an output by name."""
        return self._lookup(self.output_indices, name, "output")

    def input_vector(self, controls: dict[str, float] | None = None) -> np.ndarray:
        """An input vector from a dict of control values (internal units); others 0."""
        u = np.zeros(self.nu)
        for k, v in (controls or {}).items():
            u[self.input_index(k)] = v
        return u


def _pack_tables(ac: Aircraft, var_index) -> tuple[np.ndarray, np.ndarray]:
    rows = []
    flat: list[float] = []
    for t in ac.tables:
        row = np.full(10, 0, dtype=np.int64)
        row[lookup.T_COEF] = COEF_ROW[t.coefficient]
        row[lookup.T_NDIM] = len(t.inputs)
        row[lookup.T_IN0] = var_index(t.inputs[0])
        row[lookup.T_IN1] = var_index(t.inputs[1]) if len(t.inputs) == 2 else 0
        if t.multiplier is None:
            row[lookup.T_MULT] = dyn.V_NONE
        else:
            row[lookup.T_MULT] = var_index(t.multiplier)
        row[lookup.T_N0] = t.breakpoints[0].size
        row[lookup.T_N1] = t.breakpoints[1].size if len(t.inputs) == 2 else 0
        row[lookup.T_OFF0] = len(flat)
        flat.extend(t.breakpoints[0])
        if len(t.inputs) == 2:
            row[lookup.T_OFF1] = len(flat)
            flat.extend(t.breakpoints[1])
        row[lookup.T_OFFV] = len(flat)
        flat.extend(np.asarray(t.values, dtype=float).ravel())
        rows.append(row)
    tabi = np.array(rows, dtype=np.int64).reshape(-1, 10)
    tabf = np.array(flat if flat else [0.0], dtype=np.float64)
    return tabi, tabf


def _pack_program(ac: Aircraft, tabf: np.ndarray, ctrl_names: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """The DAVE-ML program (int64) bound to the kernel, and ``tabf`` with its numbers appended."""
    if ac.daveml is None:
        return np.zeros(0, dtype=np.int64), tabf
    tape = ac.daveml.tape
    if tape.n_registers > dyn.N_TAPE_REGISTERS:
        raise ValueError(f"{ac.path}: the DAVE-ML program needs {tape.n_registers} registers; the "
                         f"kernel's scratch holds {dyn.N_TAPE_REGISTERS} (flightsim.core.dynamics."
                         "N_TAPE_REGISTERS)")
    sources, dests = [], []
    for f in ac.daveml.files:
        for i in f.inputs:
            sources.append(_PROGRAM_SIGNAL[i.signal] if i.signal in _PROGRAM_SIGNAL
                           else dyn.NY_BASE + ctrl_names.index(i.signal))
        for dest, _ in f.outputs:
            dests.append(dyn.D_COEF + COEF_ROW[dest] if f.role == "aero"
                         else dyn.D_THRUST + DAVEML_THRUST.index(dest))
    prg = tape.bound(sources, dests, tabf.size)
    return prg, np.concatenate([tabf, tape.data])


def build(aircraft: Aircraft, env: Environment | None = None, *,
          rate_airspeed_floor_ft_s: float = 1e-6) -> Params:
    """Pack an aircraft and environment for the kernel.

    Parameters
    ----------
    aircraft : Aircraft
    env : Environment, optional
        Default: flat Earth, standard gravity, no wind.
    rate_airspeed_floor_ft_s : float
        The airspeed below which the rate normalisations (p b / 2V, ...) hold V at this
        value, so that a vehicle at rest in the air has finite outputs (the NESC brick's
        DAVE-ML model uses 0.5 ft/s).

    Returns
    -------
    Params
    """
    env = env or Environment()
    ac = aircraft
    ctrl_names = list(ac.controls)
    nc = len(ctrl_names)
    if not (math.isfinite(rate_airspeed_floor_ft_s) and rate_airspeed_floor_ft_s > 0):
        raise ValueError("rate_airspeed_floor_ft_s: expected a positive speed in ft/s, got "
                         f"{rate_airspeed_floor_ft_s}")
    planet = env.planet_model

    # --- states: rigid body, then actuators, engines, sensors
    states = list(RIGID_STATES if planet is None else PLANET_RIGID_STATES)
    act = np.zeros((nc, 8))
    for i, name in enumerate(ctrl_names):
        c = ac.controls[name]
        act[i, dyn.A_MIN] = c.min
        act[i, dyn.A_MAX] = c.max
        a = c.actuator
        unit = "rad" if c.kind == "surface" else "1"
        if a is None:
            continue
        act[i, dyn.A_TYPE] = a.order
        act[i, dyn.A_TAU] = a.time_constant
        act[i, dyn.A_WN] = a.natural_frequency
        act[i, dyn.A_ZETA] = a.damping
        act[i, dyn.A_RATE] = a.rate_limit if math.isfinite(a.rate_limit) else 1e300
        act[i, dyn.A_STATE] = len(states)
        states.append(Signal(f"act_{name}", unit, "-", f"{name} actuator position"))
        if a.order == 2:
            states.append(Signal(f"act_{name}_rate", f"{unit}/s", "-", f"{name} actuator rate"))
    eng = np.zeros((len(ac.engines), 13))
    for e, en in enumerate(ac.engines):
        eng[e, dyn.E_CTRL] = ctrl_names.index(en.throttle)
        eng[e, dyn.E_TAU] = en.time_constant
        eng[e, dyn.E_IDLE] = en.thrust_idle
        eng[e, dyn.E_PER] = en.thrust_per_throttle
        eng[e, dyn.E_DEXP] = en.density_exponent
        eng[e, dyn.E_MACH] = en.mach_slope
        eng[e, dyn.E_DIR:dyn.E_DIR + 3] = en.direction
        eng[e, dyn.E_POS:dyn.E_POS + 3] = en.position - ac.cg
        if en.time_constant > 0:
            eng[e, dyn.E_STATE] = len(states)
            states.append(Signal(f"eng_{en.name}", "1", "-", f"{en.name} throttle after engine lag"))
    base_units = {s[0]: s[1] for s in dyn.OUTPUT_BASE}
    sen = np.zeros((len(ac.sensors), 3))
    sensor_outputs = []
    for s, (name, se) in enumerate(ac.sensors.items()):
        sen[s, dyn.S_SIGNAL] = _SIGNAL_OUTPUT[se.signal]
        sen[s, dyn.S_TAU] = se.time_constant
        unit = base_units[se.signal]
        if se.time_constant > 0:
            sen[s, dyn.S_STATE] = len(states)
            states.append(Signal(f"sens_{name}", unit, "-", f"{name} transducer state ({se.signal})"))
        sensor_outputs.append(Signal(name, unit, "-", f"sensor reading of {se.signal}"))

    # --- outputs
    coef_names = {"stability": ("CD", "CY", "CL"), "wind": ("CD", "CY", "CL"),
                  "body": ("CX", "CY", "CZ")}[ac.aero_axes] + ("Cl", "Cm", "Cn")
    outputs = []
    for i, (name, unit, desc) in enumerate(dyn.OUTPUT_BASE):
        if name.startswith("C") and name[1:].isdigit():
            k = int(name[1:])
            name = coef_names[k]
            desc = f"aerodynamic coefficient {name} ({ac.aero_axes} axes)"
        if planet is not None and name in _PLANET_OUTPUT_NOTE:
            desc = f"{desc} ({_PLANET_OUTPUT_NOTE[name]})"
        assert i == len(outputs)
        outputs.append(Signal(name, unit, _FRAME_OF_OUTPUT.get(name, "-"), desc))
    for name in ctrl_names:
        c = ac.controls[name]
        outputs.append(Signal(name, "rad" if c.kind == "surface" else "1", "-", f"{name} position"))
    outputs.extend(sensor_outputs)
    inputs = tuple(
        Signal(n, "rad" if ac.controls[n].kind == "surface" else "1", "-", f"{n} command")
        for n in ctrl_names
    )

    # --- aerodynamic variables: output indices, or codes for const / alpha_dot / beta_dot
    fixed = {"const": dyn.V_CONST, "alpha": dyn.Y_ALPHA, "beta": dyn.Y_BETA,
             "alphadot_hat": dyn.V_ADOT, "betadot_hat": dyn.V_BDOT, "p_hat": dyn.Y_PHAT,
             "q_hat": dyn.Y_QHAT, "r_hat": dyn.Y_RHAT, "mach": dyn.Y_MACH, "altitude": dyn.Y_H}

    def var_index(name: str) -> int:
        if name in fixed:
            return fixed[name]
        return dyn.NY_BASE + ctrl_names.index(name)

    pf = np.zeros(dyn.P_SIZE)
    terms = []
    for coef, block in ac.terms.items():
        row = COEF_ROW[coef]
        for var, val in block.items():
            if var == "alphadot_hat":
                pf[dyn.P_CA + row] += val
            elif var == "betadot_hat":
                pf[dyn.P_CB + row] += val
            else:
                terms.append((row, var_index(var), val))
    terms_arr = np.array(terms, dtype=np.float64).reshape(-1, 3)
    tabi, tabf = _pack_tables(ac, var_index)
    prg, tabf = _pack_program(ac, tabf, ctrl_names)

    pf[dyn.P_MASS] = ac.mass
    pf[dyn.P_S] = ac.S
    pf[dyn.P_B] = ac.b
    pf[dyn.P_CBAR] = ac.cbar
    pf[dyn.P_RREF:dyn.P_RREF + 3] = ac.aero_ref - ac.cg
    pf[dyn.P_J:dyn.P_J + 9] = ac.inertia.ravel()
    pf[dyn.P_JINV:dyn.P_JINV + 9] = np.linalg.inv(ac.inertia).ravel()
    pf[dyn.P_G] = env.g_ft_s2
    pf[dyn.P_WIND:dyn.P_WIND + 3] = env.wind_ned_ft_s
    pf[dyn.P_AXES] = _AXES_CODE[ac.aero_axes]
    if ac.polar is not None:
        pf[dyn.P_HAS_POLAR] = 1.0
        pf[dyn.P_CD0], pf[dyn.P_K], pf[dyn.P_CLMIN] = ac.polar
    pf[dyn.P_WIND_GRAD:dyn.P_WIND_GRAD + 3] = env.wind_shear_ned_1_s
    pf[dyn.P_HAS_SHEAR] = float(any(c != 0.0 for c in env.wind_shear_ned_1_s))
    pf[dyn.P_VMIN_HAT] = rate_airspeed_floor_ft_s
    pf[dyn.P_NEED_ANGLES] = float(any(se.signal in ("phi", "theta", "psi", "gamma")
                                      for se in ac.sensors.values()))
    if planet is None:
        pf[dyn.P_PLANET] = 0.0
    else:
        pf[dyn.P_PLANET] = 1.0
        pf[dyn.P_OMEGA] = planet.rotation_rate_rad_s
        pf[dyn.P_GM] = planet.gm_ft3_s2
        pf[dyn.P_J2] = planet.j2
        pf[dyn.P_RE] = planet.equatorial_radius_ft
        pf[dyn.P_E2] = planet.e2
    pf[dyn.P_G0] = G0_FT_S2
    pf[dyn.P_RHO_SL] = RHO_SL_SLUG_FT3
    arrays = dyn.Model(pf, terms_arr, tabi, tabf, act, eng, sen, prg)
    return Params(aircraft=ac, env=env, arrays=arrays, states=tuple(states), inputs=inputs,
                  outputs=tuple(outputs))


def evaluate(t: float, x: np.ndarray, u: np.ndarray, params: Params) -> tuple[np.ndarray, np.ndarray]:
    """State derivatives and outputs at (t, x, u).

    Parameters
    ----------
    t : float
    x : numpy.ndarray
        State (float or complex, for complex-step differentiation).
    u : numpy.ndarray
        Inputs (same dtype rules).
    params : Params

    Returns
    -------
    xdot, y : numpy.ndarray
    """
    dtype = np.result_type(x, u, np.float64)
    x = np.ascontiguousarray(x, dtype=dtype)
    u = np.ascontiguousarray(u, dtype=dtype)
    xdot = np.zeros(params.nx, dtype=dtype)
    y = np.zeros(params.ny, dtype=dtype)
    cw = np.zeros(params.scratch_size, dtype=dtype)
    params.evaluate_kernel(dtype)(float(t), x, u, params.arrays, xdot, y, cw, 1.0)
    return xdot, y

