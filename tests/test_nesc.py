"""NESC check-cases (NASA/TM-2015-218675): the shared cases against the participants, the held-back
cases for physical sanity, the case file, the CSV format, the comparison rule and the CLI."""

from __future__ import annotations

import csv
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from flightsim.core.earth import PLANETS, dcm_ecef_to_ned, gravitation_ecef
from flightsim.nesc.cases import CASE_IDS, NescError, load_cases
from flightsim.nesc.comparison import _read_table, compare, load_reference, plot_case
from flightsim.nesc.f16 import F16Model, trim_f16
from flightsim.nesc.flights import NESC_COLUMNS, Trajectory, _environment, fly_case, write_csv
from flightsim.nesc.vehicles import kernel_vehicle

REF = Path(__file__).parent / "data" / "nesc" / "reference"
D = math.pi / 180
KERNEL_SHARED = ("01", "02", "03", "06", "09")
F16_SHARED = ("11", "13.1", "13.3")


@pytest.fixture(scope="module")
def cases():
    return load_cases()


@pytest.fixture(scope="module")
def flown(cases):
    """Kernel cases, flown once per module."""
    return {c: fly_case(c, cases=cases) for c in ("01", "02", "03", "04", "05", "06", "07",
                                                       "08", "09", "10")}


def _c_nb(traj):
    """C_nb (body to NED) at each sample from the trajectory's Euler angles."""
    psi, th, ph = (traj[f"eulerAngle_deg_{a}"] * D for a in ("Yaw", "Pitch", "Roll"))
    cps, sps, cth, sth, cph, sph = np.cos(psi), np.sin(psi), np.cos(th), np.sin(th), np.cos(ph), np.sin(ph)
    c_bn = np.array([[cth * cps, cth * sps, -sth],
                     [sph * sth * cps - cph * sps, sph * sth * sps + cph * cps, sph * cth],
                     [cph * sth * cps + sph * sps, cph * sth * sps - sph * cps, cph * cth]])
    return np.transpose(c_bn, (2, 1, 0))  # (n, 3, 3), transposed


def _aero_power(traj):
    """Power of the aerodynamic force per unit mass along the Earth-relative velocity, ft^2/s^3."""
    f_b = np.column_stack([traj[f"aero_bodyForce_lbf_{a}"] for a in "XYZ"])
    f_n = np.einsum("kij,kj->ki", _c_nb(traj), f_b)
    v_n = np.column_stack([traj[f"feVelocity_ft_s_{a}"] for a in "XYZ"])
    return np.sum(f_n * v_n, axis=1)  # the cannonball's mass is 1 slug


def _simpson(y, dt):
    """Cumulative Simpson integral at the even samples."""
    out = [0.0]
    for k in range(2, len(y), 2):
        out.append(out[-1] + dt / 3 * (y[k - 2] + 4 * y[k - 1] + y[k]))
    return np.array(out)


def _jacobi(traj, planet):
    """Energy per unit mass in the Earth-fixed frame (kinetic + J2 potential - centrifugal)."""
    r = np.column_stack([traj[f"gePosition_ft_{a}"] for a in "XYZ"])
    v = np.column_stack([traj[f"feVelocity_ft_s_{a}"] for a in "XYZ"])
    x, y, z = r.T
    rr = np.linalg.norm(r, axis=1)
    gm, j2, a, w = planet.gm_ft3_s2, planet.j2, planet.equatorial_radius_ft, planet.rotation_rate_rad_s
    pot = -gm / rr + gm * j2 * a * a * (3 * z * z - rr * rr) / (2 * rr ** 5)
    return 0.5 * np.sum(v * v, axis=1) + pot - 0.5 * w * w * (x * x + y * y)


# --- the case file -----------------------------------------------------------------------------

