"""Dispersing an aerodynamic table (``aero.<coef>.tables[<i>]``).

The reference is the same aircraft written two ways: the X-15's Cl_beta as its term
(``aero.Cl.beta``) and as a table over alpha and Mach whose every value is that derivative,
multiplied by beta. The two aircraft are one physics, so a table scaled by 1 + x (relative) or
offset by x (absolute) must fly as the term dispersed the same way, to round-off (the table's
contribution is summed after the terms', so the bits may differ).
"""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path

import numpy as np
import pytest
from flightsim.campaign import dispersions as dp
from flightsim.campaign import report
from flightsim.campaign import sample as sp
from flightsim.core.lookup import T_OFFV
from flightsim.core.model import aircraft_from_dict
from flightsim.core.params import build

NAME = "x15-lateral-decoupling"
ROOT = Path(__file__).resolve().parents[1]
HEAD = {"format": "flightsim-dispersions-1", "scenario": NAME}
ALPHA_DEG = [0.0, 10.0, 20.0, 30.0, 40.0]
MACH = [0.0, 2.0, 4.0, 6.0, 8.0]


@pytest.fixture(scope="module")
def table_case(case):
    data = tomllib.loads((ROOT / "aircraft" / "x15.toml").read_text())
    clb = data["aero"]["Cl"].pop("beta")
    assert clb["unit"] == "1/rad"
    data["aero"]["Cl"]["tables"] = [{
        "inputs": ["alpha", "mach"], "input_units": ["deg", "1"], "breakpoints": [ALPHA_DEG, MACH],
        "values": [[clb["value"]] * len(MACH)] * len(ALPHA_DEG), "multiplier": "beta",
        "source": "test: x15.toml's Cl_beta, written as a table"}]
    params = build(aircraft_from_dict(data, "x15-with-a-Cl-table"))
    return dataclasses.replace(case, params=params)


@pytest.fixture(scope="module")
def table_prep(table_case):
    return sp.prepare(table_case)


def _disp(case, target, mode, value, unit="1"):
    d = {"target": target, "distribution": "constant", "value": value, "mode": mode, "assumed": "test"}
    if mode == "absolute":
        d["unit"] = unit
    return dp.from_dict({**HEAD, "dispersion": [d]}, case, "t.toml")


def _metrics(prep, row) -> dict:
    return {m.name: row[m.name] for m in prep.case.metrics if m.kind != "true"}


@pytest.mark.parametrize("mode, value, unit", [("relative", 0.0, "1"), ("relative", 0.6, "1"),
                                               ("relative", -0.9, "1"), ("absolute", 0.01, "1/rad"),
                                               ("absolute", -1e-4, "1/deg")])
def test_a_dispersed_table_flies_as_the_same_term_dispersed(case, prep, table_case, table_prep, mode,
                                                            value, unit):
    term = prep.fly_sample(_disp(case, "aero.Cl.beta", mode, value, unit), 0, 0)[0]
    table = table_prep.fly_sample(_disp(table_case, "aero.Cl.tables[0]", mode, value, unit), 0, 0)[0]
    a, b = _metrics(prep, term), _metrics(table_prep, table)
    assert a.keys() == b.keys() and len(a) >= 4
    for k in a:
        assert b[k] == pytest.approx(a[k], rel=1e-9, abs=1e-12), k
    assert table["stop_reason"] == term["stop_reason"]
    if value != 0.0:  # and the dispersion moved the flight: not a no-op on both sides
        nominal = _metrics(prep, prep.fly_sample(_disp(case, "aero.Cl.beta", "relative", 0.0), 0, 0)[0])
        assert any(abs(a[k] - nominal[k]) > 1e-6 * max(abs(nominal[k]), 1e-9) for k in a)


def test_a_chunk_flies_the_dispersed_tables_as_each_sample_alone(table_case, table_prep):
    """One compiled call for the chunk (batch.fly_batch) takes each sample's own table values:
    the rows are those of each sample flown alone, and the dispersion moved them."""
    d = {"target": "aero.Cl.tables[0]", "distribution": "normal", "std": 0.3, "mode": "relative",
         "assumed": "test"}
    disp = dp.from_dict({**HEAD, "dispersion": [d]}, table_case, "t.toml")
    chunk = table_prep.fly_chunk(disp, 2, 0, 3)
    alone = [table_prep.fly_sample(disp, 2, k)[0] for k in range(3)]
    assert report.same_rows(chunk, alone)
    assert len({r["beta_step.interaction"] for r in chunk}) == 3


def test_apply_changes_the_tables_values_and_nothing_else(table_case, table_prep):
    disp = _disp(table_case, "aero.Cl.tables[0]", "relative", 0.25)
    si = sp.apply(table_prep, disp, disp.sample(0, 0))
    tabi, tabf = table_prep.arrays.tabi, table_prep.arrays.tabf
    off = int(tabi[0, T_OFFV])
    n = len(ALPHA_DEG) * len(MACH)
    changed = np.flatnonzero(si.arrays.tabf != tabf)
    assert np.array_equal(changed, np.arange(off, off + n))
    assert np.array_equal(si.arrays.tabf[off:off + n], tabf[off:off + n] * 1.25)
    for name in ("pf", "terms", "tabi"):
        assert np.array_equal(getattr(si.arrays, name), getattr(table_prep.arrays, name)), name


@pytest.mark.parametrize("target, why", [("aero.Cl.tables[1]", "has 1 table(s) of Cl"),
                                         ("aero.Cm.tables[0]", "has no table of Cm"),
                                         ("aero.Cl.tables[x]", "no aero term Cl.tables[x]")])
def test_a_table_it_does_not_have_is_one_line(table_case, target, why):
    with pytest.raises(dp.DispersionError) as e:
        _disp(table_case, target, "relative", 0.1)
    msg = str(e.value)
    assert "\n" not in msg and "t.toml" in msg and target in msg and why in msg, msg
    assert "aero.Cl.tables[0]" in msg or "table" in why


def test_the_stock_x15_has_no_table_and_says_so(case):
    with pytest.raises(dp.DispersionError, match=r"has no table of Cl"):
        _disp(case, "aero.Cl.tables[0]", "relative", 0.1)
