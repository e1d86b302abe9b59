"""Cross-checks of flightsim against JSBSim: the equations of motion have an independent witness.

The aircraft is exported (:mod:`flightsim.jsbsim.export`) onto a flat planet (a huge,
non-rotating sphere) and both simulators are asked the same questions:

1. **forces** (:mod:`~flightsim.jsbsim.crosscheck_static`): forces, moments, accelerations and
   alphadot/betadot at random states (JSBSim's state set through its initial-condition
   properties and ``run_ic()``, its alphadot iterated to convergence with integration suspended,
   ours evaluated at the state read back from JSBSim with JSBSim's local gravity);
2. **trim** (the same module): :func:`flightsim.analysis.trim.trim` against FGTrim (alpha,
   throttle, elevator). FGTrim stops at 1e-3 ft/s^2 (wdot) and 1e-4 deg/s^2 (qdot), so its
   answer is compared within the control error that its own residual implies; JSBSim's
   accelerations at our trim, and FGTrim's answer polished by Newton steps on JSBSim's own
   accelerations, are compared to 1e-6;
3. **linearization** (:mod:`~flightsim.jsbsim.crosscheck_linear`):
   :func:`flightsim.analysis.linearize.linearize` against FGLinearization on its state set (Vt,
   alpha, theta, q, beta, phi, p, psi, r, latitude, longitude, altitude). FGLinearization is a
   5-point central difference with step 1e-4 whose perturbations go through JSBSim's initial
   conditions; the check replays that sequence, reads the states JSBSim actually reached (an
   altitude step is rounded to the planet's position resolution; restoring theta through the
   flight-path angle before phi leaks a phi step into theta) and its alphadot (explicit: one
   fixed-point step from the trim, no implicit solution), and predicts FGLinearization's matrix
   from our exact one; the remainder is its round-off;
4. **trajectories** (:mod:`~flightsim.jsbsim.crosscheck_trajectory`): a free response and a
   doublet response, JSBSim on Adams-Bashforth integrators at a small step, ours with RK4 at a
   quarter of it. Beside the largest state differences: JSBSim's integration error at its step
   (the change when the step is halved), ours (likewise), and the flat planet's residual
   curvature and position round-off (JSBSim re-run on a ten times smaller planet, and started at
   another latitude and longitude, where only round-off differs).

The results are :mod:`~flightsim.jsbsim.crosscheck_report`'s. The atmosphere: JSBSim's standard
atmosphere differs from flightsim's US76 by about 1e-5 (JSBSim uses 28.9645 kg/kmol for air, the
standard 28.9644, and its own sea-level pressure constant). That difference is reported; for the
checks, JSBSim's gas constant is matched through its water-vapour fraction (a few ppm) and its
pressure through its sea-level pressure at the state's altitude, so that density and speed of
sound agree to 1e-15 there.

Usage::

    from flightsim.jsbsim.crosscheck import crosscheck
    report = crosscheck("f86", short=True)
    print(report.table())
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

from flightsim.core.aircraft import Aircraft
from flightsim.core.model import load_aircraft
from flightsim.jsbsim.crosscheck_linear import check_linearization
from flightsim.jsbsim.crosscheck_report import Check, CrossCheckReport
from flightsim.jsbsim.crosscheck_static import check_forces, check_trim, reference_condition, with_condition
from flightsim.jsbsim.crosscheck_trajectory import check_trajectory, doublets, free_start, plot_overlay
from flightsim.jsbsim.export import export_jsbsim
from flightsim.jsbsim.export_model import EQUILIBRIUM_PROPERTY
from flightsim.jsbsim.session import HIGH_ORDER, CrossCheckError, JSBSimSession, planet_radius_for

#: flat-planet radius of the force, trim and linearization checks, ft
CHECK_PLANET_RADIUS_FT = 1e10


# ----------------------------------------------------------------------------- all together
def crosscheck(aircraft: str | Path | Aircraft, *, short: bool = False, png: str | Path | None = None,
               workdir: str | Path | None = None, duration: float | None = None, dt: float | None = None,
               n_states: int | None = None, seed: int = 0, speed_ft_s: float | None = None,
               altitude_ft: float | None = None, gamma_deg: float | None = None) -> CrossCheckReport:
    """Run every cross-check of one aircraft against JSBSim.

    Parameters
    ----------
    aircraft : str, Path or Aircraft
        A shipped aircraft's name, a file, or an Aircraft.
    speed_ft_s, altitude_ft, gamma_deg : float, optional
        The condition to trim and fly at; default: the aircraft's [reference] speed,
        altitude (else 0) and gamma (else 0). A speed is needed from one or the other.
    short : bool
        The CI version: 5 states, 5 s trajectories at 1/120 s (defaults otherwise:
        20 states, 60 s at 1/240 s).
    png : str or Path, optional
        Where to write the trajectory overlay (none when None).
    workdir : str or Path, optional
        Where to write the exported JSBSim models (a temporary folder by default).
    duration, dt, n_states : optional
        Override the trajectory length (s), JSBSim's step (s) and the number of random states.
    seed : int
        Random states' seed.

    Returns
    -------
    CrossCheckReport
    """
    t_start = time.perf_counter()
    os.environ.setdefault("JSBSIM_DEBUG", "0")
    ac = aircraft if isinstance(aircraft, Aircraft) else load_aircraft(aircraft)
    ac = with_condition(ac, speed_ft_s, altitude_ft, gamma_deg)
    duration = duration if duration is not None else (5.0 if short else 60.0)
    dt = dt if dt is not None else (1 / 120 if short else 1 / 240)
    n_states = n_states if n_states is not None else (5 if short else 20)
    if not (duration > 0 and dt > 0 and n_states > 0):
        raise CrossCheckError(f"duration, dt and n_states must be positive (got {duration}, {dt}, "
                              f"{n_states})")
    speed, alt, gam = reference_condition(ac)
    radius = planet_radius_for(speed, duration)
    tmp = None
    if workdir is None:
        tmp = tempfile.TemporaryDirectory(prefix="flightsim-jsbsim-")
        workdir = tmp.name
    work = Path(workdir)
    try:
        # states, trims and linearizations want JSBSim's position resolution (R x 1.1e-16 ft) fine:
        # a 1e10 ft planet resolves 2e-6 ft; only the trajectories need a flatter one
        model = export_jsbsim(ac, work / "checks", planet_radius_ft=CHECK_PLANET_RADIUS_FT)
        session = JSBSimSession(model, ac, dt)
        checks = [check_forces(session, n_states, seed)]
        trim_check, tp = check_trim(session)
        checks.append(trim_check)
        checks.append(check_linearization(session, tp))
        traces = {}
        if tp is None:
            checks.append(Check("trajectories", "pending", "need our trim (flightsim.analysis.trim)"))
        else:
            for name, x0, ctrl in (
                ("free", free_start(tp.params, tp), lambda t, u=tp.u: u),
                ("doublet", tp.x, doublets(ac, tp.u, tp.params)),
            ):
                c, tr = check_trajectory(name, ac, tp, x0, ctrl, duration, dt, work / name, radius)
                checks.append(c)
                traces[name] = tr
        png_path = None
        if png is not None and traces:
            png_path = str(plot_overlay(traces, png, f"{ac.name}: flightsim vs JSBSim"))
    finally:
        if tmp is not None:
            tmp.cleanup()
    settings = {"dt_jsbsim": dt, "integrators": HIGH_ORDER, "duration": duration, "n_states": n_states,
                "trajectory_planet_radius_ft": radius, "check_planet_radius_ft": CHECK_PLANET_RADIUS_FT,
                "short": short,
                "equilibrium_property": EQUILIBRIUM_PROPERTY}
    return CrossCheckReport(ac.name, checks, settings, png_path, time.perf_counter() - t_start)


# ----------------------------------------------------------------------------- benchmark helper
def jsbsim_steps_per_second(model: str = "f16", dt: float = 1 / 120, seconds: float = 10.0) -> float:
    """Frames per second of JSBSim's stock ``model`` in free flight with its default integrators.

    Parameters
    ----------
    model : str
        A stock JSBSim aircraft (``jsbsim.get_default_root_dir()``).
    dt : float
        Frame time, s.
    seconds : float
        Simulated time to run (after ``run_ic``).

    Returns
    -------
    float
        Frames per wall-clock second (``run()`` only; no property reads).
    """
    import jsbsim

    if not (dt > 0 and seconds > 0):
        raise CrossCheckError(f"dt and seconds must be positive (got {dt}, {seconds})")
    os.environ.setdefault("JSBSIM_DEBUG", "0")
    fdm = jsbsim.FGFDMExec(None)
    fdm.set_debug_level(0)
    fdm.set_dt(dt)
    if not fdm.load_model(model):
        raise CrossCheckError(f"JSBSim has no stock aircraft {model!r}")
    fdm["ic/h-sl-ft"] = 10000.0
    fdm["ic/vc-kts"] = 300.0
    fdm["ic/gamma-deg"] = 0.0
    fdm.run_ic()
    n = max(1, int(round(seconds / dt)))
    t = time.perf_counter()
    for _ in range(n):
        fdm.run()
    return n / (time.perf_counter() - t)
