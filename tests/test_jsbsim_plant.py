"""JSBSim as a second plant: the same autopilots fly JSBSim aircraft through the same runner.

* Exported seed aircraft (X-15 with the scenario's Gilbert law, F-86 with an LQI law on
  the airspeed transducer and the flight-path angle) fly on JSBSim and on our nonlinear
  plant. JSBSim applies each command one frame late; with that delay given to our
  runner too (an autopilot wrapper that returns the previous frame's output, at one
  simulation step per control frame) the two flights are the same problem, and they
  agree to the integrators' difference (JSBSim's Adams-Bashforth 4 against our RK4 at
  the same step). Without it the difference is first order in the step.
* JSBSim's stock X15 (two edits: a trimmed stabilizer and a thrust throttleable from
  zero, :func:`flightsim.jsbsim.stock_x15.write_stock_x15`) is trimmed by FGTrim at
  Parashar's speed and dynamic pressure, its controls are mapped from its FCS, and the
  X-15 decoupler designed on our model flies it.
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path

import control as ct
import numpy as np
import pytest
import scipy.signal

os.environ.setdefault("JSBSIM_DEBUG", "0")

from flightsim.analysis.linearize import linearize  # noqa: E402
from flightsim.autopilots import falb_wolovich as fw  # noqa: E402
from flightsim.autopilots.base import Autopilot  # noqa: E402
from flightsim.autopilots.linear_autopilot import LinearAutopilot  # noqa: E402
from flightsim.closedloop.flight import fly  # noqa: E402
from flightsim.closedloop.preflight import FlightError  # noqa: E402
from flightsim.closedloop.profiles import Step  # noqa: E402
from flightsim.core.model import load_aircraft  # noqa: E402
from flightsim.core.params import Environment, build  # noqa: E402
from flightsim.jsbsim.plant import JSBSimPlantError, exported_plant  # noqa: E402
from flightsim.jsbsim.runner import fly_jsbsim  # noqa: E402
from flightsim.jsbsim.stock_linear import lateral_model  # noqa: E402
from flightsim.jsbsim.stock_start import StockTrim  # noqa: E402
from flightsim.jsbsim.stock_trim import trim_stock_x15  # noqa: E402
from flightsim.jsbsim.stock_x15 import stock_x15_plant  # noqa: E402
from flightsim.scenario import plant as cli_plant  # noqa: E402
from flightsim.scenarios.x15_lateral_decoupling import (  # noqa: E402
    BETA_ROOTS,
    PHI_ROOTS,
    SIGNALS,
    lateral_laws,
    pitch_damper_gain,
    reference_trim,
)

pytestmark = pytest.mark.jsbsim
DEG = math.pi / 180.0


class FramesLate(Autopilot):
    """An autopilot that returns its output of ``frames`` frames before (the trim, zero, before
    the first): JSBSim's command delay (one frame), and more, on our runner."""

    def __init__(self, inner: Autopilot, frames: int = 1):
        super().__init__(inner.measurements, inner.commands, inner.effectors, inner.rate_hz,
                         name=f"{inner.name}+{frames}-frames-late")
        self.inner, self.frames = inner, frames

    def reset(self, operating_point):
        self.inner.reset(operating_point)
        self.queue = [np.zeros(len(self.effectors))] * self.frames

    def update(self, t, measurements, commands):
        self.queue.append(np.asarray(self.inner.update(t, measurements, commands), dtype=float))
        return self.queue.pop(0)


def OneFrameLate(inner: Autopilot) -> FramesLate:
    return FramesLate(inner, 1)


def excursion_error(a, b, name: str, floor: float = 0.0) -> float:
    """Largest |ours - JSBSim| of a column over its largest excursion from the start (at least ``floor``)."""
    x, y = a.log[name], b.log[name]
    return float(np.max(np.abs(x - y)) / max(np.max(np.abs(x - x[0])), floor))


# ------------------------------------------------------------------------------ fixtures
TOOLS = Path(__file__).resolve().parents[1] / "tools"


@pytest.fixture(scope="module")
def x15():
    params = build(load_aircraft("x15"))
    tp = reference_trim(params)
    k_q, _, _ = pitch_damper_gain(tp)
    return params, tp, lateral_laws(tp, k_q)


