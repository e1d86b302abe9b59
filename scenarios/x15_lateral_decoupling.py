"""Scenario ``x15-lateral-decoupling``: Gilbert's decoupling law flies the nonlinear X-15.

Run it: ``flightsim fly x15-lateral-decoupling`` or ``python scenarios/x15_lateral_decoupling.py``
(``--quick`` for the short form, ``--png DIR`` for the step-response matrices,
``--rrd PATH`` for the recording).

What is designed
----------------
The X-15 is trimmed at Parashar's Table 4.1 condition (aircraft/x15.toml
[reference]: 6,000 ft/s, 200 psf, alpha 20 deg, level) and linearized in
stability axes, states (beta, phi, p, r). Table 4.1 has no actuators; the
aircraft file gives the aileron and rudder first-order 0.05 s actuators
with 40 deg/s rate limits. The law is designed on the plant augmented with
them (states beta, phi, p, r, act_aileron, act_rudder: the law feeds the
surface positions back). Each actuator adds one integration between a
command and the channel, so the relative degrees rise from (1, 1) to
(2, 2) and each channel takes three roots: Parashar's two (eq 4.3: phi
-0.0346 and -0.693; beta -0.346 +- 3.14j) and one more. For phi the third
root is -20 rad/s, the actuators' own pole, which the law then leaves
alone; for beta it is -5 rad/s: the command gain G scales with it, and at
-20 a 1 deg sideslip step would ask the ailerons for 112 deg/s at once
(through the 0.05 s lag), at -5 for 28 deg/s, inside the rate limit.
lambda_i gives each channel a unit steady-state gain.

The longitudinal axis is held near trim by a pitch-rate damper on the
elevator (elevator = K_q q, K_q chosen for a short-period damping of 0.5;
alone, the X-15's short period has zeta = 0.01); the throttle stays at trim.
The law runs at 200 Hz with a zero-order hold; its sample-and-hold is the
one thing of the linear prediction that breaks exact decoupling (the
continuous closed loop is exactly diagonal), and it shows as the linear
prediction's off-axis response.

The delay-model law (issue 19's first robust law): the same method on that plant with, in
front of each actuator, a first-order model of the loop delay (autopilots/delay_decoupling.py).
A decoupling law cancels the rudder's and the sideslip's rolling moments with the aileron as
they arise; a delay shifts that answer, and the law above (today's) loses about 1.9 % of
interaction per frame of delay: 0.93 % with the hold's half frame alone, 2.85 % on the JSBSim
plant, which applies the commands one frame late. The delay-model law models 1.5 frames (7.5
ms: the hold plus one frame, the JSBSim plant's and the campaign's mean computation delay) and
runs the delay model itself, so that on the model with that delay the decoupling is exact; its
extra roots (phi -60, beta -5, -1/tau) come from a search (tools/x15_robust_trade.py). It
meets the campaign's limits with the computation delay alone, but not with the default
dispersions: Parashar's 29 s phi root (-0.0346) holds the bank so softly that a 1 % error in a
rolling-moment derivative (Cl_deltaR, Cl_deltaA, Cl_beta) rolls a held 1 deg sideslip far past
the 0.02 deg limit.

The law judged is the robust one: the delay-model law plus integral action on phi and beta
(:func:`flightsim.autopilots.delay_decoupling.design_integral`: Falb-Wolovich on the plant with
actuators, delay model and the integrals of the outputs, so the nominal closed loop stays
exactly diagonal and a constant moment error leaves no steady off-axis offset), with its own
roots, not Parashar's: phi a triple root at -10 rad/s and beta a triple at -4 (with -60, -5 and
-1/tau as before), fast enough that the rudder's rolling moment error during the sideslip step
is answered within the limit; and in front of each channel a critically damped second-order
command filter of 1 s, so that a 1 deg command asks for small roll and yaw accelerations (an
error of the product of inertia Ixz or of a control derivative turns those into the other axis,
and the surfaces stay far from the 40 deg/s rate limits). The trade against the thesis's,
today's and the delay-model law is tools/x15_robust_trade.py.

For comparison, the delay-model law, today's law (actuators, no delay model) and the same
method without the actuators (the thesis's design: Parashar's four roots on the four-state
plant) fly through the same actuators: the cost of ignoring the delay, and of ignoring the
actuators.

Campaign (``flightsim campaign x15-lateral-decoupling``): the robust law on the dispersed
aircraft, with the requirements of ``REQUIREMENTS``. Each sample flies a flight with no command
first, and every step is measured against it (``CampaignCase.baseline``): the 0.05 deg sensor
biases and engagement offsets are 5 % of the 1 deg step, and the law holds the biased
measurement, not the trim.

The thesis, like the default run, flies on a flat Earth. ``--planet round|wgs84
[--latitude-deg --longitude-deg --heading-deg]`` flies the same condition on that planet
(trim, linearization and design redone there), and every run ends with a table of what
changes against the flat Earth (trim, modes, decoupling; :mod:`flightsim.scenarios._planet`).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path

import control as ct
import numpy as np
import scipy.optimize
from flightsim.analysis.linearize import LinearModel, linearize
from flightsim.analysis.trim import TrimPoint, trim
from flightsim.autopilots import delay_decoupling as dd
from flightsim.autopilots import falb_wolovich as fw
from flightsim.autopilots.linear_autopilot import LinearAutopilot
from flightsim.closedloop import metrics as mt
from flightsim.closedloop.profiles import Step
from flightsim.closedloop.records import Flight
from flightsim.core.model import load_aircraft
from flightsim.core.params import Params, build
from flightsim.core.units import DEG
from flightsim.scenario.base import RunOptions, Scenario
from flightsim.scenario.campaign import (
    CampaignCase,
    CampaignLeg,
    CampaignMetric,
    CampaignRequirement,
)
from flightsim.scenario.planet import Where, WhereError
from flightsim.scenario.results import ScenarioError, ScenarioResult
from flightsim.scenarios._common import (
    StepCell,
    angle,
    pct,
    sampled_closed_loop_radius,
    step_matrix_png,
    sweep_png,
    text_table,
)
from flightsim.scenarios._planet import DEFAULT_PLACES, planet_comparison

#: Parashar's closed-loop roots (eq 4.3; ERRATA: -0.0346 is the chosen phi root)
PHI_ROOTS = (-0.0346, -0.693)
BETA_ROOTS = (-0.346 + 3.14j, -0.346 - 3.14j)
#: the root each channel gains from the actuator states (see the module docstring)
PHI_ACTUATOR_ROOT = -20.0
BETA_ACTUATOR_ROOT = -5.0
#: control rate, Hz (one RK4 step per frame)
RATE_HZ = 200.0
#: the delay-model law (autopilots/delay_decoupling.py, issue 19's first robust law): the loop
#: delay it models, s, and its extra roots, as the search over them (tools/x15_robust_trade.py,
#: delay_decoupling.search and .choose) picks: the sampled linear loop flown at 0, 1 and 2 frames
#: of computation delay (flightsim's plant, JSBSim's, the campaign's upper end); among the
#: candidates within SEARCH_TOLERANCE of the least worst-case off-axis peak, the largest disk
#: margin, then delay margin, then the slowest roots. The pick: 7.5 ms (the hold's half frame
#: plus one frame, JSBSim's), phi -60 (-80 gives the same margins; -20, today's, twice the peak
#: per frame of mismatch), beta -5 (the rate limit, above; -3 loses disk margin)
DESIGN_DELAY_S = 1.5 / RATE_HZ
DELAY_PHI_ROOT = -60.0
DELAY_BETA_ROOT = -5.0
SEARCH_EXTRA_ROOTS = {"phi": [-20.0, -40.0, -60.0, -80.0], "beta": [-3.0, -5.0]}
SEARCH_TAUS_S = [1.0 / RATE_HZ, 1.5 / RATE_HZ, 2.0 / RATE_HZ]
SEARCH_TOLERANCE = 0.002
#: the robust law, the one judged (autopilots/delay_decoupling.design_integral): the delay
#: model above plus integral action on phi and beta, five roots per channel (Falb-Wolovich
#: indices 4 + 4 on the plant with actuators, delay model and output integrals). Its own roots,
#: not Parashar's (see the module docstring): phi a triple root at ROBUST_PHI_ROOT (rad/s), beta
#: a triple at ROBUST_BETA_ROOT; each channel keeps the actuator root of the delay-model law
#: (phi -60, beta -5) and the delay model's -1/tau. The linear search of
#: tools/x15_robust_trade.py over INTEGRAL_SEARCH (the loop with a rolling-moment derivative two
#: sigma off) wants phi fast: -10 holds the worst such error to 0.9 % (-4: 9-10 %), its delay
#: margin 29 ms. Then 60-sample campaigns (seed 0, default file) picked the rest: without command
#: filters phi -8/beta -2 passed 40/60, -10/-3 50/60, -10/-4 35/60 (the fast roots' roll and yaw
#: accelerations meet the Ixz error); with the filters -10/-3 (0.5 s) and -10/-4 (1 s) 60/60,
#: the latter with the larger margin (worst interaction 1.1 % against 1.2 %)
ROBUST_PHI_ROOT = -10.0
ROBUST_BETA_ROOT = -4.0
#: the robust law's command filters, s (critically damped second order, per channel): they set
#: how fast a command is followed, so the fast feedback roots above do not ask for large roll and
#: yaw accelerations (an error in Ixz or a control derivative turns those into the other axis)
ROBUST_COMMAND_FILTER_S = {"phi": 1.0, "beta": 1.0}
INTEGRAL_SEARCH = {"phi": [-4.0, -6.0, -8.0, -10.0], "beta": [-2.0, -3.0, -4.0]}


def robust_roots(phi_root: float = ROBUST_PHI_ROOT, beta_root: float = ROBUST_BETA_ROOT,
                 tau_s: float = DESIGN_DELAY_S) -> dict[str, list[complex]]:
    """The robust law's five roots per channel from its triple roots (see ROBUST_PHI_ROOT)."""
    return {"phi": [phi_root] * 3 + [DELAY_PHI_ROOT, -1.0 / tau_s],
            "beta": [beta_root] * 3 + [DELAY_BETA_ROOT, -1.0 / tau_s]}


