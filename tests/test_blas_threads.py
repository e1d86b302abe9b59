"""A campaign's design does not depend on BLAS's threads (flightsim.autopilots.threads).

OpenBLAS's results can change in the last bits with its number of threads, and the command
line runs it on one while a script keeps its own. Each campaign scenario is designed and
prepared in two fresh processes, ``OPENBLAS_NUM_THREADS=1`` and ``=2``, and every array the
campaign flies (the law's matrices, the packed model, the trim, the references) must be equal
to the bit. Before flightsim.autopilots.threads, the X-15 law's discrete B differed by 4.7e-25.
"""

from __future__ import annotations

import dataclasses
import os
import pickle
import subprocess
import sys

import numpy as np
import pytest

KERNEL = ["x15-lateral-decoupling", "harv-beta-p", "afti-f16-scas", "f86-glidepath-airspeed"]
STOCK = ["jsbsim-x15-lateral-decoupling", "jsbsim-737-bank-sideslip"]


def arrays(o, pre: str, out: dict, depth: int = 0) -> dict:
    """Every float or int array (and float) reachable from ``o`` through dataclasses, tuples,
    lists and dicts, by path."""
    if depth > 6:
        return out
    if isinstance(o, np.ndarray):
        if o.dtype != object:
            out[pre] = o.copy()
    elif isinstance(o, (list, tuple)):
        for i, v in enumerate(o):
            arrays(v, f"{pre}[{i}]", out, depth + 1)
    elif isinstance(o, dict):
        for k, v in o.items():
            arrays(v, f"{pre}.{k}", out, depth + 1)
    elif dataclasses.is_dataclass(o) and not isinstance(o, type):
        for f in dataclasses.fields(o):
            arrays(getattr(o, f.name), f"{pre}.{f.name}", out, depth + 1)
    elif isinstance(o, float):
        out[pre] = np.array(o)
    return out


def _dump(names: list[str], path: str) -> None:
    from flightsim.campaign import sample as sp
    from flightsim.scenario.discovery import get

    out = {}
    for name in names:
        case = get(name).campaign_case()
        arrays(sp.prepare(case), name, out)
        law = case.autopilot.discrete_law()
        for k in ("A", "B", "C", "D"):
            out[f"{name}.law.{k}"] = np.asarray(getattr(law, k))
    with open(path, "wb") as f:
        pickle.dump(out, f)


def _prepared(names: list[str], threads: int, path) -> dict:
    env = {**os.environ, "OPENBLAS_NUM_THREADS": str(threads), "JSBSIM_DEBUG": "0"}
    code = f"import sys; sys.path.insert(0, {os.path.dirname(__file__)!r}); import test_blas_threads as t; " \
           f"t._dump({names!r}, {str(path)!r})"
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    with open(path, "rb") as f:
        return pickle.load(f)


@pytest.mark.parametrize("names", [KERNEL, STOCK], ids=["kernel", "jsbsim"])
def test_every_prepared_array_is_the_same_on_one_blas_thread_and_two(tmp_path, names):
    one = _prepared(names, 1, tmp_path / "one.pkl")
    two = _prepared(names, 2, tmp_path / "two.pkl")
    assert one.keys() == two.keys() and len(one) > 100
    differ = []
    for k, a in one.items():
        b = two[k]
        nan = a.dtype.kind in "fc"
        if not (a.shape == b.shape and a.dtype == b.dtype and np.array_equal(a, b, equal_nan=nan)):
            differ.append(k)
    assert not differ, differ
