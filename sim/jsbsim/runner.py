"""The closed-loop runner on a JSBSim plant: :func:`fly_jsbsim`.

:func:`fly_jsbsim` is :func:`flightsim.closedloop.flight.fly` with JSBSim integrating the
aircraft: the same arguments (trim point, autopilot, command profiles,
duration, step, measurement noise, linear prediction) and the same
:class:`~flightsim.closedloop.records.Flight` record with the same signal names (a
:class:`~flightsim.core.simulate.FlightLog` in the layout of the plant's signal table), so
metrics, recordings and scripts read both plants alike.

How the loop runs (and what differs from flightsim's runner)
-------------------------------------------------------------
Every JSBSim frame (``dt``) the loop reads a fixed list of properties through
cached property nodes (``get_property_manager().get_node(...)``; a write by name
costs about ten times more) and checks the envelope; every control period it
measures, calls the autopilot and writes the effector commands through cached
nodes. JSBSim integrates a frame with the derivatives computed at the end of the
frame before, so a command written after the frame that ends at t_k acts from
t_{k+1}: **each command acts one JSBSim frame later** than in
:func:`flightsim.closedloop.flight.fly`, where it acts at once. This is JSBSim's (the
cross-check writes its open-loop commands one frame early for this reason; a
closed loop cannot know them early). Keep ``dt`` small: the difference to our
runner is of the order of that delay (first order in ``dt``; with the same delay
given to our runner, an exported X-15 or F-86 flight agrees with ours to about
1e-4 of its excursion, Adams-Bashforth 4 against RK4). The log's ``U`` rows are
the inputs in force over each frame (the delayed ones); ``controller_output``
holds what the autopilot returned. At the last row a control without an actuator
shows the command written for the frame after the end.

JSBSim runs on its highest-order integrators by default (Adams-Bashforth 4 for
all four, :data:`flightsim.jsbsim.session.HIGH_ORDER`) at a default step of at most
:data:`~flightsim.jsbsim.plant.DT_MAX_DEFAULT`. Sensor readings are computed here
from the sampled signal, exactly for a signal linear over each frame.

Usage::

    from flightsim.jsbsim.runner import fly_jsbsim
    from flightsim.jsbsim.stock_x15 import stock_x15_plant
    from flightsim.jsbsim.stock_trim import trim_stock_x15
    flight = fly_jsbsim(params, tp, autopilot, {"phi": Step(0.0175, 1.0)}, 30.0, 1 / 400)
    x15 = stock_x15_plant(1 / 400)
    flight = fly_jsbsim(x15, trim_stock_x15(x15), autopilot, {"beta": Step(0.0175, 1.0)}, 30.0,
                        signals={"p": "p_s", "r": "r_s"})
"""

from __future__ import annotations

import collections
import dataclasses
import math
from collections.abc import Callable, Mapping

import numpy as np
from flightsim.autopilots.base import Autopilot
from flightsim.closedloop.prediction import predict_linear
from flightsim.closedloop.preflight import (
    FlightError,
    check_autopilot_call,
    setup_flight,
    steps_per_frame,
    trim_vectors,
)
from flightsim.closedloop.profiles import Profile
from flightsim.closedloop.records import Flight, stop_reason
from flightsim.core import dynamics as dyn
from flightsim.core.aircraft import Aircraft
from flightsim.core.integrate import ST_CONTROLLER, STATUS
from flightsim.core.params import Params, build
from flightsim.core.simulate import FlightLog
from flightsim.core.units import wrap_angle
from flightsim.jsbsim.plant import DT_MAX_DEFAULT, JSBSimPlant, JSBSimPlantError, check_dt, exported_plant
from flightsim.jsbsim.session import HIGH_ORDER, planet_radius_for

_CACHE: dict[tuple, JSBSimPlant] = {}


def _plant_for(aircraft, trim_point, duration: float, dt: float, integrators) -> JSBSimPlant:
    """An exported plant for a flight (cached per aircraft, step, integrators, planet, gravity)."""
    params = aircraft if isinstance(aircraft, Params) else build(aircraft)
    x0, _ = trim_vectors(params, trim_point)
    speed = float(np.linalg.norm(x0[3:6]))
    radius = planet_radius_for(speed, duration)
    h = -float(x0[2])
    key = (id(params.aircraft), dt, tuple(integrators), radius, h)
    plant = _CACHE.get(key)
    if plant is None or plant.params.aircraft is not params.aircraft:
        if len(_CACHE) >= 8:
            _CACHE.pop(next(iter(_CACHE))).close()
        plant = exported_plant(params, dt, integrators=integrators, planet_radius_ft=radius, g_altitude_ft=h)
        _CACHE[key] = plant
    return plant


