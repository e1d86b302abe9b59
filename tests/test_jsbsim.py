"""JSBSim export and cross-check: JSBSim as the independent witness of the equations of motion.

The CI set runs the short cross-check of the F-86 once (module fixture) and reads its
numbers; the other tests are single questions put to the exported model. The full
cross-check of both seed aircraft (60 s trajectories) is marked slow.
"""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

os.environ.setdefault("JSBSIM_DEBUG", "0")

from flightsim.core.atmosphere import us76  # noqa: E402
from flightsim.core.model import load_aircraft  # noqa: E402
from flightsim.core.params import build  # noqa: E402
from flightsim.core.state import make_state  # noqa: E402
from flightsim.core.units import DEG, G0_FT_S2  # noqa: E402
from flightsim.jsbsim.crosscheck import crosscheck, jsbsim_steps_per_second  # noqa: E402
from flightsim.jsbsim.crosscheck_linear import check_linearization  # noqa: E402
from flightsim.jsbsim.crosscheck_static import TOL_FORCES, TOL_TRIM, check_forces  # noqa: E402
from flightsim.jsbsim.crosscheck_trajectory import check_trajectory  # noqa: E402
from flightsim.jsbsim.export import export_jsbsim  # noqa: E402
from flightsim.jsbsim.export_model import JSBSimExportError  # noqa: E402
from flightsim.jsbsim.session import CrossCheckError, JSBSimSession, planet_radius_for  # noqa: E402

pytestmark = pytest.mark.jsbsim


@pytest.fixture(scope="module")
def f86():
    return load_aircraft("f86")


@pytest.fixture(scope="module")
def x15():
    return load_aircraft("x15")


@pytest.fixture(scope="module")
def short_report(tmp_path_factory, f86):
    png = tmp_path_factory.mktemp("cc") / "f86.png"
    return crosscheck(f86, short=True, png=png)


def _check(report, name):
    return next(c for c in report.checks if c.name == name)


# ----------------------------------------------------------------------------- the export
def test_export_mass_inertia_geometry_planet(tmp_path, f86):
    m = export_jsbsim(f86, tmp_path, planet_radius_ft=1e10)
    s = JSBSimSession(m, f86, 1 / 120)
    p = build(f86)
    s.initialize(make_state(p, V=275.0, alpha=0.1), np.zeros(p.nu), converge=False)
    # JSBSim turns weight into mass with slugtolb = 32.174049: the weight written makes it ours
    assert s["inertia/mass-slugs"] == pytest.approx(f86.mass, rel=1e-15)
    assert s["inertia/ixx-slugs_ft2"] == 8625.0 and s["inertia/izz-slugs_ft2"] == 35300.0
    # JSBSim reports its tensor's element J[0, 2] = -Ixz (Etkin's Ixz = +2700 for the F-86)
    assert s["inertia/ixz-slugs_ft2"] == pytest.approx(-2700.0, rel=1e-15)
    assert (s["metrics/Sw-sqft"], s["metrics/bw-ft"], s["metrics/cbarw-ft"]) == (288.0, 37.1, 8.09)
    assert s["inertial/sea-level-radius_ft"] == 1e10
    # GM = g0 R^2: standard gravity at sea level, and 2 h / R less at altitude
    assert s.gravity() == pytest.approx(G0_FT_S2, rel=1e-14)


def test_export_rejects_bad_options(tmp_path, f86):
    with pytest.raises(JSBSimExportError, match="actuators"):
        export_jsbsim(f86, tmp_path, actuators="tustin")
    with pytest.raises(JSBSimExportError, match="planet_radius_ft"):
        export_jsbsim(f86, tmp_path, planet_radius_ft=-1.0)
    with pytest.raises(CrossCheckError, match="positive"):
        crosscheck(f86, duration=-1.0)