#: short-period damping the pitch-rate damper is tuned for
SHORT_PERIOD_DAMPING = 0.5
#: the pass-criteria step, rad; when it starts, s; how long a flight lasts, s
AMPLITUDE = 1.0 * DEG
T_STEP = 1.0
DURATION = 200.0
DURATION_QUICK = 60.0
#: the amplitude sweep, deg
SWEEP_DEG = (1.0, 2.0, 3.0, 5.0, 7.0, 10.0)
#: pass limits: peak off-axis / commanded, RMS (nonlinear - linear) / commanded
INTERACTION_LIMIT = 0.02
TRACKING_LIMIT = 0.02
#: a campaign flight, s (the interaction peaks come within the first 30 s after the step)
CAMPAIGN_DURATION = 30.0
#: the campaign's nominal computation delay, frames: the mean of its dispersion (one frame, as
#: JSBSim applies the commands); the tracking reference is the linear prediction with it
CAMPAIGN_NOMINAL_DELAY_FRAMES = 1.0
#: steady-state error limit (full length only; the robust law settles in ~7 s, the laws with
#: Parashar's 29 s phi root need ~150 s)
SSE_LIMIT = 0.02

HERE = Path(__file__).parent
DEFAULT_DISPERSIONS = "x15_lateral_decoupling.dispersions.toml"
#: the robustness requirements (issue 19): every limit met with a probability of at least 0.95 on
#: the lower end of the 95 % Clopper-Pearson interval, at 1,000 samples; with the default
#: dispersions, and with the computation delay alone (the dispersion the law is designed for)
REQUIREMENTS = (
    CampaignRequirement("P(interaction <= 2 %) >= 0.95", 0.95,
                        ["phi_step.interaction", "beta_step.interaction", "completed"],
                        description="both steps' interaction within the limit, both flights flown "
                                    "(default dispersions)"),
    CampaignRequirement("P(pass) >= 0.95", 0.95,
                        description="every limit met, interaction and tracking (default dispersions)"),
)

