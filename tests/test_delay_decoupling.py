"""The delay-model decoupling law (autopilots/delay_decoupling.py) against closed forms.

* Nominal decoupling: on the plant with the modelled delay the closed loop is diagonal, each
  channel lambda / psi(s) with psi the requested roots (checked pointwise in frequency against
  the product over the roots), and the controller that runs the delay model gives the same
  closed loop when the plant has a real first-order lag of tau in front (an interconnection
  built here, independently of the design's own closed loop).
* Margins of an integrator plant x' = u with the law: L(s) = a (tau s + 1) / (s (tau s + 1 +
  a tau)) in closed form (derived in the test), its delay margin and balanced disk margin
  computed here from the formula, against autopilots/margins.py.
* The sampled linear loop: the design's modelled delay cancels the interaction it was designed
  for (one frame plus the hold's half), and the X-15 scenario passes on JSBSim (a frame late).
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest
from flightsim.analysis.linearize import linearize
from flightsim.autopilots import delay_decoupling as dd
from flightsim.core.model import load_aircraft
from flightsim.core.params import build
from flightsim.scenarios import x15_lateral_decoupling as x15

TAU = 0.0075
PHI = [-0.0346, -0.693, -60.0]
BETA = [-0.346 + 3.14j, -0.346 - 3.14j, -5.0]


@pytest.fixture(scope="module")
def plant():
    tp = x15.reference_trim(build(load_aircraft("x15")))
    return linearize(tp, states=x15.LAT + x15.ACT, axes="stability", inputs=["aileron", "rudder"],
                     outputs=["phi", "beta"]).sys


@pytest.fixture(scope="module")
def law(plant):
    return dd.design(plant, {"phi": PHI, "beta": BETA}, TAU, dc_gain={"phi": 1.0, "beta": 1.0})


def _closed_form(roots, w):
    """lambda / psi(jw) with unit dc gain: prod(-r) / prod(jw - r)."""
    s = 1j * w
    num = np.prod([-complex(r) for r in roots])
    return num / np.prod([s - r for r in roots], axis=0)


def _response(sys_, w):
    return np.array([sys_(1j * x) for x in w])  # (N, outputs, inputs)


def test_nominal_closed_loop_is_diagonal_with_the_requested_channels(law):
    w = np.logspace(-3, 3, 40)
    H = _response(law.closed_loop(delay=True), w)
    want = {0: _closed_form([*PHI, -1 / TAU], w), 1: _closed_form([*BETA, -1 / TAU], w)}
    for i in range(2):
        np.testing.assert_allclose(H[:, i, i], want[i], rtol=1e-7)
        # off-diagonal against the channels' unit dc gain: round-off only
        assert np.max(np.abs(H[:, i, 1 - i])) < 1e-10


def test_the_controller_runs_the_delay_model_it_was_designed_with(plant, law):
    # the bare plant with a real first-order lag of tau in front of each input, closed by the
    # controller (its own delay-model states), built as an interconnection here
    lag = ct.ss(-np.eye(2) / TAU, np.eye(2) / TAU, np.eye(2), np.zeros((2, 2)),
                inputs=["u_a", "u_r"], outputs=["aileron", "rudder"], name="lag")
    P = ct.ss(plant.A, plant.B, np.eye(plant.nstates), np.zeros((plant.nstates, 2)),
              inputs=["aileron", "rudder"], outputs=list(plant.state_labels), name="P")
    K = law.controller()
    K = ct.ss(K.A, K.B, K.C, K.D, inputs=list(K.input_labels), outputs=["u_a", "u_r"], name="K")
    cl = ct.interconnect([lag, P, K], inputs=["phi_cmd", "beta_cmd"], outputs=["phi", "beta"])
    w = np.logspace(-2, 2.5, 25)
    H = _response(cl, w)
    np.testing.assert_allclose(H[:, 0, 0], _closed_form([*PHI, -1 / TAU], w), rtol=1e-6)
    np.testing.assert_allclose(H[:, 1, 1], _closed_form([*BETA, -1 / TAU], w), rtol=1e-6)
    assert np.max(np.abs(H[:, 0, 1])) < 1e-8 and np.max(np.abs(H[:, 1, 0])) < 1e-8


def test_integrator_plant_margins_against_the_closed_form():
    a, tau = 2.0, 0.05
    P = ct.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]], states=["x"], inputs=["u"], outputs=["x"])
    law = dd.design(P, {"x": [-a]}, tau, dc_gain={"x": 1.0})
    # the law: u = -a x - a tau d + g v (psi = (s + a)(s + 1/tau)), so at the plant input
    # L(s) = a (tau s + 1) / (s (tau s + 1 + a tau))
    np.testing.assert_allclose(law.design.F, [[-a, -a * tau]], rtol=1e-12)

    def L(s):
        return a * (tau * s + 1) / (s * (tau * s + 1 + a * tau))

    # crossover: a^2 (1 + w^2 tau^2) = w^2 ((1 + a tau)^2 + w^2 tau^2), a quadratic in w^2
    c = (1 + a * tau) ** 2 - a * a * tau * tau
    w2 = (-c + math.sqrt(c * c + 4 * tau * tau * a * a)) / (2 * tau * tau)
    wc = math.sqrt(w2)
    assert abs(L(1j * wc)) == pytest.approx(1.0, rel=1e-12)
    dm_closed = (np.angle(L(1j * wc)) + math.pi) / wc
    w = np.logspace(-3, 4, 200_001)
    alpha_closed = 1.0 / np.max(np.abs(1.0 / (1.0 + L(1j * w)) - 0.5))
    rb = law.robustness()
    per, alls = rb.delay_margins()
    assert alls.delay_margin_s == pytest.approx(dm_closed, rel=1e-6)
    assert rb.disk_margins().all_loops.alpha == pytest.approx(alpha_closed, rel=1e-5)


def test_the_search_ranks_by_the_worst_interaction(plant):
    c = dd.search(plant, {"phi": PHI[:2], "beta": BETA[:2]}, {"phi": [-20.0, -60.0], "beta": [-5.0]},
                  [0.005, TAU], 1 / x15.RATE_HZ, 10.0, [0.0, 2.0], {"phi": 1.0, "beta": 1.0},
                  commands=["beta"])
    assert len(c) == 4
    worst = [x.worst for x in c]
    assert worst == sorted(worst)
    # a faster phi root shortens the phi channel's answer to a mistimed aileron: less
    # interaction per frame of delay mismatch (the hold's half frame against the model's tau)
    by = {(x.extra_roots["phi"], x.tau_s): x for x in c}
    assert by[(-60.0, 0.005)].interaction[0.0] < by[(-20.0, 0.005)].interaction[0.0]
    # the choice: within the tolerance of the best worst case, the largest disk margin
    pick = dd.choose(c, 0.002)
    near = [x for x in c if x.worst <= c[0].worst + 0.002]
    assert pick in near and round(pick.disk_alpha, 3) == max(round(x.disk_alpha, 3) for x in near)


def test_sampled_loop_with_the_designed_delay_is_decoupled(plant, law):
    # regression values (this code's sampled linear loop, 30 s): designed for 1.5 frames, flown
    # with 1 frame of computation delay plus the hold's half frame, the off-axis peak is 0.15 %
    # of the step, with none 0.94 %; today's law (no delay model, -20 phi root) gives 2.80 % a
    # frame late, as the JSBSim plant measures (2.85 %, issue 19)
    dt = 1 / x15.RATE_HZ
    one = dd.sampled_step_peaks(plant, law.controller(), dt, 30.0, 1.0, 1, commands=["beta"])
    none = dd.sampled_step_peaks(plant, law.controller(), dt, 30.0, 0.0, 1, commands=["beta"])
    assert 100 * one["beta"]["phi"] == pytest.approx(0.149, abs=0.01)
    assert 100 * none["beta"]["phi"] == pytest.approx(0.94, abs=0.02)
    assert 100 * one["beta"]["phi"] < 100 * none["beta"]["phi"] / 5


@pytest.mark.jsbsim
def test_x15_scenario_passes_on_the_jsbsim_plant():
    from flightsim.scenario import base as sc
    from flightsim.scenario import discovery

    r = discovery.get("x15-lateral-decoupling").execute(sc.RunOptions(quick=True, plant="jsbsim"))
    assert r.error is None and r.passed, r.table()
    # the law is designed for JSBSim's frame: 0.13 % (measured), today's 2.85 % beside it
    assert r.metric("beta_step.interaction").value < 0.5
    assert r.metric("augmented.beta_step.interaction").value > 2.0


def test_the_scenario_states_its_robustness_requirements():
    from flightsim.analysis.statistics import clopper_pearson

    case = x15.SCENARIO.campaign_case()
    req = case.requirements
    assert [r.probability for r in req] == [0.95, 0.95]
    assert all(r.confidence == 0.95 for r in req)
    assert req[0].metrics == ["phi_step.interaction", "beta_step.interaction", "completed"]
    assert req[1].metrics is None  # the sample passed: every limit met
    # Clopper-Pearson with every sample passed: the lower end is (alpha/2)^(1/n) in closed form
    assert clopper_pearson(1000, 1000)[0] == pytest.approx(0.025 ** (1 / 1000), rel=1e-12)
    assert clopper_pearson(20, 20)[0] < 0.95  # 20/20: 0.832 only
    # the smallest passing count at n = 1,000 (beta quantile, checked against its neighbour)
    k = next(k for k in range(900, 1001) if clopper_pearson(k, 1000)[0] >= 0.95)
    assert clopper_pearson(k - 1, 1000)[0] < 0.95
    assert 960 <= k <= 965


def test_sampled_loop_is_the_runners_linear_prediction():
    # two implementations of the same sampled linear loop: the runner's (closedloop/prediction.py,
    # the full 12-state plant with the pitch damper) and this module's (lateral states only):
    # at this trim the axes do not couple, so they agree to round-off
    from flightsim.closedloop.flight import fly
    from flightsim.closedloop.profiles import Step

    params = build(load_aircraft("x15"))
    tp = x15.reference_trim(params)
    k_q, _, _ = x15.pitch_damper_gain(tp)
    law = x15.lateral_laws(tp, k_q)["robust"]
    full = linearize(tp, states=x15.PLANT_STATES, axes="stability", inputs=x15.EFFECTORS)
    lat = linearize(tp, states=x15.LAT + x15.ACT, axes="stability", inputs=["aileron", "rudder"],
                    outputs=["phi", "beta"]).sys
    f = fly(params, tp, law.autopilot, {"beta": Step(x15.AMPLITUDE, 1.0)}, 5.0, 1 / x15.RATE_HZ,
            linear=full, signals=x15.SIGNALS, sensor_errors=False)
    t, y = dd.sampled_step_response(lat, x15.lateral_controller(law), 1 / x15.RATE_HZ, 5.0, "beta",
                                    0.0, 1, 1.0)
    np.testing.assert_allclose(t, f.t, atol=1e-12)
    for i, o in enumerate(["phi", "beta"]):
        np.testing.assert_allclose(x15.AMPLITUDE * y[:, i], f.linear_response(o), rtol=0,
                                   atol=1e-9 * x15.AMPLITUDE)
