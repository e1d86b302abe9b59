"""JSBSim's stock aircraft (``jsbsim:NAME``): trim, linearization, design plumbing, scenarios.

References are JSBSim's own, independent of the code under test:

* the trim residual is JSBSim's body accelerations at the trimmed state, read back from
  a fresh ``run_ic()`` of the stored initial conditions;
* the central-difference linearization (our differences through the property tree) is
  compared with JSBSim's FGLinearization of the same aircraft (JSBSim's own differences,
  its own state set), and with JSBSim integrating the nonlinear aircraft through a small
  aileron pulse (the linear model's response against JSBSim's flight);
* the scenarios are judged by their own metrics, from the command line.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("JSBSIM_DEBUG", "0")

import control as ct  # noqa: E402
from flightsim.autopilots.base import Autopilot  # noqa: E402
from flightsim.jsbsim.dispersed import SensedLaw  # noqa: E402
from flightsim.jsbsim.plant import JSBSimPlantError  # noqa: E402
from flightsim.jsbsim.stock import stock_plant  # noqa: E402
from flightsim.jsbsim.stock_linear import lateral_model, linearize_stock  # noqa: E402
from flightsim.jsbsim.stock_names import resolve  # noqa: E402
from flightsim.jsbsim.stock_start import ACCELERATIONS  # noqa: E402
from flightsim.jsbsim.stock_trim import trim_stock  # noqa: E402

pytestmark = pytest.mark.jsbsim
ROOT = Path(__file__).resolve().parents[1]
DEG = math.pi / 180.0


@pytest.fixture(scope="module")
def b737():
    plant = stock_plant("737", 1 / 400)
    yield plant, trim_stock(plant, 750.0, altitude_ft=30000.0)
    plant.close()


def _cli(*args, timeout=600):
    return subprocess.run(["flightsim", *args], capture_output=True, text=True, timeout=timeout, cwd=ROOT)


# ------------------------------------------------------------------------------ names
def test_bad_name_is_one_line_naming_where_it_looked():
    with pytest.raises(JSBSimPlantError,
                       match=r"jsbsim:NOPE: no such JSBSim aircraft \(looked for .*NOPE.xml"):
        resolve("NOPE")
    assert resolve("x15") == "X15"  # the one case-insensitive match
    r = _cli("trim", "jsbsim:NOPE")
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "jsbsim:NOPE" in lines[0] and "aircraft/NOPE/NOPE.xml" in lines[0]
    assert "737" in lines[0] and "X15" in lines[0]  # the installed ones are listed


def test_refused_condition_options_exit_2():
    r = _cli("trim", "jsbsim:737", "--speed-fps", "750", "--altitude-ft", "30000", "--bank-deg", "30")
    assert r.returncode == 2 and "--bank-deg is not supported" in r.stderr


# ------------------------------------------------------------------------------ trim
def test_737_trim_polished_to_flightsims_residual(b737):
    plant, tp = b737
    fl = tp.flight
    assert fl["fgtrim_residual"] > 1e-6  # FGTrim stops at its own tolerance
    assert fl["residual"] <= 1e-10  # flightsim's trim tolerance
    # a fresh restart from the stored initial conditions: JSBSim's accelerations there
    plant.start(tp)
    acc = [plant.fdm[f"accelerations/{k}"] for k in ACCELERATIONS]
    assert max(abs(a) for a in acc) <= 1e-10
    assert fl["V_ft_s"] == pytest.approx(750.0, rel=1e-12)
    assert fl["altitude_ft"] == pytest.approx(30000.0, abs=1e-6)
    assert abs(fl["gamma_deg"]) < 1e-9 and abs(fl["phi_deg"]) < 1e-6
    # both engines running at the trim throttle, sharing the thrust
    f = plant.fdm
    assert f["propulsion/engine[0]/set-running"] == 1 and f["propulsion/engine[1]/set-running"] == 1
    thrust = [f[f"propulsion/engine[{i}]/thrust-lbs"] for i in (0, 1)]
    assert thrust[0] == pytest.approx(thrust[1], rel=1e-9)


def test_737_trim_holds_in_flight(b737):
    """Integrated by JSBSim for 10 s at the trim, the aircraft stays there (open loop). JSBSim's
    Earth is round: a path level at the start climbs by the angle it travels over the Earth
    (7,500 ft / 20.9e6 ft = 3.6e-4 rad after 10 s), which costs g sin(gamma), about 0.06 ft/s."""
    plant, tp = b737
    plant.start(tp)
    f = plant.fdm
    for _ in range(4000):
        f.run()
    assert abs(f["aero/beta-deg"]) < 1e-4 and abs(f["attitude/phi-deg"]) < 1e-4
    assert abs(f["velocities/vt-fps"] - 750.0) < 0.15
    assert abs(f["aero/alpha-deg"] - tp.flight["alpha_deg"]) < 1e-2


def test_x15_trim_from_the_command_line():
    r = _cli("trim", "jsbsim:X15")
    assert r.returncode == 0, r.stderr
    out = r.stdout
    assert "alpha 15.5" in out  # the stock lift curve's trim at 6,000 ft/s, 200 psf
    res = float(out.split("largest acceleration residual ")[1].split(";")[0])
    assert res <= 1e-10


# ------------------------------------------------------------------------------ linearization
def test_737_central_differences_match_fglinearization(b737):
    plant, tp = b737
    lm = linearize_stock(plant, tp, "parashar", inputs=["aileron", "rudder"])
    fg = lateral_model(plant, tp, "stability", ("aileron", "rudder"))
    assert lm.states == ["beta", "phi", "p", "r"] and lm.inputs == ["aileron", "rudder"]
    assert isinstance(lm.sys, ct.StateSpace)
    assert np.max(np.abs(lm.A - fg.A)) <= 1e-4 * np.max(np.abs(fg.A))
    assert np.max(np.abs(lm.B - fg.B)) <= 1e-4 * np.max(np.abs(fg.B))
    for k, v in lm.steps.items():  # each column's step, chosen from its own error estimate
        assert 0 < v["step"] <= 1e-2 and v["error"] < 1e-6, k
    names = [m.name for m in lm.modes()]
    assert "Dutch roll" in names and "roll" in names


def test_737_linear_model_predicts_jsbsims_aileron_pulse(b737):
    """A 0.2 deg, 1 s aileron pulse flown by JSBSim (nonlinear, open loop) against the
    linearization's response: the same roll, sideslip and rates to a few percent of the peak."""
    plant, tp = b737
    lm = linearize_stock(plant, tp, "lateral", inputs=["aileron"], axes="body")
    plant.start(tp)
    f = plant.fdm
    ch = plant.channels["aileron"]
    c0 = f[ch.command]
    dt, n = plant.dt, 4000
    amp = 0.2 * DEG
    t = dt * np.arange(n + 1)
    u = np.where((t >= 0.5) & (t < 1.5), amp, 0.0)
    rec = np.zeros((n + 1, 4))
    for k in range(n):
        f[ch.command] = c0 + ch.gain * u[k + 1]  # JSBSim applies a command one frame late
        f.run()
        rec[k + 1] = [f["aero/beta-rad"], f["velocities/p-rad_sec"], f["velocities/r-rad_sec"],
                      f["attitude/phi-rad"]]
    rec[:, 0] -= tp.ic["beta-rad"]
    _, y = ct.forced_response(lm.sys, t, u)
    for i, s in enumerate(lm.outputs):
        peak = np.max(np.abs(y[i]))
        assert np.max(np.abs(rec[:, ["beta", "p", "r", "phi"].index(s)] - y[i])) <= 0.03 * peak, s