LAT = ["beta", "phi", "p", "r"]
ACT = ["act_aileron", "act_rudder"]
CHANNELS = ("phi", "beta")
EFFECTORS = ["aileron", "rudder", "elevator"]
#: the plant of the linear prediction: everything that moves, stability-axis rates
PLANT_STATES = ["V", "alpha", "beta", "p", "q", "r", "phi", "theta", "altitude",
                "act_aileron", "act_rudder", "act_elevator"]
#: the design uses stability-axis p, r; the runner gives them as p_s, r_s
SIGNALS = {"p": "p_s", "r": "r_s"}


@dataclass
class Law:
    """A lateral decoupling design with its pitch damper, as one autopilot."""

    key: str
    label: str
    design: fw.FalbWolovichDesign
    states: list[str]
    autopilot: LinearAutopilot
    delay: dd.DelayDecoupling | dd.IntegralDecoupling | None = None  # a law with states


# ------------------------------------------------------------------------------ set-up
def reference_trim(params: Params, **where) -> TrimPoint:
    """Level trim at the file's [reference] speed and altitude (``where``: the place on a planet,
    :meth:`flightsim.scenario.planet.Where.trim_keywords`)."""
    ref = params.aircraft.reference
    return trim(params, speed_ft_s=ref["speed"].value, altitude_ft=ref["altitude"].value,
                gamma_deg=0.0, **where)


def short_period(model: LinearModel) -> complex:
    """The short-period root (upper half plane) of a longitudinal model: the fastest
    complex pair slower than the actuator."""
    ev = np.linalg.eigvals(model.A)
    pairs = [z for z in ev if z.imag > 1e-9 and abs(z) < 15.0]
    if not pairs:
        return complex(-1.0, 0.0)  # no oscillatory pair left: fully damped
    return max(pairs, key=abs)


def pitch_damper_gain(tp: TrimPoint, zeta: float = SHORT_PERIOD_DAMPING) -> tuple[float, float, float]:
    """``(K_q, zeta_open, zeta_closed)``: elevator = K_q q (rad per rad/s) for a short-period damping.

    Found by a root search on the longitudinal model with the elevator actuator
    (positive elevator is nose-down, so a positive gain damps).
    """
    lon = linearize(tp, states=["V", "alpha", "q", "theta", "altitude", "act_elevator"],
                    inputs=["elevator"], outputs=["q"])
    iq = lon.states.index("q")

    def damping(k: float) -> float:
        A = lon.A + k * np.outer(lon.B[:, 0], np.eye(len(lon.states))[iq])
        z = short_period(LinearModel(ct.ss(A, lon.B, lon.C, lon.D), lon.trim, lon.axes, lon.units))
        return -z.real / abs(z)

    # scan up to the first gain that damps enough (the pair splits into real roots beyond)
    hi = 0.25
    while damping(hi) < zeta:
        hi += 0.25
        if hi > 20.0:
            raise ScenarioError(f"pitch damper: no gain up to 20 gives short-period damping {zeta}")
    k = scipy.optimize.brentq(lambda k: damping(k) - zeta, hi - 0.25, hi, xtol=1e-10)
    return float(k), damping(0.0), damping(k)


def lateral_laws(tp: TrimPoint, k_q: float) -> dict[str, Law]:
    """The robust design (delay model and integral action), the delay-model design, today's
    augmented design and the thesis's (no actuators), each with the pitch damper."""
    aug = linearize(tp, states=LAT + ACT, axes="stability", inputs=["aileron", "rudder"],
                    outputs=list(CHANNELS))
    robust = dd.design_integral(aug.sys, robust_roots(), DESIGN_DELAY_S, ROBUST_COMMAND_FILTER_S)
    delay = dd.design(aug.sys, {"phi": [*PHI_ROOTS, DELAY_PHI_ROOT],
                                "beta": [*BETA_ROOTS, DELAY_BETA_ROOT]}, DESIGN_DELAY_S,
                      dc_gain={"phi": 1.0, "beta": 1.0})
    lat = linearize(tp, states=LAT, axes="stability", inputs=["aileron", "rudder"],
                    outputs=list(CHANNELS))
    d_aug = fw.design(aug.sys, poles={"phi": [*PHI_ROOTS, PHI_ACTUATOR_ROOT],
                                      "beta": [*BETA_ROOTS, BETA_ACTUATOR_ROOT]},
                      dc_gain={"phi": 1.0, "beta": 1.0})
    d_th = fw.design(lat.sys, poles={"phi": list(PHI_ROOTS), "beta": list(BETA_ROOTS)},
                     dc_gain={"phi": 1.0, "beta": 1.0})
    return {"robust": _dynamic_law("robust", "robust: delay model and integral action", robust, k_q),
            "delay": _dynamic_law("delay", f"delay model ({1e3 * delay.tau_s:g} ms), Parashar's roots",
                                  delay, k_q),
            "augmented": _law("augmented", "designed with the actuators", d_aug, LAT + ACT, k_q),
            "thesis": _law("thesis", "thesis's design (no actuators)", d_th, LAT, k_q)}


