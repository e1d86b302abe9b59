"""Scenario ``f86-glidepath-airspeed``: a Boksenbom-Hood non-interacting autopilot flies the F-86.

Run it: ``flightsim fly f86-glidepath-airspeed`` or ``python scenarios/f86_glidepath_airspeed.py``.

What is designed
----------------
Darcy & Forbes's problem (1958, chapter V): hold airspeed with the throttle
and glide-path angle with the elevator, non-interacting, on the F-86 at sea
level, 275 ft/s, gamma = -3 deg. The aircraft matrix A-bar comes from the
exact linearization of aircraft/f86.toml at that trim (states V, alpha,
gamma, q; inputs throttle and elevator; outputs the airspeed and glide-path
readings); the servo and transducer matrices come from the same file, as
Appendix III has them: engine lag 1/(2p+1) on the throttle, elevator servo
1/(.04p+1), airspeed transducer 1/(.2p+1), glide-path transducer 1.

Diagonal controllers: c'11 = .5(2p+1)/(.1p+1) (eq 5-10) and, because the
printed c22 = +7.5(1.2p+1)/(.02p+1) fails the characteristic-equation test
(ERRATA: a root of 1 + Y_o2 near +4.4), c22 = -0.5(1.2p+1)/(.02p+1): the
same lead with the sign and a gain inside the stabilizing range (about -2
to 0). The cross-feeds are the exact non-interacting ones, simplified as
the document does: from c'21 the factor of the elevator servo and the
right-half-plane pole of a22's zero (its q2, eq 5-12), from c'12 every
factor faster than 5 rad/s (its g1, eq 5-14: "high frequency terms in c'12
and c'21 were neglected"). The simplified cross-feeds make the loop
slightly interacting; the design's own analysis, the interaction transfer
functions y_i/x_j = d'_ij/|I + D'| (eqs 4-20, 4-21), predicts by how much.

The document's gains are high (c'11 asks 10 units of throttle per ft/s of
error at once; c22 30 rad of elevator per rad of glide-path error), so the
linear analysis describes only small steps: the pass-criterion steps are
sized from the linear prediction, half the largest step that keeps the
throttle and elevator commands inside their travel and the elevator inside
its 40 deg/s rate limit. Operational steps (5 ft/s, 1 deg) are flown too
and reported, with their saturation.

The trim is a descent: the air thickens as the aircraft goes down (about 3 %
a minute), which no perturbation model holds still. Every response is
therefore measured against a flight with the same autopilot and no command.
"""

from __future__ import annotations

import functools
import math
import sys
from pathlib import Path

import control as ct
import numpy as np
from flightsim.analysis.linearize import LinearModel, linearize
from flightsim.analysis.trim import TrimPoint, trim
from flightsim.autopilots import boksenbom_hood as bh
from flightsim.autopilots import boksenbom_hood_result as bhr
from flightsim.autopilots.controllers import load_controller
from flightsim.autopilots.linear_autopilot import LinearAutopilot
from flightsim.autopilots.zpk import Zpk
from flightsim.closedloop import metrics as mt
from flightsim.closedloop.flight import Flight
from flightsim.closedloop.profiles import Step
from flightsim.core.model import load_aircraft
from flightsim.core.params import Params, build
from flightsim.core.units import DEG
from flightsim.scenario.base import RunOptions, Scenario
from flightsim.scenario.campaign import CampaignCase, CampaignLeg, CampaignMetric
from flightsim.scenario.results import ScenarioResult
from flightsim.scenarios._common import (
    Channel,
    StepCell,
    angle,
    sampled_closed_loop_radius,
    step_matrix_png,
    text_table,
)