def fly_jsbsim(
    plant: JSBSimPlant | Aircraft | Params,
    trim_point,
    autopilot: Autopilot,
    commands: Mapping[str, Profile | float] | None = None,
    duration: float = 10.0,
    dt: float | None = None,
    *,
    linear=None,
    signals: Mapping[str, str] | None = None,
    path: str = "auto",
    noise: Mapping[str, float] | None = None,
    bias: Mapping[str, float] | None = None,
    sensor_errors: bool = True,
    seed: int | np.random.Generator | None = 0,
    t0: float = 0.0,
    integrators: tuple[int, int, int, int] = HIGH_ORDER,
    output_delay_steps: int = 0,
) -> Flight:
    """Fly an autopilot on a JSBSim aircraft, as :func:`flightsim.closedloop.flight.fly` flies ours.

    Parameters
    ----------
    plant : JSBSimPlant, Aircraft or Params
        A plant, or a flightsim aircraft to export (onto a flat planet sized for the
        flight, with standard gravity at the trim altitude; cached per aircraft and step).
    trim_point : TrimPoint, (state, controls) or StockTrim
        A flightsim trim point for an exported aircraft; a :class:`StockTrim` of the plant
        for JSBSim's X15.
    autopilot : Autopilot
        Called from Python every control period (JSBSim has no compiled path here).
    commands : dict of str to Profile or float, optional
        Perturbations about trim, as in :func:`~flightsim.closedloop.flight.fly`.
    duration : float
        s.
    dt : float, optional
        JSBSim's step, s: a whole fraction of the control period. Default: the control
        period in steps of at most :data:`DT_MAX_DEFAULT` (a plant's own step when a
        plant is given; a different one is refused).
    linear : LinearModel or control.StateSpace, optional
        A linear plant for the linear prediction (:func:`flightsim.closedloop.prediction.predict_linear`).
    signals : dict of str to str, optional
        Autopilot name -> signal, as in :func:`~flightsim.closedloop.flight.fly` (``{"p": "p_s"}``).
    path : {"auto", "python"}
        Accepted for the same call as :func:`~flightsim.closedloop.flight.fly`; ``"compiled"`` is refused.
    noise, bias : dict of str to float, optional
    sensor_errors : bool
    seed : int, numpy.random.Generator or None
        As in :func:`~flightsim.closedloop.flight.fly`: the same draws, so both plants see the same noise.
    t0 : float
        Start time, s.
    integrators : tuple of 4 int
        JSBSim's integrators when an aircraft is exported here.
    output_delay_steps : int
        A computation delay: the law's outputs reach JSBSim this many JSBSim steps after their
        frame starts (on top of JSBSim's own step; a fraction of a control period when it is
        not a multiple of the steps per period). The linear prediction does not have it.

    Returns
    -------
    Flight
        Its ``meta["plant"]`` is ``"jsbsim"`` (with the plant's description and the
        command delay: one step, plus ``output_delay_steps``).

    Raises
    ------
    FlightError
        As :func:`~flightsim.closedloop.flight.fly` (names, step, ...); :class:`JSBSimPlantError`
        for what only the JSBSim plant refuses.
    """
    check_autopilot_call(autopilot, duration)
    if isinstance(output_delay_steps, bool) or not isinstance(output_delay_steps, int | np.integer) \
            or output_delay_steps < 0:
        raise JSBSimPlantError(f"output_delay_steps: expected a whole number of steps >= 0, got "
                               f"{output_delay_steps!r}")
    if path not in ("auto", "python"):
        raise JSBSimPlantError(f"path: the JSBSim plant runs the autopilot from Python ('auto' or "
                               f"'python'), got {path!r}")
    period = autopilot.dt
    if isinstance(plant, JSBSimPlant):
        if dt is not None and not math.isclose(dt, plant.dt, rel_tol=1e-12):
            raise JSBSimPlantError(f"dt: this plant was loaded at {plant.dt:g} s (JSBSim sets its step "
                                   f"before loading); got {dt:g}")
        dt = plant.dt
    elif dt is None:
        dt = period / math.ceil(period / DT_MAX_DEFAULT - 1e-9)
    check_dt(dt)
    spf = steps_per_frame(autopilot, dt)
    if not isinstance(plant, JSBSimPlant):
        if not isinstance(plant, Aircraft | Params):
            raise FlightError(f"plant: expected a JSBSimPlant, an Aircraft or Params, got "
                              f"{type(plant).__name__}")
        plant = _plant_for(plant, trim_point, duration, dt, integrators)
    params = plant.params

    x_start, u0, cmd_trim = plant.start(trim_point)
    sensors = list(params.aircraft.sensors.values())
    row0 = plant.read()
    s0 = np.array([_sensor_start(plant, s, row0, x_start) for s in sensors])
    X0, Y0 = plant.convert(np.array([row0]), s0.reshape(1, -1))
    z0 = np.concatenate([Y0[0], X0[0], [_ps(Y0[0], "p_s"), _ps(Y0[0], "r_s")]])
    su = setup_flight(params, autopilot, trim_point, z0, u0, commands, signals, duration, dt, spf, t0,
                      noise, bias, sensor_errors, seed)
    sig, midx, eidx, R, NZ, n = su.sig, list(su.midx), list(su.eidx), su.R, su.NZ, su.n
    mtrim, mwrap = su.mtrim, list(su.mwrap)
    lin = None
    if linear is not None:
        lin = predict_linear(linear, autopilot, su.op, R, NZ, dt, spf, n, t0)

    readers = [plant.signal_reader(sig[m]) for m in autopilot.measurements]
    autopilot.reset(su.op)
    raw, U, E, M, S, status = _loop(plant, autopilot, params, n, spf, dt, t0, u0, cmd_trim, eidx, readers,
                                    midx, mtrim, mwrap, R, NZ, row0, s0, sensors, int(output_delay_steps))
    rows = raw.shape[0]
    X, Y = plant.convert(raw, S)
    t = t0 + dt * np.arange(rows)
    reason = stop_reason(params, status, float(t[-1]), Y[rows - 1], plant.params_env, E[rows - 1],
                          autopilot.effectors)
    meta = {"aircraft": params.aircraft.name, "dt": dt, "integrator": "jsbsim", "duration": duration,
            "planet": "jsbsim-flat" if plant.flat_radius_ft else "jsbsim-wgs84", "plant": "jsbsim"}
    log = FlightLog(t=t, X=X, Y=Y, U=U, params=params, status=STATUS[status], meta=dict(meta))
    if lin is not None and rows < n + 1:
        lin = dataclasses.replace(lin, t=lin.t[:rows], Y=lin.Y[:rows], X=lin.X[:rows], U=lin.U[:rows])
    meta.update(su.meta(autopilot, seed, spf, "python", getattr(autopilot, "method", "python")))
    meta.update({"jsbsim": plant.to_dict(), "command_delay_s": dt * (1 + int(output_delay_steps))})
    return su.flight(autopilot, log, spf, M, E, lin, reason, meta)