def test_exact_actuator_and_engine_lag_are_the_continuous_solution(tmp_path, f86):
    """A 10 deg step through the elevator servo (tau 0.04 s, 40 deg/s) and the engine lag (2 s)."""
    dt = 1 / 120
    s = JSBSimSession(export_jsbsim(f86, tmp_path), f86, dt)
    p = build(f86)
    u0 = p.input_vector({"throttle": 0.1})
    s.initialize(make_state(p, V=275.0, alpha=0.1, controls=u0), u0)
    u1 = p.input_vector({"throttle": 0.6, "elevator": 10 * DEG})
    tau, rate, c = 0.04, 40 * DEG, 10 * DEG
    t_lim = (c - rate * tau) / rate  # on the rate limit until |c - x| = rate tau
    for k in range(1, 61):
        s.write_commands(u1)  # held over the frame starting at t_k = k dt
        s.fdm.run()
        t = (k - 1) * dt  # time since the frame where the step starts
        x = rate * t if t <= t_lim else c - rate * tau * math.exp(-(t - t_lim) / tau)
        assert s["fcs/elevator-pos-rad"] == pytest.approx(x, abs=1e-14)
        assert s["fcs/flightsim/J47-engine-state"] == pytest.approx(0.6 - 0.5 * math.exp(-t / 2.0),
                                                                    abs=1e-14)


def test_native_actuator_is_jsbsims_rate_limited_lag(tmp_path, f86):
    dt = 1 / 120
    s = JSBSimSession(export_jsbsim(f86, tmp_path, actuators="native"), f86, dt)
    p = build(f86)
    u0 = p.input_vector({"throttle": 0.1})
    s.initialize(make_state(p, V=275.0, alpha=0.1, controls=u0), u0)
    u1 = p.input_vector({"throttle": 0.1, "elevator": 10 * DEG})
    pos = []
    for _ in range(120):
        s.write_commands(u1)
        s.fdm.run()
        pos.append(s["fcs/elevator-pos-rad"])
    step = np.diff([0.0] + pos)
    # JSBSim's <actuator> applies the command in the frame it is written, at most rate * dt a frame
    assert step[0] == pytest.approx(40 * DEG * dt, rel=1e-12)
    assert np.all(step <= 40 * DEG * dt * (1 + 1e-12))
    assert pos[-1] == pytest.approx(10 * DEG, abs=1e-6)


# ----------------------------------------------------------------------------- forces
@pytest.mark.parametrize("name", ["f86", "x15"])
def test_forces_agree_at_random_states(tmp_path, name):
    ac = load_aircraft(name)
    s = JSBSimSession(export_jsbsim(ac, tmp_path), ac, 1 / 120)
    c = check_forces(s, n_states=3, seed=1)
    assert c.status == "pass", c.summary
    assert max(c.numbers["relative"].values()) < TOL_FORCES
    # the atmosphere difference the check removes: JSBSim's air is 28.9645 kg/kmol, US76's 28.9644
    assert abs(c.numbers["atmosphere_raw"]["a"] + 1.726e-6) < 2e-9
    assert c.numbers["atmosphere_matched"] < 1e-12


def test_forces_check_sees_a_one_percent_error(tmp_path, f86):
    """JSBSim flying a model whose Cm_alpha is 1 % off must fail the force check."""
    import dataclasses

    terms = {k: dict(v) for k, v in f86.terms.items()}
    terms["Cm"]["alpha"] *= 1.01
    wrong = dataclasses.replace(f86, terms=terms)
    s = JSBSimSession(export_jsbsim(wrong, tmp_path), f86, 1 / 120)
    c = check_forces(s, n_states=2, seed=2)
    assert c.status == "fail"
    assert 1e-4 < c.numbers["relative"]["moment"] < 1e-1


# ----------------------------------------------------------------------------- the short cross-check
def test_short_crosscheck_passes_and_draws(short_report):
    assert short_report.passed, short_report.table()
    assert not short_report.pending
    assert os.path.getsize(short_report.png) > 20_000
    d = json.loads(json.dumps(short_report.to_dict()))
    assert [c["status"] for c in d["checks"]] == ["pass"] * 5


