"""One campaign sample: the dispersed aircraft, its random inputs, its flights and metrics.

:func:`prepare` resolves a :class:`~flightsim.scenario.campaign.CampaignCase` once (names to
indices, command tables, references; all plain arrays, pickled to the workers).
:func:`fly_sample` draws sample ``k`` of a seed (:meth:`Dispersions.sample`), applies it to
copies of the nominal arrays (:func:`apply`), flies every leg with the compiled
:func:`flightsim.campaign.kernel.fly_leg` and returns the row of ``samples.parquet``.
The same (case, dispersions, seed, k) gives the same bits wherever and with whatever else it
is flown: nothing in a sample depends on another.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from flightsim.campaign import turbulence as tb
from flightsim.campaign.dispersions import Dispersions, delay_seconds, is_jsbsim, sensor_draw
from flightsim.campaign.kernel import N_STATS, ST_FINAL, ST_PEAK, ST_SUMSQ, ST_UPEAK, Delays, Monitor, fly_leg
from flightsim.closedloop.kernels import Law, Sensing
from flightsim.closedloop.preflight import (
    setup_flight,
    signal_index,
    signal_values,
    steps_per_frame,
    trim_vectors,
)
from flightsim.closedloop.records import stop_reason as runner_stop_reason
from flightsim.core import dynamics as dyn
from flightsim.core.dynamics import Model
from flightsim.core.integrate import envelope_vector
from flightsim.core.lookup import T_N0, T_N1, T_NDIM, T_OFFV
from flightsim.core.params import COEF_ROW, evaluate
from flightsim.core.state import body_velocity, euler_from_quaternion, quaternion_from_euler


@dataclass
class PreparedLeg:
    name: str
    R: np.ndarray
    monitor: list
    mon_idx: np.ndarray
    mon_trim: np.ndarray
    mon_wrap: np.ndarray
    mon_ref: np.ndarray
    k_from: int


@dataclass
class Prepared:
    """A case resolved to arrays (see the module docstring)."""

    case: object
    arrays: Model
    env: np.ndarray
    law: tuple
    x0: np.ndarray
    u0: np.ndarray
    eidx: np.ndarray
    midx: np.ndarray
    mtrim: np.ndarray
    mwrap: np.ndarray
    legs: list
    dt: float
    spf: int
    n: int
    period: float
    V_trim: float
    term_slot: dict
    state_names: list
    controls: list
    engines: list
    baseline: int | None = None  # the leg whose monitored signals the others' are measured against

    @property
    def steps_per_sample(self) -> int:
        return self.n * len(self.legs)

    def fly_chunk(self, disp, seed: int, first: int, last: int) -> list[dict]:
        """The rows of samples ``first .. last-1``: one batched compiled call."""
        from flightsim.campaign.batch import fly_chunk  # lazy: batch imports this module

        return fly_chunk(self, disp, seed, first, last)

    def fly_sample(self, disp, seed: int, k: int, log: bool = False) -> tuple[dict, list]:
        """Sample ``k`` alone: :func:`fly_sample`."""
        return fly_sample(self, disp, seed, k, log=log)


def prepare(case):
    """Resolve a campaign case once: a :class:`Prepared` for the compiled kernel, or for a case
    on a stock JSBSim plant a :class:`flightsim.campaign.jsbsim_flights.JSBSimPrepared` (the same
    interface: ``case``, ``steps_per_sample``, ``fly_chunk``, ``fly_sample``)."""
    if is_jsbsim(case):
        from flightsim.campaign import jsbsim_flights  # lazy: JSBSim, for its cases only

        return jsbsim_flights.prepare(case)
    params, ap = case.params, case.autopilot
    law = ap.discrete_law()
    if law is None:
        raise ValueError(f"{ap.name}: a campaign needs a discrete linear law")
    dt = case.dt
    spf = steps_per_frame(ap, dt)
    x0, u0 = trim_vectors(params, case.trim)
    _, y0 = evaluate(0.0, x0, u0, params)
    z0 = signal_values(params, x0, y0)
    legs = []
    su = None
    for leg in case.legs:
        su = setup_flight(params, ap, case.trim, z0, u0, leg.commands, case.signals, case.duration, dt,
                          spf, 0.0, None, None, False, 0)
        n = su.n
        sig = {k: case.signals.get(k, k) for k in leg.monitor}
        mon_idx = np.array([signal_index(params, sig[k]) for k in leg.monitor], dtype=np.int64)
        mon_trim = np.array([z0[i] for i in mon_idx])
        mon_wrap = np.array([sig[k] in ("phi", "psi", "chi") for k in leg.monitor], dtype=np.bool_)
        ref = np.zeros((n + 1, len(leg.monitor)))
        for j, k in enumerate(leg.monitor):
            if k in leg.reference:
                r = np.asarray(leg.reference[k], dtype=float)
                ref[:min(len(r), n + 1), j] = r[:n + 1]
        k_from = int(math.ceil(leg.t_from / dt - 1e-9))
        legs.append(PreparedLeg(leg.name, su.R, list(leg.monitor), mon_idx, mon_trim, mon_wrap,
                                np.ascontiguousarray(ref), k_from))
    ac = params.aircraft
    slot = {}
    row = 0
    for coef, block in ac.terms.items():
        r = COEF_ROW[coef]
        for var in block:
            if var == "alphadot_hat":
                slot[(coef, var)] = ("pf", dyn.P_CA + r)
            elif var == "betadot_hat":
                slot[(coef, var)] = ("pf", dyn.P_CB + r)
            else:
                slot[(coef, var)] = ("terms", row)
                row += 1
    seen = dict.fromkeys(ac.terms, 0)
    for k, t in enumerate(ac.tables):  # aero.<coef>.tables[i]: row k of the packed tables
        slot[(t.coefficient, f"tables[{seen[t.coefficient]}]")] = ("table", k)
        seen[t.coefficient] += 1
    return Prepared(case=case, arrays=params.arrays, env=envelope_vector(ac.envelope),
                    law=(law.A, law.B, law.C, law.D), x0=x0, u0=u0, eidx=su.eidx, midx=su.midx,
                    mtrim=su.mtrim, mwrap=su.mwrap, legs=legs, dt=dt, spf=spf, n=su.n, period=ap.dt,
                    V_trim=float(y0[dyn.Y_V]), term_slot=slot, state_names=list(params.state_names),
                    controls=list(ac.controls), engines=[e.name for e in ac.engines],
                    baseline=(None if case.baseline is None else
                              [leg.name for leg in case.legs].index(case.baseline)))


@dataclass
class SampleInputs:
    """A dispersed sample, ready to fly."""

    arrays: Model
    x0: np.ndarray
    wind: np.ndarray
    cdelay_steps: float
    sdelay_frames: float
    lag_a: np.ndarray
    bias: np.ndarray
    noise_std: np.ndarray
    turbulence: tuple | None


def apply(prep: Prepared, disp: Dispersions, x: dict) -> SampleInputs:
    """The nominal arrays with the drawn ``x`` applied (copies; the nominal ones stay)."""
    pf, terms, tabi, tabf, act, eng, sen, prg = (a.copy() for a in prep.arrays)
    x0 = prep.x0.copy()
    wind = np.array(prep.case.params.env.wind_ned_ft_s, dtype=float)
    J = pf[dyn.P_J:dyn.P_J + 9].reshape(3, 3).copy()
    cd = 0.0
    euler_off = np.zeros(3)
    air_off = np.zeros(3)  # V, alpha, beta
    turb = None
    if disp.turbulence is not None:
        turb = [disp.turbulence["form"], disp.turbulence["sigma_ft_s"], disp.turbulence["length_ft"]]

    def mod(nominal: float, d, v: float) -> float:
        return nominal * (1.0 + v) if d.mode == "relative" else nominal + v

    for d in disp.items:
        v = x[d.column]
        p = d.target.split(".")
        if p[0] == "aero":
            where, i = prep.term_slot[(p[1], p[2])]
            if where == "pf":
                pf[i] = mod(pf[i], d, v)
            elif where == "table":  # every value of the table alike
                off = tabi[i, T_OFFV]
                size = tabi[i, T_N0] * (tabi[i, T_N1] if tabi[i, T_NDIM] == 2 else 1)
                tabf[off:off + size] = mod(tabf[off:off + size], d, v)
            else:
                terms[i, 2] = mod(terms[i, 2], d, v)
        elif p[0] == "mass":
            if p[1] == "mass":
                pf[dyn.P_MASS] = mod(pf[dyn.P_MASS], d, v)
            elif p[1] in ("Ixx", "Iyy", "Izz"):
                k = "xyz".index(p[1][1])
                J[k, k] = mod(J[k, k], d, v)
            elif p[1] == "Ixz":
                J[0, 2] = J[2, 0] = mod(J[0, 2], d, v)
            else:
                k = "xyz".index(p[1][-1])
                pf[dyn.P_RREF + k] -= v  # aero_ref - cg
                for e in range(eng.shape[0]):
                    eng[e, dyn.E_POS + k] -= v
        elif p[0] == "actuator":
            i = prep.controls.index(p[1])
            if p[2] == "time_constant":
                act[i, dyn.A_TAU] = max(mod(act[i, dyn.A_TAU], d, v), 1e-6)
            elif p[2] == "rate_limit":
                act[i, dyn.A_RATE] = max(mod(act[i, dyn.A_RATE], d, v), 1e-9)
            else:
                lo, hi = act[i, dyn.A_MIN], act[i, dyn.A_MAX]
                if d.mode == "relative":
                    act[i, dyn.A_MIN], act[i, dyn.A_MAX] = lo * (1 + v), hi * (1 + v)
                else:
                    act[i, dyn.A_MIN], act[i, dyn.A_MAX] = lo - v, hi + v
        elif p[0] == "engine":
            i = prep.engines.index(p[1])
            eng[i, dyn.E_TAU] = max(mod(eng[i, dyn.E_TAU], d, v), 1e-6)
        elif p[0] == "computation":
            cd = min(max(delay_seconds(d.unit, v, prep.period, prep.dt), 0.0), prep.n * prep.dt) / prep.dt
        elif p[0] == "initial":
            name = p[1]
            if name in ("p", "q", "r"):
                x0[dyn.X_RATE + "pqr".index(name)] += v
            elif name in ("phi", "theta", "psi"):
                euler_off["phi theta psi".split().index(name)] += v
            elif name == "altitude":
                x0[dyn.X_POS + 2] -= v
            else:
                air_off[("V", "alpha", "beta").index(name)] += v
        elif p[0] == "wind":
            wind[("north", "east", "down").index(p[1])] += v
        elif p[0] == "turbulence":
            k = 1 if p[1] == "sigma" else 2
            turb[k] = max(mod(turb[k], d, v), 0.0 if k == 1 else 1.0)
    pf[dyn.P_J:dyn.P_J + 9] = J.ravel()
    pf[dyn.P_JINV:dyn.P_JINV + 9] = np.linalg.inv(J).ravel()
    if np.any(euler_off != 0):
        phi, th, psi = euler_from_quaternion(x0[dyn.X_QUAT:dyn.X_QUAT + 4])
        x0[dyn.X_QUAT:dyn.X_QUAT + 4] = quaternion_from_euler(phi + euler_off[0], th + euler_off[1],
                                                              psi + euler_off[2])
    if np.any(air_off != 0):
        u, vv, w = x0[dyn.X_VEL:dyn.X_VEL + 3]
        V = math.sqrt(u * u + vv * vv + w * w)
        x0[dyn.X_VEL:dyn.X_VEL + 3] = body_velocity(V + air_off[0], math.atan2(w, u) + air_off[1],
                                                    math.asin(vv / V) + air_off[2])
    sens = sensor_draw(disp, x, prep.case.autopilot.measurements, prep.period, prep.dt, prep.n * prep.dt)
    return SampleInputs(Model(pf, terms, tabi, tabf, act, eng, sen, prg), x0, wind, cd, sens.delay_frames,
                        sens.lag_a, sens.bias, sens.noise_std,
                        None if turb is None else tuple(turb))


@dataclass
class LegResult:
    name: str
    rows: int
    status: int
    reason: str
    stats: np.ndarray
    log: tuple | None = None
    time_saturated: float | None = None  # s, legs measured against a baseline


def split_delay(v: float) -> tuple[int, float]:
    """A delay in steps (or frames) as whole ones and a fraction (0 below 1e-9)."""
    w = int(math.floor(v + 1e-12))
    f = v - w
    return w, (0.0 if f < 1e-9 else f)


def random_inputs(prep: Prepared, si: SampleInputs, seed: int, k: int) -> tuple[np.ndarray, np.ndarray]:
    """The sample's sensor errors (bias plus noise, one row per control frame) and gusts (body
    axes, one row per step; no rows without turbulence), from ``default_rng([seed, k, 1])``.

    Every leg of a sample flies the same ones (common random numbers): a leg measured against
    the no-command baseline leg then shows the command's response, not the difference of two
    noise or gust realisations."""
    rng = np.random.default_rng([int(seed), int(k), 1])
    n_frames = prep.legs[0].R.shape[0]
    NZ = np.ascontiguousarray(si.bias + si.noise_std * rng.standard_normal((n_frames, len(si.bias))))
    if si.turbulence is not None and si.turbulence[1] > 0:
        gust = tb.gusts(si.turbulence[0], si.turbulence[1], si.turbulence[2], prep.V_trim, prep.dt, prep.n,
                        rng)
    else:
        gust = np.zeros((0, 3))
    return NZ, gust


def leg_order(prep: Prepared) -> list[int]:
    """The order legs are flown in: the baseline leg (if any) first, the others as listed."""
    b = prep.baseline
    return ([] if b is None else [b]) + [i for i in range(len(prep.legs)) if i != b]


def monitor(prep: Prepared, li: int, base: np.ndarray | None) -> Monitor:
    """Leg ``li``'s :class:`~flightsim.campaign.kernel.Monitor`: the baseline leg writes its
    series into ``base``; the others, when the case has a baseline, are measured against it."""
    leg = prep.legs[li]
    none = np.zeros((0, 0))
    bmap = np.zeros(len(leg.monitor), dtype=np.int64)
    if prep.baseline is None:
        against, keep = none, none
    elif li == prep.baseline:
        against, keep = none, base
    else:
        against, keep = base, none
        bmap = np.array([prep.legs[prep.baseline].monitor.index(m) for m in leg.monitor], dtype=np.int64)
    return Monitor(leg.mon_idx, leg.mon_trim, leg.mon_wrap, leg.mon_ref, against, bmap, keep)


def fly_inputs(prep: Prepared, si: SampleInputs, seed: int, k: int, log: bool = False) -> list[LegResult]:
    """Fly every leg of a dispersed sample (the baseline leg first: the others' statistics are
    measured against its flight as they fly; NaN when it stopped early)."""
    law = Law(*prep.law)
    sensing = Sensing(prep.midx, prep.mtrim, prep.mwrap)
    nx, ny, nu = prep.case.params.nx, prep.case.params.ny, prep.case.params.nu
    cw, cf = split_delay(si.cdelay_steps)
    sw, sf = split_delay(si.sdelay_frames)
    NZ, gust = random_inputs(prep, si, seed, k)
    b = prep.baseline
    base = np.zeros((prep.n, 0 if b is None else len(prep.legs[b].monitor)))
    out = [None] * len(prep.legs)
    for li in leg_order(prep):
        leg = prep.legs[li]
        model = Model(*(a.copy() for a in si.arrays))  # the kernel writes the wind into pf
        stats = np.zeros((len(leg.monitor), N_STATS))
        rows_alloc = prep.n + 1 if log else 1
        X = np.zeros((rows_alloc, nx))
        Y = np.zeros((rows_alloc, ny))
        U = np.zeros((rows_alloc, nu))
        rows, status, sat = fly_leg(prep.dt, prep.spf, prep.n, model, prep.env, law, si.x0, prep.u0,
                                    prep.eidx, sensing, leg.R, NZ, gust, si.wind, Delays(cw, cf, sw, sf),
                                    si.lag_a, monitor(prep, li, base), leg.k_from, stats, log, X, Y, U)
        if b is not None and li != b and out[b].status != 0:
            stats[:] = np.nan  # no baseline to measure against
        reason = stop_reason(prep, rows, status, Y[rows - 1] if log else None)
        out[li] = LegResult(leg.name, rows, status, reason, stats,
                            (X[:rows], Y[:rows], U[:rows], NZ) if log else None,
                            None if b is None or li == b else sat)
    return out


def leg_stats(prep: Prepared, results: list[LegResult]) -> dict:
    """``{"<leg>.<signal>.peak|rms_ref|final|peak_unwrapped": float, "<leg>.completed": bool}``."""
    s = {}
    for leg, r in zip(prep.legs, results, strict=True):
        steps = max(r.rows - 1, 1)
        s[f"{leg.name}.completed"] = r.status == 0
        for j, name in enumerate(leg.monitor):
            ok = r.status == 0
            s[f"{leg.name}.{name}.peak"] = float(r.stats[j, ST_PEAK]) if ok else math.nan
            s[f"{leg.name}.{name}.rms_ref"] = (float(math.sqrt(r.stats[j, ST_SUMSQ] / steps)) if ok
                                               else math.nan)
            s[f"{leg.name}.{name}.final"] = float(r.stats[j, ST_FINAL]) if ok else math.nan
            s[f"{leg.name}.{name}.peak_unwrapped"] = float(r.stats[j, ST_UPEAK]) if ok else math.nan
        if r.time_saturated is not None:
            s[f"{leg.name}.time_saturated"] = r.time_saturated
    return s


def stop_reason(prep: Prepared, rows: int, status: int, yrow: np.ndarray | None) -> str:
    """Why a leg stopped: ``"completed"``, or the runner's reason (without the values when the
    outputs were not logged, ``yrow`` None)."""
    if status == 0:
        return "completed"
    params = prep.case.params
    t = (rows - 1) * prep.dt
    y = np.full(params.ny, np.nan) if yrow is None else yrow
    text = runner_stop_reason(params, status, t, y, prep.env, np.full(len(prep.eidx), np.nan),
                        prep.case.autopilot.effectors)
    return text if yrow is not None else text.split(":")[0]


def sample_row(prep: Prepared, k: int, x: dict, results: list[LegResult]) -> dict:
    """The row of ``samples.parquet`` of sample ``k`` (drawn ``x``) from its legs' results."""
    values = prep.case.evaluate(leg_stats(prep, results))
    passed, margin = prep.case.judge(values)
    # the short reason (a logged flight's carries the values at the stop; a row is the same logged or not)
    stops = [f"{r.name}: {r.reason.split(':')[0]}" for r in results if r.status != 0]
    return {"sample": int(k), **{c: float(v) for c, v in x.items()},
            **{m.name: (bool(values[m.name]) if m.kind == "true" else float(values[m.name]))
               for m in prep.case.metrics},
            "margin": margin, "passed": passed, "stop_reason": "; ".join(stops) or "completed"}


def fly_sample(prep: Prepared, disp: Dispersions, seed: int, k: int, log: bool = False) -> tuple[dict, list]:
    """Sample ``k``: ``(row, leg results)``; the row has ``sample``, every drawn parameter,
    every metric, ``margin``, ``passed`` and ``stop_reason``."""
    x = disp.sample(seed, k)
    si = apply(prep, disp, x)
    results = fly_inputs(prep, si, seed, k, log=log)
    return sample_row(prep, k, x, results), results
