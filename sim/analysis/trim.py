"""Trim: the controls and attitude that make the one dynamics function steady.

A trim point is a root of the body-axis translational and angular accelerations
(du, dv, dw, dp, dq, dr = 0) of :func:`flightsim.core.dynamics.evaluate`, with the
flight-path angle (and, for a pull-up, the load factor) as extra equations:

=====================  ===========================================  ====================
condition              fixed                                        solved for
=====================  ===========================================  ====================
straight (level,       V, altitude, gamma, beta, turn rate 0        alpha, theta, phi,
climb, glide,                                                       every control
sideslip)
turn, given bank       V, altitude, gamma, beta, phi                alpha, theta, turn
                                                                    rate, controls
turn, given rate       V, altitude, gamma, beta, turn rate          alpha, theta, phi,
                                                                    controls
pull-up                V, altitude, gamma, beta, load factor,       alpha, theta, phi,
                       p = r = 0                                    q, controls
=====================  ===========================================  ====================

In a steady turn the body rates are the turn rate about the vertical,
``(p, q, r) = psi_dot (-sin theta, sin phi cos theta, cos phi cos theta)``.
"Coordinated" means zero sideslip here (beta = 0 unless given). A pull-up is the
instantaneous symmetric manoeuvre: its accelerations are zero at the instant,
its attitude is not steady.

On a planet (round or WGS-84, rotating or not: :mod:`flightsim.core.earth`) the trim is
steady relative to the local North-East-Down frame that moves with the aircraft, the
definition of Stevens & Lewis (Aircraft Control and Simulation, 3rd ed.: steady-state flight
in ch. 3, the rotating-Earth and navigation equations in ch. 1) and Etkin (Dynamics of
Atmospheric Flight, ch. 5: the equations of motion over the round, rotating Earth):

* the Earth-relative velocity is constant in body axes (V, alpha, beta fixed) and the
  attitude relative to local NED is constant, apart from the turn: the body turns relative to
  NED about the local vertical at the heading rate ``psi_dot`` (0 for straight flight, which
  then keeps its true heading: a rhumb line; a great circle has ``psi_dot = v_e tan(lat) /
  (R_N + h)``);
* so the body rates of the state (relative to inertial space) are the turn's rates above plus
  the rotation of local NED, ``omega_b = omega_turn + C_bn (omega_ie + omega_en)``: the Earth
  rate ``omega_ie = Omega (cos lat, 0, -sin lat)`` and the transport rate ``omega_en = (v_e /
  (R_N + h), -v_n / (R_M + h), -v_e tan(lat) / (R_N + h))``;
* at the instant of the trim (a latitude, longitude and true heading) the same six body
  accelerations vanish: ``du, dv, dw`` of the Earth-relative body velocity, which carry the
  planet's gravitation (J2 on WGS-84), the centrifugal term of the Earth's rotation, the
  Coriolis term and the transport rate's centripetal term (the "centrifugal relief" ``V^2 /
  (R + h)``); and ``dp, dq, dr`` of the inertial rates (Euler's equation, with the gyroscopic
  coupling of those small rates).

The position then moves over the planet, and with it the gravity and the NED frame's rate:
the trim is steady at its instant, and stays so exactly only where the track follows a parallel
(level, not turning, heading east or west at the equator). Off the equator the bank that
holds a constant heading against the Coriolis and rhumb-line side forces also turns the
velocity off the heading (by ``V sin(alpha) sin(phi)`` north for a heading east or west), and
the latitude drifts slowly with it. On the flat Earth latitude and longitude have no meaning
and are refused.

Near the Earth's radius the residual floor is set by the ECEF position (2e7 ft, so one unit in
its last place is ~4e-9 ft): through the air density that moves the accelerations by ~1e-12
ft/s^2, which is where the polish stops (1e-15 on the flat Earth, whose origin is nearby).

The solver is a damped Gauss-Newton iteration whose Jacobian is exact: every
unknown gets its own complex-step column (step ``1e-30 j``), each evaluated by the
one compiled dynamics function (:mod:`flightsim.analysis.columns`). Controls are kept
inside their limits; a condition that needs a control beyond a limit, has no
solution, or has a singular Jacobian raises :class:`TrimError` with the residual and the limiting control.
Actuator, engine and sensor states are put in equilibrium
(:func:`flightsim.core.state.set_auxiliary_states`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from flightsim.analysis.columns import H_STEP, evaluate_columns, internal_states, ned_frame_rates, turn_rates
from flightsim.analysis.flight_condition import FlightCondition
from flightsim.core import dynamics as dyn
from flightsim.core.aircraft import Aircraft
from flightsim.core.params import Params, build, evaluate
from flightsim.core.state import (
    make_state,
)
from flightsim.core.units import DEG

#: the flight-mechanics coordinates of a full rigid-body state, in this order
FLIGHT_COORDINATES = ("V", "alpha", "beta", "p", "q", "r", "phi", "theta", "psi", "north", "east",
                      "altitude")
#: names of the trim equations' residuals
ACCELERATIONS = ("udot", "vdot", "wdot", "pdot", "qdot", "rdot")
_ACC_INDEX = (dyn.X_VEL, dyn.X_VEL + 1, dyn.X_VEL + 2, dyn.X_RATE, dyn.X_RATE + 1, dyn.X_RATE + 2)


class TrimError(ValueError):
    """A flight condition that cannot be trimmed.

    Attributes
    ----------
    residual : dict of str to float
        The residuals where the solver stopped (accelerations in ft/s^2 and rad/s^2,
        constraints in rad or g).
    limiting_control : str or None
        The control at its limit that prevents trim, if any.
    value : float or None
        That control's value (its limit), internal units.
    """

    def __init__(self, message: str, residual: dict | None = None,
                 limiting_control: str | None = None, value: float | None = None):
        super().__init__(message)
        self.residual = dict(residual or {})
        self.limiting_control = limiting_control
        self.value = value


@dataclass
class TrimPoint:
    """A solved trim.

    Attributes
    ----------
    params : Params
        The packed aircraft it belongs to.
    condition : FlightCondition
    x : numpy.ndarray
        The full internal state (auxiliary states in equilibrium).
    u : numpy.ndarray
        The inputs (commands), internal units.
    xdot, y : numpy.ndarray
        Derivatives and outputs of the dynamics function at (x, u).
    flight : dict of str to float
        The flight-mechanics coordinates (:data:`FLIGHT_COORDINATES`, rad, ft, ft/s),
        plus ``gamma`` and ``turn_rate`` (rad/s). On a planet also ``latitude`` and
        ``longitude`` (rad; ``north`` and ``east`` are 0), ``psi`` is the true heading and
        ``p, q, r`` are the state's rates, relative to inertial space (they include the
        rotation of local NED, see the module docstring).
    residual : dict of str to float
        The trim equations at the solution: the six body accelerations (ft/s^2,
        rad/s^2) and the constraints (``gamma`` rad, ``nz``).
    free : dict of str to float
        What the solver chose (internal units).
    fixed : dict of str to float
        What the condition fixed (internal units).
    iterations : int
    """

    params: Params
    condition: FlightCondition
    x: np.ndarray
    u: np.ndarray
    xdot: np.ndarray
    y: np.ndarray
    flight: dict
    residual: dict
    free: dict
    fixed: dict
    iterations: int = 0
    _unit: dict = field(default_factory=dict, repr=False)

    @property
    def controls(self) -> dict[str, float]:
        """Control commands by name (rad for surfaces, 0..1 for throttles)."""
        return dict(zip(self.params.input_names, (float(v) for v in self.u), strict=True))

    @property
    def state(self) -> np.ndarray:
        """The full internal state vector (same as ``x``); by name: :meth:`state_dict`."""
        return self.x

    def state_dict(self) -> dict[str, float]:
        """The internal state by name."""
        return dict(zip(self.params.state_names, (float(v) for v in self.x), strict=True))

    @property
    def outputs(self) -> dict[str, float]:
        """Every output of the dynamics function by name."""
        return dict(zip(self.params.output_names, (float(v) for v in self.y), strict=True))

    def output(self, name: str) -> float:
        """One output by name (KeyError naming the known ones)."""
        return float(self.y[self.params.output_index(name)])

    @property
    def max_acceleration_residual(self) -> float:
        """Largest absolute body acceleration at the trim (ft/s^2 or rad/s^2)."""
        return max(abs(self.residual[k]) for k in ACCELERATIONS)

    def to_dict(self) -> dict:
        """Plain data: condition, flight coordinates, controls, state, residual, free, fixed."""
        ang = {"alpha", "beta", "phi", "theta", "psi", "gamma", "latitude", "longitude"}
        flight = {}
        for k, v in self.flight.items():
            flight[k] = v
            if k in ang:
                flight[f"{k}_deg"] = math.degrees(v)
        keys = ("V", "alpha", "beta", "qbar", "mach", "gamma", "nz", "ay", "thrust", "CL", "CD", "CX",
                "CZ", "Cm")
        yi = self.params.output_indices
        outs = {k: float(self.y[yi[k]]) for k in keys if k in yi}
        return {
            "aircraft": self.params.aircraft.name,
            "planet": self.params.env.planet_name,
            "condition": self.condition.to_dict(),
            "flight": flight,
            "controls": self.controls,
            "controls_unit": {s.name: s.unit for s in self.params.inputs},
            "state": self.state_dict(),
            "outputs": outs,
            "residual": dict(self.residual),
            "free": dict(self.free),
            "fixed": dict(self.fixed),
            "iterations": self.iterations,
        }


# ----------------------------------------------------------------------------- the solver
@dataclass
class _Problem:
    params: Params
    V: float
    h: float
    gamma: float
    beta: float
    unknowns: list[str]
    fixed: dict
    nz: float | None
    control_free: list[int]
    lo: np.ndarray
    hi: np.ndarray
    u_fixed: np.ndarray
    base: np.ndarray
    psi: float = 0.0
    latitude: float = 0.0
    longitude: float = 0.0

    def columns(self, Z: np.ndarray):
        """Coordinates, inputs of each row of unknowns Z (complex)."""
        n = Z.shape[0]
        get = {name: Z[:, k] for k, name in enumerate(self.unknowns)}
        zero = np.zeros(n, dtype=Z.dtype)
        alpha = get["alpha"]
        theta = get["theta"]
        phi = get.get("phi", zero + self.fixed.get("phi", 0.0))
        if "q" in get:  # pull-up
            p, q, r = zero, get["q"], zero
        else:
            omega = get.get("turn_rate", zero + self.fixed.get("turn_rate", 0.0))
            p, q, r = turn_rates(omega, phi, theta)
        c = {"V": zero + self.V, "alpha": alpha, "beta": zero + self.beta, "p": p, "q": q, "r": r,
             "phi": phi, "theta": theta, "psi": zero + self.psi, "north": zero, "east": zero,
             "altitude": zero + self.h}
        if self.params.env.planet_model is not None:  # steady relative to local NED: add its rate
            c["latitude"], c["longitude"] = zero + self.latitude, zero + self.longitude
            wp, wq, wr = ned_frame_rates(self.params, c)
            c["p"], c["q"], c["r"] = p + wp, q + wq, r + wr
        U = np.empty((n, self.params.nu), dtype=Z.dtype)
        U[:] = self.u_fixed
        nk = len(self.unknowns) - len(self.control_free)
        for j, i in enumerate(self.control_free):
            U[:, i] = Z[:, nk + j]
        return c, U

    def residuals(self, XD: np.ndarray, Y: np.ndarray) -> np.ndarray:
        cols = [XD[:, i] for i in _ACC_INDEX]
        cols.append(Y[:, dyn.Y_GAMMA] - self.gamma)
        if self.nz is not None:
            cols.append(Y[:, dyn.Y_NZ] - self.nz)
        return np.array(cols).T

    def residual_names(self) -> list[str]:
        return list(ACCELERATIONS) + ["gamma"] + (["nz"] if self.nz is not None else [])

    def evaluate(self, z: np.ndarray, jacobian: bool):
        n = z.size
        if jacobian:
            Z = np.tile(z.astype(complex), (n, 1)) + 1j * H_STEP * np.eye(n)
        else:
            Z = z[None, :]
        c, U = self.columns(Z)
        X = internal_states(self.params, c, self.base, U)
        XD, Y = evaluate_columns(self.params, X, U)
        R = self.residuals(XD, Y)
        if jacobian:
            return R[0].real.copy(), (R.imag / H_STEP).T
        return R[0], None


def _as_params(aircraft_or_params) -> Params:
    if isinstance(aircraft_or_params, Params):
        return aircraft_or_params
    if isinstance(aircraft_or_params, Aircraft):
        return build(aircraft_or_params)
    raise TypeError(f"expected an Aircraft or Params, got {type(aircraft_or_params).__name__}")


def _scale(problem: _Problem) -> np.ndarray:
    """Residual weights: accelerations per g, angular accelerations per g/V... (for the line search)."""
    g = problem.params.env.g_ft_s2
    w = [1 / g] * 3 + [problem.V / g] * 3 + [1.0]
    if problem.nz is not None:
        w.append(1.0)
    return np.array(w)


def trim(
    aircraft_or_params: Aircraft | Params,
    condition: FlightCondition | None = None,
    *,
    fixed_controls: dict[str, float] | None = None,
    initial: TrimPoint | dict | None = None,
    tol: float = 1e-10,
    max_iter: int = 40,
    check_envelope: bool = True,
    **condition_kwargs,
) -> TrimPoint:
    """Trim an aircraft at a flight condition.

    Parameters
    ----------
    aircraft_or_params : Aircraft or Params
    condition : FlightCondition, optional
        Or give its fields as keywords (``speed_ft_s=275, gamma_deg=-3``; ``speed_fps``
        is accepted for ``speed_ft_s``).
    fixed_controls : dict of str to float, optional
        Controls held at a value (internal units) instead of solved for.
    initial : TrimPoint or dict, optional
        A starting guess: a nearby trim, or ``{"alpha": rad, "theta": rad, control: value}``.
    tol : float
        Largest accepted residual: body accelerations in ft/s^2 and rad/s^2, the
        flight-path angle in rad and the load factor.
    max_iter : int
        Newton iterations before giving up.
    check_envelope : bool
        Refuse a trim whose alpha or beta lies outside the aircraft's envelope.

    Returns
    -------
    TrimPoint

    Raises
    ------
    TrimError
        A control at its limit, no solution, a singular Jacobian, or a trim outside
        the envelope; the message names the limiting control and its value.
    """
    params = _as_params(aircraft_or_params)
    if "speed_fps" in condition_kwargs:  # the command line's spelling
        condition_kwargs["speed_ft_s"] = condition_kwargs.pop("speed_fps")
    if condition is None:
        condition = FlightCondition(**condition_kwargs)
    elif condition_kwargs:
        raise TypeError("give a FlightCondition or its fields as keywords, not both")
    problem = _setup(params, condition, fixed_controls or {})
    z = _initial_guess(problem, condition, initial)
    z, it = _solve(problem, z, tol, max_iter)
    return _finish(problem, condition, z, it, check_envelope)


def _setup(params: Params, cond: FlightCondition, fixed_controls: dict) -> _Problem:
    on_planet = params.env.planet_model is not None
    if not on_planet and (cond.latitude_deg is not None or cond.longitude_deg is not None):
        raise ValueError(f"flight condition: latitude_deg and longitude_deg are for a planet; this "
                         f"model flies on the flat Earth (planet 'flat'), got latitude_deg = "
                         f"{cond.latitude_deg}, longitude_deg = {cond.longitude_deg}")
    V = cond.true_airspeed()
    h = float(cond.altitude_ft)
    fixed: dict = {"V": V, "altitude": h, "gamma": cond.gamma_deg * DEG, "beta": cond.beta_deg * DEG}
    unknowns = ["alpha", "theta"]
    if cond.bank_deg is not None:
        fixed["phi"] = cond.bank_deg * DEG
        unknowns.append("turn_rate")
    else:
        unknowns.append("phi")
        if cond.load_factor is not None:
            fixed["load_factor"] = float(cond.load_factor)
            fixed["p"] = fixed["r"] = 0.0
            unknowns.append("q")
        else:
            fixed["turn_rate"] = (cond.turn_rate_deg_s or 0.0) * DEG
    u_fixed = np.zeros(params.nu)
    free = []
    for k, v in fixed_controls.items():
        i = params.input_index(k)
        u_fixed[i] = float(v)
        fixed[k] = float(v)
    for i, name in enumerate(params.input_names):
        if name not in fixed_controls:
            free.append(i)
            unknowns.append(name)
    act = params.arrays.act
    lo = np.array([act[i, dyn.A_MIN] for i in free])
    hi = np.array([act[i, dyn.A_MAX] for i in free])
    base = make_state(params, V, h, controls=u_fixed)
    psi = float(cond.heading_deg) * DEG
    lat = float(cond.latitude_deg or 0.0) * DEG
    lon = float(cond.longitude_deg or 0.0) * DEG
    fixed["psi"] = psi
    if on_planet:
        fixed["latitude"], fixed["longitude"] = lat, lon
    return _Problem(params, V, h, fixed["gamma"], fixed["beta"], unknowns, fixed,
                    fixed.get("load_factor"), free, lo, hi, u_fixed, base, psi, lat, lon)


def _initial_guess(problem: _Problem, cond: FlightCondition, initial) -> np.ndarray:
    g = problem.params.env.g_ft_s2
    guess = {"alpha": 4.0 * DEG, "phi": 0.0}
    if cond.bank_deg is not None:
        guess["turn_rate"] = g * math.tan(cond.bank_deg * DEG) / problem.V
    elif cond.turn_rate_deg_s:
        guess["phi"] = math.atan(problem.V * cond.turn_rate_deg_s * DEG / g)
    if cond.load_factor is not None:
        guess["q"] = g * (cond.load_factor - math.cos(problem.gamma)) / problem.V
    for k, i in enumerate(problem.control_free):
        name = problem.params.input_names[i]
        kind = problem.params.aircraft.controls[name].kind
        lo, hi = problem.lo[k], problem.hi[k]
        guess[name] = min(max(0.3 if kind == "throttle" else 0.0, lo), hi)
    if isinstance(initial, TrimPoint):
        guess.update({k: v for k, v in initial.free.items() if k in problem.unknowns})
    elif initial:
        unknown = set(initial) - set(problem.unknowns)
        if unknown:
            raise ValueError(f"initial: unknown trim variables {sorted(unknown)}; this trim solves "
                             f"for {problem.unknowns}")
        guess.update(initial)
    if "theta" not in guess:
        phi = problem.fixed.get("phi", guess["phi"])
        guess["theta"] = guess["alpha"] * math.cos(phi) + problem.gamma
    return np.array([float(guess[k]) for k in problem.unknowns])


def _project(problem: _Problem, z: np.ndarray) -> np.ndarray:
    nk = len(problem.unknowns) - len(problem.control_free)
    z = z.copy()
    z[nk:] = np.clip(z[nk:], problem.lo, problem.hi)
    return z


def _solve(problem: _Problem, z: np.ndarray, tol: float, max_iter: int) -> tuple[np.ndarray, int]:
    w = _scale(problem)
    z = _project(problem, z)
    r, J = problem.evaluate(z, True)
    cost = float(np.sum((w * r) ** 2))
    rank = None
    polish = 2  # full Newton steps taken past the tolerance while they still reduce the residual
    for it in range(max_iter):
        converged = np.max(np.abs(r)) <= tol
        if converged and polish == 0:
            return z, it
        step, _, rank, _ = np.linalg.lstsq(w[:, None] * J, -w * r, rcond=None)
        lam = 1.0
        accepted = False
        for _ in range(1 if converged else 30):
            zt = _project(problem, z + lam * step)
            rt, Jt = problem.evaluate(zt, True)
            ct_ = float(np.sum((w * rt) ** 2))
            if np.all(np.isfinite(rt)) and ct_ < cost:
                accepted = True
                break
            lam *= 0.5
        if not accepted:
            if converged:
                return z, it
            break
        polish -= converged
        z, r, J, cost = zt, rt, Jt, ct_
    if np.max(np.abs(r)) <= tol:
        return z, max_iter
    _fail(problem, z, r, J, w, rank)
    raise AssertionError("unreachable")


def _fail(problem: _Problem, z, r, J, w, rank):
    names = problem.residual_names()
    residual = {k: float(v) for k, v in zip(names, r, strict=True)}
    worst = max(residual, key=lambda k: abs(residual[k]))
    nk = len(problem.unknowns) - len(problem.control_free)
    # a control on a limit stops the trim; the one the Newton step pushes hardest outward is named
    step = np.linalg.lstsq(w[:, None] * J, -w * r, rcond=None)[0]
    limited = []
    for k, i in enumerate(problem.control_free):
        v = z[nk + k]
        s = step[nk + k]
        if v <= problem.lo[k] or v >= problem.hi[k]:
            limited.append((abs(s), problem.params.input_names[i], float(v),
                            "minimum" if v <= problem.lo[k] else "maximum"))
    text = ", ".join(f"{k} = {v:.3g}" for k, v in residual.items())
    if limited:
        limited.sort(reverse=True)
        _, name, value, side = limited[0]
        unit = problem.params.inputs[problem.params.input_index(name)].unit
        shown = f"{math.degrees(value):.4g} deg" if unit == "rad" else f"{value:.4g}"
        raise TrimError(f"cannot trim: control '{name}' is at its {side} ({shown}); the condition "
                        f"needs more than its range allows (largest residual {worst} = "
                        f"{residual[worst]:.3g}; residuals: {text})", residual, name, value)
    n_eq = len(names)
    if rank is not None and rank < min(n_eq, z.size):
        raise TrimError(f"cannot trim: the trim Jacobian is singular (rank {rank} for {n_eq} "
                        f"equations in {z.size} unknowns {problem.unknowns}); largest residual "
                        f"{worst} = {residual[worst]:.3g}", residual)
    raise TrimError(f"cannot trim: no solution found (largest residual {worst} = "
                    f"{residual[worst]:.3g}; residuals: {text})", residual)


def _finish(problem: _Problem, cond: FlightCondition, z: np.ndarray, iterations: int,
            check_envelope: bool) -> TrimPoint:
    params = problem.params
    Z = z[None, :]
    c, U = problem.columns(Z)
    c = {k: float(np.real(v[0])) for k, v in c.items()}
    u = U[0].real.astype(float)
    x = make_state(params, c["V"], c["altitude"], c["alpha"], c["beta"], c["phi"], c["theta"],
                   c["psi"], c["p"], c["q"], c["r"], c["north"], c["east"], controls=u,
                   latitude=c.get("latitude", 0.0), longitude=c.get("longitude", 0.0))
    xdot, y = evaluate(0.0, x, u, params)
    names = problem.residual_names()
    res = problem.residuals(xdot[None, :], y[None, :])[0]
    residual = {k: float(v) for k, v in zip(names, res, strict=True)}
    free = {k: float(v) for k, v in zip(problem.unknowns, z, strict=True)}
    flight = dict(c)
    flight["gamma"] = float(y[dyn.Y_GAMMA])
    flight["turn_rate"] = free.get("turn_rate", problem.fixed.get("turn_rate", 0.0))
    tp = TrimPoint(params, cond, x, u, xdot, y, flight, residual, free, dict(problem.fixed),
                   iterations)
    if check_envelope:
        env = params.aircraft.envelope
        where = params.aircraft.path or params.aircraft.name
        V, h = float(c["V"]), float(c["altitude"])
        for key, value, bad, unit in (("V_min", V, V < env.get("V_min", -np.inf), "ft/s"),
                                      ("V_max", V, V > env.get("V_max", np.inf), "ft/s"),
                                      ("altitude_min", h, h < env.get("altitude_min", -np.inf), "ft"),
                                      ("altitude_max", h, h > env.get("altitude_max", np.inf), "ft")):
            if bad:
                q = "V" if key.startswith("V") else "altitude"
                raise TrimError(f"cannot trim inside the envelope: {q} = {value:.6g} {unit} is beyond "
                                f"[envelope] {key} = {env[key]:.6g} {unit} of {where} (pass "
                                f"check_envelope=False, or --no-envelope, to accept it)", residual)
        a, b = y[dyn.Y_ALPHA], y[dyn.Y_BETA]
        for key, bad in (("alpha_min", a < env.get("alpha_min", -np.inf)),
                         ("alpha_max", a > env.get("alpha_max", np.inf)),
                         ("beta_max", abs(b) > env.get("beta_max", np.inf))):
            if bad:
                q = "beta" if key == "beta_max" else "alpha"
                raise TrimError(f"cannot trim inside the envelope: {q} = "
                                f"{math.degrees(y[params.output_index(q)]):.4g} deg is beyond "
                                f"{key} = {math.degrees(env[key]):.4g} deg (pass "
                                f"check_envelope=False to accept it)", residual)
    return tp
