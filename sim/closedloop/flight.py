"""The closed-loop runner: an autopilot flies the nonlinear aircraft, and its linear model.

:func:`fly` integrates the nonlinear aircraft (RK4 at the simulation step, with
its actuator, engine and sensor dynamics and limits) while an autopilot
(:class:`flightsim.autopilots.base.Autopilot`) runs at its own rate with a
zero-order hold. At each control frame the runner reads the autopilot's
measurements (aircraft outputs, sensor readings or states, plus optional noise
and bias from a seeded generator), subtracts their trim values, samples the
command profiles, calls the controller, and holds ``trim + output`` on the
effectors until the next frame.

Two paths run the controller:

* ``"compiled"``: a linear controller (one whose ``discrete_law()`` gives a
  :class:`~flightsim.autopilots.base.DiscreteLaw`, as every design of the library
  does) runs inside the compiled loop: no Python call per control frame.
* ``"python"``: any plugin; the compiled loop runs one control period at a time
  and the plugin's ``update`` is called between periods.

Both make the same arithmetic on the same numbers, so the same linear controller
flies the same flight on either path (to round-off of its matrix products).

With a linear plant (a :class:`flightsim.analysis.linearize.LinearModel` or a named
python-control state space whose inputs are effectors and whose outputs or
states include the measurements), the same autopilot also flies the linear model,
sampled exactly (zero-order hold at the simulation step), with the same commands
and measurement errors: the linear prediction beside the nonlinear flight.

The parts it flies with live beside it: :mod:`~flightsim.closedloop.kernels` (compiled),
:mod:`~flightsim.closedloop.preflight` (set-up), :mod:`~flightsim.closedloop.prediction` (the linear
prediction) and :mod:`~flightsim.closedloop.records` (:class:`Flight`).

A flight that diverges (non-finite numbers, or the aircraft leaving its
envelope, or a non-finite controller output) stops with the reason and keeps
its log up to that point.
"""


from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import numpy as np
from flightsim.autopilots.base import Autopilot, DiscreteLaw
from flightsim.closedloop.kernels import Law, Record, Scratch, Sensing, closed_loop, held_segment, measure
from flightsim.closedloop.prediction import predict_linear
from flightsim.closedloop.preflight import (
    FlightError,
    check_autopilot_call,
    setup_flight,
    signal_values,
    steps_per_frame,
    trim_vectors,
)
from flightsim.closedloop.profiles import Profile
from flightsim.closedloop.records import Flight, LinearPrediction, stop_reason
from flightsim.core.aircraft import Aircraft
from flightsim.core.integrate import ST_COMPLETED, ST_CONTROLLER, STATUS, check, envelope_vector, make_work
from flightsim.core.params import Params, build, evaluate
from flightsim.core.simulate import FlightInterrupted, FlightLog
from flightsim.jit import typed
from flightsim.output_checks import check_log_size

#: the largest default simulation step, s
DT_MAX_DEFAULT = 0.005


#: steps of one compiled segment when nothing streams (about 0.1 s of work: how soon Ctrl-C lands)
INTERRUPT_STEPS = 4096


