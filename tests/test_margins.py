"""Robustness margins (autopilots/margins.py and the disk, delay, mu modules it reports)
against closed forms, python-control and closures.

References
----------
* Seiler, Packard & Gahinet, "An Introduction to Disk Margins", IEEE Control Systems
  Magazine 40(5), 2020 (the definitions of MATLAB's ``diskmargin``): the disk
  D(alpha, sigma) = {(1 + (1-sigma)/2 d) / (1 - (1+sigma)/2 d) : |d| < alpha} and
  alpha_max = 1 / ||S + (sigma-1)/2||_inf.
* The closed forms below are derived here from those definitions (each test says how).
"""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest
from flightsim.autopilots import delay_margin as dl
from flightsim.autopilots import disk_margin as dk
from flightsim.autopilots import loop_frequency as lf
from flightsim.autopilots import margins as mg
from flightsim.autopilots import mu


def _disk_boundary(alpha, sigma, n=200001):
    d = alpha * np.exp(1j * np.linspace(-math.pi, math.pi, n))
    return (1 + (1 - sigma) / 2 * d) / (1 - (1 + sigma) / 2 * d)


@pytest.mark.parametrize("alpha,sigma", [(1.0, 0.0), (0.3, 0.0), (0.5, 0.7), (0.8, -0.6), (1.2, 0.4)])
def test_disk_gain_phase_matches_the_disk_itself(alpha, sigma):
    # the disk's real interval and its widest angle on the unit circle, from sampling its boundary
    f = _disk_boundary(alpha, sigma)
    lo, hi, pm = dk.disk_gain_phase(alpha, sigma)
    real = f[np.abs(f.imag) < 1e-9 * np.abs(f)].real
    assert lo == pytest.approx(real.min(), rel=1e-9)
    assert hi == pytest.approx(real.max(), rel=1e-9)
    on_circle = f[np.argsort(np.abs(np.abs(f) - 1.0))[:4]]
    assert pm == pytest.approx(np.degrees(np.max(np.abs(np.angle(on_circle)))), abs=1e-3)


def test_disk_gain_phase_balanced_closed_form():
    # sigma = 0: gain [(2-a)/(2+a), (2+a)/(2-a)], phase 2 atan(a/2); a = 1 gives [1/3, 3], 53.13 deg
    lo, hi, pm = dk.disk_gain_phase(1.0)
    assert (lo, hi) == pytest.approx((1 / 3, 3.0), rel=1e-12)
    assert pm == pytest.approx(math.degrees(2 * math.atan(0.5)), rel=1e-12)
    assert dk.disk_gain_phase(2.0) == (0.0, math.inf, pytest.approx(90.0))
    assert dk.disk_gain_phase(0.0) == (1.0, 1.0, 0.0)


@pytest.mark.parametrize("k", [0.3, 1.0, 7.0])
def test_integrator_loop(k):
    # L = k/s: S - 1/2 = (s - k) / (2 (s + k)), all-pass of size 1/2 -> alpha = 2 at every
    # frequency: gain margin [0, inf], phase margin 90 deg (the largest any loop can have)
    dm = dk.disk_margins(ct.tf([k], [1, 0]))
    m = dm.loop_at_a_time[0]
    assert dm.stable
    assert m.alpha == pytest.approx(2.0, rel=1e-9)
    assert m.gain_margin == (0.0, math.inf)
    assert m.phase_margin_deg == pytest.approx(90.0, abs=1e-6)
    assert math.isnan(m.frequency_rad_s)  # flat: the same at every frequency
    assert dm.all_loops.alpha == pytest.approx(2.0, rel=1e-9)
    # delay margin: crossover at w = k with 90 deg of phase margin: (pi/2) / k
    per, alls = dl.delay_margins(ct.tf([k], [1, 0]))
    assert per[0].delay_margin_s == pytest.approx(math.pi / (2 * k), rel=1e-9)
    assert alls.delay_margin_s == pytest.approx(math.pi / (2 * k), rel=1e-9)


