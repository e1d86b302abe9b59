"""The autopilot plugin protocol: LinearAutopilot, the classical baseline, the registry.

The designs of the library (Falb-Wolovich on Parashar's X-15, Boksenbom-Hood on
Darcy & Forbes's F-86, sequential loop closure on Hess's AFTI F-16) are wrapped as
LinearAutopilots and flown, sampled fast, on their own linear plants: the
sampled-data step responses must approach each design's continuous closed loop,
which checks that the input naming (``<y>_cmd``, ``e_<y>``, measurements) and the
signs are read correctly.
"""

from __future__ import annotations

import argparse
import ast
import json
import math
import sys
import tomllib
from pathlib import Path

import control as ct
import numpy as np
import pytest
import scipy.linalg
from flightsim.autopilots import base, linear_autopilot, registry, roll_sideslip_hold
from flightsim.autopilots import sequential as sq
from flightsim.autopilots.base import Autopilot, AutopilotError, OperatingPoint
from flightsim.autopilots.boksenbom_hood import design as bh_design
from flightsim.autopilots.boksenbom_hood import lead_lag
from flightsim.autopilots.boksenbom_hood_result import CrossFeedEdit
from flightsim.autopilots.falb_wolovich import design as fw_design
from flightsim.autopilots.linear_autopilot import LinearAutopilot
from flightsim.autopilots.plant import load_plant
from flightsim.autopilots.roll_sideslip_hold import RollSideslipHold
from flightsim.autopilots.zpk import Zpk

DATA = Path(__file__).parent / "data"
PLANTS_DIR = Path(__file__).parents[1] / "autopilots" / "data" / "plants"


# ------------------------------------------------------------------------------ helpers
def zoh(A, B, dt):
    n, m = np.shape(B)
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = np.asarray(A) * dt, np.asarray(B) * dt
    E = scipy.linalg.expm(M)
    return E[:n, :n], E[:n, n:]


def sampled_step(plant: ct.StateSpace, ap: Autopilot, command: str, T: float, outputs: list[str]):
    """Unit step on ``command``: plant sampled exactly (ZOH at the autopilot's period)."""
    Phi, Gam = zoh(plant.A, plant.B, ap.dt)
    C, D = np.asarray(plant.C), np.asarray(plant.D)
    outs, states, ins = list(plant.output_labels), list(plant.state_labels), list(plant.input_labels)
    n = int(round(T / ap.dt))
    x = np.zeros(plant.nstates)
    u = np.zeros(plant.ninputs)
    cmd = np.array([1.0 if c == command else 0.0 for c in ap.commands])
    ap.reset(OperatingPoint())
    Y = np.empty((n, len(outputs)))
    for k in range(n):
        y = C @ x + D @ u
        m = [y[outs.index(s)] if s in outs else x[states.index(s)] for s in ap.measurements]
        e = ap.update(k * ap.dt, np.array(m), cmd)
        u = np.zeros(plant.ninputs)
        u[[ins.index(s) for s in ap.effectors]] = e
        y = C @ x + D @ u
        Y[k] = [y[outs.index(s)] for s in outputs]
        x = Phi @ x + Gam @ u
    return ap.dt * np.arange(n), Y


def continuous_step(cl: ct.StateSpace, command: str, t, outputs: list[str]):
    U = np.zeros((cl.ninputs, len(t)))
    U[list(cl.input_labels).index(command)] = 1.0
    Y = ct.forced_response(cl, T=t, U=U).outputs
    outs = list(cl.output_labels)
    return np.column_stack([Y[outs.index(o)] for o in outputs])


# ------------------------------------------------------------------------------ LinearAutopilot
def test_inputs_classified_commands_errors_measurements():
    # inputs: a command, an error, a measurement that is also inside the error
    D = np.array([[1.0, 2.0, 3.0, 4.0]])
    sys = ct.ss(np.zeros((0, 0)), np.zeros((0, 4)), np.zeros((1, 0)), D,
                inputs=["phi_cmd", "e_beta", "beta", "r"], outputs=["rudder"])
    ap = LinearAutopilot(sys, rate_hz=50.0)
    assert ap.commands == ("phi", "beta")
    assert ap.measurements == ("beta", "r")
    assert ap.effectors == ("rudder",)
    # w = [phi_cmd, beta_cmd, beta, r]: e_beta contributes +2 on beta_cmd, -2 on beta
    np.testing.assert_array_equal(ap.law.D, [[1.0, 2.0, 3.0 - 2.0, 4.0]])
    assert ap.method == "zoh" and ap.law.dt == pytest.approx(0.02)
    ap.reset(None)
    e = ap.update(0.0, [0.1, 0.2], [0.3, 0.4])
    assert e[0] == pytest.approx(1 * 0.3 + 2 * (0.4 - 0.1) + 3 * 0.1 + 4 * 0.2, abs=1e-15)


