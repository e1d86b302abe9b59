"""The converter from published linear models (flightsim.analysis.identify) and the two aircraft built
with it from Hess's seed 001: the AFTI F-16 (eqs 17-18) and the F/A-18 HARV.

Round trips: each aircraft, trimmed at its source's condition and linearized by
flightsim.analysis.linearize on the source's states, inputs and outputs, reproduces the source's
A, B, C, D within 1 % (the only departure, the AFTI's D[a_y, delta_a], is a print
inconsistency the test shows). The converter is checked against the simulator itself: its
forward model equals flightsim.analysis.linearize's exact Jacobian for a synthetic aircraft, and it
inverts its forward model exactly.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from flightsim.analysis.aircraft_writer import apply_identification, dumps_aircraft
from flightsim.analysis.flight_condition import FlightCondition
from flightsim.analysis.forward_model import linear_model
from flightsim.analysis.identify import identify, nondimensional
from flightsim.analysis.linear_source import (
    FlightPoint,
    IdentificationError,
    LinearSource,
    MassGeometry,
    source_from_plant,
)
from flightsim.analysis.linearize import linearize
from flightsim.analysis.trim import trim
from flightsim.analysis.trim_constants import level_trim_constants, local_longitudinal_terms
from flightsim.cli.main import main as cli_main
from flightsim.core.model import aircraft_dir, aircraft_from_dict, load_aircraft
from flightsim.daveml.parse import load_daveml

DATA = Path(__file__).parent / "data"
PLANTS_DIR = Path(__file__).parents[1] / "autopilots" / "data" / "plants"
NESC = aircraft_dir() / "nesc"
AFTI_MAP = {"delta_a": "aileron", "delta_r": "rudder"}
HARV_INPUTS = ["differential_tail", "aileron", "rudder", "roll_tv", "yaw_tv"]
HARV_MAP = dict(zip(["delta_DT", "delta_A", "delta_R", "delta_RTV", "delta_YTV"], HARV_INPUTS,
                    strict=True))
LAT = ["phi", "beta", "p", "r"]
ALL_STATES = ["phi", "beta", "p", "r", "V", "alpha", "q", "theta"]


# ----------------------------------------------------------------------------- synthetic
def _synthetic_terms() -> dict:
    """A full set of stability-axis terms, rates of alpha and beta included (F-16-like sizes)."""
    return {
        "CY": {"beta": -1.1, "p_hat": 0.2, "r_hat": 0.5, "ail": 0.03, "rud": 0.15, "betadot_hat": 0.1},
        "Cl": {"beta": -0.09, "p_hat": -0.4, "r_hat": 0.1, "ail": -0.07, "rud": 0.01,
               "betadot_hat": 0.02},
        "Cn": {"beta": 0.15, "p_hat": -0.05, "r_hat": -0.3, "ail": -0.004, "rud": -0.07,
               "betadot_hat": -0.1},
        "CL": {"alpha": 4.0, "q_hat": 5.0, "mach": 0.03, "el": 0.6, "alphadot_hat": 1.5},
        "CD": {"alpha": 0.3, "q_hat": 0.1, "mach": 0.005, "el": 0.02, "alphadot_hat": 0.05},
        "Cm": {"alpha": -0.6, "q_hat": -6.0, "mach": -0.01, "el": -1.1, "alphadot_hat": -2.0},
    }


def _split(terms: dict) -> tuple[dict, dict]:
    steady = {c: {v: x for v, x in d.items() if not v.endswith("dot_hat")} for c, d in terms.items()}
    given = {c: {v: x for v, x in d.items() if v.endswith("dot_hat")} for c, d in terms.items()}
    return steady, {c: d for c, d in given.items() if d}


def _q(v, unit="1"):
    return {"value": v, "unit": unit, "source": "assumed: synthetic test aircraft"}


def _synthetic_aircraft(terms: dict):
    """An aircraft file holding ``terms`` (plus constants), linear drag, one engine."""
    def unit(v):
        return "1/rad" if v in ("beta", "alpha", "ail", "rud", "el") else "1"

    aero = {c: {v: _q(x, unit(v)) for v, x in d.items()} for c, d in terms.items()}
    aero["CL"]["const"] = _q(0.1)
    aero["CD"]["const"] = _q(0.02)
    aero["Cm"]["const"] = _q(0.0)
    data = {
        "format": "flightsim-aircraft-1", "name": "synthetic",
        "mass": {"mass": _q(637.16, "slug"), "Ixx": _q(9496.0, "slug*ft^2"),
                 "Iyy": _q(55814.0, "slug*ft^2"), "Izz": _q(63100.0, "slug*ft^2"),
                 "Ixz": _q(982.0, "slug*ft^2")},
        "geometry": {"S": _q(300.0, "ft^2"), "b": _q(30.0, "ft"), "cbar": _q(11.32, "ft")},
        "controls": {n: {"kind": "surface", "min": _q(-30.0, "deg"), "max": _q(30.0, "deg")}
                     for n in ("ail", "rud", "el")} | {
            "thr": {"kind": "throttle", "min": _q(0.0), "max": _q(1.0)}},
        "aero": {"axes": "stability", **aero},
        "engines": [{"name": "e", "throttle": "thr", "thrust_per_throttle": _q(30000.0, "lbf"),
                     "density_exponent": _q(0.8)}],
    }
    text = dumps_aircraft(data, header="synthetic")
    return aircraft_from_dict(tomllib.loads(text)), data


@pytest.fixture(scope="module")
def synthetic():
    return _synthetic_aircraft(_synthetic_terms())


def _point_and_mass():
    pt = FlightPoint.at(20000.0, mach=0.9, alpha=math.radians(4.0), gamma=math.radians(2.0),
                        thrust=6000.0)
    mg = MassGeometry(637.16, 9496.0, 55814.0, 63100.0, 982.0, 300.0, 30.0, 11.32)
    return pt, mg


@pytest.mark.parametrize("axes", ["stability", "body"])
@pytest.mark.parametrize("moments", ["primed", "unprimed"])
@pytest.mark.parametrize("side_force_from", ["dynamics", "ay"])
def test_converter_inverts_its_forward_model_exactly(axes, moments, side_force_from):
    steady, given = _split(_synthetic_terms())
    pt, mg = _point_and_mass()
    inputs = ["ail", "rud", "el"]
    outs = ALL_STATES + ["ay"]
    A, B, C, D = linear_model(steady, pt, mg, ALL_STATES, inputs, outs, axes=axes, moments=moments,
                              given=given)
    src = LinearSource(A, B, C, D, ALL_STATES, inputs, outs, axes=axes, moments=moments)
    ident = identify(src, pt, mg, given=given, side_force_from=side_force_from)
    for c, d in steady.items():
        for v, x in d.items():
            assert ident.terms[c][v] == pytest.approx(x, rel=1e-12, abs=1e-14), (c, v)
    assert set(ident.terms) == set(steady)
    # every other control column is identified as zero (CY per elevator, CL per aileron, ...)
    extra = [(c, v) for c in ident.terms for v in ident.terms[c] if v not in steady[c]]
    assert extra and all(ident.terms[c][v] == pytest.approx(0.0, abs=1e-14) for c, v in extra)
    # every entry the converter did not fit is reproduced too
    assert max(ch.relative_error for ch in ident.checks) < 1e-12


def test_forward_model_is_the_simulators_exact_linearization(synthetic):
    """The converter's kinematics and normalizations are those of flightsim's equations:
    its forward model equals flightsim.analysis.linearize's complex-step Jacobian, in a climb, in
    both axes, with alpha-dot and beta-dot terms (so identify() inverts the simulator)."""
    ac, _ = synthetic
    steady, given = _split(_synthetic_terms())
    mg = MassGeometry.from_aircraft(ac)
    inputs = ["ail", "rud", "el"]
    for gamma_deg in (0.0, 3.0):
        tp = trim(ac, FlightCondition(mach=0.8, altitude_ft=20000.0, gamma_deg=gamma_deg))
        pt = FlightPoint.from_trim(tp)
        assert pt.thrust > 0
        for axes in ("stability", "body"):
            lm = linearize(tp, states=ALL_STATES, inputs=inputs, outputs=ALL_STATES + ["ay"], axes=axes)
            ours = linear_model(steady, pt, mg, ALL_STATES, inputs, ALL_STATES + ["ay"], axes=axes,
                                given=given)
            for sim, mine in zip((lm.A, lm.B, lm.C, lm.D), ours, strict=True):
                np.testing.assert_allclose(mine, sim, rtol=1e-10, atol=1e-12 * np.abs(sim).max())


def test_simulator_round_trip_identifies_the_file_terms(synthetic):
    """identify() on flightsim.analysis.linearize's model of an aircraft gives back the file's terms."""
    ac, _ = synthetic
    steady, given = _split(_synthetic_terms())
    tp = trim(ac, FlightCondition(mach=0.8, altitude_ft=20000.0, gamma_deg=3.0))
    lm = linearize(tp, states=ALL_STATES, inputs=["ail", "rud", "el"], outputs=["p", "ay"],
                   axes="body")
    src = LinearSource(lm.A, lm.B, lm.C, lm.D, ALL_STATES, ["ail", "rud", "el"], ["p", "ay"],
                       axes="body")
    ident = identify(src, FlightPoint.from_trim(tp), MassGeometry.from_aircraft(ac), given=given)
    for c, d in steady.items():
        for v, x in d.items():
            assert ident.terms[c][v] == pytest.approx(x, rel=1e-9, abs=1e-12), (c, v)


def test_nondimensional_formulas_by_hand():
    """Layer 2 against the textbook formulas (Ixz = 0 and alpha0 = 0: stability axes are the body
    axes and primed = unprimed)."""
    pt = FlightPoint(V=800.0, rho=0.001, a_sound=1000.0, alpha=0.0, thrust=5000.0)
    mg = MassGeometry(600.0, 10000.0, 50000.0, 60000.0, 0.0, 300.0, 30.0, 10.0)
    qS = 0.5 * 0.001 * 800.0**2 * 300.0
    dim = {"Y_beta": -100.0, "L_p": -2.0, "N'_r": -0.4, "M_q": -1.5, "Z_alpha": -900.0, "L_da": 5.0}
    t = nondimensional(dim, pt, mg, controls=["da"])
    assert t["CY"]["beta"] == pytest.approx(-100.0 * 600.0 / qS)
    assert t["Cl"]["p_hat"] == pytest.approx(-2.0 * 10000.0 / (qS * 30.0 * 30.0 / 1600.0))
    assert t["Cn"]["r_hat"] == pytest.approx(-0.4 * 60000.0 / (qS * 30.0 * 30.0 / 1600.0))
    assert t["Cm"]["q_hat"] == pytest.approx(-1.5 * 50000.0 / (qS * 10.0 * 10.0 / 1600.0))
    assert t["CL"]["alpha"] == pytest.approx(900.0 * 600.0 / qS)
    assert t["Cl"]["da"] == pytest.approx(5.0 * 10000.0 / (qS * 30.0))


def test_primed_and_unprimed_dimensional_inputs_agree():
    """McRuer's primed derivatives L' = (L + Ixz/Ixx N) / (1 - Ixz^2/(Ixx Izz)) convert to the
    same coefficients as the unprimed ones they come from."""
    pt, mg = _point_and_mass()
    J2 = mg.lateral_inertia("body", pt.alpha)
    ixx, izz, ixz = J2[0, 0], J2[1, 1], -J2[0, 1]
    L, N = -40.0, 3.0
    den = 1.0 - ixz**2 / (ixx * izz)
    Lp, Np = (L + ixz / ixx * N) / den, (N + ixz / izz * L) / den
    a = nondimensional({"L_beta": L, "N_beta": N}, pt, mg, axes="body")
    b = nondimensional({"L'_beta": Lp, "N'_beta": Np}, pt, mg, axes="body")
    for c in ("Cl", "Cn"):
        assert b[c]["beta"] == pytest.approx(a[c]["beta"], rel=1e-12)


@pytest.mark.parametrize("sensor", [(3.0, -0.5), (-2.0, 1.0)])
def test_offset_accelerometer(sensor):
    """a_y measured ahead of and above the CG: an x r_dot - z p_dot term; the converter removes it."""
    steady, given = _split(_synthetic_terms())
    lat = {c: steady[c] for c in ("CY", "Cl", "Cn")}
    pt, mg = _point_and_mass()
    A, B, C, D = linear_model(lat, pt, mg, LAT, ["ail", "rud"], ["p", "ay"], ay_sensor=sensor)
    A0, B0, C0, D0 = linear_model(lat, pt, mg, LAT, ["ail", "rud"], ["p", "ay"])
    assert not np.allclose(C, C0)
    src = LinearSource(A, B, C, D, LAT, ["ail", "rud"], ["p", "ay"])
    ident = identify(src, pt, mg, side_force_from="ay", ay_sensor=sensor)
    for c, d in lat.items():
        for v, x in d.items():
            assert ident.terms[c][v] == pytest.approx(x, rel=1e-10), (c, v)


# ----------------------------------------------------------------------------- bad input
def test_bad_input_raises_typed_errors():
    pt, mg = _point_and_mass()
    z = np.zeros
    with pytest.raises(IdentificationError, match="state 'u' is not supported"):
        LinearSource(z((2, 2)), z((2, 1)), z((0, 2)), z((0, 1)), ["u", "alpha"], ["el"], [])
    with pytest.raises(IdentificationError, match="A must be 2x2"):
        LinearSource(z((3, 3)), z((3, 1)), z((0, 3)), z((0, 1)), ["p", "r"], ["ail"], [])
    with pytest.raises(IdentificationError, match="axes 'wind'"):
        LinearSource(z((2, 2)), z((2, 1)), z((0, 2)), z((0, 1)), ["p", "r"], ["ail"], [], axes="wind")
    coupled = np.eye(2)
    coupled[0, 1] = 0.1
    with pytest.raises(IdentificationError, match="couples the lateral and longitudinal"):
        identify(LinearSource(coupled, z((2, 1)), z((0, 2)), z((0, 1)), ["beta", "alpha"], ["el"], []),
                 pt, mg)
    with pytest.raises(IdentificationError, match="give both p and r"):
        identify(LinearSource(z((2, 2)), z((2, 1)), z((0, 2)), z((0, 1)), ["beta", "p"], ["ail"], []),
                 pt, mg)
    nothrust = FlightPoint.at(20000.0, mach=0.9)
    with pytest.raises(IdentificationError, match="trim thrust"):
        identify(LinearSource(z((2, 2)), z((2, 1)), z((0, 2)), z((0, 1)), ["alpha", "q"], ["el"], []),
                 nothrust, mg)
    with pytest.raises(IdentificationError, match="betadot_hat derivatives need the beta state"):
        identify(LinearSource(z((2, 2)), z((2, 1)), z((0, 2)), z((0, 1)), ["p", "r"], ["ail"], []),
                 pt, mg, given={"Cl": {"betadot_hat": 0.1}})
    with pytest.raises(IdentificationError, match="only betadot_hat and alphadot_hat"):
        identify(LinearSource(z((2, 2)), z((2, 1)), z((0, 2)), z((0, 1)), ["p", "r"], ["ail"], []),
                 pt, mg, given={"Cl": {"beta": 0.1}})
    with pytest.raises(IdentificationError, match="mass must be positive"):
        MassGeometry(0.0, 1.0, 1.0, 1.0, 0.0, 1.0, 1.0, 1.0)
    with pytest.raises(IdentificationError, match="Ixz"):
        MassGeometry(1.0, 1.0, 1.0, 1.0, 2.0, 1.0, 1.0, 1.0)
    with pytest.raises(IdentificationError, match="exactly one of mach, speed_ft_s"):
        FlightPoint.at(0.0)
    with pytest.raises(IdentificationError, match="control_map names unknown inputs"):
        source_from_plant(PLANTS_DIR / "afti_f16_hess.toml", control_map={"delta_x": "aileron"})
    assert issubclass(IdentificationError, ValueError)


def test_dumps_aircraft_reads_back_and_quotes_keys():
    data = {"format": "flightsim-aircraft-1", "name": "x", "reference": {
        "a b": {"value": 1.5, "unit": "1", "source": 'say "hi"'},
        "v": {"value": [1.0, 2.0], "unit": "ft", "source": "s"}}}
    text = dumps_aircraft(data, header="line one\nline two")
    assert text.startswith("# line one\n# line two\n")
    assert tomllib.loads(text) == data


# ----------------------------------------------------------------------------- AFTI F-16
@pytest.fixture(scope="module")
def afti():
    ac = load_aircraft("afti_f16")
    tp = trim(ac, FlightCondition(mach=0.9, altitude_ft=20000.0))
    src = source_from_plant(PLANTS_DIR / "afti_f16_hess.toml", axes="stability", control_map=AFTI_MAP)
    lm = linearize(tp, states=LAT, inputs=["aileron", "rudder"], outputs=["p", "ay"], axes="stability")
    return ac, tp, src, lm


def _relative(model: np.ndarray, source: np.ndarray) -> np.ndarray:
    """Entry-wise relative difference; where the source prints 0 the model must be 0 too."""
    out = np.where(source != 0, np.abs(model - source) / np.where(source != 0, np.abs(source), 1.0),
                   np.abs(model) * 1e12)
    return out


def test_afti_trims_level_at_hess_condition(afti):
    ac, tp, _, _ = afti
    ref = ac.reference
    assert tp.flight["V"] == pytest.approx(933.2366, abs=1e-3)  # Mach 0.9 in US76 at 20,000 ft
    assert tp.output("qbar") == pytest.approx(551.847, abs=1e-3)
    assert tp.flight["gamma"] == pytest.approx(0.0, abs=1e-12)
    # the trim the file records (from the DAVE-ML longitudinal model): alpha 0.637 deg,
    # elevator -2.16 deg, throttle 0.269
    assert math.degrees(tp.flight["alpha"]) == pytest.approx(ref["alpha"].raw, abs=1e-6)
    assert math.degrees(tp.controls["elevator"]) == pytest.approx(ref["elevator"].raw, abs=1e-6)
    assert tp.controls["throttle"] == pytest.approx(ref["throttle"].raw, abs=1e-8)
    assert 0.6 < math.degrees(tp.flight["alpha"]) < 0.7
    assert abs(tp.controls["aileron"]) < 1e-12 and abs(tp.controls["rudder"]) < 1e-12


def test_afti_reproduces_eq17_and_eq18(afti):
    """A and B within 1 % entry by entry (printed zeros exactly), C within 1 %; D too except
    D[a_y, delta_a] (next test)."""
    _, _, src, lm = afti
    A, B, C, D = src.to_source_units(lm.A, lm.B, lm.C, lm.D)
    sA, sB, sC, sD = src.to_source_units(src.A, src.B, src.C, src.D)
    np.testing.assert_allclose(sA, [[0, 0, 1, 0], [0.0345, -0.3436, 0.0326, -0.9976],
                                    [0, -55.256, -2.80, 0.1457], [0, 7.237, -0.0232, -0.3625]])
    assert _relative(A, sA).max() < 0.01
    assert _relative(B, sB).max() < 0.01
    assert _relative(C, sC).max() < 0.01
    assert _relative(D[:, 1], sD[:, 1]).max() < 0.01
    assert D[0, 0] == 0.0
    # what differs at all is kinematics and four-digit rounding: phi_dot = p / cos(alpha0),
    # beta_dot = ... + g cos(theta0) / V phi, and the r column of a_y (Y_r / V = 0.0024 +- 0.00005)
    assert A[0, 2] == pytest.approx(1.0 / math.cos(lm.trim.flight["alpha"]), rel=1e-12)
    assert A[1, 0] == pytest.approx(32.174049 * math.cos(lm.trim.flight["theta"]) / 933.23656, rel=1e-6)
    assert np.abs(B - sB).max() < 1e-9


def test_afti_ay_aileron_feedthrough_is_the_dynamics_not_the_print(afti):
    """Hess prints D[a_y, delta_a] = -0.0227 ft/s^2/deg, but a CG accelerometer reads the side
    force the beta row holds: D = V B[beta, delta_a] pi/180 = -0.00228, ten times smaller. The
    rudder column obeys that relation to four digits (0.6075), so the aileron entry is the
    inconsistent one; the aircraft follows its dynamics (B)."""
    _, tp, src, lm = afti
    _, _, _, D = src.to_source_units(lm.A, lm.B, lm.C, lm.D)
    V = tp.flight["V"]
    assert D[1, 0] == pytest.approx(V * -0.00014 * math.pi / 180.0, rel=1e-6)
    assert D[1, 1] == pytest.approx(0.6075, rel=2e-4)
    assert V * 0.0373 * math.pi / 180.0 == pytest.approx(0.6075, rel=2e-4)
    assert -0.0227 / D[1, 0] == pytest.approx(9.96, abs=0.01)


def test_afti_lateral_modes_match_hess(afti):
    """Hess's eq 19 denominator (2.697)(0.0272)[0.131, 2.987], to its printed digits."""
    _, _, src, lm = afti
    ev = np.linalg.eigvals(lm.A)
    real = np.sort(ev[np.abs(ev.imag) < 1e-9].real)
    dr = ev[ev.imag > 1e-9][0]
    assert real == pytest.approx([-2.697, -0.0272], abs=6e-4)
    assert abs(dr) == pytest.approx(2.987, abs=5e-4)
    assert -dr.real / abs(dr) == pytest.approx(0.131, abs=5e-4)
    # beside eq 17's own eigenvalues: within 1e-3 (the spiral root moves 7e-4 with
    # A[beta, phi] = g cos(theta0) / V = 0.034474 against the printed 0.0345)
    np.testing.assert_allclose(np.sort_complex(ev), np.sort_complex(np.linalg.eigvals(src.A)),
                               rtol=1e-3)
    names = {m.name for m in lm.modes()}
    assert names == {"Dutch roll", "roll", "spiral"}


