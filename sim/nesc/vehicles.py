"""Vehicles of the NESC check-cases: the sphere and brick as kernel aircraft, and the external-force path.

:func:`kernel_vehicle` builds the sphere and brick cases (1 to 10) from the DAVE-ML models'
constants as aircraft the compiled kernel flies directly. :func:`fly_external` flies a vehicle
whose forces come from Python (:class:`ExternalForceModel`: the F-16's DAVE-ML package, or
:class:`DaveMLBrick`, its cross-check) through the kernel's external force/moment slot.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from flightsim.core import dynamics as dyn
from flightsim.core import integrate
from flightsim.core.aircraft import Aircraft
from flightsim.core.params import Params
from flightsim.daveml.evaluate import DaveMLModel
from flightsim.daveml.parse import load_daveml
from flightsim.nesc.cases import CaseDef, NescError, case_def, nesc_dir


def load_nesc_dml(name: str, self_test: bool = False) -> DaveMLModel:
    return load_daveml(nesc_dir() / name, self_test=self_test)


def _check_same(what: str, ours: float, theirs, rel: float = 1e-9) -> None:
    if theirs is not None and abs(ours - float(theirs)) > rel * max(abs(ours), 1e-30):
        raise NescError(f"{what}: the DAVE-ML model gives {ours!r}, the case file {theirs!r}")


def mass_properties(inertia_file: str, cg_pct: float | None = None) -> dict[str, float]:
    m = load_nesc_dml(inertia_file)
    ins = {} if cg_pct is None else {"vrsPositionOfCM": cg_pct}
    v = m.evaluate(ins, keys="name")
    return v


def inertia_tensor(v: Mapping[str, float]) -> np.ndarray:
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
    c = case_def(case, cases)
    vd = c.vehicle_data
    if c.vehicle in ("sphere", "dragless_sphere"):
        aero_file, inertia_file, axes = "cannonball_aero.dml", "cannonball_inertia.dml", "wind"
    elif c.vehicle == "brick":
        aero_file, inertia_file, axes = "brick_aero.dml", "brick_inertia.dml", "body"
    else:
        raise NescError(f"case {c.id}: vehicle {c.vehicle!r} is not a kernel vehicle (use F16Model)")
    mp = mass_properties(inertia_file)
    am = load_nesc_dml(aero_file)
    aero = am.evaluate({s.name: 100.0 if s.name == "trueAirspeed" else 0.0 for s in am.inputs},
                       keys="name")
    mass = float(mp["totalMass"])
    J = inertia_tensor(mp)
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


def rate_floor(case: CaseDef) -> float:
    """The brick model's airspeed floor (``minValue`` of trueAirspeed) for its rate terms."""
    if case.vehicle != "brick":
        return 1e-6
    m = load_nesc_dml("brick_aero.dml")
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

    nz = len(model.aux0)

    def f(t: float, s: np.ndarray, sd: np.ndarray):
        """The stacked derivative (state, then the model's extra states) into ``sd``."""
        x, z = s[:nx], s[nx:]
        pf[fe] = 0.0
        dyn.evaluate(t, x, u0, packed, xd, y, cw, 1.0)
        u, fm, zd, rec = model(t, y, z)
        pf[fe] = fm
        u = np.asarray(u, dtype=float)
        dyn.evaluate(t, x, u, packed, xd, y, cw, 1.0)
        sd[:nx] = xd
        sd[nx:] = zd
        return y.copy(), u, rec

    nlog = n // every + 1
    X = np.empty((nlog, nx))
    Y = np.empty((nlog, ny))
    U = np.empty((nlog, nu))
    Z = np.empty((nlog, nz))
    R = np.empty((nlog, len(model.record_names)))
    s = np.concatenate([np.asarray(x0, dtype=float), np.asarray(model.aux0, dtype=float)])
    k1, k2, k3, k4, st = (np.empty_like(s) for _ in range(5))
    status = 0
    rows = 0
    k = 0
    for k in range(n + 1):  # RK4 by the compiled kernels' own stages (integrate.rk4_stage/finish)
        t = k * dt
        yk, uk, rec = f(t, s, k1)
        if k % every == 0:
            X[rows], Y[rows], U[rows], Z[rows], R[rows] = s[:nx], yk, uk, s[nx:], rec
            rows += 1
            status = integrate.check(s[:nx], yk, env)
            if status:
                break
        if k == n:
            break
        integrate.rk4_stage(s, k1, 0.5 * dt, st)
        f(t, st, k2)
        integrate.rk4_stage(s, k2, 0.5 * dt, st)
        f(t, st, k3)
        integrate.rk4_stage(s, k3, dt, st)
        f(t, st, k4)
        integrate.rk4_finish(s, k1, k2, k3, k4, dt)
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
        model = load_nesc_dml("brick_aero.dml").with_constants(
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