@pytest.mark.parametrize("k", [0.5, 1.0, 4.0])
def test_second_order_loop_closed_form(k):
    # L = k / (s (s + 1)): |S - 1/2|^2 = 1 + 4 k x / ((k - x)^2 + x) / 4 with x = w^2, largest
    # at x = k: ||S - 1/2|| = sqrt(1 + 4k) / 2, so alpha = 2 / sqrt(1 + 4k) at w = sqrt(k)
    L = ct.tf([k], [1, 1, 0])
    m = dk.disk_margins(L).loop_at_a_time[0]
    assert m.alpha == pytest.approx(2 / math.sqrt(1 + 4 * k), rel=1e-9)
    assert m.frequency_rad_s == pytest.approx(math.sqrt(k), rel=1e-5)
    # delay margin: |L| = 1 at w_c^2 = (sqrt(1 + 4 k^2) - 1) / 2, phase margin 90 - atan(w_c)
    wc = math.sqrt((math.sqrt(1 + 4 * k * k) - 1) / 2)
    per, alls = dl.delay_margins(L)
    assert per[0].frequency_rad_s == pytest.approx(wc, rel=1e-9)
    assert per[0].delay_margin_s == pytest.approx((math.pi / 2 - math.atan(wc)) / wc, rel=1e-9)
    # python-control's classical phase margin and crossover give the same delay margin
    _, pm, _, _, wgc, _ = ct.stability_margins(L)
    assert per[0].delay_margin_s == pytest.approx(math.radians(pm) / wgc, rel=1e-7)


@pytest.mark.parametrize("L", [ct.tf([1.0], [1, 1, 0]), ct.tf([1.0, 1.0], [1, 0.5, 2, 0]),
                               ct.tf([2.0], [1, 3, 3, 1])])
def test_skewed_disks_are_python_controls_stability_margin_and_peak_T(L):
    # sigma = +1: alpha = 1/||S|| = python-control's stability margin (min |1 + L|)
    # sigma = -1: alpha = 1/||T||
    _, _, sm, _, _, _ = ct.stability_margins(L)
    assert dk.disk_margins(L, sigma=1.0).loop_at_a_time[0].alpha == pytest.approx(sm, rel=1e-6)
    w = np.logspace(-3, 3, 20001)
    Lw = L(1j * w)
    peak_T = np.max(np.abs(Lw / (1 + Lw)))
    assert 1 / dk.disk_margins(L, sigma=-1.0).loop_at_a_time[0].alpha == pytest.approx(peak_T,
                                                                                        rel=1e-5)


def test_pure_delay_loop():
    # L = e^{-0.5 s} / s (8th-order Pade): crossover at 1 rad/s, phase margin 90 deg - 0.5 rad,
    # so a further delay of pi/2 - 0.5 s destabilises it
    num, den = ct.pade(0.5, 8)
    L = ct.tf([1.0], [1, 0]) * ct.tf(num, den)
    per, alls = dl.delay_margins(L)
    assert per[0].delay_margin_s == pytest.approx(math.pi / 2 - 0.5, rel=1e-7)
    assert alls.delay_margin_s == pytest.approx(math.pi / 2 - 0.5, rel=1e-7)


A_SAT = 10.0


def _satellite(a=A_SAT):
    # Seiler et al. sec. "MIMO" (after Doyle / Zhou, Doyle & Glover): the spinning satellite,
    # P = 1/(s^2 + a^2) [[s - a^2, a (s + 1)], [-a (s + 1), s - a^2]], K = I
    P = ct.tf([[[1, -a * a], [a, a]], [[-a, -a], [1, -a * a]]], [[[1, 0, a * a]] * 2] * 2)
    return ct.ss(P)


