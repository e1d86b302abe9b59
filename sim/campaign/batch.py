"""A chunk of campaign samples flown by one compiled call, from per-sample parameter arrays.

:func:`fly_chunk` draws and applies samples ``first .. last-1`` (:mod:`flightsim.campaign.sample`),
stacks what they disperse into 2-D and 3-D arrays (one row per sample: the scalar parameter
vector, the aero terms and tables, actuators, engines, initial state, wind, delays, sensor lags,
the noise and gust tables), and flies every leg of every sample in one call of :func:`fly_batch`. That
loop runs each (sample, leg) through :func:`flightsim.campaign.kernel.fly_leg` with logging
off: the statistics (peaks, sums of squares, final values, time at a limit; against the
sample's no-command baseline leg, flown first, when the case has one) are computed as it
flies, nothing per step is kept but the baseline's monitored series, and a row is the same
bits as its sample flown alone by :func:`flightsim.campaign.sample.fly_sample` (the same
kernel on the same inputs; ``tests/test_campaign.py`` checks it).

What stays in Python per sample is what numba cannot reproduce bit for bit with NumPy's
generators: drawing the parameters and the noise and gust tables from ``default_rng([S, k,
...])``, and turning the statistics into the scenario's metrics (its ``evaluate``).
"""

from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np
from flightsim.campaign.kernel import N_STATS, Delays, Monitor, fly_leg
from flightsim.campaign.sample import (
    LegResult,
    Prepared,
    apply,
    leg_order,
    monitor,
    random_inputs,
    sample_row,
    split_delay,
    stop_reason,
)
from flightsim.closedloop.kernels import Law, Sensing
from flightsim.core.dynamics import Model
from flightsim.jit import numba