#: channels (plant outputs = sensor readings) and their inputs, in the document's order
CHANNELS = ("airspeed", "glide_path")
INPUTS = ("throttle", "elevator")
#: the aircraft states of A-bar, and the servo/engine/transducer states of the flown plant
AIRCRAFT_STATES = ["V", "alpha", "gamma", "q"]
#: control rate, Hz; controller discretization
RATE_HZ = 200.0
METHOD = "tustin"
#: c'11 (eq 5-10), the corrected c22 (ERRATA) and the printed one
C11 = ((1.0, 0.5), (0.1, 1.0))
C22_GAIN, C22_LEAD, C22_LAG = -0.5, 1.2, 0.02
#: g1: cross-feed factors of c'12 faster than this are dropped, rad/s
G1_OMEGA_MAX = 5.0
#: step time, s; flight lengths, s
T_STEP = 1.0
DURATION = 60.0
DURATION_QUICK = 30.0
#: a campaign flight, s (the quick form's: the responses have settled within it)
CAMPAIGN_DURATION = 30.0
#: pass-criterion steps: this fraction of the largest step the linear prediction keeps in limits
LINEAR_RANGE_MARGIN = 0.5
#: operational steps: ft/s and rad
OPERATIONAL = {"airspeed": 5.0, "glide_path": 1.0 * DEG}
#: pass limits
INTERACTION_RATIO_LIMIT = 1.10
TRACKING_LIMIT = 0.02


# ------------------------------------------------------------------------------ set-up
def reference_trim(params: Params) -> TrimPoint:
    """The document's condition from the file's [reference]: 275 ft/s, sea level, gamma -3 deg."""
    ref = params.aircraft.reference
    return trim(params, speed_ft_s=ref["speed"].value, altitude_ft=ref["altitude"].value,
                gamma_deg=math.degrees(ref["gamma"].value))


def lag(tau: float) -> Zpk:
    """``1 / (tau p + 1)`` (1 when tau is 0)."""
    return bh.lead_lag(1.0, 0.0, tau) if tau > 0 else Zpk.const(1.0)


def servo_transducer(params: Params) -> tuple[list[Zpk], list[Zpk]]:
    """S (throttle: the engine's lag; elevator: its actuator) and T (the sensors' lags), from the file."""
    ac = params.aircraft
    engine = next(e for e in ac.engines if e.throttle == "throttle")
    servo = [lag(engine.time_constant), lag(ac.controls["elevator"].actuator.time_constant)]
    trans = [lag(ac.sensors[c].time_constant) for c in CHANNELS]
    return servo, trans


def flown_plant(tp: TrimPoint) -> LinearModel:
    """The plant the runner flies, linearized: aircraft, elevator actuator, engine, transducer."""
    p = tp.params
    aux = ["act_elevator", "eng_J47"] + [f"sens_{c}" for c in CHANNELS if f"sens_{c}" in p.state_indices]
    return linearize(tp, states=AIRCRAFT_STATES + aux, inputs=list(INPUTS), outputs=list(CHANNELS))


def bh_design(tp: TrimPoint, c22_gain: float = C22_GAIN) -> bhr.BoksenbomHoodResult:
    """The non-interacting design on A-bar with the document's simplified cross-feeds."""
    a_bar = linearize(tp, states=AIRCRAFT_STATES, inputs=list(INPUTS), outputs=list(CHANNELS))
    servo, trans = servo_transducer(tp.params)
    c11 = Zpk.from_coeffs(*C11)
    c22 = bh.lead_lag(c22_gain, C22_LEAD, C22_LAG)
    exact = bh.design(a_bar.sys, [c11, c22], servo=servo, transducer=trans)
    c21 = exact.c_exact[1, 0]
    tau_e = tp.params.aircraft.controls["elevator"].actuator.time_constant
    q2 = bhr.CrossFeedEdit(drop_zeros=(-1.0 / tau_e,),
                          drop_poles=tuple(p for p in c21.poles if p.real > 1.0))
    g1 = bhr.CrossFeedEdit(omega_max=G1_OMEGA_MAX)
    return bh.design(a_bar.sys, [c11, c22], servo=servo, transducer=trans,
                     edits={(1, 0): q2, (0, 1): g1})