def test_spinning_satellite_loop_at_a_time_large_multiloop_tiny():
    a = A_SAT
    dm = dk.disk_margins(_satellite())
    # each loop broken alone (the other closed) is 1/s: alpha = 2, gain [0, inf], 90 deg
    for m in dm.loop_at_a_time:
        assert m.alpha == pytest.approx(2.0, rel=1e-9)
        assert m.gain_margin == (0.0, math.inf)
    # all loops at once. T = (I + a J)/(s + 1) with J = [[0, 1], [-1, 0]], so
    # M = S - I/2 = I/2 - T is normal with eigenvalues 1/2 - (1 -+ j a)/(1 + j w): mu = sigma_max =
    # spectral radius, sup_w mu^2 = 1/4 + a (a + sqrt(a^2 + 1)) / 2 at w = sqrt(a^2 + 1) - a
    alpha = 1 / math.sqrt(0.25 + a * (a + math.sqrt(a * a + 1)) / 2)
    allm = dm.all_loops
    assert allm.alpha == pytest.approx(alpha, rel=1e-9)  # 0.09975
    assert allm.alpha_upper_bound == pytest.approx(alpha, rel=1e-9)
    assert allm.frequency_rad_s == pytest.approx(math.sqrt(a * a + 1) - a, rel=1e-4)
    lo, hi = allm.gain_margin
    assert (lo, hi) == pytest.approx(((2 - alpha) / (2 + alpha), (2 + alpha) / (2 - alpha)))
    assert allm.phase_margin_deg == pytest.approx(math.degrees(2 * math.atan(alpha / 2)))
    assert 5.7 < allm.phase_margin_deg < 5.72 and 0.86 < allm.gain_margin_db[1] < 0.88


def test_spinning_satellite_delay_margins():
    a = A_SAT
    per, alls = dl.delay_margins(_satellite())
    # each loop alone is 1/s: pi/2 s at 1 rad/s
    for d in per:
        assert d.delay_margin_s == pytest.approx(math.pi / 2, rel=1e-9)
    # eigenvalues of P(jw): (j - a)/(a - w) and -(a + j)/(a + w); on the unit circle at
    # w = a + sqrt(a^2+1) (angle -atan(1/a)) and w = sqrt(a^2+1) - a (angle atan(1/a) - pi):
    # tau = (pi - atan(1/a)) / (a + sqrt(a^2 + 1)) = 0.1517 s, the smaller
    tau = (math.pi - math.atan(1 / a)) / (a + math.sqrt(a * a + 1))
    assert alls.delay_margin_s == pytest.approx(tau, rel=1e-9)
    assert alls.frequency_rad_s == pytest.approx(a + math.sqrt(a * a + 1), rel=1e-9)
    assert sorted(alls.crossovers_rad_s) == pytest.approx(
        [math.sqrt(a * a + 1) - a, a + math.sqrt(a * a + 1)], rel=1e-7)


def _closed_with_delays(L, taus, order=10):
    """Poles of the loop L closed with a Pade delay in each channel (None: no delay)."""
    n = L.ninputs
    blocks = []
    for t in taus:
        blocks.append(ct.ss(ct.tf(*ct.pade(t, order))) if t else ct.ss([], [], [], [[1.0]]))
    Dl = ct.append(*blocks)
    return ct.feedback(ct.series(Dl, L), np.eye(n)).poles()


def test_delay_margins_against_pade_closures_on_a_mimo_loop():
    # an independent check: the loop closed with the computed delay (Pade, order 10) just
    # below and just above it is stable, then not
    L = ct.ss(ct.tf([[[2.0, 1.0], [0.5]], [[-0.3], [1.0, 0.4]]],
                    [[[1, 1.2, 0], [1, 2]], [[1, 1], [1, 0.8, 0]]]))
    per, alls = dl.delay_margins(L)
    for i, d in enumerate(per):
        for f, stable in ((0.97, True), (1.03, False)):
            taus = [None] * L.ninputs
            taus[i] = f * d.delay_margin_s
            assert bool(max(_closed_with_delays(L, taus).real) < 0) is stable, (i, f)
    for f, stable in ((0.97, True), (1.03, False)):
        taus = [f * alls.delay_margin_s] * L.ninputs
        assert bool(max(_closed_with_delays(L, taus).real) < 0) is stable, f


def test_disk_margin_against_gain_perturbations():
    # a gain change inside the loop-at-a-time disk's interval keeps the loop stable; the
    # balanced disk's interval lies inside the classical gain margin
    L = ct.ss(ct.tf([[[2.0, 1.0], [0.5]], [[-0.3], [1.0, 0.4]]],
                    [[[1, 1.2, 0], [1, 2]], [[1, 1], [1, 0.8, 0]]]))
    dm = dk.disk_margins(L)
    for i, m in enumerate(dm.loop_at_a_time):
        lo, hi = m.gain_margin
        for g in (lo * 1.001 if lo > 0 else 1e-3, min(hi, 1e3) * 0.999):
            F = np.eye(2)
            F[i, i] = g
            assert max(ct.feedback(L * F, np.eye(2)).poles().real) < 0
    allm = dm.all_loops
    assert allm.alpha <= min(m.alpha for m in dm.loop_at_a_time) + 1e-12
    assert allm.alpha == pytest.approx(allm.alpha_upper_bound, rel=1e-6)  # exact for 2 loops


