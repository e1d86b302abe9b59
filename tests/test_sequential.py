"""Sequential loop closure with actual compensators (Hess, seed 001: AFTI eqs 21-23, HARV).

Convention of the module: every loop is u = G (r - y).  ERRATA.md (Hess) explains
the two departures from the print tested here: the AFTI G1 of eq 21 enters with
the opposite sign, and the HARV compensator 223.9(s+1.5)(s+2)/(s(s+50)) closes
the beta loop (first), 0.254(s+1)/s the p loop.
"""

from __future__ import annotations

import json
from pathlib import Path

import control as ct
import numpy as np
import pytest
from flightsim.autopilots import coupling as cp
from flightsim.autopilots import pseudo_controls as pseudo
from flightsim.autopilots import sequential as sq
from flightsim.autopilots.plant import load_plant

DATA = Path(__file__).parent / "data"
PLANTS_DIR = Path(__file__).parents[1] / "autopilots" / "data" / "plants"
P_, AY, DA, DR = "p_deg_s", "a_y_ft_s2", "delta_a_deg", "delta_r_deg"

# eq 21 printed: G1 = 0.074 (3)(0.1)^2 / ((0)^2 (0.2)); ERRATA: use the opposite sign
G1_PRINTED = ct.tf(0.074 * np.polymul([1, 3], [1, 0.2, 0.01]), [1, 0.2, 0, 0])
G1 = -G1_PRINTED
# eq 23: G2 = -1.42 [0.15, 3] / ((0)(50))
G2 = ct.tf(-1.42 * np.array([1, 2 * 0.15 * 3, 9]), [1, 50, 0])
# HARV compensators (ERRATA: the first is the beta loop, the second the p loop)
G_BETA = ct.tf(223.9 * np.polymul([1, 1.5], [1, 2]), [1, 50, 0])
G_P = ct.tf([0.254, 0.254], [1, 0])


@pytest.fixture(scope="module")
def afti():
    return load_plant(PLANTS_DIR / "afti_f16_hess.toml")


@pytest.fixture(scope="module")
def afti_design(afti):
    return sq.sequential_loop_closure(afti, [(P_, DA, G1), (AY, DR, G2)])


@pytest.fixture(scope="module")
def harv():
    return load_plant(PLANTS_DIR / "harv_hess.toml")


@pytest.fixture(scope="module")
def harv_design(harv):
    K = pseudo.parse_pseudo_control(PLANTS_DIR / "harv_hess.toml", 5)
    return sq.sequential_loop_closure(harv, [("beta", "v1", G_BETA), ("p", "v2", G_P)],
                                      pseudo_control=K)


def _match(roots, expected, rel):
    """Each expected root matches one computed root within ``rel`` relative."""
    left = list(roots)
    for e in expected:
        j = int(np.argmin([abs(r - e) for r in left]))
        assert abs(left[j] - e) <= rel * abs(e), (e, roots)
        left.pop(j)
    return np.array(left)


def _quad(zeta, w):
    re, im = -zeta * w, w * np.sqrt(1 - zeta**2)
    return [complex(re, im), complex(re, -im)]


def test_afti_eq22_with_actual_G1(afti_design):
    loop1, loop2 = afti_design.loops
    # Hess (seed 001) after eq 21 prints a 5 rad/s crossover; ERRATA (Hess, eq 21/22): with G1 of
    # the opposite sign the p loop crosses over "near 4 rad/s, not the 5 rad/s the text states".
    # The reference, at its precision:
    assert loop1.crossover_rad_s == pytest.approx(4.0, abs=0.5)
    # the source prints no phase margin for this loop
    # regression value (our own output on 2026-12-23), not a reference
    assert loop1.crossover_rad_s == pytest.approx(3.97, abs=0.01)
    # regression value (our own output on 2026-12-23), not a reference
    assert loop1.phase_margin_deg == pytest.approx(90.2, abs=0.1)
    eff = loop2.plant
    # eq 22: 0.6075 (15.71)(4.883)(-6.11)(1.147) / ([0.962, 3.385][0.131, 2.943]);
    # ERRATA: "4.833" is 4.883.  Roots to 3e-3 (Hess's model reproduces its own roots
    # only to ~2e-4, and the printed omegas carry that), gain at printed precision.
    assert eff.gain == pytest.approx(0.6075, abs=5e-5)
    rest_z = _match(eff.zeros, [-15.71, -4.883, 6.11, -1.147], rel=3e-3)
    rest_p = _match(eff.poles, _quad(0.962, 3.385) + _quad(0.131, 2.943), rel=3e-3)
    # eq 22 omits what is left: a pole-zero dipole near 0.1 rad/s, far below the 1 rad/s
    # crossover of this loop (the zero at s = 0 of P and G1's second integrator cancel).
    assert rest_z.size == 2 and rest_p.size == 2
    assert np.all(np.abs(rest_z) < 0.11) and np.all(np.abs(rest_p) < 0.11)
    assert np.max(np.abs(np.sort_complex(rest_z) - np.sort_complex(rest_p))) < 0.015