def test_zoh_and_tustin_of_a_first_order_lag():
    tau, rate = 0.5, 20.0
    dt = 1.0 / rate
    lag = ct.ss([[-1.0 / tau]], [[1.0 / tau]], [[1.0]], [[0.0]], inputs=["e_h"], outputs=["elevator"])
    z = LinearAutopilot(lag, rate_hz=rate, method="zoh")
    t = LinearAutopilot(lag, rate_hz=rate, method="bilinear")
    assert (z.method, t.method) == ("zoh", "tustin")
    assert z.law.A[0, 0] == pytest.approx(math.exp(-dt / tau), rel=1e-14)
    a = dt / (2 * tau)
    assert t.law.A[0, 0] == pytest.approx((1 - a) / (1 + a), rel=1e-14)
    # both keep the unit DC gain from the error to the output
    for ap in (z, t):
        L = ap.law
        dc = L.C @ np.linalg.solve(np.eye(1) - L.A, L.B) + L.D
        np.testing.assert_allclose(dc, [[1.0, -1.0]], rtol=1e-12)  # w = [h_cmd, h]
    tp = LinearAutopilot(lag, rate_hz=rate, method="tustin", prewarp_hz=1.0)
    assert tp.law.A[0, 0] != pytest.approx(t.law.A[0, 0], rel=1e-6)


def test_update_is_the_discrete_system_of_python_control():
    rng = np.random.default_rng(3)
    c = ct.rss(3, 2, 3, strictly_proper=False)
    c = ct.ss(c.A, c.B, c.C, c.D, inputs=["phi_cmd", "phi", "p"], outputs=["aileron", "rudder"])
    ap = LinearAutopilot(c, rate_hz=40.0, method="tustin")
    dsys = c.sample(1.0 / 40.0, method="tustin")
    W = rng.standard_normal((3, 60))
    ref = ct.forced_response(dsys, T=np.arange(60) / 40.0, U=W).outputs
    ap.reset(None)
    got = np.array([ap.update(k / 40.0, W[1:, k], W[:1, k]) for k in range(60)]).T
    np.testing.assert_allclose(got, ref, rtol=1e-10, atol=1e-12)
    # a discrete system runs at its own period
    d = LinearAutopilot(dsys)
    assert d.method == "discrete" and d.rate_hz == pytest.approx(40.0)
    np.testing.assert_array_equal(d.law.A, ap.law.A)


def test_from_gains_and_statespace_round_trip():
    K = [[1.0, -2.0, -0.5], [0.0, 0.3, 0.1]]
    ap = LinearAutopilot.from_gains(K, ["phi"], ["phi", "p"], ["aileron", "rudder"], 100.0)
    assert ap.law.nstates == 0
    np.testing.assert_array_equal(ap.law.D, K)
    ss = ap.law.to_statespace()
    assert list(ss.input_labels) == ["phi_cmd", "phi", "p"] and ss.dt == pytest.approx(0.01)
    with pytest.raises(AutopilotError, match=r"expected shape \(2, 3\)"):
        LinearAutopilot.from_gains(np.ones((2, 2)), ["phi"], ["phi", "p"], ["aileron", "rudder"], 1)


@pytest.mark.parametrize("kwargs, match", [
    ({"rate_hz": None}, "needs an update rate"),
    ({"rate_hz": 0.0}, "positive finite rate"),
    ({"rate_hz": 10.0, "method": "euler"}, "expected one of"),
    ({"rate_hz": 10.0, "method": "zoh", "prewarp_hz": 1.0}, "only Tustin"),
])
def test_linear_autopilot_bad_input(kwargs, match):
    sys = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]], inputs=["e_phi"], outputs=["aileron"])
    with pytest.raises(AutopilotError, match=match):
        LinearAutopilot(sys, **kwargs)