def test_trim_matches_fgtrim(short_report):
    n = _check(short_report, "trim").numbers
    # FGTrim stops at |wdot| <= 1e-3 ft/s^2: its alpha is off by what that residual implies
    for k in ("alpha", "throttle", "elevator"):
        d = abs(n["fgtrim"][k] - n["ours"][k])
        assert d <= 2 * n["fgtrim_implied_error"][k] + 1e-9
        assert n["polished_difference"][k] < TOL_TRIM
    assert abs(n["fgtrim"]["alpha"] - n["ours"]["alpha"]) < 1e-5
    assert max(abs(v) for v in n["jsbsim_accelerations_at_ours"]) < 1e-9
    assert n["ours"]["alpha"] == pytest.approx(9.481 * DEG, abs=1e-3 * DEG)  # aircraft/f86.toml header


def test_linearization_differences_are_jsbsims_procedure(short_report, f86):
    c = _check(short_report, "linearization")
    n = c.numbers
    assert c.status == "pass", c.summary
    assert n["replay_error"] < 1e-7  # the replayed FGStateSpace sequence is FGLinearization
    A_j, A_o = np.asarray(n["A_jsbsim"]), np.asarray(n["A_ours"])
    i = n["states"].index("alpha")
    # FGLinearization's alphadot is explicit: its alpha row lacks the implicit 1 / (1 + k),
    # k = rho S cbar CL_alphadot / (4 m) (the alphadot lift over the mass, per unit alphadot)
    rho = us76(0.0)[2]
    k = rho * f86.S * f86.cbar * f86.terms["CL"]["alphadot_hat"] / (4 * f86.mass)
    assert A_j[i, i] / A_o[i, i] - 1 == pytest.approx(k, rel=2e-3)
    # an altitude step of 1e-4 ft is rounded to the 1e10 ft planet's resolution (2^-19 ft)
    ulp = 2.0 ** -19
    hs = [round(1e-4 / ulp) * ulp, round(2e-4 / ulp) * ulp]
    assert n["altitude_step_factor"] == pytest.approx((16 * hs[0] - 2 * hs[1]) / 12e-4, rel=1e-6)
    assert n["remainder_over_bound_A"] < 1 and n["remainder_over_bound_B"] < 1


def test_short_trajectories_agree_within_jsbsims_error(short_report):
    for name in ("trajectory free", "trajectory doublet"):
        rows = _check(short_report, name).numbers["states"]
        for s, r in rows.items():
            assert r["difference"] <= r["tolerance"], (name, s, r)
        assert rows["V"]["difference"] < 1e-3  # ft/s over 5 s
        assert rows["alpha"]["difference"] < 1e-4  # rad


def test_x15_linearization_and_trajectory(tmp_path, x15):
    from flightsim.analysis.trim import trim

    tp = trim(x15, speed_ft_s=6000.0, altitude_ft=x15.reference["altitude"].value, gamma_deg=0.0)
    s = JSBSimSession(export_jsbsim(x15, tmp_path / "lin", planet_radius_ft=1e10), x15, 1 / 120)
    c = check_linearization(s, tp)
    assert c.status == "pass", c.summary
    n = c.numbers
    i = n["states"].index("alpha")
    # no alphadot terms: FGLinearization's alpha row is ours to its stencil's round-off
    assert abs(n["A_jsbsim"][i][i] / n["A_ours"][i][i] - 1) < 1e-7
    c, _ = check_trajectory("doublet", x15, tp, tp.x, lambda t: tp.u, 2.0, 1 / 120, tmp_path / "traj",
                            planet_radius_for(6000.0, 2.0))
    assert c.status == "pass", c.summary


