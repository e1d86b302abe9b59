"""Flying one NESC case: the trajectory in the NESC column names and units, at 10 Hz.

:func:`fly_case` flies the sphere and brick on the compiled RK4 of
:func:`flightsim.core.simulate.simulate` and the F-16 through :func:`flightsim.nesc.vehicles.fly_external`;
:func:`write_csv` writes the NESC-format CSV.
"""

from __future__ import annotations

import csv
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from flightsim.core import dynamics as dyn
from flightsim.core.earth import eci_from_ecef
from flightsim.core.params import Environment, Params, build
from flightsim.core.simulate import simulate
from flightsim.core.state import dcm_from_quaternion, make_geodetic_state
from flightsim.core.units import DEG, KT_TO_FT_S
from flightsim.nesc.cases import NOT_FLOWN, CaseDef, InitialCondition, NescError, case_def
from flightsim.nesc.f16 import F16Model, f16_setup, trim_f16
from flightsim.nesc.vehicles import DaveMLBrick, fly_external, kernel_vehicle, rate_floor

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

    How the cases are set up (where the case file leaves a choice)
    --------------------------------------------------------------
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
    """
    c = case_def(case, cases)
    if c.id in NOT_FLOWN:
        raise NescError(NOT_FLOWN[c.id])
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
        model, schedule = f16_setup(c)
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
        params = build(model.aircraft, env, rate_airspeed_floor_ft_s=rate_floor(c))
        fl = fly_external(params, _kernel_state(params, c.initial), model, T, dt)
        cols = _nesc_columns(params, fl.t, fl.X, fl.Y, None)
        status, integrator = fl.status, "rk4 (Python, DAVE-ML forces through the kernel's slot)"
    else:
        ac = kernel_vehicle(c)
        params = build(ac, env, rate_airspeed_floor_ft_s=rate_floor(c))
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