def test_discrete_period_mismatch_and_name_clashes():
    d = ct.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]], 0.01, inputs=["phi"], outputs=["aileron"])
    with pytest.raises(AutopilotError, match="does not match the discrete controller's period"):
        LinearAutopilot(d, rate_hz=50.0)
    with pytest.raises(AutopilotError, match="unspecified period"):
        LinearAutopilot(ct.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]], True))
    with pytest.raises(AutopilotError, match="at least one control"):
        Autopilot(["phi"], [], [], 10.0)
    with pytest.raises(AutopilotError, match="names repeated: p"):
        Autopilot(["p", "p"], [], ["aileron"], 10.0)
    with pytest.raises(AutopilotError, match="the string"):
        Autopilot("phi", [], ["aileron"], 10.0)


def test_base_class_contract_and_input_checks():
    ap = Autopilot(["phi"], ["phi"], ["aileron"], 25.0, name="bare")
    assert ap.dt == pytest.approx(0.04) and ap.discrete_law() is None
    with pytest.raises(NotImplementedError, match="reset"):
        ap.reset(None)
    with pytest.raises(NotImplementedError, match="update"):
        ap.update(0.0, [0.0], [0.0])
    lin = LinearAutopilot.from_gains([[1.0, -1.0]], ["phi"], ["phi"], ["aileron"], 10.0)
    with pytest.raises(AutopilotError, match=r"expected 1 measurements \('phi',\), got 2"):
        lin.update(0.0, [0.0, 1.0], [0.0])
    assert json.loads(json.dumps(lin.to_dict()))["D"] == [[1.0, -1.0]]


# ------------------------------------------------------------------------------ real designs
def test_falb_wolovich_design_flies_its_closed_loop():
    """Parashar's X-15 law (section 4.2 roots): inputs are commands and plant states."""
    plant = load_plant(PLANTS_DIR / "x15_parashar.toml")
    d = fw_design(plant, {"phi": [-0.0346, -0.693], "beta": [-0.346 + 3.14j, -0.346 - 3.14j]})
    ap = LinearAutopilot(d.controller(), rate_hz=1000.0)
    assert ap.commands == ("phi", "beta") and ap.measurements == ("beta", "phi", "p", "r")
    np.testing.assert_allclose(ap.law.D, np.hstack([d.G, d.F]), rtol=0, atol=0)
    T, outs = 20.0, ["phi", "beta"]
    for cmd in ("phi", "beta"):
        t, Y = sampled_step(plant.as_ss(), ap, cmd, T, outs)
        ref = continuous_step(d.closed_loop(), f"{cmd}_cmd", t, outs)
        scale = np.max(np.abs(ref))
        assert np.max(np.abs(Y - ref)) < 2e-3 * scale, cmd


def _f86_bh():
    data = tomllib.loads((PLANTS_DIR / "f86_darcy.toml").read_text())
    n = len(data["states"])
    B1, B0 = np.zeros((n, n)), np.zeros((n, n))
    for i, row in enumerate(data["b"]):
        for k, poly in enumerate(row):
            B0[i, k] = poly[-1]
            if len(poly) == 2:
                B1[i, k] = poly[0]
    C = np.zeros((2, n))
    for r, name in enumerate(data["outputs"]):
        C[r, data["states"].index(name)] = 1.0
    plant = ct.ss(np.linalg.solve(B1, -B0), np.linalg.solve(B1, np.array(data["f"], float)), C, 0,
                  states=data["states"], inputs=data["inputs"], outputs=data["outputs"])
    P = data["printed"]
    f = Zpk.from_coeffs
    servo = [f(data["servo"][u]["num"], data["servo"][u]["den"]) for u in data["inputs"]]
    trans = [f(data["transducer"][y]["num"], data["transducer"][y]["den"]) for y in data["outputs"]]
    edits = {(1, 0): CrossFeedEdit(drop_zeros=tuple(P["q2_drop_zeros"]),
                                   drop_poles=tuple(P["q2_drop_poles"])),
             (0, 1): CrossFeedEdit(drop_zeros=tuple(P["g1_drop_zeros"]),
                                   drop_poles=tuple(P["g1_drop_poles"]))}
    # the corrected elevator compensator of ERRATA (negative gain), as in test_boksenbom_hood
    c11 = f(P["c11"]["num"], P["c11"]["den"])
    return bh_design(plant, [c11, lead_lag(-0.5, 1.2, 0.02)], servo=servo, transducer=trans,
                     edits=edits)


