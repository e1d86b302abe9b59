"""A campaign sample as :class:`~flightsim.closedloop.flight.Flight` records, for a recording.

The sample is re-flown by the same compiled kernel with logging on (the same numbers as its
row: the statistics are computed alike whether rows are logged or not), and each leg becomes a
``Flight`` (nonlinear log, held commands; the controller's outputs and measurements are not
logged by the campaign kernel and are left at zero) written through the scenario recording
path (:func:`flightsim.scenario.recording.recording_job`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from flightsim.campaign.sample import Prepared, fly_sample
from flightsim.closedloop.flight import STATUS, Flight, held, setup_flight, signal_values
from flightsim.core.params import evaluate
from flightsim.core.simulate import FlightLog
from flightsim.scenario import recording as sr
from flightsim.scenario.results import RecordedFlight


def sample_flights(prep: Prepared, disp, seed: int, k: int) -> list[tuple[str, Flight]]:
    """``[(leg name, Flight)]`` of sample ``k``."""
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


def write_flights(prep: Prepared, disp, seed: int, samples: list[int], out: Path) -> list[str]:
    """One ``.rrd`` per leg of each sample: ``out/sample-K-LEG.rrd``; returns the paths."""
    files = []
    for k in samples:
        for leg, f in sample_flights(prep, disp, seed, k):
            units = prep.case.measurement_units
            rf = RecordedFlight(f"campaign sample {k}: {leg}", f,
                                {c: units.get(c, "rad") for c in prep.case.autopilot.commands})
            job = sr.recording_job(rf, prep.case.scenario,
                                   {"scenario": prep.case.scenario, "campaign_seed": int(seed),
                                    "campaign_sample": int(k), "dispersions": str(disp.path),
                                    "command": f"flightsim fly {prep.case.scenario} --seed {seed} "
                                               f"--sample {k}"})
            p = Path(out) / f"sample-{k}-{leg}.rrd"
            sr._write(job, p)
            files.append(str(p))
    return files
