"""Shared flight of Hess's sequential-loop-closure SCAS examples (the AFTI F-16 and the HARV).

A :class:`SequentialScenario` trims an aircraft at its file's reference,
linearizes it as Hess's model is written (no actuators), closes Hess's loops
in his order with his compensators (:func:`flightsim.autopilots.sequential.
sequential_loop_closure`), and flies the controller on the nonlinear
aircraft, with its actuators' lags and rate and position limits, against the
linear prediction of the plant that includes them: a unit roll-rate
doublet (1 deg/s, the command of Hess's figures), judged, and a larger one,
reported.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from flightsim.analysis.linearize import linearize
from flightsim.analysis.trim import TrimPoint, trim
from flightsim.autopilots import sequential as sq
from flightsim.autopilots.linear_autopilot import LinearAutopilot
from flightsim.autopilots.pseudo_controls import PseudoControl
from flightsim.closedloop import metrics as mt
from flightsim.closedloop.profiles import Doublet
from flightsim.closedloop.records import Flight
from flightsim.core.model import load_aircraft
from flightsim.core.params import Params, build
from flightsim.scenario.base import RunOptions, Scenario
from flightsim.scenario.campaign import CampaignCase, CampaignLeg, CampaignMetric
from flightsim.scenario.results import ScenarioResult
from flightsim.scenarios._common import (
    DEG,
    Channel,
    StepCell,
    angle,
    rightmost_root,
    sampled_closed_loop_radius,
    step_matrix_png,
)

#: pass limits: RMS (nonlinear - linear) over the doublet; off-axis peak against the prediction
TRACKING_LIMIT = 0.02
OFF_AXIS_LIMIT = 0.10


class SequentialScenario(Scenario):
    """Base of the Hess SCAS scenarios; subclasses set the class attributes below.

    Attributes
    ----------
    aircraft_file : str
        Shipped aircraft name.
    design_states : list of str
        The states of Hess's model (the linearization the design is made on).
    axes : str
        Their rate axes (``"stability"`` or ``"body"``).
    effectors : list of str
        The aircraft controls the controller drives (Hess's effector order).
    outputs : list of str
        Controlled outputs, in loop order's channels (aircraft output names).
    loops : list of (output, input, compensator)
        Hess's loops in closure order (inputs are effectors or pseudo-controls),
        compensators in internal units.
    pseudo_control : PseudoControl or None
    channel_units : dict
        Unit of each output for the recording (``"rad/s"``, ``"rad"``, ``"ft/s^2"``).
    display : list of Channel
        How the outputs are shown in the PNG.
    signals : dict
        Runner signal names where they differ (stability-axis rates).
    extra_states : list of str
        States the flown plant adds to the design's (besides actuators), e.g. ``phi``.
    neutral_states : list of str
        States whose mode the loops leave neutral (excluded from the sampled-loop check).
    judge_sampled_loop : bool
        Whether the flight's ``stable`` needs the sampled closed loop of the flown plant
        inside the unit circle (False when the design's model leaves out a slow mode the
        flown plant has: the check is then reported only).
    """

    aircraft_file = ""
    design_states: Sequence[str] = ()
    axes = "stability"
    effectors: Sequence[str] = ()
    outputs: Sequence[str] = ()
    loops: Sequence[tuple[str, str, Any]] = ()
    pseudo_control: PseudoControl | None = None
    channel_units: dict = {}
    display: Sequence[Channel] = ()
    signals: dict = {}
    extra_states: Sequence[str] = ()
    neutral_states: Sequence[str] = ()
    judge_sampled_loop = True
    command = "p"
    amplitude = 1.0 * DEG
    amplitude_large = 10.0 * DEG
    t_start = 1.0
    width = 2.0
    duration = 20.0
    duration_quick = 10.0
    rate_hz = 200.0
    method = "tustin"

    def reference_trim(self, params: Params) -> TrimPoint:
        """Level trim at the file's reference Mach number and altitude."""
        ref = params.aircraft.reference
        return trim(params, mach=ref["mach"].value, altitude_ft=ref["altitude"].value, gamma_deg=0.0)

    def designs(self, tp: TrimPoint):
        """``(design on Hess's model, the same loops on the plant with actuators, that plant)``."""
        model = linearize(tp, states=list(self.design_states), axes=self.axes,
                          inputs=list(self.effectors), outputs=list(self.outputs))
        acts = [f"act_{e}" for e in self.effectors]
        flown = linearize(tp, states=[*self.design_states, *self.extra_states, *acts], axes=self.axes,
                          inputs=list(self.effectors), outputs=list(self.outputs))
        d = sq.sequential_loop_closure(model.sys, list(self.loops), pseudo_control=self.pseudo_control)
        da = sq.sequential_loop_closure(flown.sys, list(self.loops), pseudo_control=self.pseudo_control)
        return d, da, flown

    def run(self, options: RunOptions) -> ScenarioResult:
        """Trim, linearize, close the loops, fly the doublets, measure, judge."""
        res = self.new_result()
        prog = options.progress
        duration = self.duration_quick if options.quick else self.duration
        prog.start(2 if not options.quick else 1, "trim, linearize, close the loops")
        params = build(load_aircraft(self.aircraft_file))
        tp = self.reference_trim(params)
        d, da, flown = self.designs(tp)
        ap = LinearAutopilot(d.controller(), rate_hz=self.rate_hz, method=self.method,
                             name=f"{self.name}-scas")
        res.add("design.stable", bool(d.stable), kind="true",
                description="closed loop on Hess's model (no actuators), commands to outputs")
        for k, (ld, la) in enumerate(zip(d.loops, da.loops, strict=True)):
            lp = ld.loop
            res.add(f"design.loop{k + 1}.crossover", ld.crossover_rad_s, unit="rad/s",
                    description=f"{lp.output} <- {lp.input}; with the actuators "
                                f"{la.crossover_rad_s:.3g} rad/s")
            res.add(f"design.loop{k + 1}.phase_margin", ld.phase_margin_deg, unit="deg",
                    description=f"with the actuators {la.phase_margin_deg:.3g} deg")
        z = rightmost_root(da.closed_loop())
        kind = "stable" if z.real < -1e-9 else ("neutral" if z.real <= 1e-9 else
                                                f"divergent, doubling in {math.log(2) / z.real:.3g} s")
        extra = ", ".join(self.extra_states) or "no"
        res.add("flown_plant.rightmost_root", z.real, unit="1/s",
                description=f"closed loop on the plant flown (actuators, {extra} extra states), "
                            f"continuous: {kind}")
        radius = sampled_closed_loop_radius(flown, ap, exclude=list(self.neutral_states))
        res.data["loops"] = d.to_dict()
        flights = {}
        for key, amp in (("doublet", self.amplitude), ("large_doublet", self.amplitude_large)):
            if key == "large_doublet" and options.quick:
                continue
            prog.step(f"{self.command} doublet {amp / DEG:g} deg/s")
            f = self.fly(params, tp, ap, {self.command: Doublet(amp, self.t_start, self.width)}, duration,
                    linear=flown, signals=dict(self.signals))
            flights[key] = f
            res.flights[key] = f
            res.record_flight(f"{self.command} doublet {_amplitude(f) / DEG:g} deg/s", f,
                              dict(self.channel_units))
            self._metrics(res, key, f, amp, radius, checked=key == "doublet")
        if options.png_dir is not None:
            self._pngs(res, flights, options.png_dir)
        if options.quick:
            res.notes.append(f"quick form: {duration:g} s, no large doublet")
        return res

    # -- campaigns ----------------------------------------------------------------------
    def campaign_case(self, options: RunOptions | None = None) -> CampaignCase:
        """The loops closed on the nominal model and the checked doublet (``duration`` s), flown
        on each dispersed aircraft after a flight with no command (the baseline the doublet's
        responses are measured against, so that what the sample's sensor biases and offsets do
        without a command is not counted as the law's response), with the scenario's limits:
        command tracking against the nominal linear prediction, each off-axis peak within 10 % of
        the nominal prediction's, both flights completed; the time at an effector limit reported."""
        # lazy: the runner (numba), as run() gets it through Scenario.fly
        from flightsim.closedloop.flight import fly

        params = build(load_aircraft(self.aircraft_file))
        tp = self.reference_trim(params)
        d, _, flown = self.designs(tp)
        ap = LinearAutopilot(d.controller(), rate_hz=self.rate_hz, method=self.method,
                             name=f"{self.name}-scas")
        cmd = {self.command: Doublet(self.amplitude, self.t_start, self.width)}
        dt = 1.0 / self.rate_hz
        nominal = fly(params, tp, ap, cmd, self.duration, dt, linear=flown, signals=dict(self.signals),
                      sensor_errors=False)
        others = [o for o in self.outputs if o != self.command]
        lin_peaks = {o: mt.peak_abs(nominal.t, nominal.linear_response(o)) for o in others}
        legs = [CampaignLeg("no_command", {}, list(self.outputs)),
                CampaignLeg("doublet", cmd, list(self.outputs), 0.0,
                            {self.command: nominal.linear_response(self.command)})]
        metrics = [CampaignMetric("doublet.tracking_rms", "%", 100 * TRACKING_LIMIT,
                                  description=f"RMS of {self.command} minus the nominal linear prediction "
                                              "over the amplitude")]
        metrics += [CampaignMetric(f"doublet.off_axis.{o}_vs_linear", "%", 100 * OFF_AXIS_LIMIT,
                                   description=f"|peak {o} / the nominal linear peak - 1|") for o in others]
        metrics.append(CampaignMetric("doublet.time_saturated", "s", None,
                                      description="time an effector was clipped at its travel or moved "
                                                  "at its rate limit (reported, as in run())"))
        metrics.append(CampaignMetric("completed", "", None, kind="true",
                                      description="both flights flew their whole length"))
        units = {}
        sig_units = {s.name: s.unit for s in (*params.outputs, *params.states)}
        sig_units.update({"p_s": "rad/s", "r_s": "rad/s"})
        for m in ap.measurements:
            units[m] = sig_units.get(dict(self.signals).get(m, m), "1")
        evaluate = functools.partial(sequential_campaign_metrics, command=self.command, others=others,
                                     amplitude=self.amplitude, lin_peaks=lin_peaks)
        module = Path(__import__(type(self).__module__, fromlist=["_"]).__file__)
        return CampaignCase(self.name, params, tp, ap, dt, self.duration, legs, metrics, evaluate,
                            dict(self.signals), module.with_name(f"{module.stem}.dispersions.toml"), units,
                            f"{self.command} doublet {self.amplitude / DEG:g}, {self.duration:g} s, "
                            "against a flight with no command", baseline="no_command")

    def _metrics(self, res: ScenarioResult, key: str, f: Flight, amp: float, radius: float,
                 checked: bool) -> None:
        ch = self.command
        others = [o for o in self.outputs if o != ch]
        y, ylin = f.response(ch), f.linear_response(ch)
        cmd = f.command_values[:, f.commands.index(ch)]
        left_out = (f" ({', '.join(self.neutral_states)} left out: neutral)"
                    if self.neutral_states else "")
        if self.judge_sampled_loop:
            res.add(f"{key}.stable", bool(f.completed and radius < 1.0),
                    kind="true" if checked else "max",
                    description=f"{f.reason}; sampled closed loop max |z| = {radius:.6f}{left_out}")
        else:
            res.add(f"{key}.completed", bool(f.completed), kind="true" if checked else "max",
                    description=f"{f.reason}; sampled closed loop of the flown plant max |z| = "
                                f"{radius:.6f} (reported: see flown_plant.rightmost_root)")
        res.add(f"{key}.tracking_rms", 100 * mt.rms_difference(y, ylin, amp),
                100 * TRACKING_LIMIT if checked else None, unit="%",
                description=f"RMS of nonlinear minus linear {ch} over the doublet amplitude")
        res.add(f"{key}.command_following_rms", 100 * mt.rms_difference(y, cmd, amp), unit="%",
                description=f"RMS of {ch} minus its command over the amplitude")
        for o in others:
            per = f"{self.channel_units[o]} per rad/s"
            meas = mt.peak_abs(f.t, f.response(o)) / amp
            pred = mt.peak_abs(f.t, f.linear_response(o)) / amp
            res.add(f"{key}.off_axis.{o}", meas, unit=per,
                    description=f"peak |{o}| per unit {ch} command (nonlinear)")
            res.add(f"{key}.off_axis.{o}_linear", pred, unit=per, description="the linear prediction's")
            res.add(f"{key}.off_axis.{o}_vs_linear", 100 * abs(meas / pred - 1.0) if pred > 0 else math.inf,
                    100 * OFF_AXIS_LIMIT if checked else None, unit="%",
                    description="|nonlinear peak / linear peak - 1|")
        usage = mt.control_usage(f)
        res.add(f"{key}.time_saturated", sum(u.time_saturated_s for u in usage.values()), unit="s",
                description="time any effector was clipped at its travel or moved at its rate limit")
        big = max(usage.values(), key=lambda u: u.travel_used)
        res.add(f"{key}.most_used_effector_travel", 100 * big.travel_used, unit="%",
                description=f"{big.name}: peak excursion over its travel from trim")

    def _pngs(self, res: ScenarioResult, flights: dict, directory) -> None:
        cmd_ch = next(c for c in self.display if c.name == self.command)
        for key, f in flights.items():
            amp = _amplitude(f)
            cells = {(o, self.command): StepCell(f.t, f.response(o), f.linear_response(o))
                     for o in self.outputs}
            trace = f.command_values[:, f.commands.index(self.command)] / amp
            note = (f"{amp / DEG:g} deg/s doublet at t = {self.t_start:g} s ({self.width:g} s each way); "
                    "nonlinear solid, linear prediction (with actuators) dashed")
            path = directory / f"{self.name}-{key.replace('_', '-')}.png"
            res.pngs.append(str(step_matrix_png(path, list(self.display), [cmd_ch], cells,
                                                {self.command: amp}, self.title, None, note,
                                                command_traces={self.command: trace},
                                                kind="doublet")))


def sequential_campaign_metrics(stats: dict, command: str, others: list, amplitude: float,
                                lin_peaks: dict) -> dict:
    """The campaign metrics of one sample of a sequential-loop scenario (see campaign_case; the
    doublet's statistics are of its responses minus the same sample's no-command flight's)."""
    v = {"doublet.tracking_rms": 100 * stats[f"doublet.{command}.rms_ref"] / amplitude,
         "doublet.time_saturated": stats.get("doublet.time_saturated", math.nan),
         "completed": all(bool(v) for s, v in stats.items() if s.endswith(".completed"))}
    for o in others:
        pred = lin_peaks[o]
        v[f"doublet.off_axis.{o}_vs_linear"] = (100 * abs(stats[f"doublet.{o}.peak"] / pred - 1.0)
                                                if pred > 0 else math.inf)
    return v


def _amplitude(f: Flight) -> float:
    """The amplitude of the flight's (one) doublet command."""
    (prof,) = f.meta["commands"].values()
    return float(prof["amplitude"])


def roll_rate(label: str = "p") -> Channel:
    """Roll rate, rad/s shown in deg/s."""
    return Channel("p", label, "deg/s", 1.0 / DEG)


__all__ = ["SequentialScenario", "angle", "roll_rate"]
