"""Scenarios: the X-15 and F-86 flights judged by their numbers, discovery, reports, and the CLI.

The quick forms run here (a few seconds each); the full X-15 flight with its
amplitude sweep is marked slow. The numbers checked are the scenarios'
claims: Parashar's roots placed on the plant augmented with the actuators,
interaction and tracking within 2 % at 1 deg, the thesis's design (no
actuators) an order of magnitude worse through the same actuators, the
F-86 design passing the characteristic-equation test that the printed one
fails (ERRATA: a root near +4.4), and its measured interaction within 10 %
of its own interaction transfer functions.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from flightsim.cli import main as cli
from flightsim.scenario import base as sc
from flightsim.scenario import discovery, reports
from flightsim.scenario import results as outcome
from flightsim.scenarios import afti_f16_scas as afti
from flightsim.scenarios import f86_glidepath_airspeed as f86
from flightsim.scenarios import harv_beta_p as harv
from flightsim.scenarios import x15_lateral_decoupling as x15

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def x15_quick():
    return x15.SCENARIO.execute(sc.RunOptions(quick=True))


@pytest.fixture(scope="module")
def f86_quick():
    return f86.SCENARIO.execute(sc.RunOptions(quick=True))


def value(result: outcome.ScenarioResult, name: str):
    return result.metric(name).value


# ------------------------------------------------------------------------------
def test_x15_quick_passes_with_its_claimed_numbers(x15_quick):
    r = x15_quick
    assert r.error is None and r.passed, r.table()
    # Gilbert on the plant with the actuators: relative degrees 2 + 2 (1 + 1 without); the robust
    # law's delay model adds one more per channel
    assert r.data["designs"]["augmented"]["d"] == [2, 2]
    assert r.data["designs"]["thesis"]["d"] == [1, 1]
    assert r.data["designs"]["delay"]["d"] == [3, 3]
    assert r.data["designs"]["robust"]["d"] == [4, 4]  # and the output integrals
    poles = np.array([complex(*z) for z in r.data["designs"]["augmented"]["closed_loop_poles"]])
    want = [*x15.PHI_ROOTS, x15.PHI_ACTUATOR_ROOT, *x15.BETA_ROOTS, x15.BETA_ACTUATOR_ROOT]
    for w in want:
        assert np.min(np.abs(poles - w)) < 1e-9 * max(1.0, abs(w))
    poles = np.array([complex(*z) for z in r.data["designs"]["delay"]["closed_loop_poles"]])
    want = [*x15.PHI_ROOTS, x15.DELAY_PHI_ROOT, *x15.BETA_ROOTS, x15.DELAY_BETA_ROOT,
            -1 / x15.DESIGN_DELAY_S, -1 / x15.DESIGN_DELAY_S]
    for w in want:
        assert np.min(np.abs(poles - w)) < 1e-9 * max(1.0, abs(w))
    poles = np.array([complex(*z) for z in r.data["designs"]["robust"]["closed_loop_poles"]])
    for w in [v for roots in x15.robust_roots().values() for v in roots]:
        assert np.min(np.abs(poles - w)) < 1e-6 * max(1.0, abs(w))  # triple roots: 1e-6
    # pass criteria at 1 deg, with margin (percent): the robust law is designed for 1.5 frames
    # (hold + one frame) and flown with the hold's half frame alone; its fast triple roots leave
    # the sampled loop's mismatch at ~0.002 % (sampled linear loop, delay_decoupling)
    assert value(r, "phi_step.interaction") < 0.02
    assert value(r, "beta_step.interaction") < 0.05
    # the delay-model law with Parashar's roots: about 1 %
    assert 0.5 < value(r, "delay.beta_step.interaction") < 1.5
    assert 0.5 < value(r, "augmented.beta_step.interaction") < 1.5  # the 200 Hz hold's share
    # the nonlinear flight matches its linear prediction (sample-and-hold included) closely
    assert abs(value(r, "beta_step.interaction") - value(r, "beta_step.interaction_linear")) < 0.05
    assert value(r, "beta_step.tracking_rms") < 0.05 and value(r, "phi_step.tracking_rms") < 0.05
    # the command filters keep a 1 deg step well inside the 40 deg/s rate limit (30 dispersed)
    assert value(r, "beta_step.peak_surface_rate") < 20.0
    assert value(r, "phi_step.peak_surface_rate") < 20.0
    assert value(r, "beta_step.time_saturated") == 0.0
    # critically damped command filter before real triple roots: no overshoot to speak of
    assert value(r, "beta_step.overshoot") < 1.0
    # pitch-rate damper tuned for zeta 0.5 of a short period that has 0.01 alone
    pd = r.data["pitch_damper"]
    assert pd["short_period_damping_closed"] == pytest.approx(0.5, abs=1e-8)
    assert pd["short_period_damping_open"] == pytest.approx(0.0099, abs=2e-4)


def test_x15_ignoring_the_actuators_costs_an_order_of_magnitude(x15_quick):
    r = x15_quick
    aug = value(r, "augmented.beta_step.interaction")
    thesis = value(r, "thesis.beta_step.interaction")
    lag_only = value(r, "thesis.beta_step.interaction_linear")
    # actuator lag alone (linear prediction): ~20 %; with the rate limit at 1 deg: > 200 %
    assert 18.0 < lag_only < 23.0
    assert thesis > 200.0 and thesis > 100 * aug
    assert value(r, "thesis.beta_step.time_saturated") > 0.05


def test_x15_interaction_matrix_agrees_with_the_metrics(x15_quick):
    m = x15_quick.data["interaction_matrix.robust"]
    vals = np.array(m["values"])
    i_phi, i_beta = m["outputs"].index("phi"), m["outputs"].index("beta")
    j_phi, j_beta = m["commands"].index("phi"), m["commands"].index("beta")
    assert 100 * vals[i_phi, j_beta] == pytest.approx(value(x15_quick, "beta_step.interaction"))
    assert 100 * vals[i_beta, j_phi] == pytest.approx(value(x15_quick, "phi_step.interaction"))


@pytest.mark.slow
def test_x15_full_flight_settles_and_the_sweep_shows_interaction_growing(tmp_path):
    r = x15.SCENARIO.execute(sc.RunOptions(png_dir=tmp_path))
    assert r.passed, r.table()
    # 200 s: the robust law's integrators and fast roots have settled
    assert value(r, "phi_step.steady_state_error") < 0.01
    sw = r.data["sweep"]["robust"]
    inter = sw["beta_step.phi_over_beta"]
    # the command filters keep the surfaces off their rate limits: decoupled (linear, ~3e-6 of
    # the step) up to 7 deg; at 10 deg the surfaces reach a limit and the interaction grows
    assert max(inter[:5]) < 1e-4 and inter[5] > 10 * max(inter[:5])
    assert value(r, "sweep.largest_decoupled_step") == 10.0
    assert sw["status"] == ["ok"] * 6
    # the thesis's law: the 60 % overshoot of Parashar's beta roots takes a 7 deg step past the
    # 10 deg envelope
    th = r.data["sweep"]["thesis"]["status"]
    assert th[:4] == ["ok"] * 4 and "envelope" in th[4]
    assert len(r.pngs) == 5 and all(Path(p).stat().st_size > 10_000 for p in r.pngs)


# ------------------------------------------------------------------------------ F-86
def test_f86_quick_passes_and_the_printed_design_fails_the_test(f86_quick):
    r = f86_quick
    assert r.error is None and r.passed, r.table()
    assert value(r, "design.characteristic_equation_test") is True
    assert value(r, "printed_design.characteristic_equation_test") is False
    # ERRATA: the printed c22 = +7.5(1.2p+1)/(.02p+1) puts a root of 1 + Y_o2 near +4.4 (4.42 from
    # the document's own data; this aircraft's exact linearization, which keeps the elevator's
    # drag, moves it by 2 %); the controller entered as printed (darcy_printed) also has c'12's
    # printed gain, 2.045 where the a-bar give about -31: a second right-half-plane root near +0.05
    pr = r.data["printed_design"]
    loop = [complex(*z) for z in pr["loop_roots_channel_2"] if z[0] > 0]
    assert len(loop) == 1 and loop[0].real == pytest.approx(4.42, rel=0.04)
    rhp = pr["rhp_roots"]
    assert len(rhp) == 2 and rhp[1] == pytest.approx(loop[0].real, rel=0.03)
    assert rhp[0] == pytest.approx(0.052, abs=0.01)
    assert "c22" in pr["why"] and "c'12" in pr["why"]
    # the design's slowest root: the lightly damped slow mode (Darcy & Forbes Figs 12-13)
    assert -0.01 < value(r, "design.sampled_slowest_decay") < -0.003


def test_f86_interaction_within_its_design_prediction(f86_quick):
    r = f86_quick
    for ch in f86.CHANNELS:
        assert value(r, f"{ch}_step.interaction_ratio") == pytest.approx(1.0, abs=0.02)
        assert value(r, f"{ch}_step.time_saturated") == 0.0
        assert value(r, f"{ch}_step.tracking_rms") < 1.0
    # the steps are small because the document's gains are high (c'11: 10 throttle per ft/s)
    assert 0.005 < value(r, "airspeed_step.amplitude") < 0.03
    assert 0.01 < value(r, "glide_path_step.amplitude") < 0.1
    # operational steps saturate the throttle and the measured interaction leaves the prediction
    assert value(r, "operational.airspeed_step.time_saturated") > 1.0
    assert value(r, "operational.airspeed_step.interaction_ratio") > 5.0


def test_f86_design_plant_is_the_flown_plant():
    """S and T from the file around A-bar equal the linearization with the servo, engine and
    transducer states: the design sees the plant the runner flies."""
    from flightsim.core.model import load_aircraft
    from flightsim.core.params import build

    tp = f86.reference_trim(build(load_aircraft("f86")))
    d = f86.bh_design(tp)
    flown = f86.flown_plant(tp).sys
    w = 1j * np.array([0.01, 0.3, 2.0, 20.0])
    P, Q = d.plant()(w), flown(w)
    assert np.max(np.abs(P - Q)) < 1e-8 * np.max(np.abs(Q))


# ------------------------------------------------------------------------------ Hess: AFTI F-16, HARV
@pytest.fixture(scope="module")
def afti_quick():
    return afti.SCENARIO.execute(sc.RunOptions(quick=True))


@pytest.fixture(scope="module")
def harv_quick():
    return harv.SCENARIO.execute(sc.RunOptions(quick=True))


def test_afti_scas_on_the_identified_f16_reproduces_hess_loops(afti_quick):
    r = afti_quick
    assert r.error is None and r.passed, r.table()
    # on the linearization of aircraft/afti_f16.toml, Hess's loops as on his eq 17 model:
    # p loop near 4 rad/s with 90 deg (ERRATA: G1's sign), a_y loop ~1 rad/s (NMP zero at 6.11)
    assert value(r, "design.loop1.crossover") == pytest.approx(3.97, abs=0.01)
    assert value(r, "design.loop1.phase_margin") == pytest.approx(90.2, abs=0.2)
    assert value(r, "design.loop2.crossover") == pytest.approx(1.14, abs=0.01)
    # the bank angle is the one neutral mode the roll-rate SCAS leaves (actuators included)
    assert abs(value(r, "flown_plant.rightmost_root")) < 1e-9
    # a 1 deg/s doublet is linear: the nonlinear flight is its prediction
    assert value(r, "doublet.tracking_rms") < 0.01
    assert value(r, "doublet.off_axis.ay_vs_linear") < 0.1
    # Fig. 2: under 1 ft/s^2 of side acceleration per deg/s of roll rate (37.6 per rad/s)
    assert 0.5 < value(r, "doublet.off_axis.ay") * x15.DEG < 0.8


def test_harv_design_flies_and_its_spiral_is_reported(harv_quick):
    r = harv_quick
    assert r.error is None and r.passed, r.table()
    assert value(r, "design.loop1.crossover") == pytest.approx(5.71, abs=0.01)
    assert value(r, "design.loop1.phase_margin") == pytest.approx(59.8, abs=0.1)
    # the Dutch-roll approximation has no bank angle; with it, the closed loop keeps a slow
    # spiral divergence (doubling in about 2 minutes), not judged over a 10-20 s flight
    z = value(r, "flown_plant.rightmost_root")
    assert 0.001 < z < 0.02
    assert "divergent, doubling in" in r.metric("flown_plant.rightmost_root").description
    # judged: the time to double, ln 2 / sigma, against MIL-F-8785C's Level 1 minimum (20 s)
    m = r.metric("spiral.time_to_double")
    assert m.value == pytest.approx(math.log(2) / z, rel=1e-12)
    assert m.limit == 20.0 and m.kind == "min" and m.passed
    assert value(r, "doublet.tracking_rms") < 0.01
    assert value(r, "doublet.off_axis.beta_vs_linear") < 0.1
    assert value(r, "doublet.time_saturated") == 0.0


# ------------------------------------------------------------------------------ machinery
def test_discovery_finds_the_scenarios_by_module_name():
    found = discovery.discover()
    assert {"x15-lateral-decoupling", "f86-glidepath-airspeed", "afti-f16-scas",
            "harv-beta-p"} <= set(found)
    assert "_common" not in discovery.scenario_modules() and "_sequential" not in discovery.scenario_modules()
    assert discovery.get("x15_lateral_decoupling") is found["x15-lateral-decoupling"]
    with pytest.raises(outcome.ScenarioError, match="unknown scenario 'nope'; known: .*x15-lateral"):
        discovery.get("nope")
    assert "aircraft: X-15" in found["x15-lateral-decoupling"].header()


def test_metric_verdicts_and_reports():
    r = outcome.ScenarioResult("demo", "Demo", "what it verifies")
    r.add("a", 1.5, 2.0, unit="%")
    r.add("b", 3.0, 2.0, unit="%", description="too big")
    r.add("c", 0.4, 0.5, kind="min")
    r.add("d", True, kind="true")
    r.add("e", float("nan"), 1.0)
    r.add("f", 7.0)
    assert [m.passed for m in r.metrics] == [True, False, False, True, False, None]
    assert not r.passed and [m.name for m in r.failures] == ["b", "c", "e"]
    text = r.table()
    assert "FAIL" in text and "demo: FAILED (3 over their limits)" in text
    d = reports.results_json([r])
    assert d["passed"] is False
    assert d["scenarios"]["demo"]["metrics"]["b"] == {
        "value": 3.0, "limit": 2.0, "kind": "max", "passed": False, "unit": "%",
        "description": "too big"}
    assert d["scenarios"]["demo"]["metrics"]["e"]["value"] == "nan"
    root = ET.fromstring(reports.junit_xml([r]))
    suite = root.find("testsuite")
    assert suite.get("name") == "demo" and suite.get("tests") == "5" and suite.get("failures") == "3"
    failed = [c.get("name") for c in suite.findall("testcase") if c.find("failure") is not None]
    assert failed == ["b", "c", "e"]
    with pytest.raises(outcome.ScenarioError, match="kind"):
        outcome.Metric("x", 1.0, kind="between")


def test_a_scenario_that_raises_reports_an_error(tmp_path):
    bad = tmp_path / "broken.py"
    bad.write_text("from flightsim.scenario.base import Scenario\n"
                   "class B(Scenario):\n    name = 'broken'\n"
                   "    def run(self, options):\n        raise RuntimeError('boom')\n"
                   "SCENARIO = B()\n")
    with pytest.raises(outcome.ScenarioError, match="a script path"):  # a script only when allowed
        discovery.get(str(bad))
    r = discovery.get(str(bad), allow_script=True).execute(sc.RunOptions())
    assert not r.passed and r.error == "RuntimeError: boom"
    case = ET.fromstring(reports.junit_xml([r])).find("testsuite/testcase")
    assert case.find("error").get("message") == "RuntimeError: boom"


def test_progress_is_quiet_off_a_terminal_and_in_ci(monkeypatch):
    class Tty:
        def __init__(self):
            self.text = ""

        def isatty(self):
            return True

        def write(self, s):
            self.text += s

        def flush(self):
            pass

    monkeypatch.delenv("CI", raising=False)
    t = Tty()
    p = sc.Progress(stream=t)
    p.start(3, "a")
    p.step("b")
    p.done()
    assert p.enabled and "[1/3] b" in t.text
    monkeypatch.setenv("CI", "true")
    t2 = Tty()
    q = sc.Progress(stream=t2)
    q.start(3, "a")
    q.step("b")
    assert not q.enabled and t2.text == ""
    monkeypatch.delenv("CI")
    assert not sc.Progress(stream=__import__("io").StringIO()).enabled


# ------------------------------------------------------------------------------ command line
def test_validate_writes_json_and_junit_and_exits_zero(tmp_path, capsys):
    js, ju = tmp_path / "v.json", tmp_path / "v.xml"
    rc = cli.main(["validate", "f86-glidepath-airspeed", "--quick", "--json", str(js),
                   "--junit", str(ju)])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "f86-glidepath-airspeed  pass" in out and "1 passed, 0 failed" in out
    d = json.loads(js.read_text())
    s = d["scenarios"]["f86-glidepath-airspeed"]
    assert d["passed"] is True and s["passed"] is True
    m = s["metrics"]["glide_path_step.interaction_ratio"]
    assert m["limit"] == 1.1 and m["passed"] is True and 0.98 < m["value"] < 1.02
    suite = ET.parse(ju).getroot().find("testsuite")
    assert suite.get("failures") == "0" and int(suite.get("tests")) >= 8


def test_validate_exits_non_zero_on_a_failure(tmp_path, capsys):
    path = tmp_path / "always_fails.py"
    path.write_text("from flightsim.scenario.base import Scenario\n"
                    "class F(Scenario):\n    name = 'always-fails'\n    title = 'fails'\n"
                    "    def run(self, options):\n        r = self.new_result()\n"
                    "        r.add('x', 3.0, 1.0)\n        return r\n"
                    "SCENARIO = F()\n")
    ju = tmp_path / "f.xml"
    rc = cli.main(["validate", str(path), "--junit", str(ju), "--json"])
    cap = capsys.readouterr()
    assert rc == 1
    assert json.loads(cap.out)["passed"] is False  # JSON on stdout, the table on stderr
    assert "always-fails  FAIL" in cap.err
    assert ET.parse(ju).getroot().get("failures") == "1"


def test_fly_bad_input_exits_2(capsys):
    assert cli.main(["fly", "no-such-scenario"]) == 2
    assert "unknown scenario 'no-such-scenario'" in capsys.readouterr().err
    assert cli.main(["fly", "x15-lateral-decoupling", "--sweep", "abc", "--no-rrd"]) == 2
    assert "--sweep 'abc'" in capsys.readouterr().err
    assert cli.main(["fly", "x15-lateral-decoupling", "--bogus"]) == 2


def test_fly_lists_the_scenarios(capsys):
    assert cli.main(["fly"]) == 0
    out = capsys.readouterr().out
    assert "x15-lateral-decoupling" in out and "f86-glidepath-airspeed" in out


def test_fly_writes_pngs_and_one_merged_recording(tmp_path, capsys):
    rrd = tmp_path / "f86.rrd"
    rc = cli.main(["fly", "f86-glidepath-airspeed", "--quick", "--rrd", str(rrd), "--png",
                   str(tmp_path / "png")])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "F-86 glide path and airspeed" in out and "f86-glidepath-airspeed: PASSED" in out
    pngs = sorted(p.name for p in (tmp_path / "png").glob("*.png"))
    assert pngs == ["f86-glidepath-airspeed-linear-range-steps.png",
                    "f86-glidepath-airspeed-operational-steps.png"]
    assert rrd.is_file() and rrd.stat().st_size > 100_000
    # one file, four recordings (one per flight), each with its blueprint
    proc = subprocess.run([sys.executable, "-m", "rerun", "rrd", "print", str(rrd)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    stores = set(re.findall(r'store_id: StoreId\(\s*(\w+),\s*"[^"]*",\s*"([^"]+)"', proc.stdout))
    kinds = [k for k, _ in stores]
    assert kinds.count("Recording") == 4 and kinds.count("Blueprint") == 4, sorted(stores)


@pytest.mark.slow
def test_scenario_runs_as_a_script_with_json():
    proc = subprocess.run([sys.executable, str(ROOT / "scenarios" / "f86_glidepath_airspeed.py"),
                           "--quick", "--no-rrd", "--json"], capture_output=True, text=True,
                          timeout=300, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    d = json.loads(proc.stdout)
    assert d["name"] == "f86-glidepath-airspeed" and d["passed"] is True
    assert math.isclose(d["metrics"]["glide_path_step.interaction_ratio"]["limit"], 1.1)
