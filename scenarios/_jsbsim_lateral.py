"""Bank-angle / sideslip decoupling of a stock JSBSim aircraft, designed from its own linearization.

The shared body of the ``jsbsim-*`` lateral scenarios: a subclass names the stock model,
its condition, the closed-loop roots and the limits. What each run does:

1. Load the stock model (``jsbsim:NAME``, :func:`flightsim.jsbsim.stock.stock_plant`), trim
   it in steady level flight with FGTrim and the Newton polish
   (:func:`flightsim.jsbsim.stock_trim.trim_stock`).
2. Linearize JSBSim's model at that trim by central differences through its property tree
   (:func:`flightsim.jsbsim.stock_linear.linearize_stock`; states beta, phi, p, r in
   stability axes, inputs aileron and rudder), and check it against JSBSim's own
   FGLinearization of the same aircraft (a metric with a limit).
3. Design Gilbert's decoupling law (Falb-Wolovich state feedback,
   :func:`flightsim.autopilots.falb_wolovich.design`) on that model with the controls'
   side force left out of the design model (the beta row of B, as Parashar's design
   model has it: with it, beta would have relative degree 1 through a side force of a
   few thousandths per rad, and a law that used it would ask for radians of rudder);
   each channel gets two roots and a unit steady-state gain.
4. Fly 1 deg phi and beta steps on JSBSim (each command one JSBSim frame late, the law at
   200 Hz with a zero-order hold), with the linear prediction of the full linearization.
5. Fly a small dispersed campaign on JSBSim: the first samples of ``flightsim campaign``'s
   (:meth:`JSBSimLateralDecoupling.campaign_case`, the scenario's default dispersion file,
   seed 0; :mod:`flightsim.campaign.jsbsim_flights`), and report its pass probability. Each
   sample flies the two steps and a flight without a command under the same disturbance; a
   step's interaction is the peak of its off-axis response minus that flight's (what the
   step causes).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from pathlib import Path

import numpy as np
from flightsim.autopilots import falb_wolovich as fw
from flightsim.autopilots.linear_autopilot import LinearAutopilot
from flightsim.closedloop import metrics as mt
from flightsim.closedloop.profiles import Step
from flightsim.core.units import DEG
from flightsim.scenario.base import RunOptions, Scenario
from flightsim.scenario.campaign import CampaignLeg, CampaignMetric, CampaignRequirement, JSBSimCampaignCase
from flightsim.scenario.results import ScenarioResult
from flightsim.scenarios._common import (
    StepCell,
    angle,
    sampled_closed_loop_radius,
    step_matrix_png,
    text_table,
)

CHANNELS = ("phi", "beta")
STATES = ["beta", "phi", "p", "r"]
EFFECTORS = ["aileron", "rudder"]
#: the design uses stability-axis p, r; the runner gives them as p_s, r_s
SIGNALS = {"p": "p_s", "r": "r_s"}
#: control rate, Hz; JSBSim's step, s
RATE_HZ = 200.0
DT = 1.0 / 400.0
AMPLITUDE = 1.0 * DEG
T_STEP = 1.0
#: the linearization check: largest |central differences - FGLinearization| / largest |entry|
LINEARIZATION_LIMIT = 1e-4


def campaign_metrics(stats: dict, amplitude: float) -> dict:
    """The metrics of a ``flightsim campaign`` sample from its legs' statistics: each step's
    interaction, the peak of its off-axis response minus the no-command flight's from the step
    on, in % of the step, and every flight completed."""
    vals = {"no_command.completed": bool(stats["no_command.completed"])}
    for ch in CHANNELS:
        off = "beta" if ch == "phi" else "phi"
        vals[f"{ch}_step.interaction"] = 100 * stats[f"{ch}_step.{off}.peak"] / amplitude
        vals[f"{ch}_step.completed"] = bool(stats[f"{ch}_step.completed"])
    return vals


class JSBSimLateralDecoupling(Scenario):
    """Base of the stock-JSBSim lateral decoupling scenarios (see the module docstring)."""

    #: stock model and condition (keywords of trim_stock)
    stock: str = ""
    condition: dict = {}
    #: closed-loop roots per channel (phi and beta: two each)
    roots: dict = {}
    duration: float = 40.0
    duration_quick: float = 20.0
    #: pass limits, fractions of the step
    interaction_limit: float = 0.05
    tracking_limit: float = 0.02
    sse_limit: float = 0.02
    #: campaign: samples (full, quick), flight length (the dispersions: <module>.dispersions.toml)
    campaign_n: tuple[int, int] = (40, 6)
    campaign_duration: float = 15.0
    earth = "JSBSim's rotating WGS-84 Earth (its own gravity, its standard atmosphere)"
    atmosphere = "JSBSim's standard atmosphere, calm (the campaign adds a constant wind)"

    def add_arguments(self, parser) -> None:
        """``--samples N``: campaign samples (0: no campaign)."""
        parser.add_argument("--samples", type=int, metavar="N",
                            help=f"dispersed JSBSim campaign samples (default {self.campaign_n[0]}, "
                                 f"--quick {self.campaign_n[1]}; 0 for none)")

    def check(self, options: RunOptions) -> None:
        """Refuse a negative ``--samples``."""
        n = options.extra.get("samples")
        if n is not None and n < 0:
            from flightsim.scenario.results import ScenarioError

            raise ScenarioError(f"--samples {n}: expected 0 or more")

    # ------------------------------------------------------------------------------ design
    def design(self):
        """``(plant, trim, linear model, FGLinearization difference, design, autopilot)``."""
        # lazy: JSBSim, for these scenarios' runs only
        from flightsim.jsbsim.stock import stock_plant
        from flightsim.jsbsim.stock_linear import lateral_model, linearize_stock
        from flightsim.jsbsim.stock_trim import trim_stock

        plant = stock_plant(self.stock, DT)
        tp = trim_stock(plant, **self.condition)
        lm = linearize_stock(plant, tp, "parashar", inputs=EFFECTORS, outputs=list(CHANNELS))
        fg = lateral_model(plant, tp, "stability", tuple(EFFECTORS))
        scale = max(float(np.max(np.abs(fg.A))), float(np.max(np.abs(fg.B))))
        diff = max(float(np.max(np.abs(lm.A - fg.A))), float(np.max(np.abs(lm.B - fg.B)))) / scale
        B = lm.B.copy()
        B[STATES.index("beta")] = 0.0  # the controls' side force, left out of the design model
        import control as ct  # lazy: python-control, with the design

        dsys = ct.ss(lm.A, B, lm.C, lm.D, states=STATES, inputs=EFFECTORS, outputs=list(CHANNELS))
        d = fw.design(dsys, poles={c: list(self.roots[c]) for c in CHANNELS},
                      dc_gain={c: 1.0 for c in CHANNELS})
        K = np.hstack([d.G, d.F])
        ap = LinearAutopilot.from_gains(K, list(CHANNELS), STATES, EFFECTORS, RATE_HZ,
                                        name=f"gilbert-jsbsim-{self.stock}")
        return plant, tp, lm, diff, d, ap

    # ------------------------------------------------------------------------------ campaign
    def campaign_case(self, options: RunOptions | None = None) -> JSBSimCampaignCase:
        """The law designed on the nominal stock model (:meth:`design`), flown by ``flightsim
        campaign`` on JSBSim: a flight with no command (the baseline), then the 1 deg phi and
        beta steps, ``campaign_duration`` s each; each step's interaction (its off-axis
        response minus the baseline's, peak from the step) within the scenario's limit, every
        flight completed. Dispersions: what a stock plant takes (computation delay, measurement
        bias and noise, initial offsets, wind, fuel; ``<module>.dispersions.toml``)."""
        plant, tp, _, _, _, ap = self.design()
        plant.close()  # every sample loads its own (flightsim.campaign.jsbsim_flights)
        return self._campaign_case(tp, ap)

    def _campaign_case(self, tp, ap) -> JSBSimCampaignCase:
        """:meth:`campaign_case` of a design already made (its trim ``tp``, its law ``ap``)."""
        tp = dataclasses.replace(tp, plant_id=0)
        legs = [CampaignLeg("no_command", {}, list(CHANNELS))]
        legs += [CampaignLeg(f"{ch}_step", {ch: Step(AMPLITUDE, T_STEP)}, list(CHANNELS), T_STEP)
                 for ch in CHANNELS]
        lim = 100 * self.interaction_limit
        metrics = [CampaignMetric(f"{ch}_step.interaction", "%", lim,
                                  description=f"peak |{'beta' if ch == 'phi' else 'phi'}| of the {ch} step "
                                              "minus the no-command flight's, from the step")
                   for ch in CHANNELS]
        metrics += [CampaignMetric(f"{leg.name}.completed", "", None, kind="true",
                                   description="the flight flew its whole length") for leg in legs]
        module = Path(__import__(type(self).__module__, fromlist=["_"]).__file__)
        req = [CampaignRequirement(f"P(interaction <= {lim:g} %) >= 0.95", 0.95,
                                   metrics=[f"{ch}_step.interaction" for ch in CHANNELS],
                                   description="both steps within the interaction limit")]
        return JSBSimCampaignCase(
            self.name, None, tp, ap, DT, self.campaign_duration, legs, metrics,
            functools.partial(campaign_metrics, amplitude=AMPLITUDE), dict(SIGNALS),
            module.with_name(f"{module.stem}.dispersions.toml"),
            {"beta": "rad", "phi": "rad", "p": "rad/s", "r": "rad/s"},
            f"1 deg phi and beta steps on JSBSim's stock {self.stock}, {self.campaign_duration:g} s, "
            "against a flight with no command", req, "no_command",
            stock=self.stock, fuel_lb=float(sum(tp.tanks.values())))

    # ------------------------------------------------------------------------------ run
    def run(self, options: RunOptions) -> ScenarioResult:
        """Trim, linearize, check, design, fly the steps and the campaign, judge."""
        # lazy: JSBSim, for these scenarios' runs only
        from flightsim.jsbsim.runner import fly_jsbsim

        res = self.new_result()
        duration = self.duration_quick if options.quick else self.duration
        n_camp = options.extra.get("samples")
        if n_camp is None:
            n_camp = self.campaign_n[1] if options.quick else self.campaign_n[0]
        prog = options.progress
        prog.start(2 + n_camp, "trim, linearize, design on JSBSim")
        plant, tp, lm, diff, d, ap = self.design()
        fl = tp.flight
        res.data["trim"] = dict(fl)
        res.data["linear_model"] = {"A": lm.A.tolist(), "B": lm.B.tolist(), "states": lm.states,
                                    "inputs": lm.inputs, "steps": lm.steps}
        res.data["design"] = {"F": d.F.tolist(), "G": d.G.tolist(), "d": list(d.d),
                              "closed_loop_poles": [[z.real, z.imag] for z in d.closed_loop_poles]}
        res.add("trim.residual", fl["residual"], 1e-10, unit="ft/s^2, rad/s^2",
                description=f"largest acceleration after the polish (FGTrim left "
                            f"{fl['fgtrim_residual']:.2g})")
        res.add("trim.alpha", fl["alpha_deg"], unit="deg",
                description=f"at {fl['V']:.6g} ft/s, {fl['altitude_ft']:.6g} ft, Mach {fl['mach']:.3g}, "
                            f"qbar {fl['qbar_psf']:.4g} psf")
        res.add("linearization.vs_fglinearization", diff, LINEARIZATION_LIMIT, unit="1",
                description="max |central differences - FGLinearization| / max |entry|, lateral A and B")
        for m in lm.modes():
            res.add(f"open_loop.{m.name.replace(' ', '_')}", m.eigenvalue.real, unit="1/s",
                    description=f"{m.eigenvalue.real:+.4g} {m.eigenvalue.imag:+.4g}j "
                                "(JSBSim's linearization)")
        res.add("design.closed_loop_stable", d.closed_loop_stable, kind="true",
                description="design-model poles in the LHP: "
                            + ", ".join(f"{z:.4g}" for z in d.closed_loop_poles))
        radius = sampled_closed_loop_radius(lm, ap)
        res.add("design.sampled_radius", radius, 1.0 - 1e-9, unit="1",
                description=f"largest |z| of the full linearization under the law at {RATE_HZ:g} Hz (ZOH)")
        flights = {}
        for ch in CHANNELS:
            prog.step(f"{ch} step {AMPLITUDE / DEG:g} deg on JSBSim")
            f = fly_jsbsim(plant, tp, ap, {ch: Step(AMPLITUDE, T_STEP)}, duration, DT, linear=lm,
                           signals=SIGNALS)
            flights[ch] = f
            res.flights[f"{ch}_step"] = f
            res.record_flight(f"{ch} step {AMPLITUDE / DEG:g} deg, JSBSim {self.stock}", f,
                              {c: "rad" for c in CHANNELS})
            self._metrics(res, ch, f, options.quick)
        m = mt.interaction_matrix({c: flights[c].t for c in CHANNELS},
                                  {c: {o: flights[c].response(o) for o in CHANNELS} for c in CHANNELS},
                                  {c: AMPLITUDE for c in CHANNELS}, t_from=T_STEP)
        res.data["interaction_matrix"] = m.to_dict()
        if n_camp:
            self._campaign(res, tp, ap, n_camp, prog)
        if options.png_dir is not None:
            self._png(res, flights, options.png_dir)
        res.notes.append("the elevator and throttle stay at trim: sideslip's drag and the bank's lost lift "
                         "move the longitudinal axis slowly, and the off-axis response of a long flight "
                         "grows with it (the linear prediction has the lateral states only)")
        plant.close()
        return res

    def _metrics(self, res: ScenarioResult, ch: str, f, quick: bool) -> None:
        off = "beta" if ch == "phi" else "phi"
        y, o = f.response(ch), f.response(off)
        ylin = f.linear_response(ch)
        pre = f"{ch}_step"
        res.add(f"{pre}.completed", bool(f.completed), kind="true", description=f.reason)
        res.add(f"{pre}.interaction", 100 * mt.peak_abs(f.t, o, T_STEP) / AMPLITUDE,
                100 * self.interaction_limit, unit="%", description=f"peak |{off}| over the {ch} step")
        olin = f.linear_response(off)
        res.add(f"{pre}.interaction_linear", 100 * mt.peak_abs(f.t, olin, T_STEP) / AMPLITUDE,
                unit="%", description=f"the linear prediction's peak |{off}| (side force, sample-and-hold)")
        res.add(f"{pre}.tracking_rms", 100 * mt.rms_difference(y, ylin, AMPLITUDE),
                100 * self.tracking_limit, unit="%",
                description=f"RMS of JSBSim minus linear {ch} over the step")
        sm = mt.step_metrics(f.t, y, AMPLITUDE, T_STEP)
        res.add(f"{pre}.rise_time", sm.rise_time_s, unit="s", description="10-90 %")
        res.add(f"{pre}.steady_state_error", 100 * abs(sm.steady_state_error),
                None if quick else 100 * self.sse_limit, unit="%",
                description=f"|final - command| / command at t = {f.t[-1]:g} s")
        usage = mt.control_usage(f)
        for e in EFFECTORS:
            res.add(f"{pre}.{e}_peak", math.degrees(usage[e].peak), unit="deg",
                    description=f"peak deflection from trim ({100 * usage[e].travel_used:.3g} % of travel)")

    def _campaign(self, res: ScenarioResult, tp, ap, n: int, prog) -> None:
        """Samples 0 .. n-1 of ``flightsim campaign NAME`` (seed 0, the default dispersion file):
        the same rows, each flown on its own freshly loaded plant."""
        # lazy: the campaign machinery, for runs that fly a campaign only
        from flightsim.analysis.statistics import clopper_pearson
        from flightsim.campaign import dispersions as dp
        from flightsim.campaign import jsbsim_flights

        case = self._campaign_case(tp, ap)
        disp = dp.load(case.default_dispersions, case)
        prep = jsbsim_flights.prepare(case)
        rows = []
        for k in range(n):
            prog.step(f"campaign sample {k + 1}/{n}")
            rows.append(prep.fly_sample(disp, 0, k)[0])
        k_pass = sum(r["passed"] for r in rows)
        lo, hi = clopper_pearson(k_pass, n)
        res.data["campaign"] = {"n": n, "passed": k_pass, "p_pass": k_pass / n, "ci95": [lo, hi], "seed": 0,
                                "dispersions": str(case.default_dispersions.name), "samples": rows}
        res.add("campaign.pass_probability", k_pass / n, unit="1",
                description=f"{k_pass}/{n} dispersed JSBSim samples passed (interaction limit, every flight "
                            f"completed), 95 % interval [{lo:.3f}, {hi:.3f}]; flightsim campaign {self.name} "
                            "flies the same samples")
        rows_t = [[d.target, d.describe()] for d in disp.items]
        rows_t += [[f"worst {ch}-step interaction", f"{max(r[f'{ch}_step.interaction'] for r in rows):.3g} %"]
                   for ch in CHANNELS]
        delay = next((d for d in disp.items if d.target == "computation.delay"), None)
        if delay is not None:
            def ms(r):  # the sample's extra delay, ms
                return 1e3 * dp.delay_seconds(delay.unit, r["computation.delay"], ap.dt, DT)

            for v in sorted({ms(r) for r in rows}):
                sub = [r for r in rows if ms(r) == v]
                rows_t.append([f"passed with {v:g} ms of extra delay ({v / (1e3 * ap.dt):g} periods)",
                               f"{sum(r['passed'] for r in sub)}/{len(sub)}"])
        rows_t += [["pass probability", f"{k_pass / n:.3f} [{lo:.3f}, {hi:.3f}] ({n} samples, "
                                        f"{self.campaign_duration:g} s legs)"]]
        res.tables.append(text_table(["dispersion", "value"], rows_t,
                                     title=f"Dispersed JSBSim campaign ({case.default_dispersions.name})"))

    def _png(self, res: ScenarioResult, flights, directory) -> None:
        chans = [angle("phi", "φ"), angle("beta", "β")]
        cells = {}
        for ch in CHANNELS:
            f = flights[ch]
            for out in CHANNELS:
                cells[(out, ch)] = StepCell(f.t, f.response(out), f.linear_response(out))
        title = f"JSBSim's stock {self.stock}: Gilbert's law from its own linearization"
        note = (f"{AMPLITUDE / DEG:g} deg steps at t = {T_STEP:g} s, {RATE_HZ:g} Hz, JSBSim solid, "
                "linear prediction dashed")
        path = directory / f"{self.name}-steps.png"
        res.pngs.append(str(step_matrix_png(path, chans, chans, cells, {c: AMPLITUDE for c in CHANNELS},
                                            title, {c: T_STEP for c in CHANNELS}, note)))
