"""What a scenario hands a robustness campaign: its designed law, the flights, metrics, limits.

A scenario that supports campaigns defines ``campaign_case(options) -> CampaignCase``
(``flightsim.campaign`` flies it). The law is designed once, on the nominal model; each
sample flies it on a dispersed aircraft. Everything here is plain data (and module-level
functions), so that it pickles to Dask workers.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

import numpy as np


@dataclass
class CampaignLeg:
    """One flight of a sample.

    Attributes
    ----------
    name : str
        E.g. ``"beta_step"``; metric inputs are ``<leg>.<signal>.<stat>``.
    commands : dict
        Command profiles by the law's command names (perturbations).
    monitor : list of str
        Signals (the law's names, mapped by the case's ``signals``) whose statistics the
        flight computes as it flies: ``peak`` (largest |perturbation| from ``t_from``),
        ``rms_ref`` (RMS of perturbation minus ``reference`` over the flight), ``final``
        (perturbations from the trim, or from the case's ``baseline`` leg).
    t_from : float
        s.
    reference : dict of str to numpy.ndarray, optional
        A per-step reference of a monitored signal (e.g. the nominal linear prediction).
    """

    name: str
    commands: dict
    monitor: list[str]
    t_from: float = 0.0
    reference: dict = field(default_factory=dict)


@dataclass
class CampaignMetric:
    """A metric of a sample; ``limit`` with ``kind`` ``"max"`` (value <= limit passes) or ``"true"``."""

    name: str
    unit: str = ""
    limit: float | None = None
    kind: str = "max"
    description: str = ""


@dataclass
class CampaignRequirement:
    """A robustness requirement: P(event) >= ``probability``, judged on the lower end of the
    two-sided ``confidence`` Clopper-Pearson interval of the campaign's estimate.

    The event of a sample is ``metrics`` all within their limits (a ``max`` metric: finite and at
    most its limit, or ``limit`` when given, for a single metric; a ``true`` metric: true);
    ``metrics`` None: the sample passed (every limit met).
    """

    name: str
    probability: float
    metrics: list[str] | None = None
    limit: float | None = None
    confidence: float = 0.95
    description: str = ""


@dataclass
class CampaignCase:
    """A scenario's closed loop, ready to disperse.

    Attributes
    ----------
    scenario : str
    params : flightsim.core.params.Params
        The nominal aircraft.
    trim : TrimPoint
        Where every flight starts (the nominal trim; offsets from ``initial.*`` dispersions).
    autopilot : LinearAutopilot
        The designed law (a discrete linear law: it runs inside the compiled loop).
    dt, duration : float
        Simulation step and flight length, s.
    legs : list of CampaignLeg
    metrics : list of CampaignMetric
    evaluate : callable
        ``evaluate(stats) -> {metric: value}`` from ``{"<leg>.<signal>.<stat>": float,
        "<leg>.completed": bool}`` (a module-level function: it pickles by name).
    signals : dict
        Law name -> runner signal where they differ (``{"p": "p_s"}``).
    default_dispersions : Path or None
        The scenario's own dispersion file.
    measurement_units : dict
        Unit of each measurement (for sensor dispersions).
    label : str
    baseline : str or None
        A leg (flown with no command) whose monitored signals every other leg's are measured
        against, step by step, on the same dispersed aircraft (a trim that is not an
        equilibrium, e.g. a descent through thickening air); those legs also get
        ``<leg>.time_saturated`` (s). None: perturbations from the trim.
    requirements : list of CampaignRequirement
        What ``flightsim validate --campaign`` checks; empty: one, every limit met with
        probability 0.95 (:meth:`robustness_requirements`).
    """

    scenario: str
    params: object
    trim: object
    autopilot: object
    dt: float
    duration: float
    legs: list[CampaignLeg]
    metrics: list[CampaignMetric]
    evaluate: Callable[[dict], dict]
    signals: dict = field(default_factory=dict)
    default_dispersions: Path | None = None
    measurement_units: dict = field(default_factory=dict)
    label: str = ""
    requirements: list[CampaignRequirement] = field(default_factory=list)
    baseline: str | None = None

    def robustness_requirements(self) -> list[CampaignRequirement]:
        """The requirements ``validate --campaign`` checks (the stated ones, or the default)."""
        if self.requirements:
            return list(self.requirements)
        return [CampaignRequirement("P(pass) >= 0.95", 0.95,
                                    description="a sample meets every limit of the scenario")]

    def judge(self, values: dict) -> tuple[bool, float]:
        """``(passed, margin)``: every limit met; the smallest normalised margin
        ``(limit - value) / |limit|`` over the ``max`` metrics (``limit - value`` for a zero
        limit; -1 for a failed ``true`` metric or a
        non-finite value)."""
        ok = True
        margin = np.inf
        for m in self.metrics:
            if m.limit is None and m.kind != "true":
                continue
            v = values.get(m.name)
            if m.kind == "true":
                good = bool(v)
                ok &= good
                if not good:
                    margin = min(margin, -1.0)
                continue
            if v is None or not np.isfinite(v):
                ok = False
                margin = min(margin, -1.0)
                continue
            ok &= bool(v <= m.limit)
            margin = min(margin, (m.limit - v) / (abs(m.limit) or 1.0))
        return bool(ok), float(margin if np.isfinite(margin) else 1.0)


@dataclass
class JSBSimCampaignCase(CampaignCase):
    """A campaign case flown on a stock JSBSim plant (``jsbsim:<stock>``) from Python.

    The same fields as :class:`CampaignCase` (``params`` is None: the aircraft is JSBSim's XML
    model; ``trim`` is the :class:`~flightsim.jsbsim.stock_start.StockTrim` of the nominal
    start, plain data that restarts any freshly loaded plant of the model and step; ``dt`` is
    JSBSim's step), plus:

    Attributes
    ----------
    stock : str
        The stock model (``"X15"``, ``"737"``).
    fuel_lb : float
        The tanks' contents at the trim, lb (``mass.fuel`` dispersions need some).

    ``evaluate`` gets ``{"<leg>.<signal>.peak|rms_ref|final": float, "<leg>.completed": bool}``
    as for the kernel (peaks from the leg's ``t_from``, measured against the ``baseline`` leg).
    ``flightsim.campaign.jsbsim_flights`` flies it; dispersion targets are those a stock plant
    takes (``flightsim.campaign.dispersions.JSBSIM_TARGETS``).
    """

    stock: str = ""
    fuel_lb: float = 0.0
    plant: ClassVar[str] = "jsbsim"
