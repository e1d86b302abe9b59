"""A chunk of campaign samples flown by one compiled call, from per-sample parameter arrays.

:func:`fly_chunk` draws and applies samples ``first .. last-1`` (:mod:`flightsim.campaign.sample`),
stacks what they disperse into 2-D and 3-D arrays (one row per sample: the scalar parameter
vector, the aero terms, actuators, engines, initial state, wind, delays, sensor lags; per leg
the noise and gust tables), and flies every leg of every sample in one call of
:func:`fly_batch`. That loop runs each (sample, leg) through
:func:`flightsim.campaign.kernel.fly_leg` with logging off: the statistics (peaks, sums of
squares, final values) are computed as it flies, nothing per step is kept, and a row is the
same bits as its sample flown alone by :func:`flightsim.campaign.sample.fly_sample` (the same
kernel on the same inputs; ``tests/test_campaign.py`` checks it).

A case whose legs are measured against a baseline flight (the F-86's descent) flies its samples
one by one with logging instead (the statistics of a difference of two flights need both).

What stays in Python per sample is what numba cannot reproduce bit for bit with NumPy's
generators: drawing the parameters and the noise and gust tables from ``default_rng([S, k,
...])``, and turning the statistics into the scenario's metrics (its ``evaluate``).
"""

from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np
from flightsim.campaign import turbulence as tb
from flightsim.campaign.kernel import N_STATS, Delays, Monitor, fly_leg
from flightsim.campaign.sample import (
    LegResult,
    Prepared,
    apply,
    fly_sample,
    sample_row,
    split_delay,
    stop_reason,
)
from flightsim.closedloop.kernels import Law, Sensing
from flightsim.core.dynamics import Model
from flightsim.jit import numba


class Samples(NamedTuple):
    """What a chunk disperses, one row per sample ``s``: the scalar parameters ``pf``, aero
    ``terms``, actuator and engine rows, initial state, steady wind, computation delay (whole
    steps ``cw`` and fraction ``cf``), sensor lags, sensor delay (whole frames ``sw``, fraction
    ``sf``)."""

    pf: np.ndarray
    terms: np.ndarray
    act: np.ndarray
    eng: np.ndarray
    x0: np.ndarray
    wind: np.ndarray
    cw: np.ndarray
    cf: np.ndarray
    lag: np.ndarray
    sw: np.ndarray
    sf: np.ndarray


class Legs(NamedTuple):
    """Per leg ``l``: command table ``R``, monitored signals (padded to the longest leg,
    ``nmon[l]`` used) and the step statistics start from; per leg and sample, the noise table
    ``nz`` and gusts ``gust`` (``gn[s]`` rows: 0 for none)."""

    R: np.ndarray
    mon_idx: np.ndarray
    mon_trim: np.ndarray
    mon_wrap: np.ndarray
    mon_ref: np.ndarray
    nmon: np.ndarray
    k_from: np.ndarray
    nz: np.ndarray
    gust: np.ndarray
    gn: np.ndarray


@numba.njit(cache=True, error_model="numpy", nogil=True)
def fly_batch(dt, spf, n, ny, model, env, law, utrim, eidx, sensing, S, L, STATS, ROWS, STATUS):
    """Fly every leg ``l`` of every sample ``s`` (``ny`` outputs) of the nominal ``model`` with the
    samples' dispersions ``S`` (:class:`Samples`) and the legs ``L`` (:class:`Legs`):
    ``STATS[l, s]``, ``ROWS[l, s]``, ``STATUS[l, s]`` as :func:`~flightsim.campaign.kernel.fly_leg`
    returns them."""
    ns = S.pf.shape[0]
    nl = L.R.shape[0]
    X = np.zeros((1, S.x0.shape[1]))
    Y = np.zeros((1, ny))  # fly_leg sizes its outputs from Y
    U = np.zeros((1, utrim.shape[0]))
    for s in range(ns):
        delays = Delays(S.cw[s], S.cf[s], S.sw[s], S.sf[s])
        for l in range(nl):  # noqa: E741 (the leg index, as in the docstring)
            m = L.nmon[l]
            # fly_leg writes the wind into pf: a copy per leg
            dispersed = Model(S.pf[s].copy(), S.terms[s], model.tabi, model.tabf, S.act[s], S.eng[s],
                              model.sen, model.prg)
            monitor = Monitor(L.mon_idx[l, :m], L.mon_trim[l, :m], L.mon_wrap[l, :m], L.mon_ref[l, :, :m])
            rows, status = fly_leg(dt, spf, n, dispersed, env, law, S.x0[s], utrim, eidx, sensing, L.R[l],
                                   L.nz[l, s], L.gust[l, s, :L.gn[s]], S.wind[s], delays, S.lag[s],
                                   monitor, L.k_from[l], STATS[l, s, :m], False, X, Y, U)
            ROWS[l, s] = rows
            STATUS[l, s] = status