def _ps(y: np.ndarray, name: str) -> float:
    a, p, r = y[dyn.Y_ALPHA], y[dyn.Y_P], y[dyn.Y_R]
    return p * math.cos(a) + r * math.sin(a) if name == "p_s" else r * math.cos(a) - p * math.sin(a)


def _sensor_signal(plant: JSBSimPlant, sensor) -> Callable:
    reader = plant.signal_reader(sensor.signal)
    if reader is None:
        raise JSBSimPlantError(f"sensor {sensor.name}: its signal {sensor.signal!r} is not read from "
                               "JSBSim by this plant")
    return reader


def _sensor_start(plant: JSBSimPlant, sensor, row0, x_start) -> float:
    """A sensor's state at the start: the trim point's, else in equilibrium with its signal."""
    if x_start is not None and sensor.time_constant > 0:
        return float(x_start[plant.params.state_index(f"sens_{sensor.name}")])
    return float(_sensor_signal(plant, sensor)(row0, None))


def _loop(plant, autopilot, params, n, spf, dt, t0, u0, cmd_trim, eidx, readers, midx, mtrim, mwrap,
          R, NZ, row0, s0, sensors, delay=0):
    """The frame loop: read, check, (measure, update), write what is due, run.

    Returns raw rows, the inputs in force (U), controller outputs (E) and measurements (M)
    per row, the sensor states per row and the stop status. The outputs of the frame that
    starts at step k are written before step k + ``delay`` runs and act from the row after
    it (JSBSim's one-frame delay): U is built from the frames after the loop, so the loop
    itself does per step only what JSBSim needs.
    """
    ne, nm = len(eidx), len(readers)
    names = params.input_names
    setters = plant.command_setters()
    chans = [plant.channels[names[i]] for i in eidx]
    eset = [setters[names[i]] for i in eidx]
    ebase = [cmd_trim[ch.command] for ch in chans]
    egain = [ch.gain for ch in chans]
    # the trim command on every channel (the autopilot's perturbations go on top of these)
    for name in names:
        ch = plant.channels[name]
        setters[name](cmd_trim[ch.command])
        for o in ch.others:
            plant.fdm[o] = cmd_trim.get(o, 0.0)
    slow = [j for j, r in enumerate(readers) if r is None]
    ns = len(sensors)
    sens_sig = [_sensor_signal(plant, s) for s in sensors]
    sens_coef = []
    for s in sensors:
        if s.time_constant > 0:
            a = math.exp(-dt / s.time_constant)
            k = s.time_constant / dt * (1.0 - a)
            sens_coef.append((a, 1.0 - k, k - a))
        else:
            sens_coef.append((0.0, 1.0, 0.0))
    env = plant.params_env
    c = plant.col
    ia, ib, iv, ih = c["alpha"], c["beta"], c["V"], c["h"]
    a_lo, a_hi, b_max, v_lo, v_hi, h_lo, h_hi = (float(v) for v in env)
    run = plant.fdm.run
    read = plant.read
    raw = [row0]
    S = np.empty((n + 1, ns))
    s = np.array(s0, dtype=float).reshape(ns)
    S[0] = s
    n_frames = NZ.shape[0]
    Ef = np.zeros((n_frames, ne))
    Mf = np.zeros((n_frames, nm))
    sig_prev = [sg(row0, s) for sg in sens_sig]
    m = np.zeros(nm)
    pending = collections.deque()  # (step at which it is written, the outputs), oldest first
    status = 0
    k = 0
    f = 0
    isfinite = math.isfinite
    while k < n:
        if k % spf == 0:
            row = raw[k]
            for j, rd in enumerate(readers):
                if rd is not None:
                    m[j] = rd(row, s)
            if slow:
                Xs, Ys = plant.convert(np.array([row]), s.reshape(1, -1))
                z = np.concatenate([Ys[0], Xs[0], [_ps(Ys[0], "p_s"), _ps(Ys[0], "r_s")]])
                for j in slow:
                    m[j] = z[midx[j]]
            mm = m - mtrim
            for j in range(nm):
                if mwrap[j]:
                    mm[j] = wrap_angle(mm[j])
            mm += NZ[f]
            Mf[f] = mm
            e = np.asarray(autopilot.update(t0 + k * dt, mm.copy(), R[f].copy()), dtype=np.float64)
            if e.shape != (ne,):
                raise FlightError(f"{autopilot.name}.update returned shape {e.shape}; expected ({ne},) "
                                  f"for effectors {autopilot.effectors}")
            Ef[f] = e
            f += 1
            el = e.tolist()
            if not all(isfinite(v) for v in el):
                status = ST_CONTROLLER
                break
            pending.append((k + delay, el))
        while pending and pending[0][0] <= k:
            el = pending.popleft()[1]
            for i in range(ne):
                eset[i](ebase[i] + egain[i] * el[i])
        run()
        row = read()
        raw.append(row)
        k += 1
        if ns:
            for j, sg in enumerate(sens_sig):
                sv = sg(row, s)
                a, b0, b1 = sens_coef[j]
                s[j] = a * s[j] + b0 * sv + b1 * sig_prev[j]
                sig_prev[j] = sv
            S[k] = s
        V, al, be, hh = row[iv], row[ia], row[ib], row[ih]
        if not (isfinite(V) and isfinite(al) and isfinite(be) and isfinite(hh)):
            status = 1
        elif al < a_lo:
            status = 2
        elif al > a_hi:
            status = 3
        elif abs(be) > b_max:
            status = 4
        elif V < v_lo:
            status = 5
        elif V > v_hi:
            status = 6
        elif hh < h_lo:
            status = 7
        elif hh > h_hi:
            status = 8
        if status:
            break
    rows = len(raw)
    # per row: the frame in force (measurements, outputs) and the input in force (one row later)
    kk = np.arange(rows)
    fr = np.minimum(kk // spf, max(f - 1, 0))
    E, M = Ef[fr], Mf[fr]
    U = np.tile(np.asarray(u0, dtype=float), (rows, 1))
    Uf = np.tile(np.asarray(u0, dtype=float), (max(f, 1), 1))
    Uf[:f, eidx] += Ef[:f]
    if rows > 1:  # the row after step j has the frame last written at or before j (none: the trim)
        fu = (kk[1:] - 1 - delay) // spf
        U[1:] = np.where((fu >= 0)[:, None], Uf[np.clip(fu, 0, max(f - 1, 0))], U[1:])
    if status != ST_CONTROLLER and rows > 1:  # the last row: the state reached, under the last inputs
        U[rows - 1], E[rows - 1], M[rows - 1] = U[rows - 2], E[rows - 2], M[rows - 2]
    return np.array(raw), U, E, M, S[:rows], status