def test_unstable_loop_has_no_margins():
    L = ct.tf([-1.0], [1, 1])  # 1 + L = s / (s + 1): closed-loop pole at 0... use -2: pole +1
    L = ct.tf([-2.0], [1, 1])
    dm = dk.disk_margins(L)
    assert not dm.stable and dm.all_loops.alpha == 0.0
    assert dk.disk_gain_phase(0.0) == (1.0, 1.0, 0.0)
    per, alls = dl.delay_margins(L)
    assert per[0].delay_margin_s == 0.0 and alls.delay_margin_s == 0.0


def test_feedthrough_limits_the_delay_margin_and_the_disk():
    # L = -0.8 + 1/s... a loop whose gain tends to -0.8 at infinite frequency: any gain of
    # 1/0.8 makes 1 + L vanish there; the disk peak sits at infinite frequency
    L = ct.tf([-0.8, 0.0], [1, 0]) + ct.tf([3.0], [1, 0])
    dm = dk.disk_margins(L)
    m = dm.loop_at_a_time[0]
    assert dm.stable and math.isinf(m.frequency_rad_s)
    # S(inf) = 1/(1 - 0.8) = 5: alpha = 1/|5 - 1/2|
    assert m.alpha == pytest.approx(1 / 4.5, rel=1e-12)
    per, alls = dl.delay_margins(ct.tf([1.2, 1.0], [1, 2]))  # |L(inf)| = 1.2 >= 1
    assert per[0].delay_margin_s == 0.0 and "high frequency" in per[0].note


def test_discrete_loop_approaches_the_continuous_one():
    L = ct.tf([1.0], [1, 1, 0])
    Ld = ct.c2d(L, 0.001, "zoh")
    a_c = dk.disk_margins(L).loop_at_a_time[0].alpha
    a_d = dk.disk_margins(Ld).loop_at_a_time[0].alpha
    assert a_d == pytest.approx(a_c, rel=2e-3)


def test_fixed_mode_is_reported_not_judged():
    # a compensator integrator cancelling a plant zero at s = 0 leaves a closed-loop mode at 0
    # that no loop perturbation moves: reported as fixed, margins of the rest
    P = ct.ss(ct.tf([1.0, 0.0], [1, 2, 1]))
    C = ct.ss(ct.tf([2.0], [1, 0]))
    L = ct.ss(np.block([[P.A, P.B @ C.C], [np.zeros((1, 2)), C.A]]), np.vstack([P.B @ C.D, C.B]),
              np.hstack([P.C, P.D @ C.C]), P.D @ C.D)
    dm = dk.disk_margins(L)
    assert dm.stable and dm.fixed_modes.size == 1 and abs(dm.fixed_modes[0]) < 1e-9
    ref = dk.disk_margins(ct.tf([2.0], [1, 2, 1]))  # the cancelled loop
    assert dm.loop_at_a_time[0].alpha == pytest.approx(ref.loop_at_a_time[0].alpha, rel=1e-9)


def test_mu_bounds_on_a_three_by_three():
    rng = np.random.default_rng(3)
    for _ in range(5):
        M = rng.normal(size=(3, 3)) + 1j * rng.normal(size=(3, 3))
        up, d = mu.mu_upper(M)
        lo = mu.mu_lower(M)
        assert lo <= up * (1 + 1e-9)
        assert up <= np.linalg.norm(M, 2) * (1 + 1e-12)
        assert lo >= max(abs(np.linalg.eigvals(M))) * (1 - 1e-12)
        assert up == pytest.approx(lo, rel=1e-3)  # exact for 3 scalar complex blocks


