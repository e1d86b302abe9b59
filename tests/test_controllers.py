"""Controllers entered as printed (issue 17 item 3): controller files, and Darcy & Forbes's F-86.

The printed controller of Darcy & Forbes (chapter V: c'11 eq 5-10, c'21 eq 5-12, c22, c'12 eq
5-14), entered as written, must give the unstable printed closed loop: roots near +4.4 (the
sign of c22, errata darcy-c22-sign) and +0.052 (the gain of c'12, errata darcy-c12).  The
reference closed loop is built here independently with python-control (ct.feedback of the
plant file's transfer matrix between its servos and transducers, and the controller typed
from the printed factors).
"""

from __future__ import annotations

import argparse
import json

import control as ct
import numpy as np
import pytest
from flightsim.autopilots import boksenbom_hood as bh
from flightsim.autopilots import boksenbom_hood_command as bhc
from flightsim.autopilots import boksenbom_hood_result as bhr
from flightsim.autopilots.controllers import (
    ControllerFileError,
    ExactCrossFeed,
    controller_from_dict,
    element_from_table,
    load_controller,
)
from flightsim.autopilots.plant import load_plant
from flightsim.cli.main import main


def _printed_tf(gain, num, den):
    n, d = np.array([1.0]), np.array([1.0])
    for f in num:
        n = np.polymul(n, f)
    for f in den:
        d = np.polymul(d, f)
    return ct.tf(gain * n, d)


def _reference_closed_loop_poles(c22_gain: float, c12_gain: float) -> np.ndarray:
    """Unity feedback y -> e = r - y -> C -> servos -> a-bar -> transducers, by python-control."""
    plant = load_plant("f86_darcy")
    S = ct.append(ct.ss(ct.tf([1], [2, 1])), ct.ss(ct.tf([1], [0.04, 1])))
    T = ct.append(ct.ss(ct.tf([1], [0.2, 1])), ct.ss(ct.tf([1.0], [1.0])))
    P = ct.series(S, ct.ss(plant.sys), T)
    c11 = _printed_tf(0.5, [[2, 1]], [[0.1, 1]])
    c21 = _printed_tf(0.00292, [[0.711, 1], [0.324, 0.227, 1]], [[1, -0.00717], [0.1, 1], [0.1309, 1]])
    c22 = _printed_tf(c22_gain, [[1.2, 1]], [[0.02, 1]])
    c12 = _printed_tf(c12_gain, [[1.2, 1], [0.91, 1], [2, 1]], [[1, -0.012], [0.288, 0.409, 1]])
    C = ct.ss(ct.tf([[c11.num[0][0], c12.num[0][0]], [c21.num[0][0], c22.num[0][0]]],
                    [[c11.den[0][0], c12.den[0][0]], [c21.den[0][0], c22.den[0][0]]]))
    cl = ct.feedback(ct.series(ct.minreal(C, verbose=False), ct.minreal(P, verbose=False)), np.eye(2))
    return np.linalg.eigvals(cl.A)


def _args(*argv):
    p = argparse.ArgumentParser()
    bhc.add_arguments(p)
    return p.parse_args(list(argv))


@pytest.fixture(scope="module")
def printed():
    return bhc.run(load_plant("f86_darcy"), _args("--controller", "darcy_printed"))


def test_darcys_printed_controller_reproduces_the_unstable_printed_closed_loop(printed):
    assert printed.stable is False
    rhp = np.sort(printed.rhp_roots.real)
    assert rhp.size == 2 and np.all(np.abs(printed.rhp_roots.imag) < 1e-9)
    assert rhp[0] == pytest.approx(0.052, abs=0.003)     # from c'12's printed gain
    assert rhp[1] == pytest.approx(4.4, abs=0.1)         # from c22's printed sign
    # the same closed loop built by python-control from the printed factors
    ref = _reference_closed_loop_poles(7.5, 2.045)
    ref_rhp = np.sort(ref[ref.real > 0].real)
    np.testing.assert_allclose(rhp, ref_rhp, rtol=1e-6)
    # chapter IV's test: the zeros of (1 + d'11)(1 + d'22) - d'12 d'21 hold both
    for r in rhp:
        assert np.min(np.abs(printed.char_eq.zeros - r)) < 1e-6 * max(1.0, r)
    # the elements are the printed ones (c'21's gain in root form, (p - .00717) kept)
    c21 = printed.c[1, 0]
    assert c21(0.3j) == pytest.approx(complex(_printed_tf(
        0.00292, [[0.711, 1], [0.324, 0.227, 1]], [[1, -0.00717], [0.1, 1], [0.1309, 1]])(0.3j)),
        rel=1e-12)
    assert set(printed.given) == {(0, 1), (1, 0)}


def test_with_the_exact_c12_gain_only_the_c22_root_is_left():
    # c'12 with the gain the a-bar_ij give (about -31 for c22 = +7.5: errata darcy-c12)
    ref = _reference_closed_loop_poles(7.5, -31.0)
    rhp = ref[ref.real > 0]
    assert rhp.size == 1 and rhp[0].real == pytest.approx(4.4, abs=0.1)