def test_afti_printed_G1_sign_is_unstable(afti):
    # With G1 as printed the p loop is a positive-feedback loop: the effective plant of
    # the a_y loop inherits its unstable closed-loop pole and eq 22 is not reproduced.
    eff = sq.effective_plant_closed(afti, AY, DR, [(P_, DA, G1_PRINTED)])
    assert any(cp.is_rhp(p) for p in eff.poles)
    assert min(abs(z - 6.11) for z in eff.zeros) > 0.5


def test_mcruer_rule_matches_state_space_interconnection(afti, harv):
    K = pseudo.parse_pseudo_control(PLANTS_DIR / "harv_hess.toml", 5)
    cases = [(afti, AY, DR, [(P_, DA, G1)]), (afti, P_, DR, [(AY, DA, G2)]),
             (K.apply(harv), "p", "v2", [("beta", "v1", G_BETA)])]
    for g, y, u, closed in cases:
        mc = sq.effective_plant_closed(g, y, u, closed)
        ss = sq.effective_plant_closed_ss(g, y, u, closed)
        for s in (0.2j, 1.0 + 1.0j, 7j):
            assert mc(s) == pytest.approx(complex(ss(s)), rel=1e-7)
        assert np.sort_complex(mc.poles) == pytest.approx(np.sort_complex(ss.poles()),
                                                          rel=1e-5, abs=1e-8)


def test_afti_closed_loop(afti_design):
    loop2 = afti_design.loops[1]
    # Hess (seed 001) before eq 23: the maximum practical crossover is "approximately 1 rad/sec"
    # because of the NMP zero at 6.11; the reference at its precision (one significant figure):
    assert loop2.crossover_rad_s == pytest.approx(1.0, abs=0.5)
    # regression value (our own output on 2026-12-23), not a reference
    assert loop2.crossover_rad_s == pytest.approx(1.14, abs=0.01)
    assert loop2.phase_margin_deg > 45
    assert afti_design.stable
    # One closed-loop eigenvalue sits at s = 0: the bank angle, phi = integral of p, that
    # a roll-rate SCAS leaves free (G1's second integrator cancels the plant's
    # transmission zero at the origin).  It does not show in p or a_y.
    marg = afti_design.marginal_modes()
    assert marg.size == 1 and abs(marg[0]) < 1e-9
    assert afti_design.hidden_modes() == pytest.approx(marg, abs=1e-9)
    others = [p for p in afti_design.closed_loop_poles() if abs(p) > 1e-9]
    assert max(p.real for p in others) < -0.05
    assert not afti_design.internally_stable
    # a_y command: unit steady state, no steady p (integral action in G2); the p command
    # has no steady state (phi ramps), so check it with Fig. 2's unit doublet instead.
    cl = afti_design.closed_loop()
    io = ct.minreal(ct.ss(cl.A, cl.B, cl.C[:2, :], cl.D[:2, :]), verbose=False)
    assert io.nstates == cl.nstates - 1
    np.testing.assert_allclose(ct.dcgain(io)[:, 1], [0.0, 1.0], atol=1e-9)
    t = np.linspace(0.0, 30.0, 3001)
    r = np.zeros((2, t.size))
    r[0, (t >= 1) & (t < 3)] = 1.0
    r[0, (t >= 3) & (t < 5)] = -1.0
    y = ct.forced_response(cl, t, r).outputs
    assert y[0, 290] > 0.85 and y[0, 490] < -0.75
    assert abs(y[0, -1]) < 1e-3 and abs(y[1, -1]) < 1e-3
    assert np.max(np.abs(y[1])) < 1.0  # ft/s^2 of side acceleration per deg/s of roll rate