def test_robustness_report_json_and_png(tmp_path):
    import json

    rb = mg.robustness([mg.LoopBreak("plant input", _satellite(), ["u1", "u2"])])
    d = json.loads(json.dumps(rb.to_dict()))
    assert d["loop_broken_at"] == "plant input"
    assert d["disk_margins"]["loop_at_a_time"][0]["gain_margin"] == [0.0, None]
    assert d["disk_margins"]["all_loops"]["alpha"] == pytest.approx(0.0997512, abs=1e-7)
    assert d["delay_margin_s"]["all_loops"]["delay_margin_s"] == pytest.approx(0.151718, abs=1e-6)
    assert "S_peak" in d["sensitivity"]
    files = rb.write_pngs(tmp_path, "sat", "spinning satellite")
    assert len(files) == 1 and (tmp_path / "sat_sigma_plant_input.png").stat().st_size > 10000
    assert "all loops at once" in rb.summary()


def test_sigma_of_S_and_T_sum_to_identity():
    sv = lf.sensitivity_sigma(_satellite())
    # T = (I + aJ)/(s+1): both singular values sqrt(1 + a^2)/|1 + jw|
    w = sv["omega"]
    np.testing.assert_allclose(sv["T"][:, 0], math.sqrt(1 + A_SAT**2) / np.abs(1 + 1j * w), rtol=1e-9)
    np.testing.assert_allclose(sv["T"][:, 1], sv["T"][:, 0], rtol=1e-9)


def test_mu_upper_closed_form_for_two_channels_is_the_optimised_scaling():
    rng = np.random.default_rng(7)
    for _ in range(20):
        M = rng.normal(size=(2, 2)) + 1j * rng.normal(size=(2, 2))
        up, d = mu.mu_upper(M)
        D = np.diag(d)
        assert up == pytest.approx(np.linalg.norm(D @ M @ np.linalg.inv(D), 2), rel=1e-9)
        grid = np.exp(np.linspace(-6, 6, 4001))
        best = min(np.linalg.norm(np.diag([1, t]) @ M @ np.diag([1, 1 / t]), 2) for t in grid)
        assert up <= best * (1 + 1e-9) and up == pytest.approx(best, rel=1e-5)
        assert up == pytest.approx(mu.mu_lower(M), rel=1e-6)  # mu itself for two blocks


def test_discrete_delay_margin_approaches_the_continuous_one():
    L = ct.tf([1.0], [1, 1, 0])
    per_c, _ = dl.delay_margins(L)
    per_d, alls_d = dl.delay_margins(ct.c2d(L, 0.001, "zoh"))
    # ZOH adds about dt/2 of delay
    assert per_d[0].delay_margin_s == pytest.approx(per_c[0].delay_margin_s - 0.0005, abs=2e-4)
    assert alls_d.delay_margin_s == pytest.approx(per_d[0].delay_margin_s, rel=1e-9)


@pytest.mark.parametrize("name", ["siso", "satellite", "mimo"])
@pytest.mark.parametrize("skew", [0.0, 0.5, -0.4])
def test_against_python_controls_disk_margins(name, skew):
    # control.disk_margins (python-control >= 0.10.2; multiloop by slycot's mu bound AB13MD on
    # a given frequency grid): the same alpha and phase margin; its gain margin is the smaller
    # of the two ends in dB
    L = {"siso": ct.tf([1.0], [1, 1, 0]), "satellite": _satellite(),
         "mimo": ct.ss(ct.tf([[[2.0, 1.0], [0.5]], [[-0.3], [1.0, 0.4]]],
                             [[[1, 1.2, 0], [1, 2]], [[1, 1], [1, 0.8, 0]]]))}[name]
    w = np.logspace(-3, 3, 3001)
    with np.errstate(all="ignore"):
        DM, DGM, DPM = ct.disk_margins(L, w, skew=skew)
    m = dk.disk_margins(L, sigma=skew).all_loops
    # ours refines the peak between grid points: never larger than python-control's
    assert m.alpha <= DM * (1 + 1e-9)
    assert m.alpha == pytest.approx(DM, rel=1e-4)
    assert m.phase_margin_deg == pytest.approx(DPM, rel=1e-4)
    lo, hi = m.gain_margin_db
    if math.isfinite(lo) and math.isfinite(hi):
        assert min(-lo, hi) == pytest.approx(DGM, rel=1e-4)