def test_linearize_json_is_a_plant_file_design_takes(tmp_path):
    r = _cli("linearize", "jsbsim:737", "--speed-fps", "750", "--altitude-ft", "30000",
             "--states", "parashar", "--inputs", "aileron,rudder", "--outputs", "phi,beta", "--json")
    assert r.returncode == 0, r.stderr
    path = tmp_path / "plant737.json"
    path.write_text(r.stdout)
    d = _cli("design", "falb-wolovich", "--plant", str(path), "--poles", "phi=-1,-2",
             "--poles", "beta=-1+1j,-1-1j", "--dc-gain", "phi=1", "--dc-gain", "beta=1")
    assert d.returncode == 0, d.stderr
    assert "closed loop stable" in d.stdout and "phi/phi_cmd = (2) / (s^2 + 3 s + 2)" in d.stdout


# ------------------------------------------------------------------------------ dispersions
class _Probe(Autopilot):
    """An inner law that records what it is given and commands nothing."""

    def __init__(self, nm: int):
        super().__init__([f"m{j}" for j in range(nm)], [], ["aileron"], 100.0)
        self.seen = []

    def reset(self, operating_point) -> None:
        self.seen = []

    def update(self, t, measurements, commands):
        self.seen.append(np.array(measurements, dtype=float))
        return np.zeros(1)


