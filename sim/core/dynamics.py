"""The one dynamics function: rigid-body 6-DOF equations of motion, compiled.

Everything that moves the aircraft is here, once: trim finds a root of it,
linearization differentiates it (by complex step: the kernel is written so that
numba compiles the same source for ``float64`` and ``complex128`` states),
and the integrators integrate it.

Equations on the flat, non-rotating Earth with constant gravity (``pf[P_PLANET] == 0``; the
form of the source documents, Parashar ch. II; Stevens & Lewis ch. 1-2):

* translational, body axes:  dv_b/dt = F_b / m + C_bn g_n - omega_b x v_b
* rotational, body axes:     J domega_b/dt = M_b - omega_b x (J omega_b)
* attitude:                  dq/dt = 1/2 Omega(omega_b) q   (scalar-first, NED to body)
* position, local NED:       dp_n/dt = C_bn^T v_b

On a round or ellipsoidal, rotating planet (``pf[P_PLANET] == 1``, :mod:`flightsim.core.earth`) the
same thirteen rigid-body states mean: ECEF position r_e (ft), Earth-relative velocity v_b in
body axes, the quaternion ECEF to body, and the body rates omega_b relative to *inertial* space.
With the Earth rate omega_ie (ECEF z, resolved in body axes) and omega_be = omega_b - omega_ie:

* translational:  dv_b/dt = F_b / m + C_be (g_e + Omega^2 (x, y, 0)) - (omega_b + omega_ie) x v_b
  (gravitation with J2, centrifugal and Coriolis terms; from d^2 r/dt^2 in the rotating frame)
* rotational:     J domega_b/dt = M_b - omega_b x (J omega_b)      (Euler's equation, inertial)
* attitude:       dq/dt = 1/2 Omega(omega_be) q                     (ECEF to body)
* position:       dr_e/dt = C_be^T v_b

Nothing singular is integrated: geodetic latitude, longitude and altitude, the local NED frame
and the Euler angles relative to it are computed from the state (outputs), so the poles and the
180 deg meridian are ordinary points. Aerodynamic rate normalisations (p_hat, q_hat, r_hat) use
the body rates relative to the Earth (the air mass turns with it).

F_b and M_b are the aerodynamic forces and moments (a derivative build-up plus
tables, about the aero reference point, moved to the CG) and the thrust of each
engine (with its offset), plus an external force and moment about the CG (``pf[P_FEXT:
P_FEXT + 6]``, body axes; zero for aircraft defined by their files): the slot through which
a vehicle whose forces are computed outside the kernel (a DAVE-ML model evaluated in Python,
:mod:`flightsim.nesc.cases`) enters the same equations of motion.

A vehicle defined by DAVE-ML files (``[daveml]`` of its aircraft file) brings a compiled
program ``prg`` (:mod:`flightsim.daveml.tape`; its numbers follow the tables' in ``tabf``):
its inputs are read from the outputs already computed (air data, Earth-relative rates,
effector positions), it runs in the scratch ``cw[N_COEF_SCRATCH:]``, and its outputs add to
the six aerodynamic coefficients (destinations ``D_COEF + j``, about the aero reference point)
and to the thrust force and moment (``D_THRUST + j``: body-axis force, lbf, and moment about
the aero reference point, ft lbf, both moved to the CG). ``prg`` is empty for the others.

Air data use the velocity relative to the wind: a steady wind in local NED plus a linear shear
with altitude (``wind = pf[P_WIND:+3] + pf[P_WIND_GRAD:+3] * h``). At zero airspeed the air-data angles are
0 and the rate normalisations use the airspeed floor ``pf[P_VMIN_HAT]``.

The alpha-dot and beta-dot derivatives make the aerodynamic force depend on the
acceleration it causes. The force is affine in (alpha_dot, beta_dot), and those
are linear in dv_b/dt, so the kernel solves that 2x2 linear system exactly
instead of lagging alpha_dot by a step.

The kernel works on flat arrays made once by :mod:`flightsim.core.params` (a :class:`Model`);
all indices come from the layout tables of :mod:`flightsim.core.signals`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from flightsim.core import signals as sg
from flightsim.core.atmosphere import us76
from flightsim.core.earth import geodetic_kernel, gravitation_kernel
from flightsim.core.lookup import T_COEF, T_MULT, asin_clamped, clamp, coef_to_body, table_value
from flightsim.daveml.complex_math import atan2 as _atan2
from flightsim.daveml.tape_run import H_NIN, H_NOUT, H_NREG, H_SIZE, run_tape
from flightsim.jit import numba

# --- the kernel's indices: plain ints, derived from the layout tables of flightsim.core.signals
# scalar parameter vector pf (sg.PARAMETERS)
P_MASS = sg.P["mass"]
P_S = sg.P["S"]
P_B = sg.P["b"]
P_CBAR = sg.P["cbar"]
P_RREF = sg.P["r_ref"]  # 3
P_J = sg.P["J"]  # 9, row-major
P_JINV = sg.P["J_inv"]  # 9
P_G = sg.P["g"]
P_WIND = sg.P["wind"]  # 3
P_AXES = sg.P["axes"]
P_HAS_POLAR = sg.P["has_polar"]
P_CD0 = sg.P["cd0"]
P_K = sg.P["k"]
P_CLMIN = sg.P["cl_min"]
P_PLANET = sg.P["planet"]
P_CA = sg.P["c_alphadot"]  # 6
P_CB = sg.P["c_betadot"]  # 6
P_G0 = sg.P["g0"]
P_RHO_SL = sg.P["rho_sl"]
P_OMEGA = sg.P["omega"]
P_GM = sg.P["gm"]
P_J2 = sg.P["j2"]
P_RE = sg.P["r_e"]
P_E2 = sg.P["e2"]
P_WIND_GRAD = sg.P["wind_grad"]  # 3
P_HAS_SHEAR = sg.P["has_shear"]
P_VMIN_HAT = sg.P["vmin_hat"]
P_FEXT = sg.P["f_ext"]  # 6
P_NEED_ANGLES = sg.P["need_angles"]
P_SIZE = sg.P["size"]

# rigid-body state (sg.RIGID_STATES; the same slots on a planet)
X_POS = sg.X["north"]  # 3: north, east, down (ft); ECEF x, y, z (ft) on a planet
X_VEL = sg.X["u"]  # 3: u, v, w (ft/s, body axes, relative to Earth)
X_QUAT = sg.X["q0"]  # 4: q0..q3 (NED to body; ECEF to body on a planet)
X_RATE = sg.X["p"]  # 3: p, q, r (rad/s, body axes; relative to inertial space on a planet)
N_RIGID = len(sg.RIGID_STATES)

# outputs (sg.OUTPUT_BASE)
OUTPUT_BASE = sg.OUTPUT_BASE
Y_V = sg.Y["V"]
Y_ALPHA = sg.Y["alpha"]
Y_BETA = sg.Y["beta"]
Y_QBAR = sg.Y["qbar"]
Y_MACH = sg.Y["mach"]
Y_H = sg.Y["h"]
Y_PHI = sg.Y["phi"]
Y_THETA = sg.Y["theta"]
Y_PSI = sg.Y["psi"]
Y_GAMMA = sg.Y["gamma"]
Y_P = sg.Y["p"]
Y_Q = sg.Y["q"]
Y_R = sg.Y["r"]
Y_ADOT = sg.Y["alphadot"]
Y_BDOT = sg.Y["betadot"]
Y_AX = sg.Y["ax"]
Y_AY = sg.Y["ay"]
Y_AZ = sg.Y["az"]
Y_NZ = sg.Y["nz"]
Y_FX = sg.Y["Fx"]
Y_FY = sg.Y["Fy"]
Y_FZ = sg.Y["Fz"]
Y_L = sg.Y["L"]
Y_M = sg.Y["M"]
Y_N = sg.Y["N"]
Y_THRUST = sg.Y["thrust"]
Y_C = sg.Y["C0"]  # 6: C0..C5
Y_RHO = sg.Y["rho"]
Y_ASOUND = sg.Y["a_sound"]
Y_PHAT = sg.Y["p_hat"]
Y_QHAT = sg.Y["q_hat"]
Y_RHAT = sg.Y["r_hat"]
Y_VG = sg.Y["V_ground"]
Y_CHI = sg.Y["chi"]
Y_LAT = sg.Y["lat"]
Y_LON = sg.Y["lon"]
Y_VN = sg.Y["v_north"]
Y_VE = sg.Y["v_east"]
Y_VD = sg.Y["v_down"]
Y_GLOC = sg.Y["g_local"]
Y_TEMP = sg.Y["temperature"]
Y_PRES = sg.Y["pressure"]
Y_PE = sg.Y["p_e"]
Y_QE = sg.Y["q_e"]
Y_RE = sg.Y["r_e"]
NY_BASE = len(OUTPUT_BASE)  # then one deflection per control, then one reading per sensor

#: the kernel's own scratch (coefficients: steady, per alphadot_hat, per betadot_hat) ...
N_COEF_SCRATCH = 18
#: ... then the registers of a DAVE-ML program (flightsim.core.params refuses a larger program)
N_TAPE_REGISTERS = 256
N_SCRATCH = N_COEF_SCRATCH + N_TAPE_REGISTERS
# destinations of a DAVE-ML program's outputs (the binding word of each output record)
D_COEF = 0  # 6: the aerodynamic coefficients, in the kernel's order (CD or CX, CY, ...)
D_THRUST = 6  # 6: thrust force Fx, Fy, Fz (lbf) and moment L, M, N (ft lbf) about the aero reference

# variable codes used by linear terms and tables (besides output indices >= 0)
V_CONST = -1
V_ADOT = -2
V_BDOT = -3
V_NONE = -9

# columns of the packed tables (sg.ACTUATOR_COLUMNS, ENGINE_COLUMNS, SENSOR_COLUMNS; the tables'
# TABLE_COLUMNS are flightsim.core.lookup's)
A_TYPE = sg.A["type"]
A_TAU = sg.A["tau"]
A_WN = sg.A["wn"]
A_ZETA = sg.A["zeta"]
A_RATE = sg.A["rate"]
A_MIN = sg.A["min"]
A_MAX = sg.A["max"]
A_STATE = sg.A["state"]
E_CTRL = sg.E["ctrl"]
E_TAU = sg.E["tau"]
E_IDLE = sg.E["idle"]
E_PER = sg.E["per"]
E_DEXP = sg.E["dexp"]
E_MACH = sg.E["mach"]
E_DIR = sg.E["dir"]  # 3
E_POS = sg.E["pos"]  # 3
E_STATE = sg.E["state"]
S_SIGNAL = sg.S["signal"]
S_TAU = sg.S["tau"]
S_STATE = sg.S["state"]


class Model(NamedTuple):
    """The packed aircraft and environment the kernel reads (:func:`flightsim.core.params.build`).

    ``pf`` the scalar parameters (``P_*``); ``terms`` linear aerodynamic terms (coefficient row,
    variable, value); ``tabi``/``tabf`` the tables (``T_*`` columns, int64) and their breakpoints
    and values; ``act``, ``eng``, ``sen`` one row per control, engine and sensor (``A_*``, ``E_*``,
    ``S_*``); ``prg`` the int64 DAVE-ML program, empty for aircraft without one (its numbers follow
    the tables' in ``tabf``).
    """

    pf: np.ndarray
    terms: np.ndarray
    tabi: np.ndarray
    tabf: np.ndarray
    act: np.ndarray
    eng: np.ndarray
    sen: np.ndarray
    prg: np.ndarray


# _nrt=False: the kernel allocates nothing, and without the runtime numba emits no atomic
# reference counting of its array arguments.
@numba.njit(cache=True, inline="always", error_model="numpy", _nrt=False)
def actuator_rates(x, u, act, xdot):
    """The actuator states' rows of ``xdot`` (first order: the rate-limited lag to the clamped
    command; second order: position and rate). They are the only rows a command of an actuated
    control reaches: a caller that has evaluated the state with another command of such controls
    may replace just these (the campaign kernel, after its frame's measurement)."""
    for i in range(act.shape[0]):
        kind = int(act[i, A_TYPE])
        if kind == 0:
            continue
        si = int(act[i, A_STATE])
        cmd = clamp(u[i], act[i, A_MIN], act[i, A_MAX])
        rate = act[i, A_RATE]
        if kind == 1:
            xdot[si] = clamp((cmd - x[si]) / act[i, A_TAU], -rate, rate)
        else:
            wn_ = act[i, A_WN]
            xdot[si] = clamp(x[si + 1], -rate, rate)
            xdot[si + 1] = wn_ * wn_ * (cmd - x[si]) - 2.0 * act[i, A_ZETA] * wn_ * x[si + 1]


@numba.njit(cache=True, error_model="numpy", _nrt=False)
def evaluate(t, x, u, model, xdot, y, cw, full):
    """Evaluate state derivatives ``xdot`` and outputs ``y`` at (t, x, u).

    Parameters
    ----------
    t : float
        Time, s (the model is autonomous; kept for the ODE signature).
    x : ndarray
        State (float64 or complex128), layout of :mod:`flightsim.core.params`.
    u : ndarray
        Commands, one per control, internal units.
    model : Model
        The packed aircraft and environment (``Params.arrays``).
    xdot, y : ndarray
        Outputs, written in place (same dtype as x).
    cw : ndarray
        Scratch of :data:`N_SCRATCH` entries (or :data:`N_COEF_SCRATCH` plus the program's
        registers), same dtype as x.
    full : float
        1.0: every output. 0.0 (the inner stages of an RK4 step, whose outputs nobody reads):
        the outputs that no derivative needs are skipped (attitude angles, unless a sensor reads
        one; latitude, longitude, ground velocity, local gravity, temperature, pressure and the
        Earth-relative rates). A float, not a bool: numba makes a bool constant a literal type
        and compiles the kernel once per literal; a float gives one specialization per state type.
    """
    pf, terms, tabi, tabf, act, eng, sen, prg = model
    nc = act.shape[0]
    planet = pf[P_PLANET]
    # --- attitude: C (NED to body on the flat Earth, ECEF to body on a planet) from the quaternion
    q0 = x[X_QUAT]
    q1 = x[X_QUAT + 1]
    q2 = x[X_QUAT + 2]
    q3 = x[X_QUAT + 3]
    c11 = q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3
    c12 = 2.0 * (q1 * q2 + q0 * q3)
    c13 = 2.0 * (q1 * q3 - q0 * q2)
    c21 = 2.0 * (q1 * q2 - q0 * q3)
    c22 = q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3
    c23 = 2.0 * (q2 * q3 + q0 * q1)
    c31 = 2.0 * (q1 * q3 + q0 * q2)
    c32 = 2.0 * (q2 * q3 - q0 * q1)
    c33 = q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3
    u_b = x[X_VEL]
    v_b = x[X_VEL + 1]
    w_b = x[X_VEL + 2]
    p = x[X_RATE]
    q = x[X_RATE + 1]
    r = x[X_RATE + 2]

    # --- effector positions (after actuators and limits) into y
    for i in range(nc):
        kind = int(act[i, A_TYPE])
        if kind == 0:
            d = clamp(u[i], act[i, A_MIN], act[i, A_MAX])
        else:
            d = clamp(x[int(act[i, A_STATE])], act[i, A_MIN], act[i, A_MAX])
        y[NY_BASE + i] = d

    # --- where the vehicle is: altitude, C_bn (NED to body, n11..n33), gravity in body axes,
    # the body rates relative to the integration frame (pk, qk, rk: attitude kinematics) and
    # the rates in the transport term of dv_b/dt (pc, qc, rc: omega_b, plus omega_ie on a planet)
    if planet == 0.0:
        h = -x[X_POS + 2]
        n11, n12, n13, n21, n22, n23, n31, n32, n33 = c11, c12, c13, c21, c22, c23, c31, c32, c33
        g = pf[P_G]
        gbx = c13 * g
        gby = c23 * g
        gbz = c33 * g
        gmag = g + 0.0 * h
        pk, qk, rk = p, q, r
        pc, qc, rc = p, q, r
        slat, clat, slon, clon = 0.0 * h, 1.0 + 0.0 * h, 0.0 * h, 1.0 + 0.0 * h
    else:
        xe = x[X_POS]
        ye = x[X_POS + 1]
        ze = x[X_POS + 2]
        slat, clat, slon, clon, h = geodetic_kernel(xe, ye, ze, pf[P_RE], pf[P_E2])
        # C_ne rows: north, east, down unit vectors in ECEF; C_bn = C_be C_ne^T
        e11 = -slat * clon
        e12 = -slat * slon
        e31 = -clat * clon
        e32 = -clat * slon
        n11 = c11 * e11 + c12 * e12 + c13 * clat
        n12 = -c11 * slon + c12 * clon
        n13 = c11 * e31 + c12 * e32 - c13 * slat
        n21 = c21 * e11 + c22 * e12 + c23 * clat
        n22 = -c21 * slon + c22 * clon
        n23 = c21 * e31 + c22 * e32 - c23 * slat
        n31 = c31 * e11 + c32 * e12 + c33 * clat
        n32 = -c31 * slon + c32 * clon
        n33 = c31 * e31 + c32 * e32 - c33 * slat
        gx, gy, gz = gravitation_kernel(xe, ye, ze, pf[P_GM], pf[P_J2], pf[P_RE])
        gmag = np.sqrt(gx * gx + gy * gy + gz * gz)
        om = pf[P_OMEGA]
        gx = gx + om * om * xe  # plus the centrifugal acceleration of the Earth-fixed frame
        gy = gy + om * om * ye
        gbx = c11 * gx + c12 * gy + c13 * gz
        gby = c21 * gx + c22 * gy + c23 * gz
        gbz = c31 * gx + c32 * gy + c33 * gz
        oex = c13 * om  # Earth rate, body axes
        oey = c23 * om
        oez = c33 * om
        pk, qk, rk = p - oex, q - oey, r - oez
        pc, qc, rc = p + oex, q + oey, r + oez
    # Earth-relative velocity in local NED
    vn = n11 * u_b + n21 * v_b + n31 * w_b
    ve = n12 * u_b + n22 * v_b + n32 * w_b
    vd = n13 * u_b + n23 * v_b + n33 * w_b

    # --- atmosphere and air data
    temp, pres, rho, a_snd = us76(h)
    wn = pf[P_WIND] + pf[P_WIND_GRAD] * h
    we = pf[P_WIND + 1] + pf[P_WIND_GRAD + 1] * h
    wd = pf[P_WIND + 2] + pf[P_WIND_GRAD + 2] * h
    wbx = n11 * wn + n12 * we + n13 * wd
    wby = n21 * wn + n22 * we + n23 * wd
    wbz = n31 * wn + n32 * we + n33 * wd
    ua = u_b - wbx
    va = v_b - wby
    wa = w_b - wbz
    uw2 = ua * ua + wa * wa
    vt2 = uw2 + va * va
    vt = np.sqrt(vt2)
    vuw = np.sqrt(uw2)
    if vuw.real > 0.0:
        ca = ua / vuw
        sa = wa / vuw
    else:  # no airspeed in the x-z plane: angle of attack 0
        ca = 1.0 + 0.0 * vuw
        sa = 0.0 * vuw
    if vt.real > 0.0:
        cb = vuw / vt
        sb = va / vt
    else:  # no airspeed at all: sideslip 0
        cb = 1.0 + 0.0 * vt
        sb = 0.0 * vt
    alpha = _atan2(wa, ua)
    beta = asin_clamped(sb)
    qbar = 0.5 * rho * vt2
    mach = vt / a_snd
    axes = int(pf[P_AXES])
    if axes == 2:
        ps = pk
        rs = rk
    else:
        ps = pk * ca + rk * sa
        rs = rk * ca - pk * sa
    b = pf[P_B]
    cbar = pf[P_CBAR]
    if vt.real > pf[P_VMIN_HAT]:
        half_v = 0.5 / vt
    else:
        half_v = 0.5 / (pf[P_VMIN_HAT] + 0.0 * vt)
    y[Y_V] = vt
    y[Y_ALPHA] = alpha
    y[Y_BETA] = beta
    y[Y_QBAR] = qbar
    y[Y_MACH] = mach
    y[Y_H] = h
    y[Y_P] = p
    y[Y_Q] = q
    y[Y_R] = r
    y[Y_RHO] = rho
    y[Y_ASOUND] = a_snd
    y[Y_PHAT] = ps * b * half_v
    y[Y_QHAT] = qk * cbar * half_v
    y[Y_RHAT] = rs * b * half_v

    # --- a DAVE-ML program: inputs from the outputs so far, registers after the kernel's scratch
    npg = prg.shape[0]
    pout = 0
    if npg > 0:
        y[Y_PE] = pk
        y[Y_QE] = qk
        y[Y_RE] = rk
        pout = H_SIZE + 2 * prg[H_NIN]
        if cw.shape[0] < N_COEF_SCRATCH + prg[H_NREG]:  # scratch too small: NaN forces, no overrun
            qbar = qbar + np.nan
            npg = 0
        else:
            for i in range(prg[H_NIN]):
                cw[N_COEF_SCRATCH + prg[H_SIZE + 2 * i]] = y[prg[H_SIZE + 2 * i + 1]]
            run_tape(prg, tabf, cw[N_COEF_SCRATCH:])

    # --- aerodynamic coefficients: steady part C, and per alphadot_hat / betadot_hat
    # cw: caller's scratch of x's dtype: [0:6] steady, [6:12] per alphadot_hat, [12:18] per betadot_hat
    for j in range(6):
        cw[j] = 0.0
        cw[6 + j] = pf[P_CA + j]
        cw[12 + j] = pf[P_CB + j]
    for j in range(terms.shape[0]):
        ci = int(terms[j, 0])
        vi = int(terms[j, 1])
        if vi == V_CONST:
            cw[ci] += terms[j, 2]
        else:
            cw[ci] += terms[j, 2] * y[vi]
    for k in range(tabi.shape[0]):
        val = table_value(tabi, tabf, k, y)
        ci = tabi[k, T_COEF]
        m = tabi[k, T_MULT]
        if m == V_NONE:
            cw[ci] += val
        elif m == V_ADOT:
            cw[6 + ci] += val
        elif m == V_BDOT:
            cw[12 + ci] += val
        else:
            cw[ci] += val * y[m]
    if npg > 0:
        for j in range(prg[H_NOUT]):
            dest = prg[pout + 2 * j + 1]
            if dest < D_THRUST:
                cw[dest - D_COEF] += cw[N_COEF_SCRATCH + prg[pout + 2 * j]]
    if pf[P_HAS_POLAR] != 0.0:
        dcl = cw[2] - pf[P_CLMIN]
        cw[0] += pf[P_CD0] + pf[P_K] * dcl * dcl

    qs = qbar * pf[P_S]
    rx_ = pf[P_RREF]
    ry_ = pf[P_RREF + 1]
    rz_ = pf[P_RREF + 2]
    fx0, fy0, fz0, l0, m0, n0 = coef_to_body(cw[0], cw[1], cw[2], cw[3], cw[4], cw[5], axes, ca, sa,
                                              cb, sb, qs, b, cbar, rx_, ry_, rz_)
    # per unit alpha_dot (rad/s): alphadot_hat = alpha_dot * cbar / 2V
    sa_ = cbar * half_v
    fxa, fya, fza, la, ma, na = coef_to_body(cw[6] * sa_, cw[7] * sa_, cw[8] * sa_, cw[9] * sa_,
                                              cw[10] * sa_, cw[11] * sa_, axes, ca, sa, cb, sb,
                                              qs, b, cbar, rx_, ry_, rz_)
    sb_ = b * half_v
    fxb, fyb, fzb, lb, mb, nb = coef_to_body(cw[12] * sb_, cw[13] * sb_, cw[14] * sb_,
                                              cw[15] * sb_, cw[16] * sb_, cw[17] * sb_, axes, ca, sa,
                                              cb, sb, qs, b, cbar, rx_, ry_, rz_)

    # --- thrust, plus the external force and moment slot
    zero = 0.0 * vt
    tx = pf[P_FEXT] + zero
    ty = pf[P_FEXT + 1] + zero
    tz = pf[P_FEXT + 2] + zero
    tl = pf[P_FEXT + 3] + zero
    tm = pf[P_FEXT + 4] + zero
    tn = pf[P_FEXT + 5] + zero
    thrust = zero
    for e in range(eng.shape[0]):
        ic = int(eng[e, E_CTRL])
        if eng[e, E_TAU] > 0.0:
            thr = x[int(eng[e, E_STATE])]
        else:
            thr = y[NY_BASE + ic]
        tval = (eng[e, E_IDLE] + eng[e, E_PER] * thr) * (1.0 + eng[e, E_MACH] * mach)
        if eng[e, E_DEXP] != 0.0:
            tval = tval * (rho / pf[P_RHO_SL]) ** eng[e, E_DEXP]
        thrust += tval
        dx = eng[e, E_DIR]
        dy = eng[e, E_DIR + 1]
        dz = eng[e, E_DIR + 2]
        px = eng[e, E_POS]
        py = eng[e, E_POS + 1]
        pz = eng[e, E_POS + 2]
        tx += tval * dx
        ty += tval * dy
        tz += tval * dz
        tl += tval * (py * dz - pz * dy)
        tm += tval * (pz * dx - px * dz)
        tn += tval * (px * dy - py * dx)
    if npg > 0:  # the program's thrust, about the aero reference point
        fpx = zero
        fpy = zero
        fpz = zero
        for j in range(prg[H_NOUT]):
            dest = prg[pout + 2 * j + 1]
            v_ = cw[N_COEF_SCRATCH + prg[pout + 2 * j]]
            if dest == D_THRUST:
                fpx = fpx + v_
            elif dest == D_THRUST + 1:
                fpy = fpy + v_
            elif dest == D_THRUST + 2:
                fpz = fpz + v_
            elif dest == D_THRUST + 3:
                tl += v_
            elif dest == D_THRUST + 4:
                tm += v_
            elif dest == D_THRUST + 5:
                tn += v_
        tx += fpx
        ty += fpy
        tz += fpz
        tl += ry_ * fpz - rz_ * fpy
        tm += rz_ * fpx - rx_ * fpz
        tn += rx_ * fpy - ry_ * fpx
        thrust += fpx

    # --- translational acceleration without the alpha_dot / beta_dot force
    mass = pf[P_MASS]
    a0x = (fx0 + tx) / mass + gbx - (qc * w_b - rc * v_b)
    a0y = (fy0 + ty) / mass + gby - (rc * u_b - pc * w_b)
    a0z = (fz0 + tz) / mass + gbz - (pc * v_b - qc * u_b)
    # d/dt of the air-relative velocity adds omega x wind_b (wind fixed in local NED; on a
    # planet omega_be, neglecting the transport rate of NED), minus the shear's C_bn dw_n/dt
    cx = a0x + (qk * wbz - rk * wby)
    cy = a0y + (rk * wbx - pk * wbz)
    cz = a0z + (pk * wby - qk * wbx)
    if pf[P_HAS_SHEAR] != 0.0:
        hdot = -vd
        dwn = pf[P_WIND_GRAD] * hdot
        dwe = pf[P_WIND_GRAD + 1] * hdot
        dwd = pf[P_WIND_GRAD + 2] * hdot
        cx = cx - (n11 * dwn + n12 * dwe + n13 * dwd)
        cy = cy - (n21 * dwn + n22 * dwe + n23 * dwd)
        cz = cz - (n31 * dwn + n32 * dwe + n33 * dwd)
    # alpha_dot = ga . va_dot,  beta_dot = gb . va_dot
    if uw2.real > 0.0:
        gax = -wa / uw2
        gaz = ua / uw2
        den_b = vt2 * vuw
        gbx_ = -va * ua / den_b
        gby_ = (vt2 - va * va) / den_b
        gbz_ = -va * wa / den_b
    else:  # at rest in the air: no alpha_dot / beta_dot coupling
        gax = zero
        gaz = zero
        gbx_ = zero
        gby_ = zero
        gbz_ = zero
    # (I - G M) z = G c, with M = [F_a F_b] / m
    m11 = 1.0 - (gax * fxa + gaz * fza) / mass
    m12 = -(gax * fxb + gaz * fzb) / mass
    m21 = -(gbx_ * fxa + gby_ * fya + gbz_ * fza) / mass
    m22 = 1.0 - (gbx_ * fxb + gby_ * fyb + gbz_ * fzb) / mass
    r1 = gax * cx + gaz * cz
    r2 = gbx_ * cx + gby_ * cy + gbz_ * cz
    det = m11 * m22 - m12 * m21
    adot = (r1 * m22 - m12 * r2) / det
    bdot = (m11 * r2 - m21 * r1) / det

    fx = fx0 + fxa * adot + fxb * bdot + tx
    fy = fy0 + fya * adot + fyb * bdot + ty
    fz = fz0 + fza * adot + fzb * bdot + tz
    ml = l0 + la * adot + lb * bdot + tl
    mm = m0 + ma * adot + mb * bdot + tm
    mn = n0 + na * adot + nb * bdot + tn

    xdot[X_VEL] = fx / mass + gbx - (qc * w_b - rc * v_b)
    xdot[X_VEL + 1] = fy / mass + gby - (rc * u_b - pc * w_b)
    xdot[X_VEL + 2] = fz / mass + gbz - (pc * v_b - qc * u_b)

    # --- rotational dynamics: J w_dot = M - w x J w
    hx = pf[P_J] * p + pf[P_J + 1] * q + pf[P_J + 2] * r
    hy = pf[P_J + 3] * p + pf[P_J + 4] * q + pf[P_J + 5] * r
    hz = pf[P_J + 6] * p + pf[P_J + 7] * q + pf[P_J + 8] * r
    rx = ml - (q * hz - r * hy)
    ry = mm - (r * hx - p * hz)
    rz = mn - (p * hy - q * hx)
    xdot[X_RATE] = pf[P_JINV] * rx + pf[P_JINV + 1] * ry + pf[P_JINV + 2] * rz
    xdot[X_RATE + 1] = pf[P_JINV + 3] * rx + pf[P_JINV + 4] * ry + pf[P_JINV + 5] * rz
    xdot[X_RATE + 2] = pf[P_JINV + 6] * rx + pf[P_JINV + 7] * ry + pf[P_JINV + 8] * rz

    # --- attitude kinematics (body relative to the integration frame)
    xdot[X_QUAT] = 0.5 * (-pk * q1 - qk * q2 - rk * q3)
    xdot[X_QUAT + 1] = 0.5 * (pk * q0 + rk * q2 - qk * q3)
    xdot[X_QUAT + 2] = 0.5 * (qk * q0 - rk * q1 + pk * q3)
    xdot[X_QUAT + 3] = 0.5 * (rk * q0 + qk * q1 - pk * q2)

    # --- position: NED over the flat Earth, ECEF on a planet
    if planet == 0.0:
        xdot[X_POS] = vn
        xdot[X_POS + 1] = ve
        xdot[X_POS + 2] = vd
    else:
        xdot[X_POS] = c11 * u_b + c21 * v_b + c31 * w_b
        xdot[X_POS + 1] = c12 * u_b + c22 * v_b + c32 * w_b
        xdot[X_POS + 2] = c13 * u_b + c23 * v_b + c33 * w_b

    # --- actuators
    actuator_rates(x, u, act, xdot)
    # --- engines
    for e in range(eng.shape[0]):
        if eng[e, E_TAU] > 0.0:
            si = int(eng[e, E_STATE])
            cmd = y[NY_BASE + int(eng[e, E_CTRL])]
            xdot[si] = (cmd - x[si]) / eng[e, E_TAU]

    # --- remaining outputs; in an inner RK stage (full == 0) only what a derivative reads: these
    # atan2s are a tenth of a closed-loop step's instructions (tools/bench_instructions.py)
    if full != 0.0 or pf[P_NEED_ANGLES] != 0.0:
        y[Y_PHI] = _atan2(n23, n33)
        y[Y_THETA] = -asin_clamped(n13)
        y[Y_PSI] = _atan2(n12, n11)
        vg2h = vn * vn + ve * ve
        y[Y_GAMMA] = _atan2(-vd, np.sqrt(vg2h))
        y[Y_VG] = np.sqrt(vg2h + vd * vd)
        y[Y_CHI] = _atan2(ve, vn)
    if full != 0.0:
        y[Y_LAT] = _atan2(slat, clat)
        y[Y_LON] = _atan2(slon, clon)
        y[Y_VN] = vn
        y[Y_VE] = ve
        y[Y_VD] = vd
        y[Y_GLOC] = gmag
        y[Y_TEMP] = temp
        y[Y_PRES] = pres
        y[Y_PE] = pk
        y[Y_QE] = qk
        y[Y_RE] = rk
    y[Y_ADOT] = adot
    y[Y_BDOT] = bdot
    y[Y_AX] = fx / mass
    y[Y_AY] = fy / mass
    y[Y_AZ] = fz / mass
    y[Y_NZ] = -fz / mass / pf[P_G0]
    y[Y_FX] = fx
    y[Y_FY] = fy
    y[Y_FZ] = fz
    y[Y_L] = ml
    y[Y_M] = mm
    y[Y_N] = mn
    y[Y_THRUST] = thrust
    for j in range(6):
        y[Y_C + j] = cw[j] + cw[6 + j] * adot * sa_ + cw[12 + j] * bdot * sb_

    # --- sensors (first-order transducers on outputs)
    ns = sen.shape[0]
    for s in range(ns):
        sig = y[int(sen[s, S_SIGNAL])]
        if sen[s, S_TAU] > 0.0:
            si = int(sen[s, S_STATE])
            xdot[si] = (sig - x[si]) / sen[s, S_TAU]
            y[NY_BASE + nc + s] = x[si]
        else:
            y[NY_BASE + nc + s] = sig