# ----------------------------------------------------------------------------- the command line
def test_cli_export_and_bad_input(tmp_path, capsys):
    from flightsim.cli.jsbsim import main

    assert main(["export-jsbsim", "x15", "-o", str(tmp_path), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["controls"]["elevator"]["commands"] == ["fcs/elevator-cmd-norm", "fcs/pitch-trim-cmd-norm"]
    assert (tmp_path / "x15" / "x15.xml").is_file()
    assert main(["crosscheck", "no-such-aircraft", "--short"]) == 2
    assert "no such aircraft" in capsys.readouterr().err


def test_planet_radius_and_benchmark_helper():
    assert planet_radius_for(275.0, 60.0) == 1e10
    assert planet_radius_for(6000.0, 60.0) == 1e12
    # the helper works (a positive, finite rate); how fast is a benchmark's question (tools/)
    rate = jsbsim_steps_per_second("f16", 1 / 120, seconds=0.25)
    assert rate > 0 and np.isfinite(rate)


# ----------------------------------------------------------------------------- the full version
@pytest.mark.slow
@pytest.mark.parametrize("name", ["f86", "x15"])
def test_full_crosscheck(tmp_path, name):
    r = crosscheck(name, png=tmp_path / f"{name}.png")
    assert r.passed, r.table()


# ----------------------------------------------------------------------------- every feature of the format
def _feature_aircraft(axes: str):
    """A made-up aircraft using every term the exporter writes (tables, Mach, offsets, two engines)."""
    from conftest import Q, body_dict
    from flightsim.core.model import aircraft_from_dict

    lift, drag = ("CZ", "CX") if axes == "body" else ("CL", "CD")
    sg = -1.0 if axes == "body" else 1.0  # CZ and CX point the other way from CL and CD
    aero = {
        "axes": axes,
        lift: {"const": Q(0.1 * sg), "alpha": Q(4.0 * sg, "1/rad"), "alphadot_hat": Q(1.2 * sg),
               "q_hat": Q(3.0), "mach": Q(0.2),
               "elevator": Q(0.4, "1/rad"),
               "tables": [{"inputs": ["alpha", "mach"], "input_units": ["deg", "1"],
                           "breakpoints": [[-10, 0, 10, 20], [0.1, 0.5, 0.9]],
                           "values": [[0.0, 0.01, 0.02], [0.0, 0.0, 0.01], [-0.02, -0.03, -0.01],
                                      [-0.1, -0.12, -0.08]], "source": "test"}]},
        drag: {"const": Q(0.02 * sg), "beta": Q(0.05, "1/rad"),
               "tables": [{"inputs": ["flap"], "input_units": ["deg"], "breakpoints": [[0, 20, 40]],
                           "values": [0.0, 0.01, 0.05], "source": "test"}]},
        "CY": {"beta": Q(-0.8, "1/rad"), "rudder": Q(0.2, "1/rad"), "p_hat": Q(0.1), "betadot_hat": Q(0.3)},
        "Cl": {"beta": Q(-0.1, "1/rad"), "p_hat": Q(-0.4), "r_hat": Q(0.1), "aileron": Q(-0.1, "1/rad"),
               "tables": [{"inputs": ["altitude"], "input_units": ["ft"], "breakpoints": [[0, 10000, 30000]],
                           "values": [0.0, 0.001, 0.004], "multiplier": "p_hat", "source": "test"}]},
        "Cm": {"const": Q(0.05), "alpha": Q(-0.6, "1/rad"), "q_hat": Q(-8.0), "alphadot_hat": Q(-3.0),
               "elevator": Q(-1.0, "1/rad"),
               "tables": [{"inputs": ["alpha"], "input_units": ["deg"], "breakpoints": [[-10, 0, 10, 20]],
                           "values": [0.1, 0.0, -0.1, -0.2], "multiplier": "alphadot_hat",
                           "source": "test"}]},
        "Cn": {"beta": Q(0.12, "1/rad"), "r_hat": Q(-0.2), "rudder": Q(-0.08, "1/rad"), "p_hat": Q(-0.03)},
    }
    if axes != "body":
        aero["CD"]["polar"] = {"CD0": Q(0.015), "k": Q(0.07), "CL_min_drag": Q(0.1)}
    act1 = {"order": 1, "time_constant": Q(0.05, "s"), "rate_limit": Q(60.0, "deg/s")}
    d = body_dict(
        mass={"mass": Q(300.0, "slug"), "Ixx": Q(2000.0, "slug*ft^2"), "Iyy": Q(8000.0, "slug*ft^2"),
              "Izz": Q(9000.0, "slug*ft^2"), "Ixz": Q(300.0, "slug*ft^2"), "Ixy": Q(-40.0, "slug*ft^2"),
              "Iyz": Q(25.0, "slug*ft^2"), "cg": Q([10.0, 0.1, 0.3], "ft")},
        geometry={"S": Q(250.0, "ft^2"), "b": Q(32.0, "ft"), "cbar": Q(8.5, "ft"),
                  "aero_ref": Q([10.6, -0.05, 0.1], "ft")},
        controls={
            "throttle_left": {"kind": "throttle", "min": Q(0.0), "max": Q(1.0)},
            "throttle_right": {"kind": "throttle", "min": Q(0.0), "max": Q(1.0)},
            "elevator": {"kind": "surface", "min": Q(-25.0, "deg"), "max": Q(20.0, "deg"), "actuator": act1},
            "aileron": {"kind": "surface", "min": Q(-20.0, "deg"), "max": Q(20.0, "deg")},
            "rudder": {"kind": "surface", "min": Q(-25.0, "deg"), "max": Q(25.0, "deg"), "actuator": act1},
            "flap": {"kind": "surface", "min": Q(0.0, "deg"), "max": Q(40.0, "deg"),
                     "actuator": {"order": 2, "natural_frequency": Q(12.0, "rad/s"), "damping": Q(0.6)}},
        },
        aero=aero,
        engines=[
            {"name": "left", "throttle": "throttle_left", "time_constant": Q(1.0, "s"),
             "thrust_idle": Q(300.0, "lbf"), "thrust_per_throttle": Q(5000.0, "lbf"),
             "density_exponent": Q(0.7), "mach_slope": Q(0.3), "direction": Q([0.995, 0.02, 0.05]),
             "position": Q([2.0, -3.0, 0.5], "ft")},
            {"name": "right", "throttle": "throttle_right", "thrust_per_throttle": Q(5000.0, "lbf"),
             "direction": Q([1.0, 0.0, 0.03]), "position": Q([2.0, 3.0, 0.5], "ft")},
        ],
        reference={"speed": Q(600.0, "ft/s", "test"), "altitude": Q(15000.0, "ft", "test")},
    )
    return aircraft_from_dict(d, path=f"feature_{axes}.toml")


@pytest.mark.parametrize("axes", ["stability", "wind", "body"])
def test_every_feature_agrees(tmp_path, axes):
    ac = _feature_aircraft(axes)
    s = JSBSimSession(export_jsbsim(ac, tmp_path), ac, 1 / 120)
    c = check_forces(s, n_states=4, seed=3)
    assert c.status == "pass", c.summary
    assert c.numbers["relative"]["thrust"] < TOL_FORCES


def test_second_order_actuator_is_the_exact_step_response(tmp_path):
    ac = _feature_aircraft("stability")
    dt = 1 / 100
    s = JSBSimSession(export_jsbsim(ac, tmp_path), ac, dt)
    p = build(ac)
    u0 = np.zeros(p.nu)
    s.initialize(make_state(p, V=600.0, altitude=15000.0, alpha=0.05, controls=u0), u0)
    u1 = p.input_vector({"flap": 10 * DEG})
    wn, z = 12.0, 0.6
    wd, sg = wn * math.sqrt(1 - z * z), z * wn
    for k in range(1, 80):
        s.write_commands(u1)
        s.fdm.run()
        t = (k - 1) * dt
        x = 10 * DEG * (1 - math.exp(-sg * t) * (math.cos(wd * t) + sg / wd * math.sin(wd * t)))
        assert s["fcs/flap-pos-rad"] == pytest.approx(x, abs=1e-13)


def test_condition_overrides_reference(f86):
    from flightsim.jsbsim.crosscheck_static import with_condition

    ac = with_condition(f86, speed_ft_s=300.0, gamma_deg=-2.0)
    assert ac.reference["speed"].value == 300.0
    assert ac.reference["gamma"].value == pytest.approx(-2 * DEG)
    assert ac.reference["altitude"].value == 0.0  # kept
    with pytest.raises(CrossCheckError, match="speed"):
        with_condition(f86, speed_ft_s=-5.0)
