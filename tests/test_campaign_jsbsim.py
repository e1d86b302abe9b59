"""``flightsim campaign`` on the stock-JSBSim scenarios: the law flown by JSBSim, sample by sample.

The references are JSBSim itself: the scenario's own nominal flights (``fly_jsbsim`` of the same
law, legs and duration, with no campaign code in the way), and the effect of a computation
delay that issue 18 measured on JSBSim (a frame of delay raises the beta step's interaction).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil
import subprocess

import numpy as np
import pyarrow.parquet as pq
import pytest
from flightsim.campaign import dispersions as dp
from flightsim.campaign import engine, report
from flightsim.closedloop import metrics as mt
from flightsim.closedloop.profiles import Step

NAME = "jsbsim-x15-lateral-decoupling"
HEAD = f'format = "flightsim-dispersions-1"\nscenario = "{NAME}"\n'


def _file(tmp_path, body: str, name: str = "d.toml"):
    p = tmp_path / name
    p.write_text(HEAD + body)
    return p


def _delay(value, unit="frames", dist="constant"):
    args = f"value = {value}" if dist == "constant" else value
    return (f'[[dispersion]]\ntarget = "computation.delay"\ndistribution = "{dist}"\n{args}\n'
            f'unit = "{unit}"\nassumed = "test"\n')


def test_an_undispersed_sample_is_the_scenarios_own_nominal_flights(tmp_path, case, prep):
    """Nothing dispersed: each step's interaction is the one of the scenario's nominal JSBSim
    flights (fly_jsbsim directly, each on a fresh plant, no campaign code): the step's off-axis
    peak minus the no-command flight's to round-off, and the scenario's own metric (the peak
    itself) within 1e-4 % of the step (the no-command flight drifts about 1e-8 rad in 15 s:
    the elevator and throttle stay at trim)."""
    from flightsim.jsbsim.runner import fly_jsbsim
    from flightsim.jsbsim.stock import stock_plant
    from flightsim.scenarios._jsbsim_lateral import AMPLITUDE, SIGNALS, T_STEP

    disp = dp.load(_file(tmp_path, ""), case)
    row, flights = prep.fly_sample(disp, 0, 0)

    def nominal(commands):
        plant = stock_plant("X15", case.dt)
        tp = dataclasses.replace(case.trim, plant_id=id(plant))
        f = fly_jsbsim(plant, tp, case.autopilot, commands, case.duration, signals=SIGNALS,
                       sensor_errors=False)
        plant.close()
        assert f.completed
        return f

    hold = nominal({})
    assert np.max(np.abs(hold.response("beta"))) < 1e-7
    for ch, off in (("phi", "beta"), ("beta", "phi")):
        f = nominal({ch: Step(AMPLITUDE, T_STEP)})
        against = 100 * mt.peak_abs(f.t, f.response(off) - hold.response(off), T_STEP) / AMPLITUDE
        assert row[f"{ch}_step.interaction"] == pytest.approx(against, rel=1e-12)
        own = 100 * mt.peak_abs(f.t, f.response(off), T_STEP) / AMPLITUDE
        assert row[f"{ch}_step.interaction"] == pytest.approx(own, abs=1e-4)
    assert row["passed"] and row["stop_reason"] == "completed"
    assert set(flights) == {"no_command", "phi_step", "beta_step"}


def test_a_frame_of_computation_delay_raises_the_beta_steps_interaction(tmp_path, case, prep):
    """Issue 18 measured it on JSBSim's X15: a frame of delay multiplies the beta step's
    interaction (0.9 % to 2.85 % with the augmented law). With this scenario's law: the
    direction, and clearly (at least 1.5 times)."""
    rows = [prep.fly_sample(dp.load(_file(tmp_path, _delay(d), f"d{d}.toml"), case), 0, 0)[0]
            for d in (0, 1)]
    assert rows[1]["beta_step.interaction"] > 1.5 * rows[0]["beta_step.interaction"]
    assert rows[1]["computation.delay"] == 1.0


def test_half_a_frame_of_computation_delay_is_one_jsbsim_step(tmp_path, case, prep):
    """JSBSim steps at 400 Hz under the 200 Hz law: 2.5 ms (half a frame) is one step of delay,
    taken in ms or frames alike, and the interaction lies at the mean of none and a frame's
    within 2 % (it grows linearly with the delay over these frames, issue 18's note)."""
    rows = {d: prep.fly_sample(dp.load(_file(tmp_path, _delay(d), f"d{d}.toml"), case), 0, 0)[0]
            for d in (0, 0.5, 1)}
    ms = prep.fly_sample(dp.load(_file(tmp_path, _delay(2.5, unit="ms"), "ms.toml"), case), 0, 0)[0]
    b = {d: r["beta_step.interaction"] for d, r in rows.items()}
    assert ms["beta_step.interaction"] == b[0.5]
    assert b[0] < b[0.5] < b[1]
    assert b[0.5] == pytest.approx(0.5 * (b[0] + b[1]), rel=0.02)


def _sensors(delay_frames: float, lag_s: float) -> str:
    body = (f'[[dispersion]]\ntarget = "sensor.delay"\ndistribution = "constant"\nvalue = {delay_frames}\n'
            'unit = "frames"\nassumed = "test"\n')
    for m in ("beta", "p", "r", "phi"):
        body += (f'[[dispersion]]\ntarget = "sensor.{m}.lag"\ndistribution = "constant"\nvalue = {lag_s}\n'
                 'unit = "s"\nassumed = "test"\n')
    return body


def test_sensor_delay_and_lag_raise_the_beta_steps_interaction_as_the_loop_slows(tmp_path, case, prep):
    """Sensor delay (whole frames and a fraction) and sensor lag on JSBSim's X15: any of them adds
    phase lag to the loop, as a computation delay does, so the beta step's interaction grows with
    it: 0, half a frame, one frame; and a 5 ms lag on every measurement raises it too. The
    references: a frame of sensor delay is the same loop delay as a frame of computation delay
    (the runner's output delay; only the command's path differs), so the two
    interactions agree within 1 %; and the interaction grows linearly with the delay over these
    frames (0, 1, 2, 3 whole frames: 0.445, 0.994, 1.547, 2.104 %, issue 18's note), so half a
    frame, interpolated between frames, gives their mean within 2 %. The undelayed, unlagged
    sample is the nominal one to the bit."""
    rows = {}
    for d, lag in ((0.0, 0.0), (0.5, 0.0), (1.0, 0.0), (0.0, 0.005)):
        disp = dp.load(_file(tmp_path, _sensors(d, lag), f"s{d}-{lag}.toml"), case)
        rows[d, lag] = prep.fly_sample(disp, 0, 0)[0]
    nominal = prep.fly_sample(dp.load(_file(tmp_path, _delay(0), "d0.toml"), case), 0, 0)[0]
    computation = prep.fly_sample(dp.load(_file(tmp_path, _delay(1), "d1.toml"), case), 0, 0)[0]
    b = {k: r["beta_step.interaction"] for k, r in rows.items()}
    assert b[0.0, 0.0] == nominal["beta_step.interaction"]
    assert b[0.0, 0.0] < b[0.5, 0.0] < b[1.0, 0.0]
    assert b[1.0, 0.0] == pytest.approx(computation["beta_step.interaction"], rel=0.01)
    assert b[0.5, 0.0] == pytest.approx(0.5 * (b[0.0, 0.0] + b[1.0, 0.0]), rel=0.02)
    assert b[0.0, 0.005] > 1.2 * b[0.0, 0.0]
    assert all(r["stop_reason"] == "completed" for r in rows.values())


def test_an_integer_delay_in_steps_draws_half_frames_on_a_jsbsim_plant(tmp_path, case, prep):
    """0-4 JSBSim steps (2.5 ms each, 400 Hz under the 200 Hz law), each equally likely: every
    draw is taken, and a draw of one step flies the bits of a constant half frame."""
    disp = dp.load(_file(tmp_path, _delay("low = 0\nhigh = 4", unit="steps", dist="integer")), case)
    draws = [disp.sample(1, k)["computation.delay"] for k in range(40)]
    assert set(draws) == {0.0, 1.0, 2.0, 3.0, 4.0}
    k = draws.index(1.0)
    row = prep.fly_sample(disp, 1, k)[0]
    half = prep.fly_sample(dp.load(_file(tmp_path, _delay(0.5), "half.toml"), case), 1, k)[0]
    assert row["beta_step.interaction"] == half["beta_step.interaction"]


def test_the_delay_is_what_drives_a_small_campaign(tmp_path, case, prep):
    """A delay of 0-3 extra frames and an initial bank offset: report.analyse ranks the delay
    first, with a strongly negative rank correlation with the margin."""
    body = _delay("low = 0\nhigh = 3", dist="integer")
    body += ('[[dispersion]]\ntarget = "initial.phi"\ndistribution = "normal"\nstd = 0.2\nunit = "deg"\n'
             'assumed = "test"\n')
    disp = dp.load(_file(tmp_path, body), case)
    rows = prep.fly_chunk(disp, 3, 0, 10)
    import pyarrow as pa

    path = tmp_path / "samples.parquet"
    pq.write_table(pa.Table.from_pylist(rows, schema=engine.schema(prep, disp)), path)
    s = report.analyse(path, case, disp)
    assert s["sensitivity"][0]["parameter"] == "computation.delay"
    assert s["sensitivity"][0]["spearman_rho"] < -0.8
    assert {r["computation.delay"] for r in rows} <= {0.0, 1.0, 2.0, 3.0}


def test_a_chunks_rows_are_each_sample_flown_alone(case, prep):
    disp = dp.load(case.default_dispersions, case)
    chunk = prep.fly_chunk(disp, 5, 0, 3)
    alone = [prep.fly_chunk(disp, 5, k, k + 1)[0] for k in (2, 0, 1)]
    assert report.same_rows(chunk, sorted(alone, key=lambda r: r["sample"]))
    assert len({r["wind.north"] for r in chunk}) == 3  # three different samples


def test_sensor_errors_are_drawn_from_the_samples_second_stream(tmp_path, case, prep):
    body = ('[[dispersion]]\ntarget = "sensor.beta.noise_std"\ndistribution = "constant"\nvalue = 0.01\n'
            'unit = "deg"\nassumed = "test"\n'
            '[[dispersion]]\ntarget = "sensor.p.bias"\ndistribution = "constant"\nvalue = 0.05\n'
            'unit = "deg/s"\nassumed = "test"\n')
    disp = dp.load(_file(tmp_path, body), case)
    si = prep.inputs(disp, 7, 3)
    z = np.random.default_rng([7, 3, 1]).standard_normal(si.NZ.shape)
    j_beta, j_p = case.autopilot.measurements.index("beta"), case.autopilot.measurements.index("p")
    assert np.array_equal(si.NZ[:, j_beta], math.radians(0.01) * z[:, j_beta])
    assert np.all(si.NZ[:, j_p] == math.radians(0.05))
    row = prep.fly_sample(disp, 7, 3)[0]
    assert math.isfinite(row["beta_step.interaction"]) and row["stop_reason"] == "completed"


@pytest.mark.parametrize("body, key, why", [
    ('target = "aero.Cl.beta"\ndistribution = "normal"\nmode = "relative"\nstd = 0.1\n', "aero.Cl.beta",
     "XML files"),
    ('target = "mass.Ixx"\ndistribution = "normal"\nmode = "relative"\nstd = 0.1\n', "mass.Ixx", "XML"),
    ('target = "actuator.rudder.time_constant"\ndistribution = "normal"\nmode = "relative"\nstd = 0.1\n',
     "actuator.rudder.time_constant", "FCS"),
    ('target = "initial.alpha"\ndistribution = "normal"\nstd = 0.1\nunit = "deg"\n', "initial.alpha",
     "beta, phi, p and r"),
    ('target = "sensor.beta.drift"\ndistribution = "constant"\nvalue = 1.0\nunit = "deg"\n',
     "sensor.beta.drift", "bias|noise_std|lag"),
    ('target = "mass.fuel"\ndistribution = "normal"\nstd = 100.0\nunit = "lb"\n', "mass.fuel", "6 lb"),
    ('target = "computation.delay"\ndistribution = "uniform"\nlow = 0.0\nhigh = 2.0\nunit = "frames"\n',
     "computation.delay", "whole JSBSim steps"),
    ('target = "computation.delay"\ndistribution = "constant"\nvalue = 1.0\nunit = "ms"\n',
     "computation.delay", "whole JSBSim steps (2.5 ms, 2 per control period)"),
    ('target = "computation.delay"\ndistribution = "constant"\nvalue = 0.3\nunit = "frames"\n',
     "computation.delay", "whole JSBSim steps"),
])
def test_what_a_stock_jsbsim_plant_cannot_take_is_one_line(tmp_path, case, body, key, why):
    p = _file(tmp_path, "[[dispersion]]\n" + body + 'assumed = "test"\n')
    with pytest.raises(dp.DispersionError) as e:
        dp.load(p, case)
    msg = str(e.value)
    assert "\n" not in msg and str(p) in msg and key in msg and why in msg, msg


def test_turbulence_is_refused_and_whole_delays_in_seconds_are_taken(tmp_path, case):
    p = _file(tmp_path, '[turbulence]\nform = "dryden"\nsigma_ft_s = 3.0\nassumed = "test"\n')
    with pytest.raises(dp.DispersionError, match="turbulence.*cannot take"):
        dp.load(p, case)
    d = dp.load(_file(tmp_path, _delay(10, unit="ms")), case)  # two 5 ms periods
    assert d.sample(0, 0)["computation.delay"] == pytest.approx(0.010)


@pytest.mark.slow  # three Dask campaigns (a local cluster each): ~1 min
def test_workers_chunks_and_resume_give_the_same_table(tmp_path, case, prep):
    disp = dp.load(case.default_dispersions, case)
    a = engine.run(prep, disp, 4, 1, tmp_path / "a", workers=2, chunk=2, progress=False)
    assert a.worker_compiles == 0 and a.workers == 2
    b = engine.run(prep, disp, 4, 1, tmp_path / "b", workers=1, chunk=3, progress=False)
    rows_a = pq.read_table(a.table).sort_by("sample").to_pylist()
    assert report.same_rows(rows_a, pq.read_table(b.table).sort_by("sample").to_pylist())
    shutil.copytree(tmp_path / "a", tmp_path / "c")
    engine.chunk_path(tmp_path / "c", 2).unlink()
    c = engine.run(prep, disp, 4, 1, tmp_path / "c", workers=1, chunk=2, resume=True, progress=False)
    assert c.chunks_flown == 1 and c.chunks_resumed == 1
    assert report.same_rows(rows_a, pq.read_table(c.table).sort_by("sample").to_pylist())


@pytest.mark.slow  # the design three times (campaign, fly, replay) and a local cluster: ~1 min
def test_the_cli_campaign_refly_and_replay(tmp_path):
    exe = shutil.which("flightsim")
    env = {**os.environ, "CI": "true"}
    out = tmp_path / "run"
    r = subprocess.run([exe, "campaign", NAME, "-n", "4", "--json", "--out", str(out), "--record-worst", "1",
                        "--no-png"], capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode in (0, 1), r.stderr
    s = json.loads(r.stdout)
    for k in ("n", "passed", "pass_probability", "pass_probability_ci", "worst", "table"):
        assert k in s
    assert s["n"] == 4 and s["worker_kernel_compiles"] == 0 and s["steps_per_sample"] == 18000
    rows = pq.read_table(s["table"]).sort_by("sample").to_pylist()
    k = s["worst"][0]["sample"]
    f = subprocess.run([exe, "fly", NAME, "--seed", "0", "--sample", str(k), "--json"], capture_output=True,
                       text=True, env=env, timeout=600)
    assert f.returncode in (0, 1), f.stderr
    assert report.same_rows([json.loads(f.stdout)], [rows[k]])
    rrd = [p for p in s["recording"] if p.endswith("beta_step.rrd")][0]
    rp = subprocess.run([exe, "replay", rrd, "--no-rrd"], capture_output=True, text=True, env=env,
                        timeout=600)
    assert rp.returncode == 0 and "bit-for-bit identical" in rp.stdout, rp.stdout + rp.stderr


def test_an_aero_target_exits_2_with_one_line(tmp_path):
    p = _file(tmp_path, '[[dispersion]]\ntarget = "aero.Cn.beta"\ndistribution = "normal"\n'
                        'mode = "relative"\nstd = 0.1\nassumed = "test"\n')
    r = subprocess.run([shutil.which("flightsim"), "campaign", NAME, "-n", "2", "--dispersions", str(p),
                        "--out", str(tmp_path / "o")], capture_output=True, text=True, timeout=600,
                       env={**os.environ, "CI": "true"})
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and str(p) in lines[0] and "aero.Cn.beta" in lines[0], r.stderr