def lateral_controller(law: Law) -> ct.StateSpace:
    """The law's lateral part as a system: inputs ``phi_cmd, beta_cmd`` then ``LAT + ACT``,
    outputs aileron and rudder (the gains of a law without actuators are zero on them)."""
    if law.delay is not None:
        return law.delay.controller()
    states = LAT + ACT
    K = np.zeros((2, 2 + len(states)))
    K[:, :2] = law.design.G
    for j, s in enumerate(law.states):
        K[:, 2 + states.index(s)] = law.design.F[:, j]
    return ct.ss(np.zeros((0, 0)), np.zeros((0, K.shape[1])), np.zeros((2, 0)), K,
                 inputs=[f"{c}_cmd" for c in CHANNELS] + states, outputs=["aileron", "rudder"])


def _dynamic_law(key: str, label: str, law, k_q: float) -> Law:
    """A law that runs states of its own (delay model, integrators) with the pitch damper."""
    lat = law.controller()
    meas = [*LAT, *ACT, "q"]
    nc = lat.nstates
    B = np.hstack([np.asarray(lat.B), np.zeros((nc, 1))])
    C = np.vstack([np.asarray(lat.C), np.zeros((1, nc))])
    D = np.zeros((3, 2 + len(meas)))
    D[:2, :-1] = lat.D
    D[2, -1] = k_q
    sys_ = ct.ss(lat.A, B, C, D, inputs=[f"{c}_cmd" for c in CHANNELS] + meas, outputs=EFFECTORS,
                 name=f"{lat.name}-{key}+pitch-damper")
    ap = LinearAutopilot(sys_, rate_hz=RATE_HZ, method="zoh")
    return Law(key, label, law.design, [*LAT, *ACT, *lat.state_labels], ap, law)


def _law(key: str, label: str, d: fw.FalbWolovichDesign, states: list[str], k_q: float) -> Law:
    meas = [*states, "q"]
    K = np.zeros((3, 2 + len(meas)))
    K[:2, :2] = d.G
    K[:2, 2:2 + len(states)] = d.F
    K[2, -1] = k_q
    ap = LinearAutopilot.from_gains(K, list(CHANNELS), meas, EFFECTORS, RATE_HZ,
                                    name=f"gilbert-{key}+pitch-damper")
    return Law(key, label, d, states, ap)