@pytest.fixture(scope="module")
def f86():
    """The F-86 at Darcy & Forbes's condition with the benchmark's LQI law (tools/bench.py):
    airspeed (the 0.2 s transducer) and flight-path angle commands, elevator and throttle."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("_flightsim_bench", TOOLS / "bench.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    params, tp, ap, _ = bench.f86_setup(100.0)
    return params, tp, ap


@pytest.fixture(scope="module")
def stock():
    plant = stock_x15_plant(1 / 400)
    yield plant, trim_stock_x15(plant)
    plant.close()


# ------------------------------------------------------------------------------ exported seed aircraft
@pytest.mark.parametrize("channel", ["phi", "beta"])
def test_exported_x15_is_our_flight_with_the_command_one_frame_late(x15, channel):
    """The scenario's Gilbert law (with actuators), 1 deg steps, 200 Hz, one step per frame.

    Agreement of beta and phi to 2e-4 of the step, of the rates and surfaces to 5e-4 of their
    excursion: what remains is Adams-Bashforth 4 against RK4 at 5 ms (measured at most 1.6e-4
    of the step on the angles, 2.8e-4 of the excursion on p, r and the surfaces).
    """
    params, tp, laws = x15
    ap = laws["augmented"].autopilot
    cmd = {channel: Step(1 * DEG, 1.0)}
    ours = fly(params, tp, OneFrameLate(ap), cmd, 6.0, ap.dt, signals=SIGNALS)
    js = fly_jsbsim(params, tp, ap, cmd, 6.0, ap.dt, signals=SIGNALS)
    assert js.completed and js.meta["plant"] == "jsbsim" and js.meta["command_delay_s"] == ap.dt
    assert js.log.columns() == ours.log.columns() and js.t.shape == ours.t.shape
    for name in ("beta", "phi"):
        assert np.max(np.abs(ours[name] - js[name])) < 2e-4 * 1 * DEG, name
    for name in ("p", "r", "act_aileron", "act_rudder"):
        assert excursion_error(ours, js, name) < 5e-4, name
    np.testing.assert_allclose(js.response(channel)[-1], ours.response(channel)[-1], rtol=1e-3)


def test_an_output_delay_is_our_flight_with_the_command_that_much_later(x15):
    """``output_delay_steps`` (the campaign's computation delay on a JSBSim plant): two more
    frames on the exported X-15 is our own model flown with the command three frames late, to the
    tolerance of the one-frame comparison above; and the runner's delay flies the same bits as a
    law that returns its output two frames late."""
    params, tp, laws = x15
    ap = laws["augmented"].autopilot
    cmd = {"beta": Step(1 * DEG, 1.0)}
    ours = fly(params, tp, FramesLate(ap, 3), cmd, 6.0, ap.dt, signals=SIGNALS)
    js = fly_jsbsim(params, tp, ap, cmd, 6.0, ap.dt, signals=SIGNALS, output_delay_steps=2)
    assert js.completed and js.meta["command_delay_s"] == pytest.approx(3 * ap.dt, rel=1e-15)
    for name in ("beta", "phi"):
        assert np.max(np.abs(ours[name] - js[name])) < 2e-4 * 1 * DEG, name
    for name in ("p", "r", "act_aileron", "act_rudder"):
        assert excursion_error(ours, js, name) < 5e-4, name
    wrapped = fly_jsbsim(params, tp, FramesLate(ap, 2), cmd, 6.0, ap.dt, signals=SIGNALS)
    assert _same_flight(js, wrapped)


def _same_flight(a, b) -> bool:
    """The same flight, to what a restarted plant keeps of the flight before (the exported plant is
    cached and restarted at the trim: 1e-12 relative, test_exported_plant_reuse_and_refusals)."""
    scale = np.maximum(np.abs(a.log.X), 1.0)
    return a.log.X.shape == b.log.X.shape and np.max(np.abs(a.log.X - b.log.X) / scale) < 1e-12 \
        and np.max(np.abs(a.log.U - b.log.U)) < 1e-12


def test_a_fraction_of_a_frame_of_output_delay_is_whole_jsbsim_steps(x15):
    """At two JSBSim steps a frame, one step of output delay is half a frame: the beta step's
    off-axis peak lies between none and a frame's, at their mean within 3 % (the interaction grows
    linearly with the delay over a frame or two: 0.445, 0.994, 1.547 % for 0, 1, 2 frames on the
    stock X15, issue 18's note); two steps are a frame, the bits of a law one frame late."""
    params, tp, laws = x15
    ap = laws["augmented"].autopilot
    cmd = {"beta": Step(1 * DEG, 1.0)}
    peak = {}
    for d in (0, 1, 2):
        f = fly_jsbsim(params, tp, ap, cmd, 6.0, ap.dt / 2, signals=SIGNALS, output_delay_steps=d)
        peak[d] = np.max(np.abs(f["phi"] - f["phi"][0]))
        if d == 2:
            wrapped = fly_jsbsim(params, tp, FramesLate(ap, 1), cmd, 6.0, ap.dt / 2, signals=SIGNALS)
            assert _same_flight(f, wrapped)
    assert peak[0] < peak[1] < peak[2]
    assert peak[1] == pytest.approx(0.5 * (peak[0] + peak[2]), rel=0.03)
    for bad in (-1, 0.5, True):
        with pytest.raises(JSBSimPlantError, match="output_delay_steps"):
            fly_jsbsim(params, tp, ap, cmd, 0.1, ap.dt, signals=SIGNALS, output_delay_steps=bad)


def test_without_the_delay_the_difference_is_first_order_in_the_step(x15):
    """Our runner applies a command at once, JSBSim one frame later: halving the step halves it."""
    params, tp, laws = x15
    ap = laws["augmented"].autopilot
    cmd = {"beta": Step(1 * DEG, 0.5)}
    diffs = []
    for dt in (ap.dt / 2, ap.dt / 4):
        ours = fly(params, tp, ap, cmd, 3.0, dt, signals=SIGNALS)
        js = fly_jsbsim(params, tp, ap, cmd, 3.0, dt, signals=SIGNALS)
        diffs.append(np.max(np.abs(ours["beta"] - js["beta"])))
    assert 1.8 < diffs[0] / diffs[1] < 2.2
    assert diffs[0] < 0.03 * 1 * DEG  # 1.5 % of the step at 2.5 ms (measured)


def test_exported_f86_with_its_airspeed_transducer(f86):
    """LQI on airspeed (sensor, 0.2 s lag, computed beside JSBSim) and gamma: 5 ft/s and 1 deg steps."""
    params, tp, ap = f86
    cmd = {"airspeed": Step(5.0, 1.0), "gamma": Step(1 * DEG, 1.0)}
    ours = fly(params, tp, OneFrameLate(ap), cmd, 15.0, ap.dt)
    js = fly_jsbsim(params, tp, ap, cmd, 15.0, ap.dt)
    assert js.completed
    for name in ("V", "airspeed", "sens_airspeed", "gamma", "alpha", "q", "elevator", "eng_J47", "thrust",
                 "CL", "nz"):
        assert excursion_error(ours, js, name) < 3e-4, name  # measured <= 1.4e-4 (elevator) at 10 ms
    # JSBSim's alphadot is the previous frame's (explicit), ours the exact one: after the step they
    # differ by 1 % of alphadot's excursion, and so does the F-86's Cm through Cm_alphadot
    assert excursion_error(ours, js, "alphadot") < 2e-2
    assert excursion_error(ours, js, "Cm") < 3e-3
    # the throttle has no actuator: at the last row JSBSim shows the command written for the frame
    # after the end (our runner repeats the last one)
    thr_o, thr_j = ours["throttle"], js["throttle"]
    assert np.max(np.abs(thr_o[:-1] - thr_j[:-1])) < 3e-4 * np.max(np.abs(thr_o - thr_o[0]))
    np.testing.assert_array_equal(js["throttle"][:-1], np.clip(js["throttle_cmd"][:-1], 0.0, 1.0))
    # the transducer is 1 / (0.2 s + 1) on JSBSim's airspeed taken linear over each frame
    _, lagged, _ = scipy.signal.lsim(([1.0], [0.2, 1.0]), js["V"] - js["V"][0], js.t, interp=True)
    np.testing.assert_allclose(js["airspeed"] - js["V"][0], lagged, rtol=0, atol=1e-9 * 275.0)
    assert np.max(js["V"] - js["airspeed"]) > 0.1  # and lags it


def test_outputs_at_the_trim_are_ours(x15):
    """Row 0 on JSBSim's own numbers: air data, forces, coefficients and effectors equal ours."""
    params, tp, laws = x15
    ap = laws["thesis"].autopilot
    js = fly_jsbsim(params, tp, ap, None, 0.1, ap.dt / 2, signals=SIGNALS)
    ours = fly(params, tp, ap, None, 0.1, ap.dt / 2, signals=SIGNALS)
    for name in ours.log.columns():
        a, b = ours.log[name][0], js.log[name][0]
        scale = {"Fx": 1e4, "Fy": 1e4, "Fz": 1e4, "L": 1e5, "M": 1e5, "N": 1e5, "thrust": 1e4,
                 "north": 1.0, "east": 1.0, "down": 1.0, "h": 1.0}.get(name, 1.0)
        assert abs(a - b) <= 1e-7 * max(abs(a), scale), name
    assert js.trim["phi"] == pytest.approx(ours.trim["phi"], abs=1e-12)
    assert js.trim["aileron"] == ours.trim["aileron"]


class Watcher(Autopilot):
    """Measures many signals, moves the elevator a little (to make them change), returns the rest 0."""

    def __init__(self, measurements):
        super().__init__(measurements, [], ["elevator", "throttle"], 50.0)

    def reset(self, operating_point):
        pass

    def update(self, t, measurements, commands):
        return [0.002 * math.sin(2.0 * t), 0.0]


def test_measurements_are_the_logged_signals(f86, tmp_path):
    """What the autopilot is given (fast readers per frame) is what the log holds (built after)."""
    params, tp, _ = f86
    names = ["V", "h", "nz", "ax", "north", "down", "psi", "gamma", "act_elevator", "elevator", "airspeed",
             "sens_airspeed", "glide_path", "p_s", "r_s", "q", "u", "w", "CL", "q0"]
    f = fly_jsbsim(params, tp, Watcher(names), None, 4.0, 0.005)
    spf = f.meta["steps_per_frame"]
    rows = np.arange(0, len(f.t) - 1, spf)
    for j, name in enumerate(names):
        np.testing.assert_allclose(f.measured[rows, j], f.response(name)[rows], rtol=1e-12,
                                   atol=1e-12 * max(1.0, abs(f.trim[name])), err_msg=name)
    assert np.ptp(f.response("h")) > 0.1 and np.ptp(f.response("CL")) > 1e-3
    # and a recording of it works as of our flights
    from flightsim.recording.finished import record_closed_loop

    record_closed_loop(f, tmp_path / "jsbsim.rrd")
    assert (tmp_path / "jsbsim.rrd").stat().st_size > 10_000


def test_exported_plant_reuse_and_refusals(x15):
    params, tp, laws = x15
    ap = laws["thesis"].autopilot
    plant = exported_plant(params, ap.dt)
    try:
        a = fly_jsbsim(plant, tp, ap, {"phi": 0.01}, 1.0, signals=SIGNALS)
        b = fly_jsbsim(plant, tp, ap, {"phi": 0.01}, 1.0, signals=SIGNALS)
        # each flight starts at the trim again (the atmosphere re-matched to round-off)
        assert np.max(np.abs(a.log.X - b.log.X) / np.maximum(np.abs(a.log.X), 1.0)) < 1e-12
        with pytest.raises(JSBSimPlantError, match="loaded at 0.005 s"):
            fly_jsbsim(plant, tp, ap, None, 1.0, ap.dt / 2)
        with pytest.raises(JSBSimPlantError, match="'compiled' is refused|from Python"):
            fly_jsbsim(plant, tp, ap, None, 1.0, path="compiled")
        with pytest.raises(FlightError, match="not a control"):
            fly_jsbsim(plant, tp, LinearAutopilot.from_gains([[1.0]], [], ["phi"], ["spoiler"], 200.0),
                       None, 1.0)
        with pytest.raises(FlightError, match="trim_point: expected a TrimPoint"):
            fly_jsbsim(plant, "level", ap, None, 1.0)
    finally:
        plant.close()
    with pytest.raises(JSBSimPlantError, match="flat, calm Earth"):
        exported_plant(build(load_aircraft("x15"), Environment(wind_ned_ft_s=(10.0, 0.0, 0.0))))


# ------------------------------------------------------------------------------ JSBSim's stock X15
def test_stock_x15_trim_near_parashars_condition(stock):
    """FGTrim at 6,000 ft/s and 200 psf, level: alpha follows the stock lift curve (15.53 deg)."""
    plant, st = stock
    fl = st.flight
    assert fl["V_ft_s"] == pytest.approx(6000.0, rel=1e-9)
    assert fl["qbar_psf"] == pytest.approx(200.0, rel=1e-9)
    assert abs(fl["gamma_deg"]) < 1e-9
    assert 15.0 < fl["alpha_deg"] < 16.0
    assert 0.0 < fl["throttle"] < 0.2 and 0.0 < fl["stabilizer_trim"] < 1.0
    assert abs(fl["elevator_rad"]) < 1e-9  # the stabilizer carries the trim
    acc = st.accelerations
    assert max(abs(acc[k]) for k in ("udot-ft_sec2", "vdot-ft_sec2", "wdot-ft_sec2")) < 1e-3  # FGTrim's
    assert max(abs(acc[k]) for k in ("pdot-rad_sec2", "qdot-rad_sec2", "rdot-rad_sec2")) < 1e-4
    assert fl["weight_lbf"] == 14566.0  # stock empty weight 14,560 lb + 6 lb of fuel


def test_stock_x15_control_map(stock):
    """Gearing from the stock FCS (X15.xml): roll 20 x 0.42 x 0.027, yaw 250 x 0.082 x 0.04 rad per
    unit command; positive aileron rolls left as in our X-15, so it writes a negative JSBSim command."""
    plant, st = stock
    g = plant.meta["gearing_rad_per_unit_command"]
    assert g["aileron"] == pytest.approx(20 * 0.42 * 0.027, rel=1e-12)
    assert g["rudder"] == pytest.approx(250 * 0.082 * 0.04, rel=1e-12)
    assert g["elevator"] == pytest.approx(50 * 0.36 * 2.068 * 0.017, rel=0.02)  # scheduled gain at 0
    assert plant.meta["sign"] == {"aileron": -1.0, "rudder": 1.0, "elevator": 1.0}
    ch = plant.channels
    assert (ch["aileron"].command, ch["aileron"].position) == ("fcs/aileron-cmd-norm",
                                                               "fcs/left-aileron-pos-rad")
    # a +0.01 rad aileron through the map: the stock surface moves -0.01 rad and rolls left
    f = plant.fdm
    plant.start(st)
    f[ch["aileron"].command] = f[ch["aileron"].command] + ch["aileron"].gain * 0.01
    f.run_ic()
    assert f["fcs/left-aileron-pos-rad"] == pytest.approx(-0.01, rel=1e-9)
    assert f["moments/l-aero-lbsft"] < 0 and f["accelerations/pdot-rad_sec2"] < 0


def test_stock_x15_flies_the_decoupler_designed_on_our_model(x15, stock):
    """Parashar's design (Falb-Wolovich, our stability-axis linearization, no actuators) on JSBSim's
    X15, 1 deg steps at 200 Hz: the sideslip is tracked, the roll is not decoupled from it."""
    params, tp, laws = x15
    plant, st = stock
    ap = laws["thesis"].autopilot
    fb = fly_jsbsim(plant, st, ap, {"beta": Step(1 * DEG, 1.0)}, 10.0, signals=SIGNALS)
    assert fb.completed and fb.meta["jsbsim"]["kind"] == "stock"
    assert fb.response("beta")[-1] == pytest.approx(1 * DEG, rel=0.15)
    assert fb.response("phi")[-1] > 30 * DEG  # it rolls away: a steady roll rate of ~6 deg/s
    assert 4 * DEG < fb.response("p")[-1] < 8 * DEG
    fp = fly_jsbsim(plant, st, ap, {"phi": Step(1 * DEG, 1.0)}, 10.0, signals=SIGNALS)
    assert np.max(np.abs(fp.response("beta"))) < 1e-3 * 1 * DEG  # no sideslip on a roll command
    assert 0.0 < fp.response("phi")[-1] < 0.05 * 1 * DEG  # but hardly any roll either (weak aileron)
    with pytest.raises(JSBSimPlantError, match="another plant"):
        fly_jsbsim(plant, StockTrim({}, {}, {}, {}, {}, plant_id=0), ap, None, 1.0)


def test_jsbsim_lateral_model_of_the_exported_x15_is_ours(x15):
    """FGLinearization of the exported X-15, in stability axes: our exact linearization to 1e-9."""
    params, tp, _ = x15
    ours = linearize(tp, states="parashar", inputs=["aileron", "rudder"])
    plant = exported_plant(params, 1 / 400)
    try:
        js = lateral_model(plant, tp)
    finally:
        plant.close()
    assert js.state_labels == ours.states == ["beta", "phi", "p", "r"]
    np.testing.assert_allclose(js.A, ours.A, rtol=0, atol=1e-9)  # measured 1.5e-10
    np.testing.assert_allclose(js.B, ours.B, rtol=0, atol=1e-9 * 26.7)  # measured 6e-10
    with pytest.raises(JSBSimPlantError, match="axes"):
        lateral_model(plant, tp, axes="wind")


def test_stock_x15_lateral_model_and_the_closed_loop_there(x15, stock):
    """JSBSim's X15 (dampers in): spiral +0.0093, roll -2.00, Dutch roll -0.815 +- 2.20j; our design
    moves the Dutch roll but leaves the roll-angle mode at +0.0008 (Parashar's -0.0346 on ours)."""
    _, _, laws = x15
    plant, st = stock
    js = lateral_model(plant, st)
    ev = np.sort_complex(np.linalg.eigvals(js.A))
    want = np.sort_complex(np.array([0.0093, -2.0042, -0.8151 + 2.1996j, -0.8151 - 2.1996j]))
    np.testing.assert_allclose(ev, want, atol=2e-4)
    d = laws["thesis"].design
    cl = np.linalg.eigvals(js.A + js.B @ d.F)
    slow = cl[np.argmin(np.abs(cl))]
    assert 0.0 < slow.real < 0.002 and abs(slow.imag) == 0.0  # measured +0.0008: neutral in phi
    assert np.all(np.delete(cl, np.argmin(np.abs(cl))).real < -1.0)
    # designed on JSBSim's own model instead (its control side force left out, as the thesis's
    # model has none): Parashar's roots on the full JSBSim model to 0.004
    plant_z = ct.ss(js.A, np.vstack([np.zeros((1, 2)), js.B[1:]]), np.eye(4)[[1, 0]], 0,
                    states=js.state_labels, inputs=js.input_labels, outputs=["phi", "beta"])
    dj = fw.design(plant_z, {"phi": list(PHI_ROOTS), "beta": list(BETA_ROOTS)},
                   dc_gain={"phi": 1.0, "beta": 1.0})
    cl_j = np.sort_complex(np.linalg.eigvals(js.A + js.B @ dj.F))
    np.testing.assert_allclose(cl_j, np.sort_complex(np.array([*PHI_ROOTS, *BETA_ROOTS])), atol=5e-3)
    k = np.hstack([dj.G, dj.F])
    ap = LinearAutopilot.from_gains(k, ["phi", "beta"], ["beta", "phi", "p", "r"], ["aileron", "rudder"],
                                    200.0)
    fp = fly_jsbsim(plant, st, ap, {"phi": Step(1 * DEG, 1.0)}, 30.0, signals=SIGNALS)
    fb = fly_jsbsim(plant, st, ap, {"beta": Step(1 * DEG, 1.0)}, 30.0, signals=SIGNALS)
    assert fp.response("phi")[-1] == pytest.approx((1 - math.exp(-0.0346 * 29.0)) * DEG, rel=0.03)
    assert np.max(np.abs(fp.response("beta"))) < 1e-3 * DEG
    assert fb.response("beta")[-1] == pytest.approx(1 * DEG, rel=0.01)
    # the side force it left out couples phi in, slowly (through the 29 s phi root): 0.081 deg at 30 s
    assert 0.03 * DEG < np.max(np.abs(fb.response("phi"))) < 0.15 * DEG


def test_stock_x15_refusals(stock):
    plant, _ = stock
    with pytest.raises(JSBSimPlantError, match="speed_ft_s"):
        trim_stock_x15(plant, speed_ft_s=-1.0)
    with pytest.raises(JSBSimPlantError, match="positive step"):
        stock_x15_plant(0.0)


# ------------------------------------------------------------------------------ CLI hook
def test_plant_option_selects_the_runner():
    parser = argparse.ArgumentParser()
    cli_plant.add_plant_option(parser)
    assert cli_plant.select_plant(parser.parse_args([])) is fly
    assert cli_plant.select_plant(parser.parse_args(["--plant", "jsbsim"])) is fly_jsbsim
    with pytest.raises(SystemExit):
        parser.parse_args(["--plant", "xplane"])
    with pytest.raises(cli_plant.PlantChoiceError, match="nonlinear, jsbsim"):
        cli_plant.select_plant(argparse.Namespace(plant="xplane"))


@pytest.mark.jsbsim
def test_scenario_flies_on_the_jsbsim_plant_when_asked():
    # `flightsim fly NAME --plant jsbsim`: the same scenario, its flights on the exported aircraft
    from flightsim.scenario import base as sc
    from flightsim.scenario import discovery

    r = discovery.get("x15-lateral-decoupling").execute(sc.RunOptions(quick=True, plant="jsbsim"))
    assert r.error is None, r.error
    assert any(n.startswith("plant: jsbsim") for n in r.notes)
    d = r.to_dict()
    assert "beta_step.interaction" in str(d)
