"""The NESC F-16 as a native aircraft: aircraft/f16.toml's DAVE-ML models on the compiled kernel.

Checked against the package's own flight path (flightsim.nesc.f16.F16Model: the same DAVE-ML files
evaluated in Python, forces through the kernel's external-force slot): forces and moments at
random states, the trim of NESC case 11, then the linear model, a nonlinear flight against it,
the compiled speed, an autopilot flown with flightsim.closedloop.flight.fly, the command line, and the
loader's checks of the [daveml] section.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import statistics
import time
import tomllib

import control as ct
import numpy as np
import pytest
from flightsim.analysis.linearize import linearize
from flightsim.analysis.trim import trim
from flightsim.autopilots.linear_autopilot import LinearAutopilot
from flightsim.autopilots.lqi import lqi_law
from flightsim.autopilots.roll_sideslip_hold import RollSideslipHold
from flightsim.closedloop.flight import fly
from flightsim.closedloop.profiles import Step
from flightsim.core import dynamics as dyn
from flightsim.core.earth import dcm_ecef_to_ned, ecef_from_geodetic, get_planet, gravity_ecef
from flightsim.core.model import (
    AircraftFileError,
    aircraft_dir,
    aircraft_from_dict,
    list_aircraft,
    load_aircraft,
)
from flightsim.core.params import Environment, build, evaluate
from flightsim.core.simulate import simulate
from flightsim.core.state import make_geodetic_state, make_state
from flightsim.nesc.cases import load_cases
from flightsim.nesc.f16 import F16Model, trim_f16

DEG = math.pi / 180.0


@pytest.fixture(scope="module")
def f16():
    return load_aircraft("f16")


@pytest.fixture(scope="module")
def case11():
    return load_cases()["11"].initial


@pytest.fixture(scope="module")
def tp(f16, case11):
    return trim(f16, speed_ft_s=math.hypot(*case11.v_ned_ft_s), altitude_ft=case11.altitude_msl_ft)


# ------------------------------------------------------------------------------ the file
def test_f16_is_shipped_with_the_nesc_mass_properties_and_geometry(f16):
    assert "f16" in list_aircraft()
    ref = F16Model().aircraft  # F16_inertia.dml at 25 % MAC, F16_aero.dml's geometry
    assert f16.mass == pytest.approx(ref.mass, rel=1e-15)
    np.testing.assert_allclose(f16.inertia, ref.inertia, rtol=1e-15)
    np.testing.assert_allclose(f16.cg - f16.aero_ref, ref.cg - ref.aero_ref, rtol=1e-14)
    assert (f16.S, f16.b, f16.cbar) == (ref.S, ref.b, ref.cbar)
    assert f16.aero_axes == "body" and not f16.tables and not f16.engines
    assert [f.role for f in f16.daveml.files] == ["aero", "propulsion"]
    for name, deg in (("elevator", 25.0), ("aileron", 21.5), ("rudder", 30.0)):
        c = f16.controls[name]
        assert (c.min, c.max) == pytest.approx((-deg * DEG, deg * DEG), rel=1e-15)
    assert (f16.controls["throttle"].min, f16.controls["throttle"].max) == (0.0, 1.0)
    assert f16.daveml.tape.n_registers <= dyn.N_TAPE_REGISTERS
    assert all(q.source.strip() for q in f16.quantities.values())


# ------------------------------------------------------------------------------ (a) forces
@pytest.mark.parametrize("planet", ["flat", "wgs84"])
def test_kernel_forces_equal_the_nesc_f16_model(f16, planet):
    """Aero plus thrust, about the CG, at random states and effector positions (beyond the
    tables' ends too), against F16Model's evaluation of the same files."""
    env = Environment(planet=planet, wind_ned_ft_s=(20.0, -15.0, 3.0))
    p = build(f16, env)
    model = F16Model()
    pe = build(model.aircraft, env)
    rng = np.random.default_rng(11 if planet == "flat" else 12)
    worst = 0.0
    for _ in range(150):
        V, h = rng.uniform(150.0, 1000.0), rng.uniform(-500.0, 52000.0)
        if planet == "flat":
            x = make_state(p, V=V, altitude=h, alpha=rng.uniform(-15, 50) * DEG,
                           beta=rng.uniform(-35, 35) * DEG, phi=rng.uniform(-3, 3),
                           theta=rng.uniform(-1.5, 1.5), psi=rng.uniform(-3, 3),
                           p=rng.uniform(-2, 2), q=rng.uniform(-1, 1), r=rng.uniform(-1, 1))
        else:
            x = make_geodetic_state(p, rng.uniform(-1.5, 1.5), rng.uniform(-3, 3), h,
                                    tuple(rng.uniform(-600, 600, 3)), rng.uniform(-3, 3),
                                    rng.uniform(-1.5, 1.5), rng.uniform(-3, 3), tuple(rng.uniform(-1, 1, 3)))
        el, ail, rdr, pla = (rng.uniform(-25, 25), rng.uniform(-21.5, 21.5), rng.uniform(-30, 30),
                             rng.uniform(0, 100))
        _, y = evaluate(0.0, x, np.array([el * DEG, ail * DEG, rdr * DEG, pla / 100.0]), p)
        _, ye = evaluate(0.0, x, np.zeros(4), pe)
        model.control = lambda t, y_, aux, c=(el, ail, rdr, pla): c
        _, fm, _, rec = model(0.0, ye, model.aux0)
        ours = y[dyn.Y_FX:dyn.Y_N + 1]
        worst = max(worst, float(np.max(np.abs(ours - fm)) / np.max(np.abs(fm))))
        assert y[dyn.Y_THRUST] == pytest.approx(rec[6], rel=1e-12)
    assert worst < 1e-10


def test_kernel_is_complex_step_exact(tp):
    """d(xdot)/dx by complex step through the kernel and its DAVE-ML program equals the
    central difference, at the trim (zero sideslip: the |beta| tables' kink) and off it."""
    p = tp.params
    x1 = make_state(p, V=700.0, altitude=20000.0, alpha=7.3 * DEG, beta=3.1 * DEG, phi=0.2,
                    theta=0.1, p=0.3, q=-0.05, r=0.1)
    u1 = np.array([-4.4 * DEG, 3.3 * DEG, -6.1 * DEG, 0.63])
    for x, u in ((tp.state, tp.u), (x1, u1)):
        for k in list(range(3, 6)) + list(range(10, 13)):
            z = x.astype(complex)
            z[k] += 1e-30j
            cs = evaluate(0.0, z, u.astype(complex), p)[0].imag / 1e-30
            h = 1e-6 * max(abs(x[k]), 1.0)
            xp, xm = x.copy(), x.copy()
            xp[k] += h
            xm[k] -= h
            cd = (evaluate(0.0, xp, u, p)[0] - evaluate(0.0, xm, u, p)[0]) / (2 * h)
            np.testing.assert_allclose(cs, cd, rtol=2e-6, atol=1e-9 * max(np.max(np.abs(cs)), 1.0))


# ------------------------------------------------------------------------------ (b) trim
def test_trim_at_case_11_equals_nesc_trim_f16_on_the_flat_earth(tp, case11):
    """Same equations (flat Earth, standard gravity), different unknowns and solvers: the
    NESC trim moves pitch, trimmed throttle and stick through the control law (SAS off),
    ours alpha, theta, phi and the four effectors. Both converge to residuals ~1e-14 ft/s^2;
    the w equation's sensitivity (Z_alpha ~ 600 ft/s^2/rad) makes 1e-8 a loose bound."""
    assert tp.max_acceleration_residual < 1e-10
    model = F16Model("control")
    ic = dataclasses.replace(case11, latitude_deg=0.0, longitude_deg=0.0)
    pe = build(model.aircraft, Environment())
    tr = trim_f16(model, pe, ic)
    alpha_nesc = evaluate(0.0, tr["x0"], np.zeros(4), pe)[1][dyn.Y_ALPHA]
    assert tp.output("alpha") == pytest.approx(alpha_nesc, rel=1e-8)
    assert tp.controls["elevator"] / DEG == pytest.approx(tr["elevator_deg"], rel=1e-8)
    assert tp.controls["throttle"] * 100.0 == pytest.approx(tr["pla_pct"], rel=1e-8)
    assert abs(tp.controls["aileron"]) < 1e-12 and abs(tp.controls["rudder"]) < 1e-12
    # NASA's printed trim near here: elevator -3.2410 deg, power lever 13.9019 %
    assert tp.controls["elevator"] / DEG == pytest.approx(-3.241, abs=2e-3)
    assert tp.controls["throttle"] * 100.0 == pytest.approx(13.90, abs=2e-3)


def test_trim_matches_the_wgs84_trim_with_the_effective_gravity(f16, case11):
    """On the rotating ellipsoid the lift must balance gravity (with the centrifugal part of the
    Earth's rotation), less the centripetal acceleration of flight along the curved Earth and
    the vertical Coriolis (Eotvos) term: a flat-Earth trim at that effective gravity agrees with
    trim_f16 on WGS-84 to the remaining effects, chiefly the transport rate (the
    body turns at V/R = 2.7e-5 rad/s to stay level), whose pitch damping shifts elevator and
    alpha by ~5e-5 relative. Without the correction they differ by 0.6 % in alpha."""
    pl = get_planet("wgs84")
    lat, lon, h = case11.latitude_deg * DEG, case11.longitude_deg * DEG, case11.altitude_msl_ft
    vn, ve, _ = case11.v_ned_ft_s
    g_d = (dcm_ecef_to_ned(lat, lon) @ gravity_ecef(ecef_from_geodetic(lat, lon, h, pl), pl))[2]
    w = 1.0 - pl.e2 * math.sin(lat) ** 2
    rn, rm = pl.equatorial_radius_ft / math.sqrt(w), pl.equatorial_radius_ft * (1.0 - pl.e2) / w ** 1.5
    centripetal = ve ** 2 / (rn + h) + vn ** 2 / (rm + h)
    g_eff = g_d - centripetal - 2.0 * pl.rotation_rate_rad_s * math.cos(lat) * ve
    ours = trim(build(f16, Environment(g_ft_s2=g_eff)), speed_ft_s=math.hypot(vn, ve), altitude_ft=h)
    model = F16Model("control")
    pe = build(model.aircraft, Environment(planet="wgs84"))
    tr = trim_f16(model, pe, case11)
    alpha_nesc = evaluate(0.0, tr["x0"], np.zeros(4), pe)[1][dyn.Y_ALPHA]
    assert ours.output("alpha") == pytest.approx(alpha_nesc, rel=2e-4)
    assert ours.controls["elevator"] / DEG == pytest.approx(tr["elevator_deg"], rel=2e-4)
    assert ours.controls["throttle"] * 100.0 == pytest.approx(tr["pla_pct"], rel=2e-4)


# ------------------------------------------------------------------------------ (c) linear model
def test_modes_at_case_11_are_those_of_an_f16(tp):
    modes = {m.name: m for m in linearize(tp, "full").modes()}
    sp, ph, dr = modes["short period"], modes["phugoid"], modes["Dutch roll"]
    roll, spiral = modes["roll"], modes["spiral"]
    # Mach 0.53 at 10,000 ft, CG at 25 % MAC (statically stable): the unaugmented F-16's
    # short period near 2.5 rad/s, well damped; a lightly damped Dutch roll near 3 rad/s
    assert 1.5 < sp.wn < 4.0 and 0.3 < sp.zeta < 0.8
    assert 40.0 < ph.period_s < 150.0 and 0.0 < ph.zeta < 0.2
    assert 2.0 < dr.wn < 5.0 and 0.05 < dr.zeta < 0.3
    assert 0.15 < roll.time_constant_s < 1.0
    assert spiral.time_constant_s is None or abs(spiral.time_constant_s) > 20.0


def _perturbed_flight(tp, lm, names, scale, duration=10.0, dt=0.005):
    f = tp.flight
    d = {"alpha": 0.5 * DEG * scale, "beta": 0.5 * DEG * scale, "p": 2.0 * DEG * scale,
         "q": 1.0 * DEG * scale}
    c = {n: f[n] + d.get(n, 0.0) for n in names}
    x0 = make_state(tp.params, V=c["V"], altitude=f["altitude"], alpha=c["alpha"], beta=c["beta"],
                    phi=c["phi"], theta=c["theta"], psi=c["psi"], p=c["p"], q=c["q"], r=c["r"],
                    controls=tp.u)
    log = simulate(tp.params, x0, tp.u, duration, dt)
    assert log.completed
    lin = ct.initial_response(lm.sys, T=log.t, X0=np.array([d.get(n, 0.0) for n in lm.states])).states
    rel = {}
    for n in names:
        nl = log["h" if n == "altitude" else n] - f[n]
        k = lm.states.index(n)
        rel[n] = float(np.max(np.abs(nl - lin[k])) / np.max(np.abs(lin[k])))
    return rel


def test_ten_seconds_of_nonlinear_flight_follow_the_linear_model(tp):
    """From 0.5 deg of alpha and beta, 2 deg/s roll and 1 deg/s pitch rate, the nonlinear
    flight stays within a few percent of the linear model over 10 s, and the difference is
    second order: halving the perturbation halves the relative difference."""
    names = ["V", "alpha", "beta", "p", "q", "r", "phi", "theta", "psi", "altitude"]
    lm = linearize(tp, "full")  # with the altitude: its density change acts on V at first order
    full = _perturbed_flight(tp, lm, names, 1.0)
    half = _perturbed_flight(tp, lm, names, 0.5)
    for n in names:
        assert full[n] < 0.06, (n, full[n])
        assert 1.6 < full[n] / half[n] < 2.4, (n, full[n], half[n])


# ------------------------------------------------------------------------------ (d) compiled speed
def _steps_per_s(tp, seconds=20.0, dt=1.0 / 120.0, repeats=3):
    simulate(tp.params, tp.state, tp.u, 0.5, dt)
    rates = []
    for _ in range(repeats):
        t = time.perf_counter()
        log = simulate(tp.params, tp.state, tp.u, seconds, dt)
        rates.append((len(log) - 1) / (time.perf_counter() - t))
    assert log.completed
    return statistics.median(rates), log


def test_free_flight_runs_at_compiled_speed(tp):
    """Same settings as the F-86's free flight: the F-16's DAVE-ML tape costs a fraction of a
    microsecond per evaluation (measured ~0.4x the F-86's steps/s, about 100x the Python
    DAVE-ML path's ~3000 steps/s)."""
    # the speed itself (~0.4x the F-86's steps/s) is measured by tools/bench_daveml.py, not
    # asserted on a wall clock here
    r16, log = _steps_per_s(tp)
    assert r16 > 0
    # a trim of the flat-Earth equations is an equilibrium of the integrated flight
    assert np.max(np.abs(log["alpha"] - tp.output("alpha"))) < 1e-9
    assert np.max(np.abs(log["h"] - tp.flight["altitude"])) < 1e-6


# ------------------------------------------------------------------------------ autopilots
def test_autopilots_fly_the_f16(tp):
    """An LQI roll/sideslip law on the compiled path (it matches its linear prediction for a
    small command) and the classical plugin on the Python path."""
    lat = ["beta", "p", "r", "phi"]
    model = linearize(tp, states=lat, inputs=["aileron", "rudder"])
    law = lqi_law(model, ["phi", "beta"], [10.0, 1.0, 1.0, 10.0], [4.0, 4.0])
    ap = LinearAutopilot(law, rate_hz=100.0, method="zoh")
    amp = 0.1 * DEG
    f = fly(tp.params, tp, ap, {"phi": Step(amp, 0.5)}, duration=10.0, linear=model)
    assert f.completed and f.meta["path"] == "compiled"
    phi = f.response("phi")
    assert abs(phi[-1] - amp) < 0.02 * amp
    assert np.max(np.abs(phi - f.linear_response("phi"))) < 1e-3 * amp
    # the classical plugin (positive aileron rolls this F-16 left: k_phi < 0)
    hold = RollSideslipHold(k_phi=-1.5, k_p=0.3, k_beta=-1.0, k_r=0.8, k_phi_i=-0.5, rate_hz=50.0)
    g = fly(tp.params, tp, hold, {"phi": Step(5 * DEG, 0.5)}, duration=8.0)
    assert g.completed and g.meta["path"] == "python"
    assert abs(g.response("phi")[-1] - 5 * DEG) < 0.5 * DEG


# ------------------------------------------------------------------------------ command line
def test_command_line_lists_trims_linearizes_and_flies_the_f16(capsys, tmp_path, monkeypatch):
    from flightsim.cli.main import main

    monkeypatch.chdir(tmp_path)
    assert main(["aircraft", "list"]) == 0
    assert "f16" in capsys.readouterr().out
    assert main(["aircraft", "show", "f16", "--json"]) == 0
    shown = capsys.readouterr().out
    assert '"daveml"' in shown and "F16_aero.dml" in shown
    assert main(["trim", "f16", "--json"]) == 0
    trimmed = json.loads(capsys.readouterr().out)
    assert trimmed["controls"]["throttle"] == pytest.approx(0.139012, abs=1e-6)
    assert main(["linearize", "f16", "--states", "longitudinal"]) == 0
    assert "short period" in capsys.readouterr().out
    assert main(["simulate", "f16", "--duration", "1", "--csv", "f.csv", "--no-rrd"]) == 0
    assert "completed" in capsys.readouterr().out
    assert len((tmp_path / "f.csv").read_text().splitlines()) == 1 + 121


# ------------------------------------------------------------------------------ loader checks
def _f16_data():
    return tomllib.loads((aircraft_dir() / "f16.toml").read_text())


def _bad(edit):
    d = copy.deepcopy(_f16_data())
    edit(d)
    return d


BAD = [
    (lambda d: d["daveml"]["aero"]["inputs"].pop("angleOfAttack"), "daveml.aero.inputs",
     "need the input(s) ['angleOfAttack']"),
    (lambda d: d["daveml"]["aero"]["inputs"].update(flaps={"signal": "V", "unit": "ft/s"}),
     "daveml.aero.inputs.flaps", "not a variable of F16_aero.dml"),
    (lambda d: d["daveml"]["aero"]["inputs"]["angleOfAttack"].update(unit="rad"),
     "daveml.aero.inputs.angleOfAttack.unit", "declares angleOfAttack in 'deg'"),
    (lambda d: d["daveml"]["aero"]["inputs"]["angleOfAttack"].update(unit="ft"),
     "daveml.aero.inputs.angleOfAttack.unit", "signal alpha is of kind 'angle'"),
    (lambda d: d["daveml"]["aero"]["inputs"]["angleOfAttack"].update(signal="gamma"),
     "daveml.aero.inputs.angleOfAttack.signal", "expected one of V, alpha"),
    (lambda d: d["daveml"]["aero"]["inputs"]["trueAirspeed"].update(extra=1),
     "daveml.aero.inputs.trueAirspeed.extra", "unknown key"),
    (lambda d: d["daveml"]["aero"]["outputs"].update(CL="aeroBodyForceCoefficient_Z"),
     "daveml.aero.outputs.CL", "coefficient of body axes"),
    (lambda d: d["daveml"]["aero"]["outputs"].update(CX="referenceWingArea"),
     "daveml.aero.outputs.CX", "expected '1'"),
    (lambda d: d["daveml"]["propulsion"]["outputs"].update(Fx="noSuchThing"),
     "daveml.propulsion.outputs.Fx", "not a variable of F16_prop.dml"),
    (lambda d: d["daveml"]["propulsion"]["inputs"]["powerLeverAngle"].update(signal="elevator"),
     "daveml.propulsion.inputs.powerLeverAngle.unit", "signal elevator is of kind 'angle'"),
    (lambda d: d["daveml"]["aero"].update(file="nesc/nothing.dml"), "daveml.aero.file", "no such file"),
    (lambda d: d["daveml"]["aero"].pop("source"), "daveml.aero.source", "missing"),
    (lambda d: d["daveml"].update(control={}), "daveml.control", "unknown key"),
    (lambda d: d["geometry"]["S"].update(value=310.0), "geometry.S", "differs from F16_aero.dml"),
]


@pytest.mark.parametrize("edit,key,text", BAD, ids=[b[1] + ":" + b[2][:20] for b in BAD])
def test_bad_daveml_sections_name_the_key(edit, key, text):
    path = str(aircraft_dir() / "f16.toml")
    with pytest.raises(AircraftFileError) as ei:
        aircraft_from_dict(_bad(edit), path=path)
    msg = str(ei.value)
    assert path in msg and f"key '{key}'" in msg and text in msg, msg


def test_unsupported_daveml_model_is_refused_when_loaded(tmp_path):
    (tmp_path / "m.dml").write_text(
        '<?xml version="1.0"?>\n<DAVEfunc xmlns="http://daveml.org/2010/DAVEML"><fileHeader name="t"/>'
        '<variableDef name="angleOfAttack" varID="a" units="deg"><isInput/></variableDef>'
        '<variableDef name="cx" varID="cx" units="nd"><calculation><math><apply><exp/><ci>a</ci>'
        '</apply></math></calculation></variableDef></DAVEfunc>')
    d = _f16_data()
    d["daveml"] = {"aero": {"file": "m.dml", "source": "test",  # relative to the aircraft file
                            "inputs": {"angleOfAttack": {"signal": "alpha", "unit": "deg"}},
                            "outputs": {"CX": "cx"}}}
    with pytest.raises(AircraftFileError, match=r"key 'daveml': cannot compile .*'cx': MathML <exp/>"):
        aircraft_from_dict(d, path=str(tmp_path / "x.toml"))


def test_jsbsim_export_refuses_a_daveml_aircraft(f16, tmp_path):
    from flightsim.jsbsim.export import export_jsbsim
    from flightsim.jsbsim.export_model import JSBSimExportError

    with pytest.raises(JSBSimExportError, match=r"DAVE-ML files \(\[daveml\]\)"):
        export_jsbsim(f16, tmp_path)


def test_kernel_scratch_holds_the_program_or_the_forces_are_nan(tp):
    p = tp.params
    assert dyn.N_COEF_SCRATCH < p.scratch_size <= dyn.N_SCRATCH
    assert build(load_aircraft("f86")).scratch_size == dyn.N_COEF_SCRATCH
    xd, y = np.zeros(p.nx), np.zeros(p.ny)
    dyn.evaluate(0.0, tp.state, tp.u, p.arrays, xd, y, np.zeros(p.scratch_size), 1.0)
    assert np.max(np.abs(xd[dyn.X_VEL:dyn.X_VEL + 3])) < 1e-10
    dyn.evaluate(0.0, tp.state, tp.u, p.arrays, xd, y, np.zeros(p.scratch_size - 1), 1.0)
    assert np.all(np.isnan(xd[dyn.X_VEL:dyn.X_VEL + 3]))