def _sensed(law, series):
    law.reset(None)
    for k, m in enumerate(series):
        law.update(0.01 * k, np.atleast_1d(m), np.zeros(0))
    return np.array(law.inner.seen)


def test_sensor_lag_is_the_first_order_lags_step_response():
    """A unit step from frame 1 through lags of 0.02 s and 0.3 s (T = 0.01 s): the law sees
    1 - exp(-n T / tau) at frame n, the continuous lag's response (the measurement held over each
    frame, as the compiled kernel's filter); no lag (gain 1) passes the measurement bit for bit."""
    tau = np.array([0.02, 0.3, 0.0])
    gain = np.where(tau > 0, 1.0 - np.exp(-0.01 / np.maximum(tau, 1e-300)), 1.0)  # as sensor_draw gives
    law = SensedLaw(_Probe(3), np.zeros((1, 3)), gain)
    steps = [np.zeros(3)] + [np.ones(3)] * 60
    seen = _sensed(law, steps)
    n = np.arange(61)
    for j in range(2):
        assert np.max(np.abs(seen[:, j] - (1.0 - np.exp(-n * 0.01 / tau[j])))) < 1e-12
    assert np.array_equal(seen[:, 2], np.array(steps)[:, 2])


@pytest.mark.parametrize("delay", [0.0, 1.0, 3.0, 0.4, 2.75])
def test_sensor_delay_shifts_a_ramp_by_whole_and_fractional_frames(delay):
    """A ramp m_f = f (plus a constant bias in NZ) reaches the law exactly ``delay`` frames late
    once the delay line has filled (linear interpolation is exact on a ramp), and as the first
    frame's value before."""
    law = SensedLaw(_Probe(1), np.full((1, 1), 0.5), delay_frames=delay)
    seen = _sensed(law, [float(f) for f in range(20)])[:, 0]
    f = np.arange(20)
    full = f >= math.floor(delay) + 1
    assert np.allclose(seen[full], f[full] - delay + 0.5, rtol=0, atol=1e-12)
    assert np.all(seen[f < math.floor(delay)] == 0.5)


def test_disturbed_start_adds_the_offsets_and_the_wind(b737):
    plant, tp = b737
    d = tp.disturbed(beta=0.5 * DEG, phi=1.0 * DEG, wind_ned=(0.0, 10.0, 0.0))
    plant.start(d)
    f = plant.fdm
    assert f["atmosphere/wind-east-fps"] == 10.0
    assert f["attitude/phi-rad"] == pytest.approx(tp.ic["phi-rad"] + 1.0 * DEG, abs=1e-12)
    plant.start(tp)  # the undisturbed trim again: no wind, no offsets
    assert abs(f["atmosphere/wind-east-fps"]) < 1e-9 and abs(f["aero/beta-rad"] - tp.ic["beta-rad"]) < 1e-12


# ------------------------------------------------------------------------------ scenarios
@pytest.mark.parametrize("name", ["jsbsim-x15-lateral-decoupling", "jsbsim-737-bank-sideslip"])
def test_scenario_passes_from_the_command_line(name):
    r = _cli("fly", name, "--quick", "--samples", "2", "--no-rrd")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    assert "PASSED" in r.stdout and "campaign.pass_probability" in r.stdout


def test_scenario_script_runs_alone():
    r = subprocess.run([sys.executable, str(ROOT / "scenarios" / "jsbsim_737_bank_sideslip.py"), "--quick",
                        "--samples", "0", "--no-rrd"], capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