def test_case_file_defines_every_case_with_the_earth_modules_planets(cases):
    assert tuple(cases) == CASE_IDS
    shared = {c for c, d in cases.items() if d.shared}
    assert shared == set(KERNEL_SHARED + F16_SHARED)
    for d in cases.values():
        p = PLANETS[{"wgs84_rotating": "wgs84"}.get(d.planet_key, d.planet_key)]
        for key in ("equatorial_radius_ft", "flattening", "rotation_rate_rad_s", "gm_ft3_s2", "j2"):
            assert getattr(d.planet, key) == pytest.approx(getattr(p, key), rel=1e-11), (d.id, key)
    assert cases["08"].wind.shear_ned_1_s == pytest.approx((0.0, 90.0 / 30000.0, 0.0))
    assert cases["08"].wind.ned_ft_s == pytest.approx((0.0, -20.0, 0.0))
    assert cases["07"].wind.ned_ft_s == (0.0, 20.0, 0.0)
    assert cases["13.3"].initial == cases["11"].initial
    assert cases["03"].vehicle_data["Cmq"] == -1.0 and cases["02"].vehicle_data["Cmq"] == 0.0
    for bad in ("12", "14", "99"):
        with pytest.raises(NescError):
            fly_case(bad, cases=cases)


def test_case_file_errors_name_the_entry(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text('[planets.p]\nradius_ft = 1.0\nGM_ft3_s2 = 1.0\nrotation_rate_rad_s = 0.0\n'
                 '[vehicles.v]\n[cases."01"]\ntitle = "t"\nplanet = "q"\nvehicle = "v"\n'
                 'duration_s = 1.0\nreference = "shared"\n')
    with pytest.raises(NescError, match=r"cases\.01\.planet 'q'"):
        load_cases(p)
    with pytest.raises(NescError, match="cannot read"):
        load_cases(tmp_path / "missing.toml")


def test_vehicles_come_from_the_daveml_models(cases):
    ball = kernel_vehicle("06", cases)
    assert ball.mass == 1.0 and ball.S == pytest.approx(0.1963495) and ball.aero_axes == "wind"
    assert ball.terms["CD"]["const"] == 0.1
    assert kernel_vehicle("01", cases).terms["CD"]["const"] == 0.0
    brick = kernel_vehicle("03", cases)
    assert brick.inertia[0, 0] == pytest.approx(0.001894220) and brick.b == pytest.approx(0.33333)
    assert brick.terms["Cm"] == {"q_hat": -1.0}
    assert kernel_vehicle("02", cases).terms["Cl"] == {"p_hat": 0.0}
    f16 = F16Model()
    # NESC F-16 (Stevens & Lewis): 20,500 lbm, Jxz 982 slug ft^2, CG 1.132 ft ahead of the MRC
    assert f16.aircraft.mass == pytest.approx(637.1595)
    assert f16.aircraft.inertia[0, 2] == pytest.approx(-982.0)
    assert f16.cg_wrt_mrc[0] == pytest.approx(0.1 * 11.32)


# --- the shared cases: against the participants -----------------------------------------------

@pytest.mark.parametrize("case", KERNEL_SHARED)
def test_shared_sphere_and_brick_cases_pass(flown, case):
    traj = flown[case]
    assert traj.completed
    refs = load_reference(case, REF)
    assert len(refs) >= 5
    cmp = compare(traj, refs, rule="mean")  # the strict reading of the data README
    assert len(cmp.signals) >= 30
    assert cmp.passed, cmp.table()


def test_brick_through_the_daveml_force_slot_matches_the_compiled_build_up(cases):
    a = fly_case("03", cases=cases, dt=0.01, duration=5.0)
    b = fly_case("03", cases=cases, dt=0.01, duration=5.0, external=True)
    for name in ("bodyAngularRateWrtEi_deg_s_Roll", "bodyAngularRateWrtEi_deg_s_Yaw",
                 "eulerAngle_deg_Pitch", "altitudeMsl_ft", "aero_bodyMoment_ftlbf_M"):
        np.testing.assert_allclose(b[name], a[name], rtol=1e-10, atol=1e-12 * np.max(np.abs(a[name])))


@pytest.mark.slow
@pytest.mark.parametrize("case", F16_SHARED)
def test_shared_f16_cases_pass_against_the_others_mean(cases, case):
    traj = fly_case(case, cases=cases)
    assert traj.completed
    refs = load_reference(case, REF)
    cmp = compare(traj, refs)  # the default, leave-one-out band
    assert cmp.rule == "others" and cmp.passed, cmp.table()
    # signals three participants share are within 1.25 times the strict band as well (it is half
    # the participants' gap where only two share a signal, and there we may sit just outside it)
    strict = compare(traj, refs, "mean")
    assert all(s.ratio < 1.25 for s in strict.signals if s.n_sims >= 3), strict.table()
    # and one participant flies nearly our trajectory: the median of its largest distance from
    # ours is under a quarter of the band
    assert cmp.closest[1] < 0.25, cmp.closeness


def test_f16_trim_matches_the_participants(cases):
    model = F16Model()
    from flightsim.core.params import build

    params = build(model.aircraft, _environment(cases["11"]))
    tr = trim_f16(model, params, cases["11"].initial)
    assert np.max(np.abs(tr["residual"])) < 1e-10
    # participants 4 and 5 start case 11 at pitch 2.63873 and 2.63893 deg; NASA's README prints
    # elevator -3.2410 deg and throttle 13.9019 % for its constant 32.174 ft/s^2 gravity
    assert tr["theta_rad"] / D == pytest.approx(2.6389, abs=3e-4)
    assert tr["elevator_deg"] == pytest.approx(-3.241, abs=0.02)
    assert tr["pla_pct"] == pytest.approx(13.90, abs=0.05)
    assert tr["keas"] == pytest.approx(287.98, abs=0.01)


# --- the held-back cases: physical sanity ---------------------------------------------------------

def test_case04_drag_work_balances_energy_on_the_still_sphere(flown, cases):
    t = flown["04"]
    p = cases["04"].planet
    e = _jacobi(t, p)  # Omega = 0: plain mechanical energy
    work = _simpson(_aero_power(t), 0.1)
    np.testing.assert_allclose(e[::2] - e[0], work, rtol=1e-7, atol=1e-3)
    assert np.all(np.diff(e) < 0)  # drag only takes energy
    # straight down over a still sphere: no drift, body rates untouched (isotropic, torque-free)
    assert np.max(np.abs(t["latitude_deg"])) < 1e-12 and np.max(np.abs(t["longitude_deg"])) < 1e-12
    for a, w in (("Roll", 10.0), ("Pitch", 20.0), ("Yaw", 30.0)):
        np.testing.assert_allclose(t[f"bodyAngularRateWrtEi_deg_s_{a}"], w, rtol=1e-12)
    r = np.linalg.norm(np.column_stack([t[f"gePosition_ft_{a}"] for a in "XYZ"]), axis=1)
    np.testing.assert_allclose(t["localGravity_ft_s2"], p.gm_ft3_s2 / r ** 2, rtol=1e-14)


@pytest.mark.parametrize("case", ["05", "10"])
def test_rotating_earth_energy_balance(flown, cases, case):
    # in the Earth-fixed frame, d/dt (v^2/2 + potential - Omega^2 (x^2 + y^2) / 2) is the
    # aerodynamic power alone: Coriolis does no work and centrifugal is in the potential
    t = flown[case]
    e = _jacobi(t, cases[case].planet)
    work = _simpson(_aero_power(t), 0.1)
    np.testing.assert_allclose(e[::2] - e[0], work, rtol=1e-6, atol=1e-2)
    if case == "05":  # a dropped body lands east: it keeps the eastward speed of its height
        assert t["feVelocity_ft_s_Y"][-1] > 0.0 and t["longitude_deg"][-1] > 0.0
    else:  # fired north from the equator: -2 Omega x v (Omega north) pushes the climb west
        assert t["latitude_deg"][-1] > 0.06 and t["longitude_deg"][-1] < 0.0
    r = np.column_stack([t[f"gePosition_ft_{a}"] for a in "XYZ"])
    g = np.linalg.norm(gravitation_ecef(r, cases[case].planet), axis=1)
    np.testing.assert_allclose(t["localGravity_ft_s2"], g, rtol=1e-13)


@pytest.mark.parametrize("case", ["07", "08"])
def test_winds_push_the_sphere_along_the_air_relative_drag(flown, cases, case):
    t = flown[case]
    w = cases[case].wind
    h = t["altitudeMsl_ft"]
    wind = np.array(w.ned_ft_s)[None, :] + np.array(w.shear_ned_1_s)[None, :] * h[:, None]
    v = np.column_stack([t[f"feVelocity_ft_s_{a}"] for a in "XYZ"])
    f_n = np.einsum("kij,kj->ki", _c_nb(t), np.column_stack([t[f"aero_bodyForce_lbf_{a}"]
                                                               for a in "XYZ"]))
    va = v - wind
    k = slice(1, None)  # at t = 0 the air moves past the sphere at the wind speed: drag is there too
    cos = np.sum(f_n[k] * va[k], axis=1) / (np.linalg.norm(f_n[k], axis=1) * np.linalg.norm(va[k], axis=1))
    np.testing.assert_allclose(cos, -1.0, atol=1e-9)  # drag exactly against the air-relative velocity
    np.testing.assert_allclose(t["trueAirspeed_nmi_h"] * 1852 / 3600 / 0.3048,
                               np.linalg.norm(va, axis=1), rtol=1e-10)
    ve = t["feVelocity_ft_s_Y"]
    assert np.all(np.diff(ve) > 0) and np.all(ve[1:] < wind[1:, 1])  # blown east, never faster


@pytest.mark.slow
def test_case13_2_and_13_4_autopilot_responses(cases):
    t = fly_case("13.2", cases=cases)
    keas = t["equivalentAirspeed_nmi_h"]
    assert t.completed and abs(keas[50] - keas[0]) < 0.05  # engaged without a transient
    assert keas[0] - keas[-1] > 3.0  # 5 KEAS commanded down; type-0 autopilot
    assert np.max(np.abs(t["altitudeMsl_ft"] - t["altitudeMsl_ft"][0])) < 30.0
    t = fly_case("13.4", cases=cases)
    assert t.completed
    # the course moves 2000 ft right at 20 s: the aircraft banks right, then returns to 45 deg
    r = np.column_stack([t[f"gePosition_ft_{a}"] for a in "XYZ"])
    c_ne = dcm_ecef_to_ned(t["latitude_deg"][0] * D, t["longitude_deg"][0] * D)
    d = (r - r[0]) @ c_ne.T  # displacement in the start's NED frame
    cross = d[:, 1] * math.cos(45 * D) - d[:, 0] * math.sin(45 * D)  # + right of the 45 deg course
    assert abs(cross[199]) < 1.0 and 1800.0 < cross[-1] < 2100.0
    assert np.max(t["eulerAngle_deg_Roll"][200:]) > 20.0
    assert abs(t["eulerAngle_deg_Yaw"][-1] - 45.0) < 1.0


def _continuity(t):
    """Step changes of the ECEF position and the NED velocity stay physical at 10 Hz."""
    r = np.column_stack([t[f"gePosition_ft_{a}"] for a in "XYZ"])
    v = np.column_stack([t[f"feVelocity_ft_s_{a}"] for a in "XYZ"])
    step = np.linalg.norm(np.diff(r, axis=0), axis=1)
    speed = np.linalg.norm(v, axis=1)
    np.testing.assert_allclose(step, 0.1 * 0.5 * (speed[1:] + speed[:-1]), rtol=2e-3)
    assert np.max(np.linalg.norm(np.diff(v, axis=0), axis=1)) < 0.1 * 3 * 32.2  # < 3 g


@pytest.mark.slow
def test_case15_circles_the_north_pole(cases):
    t = fly_case("15", cases=cases)
    assert t.completed
    _continuity(t)
    colat_nmi = (90.0 - t["latitude_deg"]) * 60.0
    assert np.all(np.abs(colat_nmi[600:] - 3.0) < 0.2)  # the 3 nmi circle from 60 s on
    turn = np.degrees(np.unwrap(np.radians(t["longitude_deg"])))
    assert turn[-1] - turn[0] > 250.0  # counter-clockwise (eastward) most of the way round
    r = np.column_stack([t[f"gePosition_ft_{a}"] for a in "XYZ"])
    np.testing.assert_allclose(t["localGravity_ft_s2"],
                               np.linalg.norm(gravitation_ecef(r, PLANETS["wgs84"]), axis=1),
                               rtol=1e-13)
    assert np.all(np.abs(t["altitudeMsl_ft"] - 10000.0) < 30.0)


@pytest.mark.slow
def test_case16_circles_the_equator_date_line_point(cases):
    t = fly_case("16", cases=cases)
    assert t.completed
    _continuity(t)
    lat, lon = t["latitude_deg"], t["longitude_deg"]
    assert lat.min() < -0.03 and lat.max() > 0.03  # latitude changes sign
    assert np.count_nonzero(np.abs(np.diff(lon)) > 300.0) >= 2  # longitude wraps at +/-180
    dist_nmi = np.hypot(lat, np.where(lon > 0, lon - 180.0, lon + 180.0)) * 60.0
    assert np.all(np.abs(dist_nmi[900:] - 3.0) < 0.25)
    assert np.all(np.abs(t["altitudeMsl_ft"] - 10000.0) < 30.0)


# --- the comparison rule, the CSV, the CLI ------------------------------------------------------

def _fake(values, name="altitudeMsl_ft"):
    tt = np.arange(0, 1.05, 0.1)
    return {f"sim_{i:02d}": {"time": tt, name: np.full(tt.size, v)} for i, v in enumerate(values)}


def test_comparison_rules_on_known_numbers(cases):
    traj = Trajectory(case=cases["01"], columns={"time": np.arange(0, 1.05, 0.1),
                                                      "altitudeMsl_ft": np.full(11, 103.0)},
                           status="completed", wall_time_s=0.0, dt=0.1, integrator="-")
    refs = _fake([100.0, 101.0, 105.0])  # mean 102, largest deviation 3 (sim 2)
    s = compare(traj, refs, "mean").signals[0]
    assert (s.deviation, s.band, s.n_sims) == pytest.approx((1.0, 3.0, 3))
    assert s.band_others == pytest.approx(4.5)  # 105 against the mean 100.5 of the others
    assert s.floor == pytest.approx(1e-9 * 102.0)
    # a newcomer identical to the outermost participant: on the README band's edge, within the
    # leave-one-out band by (n - 1) / n
    traj.columns["altitudeMsl_ft"] = np.full(11, 105.0)
    assert compare(traj, refs, "mean").signals[0].ratio == pytest.approx(1.0, rel=1e-7)  # floor
    assert compare(traj, refs, "others").signals[0].ratio == pytest.approx(2 / 3, rel=1e-7)
    traj.columns["altitudeMsl_ft"] = np.full(11, 105.01)
    assert not compare(traj, refs, "mean").passed
    # wrapped angles: 179 and -179 average to 180, not 0
    traj.columns["eulerAngle_deg_Yaw"] = np.full(11, -180.0)
    refs = _fake([179.0, -179.0], "eulerAngle_deg_Yaw")
    s = [x for x in compare(traj, refs, "mean").signals if x.name == "eulerAngle_deg_Yaw"][0]
    assert s.deviation == pytest.approx(0.0, abs=1e-9) and s.band == pytest.approx(1.0)
    with pytest.raises(NescError, match="rule"):
        compare(traj, refs, "median")


def test_the_verdict_judges_every_signal_the_participants_share(cases):
    """compare() loops over the participants' signals, not ours: a signal two of them share and
    we lack fails the case; one only a single participant has is listed as not judged; without
    participants the case is "no reference data" and does not pass."""
    tt = np.arange(0, 1.05, 0.1)
    traj = Trajectory(case=cases["01"], columns={"time": tt, "altitudeMsl_ft": np.full(11, 102.0)},
                           status="completed", wall_time_s=0.0, dt=0.1, integrator="-")
    refs = _fake([100.0, 101.0, 105.0])
    assert compare(traj, refs).passed  # the one shared signal: within both bands
    refs["sim_00"]["speedOfSound_ft_s"] = np.full(11, 1116.0)  # only one participant has it
    refs["sim_01"]["eulerAngle_deg_Roll"] = np.zeros(11)       # two share it; we lack it
    refs["sim_02"]["eulerAngle_deg_Roll"] = np.zeros(11)
    cmp = compare(traj, refs)
    assert [s.name for s in cmp.signals] == ["altitudeMsl_ft"] and all(s.passed for s in cmp.signals)
    assert cmp.missing == ("eulerAngle_deg_Roll",) and not cmp.passed and cmp.verdict == "failed"
    assert cmp.not_judged == {"speedOfSound_ft_s": "one participant"}
    d = cmp.to_dict()
    assert d["missing"] == ["eulerAngle_deg_Roll"] and d["passed"] is False
    assert d["not_judged"] == [{"name": "speedOfSound_ft_s", "why": "one participant"}]
    assert "missing from ours" in cmp.table() and "not judged (one participant)" in cmp.table()
    assert "missing from ours: eulerAngle_deg_Roll" in cmp.summary()
    # the band rules in the JSON, by hand: mean 102, ours 102 (deviation 0); mean rule band 3
    # (105 from 102), others rule 4.5 (105 from 100.5)
    rules = d["signals"][0]["rules"]
    assert rules["mean"]["band"] == pytest.approx(3.0) and rules["others"]["band"] == pytest.approx(4.5)
    assert rules["mean"]["passed"] and rules["others"]["passed"]
    none = compare(traj, {})
    assert not none.compared and not none.passed and none.verdict == "no reference data"
    assert none.to_dict()["verdict"] == "no reference data" and "NOT COMPARED" in none.table()


def test_csv_has_the_nesc_columns_at_10_hz(flown, tmp_path):
    p = write_csv(flown["01"], tmp_path / "c.csv")
    with open(p) as f:
        rows = list(csv.reader(f))
    assert tuple(rows[0]) == NESC_COLUMNS
    t = np.array([float(r[0]) for r in rows[1:]])
    np.testing.assert_allclose(t, np.arange(301) * 0.1, atol=1e-9)
    ref = _read_table(next((REF / "Atmos_01_DroppedSphere").glob("*sim_05*")))
    assert set(ref) - {"feVelocity_ft_s_Z"} <= set(rows[0])  # every column a participant writes
    back = _read_table(p)
    np.testing.assert_array_equal(back["altitudeMsl_ft"], flown["01"]["altitudeMsl_ft"])


def test_overlay_png_without_participants(flown, tmp_path):
    p = plot_case(flown["07"], {}, tmp_path / "h.png")  # with them: test_cli_png_and_table
    assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 20_000


def _run(args, cwd):
    exe = shutil.which("flightsim")
    cmd = [exe, *args] if exe else [sys.executable, "-m", "flightsim", *args]
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=300)


