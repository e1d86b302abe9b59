"""Errata at run time (issue 17 item 7): the shipped errata file and the commands that report it.

The references are the seeds' printed numbers and closed forms: Table 4.1's qbar S Cy_beta/(m U1)
for Parashar's A[0,0], Parashar's printed roots of Delta(s), python-control's frequency response
for H(s).
"""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest
from flightsim.analysis.coordinate_map import STATE_SETS
from flightsim.autopilots import errata as E
from flightsim.autopilots.plant import PLANTS_DIR, load_plant
from flightsim.cli.main import _DESIGNS, main
from flightsim.core.model import list_aircraft

X15_POLES = ["--poles", "phi=-0.0346,-0.693", "--poles", "beta=-0.346+3.14j,-0.346-3.14j"]


def _run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    assert code == 0, out.err
    return out.out


def test_the_errata_file_has_every_field_and_the_ones_the_issue_names():
    errata = E.load_errata()
    ids = [e.id for e in errata]
    assert len(ids) == len(set(ids))
    for e in errata:
        assert e.source.startswith("ERRATA.md, ") and e.explanation and e.location
        assert e.printed != e.correct, e.id
        assert e.line().startswith(f"erratum: {e.document} {e.location} ") and "\n" not in e.line()
    for need in ("parashar-A00", "parashar-B30", "parashar-eq3.13", "parashar-Delta-s3",
                 "parashar-H-sec4.3", "parashar-F00", "hess-eq16-sign", "hess-eq20-labels",
                 "hess-G1-sign", "hess-afti-zeros", "darcy-c12", "darcy-c22-sign",
                 "darcy-q2-g1-decimals", "darcy-phugoid-zeta", "darcy-eq5-18"):
        assert need in ids
    # the printed values copied as numbers are the seeds' own
    assert E.by_id("parashar-A00").printed == -0.0176076
    assert E.by_id("darcy-c12").printed == -2.045
    assert E.by_id("parashar-A00").correct == pytest.approx(200 * 200 * -1 / (390.4 * 6000), abs=5e-8)


def test_every_context_names_a_command_that_exists():
    methods = {name for name, _ in _DESIGNS}
    seeds = {tomllib.loads(p.read_text()).get("seed") for p in PLANTS_DIR.glob("*.toml")}
    aircraft = set(list_aircraft())
    for e in E.load_errata():
        for ctx in e.reported_by:
            words = ctx.split()
            if words[0] == "linearize":
                assert words[1] in aircraft and words[2] in STATE_SETS, (e.id, ctx)
            else:
                assert words[0] == "design" and words[1] in methods, (e.id, ctx)
                assert len(words) < 3 or words[2] in seeds, (e.id, ctx)


def test_linearize_x15_says_the_thesis_printed_a00_and_gives_the_computed_one(capsys):
    argv = ["linearize", "x15", "--states", "parashar", "--inputs", "aileron,rudder",
            "--outputs", "phi,beta", "--thesis-approximations"]
    text = _run(capsys, *argv)
    line = next(x for x in text.splitlines() if "A[0,0]" in x)
    assert line.startswith("erratum: Parashar sec 4.1")
    assert "printed -0.0176076, correct -0.0170765, computed -0.0170765" in line
    d = json.loads(_run(capsys, *argv, "--json"))
    by = {e["id"]: e for e in d["errata"]}
    assert by["parashar-A00"]["computed"] == pytest.approx(-40000 / (390.4 * 6000), rel=1e-7)
    assert by["parashar-B30"]["computed"] == pytest.approx(200 * 200 * 22.36 * 0.08 / 67199, rel=1e-7)
    # the JSON is still a plant file
    assert load_plant_from_json(d).kind == "ss"


def load_plant_from_json(d):
    from flightsim.autopilots.plant import plant_from_dict

    return plant_from_dict(d)


def test_falb_wolovich_on_the_x15_gives_delta_and_h_and_names_parashars_errors(capsys):
    d = json.loads(_run(capsys, "design", "falb-wolovich", "--plant", "x15_parashar", *X15_POLES,
                        "--json"))
    delta = np.array(d["Delta_s"])
    A = np.array(load_plant("x15_parashar").sys.A)
    # the s^3 term the thesis's Delta(s) = s^4 + P s^2 + Q s omits: -trace(A) = -A[0,0]
    assert delta[1] == pytest.approx(-A[0, 0], rel=1e-12) and delta[1] != 0
    # sec 4.3's printed Delta(s) = s(s - 0.00449)(s + 0.01105 -+ j1.78698), 3-6 digits
    want = np.poly([0.0, 0.00449, -0.01105 + 1.78698j, -0.01105 - 1.78698j]).real
    np.testing.assert_allclose(delta, want, rtol=2e-3, atol=1e-5)
    # H = N / Delta against python-control's frequency response
    sys = load_plant("x15_parashar").sys
    N = np.array(d["H_s_numerators"])
    for s in (0.2j, 1 + 1j, 3j):
        H = np.asarray(sys(s))
        got = np.array([[np.polyval(N[i, j], s) for j in range(2)] for i in range(2)])
        np.testing.assert_allclose(got / np.polyval(delta, s), H, rtol=1e-10)
    ids = {e["id"] for e in d["errata"]}
    assert {"parashar-A00", "parashar-Delta-s3", "parashar-H-sec4.3", "parashar-eq3.13"} <= ids
    text = _run(capsys, "design", "falb-wolovich", "--plant", "x15_parashar", *X15_POLES)
    assert "Delta(s) = s^4 + 0.0176076 s^3" in text
    assert sum(x.startswith("erratum: ") for x in text.splitlines()) == len(d["errata"])


def test_sequential_and_pairing_on_the_afti_name_hess_s_errors(capsys):
    d = json.loads(_run(capsys, "design", "sequential", "--plant", "afti_f16_hess", "--loops",
                        "afti_f16_scas", "--json"))
    ids = {e["id"] for e in d["errata"]}
    assert {"hess-G1-sign", "hess-eq16-sign", "hess-eq20-labels", "hess-afti-zeros"} <= ids
    d = json.loads(_run(capsys, "design", "pairing", "--plant", "afti_f16_hess", "--json"))
    assert "hess-eq16-sign" in {e["id"] for e in d["errata"]}
    # the recomputed zeros the erratum states are the ones the command computes
    z = sorted(complex(*p).real for p in d["transmission_zeros"])
    assert z == pytest.approx([-6.8742, 0.0, 6.9007], abs=5e-5)


def test_a_plant_without_a_seed_gets_no_errata(capsys, tmp_path):
    f = tmp_path / "p.toml"
    f.write_text('A = [[-1.0]]\nB = [[1.0]]\nC = [[1.0]]\n')
    d = json.loads(_run(capsys, "design", "falb-wolovich", "--plant", str(f), "--poles",
                        "y0=-2", "--json"))
    assert d["errata"] == []


def test_context_matching_is_by_whole_words():
    assert E.for_context("design falb-wolovich x15_parashar_copy") == []
    assert {e.id for e in E.for_context("linearize x15 parashar")} >= {"parashar-A00"}
    assert "darcy-c12" in {e.id for e in E.for_context("design boksenbom-hood f86_darcy")}
