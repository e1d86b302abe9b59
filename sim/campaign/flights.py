"""A campaign sample as :class:`~flightsim.closedloop.records.Flight` records, for a recording.

The sample is re-flown by the same compiled kernel with logging on (the same numbers as its
row: the statistics are computed alike whether rows are logged or not), and each leg becomes a
``Flight`` (nonlinear log, held commands; the controller's outputs and measurements are not
logged by the campaign kernel and are left at zero) written through the scenario recording
path (:func:`flightsim.scenario.jobs.recording_job`). A JSBSim case's sample is re-flown by
JSBSim (:mod:`flightsim.campaign.jsbsim_flights`): its legs are the runner's own records.

The recordings name the re-flyer ``campaign`` (:func:`refly_campaign`, registered with
:mod:`flightsim.recording.reflyers`): ``flightsim replay FILE.rrd`` re-flies the sample from the
recorded scenario name (a shipped scenario only), dispersion file (checked against its recorded
SHA-256), seed, sample and leg, and compares it bit for bit.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
from flightsim.campaign import dispersions as dp
from flightsim.campaign.sample import Prepared, fly_sample, prepare
from flightsim.closedloop.preflight import setup_flight, signal_values
from flightsim.closedloop.records import Flight, held
from flightsim.core.integrate import STATUS
from flightsim.core.params import evaluate
from flightsim.core.simulate import FlightLog
from flightsim.recording import RecordingError as ReplayError
from flightsim.recording.reflyers import register_reflyer
from flightsim.scenario import discovery as sc
from flightsim.scenario import jobs as sj
from flightsim.scenario.refly import recorded_args
from flightsim.scenario.results import RecordedFlight, ScenarioError


def sample_flights(prep: Prepared, disp, seed: int, k: int) -> list[tuple[str, Flight]]:
    """``[(leg name, Flight)]`` of sample ``k`` (a JSBSim case's prepared object flies its own:
    :meth:`flightsim.campaign.jsbsim_flights.JSBSimPrepared.sample_flights`)."""
    own = getattr(prep, "sample_flights", None)
    if own is not None:
        return own(disp, seed, k)
    case = prep.case
    params, ap = case.params, case.autopilot
    row, results = fly_sample(prep, disp, seed, k, log=True)
    _, y0 = evaluate(0.0, prep.x0, prep.u0, params)
    z0 = signal_values(params, prep.x0, y0)
    out = []
    for leg, r in zip(case.legs, results, strict=True):
        X, Y, U, _ = r.log
        rows = X.shape[0]
        t = prep.dt * np.arange(rows)
        su = setup_flight(params, ap, case.trim, z0, prep.u0, leg.commands, case.signals, case.duration,
                          prep.dt, prep.spf, 0.0, None, None, False, 0)
        log = FlightLog(t=t, X=X, Y=Y, U=U, params=params, status=STATUS[r.status],
                        meta={"aircraft": params.aircraft.name, "dt": prep.dt, "integrator": "rk4",
                              "duration": case.duration, "planet": params.env.planet,
                              "campaign_seed": int(seed), "campaign_sample": int(k)})
        f = Flight(log=log, commands=ap.commands, measurements=ap.measurements, effectors=ap.effectors,
                   command_values=held(su.R, prep.spf, rows),
                   measured=np.zeros((rows, len(ap.measurements))),
                   controller_output=np.zeros((rows, len(ap.effectors))), trim=su.trim,
                   signals={a: b for a, b in su.sig.items() if a != b}, linear=None, reason=r.reason,
                   meta=dict(log.meta))
        out.append((leg.name, f))
    return out


def _job(prep: Prepared, disp, seed: int, k: int, leg: str, f: Flight):
    units = prep.case.measurement_units
    rf = RecordedFlight(f"campaign sample {k}: {leg}", f,
                        {c: units.get(c, "rad") for c in prep.case.autopilot.commands})
    sha = hashlib.sha256(Path(disp.path).read_bytes()).hexdigest()
    args = {"scenario": prep.case.scenario, "dispersions": str(Path(disp.path).resolve()),
            "dispersions_sha256": sha, "seed": int(seed), "sample": int(k), "leg": leg}
    return sj.recording_job(rf, prep.case.scenario,
                            {"scenario": prep.case.scenario, "campaign_seed": int(seed),
                             "campaign_sample": int(k), "dispersions": str(disp.path),
                             "command": f"flightsim fly {prep.case.scenario} --seed {seed} --sample {k}",
                             "replay_entry": "campaign", "args": json.dumps(args)})


def write_flights(prep: Prepared, disp, seed: int, samples: list[int], out: Path) -> list[str]:
    """One ``.rrd`` per leg of each sample: ``out/sample-K-LEG.rrd``; returns the paths."""
    files = []
    for k in samples:
        for leg, f in sample_flights(prep, disp, seed, k):
            p = Path(out) / f"sample-{k}-{leg}.rrd"
            sj.write_job(_job(prep, disp, seed, k, leg, f), p)
            files.append(str(p))
    return files


def refly_campaign(props: dict, out: Path, allow_scripts=frozenset()) -> None:
    """Re-fly a recorded campaign sample's leg into ``out`` (the ``campaign`` re-flyer). Runs no
    code the recording names: a shipped scenario by name, a dispersion file (data) whose SHA-256
    must be the recorded one."""
    a = recorded_args(props)
    name, path = a.get("scenario"), a.get("dispersions")
    if not isinstance(name, str) or name.endswith(".py") or "/" in name or "\\" in name:
        raise ReplayError(f"re-flying a campaign sample: expected a shipped scenario's name, found {name!r}")
    for key, typ in (("dispersions", str), ("dispersions_sha256", str), ("seed", int), ("sample", int),
                     ("leg", str)):
        if not isinstance(a.get(key), typ):
            raise ReplayError(f"property args: expected {typ.__name__} under {key!r}, found "
                              f"{type(a.get(key)).__name__}")
    try:
        scenario = sc.get(name)
    except ScenarioError as exc:
        raise ReplayError(f"re-flying campaign sample of {name!r}: {exc}") from None
    p = Path(path)
    if not p.is_file():
        raise ReplayError(f"re-flying campaign sample: the dispersion file {path} is not there")
    if hashlib.sha256(p.read_bytes()).hexdigest() != a["dispersions_sha256"]:
        raise ReplayError(f"re-flying campaign sample: {path} has changed since the recording "
                          "(its SHA-256 differs)")
    case = scenario.campaign_case(None)
    try:
        disp = dp.load(p, case)
    except dp.DispersionError as exc:
        raise ReplayError(str(exc)) from None
    prep = prepare(case)
    flights = dict(sample_flights(prep, disp, a["seed"], a["sample"]))
    if a["leg"] not in flights:
        raise ReplayError(f"re-flying campaign sample: {name} has no leg {a['leg']!r}; expected one of "
                          f"{', '.join(flights)}")
    sj.write_job(_job(prep, disp, a["seed"], a["sample"], a["leg"], flights[a["leg"]]), Path(out))


register_reflyer("campaign", refly_campaign)