def test_afti_file_holds_what_the_converter_gives(afti):
    """The shipped derivatives are identify()'s output at the file's trim (10 digits)."""
    ac, tp, src, _ = afti
    ident = identify(src, FlightPoint.from_trim(tp), MassGeometry.from_aircraft(ac))
    for c, d in ident.terms.items():
        for v, x in d.items():
            assert ac.terms[c][v] == pytest.approx(x, rel=1e-9, abs=1e-15), (c, v)
    assert set(ac.terms["CY"]) == set(ident.terms["CY"])


def test_afti_longitudinal_terms_are_nasas_f16_at_the_trim(afti):
    """CL and Cm linear terms and the drag polar: NASA's F-16 DAVE-ML aero, linearized at the
    file's own trim, about the 25 % MAC CG (Cm + 0.1 CZ)."""
    ac, tp, _, _ = afti
    model = load_daveml(NESC / "F16_aero.dml")
    f = model.evaluator([s.name for s in model.inputs],
                        ["aeroBodyForceCoefficient_X", "aeroBodyForceCoefficient_Z",
                         "aeroBodyMomentCoefficient_Pitch"])
    V = tp.flight["V"]

    def coef(a, e, q):
        return f([V, math.degrees(a), 0.0, 0.0, q, 0.0, math.degrees(e), 0.0, 0.0])

    a, e = tp.flight["alpha"], tp.controls["elevator"]
    t = local_longitudinal_terms(coef, V=V, cbar=ac.cbar, alpha=a, elevator=e, cg_shift=0.1,
                                 polar_alphas=[a + math.radians(d) for d in np.linspace(-2, 2, 9)])
    for c in ("CL", "Cm"):
        for v in ("const", "alpha", "q_hat", "elevator"):
            assert ac.terms[c][v] == pytest.approx(t[c][v], rel=1e-6, abs=1e-9), (c, v)
    assert ac.polar == pytest.approx(t["polar"], rel=1e-6)
    # and the DAVE-ML pitching moment is balanced at that trim
    assert t["Cm_point"] == pytest.approx(0.0, abs=1e-9)