def test_boksenbom_hood_error_inputs_fly_its_closed_loop():
    """Darcy & Forbes's F-86 design: the controller reads errors e_<y> = <y>_cmd - y."""
    r = _f86_bh()
    c = r.controller()
    assert list(c.input_labels) == ["e_v_p", "e_theta_w"]
    ap = LinearAutopilot(c, rate_hz=1000.0, method="tustin")
    assert ap.commands == ("v_p", "theta_w") and ap.measurements == ("v_p", "theta_w")
    # an error input enters +B on the command, -B on the measurement
    Bc = c.sample(1e-3, method="tustin").B
    np.testing.assert_allclose(ap.law.B, np.hstack([Bc, -Bc]), rtol=1e-15)
    outs = ["v_p", "theta_w"]
    for cmd in outs:
        t, Y = sampled_step(r.plant(), ap, cmd, 30.0, outs)
        ref = continuous_step(r.closed_loop(), f"{cmd}_cmd", t, outs)
        assert np.max(np.abs(Y - ref)) < 5e-3 * np.max(np.abs(ref)), cmd


def test_sequential_design_flies_its_closed_loop():
    """Hess's AFTI F-16 p / a_y SCAS (eqs 21-23, G1 with ERRATA's sign)."""
    afti = load_plant(PLANTS_DIR / "afti_f16_hess.toml")
    G1 = -ct.tf(0.074 * np.polymul([1, 3], [1, 0.2, 0.01]), [1, 0.2, 0, 0])
    G2 = ct.tf(-1.42 * np.array([1, 2 * 0.15 * 3, 9]), [1, 50, 0])
    d = sq.sequential_loop_closure(afti, [("p_deg_s", "delta_a_deg", G1),
                                          ("a_y_ft_s2", "delta_r_deg", G2)])
    ap = LinearAutopilot(d.controller(), rate_hz=2000.0, method="tustin")
    assert ap.commands == ("p_deg_s", "a_y_ft_s2")
    assert ap.measurements == ("p_deg_s", "a_y_ft_s2")
    outs = ["p_deg_s", "a_y_ft_s2"]
    t, Y = sampled_step(d.plant, ap, "p_deg_s", 5.0, outs)
    ref = continuous_step(d.closed_loop(), "p_deg_s_cmd", t, outs)
    # a_y feeds through from the rudder (D = 0.6075) and the a_y loop's D is 1.42: the
    # continuous loop solves that algebraic loop at once, the sampled one (measuring before
    # each new command, as the runner does) converges to it by a factor 0.86 a sample, so
    # compare after the first 100 samples (0.05 s)
    late = t >= 0.05
    assert np.max(np.abs(Y[late] - ref[late])) < 1e-3 * np.max(np.abs(ref))


# ------------------------------------------------------------------------------ classical baseline
def test_roll_sideslip_hold_law_and_its_linear_twin():
    ap = RollSideslipHold(k_phi=-2.0, k_p=0.4, k_beta=1.5, k_r=0.8, k_phi_i=-0.3, k_beta_i=0.2,
                          washout_s=0.5, rate_hz=50.0)
    assert ap.measurements == ("phi", "beta", "p", "r") and ap.effectors == ("aileron", "rudder")
    assert ap.discrete_law() is None  # a plain Python plugin
    ap.reset(None)
    # constant errors and yaw rate: integrals ramp, the washout decays as exp(-k dt / tau)
    a = math.exp(-0.02 / 0.5)
    for k in range(5):
        e = ap.update(0.02 * k, [0.0, 0.0, 0.0, 0.1], [0.1, 0.05])
        assert e[0] == pytest.approx(-2.0 * 0.1 - 0.3 * 0.1 * 0.02 * k, abs=1e-15)
        assert e[1] == pytest.approx(1.5 * 0.05 + 0.2 * 0.05 * 0.02 * k + 0.8 * 0.1 * a ** k,
                                     abs=1e-15)
    twin = ap.as_linear()
    ap.reset(None)
    twin.reset(None)
    rng = np.random.default_rng(7)
    for k in range(200):
        m, c = rng.standard_normal(4), rng.standard_normal(2)
        np.testing.assert_allclose(ap.update(k * 0.02, m, c), twin.update(k * 0.02, m, c),
                                   rtol=1e-13, atol=1e-15)
    no_wo = RollSideslipHold(1.0, 0.0, 0.0, 2.0, washout_s=0.0, signals={"r": "r_s"})
    assert no_wo.measurements[3] == "r_s"
    no_wo.reset(None)
    assert no_wo.update(0.0, [0, 0, 0, 0.5], [0, 0])[1] == 1.0
    with pytest.raises(AutopilotError, match="unknown keys"):
        RollSideslipHold(1, 1, 1, 1, signals={"roll": "phi"})
    with pytest.raises(AutopilotError, match="washout_s"):
        RollSideslipHold(1, 1, 1, 1, washout_s=-1)


