"""tools/bench_instructions.py's counting: callgrind dumps between markers, differenced.

The full benchmark builds a second tree and its venv, so it is not run here; this checks the
counting on a pure-Python child that follows the same protocol (a few seconds under
callgrind): a case that runs the same body twice as often must count twice the
instructions per unit, and the fixed cost of a call must cancel.
"""

import importlib.util
import os
import shutil
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")

TOOL = Path(__file__).resolve().parent.parent / "tools" / "bench_instructions.py"

CHILD = """
import gc, json, os, sys
def body():
    return sum(i * i for i in range(50))
def once(n):
    [body() for _ in range(n)]
def twice(n):
    [body() for _ in range(2 * n)]
stray = len(sys.argv) > 1
order = []
for name, work in (("once", once), ("twice", twice)):
    work(5)
    for n in (10, 60, 10):
        gc.collect()
        os.getppid()
        work(n)
        if stray and name == "twice":
            os.getppid()
        os.getppid()
        order.append((name, n))
print(json.dumps(order))
"""


def _tool():
    spec = importlib.util.spec_from_file_location("bench_instructions", TOOL)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_counts_difference_out_the_fixed_cost(tmp_path):
    tool = _tool()
    child = tmp_path / "child.py"
    child.write_text(CHILD)
    out = tool.count([sys.executable, str(child)], {"PYTHONHASHSEED": "0", "PATH": os.environ["PATH"]},
                     tmp_path / "cg")
    once, twice = out["once"], out["twice"]
    assert once["per_unit"] > 1000  # 50 multiplications and additions in the interpreter
    # the same body, twice per unit: twice the instructions per unit, the same fixed cost
    assert twice["per_unit"] == pytest.approx(2 * once["per_unit"], rel=0.01)
    assert abs(twice["fixed"] - once["fixed"]) < 0.05 * once["per_unit"] * once["n1"]
    # the two N1 counts agree: the count is deterministic to a small fraction of a unit
    assert once["spread_per_unit"] < 0.01 * once["per_unit"]


def test_a_stray_marker_is_refused(tmp_path):
    tool = _tool()
    child = tmp_path / "child.py"
    child.write_text(CHILD)
    with pytest.raises(tool.BenchError, match="marker dumps"):
        tool.count([sys.executable, str(child), "stray"], {"PYTHONHASHSEED": "0", "PATH": os.environ["PATH"]},
                   tmp_path / "cg")


def test_a_bad_revision_is_one_line_and_exit_2(capsys):
    tool = _tool()
    assert tool.main(["--before", "no-such-rev-xyz", "--no-jsbsim"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--before" in err and "no-such-rev-xyz" in err