def test_afti_regeneration_command_is_idempotent(tmp_path, capsys):
    out = tmp_path / "afti.toml"
    rc = cli_main(["identify", str(PLANTS_DIR / "afti_f16_hess.toml"),
                   "--aircraft", str(aircraft_dir() / "afti_f16.toml"),
                   "--mach", "0.9", "--altitude-ft", "20000", "--axes", "stability", "--moments",
                   "primed", "--map", "delta_a=aileron,delta_r=rudder", "--default-unit", "deg",
                   "--out", str(out)])
    assert rc == 0
    assert out.read_text() == (aircraft_dir() / "afti_f16.toml").read_text()
    text = capsys.readouterr().out
    assert "D[ay, aileron]" in text and "differs" in text


def test_identify_command_bad_input_exits_2(capsys):
    rc = cli_main(["identify", str(PLANTS_DIR / "afti_f16_hess.toml"), "--aircraft", "afti_f16",
                   "--mach", "0.9",
               "--altitude-ft", "20000", "--map", "delta_q=aileron"])
    assert rc == 2
    err = capsys.readouterr().err
    assert err.startswith("flightsim identify:") and "delta_q" in err and "Traceback" not in err


# ----------------------------------------------------------------------------- HARV
@pytest.fixture(scope="module")
def harv():
    ac = load_aircraft("harv")
    tp = trim(ac, FlightCondition(mach=0.5, altitude_ft=20000.0))
    src = source_from_plant(PLANTS_DIR / "harv_hess.toml", axes="body", control_map=HARV_MAP)
    lm = linearize(tp, states=["beta", "p", "r"], inputs=HARV_INPUTS, outputs=["beta", "p"],
                   axes="body")
    return ac, tp, src, lm


