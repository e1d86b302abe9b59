"""Campaigns: the compiled campaign flight against the closed-loop runner, delays, statistics,
determinism whatever the chunking, resume, the command line."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pyarrow.parquet as pq
import pytest
import scipy.stats
from flightsim.analysis.statistics import clopper_pearson
from flightsim.campaign import dispersions as dp
from flightsim.campaign import engine, report
from flightsim.campaign import sample as sp
from flightsim.closedloop import metrics as mt
from flightsim.closedloop.flight import fly
from flightsim.core.units import DEG

HEAD = 'format = "flightsim-dispersions-1"\nscenario = "x15-lateral-decoupling"\n'

NAME = "x15-lateral-decoupling"  # the scenario of the case and prep fixtures (conftest.py)


def _disp(tmp_path, case, body="", name="d.toml"):
    p = tmp_path / name
    p.write_text(HEAD + body)
    return dp.load(p, case)


def _delay(frames: float) -> str:
    return (f'[[dispersion]]\ntarget = "computation.delay"\ndistribution = "constant"\nvalue = {frames}\n'
            'unit = "frames"\nassumed = "test"\n')


@pytest.mark.parametrize("k, n", [(0, 10), (1, 10), (7, 10), (10, 10), (950, 1000), (37, 412)])
def test_clopper_pearson_is_scipys_exact_interval(k, n):
    ci = scipy.stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="exact")
    assert clopper_pearson(k, n) == pytest.approx((ci.low, ci.high), abs=1e-12)


def test_an_undispersed_sample_flies_as_the_closed_loop_runner(tmp_path, case, prep):
    """No dispersion: the campaign kernel's metrics are the runner's (flight.fly, measured against
    the no-command flight as the case's baseline leg says) to round-off."""
    row, _ = sp.fly_sample(prep, _disp(tmp_path, case), 0, 0)
    assert case.baseline == "no_command"
    base = fly(case.params, case.trim, case.autopilot, {}, case.duration, case.dt,
               signals=case.signals, sensor_errors=False)
    for leg in case.legs[1:]:
        f = fly(case.params, case.trim, case.autopilot, leg.commands, case.duration, case.dt,
                signals=case.signals, sensor_errors=False)
        ch = leg.name.split("_")[0]
        off = "beta" if ch == "phi" else "phi"
        want = 100 / DEG * mt.peak_abs(f.t[:-1], (mt.response(f, off, base))[:-1], 1.0)
        assert row[f"{leg.name}.interaction"] == pytest.approx(want, rel=1e-9, abs=1e-12)
    assert row["passed"]  # the nominal design passes its own limits


def test_one_frame_of_delay_gives_the_measured_interaction(tmp_path, case, prep):
    """issue 18: flightsim with today's law (no delay model) and its output held 5 ms (one frame)
    gave 2.83 % (JSBSim 2.85 %); the robust law, designed for 1.5 frames, 0.0017 % (issue 19;
    regression value of our own model: the sampled linear loop gives 0.0018 % at 0 to 2 frames)."""
    from flightsim.scenario.discovery import get

    today = get("x15-lateral-decoupling").campaign_case(law_key="augmented")
    row, _ = sp.fly_sample(sp.prepare(today), _disp(tmp_path, today, _delay(1.0)), 0, 0)
    assert row["beta_step.interaction"] == pytest.approx(2.83, abs=0.03)
    assert not row["passed"]
    row, _ = sp.fly_sample(prep, _disp(tmp_path, case, _delay(1.0)), 0, 0)
    assert row["beta_step.interaction"] < 0.01
    assert row["passed"]


def _states(case, tmp_path, frames: float, div: int) -> np.ndarray:
    """The beta-step leg's states at the frame times, sample 0, flown at dt / div."""
    d = _disp(tmp_path, case, _delay(frames), f"delay-{frames}.toml")
    p = sp.prepare(dataclasses.replace(case, dt=case.dt / div))
    return sp.fly_inputs(p, sp.apply(p, d, d.sample(0, 0)), 0, 0, log=True)[1].log[0][::div]


def _relative_error(x: np.ndarray, ref: np.ndarray) -> float:
    """Largest error over the flight, each state as a fraction of its range (constant ones left out)."""
    span = np.ptp(ref, axis=0)
    moved = span > 0
    return float(np.max(np.abs(x - ref)[:, moved] / span[moved]))


def test_a_delay_in_steps_frames_or_ms_is_the_same_delay(tmp_path, case, prep):
    """The X-15 flies one RK4 step a frame at 5 ms: 1.5 steps, 1.5 frames and 7.5 ms are one
    delay, so one row to the bit (computation and sensor delay alike)."""
    rows = []
    for value, unit in ((1.5, "steps"), (1.5, "frames"), (7.5, "ms")):
        body = "".join(f'[[dispersion]]\ntarget = "{t}"\ndistribution = "constant"\nvalue = {value}\n'
                       f'unit = "{unit}"\nassumed = "test"\n' for t in ("computation.delay", "sensor.delay"))
        disp = _disp(tmp_path, case, body, f"{unit}.toml")
        r = prep.fly_sample(disp, 0, 0)[0]
        rows.append({k: v for k, v in r.items() if k not in ("computation.delay", "sensor.delay")})
    assert prep.spf == 1 and rows[0] == rows[1] == rows[2]


@pytest.mark.parametrize("frames", [0.5, 1.25])
def test_a_fractional_delay_is_as_accurate_as_a_whole_one(tmp_path, case, frames):
    """A fraction of a step of computation delay is a hold inside the step: RK4 steps where the
    input changes, and the states at the frame times are its dense output (O(h^4)). The reference
    is the same flight at dt / 8, where the delay is whole steps (4 and 10): at dt the states are
    as near it as a whole frame's delay flown at dt is to its own (within 2x), they converge at
    RK4's order (halving dt gains over 8x), and the delay itself moves them far more."""
    whole = _relative_error(_states(case, tmp_path, 1.0, 1), _states(case, tmp_path, 1.0, 8))
    ref = _states(case, tmp_path, frames, 8)
    at_dt = _relative_error(_states(case, tmp_path, frames, 1), ref)
    at_half = _relative_error(_states(case, tmp_path, frames, 2), ref)
    assert at_dt < 2 * whole, (at_dt, whole)
    assert at_half < at_dt / 8, (at_half, at_dt)
    other = _relative_error(_states(case, tmp_path, math.floor(frames), 1), ref)
    assert other > 1e4 * at_dt, (other, at_dt)


def test_refly_alone_gives_the_same_bits_and_logging_changes_nothing(case, prep):
    d = dp.load(case.default_dispersions, case)
    a, _ = sp.fly_sample(prep, d, 5, 3)
    sp.fly_sample(prep, d, 5, 4)
    b, _ = sp.fly_sample(prep, d, 5, 3, log=True)
    assert a == b


def _noise(scale: float) -> str:
    """Sensor noise on the three measurements the X-15 file makes noisy, ``scale`` times its sigmas."""
    return "".join(f'[[dispersion]]\ntarget = "sensor.{m}.noise_std"\ndistribution = "constant"\n'
                   f'value = {scale * v}\nunit = "{u}"\nassumed = "test"\n'
                   for m, v, u in (("beta", 0.01, "deg"), ("p", 0.02, "deg/s"), ("r", 0.02, "deg/s")))


def test_every_leg_flies_the_same_noise_so_the_baseline_cancels_it(tmp_path, case, prep):
    """Common random numbers: every leg of a sample flies the same sensor noise, so the step legs
    measured against the no-command leg show the law's response to its command, not the
    difference of two noise realisations. With five times the default file's noise, the
    interactions stay within 0.01 points of the noiseless sample's (superposition: the loop is
    linear about the trim); the noise alone, seen on the no-command leg, is far larger."""
    prep_noise = sp.prepare(case)
    clean, _ = sp.fly_sample(prep, _disp(tmp_path, case), 0, 0)
    d = _disp(tmp_path, case, _noise(5.0), "noise.toml")
    row, legs = sp.fly_sample(prep_noise, d, 0, 7, log=True)
    nz = [r.log[3] for r in legs]
    assert all(np.array_equal(nz[0], z) for z in nz[1:]) and np.std(nz[0][:, 0]) > 0
    for m in ("phi_step.interaction", "beta_step.interaction"):
        assert row[m] == pytest.approx(clean[m], abs=0.01), m
    stats = sp.leg_stats(prep, legs)
    # what the noise alone does to beta (rad), against the beta step's 1 deg: its peak in %
    assert 100 * stats["no_command.beta.peak"] / DEG > 0.1


def test_the_time_at_a_limit_is_the_runners_effector_usage(tmp_path, case, prep):
    """The kernel's time at a limit (counted as it flies) is the sum over the effectors of
    :func:`metrics.effector_usage`'s on the logged flight, on the sample's own limits: a rudder
    rate limit cut to 0.1 % of the model's (0.04 deg/s) makes the beta step rate-limited for a while."""
    d = _disp(tmp_path, case, '[[dispersion]]\ntarget = "actuator.rudder.rate_limit"\n'
              'distribution = "constant"\nmode = "relative"\nvalue = -0.999\nassumed = "test"\n')
    x = d.sample(0, 0)
    si = sp.apply(prep, d, x)
    legs = sp.fly_inputs(prep, si, 0, 0, log=True)
    act = si.arrays.act
    from flightsim.core import dynamics as dyn

    seen = []
    for r in legs[1:]:
        X, Y, U, _ = r.log
        t = prep.dt * np.arange(r.rows)
        usage = 0.0
        for e, ci in zip(case.autopilot.effectors, prep.eidx, strict=True):
            rate = act[ci, dyn.A_RATE] if act[ci, dyn.A_TYPE] != 0 else math.inf
            usage += mt.effector_usage(t, Y[:, dyn.NY_BASE + ci], U[:, ci], act[ci, dyn.A_MIN],
                                       act[ci, dyn.A_MAX], rate, name=e).time_saturated_s
        assert r.time_saturated == pytest.approx(usage, rel=1e-9, abs=1e-12), r.name
        seen.append(usage)
    assert max(seen) > 0.05  # s: the test sees the limit


@pytest.mark.parametrize("frames", [1.0, 1.4])
def test_reusing_the_measurements_evaluation_changes_no_bit(tmp_path, case, prep, frames):
    """The kernel reuses a frame's measurement evaluation as the step's first RK4 stage, patched
    in the actuator rows, unless gusts change the wind in between. A gust table of zeros flies
    the same physics without the reuse: the states and outputs are the same bits (a whole frame
    of delay, and a fraction: a hold inside the step)."""
    from flightsim.campaign.kernel import N_STATS, Delays, Monitor, fly_leg
    from flightsim.closedloop.kernels import Law, Sensing
    from flightsim.core import dynamics as dyn
    from flightsim.core.dynamics import Model

    d = _disp(tmp_path, case, _delay(frames) + _noise(1.0))
    si = sp.apply(prep, d, d.sample(0, 0))
    cw, cf = sp.split_delay(si.cdelay_steps)
    leg = prep.legs[1]
    nz = np.random.default_rng(1).normal(0.0, 1e-4, (leg.R.shape[0], len(prep.midx)))
    none = np.zeros((0, 0))
    logs = []
    for gust in (np.zeros((0, 3)), np.zeros((prep.n, 3))):
        p = case.params
        X, Y, U = np.zeros((prep.n + 1, p.nx)), np.zeros((prep.n + 1, p.ny)), np.zeros((prep.n + 1, p.nu))
        rows, status, _ = fly_leg(prep.dt, prep.spf, prep.n, Model(*(a.copy() for a in si.arrays)), prep.env,
                                  Law(*prep.law), si.x0, prep.u0, prep.eidx,
                                  Sensing(prep.midx, prep.mtrim, prep.mwrap), leg.R, nz, gust, si.wind,
                                  Delays(cw, cf, 0, 0.0), si.lag_a,
                                  Monitor(leg.mon_idx, leg.mon_trim, leg.mon_wrap, leg.mon_ref, none,
                                          np.zeros(len(leg.monitor), dtype=np.int64), none),
                                  leg.k_from, np.zeros((len(leg.monitor), N_STATS)), True, X, Y, U)
        assert status == 0
        logs.append((X, Y))
    assert (cf > 0) == (frames != 1.0)
    assert np.array_equal(logs[0][0], logs[1][0]) and np.array_equal(logs[0][1], logs[1][1])
    assert np.ptp(logs[0][0][:, dyn.X_RATE]) > 0  # p moved: the step was flown


def _same_row(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(
        a[k] == b[k] or (isinstance(a[k], float) and math.isnan(a[k]) and math.isnan(b[k])) for k in a)


@pytest.mark.parametrize("variant", ["", ".turbulence"])
def test_a_batched_chunk_is_each_sample_flown_alone(case, prep, variant):
    """One compiled call for a chunk (per-sample parameter arrays) gives each row the bits of its
    sample flown alone, whatever the chunk's bounds (the default file and the one with gusts)."""
    from flightsim.campaign import batch

    path = str(case.default_dispersions).replace(".dispersions", f"{variant}.dispersions")
    d = dp.load(path, case)
    whole = batch.fly_chunk(prep, d, 3, 2, 6)
    split = batch.fly_chunk(prep, d, 3, 2, 3) + batch.fly_chunk(prep, d, 3, 3, 6)
    alone = [sp.fly_sample(prep, d, 3, k)[0] for k in range(2, 6)]
    assert [r["sample"] for r in whole] == [2, 3, 4, 5]
    assert all(_same_row(a, b) and _same_row(a, c) for a, b, c in zip(whole, split, alone, strict=True))
    # the samples differ from one another (the parameters and the flights are not one copy)
    assert len({r["phi_step.interaction"] for r in whole}) == 4


_table = report.table_rows


@pytest.mark.slow  # three local clusters: ~30 s
def test_chunking_workers_and_resume_do_not_change_the_table(tmp_path, case, prep):
    d = dp.load(case.default_dispersions, case)
    r1 = engine.run(prep, d, 7, 2, tmp_path / "a", workers=1, chunk=7, progress=False)
    r2 = engine.run(prep, d, 7, 2, tmp_path / "b", workers=2, chunk=2, progress=False)
    t1 = _table(r1.table)
    assert [r["sample"] for r in t1] == list(range(7))
    assert r1.worker_compiles == 0 and r2.worker_compiles == 0  # loaded from numba's cache
    assert report.same_rows(t1, _table(r2.table))
    # an interrupted campaign: one chunk lost; --resume flies it alone
    lost = engine.chunk_path(tmp_path / "b", 2)
    lost.unlink()
    r3 = engine.run(prep, d, 7, 2, tmp_path / "b", workers=1, chunk=2, resume=True, progress=False)
    assert (r3.chunks_flown, r3.chunks_resumed) == (1, 3)
    assert report.same_rows(_table(r3.table), t1)
    # each row is its sample flown alone
    alone, _ = sp.fly_sample(prep, d, 2, 5)
    assert all((t1[5][k] == v) or (isinstance(v, float) and math.isnan(v) and math.isnan(t1[5][k]))
               for k, v in alone.items())
    with pytest.raises(engine.CampaignError, match="seed"):
        engine.run(prep, d, 7, 3, tmp_path / "b", workers=1, chunk=2, resume=True, progress=False)


def test_statistics_of_a_delay_campaign(tmp_path):
    # today's law (no delay model): some of 0-2 frames fail (the robust law passes them all)
    from flightsim.scenario.discovery import get

    case = get("x15-lateral-decoupling").campaign_case(law_key="augmented")
    prep = sp.prepare(case)
    body = ('[[dispersion]]\ntarget = "computation.delay"\ndistribution = "uniform"\nlow = 0.0\n'
            'high = 2.0\nunit = "frames"\nassumed = "test"\n')
    d = _disp(tmp_path, case, body)
    rows = [sp.fly_sample(prep, d, 1, k)[0] for k in range(12)]
    import pyarrow as pa

    path = tmp_path / "s.parquet"
    pq.write_table(pa.Table.from_pylist(rows, schema=engine.schema(prep, d)), path)
    s = report.analyse(path, case, d)
    k = sum(r["passed"] for r in rows)
    assert s["passed"] == k and 0 < k < 12
    # the interaction grows with the delay: the only parameter drives the margin, negatively
    assert s["sensitivity"][0]["parameter"] == "computation.delay"
    assert s["sensitivity"][0]["spearman_rho"] < -0.9
    assert s["worst"][0]["sample"] == min(rows, key=lambda r: r["margin"])["sample"]
    files = report.pngs(s, case, d, tmp_path)
    assert all((tmp_path / f).exists() for f in files) and len(files) == 2


@pytest.mark.slow  # a scheduler and two workers started as processes: ~20-30 s
def test_a_localhost_scheduler_with_two_workers_gives_the_local_table(tmp_path, case, prep):
    d = dp.load(case.default_dispersions, case)
    with engine.localhost_scheduler(2, timeout_s=60) as (addr, _):
        remote = engine.run(prep, d, 6, 4, tmp_path / "remote", scheduler=addr, chunk=2, progress=False)
        assert remote.workers == 2 and remote.worker_compiles == 0
    local = engine.run(prep, d, 6, 4, tmp_path / "local", workers=2, chunk=3, progress=False)
    assert report.same_rows(_table(remote.table), _table(local.table))


def _cli(*argv):
    import subprocess
    import sys
    from pathlib import Path

    exe = str(Path(sys.executable).with_name("flightsim"))
    return subprocess.run([exe, *argv], capture_output=True, text=True, timeout=600)


@pytest.mark.slow  # two command lines (a local cluster each): ~25 s
def test_command_line_campaign_json_and_refly(tmp_path):
    out = tmp_path / "c"
    r = _cli("campaign", "x15-lateral-decoupling", "-n", "4", "--seed", "9", "--workers", "1", "--chunk", "2",
             "--out", str(out), "--json", "--record-worst", "0", "--no-png")
    assert r.returncode in (0, 1), r.stderr
    s = json.loads(r.stdout)
    for k in ("n", "passed", "pass_probability", "pass_probability_ci", "worst", "table"):
        assert k in s
    assert s["n"] == 4 and len(s["pass_probability_ci"]) == 2 and "sample" in s["worst"][0]
    rows = _table(s["table"])
    w = s["worst"][0]["sample"]
    r2 = _cli("fly", "x15-lateral-decoupling", "--seed", "9", "--sample", str(w), "--json")
    assert r2.returncode == (0 if rows[w]["passed"] else 1), r2.stderr
    alone = json.loads(r2.stdout)
    for m in ("phi_step.interaction", "beta_step.interaction", "phi_step.tracking_rms", "margin"):
        assert alone[m] == rows[w][m]  # JSON floats round-trip: the same bits


def test_command_line_bad_dispersion_file_exits_2_with_one_line(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text(HEAD + '[[dispersion]]\ntarget = "aero.Cl.nope"\ndistribution = "normal"\nstd = 1\n'
                 'assumed = "x"\n')
    r = _cli("campaign", "x15-lateral-decoupling", "-n", "2", "--dispersions", str(p), "--out",
             str(tmp_path / "o"))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and str(p) in lines[0] and "aero.Cl.nope" in lines[0], r.stderr


@pytest.mark.slow  # a sample's two legs recorded, then one re-flown by flightsim replay: ~1 min
def test_a_worst_flight_recording_replays_bit_for_bit(tmp_path, case, prep):
    from flightsim.campaign.flights import write_flights

    d = _disp(tmp_path, case, _delay(1.5))
    files = write_flights(prep, d, 3, [1], tmp_path)
    assert [f.split("/")[-1] for f in files][-2:] == ["sample-1-phi_step.rrd", "sample-1-beta_step.rrd"]
    r = _cli("replay", files[1])
    assert r.returncode == 0, r.stdout + r.stderr
    assert "bit-for-bit" in r.stdout
    # the dispersion file changed since: the re-flight says so, in one line, and exits 2
    (tmp_path / "d.toml").write_text(HEAD + _delay(0.5))
    r = _cli("replay", files[1])
    assert r.returncode == 2 and "has changed since the recording" in r.stderr, r.stderr


@pytest.mark.slow  # the F-86 design, its nominal flights and the scenario's quick run: ~1 min
def test_f86_undispersed_sample_gives_the_scenarios_own_metrics(tmp_path):
    """The F-86 campaign measures each step against the same sample's no-command flight; with
    nothing dispersed, its metrics are the scenario's (flight.fly, metrics.response against the
    baseline flight) for the same 30 s steps: the interaction to the last digits, the tracking
    RMS to 1e-4 (the runner's RMS counts the final row, the campaign's the steps flown)."""
    from flightsim.scenario.base import RunOptions
    from flightsim.scenario.discovery import get

    sc = get("f86-glidepath-airspeed")
    case = sc.campaign_case()
    prep = sp.prepare(case)
    p = tmp_path / "none.toml"
    p.write_text('format = "flightsim-dispersions-1"\nscenario = "f86-glidepath-airspeed"\n')
    row, _ = sp.fly_sample(prep, dp.load(p, case), 0, 0)
    res = sc.execute(RunOptions(quick=True))  # the quick form flies 30 s, as the campaign does
    assert res.error is None
    for ch in ("airspeed", "glide_path"):
        assert row[f"{ch}_step.interaction_ratio"] == pytest.approx(
            res.metric(f"{ch}_step.interaction_ratio").value, rel=1e-9)
        assert row[f"{ch}_step.tracking_rms"] == pytest.approx(res.metric(f"{ch}_step.tracking_rms").value,
                                                               rel=1e-4)
        assert row[f"{ch}_step.time_saturated"] == res.metric(f"{ch}_step.time_saturated").value == 0.0
    assert row["passed"]
    # the J47's lag 50 % longer than the design assumed: the responses leave their limits
    slow = tmp_path / "slow.toml"
    slow.write_text(p.read_text() + '[[dispersion]]\ntarget = "engine.J47.time_constant"\n'
                    'distribution = "constant"\nmode = "relative"\nvalue = 0.5\nassumed = "test"\n')
    row, _ = sp.fly_sample(prep, dp.load(slow, case), 0, 0)
    assert not row["passed"]
