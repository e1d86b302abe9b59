"""Campaign samples on a stock JSBSim plant, flown from Python (:func:`flightsim.jsbsim.runner.fly_jsbsim`).

:func:`prepare` turns a :class:`~flightsim.scenario.campaign.JSBSimCampaignCase` into a
:class:`JSBSimPrepared`, the JSBSim counterpart of :class:`flightsim.campaign.sample.Prepared`
with the interface the engine uses (``case``, ``steps_per_sample``, ``fly_chunk``,
``fly_sample``, ``sample_flights``). A sample draws its parameters from
``default_rng([S, k, 0])`` (:meth:`Dispersions.sample`) and its measurement noise from
``default_rng([S, k, 1])`` (one row per control frame, the same for every leg), and flies
every leg, the baseline first, on a stock plant restarted at the nominal
:class:`~flightsim.jsbsim.stock_start.StockTrim` with the sample's disturbance:

* ``computation.delay``: the law's output reaches JSBSim that much later (whole JSBSim steps:
  ``fly_jsbsim(output_delay_steps=...)``), on top of JSBSim's own step;
* ``sensor.<m>.bias|noise_std|lag``, ``sensor.delay``: the measurements the law sees, with the
  compiled kernel's sensor model (:class:`~flightsim.jsbsim.dispersed.SensedLaw`);
* ``initial.beta|phi|p|r``, ``wind.*``, ``mass.fuel``: :meth:`StockTrim.disturbed`.

Each sample flies on a freshly loaded plant (a load is a small fraction of a sample's
flights): a JSBSim model restarted at its initial conditions keeps traces of the flight
before (its clock, FCS filter states; about 1e-11 relative in the next flight's state), so a
plant reused across samples would make a row depend on the samples flown before it on that
worker. A fresh plant makes sample k the same bits wherever it is flown.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from flightsim.campaign.dispersions import delay_seconds, sensor_draw
from flightsim.closedloop import metrics as mt
from flightsim.jsbsim.dispersed import SensedLaw
from flightsim.jsbsim.runner import fly_jsbsim
from flightsim.jsbsim.stock import stock_plant


@dataclass
class JSBSimSample:
    """A drawn sample, ready to fly: the trim's disturbance, the computation delay (JSBSim steps),
    sensor errors, the sensors' lag gains and their delay (control frames)."""

    disturbance: dict
    delay_steps: int
    NZ: np.ndarray
    lag_a: np.ndarray
    sensor_delay_frames: float


def _frames(case) -> int:
    return int(math.ceil(case.duration / case.autopilot.dt - 1e-9)) + 1