def test_harv_trims_at_the_alpha_of_hess_listing(harv):
    """A[beta, p] = sin(alpha0) = 0.09036: the file's lift constant puts the level trim there,
    its pitching-moment constant makes the trim elevator zero."""
    ac, tp, src, _ = harv
    assert math.sin(tp.flight["alpha"]) == pytest.approx(0.09036, rel=1e-9)
    assert math.degrees(tp.flight["alpha"]) == pytest.approx(5.1843, abs=1e-4)
    assert tp.controls["elevator"] == pytest.approx(0.0, abs=1e-12)
    assert tp.controls["throttle"] == pytest.approx(ac.reference["throttle"].raw, rel=1e-9)
    assert tp.output("thrust") == pytest.approx(3952.6, abs=0.1)
    for n in HARV_INPUTS:
        assert abs(tp.controls[n]) < 1e-12
    c = level_trim_constants(ac, FlightPoint.at(20000.0, mach=0.5, alpha=tp.flight["alpha"]))
    assert c["CL_const"] == pytest.approx(ac.terms["CL"]["const"], rel=1e-9)
    assert c["Cm_const"] == pytest.approx(ac.terms["Cm"]["const"], rel=1e-9)
    assert c["thrust"] == pytest.approx(tp.output("thrust"), rel=1e-9)


