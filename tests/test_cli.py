"""The command line, run as a user would: the installed console script, from outside the repository."""

from __future__ import annotations

import csv
import json
import shutil
import subprocess
import sys

import pytest


def _run(args, cwd):
    exe = shutil.which("flightsim")
    cmd = [exe, *args] if exe else [sys.executable, "-m", "flightsim.cli", *args]
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=300)


def test_aircraft_list_and_show_from_outside_the_repo(tmp_path):
    r = _run(["aircraft", "list"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert "f86" in r.stdout and "x15" in r.stdout
    r = _run(["aircraft", "show", "x15", "--json"], tmp_path)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["quantities"]["mass.mass"]["value"] == 390.4


def test_simulate_writes_csv_and_rrd(tmp_path):
    r = _run(["simulate", "f86", "--duration", "2", "--csv", "f.csv", "--rrd", "f.rrd"], tmp_path)
    assert r.returncode == 0, r.stderr
    with open(tmp_path / "f.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0][0] == "t [s]" and "alpha [rad]" in rows[0]
    assert len(rows) == 1 + 241
    assert (tmp_path / "f.rrd").stat().st_size > 1000


@pytest.mark.parametrize("args,text", [
    (["aircraft", "show", "no-such-plane"], "no such aircraft"),
    (["simulate", "f86", "--control", "flaps=3"], "unknown control"),
])
def test_bad_input_exits_2_with_one_line(tmp_path, args, text):
    r = _run(args, tmp_path)
    assert r.returncode == 2
    assert text in r.stderr
    assert "Traceback" not in r.stderr


def test_bad_aircraft_file_exits_2(tmp_path):
    from flightsim.model import aircraft_dir

    text = (aircraft_dir() / "f86.toml").read_text()
    assert 'mass = { value = 15500.0, unit = "lbm"' in text
    bad = tmp_path / "bad.toml"
    good = 'mass = { value = 15500.0, unit = "lbm"'
    bad.write_text(text.replace(good, 'mass = { value = -1.0, unit = "lbm"'))
    r = _run(["aircraft", "show", str(bad)], tmp_path)
    assert r.returncode == 2
    assert "bad.toml: key 'mass.mass'" in r.stderr


def test_parsing_a_command_does_not_import_python_control():
    """Only ``design`` needs its method modules to parse (they import python-control, about a
    second); every other command's parser is built without them, and the design methods are
    all there when ``design`` is asked for."""
    import subprocess
    import sys

    code = ("import sys\n"
            "from flightsim.cli import build_parser\n"
            "build_parser('simulate').parse_args(['simulate', 'f86'])\n"
            "build_parser('fly').parse_args(['fly', 'x15-lateral-decoupling'])\n"
            "assert 'control' not in sys.modules, 'python-control was imported'\n"
            "args = build_parser('design').parse_args(['design', 'falb-wolovich', '--plant', 'p.toml'])\n"
            "assert args.method == 'falb-wolovich'\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