# ------------------------------------------------------------------------------ registry
def _install_fake_distribution(tmp_path: Path, monkeypatch) -> None:
    pkg = tmp_path / "fake_ap_pkg.py"
    pkg.write_text(
        "from flightsim import LinearAutopilot\n"
        "def gains(k=1.0, rate_hz=20.0):\n"
        "    '''A one-gain roll damper from a third party.'''\n"
        "    return LinearAutopilot.from_gains([[k]], [], ['p'], ['aileron'], rate_hz)\n"
        "def not_an_autopilot():\n"
        "    '''Returns a string.'''\n"
        "    return 'nope'\n")
    dist = tmp_path / "fake_ap_pkg-1.2.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: fake-ap-pkg\nVersion: 1.2\n")
    (dist / "entry_points.txt").write_text(
        "[flightsim.autopilots]\n"
        "roll-damper = fake_ap_pkg:gains\n"
        "bad = fake_ap_pkg:not_an_autopilot\n"
        "broken = fake_ap_missing_module:thing\n"
        "linear = fake_ap_pkg:gains\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "fake_ap_pkg", raising=False)


def test_registry_builtins_and_entry_points(tmp_path, monkeypatch):
    names = [i.name for i in registry.available()]
    assert names[:2] == ["linear", "roll-sideslip-hold"]
    hold = registry.create("roll-sideslip-hold", k_phi=-1.0, k_p=0.1, k_beta=1.0, k_r=0.5)
    assert isinstance(hold, RollSideslipHold)
    _install_fake_distribution(tmp_path, monkeypatch)
    info = {i.name: i for i in registry.available()}
    assert info["roll-damper"].origin == "fake-ap-pkg 1.2"
    assert info["roll-damper"].summary == "A one-gain roll damper from a third party."
    assert info["broken"].loadable is False and "failed to load" in info["broken"].summary
    shadow = [i for i in registry.available() if i.name == "linear"]
    assert [s.origin for s in shadow] == ["built-in", "fake-ap-pkg 1.2"]
    assert shadow[1].loadable is False
    ap = registry.create("roll-damper", k=0.25)
    assert ap.measurements == ("p",) and ap.law.D[0, 0] == 0.25
    assert registry.load("linear") is LinearAutopilot  # built-ins cannot be shadowed
    with pytest.raises(AutopilotError, match="returned str, not an Autopilot"):
        registry.create("bad")
    with pytest.raises(AutopilotError, match="unknown autopilot 'nope'; known: .*roll-damper"):
        registry.load("nope")


def test_cli_autopilots_list(capsys):
    from flightsim.cli import autopilots as cli_autopilots

    ap = argparse.ArgumentParser()
    cli_autopilots.register(ap.add_subparsers(dest="cmd"))
    args = ap.parse_args(["autopilots", "list", "--json"])
    assert args.func(args) == 0
    listed = json.loads(capsys.readouterr().out)
    assert {"name": "roll-sideslip-hold", "origin": "built-in"}.items() <= listed[1].items()
    args = ap.parse_args(["autopilots", "list"])
    assert args.func(args) == 0
    assert "linear" in capsys.readouterr().out


@pytest.mark.parametrize("module", [base, linear_autopilot, roll_sideslip_hold, registry])
def test_protocol_modules_import_no_simulator(module):
    tree = ast.parse(Path(module.__file__).read_text())
    mods = [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
    mods += [n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module]
    sim = [m for m in mods if m.startswith("flightsim") and not m.startswith("flightsim.autopilots")]
    assert sim == []
