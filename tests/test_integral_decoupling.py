"""The robust X-15 law with integral action (delay_decoupling.design_integral) against closed forms
and the linear model's exact properties.

* Nominal decoupling: with the modelled first-order delay in front of the plant (an
  interconnection built here from the plant's matrices, not the design's own closed loop), the
  commands-to-outputs transfer matrix is diagonal, each channel prod(-r) / prod(s - r) over its
  five requested roots (times 1 / (1 + s T)^2 with the command filter), checked pointwise in
  frequency.
* Integral action: a constant rolling or yawing moment (a column added to the plant's
  disturbance input, any size) leaves zero steady-state phi and beta, the final-value theorem on
  the closed loop: -C A_cl^-1 E = 0; without the integrators the same moment leaves an offset.
* No direct path from a command to the surfaces (D of the controller on the commands is zero).
"""

from __future__ import annotations

import numpy as np
import pytest
from flightsim.analysis.linearize import linearize
from flightsim.autopilots import delay_decoupling as dd
from flightsim.autopilots import falb_wolovich as fw
from flightsim.core.model import load_aircraft
from flightsim.core.params import build
from flightsim.scenarios import x15_lateral_decoupling as x15

TAU = 0.0075
ROOTS = {"phi": [-10.0, -10.0, -10.0, -60.0, -1 / TAU], "beta": [-4.0, -4.0, -4.0, -5.0, -1 / TAU]}
FILTER = {"phi": 1.0, "beta": 0.7}


@pytest.fixture(scope="module")
def plant():
    tp = x15.reference_trim(build(load_aircraft("x15")))
    return linearize(tp, states=x15.LAT + x15.ACT, axes="stability", inputs=["aileron", "rudder"],
                     outputs=["phi", "beta"]).sys


def _with_lag(plant, controller, tau):
    """Closed loop, commands -> outputs, with a real lag tau d' = u - d before the plant, and the
    state-space of the whole loop (A, B_cmd, C)."""
    A, B, C = (np.asarray(M, float) for M in (plant.A, plant.B, plant.C))
    n, m = B.shape
    Ac, Bc, Cc, Dc = (np.asarray(M, float) for M in (controller.A, controller.B, controller.C,
                                                      controller.D))
    nc = Ac.shape[0]
    Bv, Bx, Dv, Dx = Bc[:, :m], Bc[:, m:], Dc[:, :m], Dc[:, m:]
    # states [x, d, xc]; u = Dx x + Cc xc + Dv v
    Acl = np.zeros((n + m + nc, n + m + nc))
    Acl[:n, :n] = A
    Acl[:n, n:n + m] = B
    Acl[n:n + m, :n] = Dx / tau
    Acl[n:n + m, n:n + m] = -np.eye(m) / tau
    Acl[n:n + m, n + m:] = Cc / tau
    Acl[n + m:, :n] = Bx
    Acl[n + m:, n + m:] = Ac
    Bcl = np.vstack([np.zeros((n, m)), Dv / tau, Bv])
    Ccl = np.hstack([C, np.zeros((C.shape[0], m + nc))])
    return Acl, Bcl, Ccl


def _tf(Acl, Bcl, Ccl, s):
    return Ccl @ np.linalg.solve(s * np.eye(Acl.shape[0]) - Acl, Bcl)


@pytest.mark.parametrize("filt", [None, FILTER])
def test_nominal_closed_loop_is_exactly_diagonal(plant, filt):
    law = dd.design_integral(plant, ROOTS, TAU, filt)
    Acl, Bcl, Ccl = _with_lag(plant, law.controller(), TAU)
    assert np.max(np.linalg.eigvals(Acl).real) < 0
    for w in np.logspace(-3, 3, 25):
        s = 1j * w
        H = _tf(Acl, Bcl, Ccl, s)
        for i, y in enumerate(["phi", "beta"]):
            want = np.prod([-r for r in ROOTS[y]]) / np.prod([s - r for r in ROOTS[y]])
            if filt:
                want /= (1 + s * filt[y]) ** 2
            assert abs(H[i, i] - want) < 1e-7 * abs(want) + 1e-12
            assert abs(H[i, 1 - i]) < 1e-7 * abs(want) + 1e-12
    # the design's own closed loop agrees (it builds the same loop another way)
    cl = law.closed_loop(delay=True)
    np.testing.assert_allclose(np.asarray(cl(0.3j)), _tf(Acl, Bcl, Ccl, 0.3j), rtol=1e-8, atol=1e-12)


def test_a_constant_moment_leaves_no_steady_offset(plant):
    law = dd.design_integral(plant, ROOTS, TAU)
    Acl, _, Ccl = _with_lag(plant, law.controller(), TAU)
    ip, ir = list(plant.state_labels).index("p"), list(plant.state_labels).index("r")
    # the same loop without the integrators (the delay-model law with the same first four roots)
    plain = dd.design(plant, {y: r[:-2] for y, r in ROOTS.items()}, TAU)
    Ap, _, Cp = _with_lag(plant, plain.controller(), TAU)
    for i in (ip, ir):
        E = np.zeros(Acl.shape[0])
        E[i] = 0.1  # rad/s^2: a constant roll (yaw) acceleration error
        ss = -Ccl @ np.linalg.solve(Acl, E)
        assert np.max(np.abs(ss)) < 1e-12
        Ep = np.zeros(Ap.shape[0])
        Ep[i] = 0.1
        assert np.max(np.abs(-Cp @ np.linalg.solve(Ap, Ep))) > 1e-4  # rad: without, an offset


def test_no_direct_command_path_and_unit_gain(plant):
    law = dd.design_integral(plant, ROOTS, TAU, FILTER)
    K = law.controller()
    assert np.all(np.asarray(K.D)[:, :2] == 0)
    np.testing.assert_allclose(np.asarray(law.closed_loop(delay=True).dcgain()), np.eye(2),
                               atol=1e-9)
    assert law.design.d == (4, 4)


def test_bad_requests_are_refused(plant):
    with pytest.raises(fw.DecouplingInputError, match="command_filter_s"):
        dd.design_integral(plant, ROOTS, TAU, {"phi": 1.0})
    with pytest.raises(fw.DecouplingInputError, match="command_filter_s"):
        dd.design_integral(plant, ROOTS, TAU, {"phi": 1.0, "beta": -1.0})
    with pytest.raises(fw.DecouplingInputError):
        dd.design_integral(plant, {"phi": ROOTS["phi"][:4], "beta": ROOTS["beta"]}, TAU)