def test_the_corrected_controller_file_is_the_corrected_design_and_is_stable(printed):
    k = printed.corrected
    assert k is not None and k.stable is True and k.rhp_roots.size == 0
    # the same design as the exact cross-feeds edited in Python (q2, g1)
    edits = {(1, 0): bhr.CrossFeedEdit(drop_zeros=(-25.0,), drop_poles=(8.5,)),
             (0, 1): bhr.CrossFeedEdit(drop_zeros=(150.0,), drop_poles=(-25.0, -50.0))}
    plant = load_plant("f86_darcy")
    ref = bh.design(plant, [bh.lead_lag(0.5, 2.0, 0.1), bh.lead_lag(-0.5, 1.2, 0.02)],
                    servo=bhc._file_diag(plant, "servo"), transducer=bhc._file_diag(plant, "transducer"),
                    edits=edits)
    np.testing.assert_allclose(np.sort_complex(k.characteristic_roots),
                               np.sort_complex(ref.characteristic_roots), rtol=1e-9)
    # python-control agrees it is stable with c'12 at its corrected gain (-31 * -0.5 / 7.5)
    assert np.all(_reference_closed_loop_poles(-0.5, 31.0 * 0.5 / 7.5).real < 0)


def test_the_command_says_unstable_with_the_rhp_roots_beside_the_corrected_design(capsys):
    argv = ["design", "boksenbom-hood", "--plant", "f86_darcy", "--controller", "darcy_printed"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    line = next(x for x in out.splitlines() if x.startswith("UNSTABLE"))
    assert line.startswith("UNSTABLE: right-half-plane closed-loop roots 0.052")
    assert "4.3" in line or "4.4" in line
    tail = out[out.index("beside it, the corrected design"):]
    assert "  stable: True" in tail
    assert any(x.startswith("erratum: Darcy & Forbes eq 5-13") for x in out.splitlines())
    assert main([*argv, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["stable"] is False and len(d["rhp_roots"]) == 2
    assert d["corrected"]["stable"] is True and d["corrected"]["rhp_roots"] == []
    assert {"darcy-c12", "darcy-c22-sign"} <= {e["id"] for e in d["errata"]}


def test_the_document_forms_give_the_same_element():
    lead_lag = element_from_table({"gain": 7.5, "lead": [1.2], "lag": [0.02]}, "x")
    factors = element_from_table({"gain": 7.5, "num": [[1.2, 1]], "den": [[0.02, 1]]}, "x")
    coeffs = element_from_table({"num": [9.0, 7.5], "den": [0.02, 1.0]}, "x")
    roots = element_from_table({"gain": 7.5 * 1.2 / 0.02, "zeros": [-1 / 1.2], "poles": [-50.0]}, "x")
    for s in (0.0, 0.5j, 3 + 2j, 40j):
        v = lead_lag(s)
        assert factors(s) == pytest.approx(v, rel=1e-12)
        assert coeffs(s) == pytest.approx(v, rel=1e-12)
        assert roots(s) == pytest.approx(v, rel=1e-12)
    assert lead_lag.dc_gain() == pytest.approx(7.5)
    assert element_from_table(2.0, "x").dc_gain() == 2.0
    q = element_from_table({"gain": 1.0, "zeros": [[-1.0, 2.0], [-1.0, -2.0]]}, "x")
    assert q(0) == pytest.approx(5.0)
    assert isinstance(element_from_table({"exact": True, "drop_poles": [8.5]}, "x"), ExactCrossFeed)


@pytest.mark.parametrize(("data", "message"), [
    ({"c11": 1.0, "c12": 1.0}, "missing diagonal element\\(s\\) c22"),
    ({"c11": {"gain": 1.0, "lead": [1.0], "num": [1.0]}}, "give one form"),
    ({"c11": {"exact": True}}, "a diagonal element is the designer's choice"),
    ({"c11": 1.0, "k12": 1.0}, "unknown key 'k12'"),
    ({"c11": {"gain": 0.0, "lead": [1.0]}}, "the gain is zero"),
    ({"c11": {"gain": 1.0, "num": [[1.0, "a"]]}}, "'num\\[0\\]' must be a non-empty list"),
    ({"c11": {"exact": True, "gain": 2.0}}, "an exact cross-feed takes"),
    ({"c11": {"num": [1.0], "den": [0.0, 0.0]}}, "'den' is the zero polynomial"),
    ({}, "no elements"),
])
def test_malformed_controller_files_are_refused_in_one_line(data, message):
    with pytest.raises(ControllerFileError, match=message) as err:
        controller_from_dict(data, "f.toml")
    assert "\n" not in str(err.value) and str(err.value).startswith("f.toml")


def test_controller_lookup_and_cli_errors(capsys, tmp_path):
    with pytest.raises(ControllerFileError,
                       match=r"nope: no such controller file \(shipped: .*darcy_printed"):
        load_controller("nope")
    assert load_controller("darcy_corrected").n == 2
    code = main(["design", "boksenbom-hood", "--plant", "f86_darcy", "--controller", "darcy_printed",
                 "--cii", "1", "1", "1"])
    err = capsys.readouterr().err
    assert code == 2 and "--controller darcy_printed: gives every element; drop --cii" in err
    f = tmp_path / "c.toml"
    f.write_text("c11 = 1.0\nc22 = 1.0\nc33 = 1.0\n")
    code = main(["design", "boksenbom-hood", "--plant", "f86_darcy", "--controller", str(f)])
    assert code == 2 and "a 3x3 controller for a plant with 2 channels" in capsys.readouterr().err