def test_harv_closed_loop(harv_design):
    assert harv_design.internally_stable and harv_design.stable
    poles = harv_design.closed_loop_poles()
    assert poles.size == 3 + 3
    assert max(poles.real) == pytest.approx(-0.848, abs=1e-3)
    beta_loop, p_loop = harv_design.loops
    # Hess (seed 001) prints neither the HARV beta loop's crossover nor its margin
    # regression value (our own output on 2026-12-23), not a reference
    assert beta_loop.crossover_rad_s == pytest.approx(5.71, abs=0.01)
    # regression value (our own output on 2026-12-23), not a reference
    assert beta_loop.phase_margin_deg == pytest.approx(59.8, abs=0.1)
    assert p_loop.phase_margin_deg > 45
    cl = harv_design.closed_loop()
    np.testing.assert_allclose(ct.dcgain(cl)[:2, :], np.eye(2), atol=1e-6)
    # with the beta loop closed, the p loop's plant approaches the tight-closure
    # effective plant 18.95 (50.44)/((57.36)(1.327)) where |G_beta P_beta| >> 1
    s = 0.02j
    assert p_loop.plant(s) == pytest.approx(p_loop.plant_tight(s), rel=0.02)
    # and far above the beta crossover it tends to the open-loop element PE22 = 18.32 (...)
    assert p_loop.plant.gain == pytest.approx(18.3166, abs=1e-4)
    assert p_loop.plant_tight.gain == pytest.approx(18.9514, abs=1e-4)


def test_controller_and_closed_loop_against_interconnect(harv_design, harv):
    C = harv_design.controller()
    assert list(C.input_labels) == ["beta_cmd", "p_cmd", "beta", "p"]
    assert list(C.output_labels) == list(harv.inputs)
    K = harv_design.pseudo_control.K
    s = 0.5 + 2j
    Cs = C(s)
    gb, gp = complex(G_BETA(s)), complex(G_P(s))
    np.testing.assert_allclose(Cs[:, 0], K[:, 0] * gb, rtol=1e-9)
    np.testing.assert_allclose(Cs[:, 3], -K[:, 1] * gp, rtol=1e-9)
    ref = ct.interconnect([harv.sys, C], inplist=["beta_cmd", "p_cmd"],
                          outlist=["beta", "p"], inputs=["beta_cmd", "p_cmd"],
                          outputs=["beta", "p"])
    cl = harv_design.closed_loop()
    assert np.sort_complex(ref.poles()) == pytest.approx(
        np.sort_complex(harv_design.closed_loop_poles()), rel=1e-8)
    np.testing.assert_allclose(cl(s)[:2, :], ref(s), rtol=1e-9)


def test_design_without_pseudo_control_outputs_all_effectors(harv):
    d = sq.sequential_loop_closure(harv, [("beta", "delta_R", -G_P), ("p", "delta_A", G_P)])
    C = d.controller()
    assert list(C.output_labels) == list(harv.inputs)
    resp = C(1j)
    assert np.all(resp[[0, 3, 4], :] == 0)


def test_to_dict_and_summary(afti_design, harv_design):
    d = json.loads(json.dumps(afti_design.to_dict()))
    assert d["stable"] is True and d["internally_stable"] is False
    assert d["marginal_modes"] and abs(d["marginal_modes"][0][0]) < 1e-9
    assert d["loops"][1]["held"] == [[P_, DA]]
    # regression value (our own output on 2026-12-23), not a reference
    assert d["loops"][0]["margins"]["crossover_rad_s"] == pytest.approx(3.97, abs=0.01)
    text = afti_design.summary()
    assert "stable from commands to controlled outputs" in text
    h = json.loads(json.dumps(harv_design.to_dict()))
    assert h["pseudo_control"]["names"] == ["v1", "v2"]
    assert "internally stable" in harv_design.summary()


def test_bad_loops(afti):
    with pytest.raises(sq.SequentialError, match="unknown output"):
        sq.sequential_loop_closure(afti, [("q", DA, G1)])
    with pytest.raises(sq.SequentialError, match="distinct"):
        sq.sequential_loop_closure(afti, [(P_, DA, G1), (AY, DA, G2)])
    with pytest.raises(sq.SequentialError, match="improper"):
        sq.sequential_loop_closure(afti, [(P_, DA, ct.tf([1, 0, 0], [1, 1]))])
    with pytest.raises(sq.SequentialError, match="SISO"):
        sq.sequential_loop_closure(afti, [(P_, DA, ct.tf([[[1], [1]]], [[[1, 1], [1, 2]]]))])
    with pytest.raises(sq.SequentialError, match="no loops"):
        sq.sequential_loop_closure(afti, [])
    # numbers and (num, den) are accepted
    d = sq.sequential_loop_closure(afti, [(P_, DA, -0.1), (AY, DR, ([-1.0, -1.0], [1.0, 0.0]))])
    assert d.loops[0].loop.rational().gain == -0.1
