"""NASA's F-16 DAVE-ML package (cases 11 to 16) as an external-force model, and its trim.

:class:`F16Model` evaluates the package's control law, aerodynamics and thrust (compiled to tapes
by :mod:`flightsim.daveml.tape` where they compile) and moves the forces from the moment reference
centre to the CG; :func:`trim_f16` trims it for zero body-axis u, w and q derivatives.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np
from flightsim.core import dynamics as dyn
from flightsim.core.aircraft import Aircraft, Control
from flightsim.core.atmosphere import RHO_SL_SLUG_FT3
from flightsim.core.params import Params
from flightsim.core.state import make_geodetic_state
from flightsim.core.units import DEG, KT_TO_FT_S
from flightsim.daveml.evaluate import DaveMLModel
from flightsim.daveml.tape import TapeError, TapePart, compile_tape
from flightsim.nesc.cases import NOT_FLOWN, CaseDef, InitialCondition, NescError
from flightsim.nesc.vehicles import inertia_tensor, load_nesc_dml, mass_properties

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
        aero = load_nesc_dml("F16_aero.dml")
        prop = load_nesc_dml("F16_prop.dml")
        ctrl = load_nesc_dml("F16_control.dml" if law == "control" else "F16_gnc.dml")
        mp = mass_properties("F16_inertia.dml", 25.0)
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
            mass=float(mp["totalMass"]), inertia=inertia_tensor(mp), cg=self.cg_wrt_mrc.copy(),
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
    from scipy.optimize import root  # lazy: scipy.optimize, for the trimmed F-16 cases only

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
        dyn.evaluate(0.0, x, np.zeros(params.nu), packed, xd, y, cw, 1.0)
        u, fm, _, rec = model(0.0, y, aux)
        pf[dyn.P_FEXT:dyn.P_FEXT + 6] = fm
        dyn.evaluate(0.0, x, u, packed, xd, y, cw, 1.0)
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


def f16_setup(c: CaseDef) -> tuple[F16Model, Callable[[dict], Callable]]:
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
    raise NescError(f"case {c.id}: {NOT_FLOWN.get(c.id, 'not an F-16 case flightsim flies')}")