@dataclass
class JSBSimPrepared:
    """A JSBSim campaign case, resolved (see the module docstring)."""

    case: object
    order: list  # leg indices, the baseline first
    steps: int  # JSBSim steps per leg
    #: samples per Dask task by default (samples fly one by one from Python: small chunks spread them)
    chunk_default: int = 5

    @property
    def steps_per_sample(self) -> int:
        return self.steps * len(self.case.legs)

    def inputs(self, disp, seed: int, k: int, x: dict | None = None) -> JSBSimSample:
        """Sample ``k``'s disturbance, delay and sensor errors (``x``: its drawn values)."""
        case = self.case
        x = disp.sample(seed, k) if x is None else x
        period = case.autopilot.dt
        dist = {"beta": 0.0, "phi": 0.0, "p": 0.0, "r": 0.0}
        wind = [0.0, 0.0, 0.0]
        fuel = 0.0
        steps = 0
        spf = round(period / case.dt)
        for d in disp.items:
            v = x[d.column]
            p = d.target.split(".")
            if p[0] == "computation":
                # whole steps: the loader checked every draw
                w = delay_seconds(d.unit, v, period, case.dt) / case.dt
                steps = int(min(max(round(w), 0), _frames(case) * spf))
            elif p[0] == "initial":
                dist[p[1]] += v
            elif p[0] == "wind":
                wind[("north", "east", "down").index(p[1])] += v
            elif d.target == "mass.fuel":
                fuel += v * case.fuel_lb if d.mode == "relative" else v
        sens = sensor_draw(disp, x, case.autopilot.measurements, period, case.dt, _frames(case) * period)
        rng = np.random.default_rng([int(seed), int(k), 1])
        NZ = sens.bias + sens.noise_std * rng.standard_normal((_frames(case), len(sens.bias)))
        dist.update(wind_ned=tuple(wind), fuel_lb=max(fuel, -case.fuel_lb))  # no more than the tanks hold
        return JSBSimSample(dist, steps, NZ, sens.lag_a, sens.delay_frames)

    def flights(self, disp, seed: int, k: int) -> tuple[dict, dict]:
        """``(drawn x, {leg: Flight})`` of sample ``k``, on a freshly loaded plant."""
        case = self.case
        x = disp.sample(seed, k)
        si = self.inputs(disp, seed, k, x)
        plant = stock_plant(case.stock, case.dt)
        try:
            tp = dataclasses.replace(case.trim, plant_id=id(plant), disturbance={})
            tp = tp.disturbed(**si.disturbance)
            law = SensedLaw(case.autopilot, si.NZ, si.lag_a, si.sensor_delay_frames)
            out = {}
            for li in self.order:
                leg = case.legs[li]
                out[leg.name] = fly_jsbsim(plant, tp, law, leg.commands, case.duration, signals=case.signals,
                                           sensor_errors=False, output_delay_steps=si.delay_steps)
        finally:
            plant.close()
        return x, {leg.name: out[leg.name] for leg in case.legs}

    def stats(self, flights: dict) -> dict:
        """``{"<leg>.<signal>.peak|rms_ref|final": float, "<leg>.completed": bool}``: each monitored
        signal's perturbation (minus the baseline leg's, step by step, when the case has one)."""
        case = self.case
        base = flights.get(case.baseline) if case.baseline else None
        s = {}
        for leg in case.legs:
            f = flights[leg.name]
            s[f"{leg.name}.completed"] = bool(f.completed)
            against = base if base is not None and leg.name != case.baseline else None
            ok = bool(f.completed) and (against is None or bool(against.completed))
            n = len(f.t) if against is None else min(len(f.t), len(against.t))
            for name in leg.monitor:
                if not ok:
                    for st in ("peak", "rms_ref", "final"):
                        s[f"{leg.name}.{name}.{st}"] = math.nan
                    continue
                y = f.response(name)[:n]
                if against is not None:
                    y = y - against.response(name)[:n]
                ref = np.zeros(n)
                if name in leg.reference:
                    r = np.asarray(leg.reference[name], dtype=float)[:n]
                    ref[:len(r)] = r
                s[f"{leg.name}.{name}.peak"] = mt.peak_abs(f.t[:n], y, leg.t_from)
                s[f"{leg.name}.{name}.rms_ref"] = float(np.sqrt(np.mean((y - ref) ** 2)))
                s[f"{leg.name}.{name}.final"] = float(y[-1])
        return s

    def row(self, k: int, x: dict, flights: dict) -> dict:
        """The row of ``samples.parquet`` (the same columns as a kernel case's)."""
        case = self.case
        values = case.evaluate(self.stats(flights))
        passed, margin = case.judge(values)
        stops = [f"{name}: {f.reason.split(':')[0]}" for name, f in flights.items() if not f.completed]
        return {"sample": int(k), **{c: float(v) for c, v in x.items()},
                **{m.name: (bool(values[m.name]) if m.kind == "true" else float(values[m.name]))
                   for m in case.metrics},
                "margin": margin, "passed": passed, "stop_reason": "; ".join(stops) or "completed"}

    def fly_sample(self, disp, seed: int, k: int, log: bool = False) -> tuple[dict, dict]:
        """Sample ``k``: ``(row, {leg: Flight})`` (the flights are always logged)."""
        x, flights = self.flights(disp, seed, k)
        return self.row(k, x, flights), flights

    def fly_chunk(self, disp, seed: int, first: int, last: int) -> list[dict]:
        """The rows of samples ``first .. last-1``, each flown as it would be alone."""
        return [self.fly_sample(disp, seed, k)[0] for k in range(first, last)]

    def sample_flights(self, disp, seed: int, k: int) -> list:
        """``[(leg name, Flight)]`` of sample ``k``, for a recording."""
        return list(self.fly_sample(disp, seed, k)[1].items())


def prepare(case) -> JSBSimPrepared:
    """Resolve a JSBSim campaign case (nothing is loaded here: each sample loads its plant)."""
    names = [leg.name for leg in case.legs]
    b = None if case.baseline is None else names.index(case.baseline)
    order = ([] if b is None else [b]) + [i for i in range(len(names)) if i != b]
    return JSBSimPrepared(case, order, int(math.ceil(case.duration / case.dt - 1e-9)))
