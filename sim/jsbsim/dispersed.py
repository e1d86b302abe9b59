"""A small dispersed campaign on a stock JSBSim plant: pass probability with dispersions JSBSim takes.

The campaign engine (:mod:`flightsim.campaign`) flies flightsim's own equations in a
compiled kernel; it cannot drive a JSBSim plant. This flies a scenario's law on a
:class:`~flightsim.jsbsim.plant.JSBSimPlant` sample by sample, from Python, with the
dispersions a stock JSBSim model can be given from outside its files:

* **command delay**: the law's outputs held 0 .. ``delay_periods_max`` extra control
  periods (:class:`DelayedAutopilot`), on top of JSBSim's own frame;
* **initial offsets** of beta, phi (normal, rad) and body p, r (normal, rad/s) from the
  trim (:meth:`flightsim.jsbsim.stock_start.StockTrim.disturbed`);
* **wind**: a constant horizontal wind (normal north and east components, ft/s), present
  from the start (the aircraft starts at its trim's motion over the ground);
* **mass**: fuel added to or taken from the tanks (normal, lb; none for a model whose
  tanks are nearly empty, such as the X15's 6 lb).

Each sample draws from ``numpy.random.default_rng([seed, k])``: sample k is the same
whatever the number of samples. The pass probability has its Clopper-Pearson interval
(:func:`flightsim.analysis.statistics.clopper_pearson`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass

import numpy as np
from flightsim.analysis.statistics import clopper_pearson
from flightsim.autopilots.base import Autopilot
from flightsim.jsbsim.plant import JSBSimPlant, JSBSimPlantError
from flightsim.jsbsim.runner import fly_jsbsim
from flightsim.jsbsim.stock_start import StockTrim, tank_properties


class DelayedAutopilot(Autopilot):
    """An autopilot whose outputs reach the effectors ``periods`` control periods late."""

    def __init__(self, inner: Autopilot, periods: int):
        super().__init__(inner.measurements, inner.commands, inner.effectors, inner.rate_hz,
                         name=f"{inner.name}+delay{periods}")
        if periods < 0:
            raise JSBSimPlantError(f"delay: expected 0 or more periods, got {periods}")
        self.inner, self.periods = inner, int(periods)
        self._buf: list[np.ndarray] = []

    def reset(self, operating_point) -> None:
        """Reset the inner law; the pipeline holds zeros (trim)."""
        self.inner.reset(operating_point)
        self._buf = [np.zeros(len(self.effectors)) for _ in range(self.periods)]

    def update(self, t: float, measurements: np.ndarray, commands: np.ndarray) -> np.ndarray:
        """The inner law's output of ``periods`` calls ago."""
        e = np.asarray(self.inner.update(t, measurements, commands), dtype=float)
        if not self.periods:
            return e
        self._buf.append(e)
        return self._buf.pop(0)


@dataclass(frozen=True)
class Dispersions:
    """Spreads of a JSBSim campaign (standard deviations; the delay uniform in whole periods)."""

    delay_periods_max: int = 2
    beta_rad: float = 0.0
    phi_rad: float = 0.0
    p_rad_s: float = 0.0
    r_rad_s: float = 0.0
    wind_ft_s: float = 0.0
    fuel_lb: float = 0.0

    def draw(self, rng: np.random.Generator, fuel_available: bool) -> dict:
        """One sample's values."""
        return {"delay_periods": int(rng.integers(0, self.delay_periods_max + 1)),
                "beta": rng.normal(0.0, self.beta_rad), "phi": rng.normal(0.0, self.phi_rad),
                "p": rng.normal(0.0, self.p_rad_s), "r": rng.normal(0.0, self.r_rad_s),
                "wind_north": rng.normal(0.0, self.wind_ft_s), "wind_east": rng.normal(0.0, self.wind_ft_s),
                "fuel_lb": rng.normal(0.0, self.fuel_lb) if fuel_available else 0.0}


def run(plant: JSBSimPlant, trim_point: StockTrim, autopilot: Autopilot, legs: Mapping[str, dict],
        duration: float, judge: Callable[[dict], tuple[bool, dict]], dispersions: Dispersions, n: int,
        seed: int = 0, signals: Mapping[str, str] | None = None, progress=None) -> dict:
    """Fly ``n`` dispersed samples; each flies every leg (``{name: command profiles}``).

    Parameters
    ----------
    judge : callable
        ``judge({leg: Flight}) -> (passed, {metric: value})``.
    progress : object, optional
        With ``step(text)`` (a scenario's progress).

    Returns
    -------
    dict
        ``n``, ``passed``, ``p_pass``, ``ci95`` (Clopper-Pearson), ``dispersions`` and
        ``samples`` (per sample: the drawn values, the metrics, passed).
    """
    if n < 1:
        raise JSBSimPlantError(f"campaign samples: expected at least 1, got {n}")
    fuel_ok = sum(plant.fdm[t] for t in tank_properties(plant.fdm)) > 10.0 * max(dispersions.fuel_lb, 1.0)
    samples = []
    k_pass = 0
    for k in range(n):
        if progress is not None:
            progress.step(f"campaign sample {k + 1}/{n}")
        x = dispersions.draw(np.random.default_rng([seed, k]), fuel_ok)
        tp = trim_point.disturbed(beta=x["beta"], phi=x["phi"], p=x["p"], r=x["r"],
                                  wind_ned=(x["wind_north"], x["wind_east"], 0.0), fuel_lb=x["fuel_lb"])
        ap = DelayedAutopilot(autopilot, x["delay_periods"])
        flights = {name: fly_jsbsim(plant, tp, ap, cmd, duration, signals=signals, sensor_errors=False)
                   for name, cmd in legs.items()}
        ok, values = judge(flights)
        k_pass += bool(ok)
        samples.append({"sample": k, **x, **values, "passed": bool(ok)})
    plant.start(trim_point)  # leave it at the undisturbed trim
    lo, hi = clopper_pearson(k_pass, n)
    return {"n": n, "passed": k_pass, "p_pass": k_pass / n, "ci95": [lo, hi], "seed": seed,
            "dispersions": asdict(dispersions), "mass_dispersed": fuel_ok, "samples": samples}