# ------------------------------------------------------------------------------ the scenario
class X15LateralDecoupling(Scenario):
    """Decoupled roll-attitude / sideslip steps of the nonlinear X-15 (Parashar 1981, chapter 4)."""

    name = "x15-lateral-decoupling"
    flies_on_planets = True
    title = ("X-15 lateral decoupling: Gilbert's law, designed with the actuators, the loop delay and "
             "integral action, "
             "on the nonlinear X-15")
    aircraft = ("X-15 (aircraft/x15.toml) at Parashar's Table 4.1 condition: 6,000 ft/s, "
                "qbar 200 psf, alpha 20 deg, level at 123,248 ft; aileron and rudder actuators "
                "0.05 s with 40 deg/s rate limits")
    verifies = (
        "That a decoupling law designed on the linear model decouples the nonlinear aircraft.\n"
        "Gilbert/Falb-Wolovich state feedback, designed on the exact stability-axis linearization "
        "(beta, phi, p, r) augmented with the aileron and rudder actuator states, a first-order "
        "model of the 7.5 ms loop delay (hold + one frame) in front of each and the integrals of "
        "phi and beta (integral action), with its own roots (phi triple -10 and -60, beta triple -4 "
        "and -5 rad/s, and -1/7.5 ms each for the delay model) and 1 s critically damped command "
        "filters, unit steady-state gains; flown at 200 Hz on the nonlinear X-15 with rate- and "
        "position-limited actuators. The longitudinal "
        "axis is held by a pitch-rate damper on the elevator (short-period damping 0.5; alone "
        "0.01), the throttle at trim.\n"
        "Pass, for 1 deg phi and beta steps flown 200 s: each flight stable (completed, sampled "
        "closed loop inside the unit circle), peak off-axis response <= 2 % of the step, commanded "
        "channel within 2 % RMS (of the step) of the linear prediction, and settled within 2 % of "
        "the command. Reported beside: the delay-model law with Parashar's roots, today's law (no "
        "delay model, phi root -20) and the thesis's design (no actuators) flown through the same "
        "actuators, the robust law's disk and delay "
        "margins, and a 1-10 deg sweep of the step.")

    def add_arguments(self, parser) -> None:
        """``--sweep DEG,DEG,...``: the amplitudes of the sweep."""
        parser.add_argument("--sweep", metavar="DEG,...",
                            help=f"step amplitudes of the sweep, deg (default "
                                 f"{','.join(f'{a:g}' for a in SWEEP_DEG)}; 'none' for no sweep)")

    def check(self, options: RunOptions) -> None:
        """Refuse a bad ``--sweep`` or planet option."""
        _sweep_amplitudes(options)
        try:
            Where.from_options(options)
        except WhereError as exc:
            raise ScenarioError(str(exc)) from None

    # -- running ------------------------------------------------------------------------
    def run(self, options: RunOptions) -> ScenarioResult:
        """Trim, linearize, design, fly the steps and the sweep, measure, judge."""
        res = self.new_result()
        sweep = _sweep_amplitudes(options)
        duration = DURATION_QUICK if options.quick else DURATION
        prog = options.progress
        where = Where.from_options(options)
        places = DEFAULT_PLACES if where.flat else (where,)
        n_flights = 8 + (0 if not sweep else 4 * len(sweep)) + 1 + len(places)
        prog.start(n_flights, "trim, linearize, design")

        params = where.build(load_aircraft("x15"))
        tp = reference_trim(params, **where.trim_keywords())
        k_q, z_open, z_closed = pitch_damper_gain(tp)
        laws = lateral_laws(tp, k_q)
        plant = linearize(tp, states=PLANT_STATES, axes="stability", inputs=EFFECTORS)
        dt = 1.0 / RATE_HZ

        res.data["planet"] = where.to_dict()
        res.data["trim"] = {"altitude_ft": tp.flight["altitude"], "V_ft_s": tp.flight["V"],
                            "alpha_deg": math.degrees(tp.flight["alpha"]),
                            "qbar_psf": tp.output("qbar"), "mach": tp.output("mach")}
        res.data["pitch_damper"] = {"K_q": k_q, "short_period_damping_open": z_open,
                                    "short_period_damping_closed": z_closed}
        res.data["designs"] = {k: {"F": law.design.F.tolist(), "G": law.design.G.tolist(),
                                   "d": list(law.design.d), "states": law.states,
                                   "closed_loop_poles": [[z.real, z.imag] for z in
                                                         law.design.closed_loop_poles]}
                               for k, law in laws.items()}
        res.add("design.closed_loop_stable", laws["robust"].design.closed_loop_stable, kind="true",
                description="continuous design poles (its own roots + the actuator, delay-model "
                            "and integrator roots) in the LHP")
        res.add("design.relative_degrees", float(sum(laws["robust"].design.d)), unit="1",
                description="sum of the Falb-Wolovich indices of the plant with actuators, delay "
                            "model and output integrals (4 + 4; 3 + 3 without the integrals, 2 + 2 "
                            "without the delay model, 1 + 1 without actuators)")
        rob = laws["robust"].delay.robustness()
        dm = rob.disk_margins()
        per, alls = rob.delay_margins()
        res.add("design.disk_margin", dm.all_loops.alpha, unit="1",
                description=f"robust law, all loops at once at the plant input (alpha; gain "
                            f"[{dm.all_loops.gain_margin_db[0]:+.2g}, "
                            f"{dm.all_loops.gain_margin_db[1]:+.2g}] dB, phase "
                            f"+-{dm.all_loops.phase_margin_deg:.3g} deg)")
        res.add("design.delay_margin", 1e3 * alls.delay_margin_s, unit="ms",
                description="robust law, one common delay in both loops at the plant input "
                            "(continuous); per loop " + ", ".join(
                                f"{d.channel} {1e3 * d.delay_margin_s:.3g} ms" for d in per))
        res.add("pitch_damper.K_q", k_q, unit="rad/(rad/s)",
                description=f"elevator per pitch rate; short-period damping {z_open:.3f} -> "
                            f"{z_closed:.3f}")
        flights: dict[str, dict[str, Flight]] = {}
        for key, law in laws.items():
            radius = sampled_closed_loop_radius(plant, law.autopilot, exclude=["altitude"])
            flights[key] = {}
            for ch in CHANNELS:
                prog.step(f"{law.label}: {ch} step {AMPLITUDE / DEG:g} deg")
                f = self.fly(params, tp, law.autopilot, {ch: Step(AMPLITUDE, T_STEP)}, duration, dt,
                        linear=plant, signals=SIGNALS)
                flights[key][ch] = f
                res.flights[f"{key}/{ch}_step"] = f
                if key == "robust" or ch == "beta":  # into the recording now, written while we fly on
                    how = {"robust": "robust (actuators, delay, integral action)",
                           "delay": "delay model, Parashar's roots",
                           "augmented": "designed with actuators"}.get(key,
                                                                       "thesis design (no actuators)")
                    res.record_flight(f"{ch} step {AMPLITUDE / DEG:g} deg, {how}", f,
                                      {c: "rad" for c in CHANNELS})
                self._flight_metrics(res, key, ch, f, radius, options.quick)
        self._comparison(res, flights)
        for key in laws:
            fl = flights[key]
            m = mt.interaction_matrix({c: fl[c].t for c in CHANNELS},
                                      {c: {o: fl[c].response(o) for o in CHANNELS} for c in CHANNELS},
                                      {c: AMPLITUDE for c in CHANNELS}, t_from=T_STEP)
            res.data[f"interaction_matrix.{key}"] = m.to_dict()

        if sweep:
            self._sweep(res, params, tp, {k: laws[k] for k in ("robust", "thesis")}, plant, flights,
                        sweep, duration, prog)
        self._planets(res, places, prog)
        if not where.flat:
            res.notes.append(f"flown on {where.label()}: trim, linearization and design redone there")
        if options.png_dir is not None:
            self._pngs(res, flights, options.png_dir)
        if options.quick:
            res.notes.append(f"quick form: {duration:g} s flights (no steady-state limit: the "
                             "comparison laws' 29 s phi root has not settled), no sweep")
        return res

    # -- campaigns ----------------------------------------------------------------------
    def campaign_case(self, options: RunOptions | None = None, law_key: str = "robust") -> CampaignCase:
        """The robust law (or ``law_key``: ``"delay"``, the delay model alone; ``"augmented"``,
        today's; ``"thesis"``), designed on the nominal model, and its 1 deg phi and beta steps
        (``CAMPAIGN_DURATION`` s each, measured against a flight with no command on the same
        dispersed aircraft, the baseline leg ``no_command``) with the
        scenario's interaction and tracking limits; the tracking reference is the nominal linear
        prediction with the campaign's nominal computation delay (``CAMPAIGN_NOMINAL_DELAY_FRAMES``,
        the mean of the default file's: the sampled linear loop of
        :func:`flightsim.autopilots.delay_decoupling.sampled_step_response`, the lateral axis
        alone, which at this trim does not couple with the longitudinal one). The robustness
        requirements are ``REQUIREMENTS``."""
        params = build(load_aircraft("x15"))
        tp = reference_trim(params)
        k_q, _, _ = pitch_damper_gain(tp)
        law = lateral_laws(tp, k_q)[law_key]
        dt = 1.0 / RATE_HZ
        lat = linearize(tp, states=LAT + ACT, axes="stability", inputs=["aileron", "rudder"],
                        outputs=list(CHANNELS)).sys
        # the same dispersed aircraft flown with no command first: every leg is measured against
        # it (sensor biases and engagement offsets are 5 % of the 1 deg step; the law holds the
        # biased measurement, not the trim)
        legs = [CampaignLeg("no_command", {}, list(CHANNELS))]
        for ch in CHANNELS:
            cmd = {ch: Step(AMPLITUDE, T_STEP)}
            _, y = dd.sampled_step_response(lat, lateral_controller(law), dt, CAMPAIGN_DURATION, ch,
                                            CAMPAIGN_NOMINAL_DELAY_FRAMES, substeps=1, t_step=T_STEP)
            legs.append(CampaignLeg(f"{ch}_step", cmd, list(CHANNELS), T_STEP,
                                    {ch: AMPLITUDE * y[:, CHANNELS.index(ch)]}))
        metrics = [CampaignMetric("phi_step.interaction", "%", 100 * INTERACTION_LIMIT,
                                  description="peak |beta| over the phi step / step"),
                   CampaignMetric("beta_step.interaction", "%", 100 * INTERACTION_LIMIT,
                                  description="peak |phi| over the beta step / step"),
                   CampaignMetric("phi_step.tracking_rms", "%", 100 * TRACKING_LIMIT,
                                  description="RMS of phi minus the nominal linear prediction / step"),
                   CampaignMetric("beta_step.tracking_rms", "%", 100 * TRACKING_LIMIT,
                                  description="RMS of beta minus the nominal linear prediction / step"),
                   CampaignMetric("completed", "", None, kind="true",
                                  description="the three flights flew their whole length")]
        units = {m: ("rad/s" if m in ("p", "q", "r") else "rad") for m in law.autopilot.measurements}
        return CampaignCase(self.name, params, tp, law.autopilot, dt, CAMPAIGN_DURATION, legs, metrics,
                            campaign_metrics, dict(SIGNALS), HERE / DEFAULT_DISPERSIONS, units,
                            f"{law.label}, 1 deg phi and beta steps, {CAMPAIGN_DURATION:g} s, "
                            "against a flight with no command",
                            requirements=list(REQUIREMENTS), baseline="no_command")

    def _planets(self, res: ScenarioResult, places, prog) -> None:
        """The flat Earth against the round and rotating Earth (an additive, reported section;
        flown on flightsim's model whatever the plant: the JSBSim export has no planet)."""
        def design(tp):
            law = lateral_laws(tp, pitch_damper_gain(tp)[0])["robust"]
            return law.autopilot, linearize(tp, states=PLANT_STATES, axes="stability",
                                            inputs=EFFECTORS)

        cols, table, data = planet_comparison(load_aircraft("x15"), reference_trim, design, CHANNELS,
                                              AMPLITUDE, T_STEP, CAMPAIGN_DURATION, 1.0 / RATE_HZ,
                                              SIGNALS, places, prog)
        res.tables.append(table)
        res.data["planet_comparison"] = data
        for c in cols[1:]:
            key = c.where.label().replace(" ", "_")
            for ch in CHANNELS:
                res.add(f"planet.{key}.{ch}_step.interaction",
                        100 * c.values[f"here.{ch}_step.interaction"], unit="%",
                        description=f"design redone on {c.where.label()}, {CAMPAIGN_DURATION:g} s "
                                    f"(flat Earth: "
                                    f"{100 * cols[0].values[f'here.{ch}_step.interaction']:.3g} %)")

    def _flight_metrics(self, res: ScenarioResult, key: str, ch: str, f: Flight, radius: float,
                        quick: bool) -> None:
        off = "beta" if ch == "phi" else "phi"
        pre = f"{ch}_step" if key == "robust" else f"{key}.{ch}_step"
        y, o = f.response(ch), f.response(off)
        ylin, olin = f.linear_response(ch), f.linear_response(off)
        checked = key == "robust"
        res.add(f"{pre}.stable", bool(f.completed and radius < 1.0), kind="true" if checked else "max",
                description=f"{f.reason}; sampled closed loop max |z| = {radius:.6f}")
        inter = mt.peak_abs(f.t, o, T_STEP) / AMPLITUDE
        res.add(f"{pre}.interaction", 100 * inter, 100 * INTERACTION_LIMIT if checked else None,
                unit="%", description=f"peak |{off}| over the {ch} step")
        res.add(f"{pre}.interaction_linear", 100 * mt.peak_abs(f.t, olin, T_STEP) / AMPLITUDE,
                unit="%", description=f"the linear prediction's peak |{off}| (sample-and-hold"
                                      f"{' and actuator lag' if key == 'thesis' else ''})")
        res.add(f"{pre}.tracking_rms", 100 * mt.rms_difference(y, ylin, AMPLITUDE),
                100 * TRACKING_LIMIT if checked else None, unit="%",
                description=f"RMS of nonlinear minus linear {ch} over the step")
        sm = mt.step_metrics(f.t, y, AMPLITUDE, T_STEP)
        if checked:
            res.add(f"{pre}.rise_time", sm.rise_time_s, unit="s", description="10-90 %")
            res.add(f"{pre}.settling_time", sm.settling_time_s, unit="s", description="2 % band")
            res.add(f"{pre}.overshoot", 100 * sm.overshoot, unit="%")
            res.add(f"{pre}.steady_state_error", 100 * abs(sm.steady_state_error),
                    None if quick else 100 * SSE_LIMIT, unit="%",
                    description=f"|final - command| / command at t = {f.t[-1]:g} s")
            usage = mt.control_usage(f)
            for e in ("aileron", "rudder"):
                u = usage[e]
                res.add(f"{pre}.{e}_peak", math.degrees(u.peak), unit="deg",
                        description=f"peak deflection from trim ({100 * u.travel_used:.3g} % of travel)")
            res.add(f"{pre}.time_saturated", sum(u.time_saturated_s for u in usage.values()),
                    unit="s", description="time any surface sat at a rate or position limit")
            lt = np.asarray(f.log.t)
            rate = max(float(np.max(np.abs(np.diff(np.asarray(f.log[e])) / np.diff(lt))))
                       for e in ("aileron", "rudder") if e in usage) if usage else 0.0
            res.add(f"{pre}.peak_surface_rate", math.degrees(rate), unit="deg/s",
                    description="fastest aileron or rudder motion (the rate limit is 40 deg/s)")
            res.add(f"{pre}.peak_q", math.degrees(mt.peak_abs(f.t, f.response("q"))), unit="deg/s",
                    description="longitudinal axis: peak pitch rate")
        else:
            usage = mt.control_usage(f)
            res.add(f"{pre}.time_saturated", sum(u.time_saturated_s for u in usage.values()),
                    unit="s", description="time any surface sat at a rate or position limit")

    def _comparison(self, res: ScenarioResult, flights) -> None:
        rows = []
        for key, lab in (("robust", "robust: delay model, integral action"),
                         ("delay", "delay model, Parashar's roots"),
                         ("augmented", "designed with the actuators"),
                         ("thesis", "thesis's design, no actuators")):
            f_phi, f_beta = flights[key]["phi"], flights[key]["beta"]
            rows.append([lab,
                         pct(mt.peak_abs(f_phi.t, f_phi.response("beta"), T_STEP) / AMPLITUDE),
                         pct(mt.peak_abs(f_beta.t, f_beta.response("phi"), T_STEP) / AMPLITUDE),
                         pct(mt.peak_abs(f_beta.t, f_beta.linear_response("phi"), T_STEP) / AMPLITUDE),
                         f"{sum(u.time_saturated_s for u in mt.control_usage(f_beta).values()):.3g}"])
        res.tables.append(text_table(
            ["1 deg steps through the actuators", "beta on phi step %", "phi on beta step %",
             "linear: phi on beta step %", "beta step: s at a limit"], rows,
            title="The cost of ignoring the delay, and the actuators (peak off-axis over the step)"))

    def _sweep(self, res, params, tp, laws, plant, flights, sweep, duration, prog) -> None:
        table = {}
        rows = []
        for key, law in laws.items():
            table[key] = {"phi_step.beta_over_phi": [], "beta_step.phi_over_beta": [],
                          "beta_step.tracking_rms": [], "status": [], "time_saturated_s": []}
            for a_deg in sweep:
                amp = a_deg * DEG
                vals = {}
                for ch in CHANNELS:
                    prog.step(f"sweep, {law.label}: {ch} step {a_deg:g} deg")
                    if abs(amp - AMPLITUDE) < 1e-12:
                        f = flights[key][ch]
                    else:
                        f = self.fly(params, tp, law.autopilot, {ch: Step(amp, T_STEP)}, duration,
                                1.0 / RATE_HZ, signals=SIGNALS)
                    off = "beta" if ch == "phi" else "phi"
                    vals[ch] = (f, mt.peak_abs(f.t, f.response(off), T_STEP) / amp)
                f_b = vals["beta"][0]
                ref = flights[key]["beta"].linear_response("beta")[:len(f_b.t)] * (amp / AMPLITUDE)
                rms = mt.rms_difference(f_b.response("beta"), ref, amp)
                status = "ok" if vals["phi"][0].completed and f_b.completed else (
                    vals["phi"][0].reason if not vals["phi"][0].completed else f_b.reason)
                sat = sum(u.time_saturated_s for u in mt.control_usage(f_b).values())
                t = table[key]
                t["phi_step.beta_over_phi"].append(vals["phi"][1])
                t["beta_step.phi_over_beta"].append(vals["beta"][1])
                t["beta_step.tracking_rms"].append(rms)
                t["status"].append(status)
                t["time_saturated_s"].append(sat)
                rows.append([law.label if a_deg == sweep[0] else "", f"{a_deg:g}", pct(vals["phi"][1]),
                             pct(vals["beta"][1]), pct(rms), f"{sat:.3g}",
                             "completed" if status == "ok" else status.split(":")[0]])
        res.data["sweep"] = {"amplitudes_deg": list(sweep), **table}
        res.tables.append(text_table(
            ["design", "step deg", "beta on phi step %", "phi on beta step %", "beta rms vs lin %",
             "beta step: s at a limit", "flight"], rows, left=(0, 6),
            title="Amplitude sweep: peak off-axis over the step (interaction), nonlinear flights"))
        aug = table["robust"]
        k_max = max((k for k, v in enumerate(aug["beta_step.phi_over_beta"])
                     if v <= INTERACTION_LIMIT and aug["status"][k] == "ok"), default=None)
        res.add("sweep.largest_decoupled_step", sweep[k_max] if k_max is not None else 0.0,
                unit="deg", description="largest swept beta step whose phi interaction stays <= 2 % "
                                        "(the robust law)")
        res.add("sweep.beta_step_interaction_at_max", 100 * aug["beta_step.phi_over_beta"][-1],
                unit="%", description=f"at {sweep[-1]:g} deg ({aug['status'][-1].split(':')[0]})")

    def _pngs(self, res, flights, directory) -> None:
        chans = [angle("phi", "φ"), angle("beta", "β")]
        for key, title in (("robust", "X-15, the robust law: actuators, delay and integral action"),
                           ("delay", "X-15, the delay-model law with Parashar's roots"),
                           ("augmented", "X-15, Gilbert's law designed with the actuators"),
                           ("thesis", "X-15, the thesis's law (no actuators) through the actuators")):
            cells = {}
            for ch in CHANNELS:
                f = flights[key][ch]
                for out in CHANNELS:
                    cells[(out, ch)] = StepCell(f.t, f.response(out), f.linear_response(out))
            note = (f"{AMPLITUDE / DEG:g} deg steps at t = {T_STEP:g} s, {RATE_HZ:g} Hz, nonlinear "
                    "solid, linear prediction dashed")
            path = directory / f"{self.name}-{key}-steps.png"
            res.pngs.append(str(step_matrix_png(path, chans, chans, cells,
                                                {c: AMPLITUDE for c in CHANNELS}, title,
                                                {c: T_STEP for c in CHANNELS}, note,
                                                t_window={"beta": 25.0})))
        sw = res.data.get("sweep")
        if sw:
            a = sw["amplitudes_deg"]
            series = {}
            for key, lab in (("robust", "robust"), ("thesis", "thesis, no actuators")):
                t = sw[key]
                ok = np.array([s == "ok" for s in t["status"]])
                for m, ml in (("beta_step.phi_over_beta", "phi on beta step"),
                              ("phi_step.beta_over_phi", "beta on phi step")):
                    v = 100 * np.asarray(t[m], dtype=float)
                    series[f"{ml}, {lab}"] = np.where(ok, np.maximum(v, 1e-6), np.nan)
            res.pngs.append(str(sweep_png(directory / f"{self.name}-sweep.png", a, series,
                                          "X-15 interaction against the step (flights that left "
                                          "the envelope omitted)", "step [deg]",
                                          "peak off-axis / step [%] (limit 2 %)",
                                          limit=100 * INTERACTION_LIMIT)))