def printed_design(tp: TrimPoint) -> bhr.BoksenbomHoodResult:
    """Darcy & Forbes's controller exactly as printed (the shipped controller file darcy_printed:
    c'11 eq 5-10, c'21 eq 5-12, c22 = +7.5(1.2p+1)/(.02p+1), c'12 eq 5-14) on the same A-bar."""
    cf = load_controller("darcy_printed")
    a_bar = linearize(tp, states=AIRCRAFT_STATES, inputs=list(INPUTS), outputs=list(CHANNELS))
    servo, trans = servo_transducer(tp.params)
    return bh.design(a_bar.sys, cf.diagonal(), servo=servo, transducer=trans, given=cf.given())


def predicted_steps(design: bhr.BoksenbomHoodResult, duration: float) -> dict[str, dict[str, np.ndarray]]:
    """The design's own step responses (its closed loop, continuous): ``{cmd: {output: y}}`` per unit step."""
    t = np.linspace(0.0, duration - T_STEP, int(round((duration - T_STEP) * 100)) + 1)
    r = ct.step_response(design.closed_loop(), T=t)
    y = np.asarray(r.outputs).reshape(len(CHANNELS), len(CHANNELS), -1)
    return {c: {o: y[i, j] for i, o in enumerate(CHANNELS)} for j, c in enumerate(CHANNELS)} | {"t": t}


def linear_range_step(flight: Flight, channel: str, amplitude: float) -> tuple[float, str]:
    """Half the largest step (same sign) whose linear prediction keeps the controls inside their limits.

    Uses the linear prediction of ``flight`` (a step of ``amplitude`` on
    ``channel``), which scales with the step. Returns the step and which limit
    decides it.
    """
    ac = flight.log.params.aircraft
    lin = flight.linear
    worst = []
    for e in flight.effectors:
        ctl = ac.controls[e]
        trim_e = flight.trim[e]
        u = lin[e] / amplitude
        hi, lo = float(np.max(u)), float(np.min(u))
        if hi > 0:
            worst.append(((ctl.max - trim_e) / hi, f"{e} travel"))
        if lo < 0:
            worst.append(((trim_e - ctl.min) / -lo, f"{e} travel"))
        act = f"act_{e}"
        if ctl.actuator is not None and math.isfinite(ctl.actuator.rate_limit) and act in lin.states:
            rate = float(np.max(np.abs(np.diff(lin[act]) / np.diff(lin.t)))) / amplitude
            if rate > 0:
                worst.append((ctl.actuator.rate_limit / rate, f"{e} rate limit"))
    a, why = min(worst)
    a *= LINEAR_RANGE_MARGIN
    digits = 2 - int(math.floor(math.log10(a)))
    a = math.floor(a * 10 ** digits) / 10 ** digits
    return math.copysign(a, amplitude), why