def fly_chunk(prep: Prepared, disp, seed: int, first: int, last: int,
              timing: dict | None = None) -> list[dict]:
    """The rows of ``samples.parquet`` for samples ``first .. last-1`` (one :func:`fly_batch` call);
    ``timing["kernel_s"]`` (when given) accumulates the seconds of that call.

    A case measured against a baseline leg (:attr:`Prepared.baseline`) needs every leg's rows:
    its samples are flown one by one with logging (:func:`~flightsim.campaign.sample.fly_sample`).
    """
    if prep.baseline is not None:
        t0 = time.perf_counter()
        rows = [fly_sample(prep, disp, seed, k)[0] for k in range(first, last)]
        if timing is not None:
            timing["kernel_s"] = timing.get("kernel_s", 0.0) + time.perf_counter() - t0
        return rows
    ks = list(range(first, last))
    ns = len(ks)
    legs = prep.legs
    nl = len(legs)
    pf0, terms0, act0, eng0 = prep.arrays.pf, prep.arrays.terms, prep.arrays.act, prep.arrays.eng
    nm = len(prep.midx)
    n_frames = legs[0].R.shape[0]
    xs = []
    PF = np.empty((ns, *pf0.shape))
    TERMS = np.empty((ns, *terms0.shape))
    ACT = np.empty((ns, *act0.shape))
    ENG = np.empty((ns, *eng0.shape))
    X0 = np.empty((ns, prep.x0.shape[0]))
    WIND = np.empty((ns, 3))
    CW = np.empty(ns, dtype=np.int64)
    CF = np.empty(ns)
    SW = np.empty(ns, dtype=np.int64)
    SF = np.empty(ns)
    LAG = np.empty((ns, nm))
    NZ = np.empty((nl, ns, n_frames, nm))
    turb = disp.turbulence is not None
    GUST = np.zeros((nl, ns, prep.n if turb else 0, 3))
    GN = np.zeros(ns, dtype=np.int64)
    for s, k in enumerate(ks):
        x = disp.sample(seed, k)
        xs.append(x)
        si = apply(prep, disp, x)
        PF[s], TERMS[s], _, _, ACT[s], ENG[s], _, _ = si.arrays
        X0[s] = si.x0
        WIND[s] = si.wind
        CW[s], CF[s] = split_delay(si.cdelay_steps)
        SW[s], SF[s] = split_delay(si.sdelay_frames)
        LAG[s] = si.lag_a
        for li in range(nl):  # the random inputs in fly_inputs's order: noise, then gusts
            rng = np.random.default_rng([int(seed), int(k), 1 + li])
            NZ[li, s] = si.bias + si.noise_std * rng.standard_normal((n_frames, nm))
            if turb and si.turbulence[1] > 0:
                GN[s] = prep.n
                GUST[li, s] = tb.gusts(si.turbulence[0], si.turbulence[1], si.turbulence[2], prep.V_trim,
                                       prep.dt, prep.n, rng)
    nmon = max(len(leg.monitor) for leg in legs)
    MON_IDX = np.zeros((nl, nmon), dtype=np.int64)
    MON_TRIM = np.zeros((nl, nmon))
    MON_WRAP = np.zeros((nl, nmon), dtype=np.bool_)
    MON_REF = np.zeros((nl, prep.n + 1, nmon))
    NMON = np.array([len(leg.monitor) for leg in legs], dtype=np.int64)
    for li, leg in enumerate(legs):
        m = len(leg.monitor)
        MON_IDX[li, :m] = leg.mon_idx
        MON_TRIM[li, :m] = leg.mon_trim
        MON_WRAP[li, :m] = leg.mon_wrap
        MON_REF[li, :, :m] = leg.mon_ref
    R = np.stack([leg.R for leg in legs])
    K_FROM = np.array([leg.k_from for leg in legs], dtype=np.int64)
    STATS = np.zeros((nl, ns, nmon, N_STATS))
    ROWS = np.zeros((nl, ns), dtype=np.int64)
    STATUS = np.zeros((nl, ns), dtype=np.int64)
    samples = Samples(PF, TERMS, ACT, ENG, X0, WIND, CW, CF, LAG, SW, SF)
    tables = Legs(R, MON_IDX, MON_TRIM, MON_WRAP, MON_REF, NMON, K_FROM, NZ, GUST, GN)
    t0 = time.perf_counter()
    fly_batch(prep.dt, prep.spf, prep.n, prep.case.params.ny, prep.arrays, prep.env, Law(*prep.law), prep.u0,
              prep.eidx, Sensing(prep.midx, prep.mtrim, prep.mwrap), samples, tables, STATS, ROWS, STATUS)
    if timing is not None:
        timing["kernel_s"] = timing.get("kernel_s", 0.0) + time.perf_counter() - t0
    out = []
    for s, k in enumerate(ks):
        results = []
        for li, leg in enumerate(legs):
            rows, status = int(ROWS[li, s]), int(STATUS[li, s])
            results.append(LegResult(leg.name, rows, status, stop_reason(prep, rows, status, None),
                                     STATS[li, s, :len(leg.monitor)].copy()))
        out.append(sample_row(prep, k, xs[s], results))
    return out