def campaign_metrics(stats: dict) -> dict:
    """The campaign metrics of one sample from its flights' statistics (see campaign_case)."""
    a = 100.0 / AMPLITUDE
    # phi followed through +-180 deg once it has rolled past 90 deg (a roll of more than half a
    # turn then counts as more, not as its wrapped angle); below, the scenario's own measure
    phi = stats["beta_step.phi.peak"]
    if stats["beta_step.phi.peak_unwrapped"] > math.pi / 2:
        phi = stats["beta_step.phi.peak_unwrapped"]
    return {"phi_step.interaction": a * stats["phi_step.beta.peak"],
            "beta_step.interaction": a * phi,
            "phi_step.tracking_rms": a * stats["phi_step.phi.rms_ref"],
            "beta_step.tracking_rms": a * stats["beta_step.beta.rms_ref"],
            "completed": bool(stats["phi_step.completed"] and stats["beta_step.completed"])}


def _sweep_amplitudes(options: RunOptions) -> tuple[float, ...]:
    text = options.extra.get("sweep")
    if text is None:
        return () if options.quick else SWEEP_DEG
    if text.strip().lower() == "none":
        return ()
    try:
        vals = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise ScenarioError(f"--sweep {text!r}: expected comma-separated amplitudes in deg") from None
    if not vals or any(not (0 < v <= 30) for v in vals):
        raise ScenarioError(f"--sweep {text!r}: expected amplitudes in (0, 30] deg")
    return vals


SCENARIO = X15LateralDecoupling()

if __name__ == "__main__":
    sys.exit(SCENARIO.main())