def test_harv_reproduces_the_listing(harv):
    """A and B of the five-effector model: reproduced to round-off (no kinematic state here)."""
    _, _, src, lm = harv
    np.testing.assert_allclose(src.A[0], [-0.1354, 0.09036, -0.9949])
    assert _relative(lm.A, src.A).max() < 1e-8
    assert _relative(lm.B, src.B).max() < 1e-8
    assert lm.B[0, 3] == 0.0  # roll vectoring: no side force
    np.testing.assert_array_equal(lm.C, src.C)
    np.testing.assert_array_equal(lm.D, src.D)


def test_harv_modes_match_hess_denominator(harv):
    """Pden = s^3 + 1.7321 s^2 + 3.6258 s + 3.5385 = (s + 1.188)(s^2 + 0.5444 s + 2.979)."""
    _, _, _, lm = harv
    np.testing.assert_allclose(np.poly(lm.A)[1:], [1.7321, 3.6258, 3.5385], rtol=1e-4)
    ev = np.linalg.eigvals(lm.A)
    assert ev[np.abs(ev.imag) < 1e-9].real == pytest.approx([-1.188], abs=5e-4)
    dr = ev[ev.imag > 0][0]
    assert abs(dr) ** 2 == pytest.approx(2.979, abs=5e-4)
    assert -2 * dr.real == pytest.approx(0.5444, abs=5e-5)


def test_harv_file_holds_what_the_converter_gives(harv):
    ac, tp, src, _ = harv
    ident = identify(src, FlightPoint.from_trim(tp), MassGeometry.from_aircraft(ac))
    for c, d in ident.terms.items():
        for v, x in d.items():
            assert ac.terms[c][v] == pytest.approx(x, rel=1e-9, abs=1e-15), (c, v)
    # the five effectors are the first five inputs, in Hess's order (K maps on unchanged)
    assert ac.control_names[:5] == HARV_INPUTS


def test_apply_identification_refuses_a_missing_control(harv):
    ac, tp, src, _ = harv
    ident = identify(src, FlightPoint.from_trim(tp), MassGeometry.from_aircraft(ac))
    data = tomllib.loads((aircraft_dir() / "harv.toml").read_text())
    del data["controls"]["yaw_tv"]
    with pytest.raises(IdentificationError, match="no control 'yaw_tv'"):
        apply_identification(data, ident)