class Samples(NamedTuple):
    """What a chunk disperses, one row per sample ``s``: the scalar parameters ``pf``, aero
    ``terms`` and table numbers ``tabf``, actuator and engine rows, initial state, steady wind,
    computation delay (whole steps ``cw`` and fraction ``cf``), sensor lags, sensor delay (whole
    frames ``sw``, fraction ``sf``)."""

    pf: np.ndarray
    terms: np.ndarray
    tabf: np.ndarray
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
    ``nmon[l]`` used), the step statistics start from, and for each monitored signal its column
    in the baseline's series ``bmap``; the order legs fly in (the baseline ``b`` first; -1: no
    baseline); per sample the noise table ``nz`` and gusts ``gust`` (``gn[s]`` rows: 0 for
    none), which every leg of the sample flies."""

    R: np.ndarray
    mon_idx: np.ndarray
    mon_trim: np.ndarray
    mon_wrap: np.ndarray
    mon_ref: np.ndarray
    nmon: np.ndarray
    k_from: np.ndarray
    bmap: np.ndarray
    order: np.ndarray
    b: int
    nz: np.ndarray
    gust: np.ndarray
    gn: np.ndarray


@numba.njit(cache=True, error_model="numpy", nogil=True)
def fly_batch(dt, spf, n, ny, model, env, law, utrim, eidx, sensing, S, L, STATS, ROWS, STATUS, SAT):
    """Fly every leg ``l`` of every sample ``s`` (``ny`` outputs) of the nominal ``model`` with the
    samples' dispersions ``S`` (:class:`Samples`) and the legs ``L`` (:class:`Legs`):
    ``STATS[l, s]``, ``ROWS[l, s]``, ``STATUS[l, s]``, ``SAT[l, s]`` as
    :func:`~flightsim.campaign.kernel.fly_leg` returns them (NaN statistics for a leg measured
    against a baseline that stopped early)."""
    ns = S.pf.shape[0]
    X = np.zeros((1, S.x0.shape[1]))
    Y = np.zeros((1, ny))  # fly_leg sizes its outputs from Y
    U = np.zeros((1, utrim.shape[0]))
    nb = L.nmon[L.b] if L.b >= 0 else 0
    base = np.zeros((n, nb))
    none = np.zeros((0, 0))
    for s in range(ns):
        delays = Delays(S.cw[s], S.cf[s], S.sw[s], S.sf[s])
        for l in L.order:  # noqa: E741 (the leg index, as in the docstring)
            m = L.nmon[l]
            # fly_leg writes the wind into pf: a copy per leg
            dispersed = Model(S.pf[s].copy(), S.terms[s], model.tabi, S.tabf[s], S.act[s], S.eng[s],
                              model.sen, model.prg)
            if L.b < 0:
                against, keep = none, none
            elif l == L.b:
                against, keep = none, base
            else:
                against, keep = base, none
            monitor = Monitor(L.mon_idx[l, :m], L.mon_trim[l, :m], L.mon_wrap[l, :m], L.mon_ref[l, :, :m],
                              against, L.bmap[l, :m], keep)
            rows, status, sat = fly_leg(dt, spf, n, dispersed, env, law, S.x0[s], utrim, eidx, sensing,
                                        L.R[l], L.nz[s], L.gust[s, :L.gn[s]], S.wind[s], delays, S.lag[s],
                                        monitor, L.k_from[l], STATS[l, s, :m], False, X, Y, U)
            if L.b >= 0 and l != L.b and STATUS[L.b, s] != 0:
                STATS[l, s, :m] = np.nan  # no baseline to measure against
            ROWS[l, s] = rows
            STATUS[l, s] = status
            SAT[l, s] = sat


def fly_chunk(prep: Prepared, disp, seed: int, first: int, last: int,
              timing: dict | None = None) -> list[dict]:
    """The rows of ``samples.parquet`` for samples ``first .. last-1`` (one :func:`fly_batch` call);
    ``timing["kernel_s"]`` (when given) accumulates the seconds of that call."""
    ks = list(range(first, last))
    ns = len(ks)
    legs = prep.legs
    nl = len(legs)
    pf0, terms0, tabf0 = prep.arrays.pf, prep.arrays.terms, prep.arrays.tabf
    act0, eng0 = prep.arrays.act, prep.arrays.eng
    nm = len(prep.midx)
    n_frames = legs[0].R.shape[0]
    xs = []
    PF = np.empty((ns, *pf0.shape))
    TERMS = np.empty((ns, *terms0.shape))
    TABF = np.empty((ns, *tabf0.shape))
    ACT = np.empty((ns, *act0.shape))
    ENG = np.empty((ns, *eng0.shape))
    X0 = np.empty((ns, prep.x0.shape[0]))
    WIND = np.empty((ns, 3))
    CW = np.empty(ns, dtype=np.int64)
    CF = np.empty(ns)
    SW = np.empty(ns, dtype=np.int64)
    SF = np.empty(ns)
    LAG = np.empty((ns, nm))
    NZ = np.empty((ns, n_frames, nm))
    turb = disp.turbulence is not None
    GUST = np.zeros((ns, prep.n if turb else 0, 3))
    GN = np.zeros(ns, dtype=np.int64)
    for s, k in enumerate(ks):
        x = disp.sample(seed, k)
        xs.append(x)
        si = apply(prep, disp, x)
        PF[s], TERMS[s], _, TABF[s], ACT[s], ENG[s], _, _ = si.arrays
        X0[s] = si.x0
        WIND[s] = si.wind
        CW[s], CF[s] = split_delay(si.cdelay_steps)
        SW[s], SF[s] = split_delay(si.sdelay_frames)
        LAG[s] = si.lag_a
        NZ[s], gust = random_inputs(prep, si, seed, k)
        GN[s] = gust.shape[0]
        GUST[s, :GN[s]] = gust
    nmon = max(len(leg.monitor) for leg in legs)
    MON_IDX = np.zeros((nl, nmon), dtype=np.int64)
    MON_TRIM = np.zeros((nl, nmon))
    MON_WRAP = np.zeros((nl, nmon), dtype=np.bool_)
    MON_REF = np.zeros((nl, prep.n + 1, nmon))
    BMAP = np.zeros((nl, nmon), dtype=np.int64)
    NMON = np.array([len(leg.monitor) for leg in legs], dtype=np.int64)
    for li, leg in enumerate(legs):
        m = len(leg.monitor)
        MON_IDX[li, :m] = leg.mon_idx
        MON_TRIM[li, :m] = leg.mon_trim
        MON_WRAP[li, :m] = leg.mon_wrap
        MON_REF[li, :, :m] = leg.mon_ref
        BMAP[li, :m] = monitor(prep, li, None).bmap
    R = np.stack([leg.R for leg in legs])
    K_FROM = np.array([leg.k_from for leg in legs], dtype=np.int64)
    STATS = np.zeros((nl, ns, nmon, N_STATS))
    ROWS = np.zeros((nl, ns), dtype=np.int64)
    STATUS = np.zeros((nl, ns), dtype=np.int64)
    SAT = np.zeros((nl, ns))
    samples = Samples(PF, TERMS, TABF, ACT, ENG, X0, WIND, CW, CF, LAG, SW, SF)
    b = -1 if prep.baseline is None else prep.baseline
    tables = Legs(R, MON_IDX, MON_TRIM, MON_WRAP, MON_REF, NMON, K_FROM, BMAP,
                  np.array(leg_order(prep), dtype=np.int64), b, NZ, GUST, GN)
    t0 = time.perf_counter()
    fly_batch(prep.dt, prep.spf, prep.n, prep.case.params.ny, prep.arrays, prep.env, Law(*prep.law),
              prep.u0, prep.eidx, Sensing(prep.midx, prep.mtrim, prep.mwrap), samples, tables, STATS, ROWS,
              STATUS, SAT)
    if timing is not None:
        timing["kernel_s"] = timing.get("kernel_s", 0.0) + time.perf_counter() - t0
    out = []
    for s, k in enumerate(ks):
        results = []
        for li, leg in enumerate(legs):
            rows, status = int(ROWS[li, s]), int(STATUS[li, s])
            results.append(LegResult(leg.name, rows, status, stop_reason(prep, rows, status, None),
                                     STATS[li, s, :len(leg.monitor)].copy(), None,
                                     None if b < 0 or li == b else float(SAT[li, s])))
        out.append(sample_row(prep, k, xs[s], results))
    return out