def test_cli_flies_compares_and_writes(tmp_path):
    r = _run(["nesc", "1", "07", "--json", "--csv", "out", "--reference", str(REF)],
             tmp_path)  # run from outside the repository
    # case 7 has no reference data here: said so, and it does not count as passed (exit 1)
    assert r.returncode == 1, r.stderr
    d = json.loads(r.stdout)
    c1, c7 = d["cases"]
    assert c1["case"] == "01" and c1["comparison"]["passed"] and c1["verdict"] == "passed"
    assert c7["verdict"] == "no reference data" and c7["reference"] == "none here"
    assert c7["comparison"]["compared"] is False and c7["comparison"]["passed"] is False
    assert c1["comparison"]["worst"]["ratio"] < 1.0 and len(c1["comparison"]["signals"]) >= 30
    for s in c1["comparison"]["signals"]:  # both band rules, each with its verdict
        assert set(s["rules"]) == {"others", "mean"}
        assert s["rules"]["mean"]["band"] == pytest.approx(s["band"] + s["floor"])
        assert s["rules"]["others"]["band"] == pytest.approx(s["band_others"] + s["floor"])
    r1 = _run(["nesc", "1", "--json", "--reference", str(REF)], tmp_path)
    assert r1.returncode == 0, r1.stderr
    with open(tmp_path / "out" / "Atmos_07_flightsim.csv") as f:
        assert next(csv.reader(f))[:4] == ["time", "gePosition_ft_X", "gePosition_ft_Y",
                                           "gePosition_ft_Z"]


def test_cli_png_and_table(tmp_path, capsys):
    from flightsim.cli.main import main

    assert main(["nesc", "2", "--table", "--png", str(tmp_path), "--reference", str(REF)]) == 0
    out = capsys.readouterr().out
    assert "case 02: PASS" in out and "eulerAngle_deg_Yaw" in out
    assert (tmp_path / "Atmos_02_flightsim.png").stat().st_size > 50_000


@pytest.mark.parametrize("args,text", [
    (["nesc", "12"], "Mach 2"),
    (["nesc", "3.7"], "unknown case '3.7'"),
    (["nesc", "2", "--dt", "-1"], "--dt"),
    (["nesc", "2", "--reference", "/nonexistent"], "--reference"),
])
def test_cli_bad_input_is_one_clear_line(capsys, args, text):
    from flightsim.cli.main import main

    assert main(args) == 2
    err = capsys.readouterr().err
    assert text in err and len(err.strip().splitlines()) == 1