# ------------------------------------------------------------------------------ the scenario
class F86GlidepathAirspeed(Scenario):
    """Airspeed and glide-path steps of the nonlinear F-86 under a Boksenbom-Hood autopilot."""

    name = "f86-glidepath-airspeed"
    title = "F-86 glide path and airspeed: a Boksenbom-Hood non-interacting autopilot on the nonlinear F-86"
    aircraft = ("F-86 (aircraft/f86.toml) at Darcy & Forbes's condition: sea level, 275 ft/s, "
                "gamma -3 deg; throttle through the J47's 2 s lag, elevator servo 0.04 s with a "
                "40 deg/s rate limit, airspeed transducer 0.2 s")
    verifies = (
        "That a transfer-matrix non-interacting design (Boksenbom-Hood, Darcy & Forbes 1958) that "
        "passes the characteristic-equation test flies the nonlinear aircraft as its own analysis "
        "predicts. Plant A-bar from the exact linearization, servos and transducers from the "
        "aircraft file (Appendix III's), c'11 = .5(2p+1)/(.1p+1) (eq 5-10), c22 = "
        "-0.5(1.2p+1)/(.02p+1) (the printed +7.5 fails the test, ERRATA), cross-feeds simplified "
        "as the document's q2 and g1; controller at 200 Hz (Tustin).\n"
        "Pass: the characteristic equation |I + D'| has no right-half-plane root, each flight is "
        "stable (completed; sampled closed loop inside the unit circle), and, for steps small "
        "enough that the linear prediction keeps every control inside its limits, the measured "
        "peak interaction is within 10 % of the design's interaction transfer functions' and the "
        "commanded channel within 2 % RMS of the linear prediction (responses against a flight "
        "with no command: the descent's thickening air is common to both). Reported beside: "
        "operational steps (5 ft/s, 1 deg), which saturate the controls, and Darcy & Forbes's "
        "controller as printed (controller file darcy_printed) flown: unstable, with the "
        "right-half-plane roots its printed c22 sign and c'12 gain give.")

    def run(self, options: RunOptions) -> ScenarioResult:
        """Trim, linearize, design, test, fly the steps, measure, judge."""
        res = self.new_result()
        prog = options.progress
        duration = DURATION_QUICK if options.quick else DURATION
        prog.start(8 if not options.quick else 6, "trim, linearize, design")
        params = build(load_aircraft("f86"))
        tp = reference_trim(params)
        design = bh_design(tp)
        printed = printed_design(tp)
        plant = flown_plant(tp)
        ap = LinearAutopilot(design.controller(), rate_hz=RATE_HZ, method=METHOD, name="boksenbom-hood")

        cl = np.asarray(design.characteristic_roots)
        res.data["design"] = {"c": {f"c{i + 1}{j + 1}": design.c[i, j].format("time")
                                    for i in range(2) for j in range(2)},
                              "characteristic_roots": [[z.real, z.imag] for z in cl],
                              "char_eq_zeros": [[z.real, z.imag] for z in design.char_eq.zeros]}
        res.add("design.characteristic_equation_test", bool(design.stable), kind="true",
                description=f"zeros of |I + D'| and closed-loop roots in the LHP; max Re = "
                            f"{cl.real.max():.4g}")
        pc = np.asarray(printed.characteristic_roots)
        rhp = sorted(float(z.real) for z in pc if z.real >= 0)
        why = ("c22's printed sign (+7.5: a root of 1 + Y_o2 near +4.4, errata darcy-c22-sign) and "
               "c'12's printed gain (2.045 where the a-bar_ij give about -31: a root near +0.05, "
               "errata darcy-c12)")
        res.data["printed_design"] = {"controller": "darcy_printed (as printed, eqs 5-10, 5-12, "
                                                    "5-14 and c22)",
                                      "c": {f"c{i + 1}{j + 1}": printed.c[i, j].format("time")
                                            for i in range(2) for j in range(2)},
                                      "characteristic_roots": [[z.real, z.imag] for z in pc],
                                      "rhp_roots": rhp, "why": why,
                                      "loop_roots_channel_2": [[z.real, z.imag] for z in
                                                               printed.Y_o_loop_roots[1]]}
        res.add("printed_design.characteristic_equation_test", bool(printed.stable),
                description="Darcy & Forbes's controller as printed: UNSTABLE, right-half-plane "
                            f"roots {', '.join(f'{r:+.4g}' for r in rhp)}, from {why}")
        radius = sampled_closed_loop_radius(plant, ap)
        res.add("design.sampled_slowest_decay", math.log(radius) * RATE_HZ, unit="1/s",
                description=f"ln max|z| / T of the closed loop sampled at {RATE_HZ:g} Hz "
                            f"(negative: stable; max|z| = {radius:.8f})")

        pred = predicted_steps(design, duration)
        prog.step("flight with no command (the descent's own drift)")
        base = self.fly(params, tp, ap, {}, duration, linear=plant)
        res.flights["no_command"] = base
        res.add("no_command.drift_airspeed", float(base.response("airspeed")[-1]), unit="ft/s",
                description=f"airspeed change with no command in {duration:g} s (descent, "
                            f"{base['h'][-1] - base['h'][0]:.0f} ft)")

        flights = {}
        amps = {}
        for ch in CHANNELS:
            prog.step(f"sizing the {ch} step from its linear prediction")
            probe = self.fly(params, tp, ap, {ch: Step(OPERATIONAL[ch], T_STEP)}, duration, linear=plant)
            amp, why = linear_range_step(probe, ch, OPERATIONAL[ch])
            amps[ch] = amp
            prog.step(f"{ch} step, linear range")
            f = self.fly(params, tp, ap, {ch: Step(amp, T_STEP)}, duration, linear=plant)
            flights[ch] = f
            res.flights[f"{ch}_step"] = f
            unit = "ft/s" if ch == "airspeed" else "deg"
            shown = amp if ch == "airspeed" else amp / DEG
            res.add(f"{ch}_step.amplitude", shown, unit=unit,
                    description=f"half the largest step the linear prediction keeps within limits "
                                f"(decided by the {why})")
            self._flight_metrics(res, ch, f, base, amp, pred, radius, checked=True)
            res.flights[f"{ch}_step_operational"] = probe
            self._flight_metrics(res, ch, probe, base, OPERATIONAL[ch], pred, radius, checked=False)
            for label, flown in (("linear range", f), ("operational", probe)):  # written while we fly on
                res.record_flight(f"{ch} step ({label})", flown, {"airspeed": "ft/s", "glide_path": "rad"},
                                  baseline=base)

        if not options.quick:
            prog.step("the printed design (as printed: unstable)")
            ap_p = LinearAutopilot(printed.controller(), rate_hz=RATE_HZ, method=METHOD,
                                   name="boksenbom-hood-printed")
            fp = self.fly(params, tp, ap_p, {"glide_path": Step(amps["glide_path"], T_STEP)}, duration)
            res.flights["printed_design"] = fp
            res.add("printed_design.completed", fp.completed,
                    description=f"{fp.reason}; peak |glide-path change| "
                                f"{math.degrees(mt.peak_abs(fp.t, fp.response('glide_path'))):.3g} deg")
            sat = sum(u.time_saturated_s for u in mt.control_usage(fp).values())
            res.add("printed_design.time_saturated", sat, unit="s",
                    description="time the controls sat at a limit (the unstable root runs into them)")

        self._tables(res, flights, amps, pred)
        m = mt.interaction_matrix({c: flights[c].t for c in CHANNELS},
                                  {c: {o: mt.response(flights[c], o, base) for o in CHANNELS}
                                   for c in CHANNELS}, amps, scales=amps, t_from=T_STEP)
        res.data["interaction_matrix"] = m.to_dict()
        res.data["interaction_matrix_note"] = ("linear-range steps, in units of each channel's step "
                                               "(peak off-axis / its own step, per commanded step)")
        if options.png_dir is not None:
            self._pngs(res, flights, amps, base, options.png_dir)
        if options.quick:
            res.notes.append(f"quick form: {duration:g} s flights, printed design not flown")
        return res

    # -- campaigns ----------------------------------------------------------------------
    def campaign_case(self, options: RunOptions | None = None) -> CampaignCase:
        """The design, and its linear-range steps sized on the nominal model, flown on each
        dispersed aircraft with a flight with no command first (the baseline every response is
        measured against, as in run()); the scenario's checked limits: interaction within 10 %
        of the design's prediction, tracking within 2 % RMS of the nominal linear prediction, no
        time at a control limit, every flight completed."""
        params = build(load_aircraft("f86"))
        tp = reference_trim(params)
        design = bh_design(tp)
        plant = flown_plant(tp)
        ap = LinearAutopilot(design.controller(), rate_hz=RATE_HZ, method=METHOD, name="boksenbom-hood")
        duration = CAMPAIGN_DURATION
        pred = predicted_steps(design, duration)
        legs = [CampaignLeg("no_command", {}, list(CHANNELS))]
        amps, predicted = {}, {}
        for ch in CHANNELS:
            off = "glide_path" if ch == "airspeed" else "airspeed"
            probe = self.fly(params, tp, ap, {ch: Step(OPERATIONAL[ch], T_STEP)}, duration, linear=plant)
            amp, _ = linear_range_step(probe, ch, OPERATIONAL[ch])
            f = self.fly(params, tp, ap, {ch: Step(amp, T_STEP)}, duration, linear=plant)
            amps[ch] = amp
            predicted[ch] = float(np.max(np.abs(pred[ch][off])))
            legs.append(CampaignLeg(f"{ch}_step", {ch: Step(amp, T_STEP)}, list(CHANNELS), T_STEP,
                                    {ch: f.linear_response(ch)}))
        metrics = []
        for ch in CHANNELS:
            off = "glide_path" if ch == "airspeed" else "airspeed"
            metrics += [
                CampaignMetric(f"{ch}_step.interaction_ratio", "1", INTERACTION_RATIO_LIMIT,
                               description=f"peak |{off}| over the {ch} step (minus the no-command "
                                           "flight) over the design's predicted"),
                CampaignMetric(f"{ch}_step.tracking_rms", "%", 100 * TRACKING_LIMIT,
                               description=f"RMS of {ch} (minus the no-command flight) minus the nominal "
                                           "linear prediction, over the step"),
                CampaignMetric(f"{ch}_step.time_saturated", "s", 0.0,
                               description="time the throttle or elevator was clipped at its travel or "
                                           "moved at its rate limit")]
        metrics.append(CampaignMetric("completed", "", None, kind="true",
                                      description="the three flights flew their whole length"))
        units = {"airspeed": "ft/s", "glide_path": "rad"}
        return CampaignCase(self.name, params, tp, ap, 1.0 / RATE_HZ, duration, legs, metrics,
                            functools.partial(campaign_metrics, amplitudes=amps, predicted=predicted),
                            {}, Path(__file__).with_name("f86_glidepath_airspeed.dispersions.toml"), units,
                            f"linear-range steps ({amps['airspeed']:.3g} ft/s, "
                            f"{amps['glide_path'] / DEG:.3g} deg), {duration:g} s, against a flight with "
                            "no command", baseline="no_command")

    def _flight_metrics(self, res: ScenarioResult, ch: str, f: Flight, base: Flight, amp: float,
                        pred: dict, radius: float, checked: bool) -> None:
        off = "glide_path" if ch == "airspeed" else "airspeed"
        pre = f"{ch}_step" if checked else f"operational.{ch}_step"
        y = mt.response(f, ch, base)
        o = mt.response(f, off, base)
        ylin = f.linear_response(ch)
        res.add(f"{pre}.stable", bool(f.completed and radius < 1.0),
                kind="true" if checked else "max", description=f.reason)
        measured = mt.peak_abs(f.t, o, T_STEP) / abs(amp)
        predicted = float(np.max(np.abs(pred[ch][off])))
        ou = "ft/s per rad" if off == "airspeed" else "rad per ft/s"
        res.add(f"{pre}.interaction", measured, unit=ou,
                description=f"peak |{off}| over the {ch} step (nonlinear, minus the no-command flight)")
        res.add(f"{pre}.interaction_predicted", predicted, unit=ou,
                description=f"the design's {off}/{ch}_cmd step response peak (d'ij/|I+D'|)")
        res.add(f"{pre}.interaction_ratio", measured / predicted if predicted > 0 else math.inf,
                INTERACTION_RATIO_LIMIT if checked else None, unit="1",
                description="measured over predicted interaction")
        res.add(f"{pre}.tracking_rms", 100 * mt.rms_difference(y, ylin, amp),
                100 * TRACKING_LIMIT if checked else None, unit="%",
                description=f"RMS of nonlinear minus linear {ch} over the step")
        usage = mt.control_usage(f)
        sat = sum(u.time_saturated_s for u in usage.values())
        res.add(f"{pre}.time_saturated", sat, 0.0 if checked else None, unit="s",
                description="time the throttle or elevator was clipped at its travel or moved at "
                            "its rate limit (summed over the two)")
        if checked:
            sm = mt.step_metrics(f.t, y, amp, T_STEP)
            res.add(f"{pre}.rise_time", sm.rise_time_s, unit="s", description="10-90 %")
            res.add(f"{pre}.settling_time", sm.settling_time_s, unit="s", description="2 % band")
            res.add(f"{pre}.overshoot", 100 * sm.overshoot, unit="%")
            res.add(f"{pre}.steady_state_error", 100 * sm.steady_state_error, unit="%",
                    description=f"(final - command) / command at t = {f.t[-1]:g} s")
            for e, u in usage.items():
                shown = math.degrees(u.peak) if u.unit == "rad" else u.peak
                res.add(f"{pre}.{e}_peak", shown, unit="deg" if u.unit == "rad" else "1",
                        description=f"peak excursion from trim ({100 * u.travel_used:.3g} % of travel)")

    def _tables(self, res: ScenarioResult, flights, amps, pred) -> None:
        rows = []
        for pre, lab in (("", "linear range"), ("operational.", "operational")):
            for ch in CHANNELS:
                m = {k: res.metric(f"{pre}{ch}_step.{k}").value for k in
                     ("interaction", "interaction_predicted", "interaction_ratio", "time_saturated")}
                amp = amps[ch] if not pre else OPERATIONAL[ch]
                a = f"{amp:.3g} ft/s" if ch == "airspeed" else f"{amp / DEG:.3g} deg"
                rows.append([lab, f"{ch} {a}", f"{m['interaction']:.4g}",
                             f"{m['interaction_predicted']:.4g}", f"{m['interaction_ratio']:.3g}",
                             f"{m['time_saturated']:.3g}"])
        res.tables.append(text_table(
            ["steps", "commanded", "measured", "predicted", "ratio", "s at a limit"], rows,
            title="Interaction: peak off-axis per unit step (glide path in rad, airspeed in ft/s)"))

    def _pngs(self, res, flights, amps, base, directory) -> None:
        chans = [Channel("airspeed", "V", "ft/s"), angle("glide_path", "γ")]
        for key, fl, am in (("linear-range", flights, amps),
                            ("operational", {c: res.flights[f"{c}_step_operational"] for c in CHANNELS},
                             OPERATIONAL)):
            cells = {}
            for ch in CHANNELS:
                f = fl[ch]
                for out in CHANNELS:
                    cells[(out, ch)] = StepCell(f.t, mt.response(f, out, base), f.linear_response(out))
            a = ", ".join(f"{am[c]:.3g} ft/s" if c == "airspeed" else f"{am[c] / DEG:.3g} deg"
                          for c in CHANNELS)
            note = (f"steps {a} at t = {T_STEP:g} s; nonlinear (minus the no-command flight) solid, "
                    "linear prediction dashed")
            path = directory / f"{self.name}-{key}-steps.png"
            res.pngs.append(str(step_matrix_png(path, chans, chans, cells, am,
                                                f"F-86, Boksenbom-Hood autopilot, {key} steps",
                                                {c: T_STEP for c in CHANNELS}, note)))


def campaign_metrics(stats: dict, amplitudes: dict, predicted: dict) -> dict:
    """The campaign metrics of one sample from its flights' statistics (see campaign_case; the
    step legs' statistics are of the responses minus the no-command flight's)."""
    v = {"completed": bool(all(stats[f"{leg}.completed"] for leg in ("no_command", *(f"{c}_step"
                                                                                   for c in CHANNELS))))}
    for ch in CHANNELS:
        off = "glide_path" if ch == "airspeed" else "airspeed"
        amp = abs(amplitudes[ch])
        v[f"{ch}_step.interaction_ratio"] = stats[f"{ch}_step.{off}.peak"] / amp / predicted[ch]
        v[f"{ch}_step.tracking_rms"] = 100 * stats[f"{ch}_step.{ch}.rms_ref"] / amp
        v[f"{ch}_step.time_saturated"] = stats.get(f"{ch}_step.time_saturated", math.nan)
    return v


SCENARIO = F86GlidepathAirspeed()

if __name__ == "__main__":
    sys.exit(SCENARIO.main())
