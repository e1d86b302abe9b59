"""Robustness requirements (validate --campaign): the Clopper-Pearson judgement against scipy's
exact binomial interval, the smallest campaign that can show a requirement, JUnit output."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import scipy.stats
from flightsim.campaign import requirements as rq
from flightsim.scenario.campaign import CampaignCase, CampaignMetric, CampaignRequirement


def _case(reqs):
    metrics = [CampaignMetric("a.interaction", "%", 2.0), CampaignMetric("b.tracking", "%", 5.0),
               CampaignMetric("completed", kind="true")]
    return CampaignCase("synthetic", None, None, None, 0.005, 1.0, [], metrics, dict, requirements=reqs)


def _table(tmp_path, inter, track, done):
    t = pa.table({"sample": np.arange(len(inter)), "a.interaction": inter, "b.tracking": track,
                  "completed": done, "passed": (np.asarray(inter) <= 2) & (np.asarray(track) <= 5) & done})
    p = tmp_path / "samples.parquet"
    pq.write_table(t, p)
    return p


@pytest.mark.parametrize("p, conf", [(0.95, 0.95), (0.99, 0.95), (0.9, 0.9), (0.5, 0.95)])
def test_samples_needed_is_the_smallest_n_whose_all_pass_lower_bound_reaches_p(p, conf):
    n = rq.samples_needed(p, conf)

    def low(m):  # scipy's exact (Clopper-Pearson) interval with every sample in the event
        return scipy.stats.binomtest(m, m).proportion_ci(confidence_level=conf, method="exact").low

    assert low(n) >= p > low(n - 1)


def test_requirements_judged_on_the_lower_clopper_pearson_bound(tmp_path):
    rng = np.random.default_rng(1)
    n = 400
    inter = np.where(rng.random(n) < 0.03, 3.0, 1.0)  # 3 % over the 2 % limit
    inter[5] = np.nan  # a non-finite metric is out of its limit
    track = np.where(rng.random(n) < 0.5, 6.0, 1.0)
    done = np.ones(n, dtype=bool)
    done[7] = False
    path = _table(tmp_path, inter, track, done)
    reqs = [CampaignRequirement("inter", 0.9, ["a.interaction", "completed"]),
            CampaignRequirement("inter own limit", 0.9, ["a.interaction"], limit=0.5),
            CampaignRequirement("pass", 0.4),
            CampaignRequirement("strict", 0.999, ["a.interaction"])]
    res = {r.name: r for r in rq.check(path, _case(reqs))}
    k = int(np.sum((inter <= 2) & done))
    ci = scipy.stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="exact")
    r = res["inter"]
    assert (r.k, r.n) == (k, n) and r.ci == pytest.approx((ci.low, ci.high), abs=1e-12)
    assert r.verdict == ("pass" if ci.low >= 0.9 else "fail") == "pass"
    assert res["inter own limit"].k == 0 and res["inter own limit"].verdict == "fail"
    assert "refuted" in res["inter own limit"].text
    kp = int(np.sum((inter <= 2) & (track <= 5) & done))
    assert res["pass"].k == kp
    # 0.999 needs 3,688 samples all passing; the upper bound with ~12 failures is below it
    assert res["strict"].verdict == "fail" and "refuted" in res["strict"].text


def test_a_small_campaign_is_too_few_samples_not_a_failure(tmp_path):
    path = _table(tmp_path, np.ones(20), np.ones(20), np.ones(20, dtype=bool))
    (r,) = rq.check(path, _case([CampaignRequirement("p", 0.95)]))
    assert r.k == 20 and r.verdict == "too few samples" and "at least 72" in r.text
    xml = ET.fromstring(rq.junit_xml({"synthetic": [r]}))
    case = xml.find("testsuite/testcase")
    assert case.get("name") == "p" and case.find("skipped") is not None
    assert xml.get("skipped") == "1" and xml.get("failures") == "0"


def test_an_unknown_metric_in_a_requirement_names_it(tmp_path):
    path = _table(tmp_path, np.ones(3), np.ones(3), np.ones(3, dtype=bool))
    with pytest.raises(ValueError, match="no metric 'nope'"):
        rq.check(path, _case([CampaignRequirement("p", 0.5, ["nope"])]))


@pytest.mark.slow  # one local cluster and a 12-sample X-15 campaign: ~40 s
def test_validate_campaign_command_line_writes_junit_per_requirement(tmp_path):
    exe = str(Path(sys.executable).with_name("flightsim"))
    junit = tmp_path / "r.xml"
    r = subprocess.run([exe, "validate", "--campaign", "x15-lateral-decoupling", "-n", "12", "--workers", "1",
                        "--out", str(tmp_path / "c"), "--junit", str(junit), "--json"],
                       capture_output=True, text=True, timeout=900)
    assert r.returncode in (0, 1), r.stderr
    data = json.loads(r.stdout)
    reqs = data["campaigns"]["x15-lateral-decoupling"]["requirements"]
    assert [q["name"] for q in reqs] == ["P(interaction <= 2 %) >= 0.95", "P(pass) >= 0.95"]
    rows = pq.read_table(data["campaigns"]["x15-lateral-decoupling"]["table"]).to_pylist()
    k = sum(x["passed"] for x in rows)
    assert reqs[1]["k"] == k and reqs[1]["n"] == 12
    # 12 samples can show no 0.95: too few, or refuted when the upper bound is below 0.95
    hi = scipy.stats.binomtest(k, 12).proportion_ci(method="exact").high
    assert reqs[1]["verdict"] == ("fail" if hi < 0.95 else "too few samples")
    assert r.returncode == (1 if any(q["verdict"] == "fail" for q in reqs) else 0)
    suite = ET.parse(junit).getroot().find("testsuite")
    assert suite.get("name") == "x15-lateral-decoupling.campaign"
    assert [c.get("name") for c in suite.findall("testcase")] == [q["name"] for q in reqs]
    assert math.isclose(float(suite.get("time")), data["campaigns"]["x15-lateral-decoupling"]["wall_s"],
                        abs_tol=1e-3)