# ------------------------------------------------------------------------------ the runner
def fly(
    aircraft: Aircraft | Params,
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
    on_chunk: Callable[[Flight, int, int], None] | None = None,
    chunk_s: float = 1.0,
) -> Flight:
    """Fly an autopilot on the nonlinear aircraft (and on its linear model).

    Parameters
    ----------
    aircraft : Aircraft or Params
    trim_point : TrimPoint or (state, controls)
        Where the flight starts and what the perturbations are about
        (see :func:`~flightsim.closedloop.preflight.trim_vectors`).
    autopilot : Autopilot
        Reset before the flight (and before the linear prediction).
    commands : dict of str to Profile or float, optional
        A profile per commanded signal, perturbation about trim in internal units
        (rad, ft/s); a signal without one is held at trim. Sampled at each control
        frame.
    duration : float
        s.
    dt : float, optional
        Simulation (RK4) step, s; the control period must be a whole number of
        steps. Default: the control period divided into steps of at most
        :data:`DT_MAX_DEFAULT`.
    linear : LinearModel or control.StateSpace, optional
        A linear plant for the linear prediction
        (see :func:`~flightsim.closedloop.prediction.predict_linear`).
    signals : dict of str to str, optional
        Which runner signal an autopilot name means where they differ, e.g.
        ``{"p": "p_s", "r": "r_s"}`` for a design in stability-axis rates, or
        ``{"V": "airspeed"}`` to read a transducer.
    path : {"auto", "compiled", "python"}
        ``"auto"``: compiled when the autopilot has a discrete linear law.
    noise, bias : dict of str to float, optional
        Measurement noise standard deviation and bias by measurement name
        (internal units); they override a sensor's own ``noise_std`` and ``bias``.
    sensor_errors : bool
        Apply the noise and bias the aircraft file gives its sensors.
    seed : int, numpy.random.Generator or None
        Noise generator (drawn once per control frame and measurement before the
        flight, so both paths and the linear prediction see the same numbers).
    t0 : float
        Start time, s.
    on_chunk : callable, optional
        ``on_chunk(flight, k0, k1)`` after every ``chunk_s`` of simulated time and at
        the end: ``flight`` is the flight so far (a :class:`Flight` over rows ``0 .. k1-1``,
        views of the arrays being filled, the linear prediction cut to the same rows)
        and rows ``k0 .. k1-1`` are new. A recorder streams them (to a viewer, or to a
        file from a thread of its own, :mod:`flightsim.recording.streaming`: the compiled segments
        run without the GIL). The last call has the flight :func:`fly` returns. An
        exception from it stops the flight and propagates.
    chunk_s : float
        Simulated time between ``on_chunk`` calls, s (whole control periods, at least one).

    Returns
    -------
    Flight

    Raises
    ------
    FlightError
        Names that do not resolve, a step that does not divide the control
        period, a compiled path for a controller with no linear law, ...
    """
    params = aircraft if isinstance(aircraft, Params) else build(aircraft)
    check_autopilot_call(autopilot, duration)
    period = autopilot.dt
    if dt is None:
        dt = period / math.ceil(period / DT_MAX_DEFAULT - 1e-9)
    if not (isinstance(dt, int | float) and math.isfinite(dt) and dt > 0):
        raise FlightError(f"dt: expected a positive step in s, got {dt!r}")
    spf = steps_per_frame(autopilot, dt)
    if path not in ("auto", "compiled", "python"):
        raise FlightError(f"path: expected 'auto', 'compiled' or 'python', got {path!r}")
    law = autopilot.discrete_law()
    if law is not None and not isinstance(law, DiscreteLaw):
        raise FlightError(f"{autopilot.name}: discrete_law() returned {type(law).__name__}, "
                          "expected a DiscreteLaw or None")
    if path == "auto":
        path = "compiled" if law is not None else "python"
    if path == "compiled":
        if law is None:
            raise FlightError(f"path 'compiled': {autopilot.name} has no discrete linear law; "
                              "use path 'python'")
        if not math.isclose(law.dt, period, rel_tol=1e-9):
            raise FlightError(f"{autopilot.name}: its law's period {law.dt} s differs from its "
                              f"rate's {period} s")

    steps = round(duration / dt)
    if steps < 1:
        raise FlightError(f"dt: expected a step no longer than the duration ({duration:g} s), got {dt:g} s")
    check_log_size(steps + 1, params.nx + params.ny + params.nu + 2 * len(autopilot.measurements)
                   + len(autopilot.effectors) + 2 * len(autopilot.commands),
                   f"duration {duration:g} s at dt {dt:g} s", FlightError)
    x0, u0 = trim_vectors(params, trim_point)
    _, y0 = evaluate(t0, x0, u0, params)
    su = setup_flight(params, autopilot, trim_point, signal_values(params, x0, y0), u0, commands,
                      signals, duration, dt, spf, t0, noise, bias, sensor_errors, seed)
    eidx, midx, mtrim, mwrap, R, NZ, n = su.eidx, su.midx, su.mtrim, su.mwrap, su.R, su.NZ, su.n

    lin = None
    if linear is not None:
        lin = predict_linear(linear, autopilot, su.op, R, NZ, dt, spf, n, t0)

    env = envelope_vector(params.aircraft.envelope)
    nx, ny, nu = params.nx, params.ny, params.nu
    nm, ne, nr = len(autopilot.measurements), len(autopilot.effectors), len(autopilot.commands)
    X = np.empty((n + 1, nx))
    Y = np.empty((n + 1, ny))
    U = np.empty((n + 1, nu))
    E = np.zeros((n + 1, ne))
    M = np.zeros((n + 1, nm))
    X[0] = x0
    work = make_work(nx, ny)
    xd_s = np.empty(nx)
    y_s = np.empty(ny)
    m = np.empty(nm)
    if on_chunk is not None and not (isinstance(chunk_s, int | float) and math.isfinite(chunk_s)
                                     and chunk_s > 0):
        raise FlightError(f"chunk_s: expected a positive time in s, got {chunk_s!r}")
    # steps between on_chunk calls: whole control frames (the compiled loop resumes at a frame);
    # without on_chunk, segments of about INTERRUPT_STEPS, so that Ctrl-C lands within one
    seg = (spf * max(1, INTERRUPT_STEPS // spf) if on_chunk is None
           else spf * max(1, int(round(chunk_s / (spf * dt)))))
    meta = {"aircraft": params.aircraft.name, "dt": dt, "integrator": "rk4", "duration": duration,
            "planet": params.env.planet}
    meta_fly = su.meta(autopilot, seed, spf, path, getattr(law, "method", None) if law is not None
                       else getattr(autopilot, "method", "python"))

    def record(rows: int, status: int) -> Flight:
        """The flight over rows 0 .. rows-1 (views), with the status it stopped with."""
        t = t0 + dt * np.arange(rows)
        reason = stop_reason(params, status, float(t[-1]), Y[rows - 1], env, E[rows - 1],
                              autopilot.effectors)
        log = FlightLog(t=t, X=X[:rows], Y=Y[:rows], U=U[:rows], params=params, status=STATUS[status],
                        meta=dict(meta))
        li = lin
        if lin is not None and rows < n + 1:
            li = LinearPrediction(t=lin.t[:rows], outputs=lin.outputs, states=lin.states,
                                  inputs=lin.inputs, Y=lin.Y[:rows], X=lin.X[:rows], U=lin.U[:rows],
                                  method=lin.method)
        return su.flight(autopilot, log, spf, M[:rows], E[:rows], li, reason, {**meta, **meta_fly})

    done = [0]

    def segment_done(rows: int) -> None:
        if on_chunk is not None and rows > done[0]:
            on_chunk(record(rows, 0), done[0], rows)
            done[0] = rows

    autopilot.reset(su.op)
    reached = [0]  # steps flown (for the time an interruption reports)
    try:
        if path == "compiled":
            xc = np.zeros(law.nstates)
            scr = Scratch(work, np.empty(nr + nm), np.empty(ne), m, np.empty(law.nstates), xd_s, y_s)
            rec = Record(X, Y, U, E, M)
            law_k = Law(law.A, law.B, law.C, law.D)
            sensing = Sensing(midx, mtrim, mwrap)
            k = 0
            while True:
                k1 = min(k + seg, n)
                rows, status = closed_loop(t0, dt, spf, k, k1, params.arrays, env, law_k, xc, u0, eidx,
                                            sensing, R, NZ, rec, scr)
                reached[0] = rows - 1
                if status != ST_COMPLETED or k1 >= n:
                    break
                segment_done(rows)
                k = k1
        else:
            rows, status = _python_loop(params, autopilot, t0, dt, spf, n, env, u0, eidx, midx, mtrim,
                                        mwrap, R, NZ, X, Y, U, E, M, work, m, xd_s, y_s,
                                        seg if on_chunk is not None else 0, segment_done, reached)
    except FlightInterrupted:
        raise
    except KeyboardInterrupt:
        raise FlightInterrupted(t0 + dt * reached[0]) from None
    flight = record(rows, status)
    if on_chunk is not None:
        on_chunk(flight, done[0], rows)
    return flight


def _python_loop(params, autopilot, t0, dt, spf, n, env, u0, eidx, midx, mtrim, mwrap, R, NZ, X, Y,
                 U, E, M, work, m, xd_s, y_s, seg: int = 0,
                 segment_done: Callable[[int], None] | None = None,
                 reached: list[int] | None = None) -> tuple[int, int]:
    """The Python-plugin path: the compiled loop one control period at a time.

    With ``seg`` > 0, ``segment_done(rows)`` is called after every ``seg`` steps.
    """
    model = params.arrays
    sensing = Sensing(midx, mtrim, mwrap)
    segment = None  # held_segment compiled for this flight's argument types (it is called every frame)
    ne = eidx.size
    u = u0.copy()
    measure(t0, X[0], u, model, xd_s, y_s, work[6], sensing, NZ[0], m)
    k = 0
    f = 0
    while k < n:
        e = np.asarray(autopilot.update(t0 + k * dt, m.copy(), R[f].copy()), dtype=np.float64)
        if e.shape != (ne,):
            raise FlightError(f"{autopilot.name}.update returned shape {e.shape}; expected ({ne},) "
                              f"for effectors {autopilot.effectors}")
        steps = min(spf, n - k)
        M[k:k + steps] = m
        E[k:k + steps] = e
        if not np.all(np.isfinite(e)):
            U[k] = u
            Y[k] = y_s
            return k + 1, ST_CONTROLLER
        u = u0.copy()
        u[eidx] += e
        f += 1
        noise_next = NZ[min(f, NZ.shape[0] - 1)]
        args = (t0, dt, k, steps, u, model, env, X, Y, U, work, sensing, noise_next, m, xd_s, y_s)
        if segment is None:
            segment = typed(held_segment, *args)
        rows, st = segment(*args)
        if st != ST_COMPLETED:
            return rows, st
        k += steps
        if reached is not None:
            reached[0] = k
        if seg and k % seg == 0 and k < n and segment_done is not None:
            segment_done(k)
    # the final row: outputs at the last state under the last inputs (what held_segment just evaluated)
    U[n] = U[n - 1]
    E[n] = E[n - 1]
    M[n] = M[n - 1]
    Y[n] = y_s
    return n + 1, check(X[n], Y[n], env)
