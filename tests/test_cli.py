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
    cmd = [exe, *args] if exe else [sys.executable, "-m", "flightsim", *args]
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
    from flightsim.core.model import aircraft_dir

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
            "from flightsim.cli.main import build_parser\n"
            "build_parser('simulate').parse_args(['simulate', 'f86'])\n"
            "build_parser('fly').parse_args(['fly', 'x15-lateral-decoupling'])\n"
            "assert 'control' not in sys.modules, 'python-control was imported'\n"
            "args = build_parser('design').parse_args(['design', 'falb-wolovich', '--plant', 'p.toml'])\n"
            "assert args.method == 'falb-wolovich'\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr


def test_the_command_is_main_then_a_frozen_heap(monkeypatch):
    """``flightsim`` (the console script) runs :func:`main` and returns its status; it then
    freezes the collector's objects, so that the interpreter's exit does not walk them all."""
    import gc
    import tomllib
    from pathlib import Path

    from flightsim.cli import main as cli

    scripts = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts["flightsim"] == "flightsim.cli.main:console_main"
    monkeypatch.setattr(sys, "argv", ["flightsim", "aircraft", "show", "no-such-aircraft"])
    try:
        assert cli.console_main() == 2
        assert gc.get_freeze_count() > 0
    finally:
        gc.unfreeze()


def test_recordings_are_joined_by_merge_when_filter_fails(tmp_path, monkeypatch):
    """Several flights' files become one with ``rerun rrd filter`` (no re-chunking); a tool
    whose filter fails is asked to ``merge`` them instead, and one that cannot do either
    leaves them apart (False)."""
    from flightsim.core.model import load_aircraft
    from flightsim.core.params import build
    from flightsim.core.simulate import simulate
    from flightsim.core.state import make_state
    from flightsim.recording.finished import record_flight_log
    from flightsim.recording.replay import open_recordings
    from flightsim.scenario import join as sr

    real = sr.rerun_command()
    p = build(load_aircraft("f86"))
    ref = p.aircraft.reference
    x0 = make_state(p, V=ref["speed"].value, altitude=1000.0, alpha=ref["alpha"].value,
                    theta=ref["alpha"].value + ref["gamma"].value, controls={"throttle": 0.3})
    log = simulate(p, x0, lambda t: {"throttle": 0.3}, 0.5, 1.0 / 120.0)
    files = []
    for k in range(2):
        files.append(tmp_path / f"{k}.rrd")
        record_flight_log(log, files[-1], properties={"flight": str(k)})
    fake = tmp_path / "rerun"
    fake.write_text("#!/bin/sh\n"
                    f'echo "$@" >> {tmp_path / "calls"}\n'
                    '[ "$2" = filter ] && exit 1\n'
                    f'exec {" ".join(real)} "$@"\n')
    fake.chmod(0o755)
    monkeypatch.setattr(sr, "rerun_command", lambda: [str(fake)])
    assert sr.merge_recordings(files, tmp_path / "one.rrd")
    assert [ln.split()[1] for ln in (tmp_path / "calls").read_text().splitlines()] == ["filter", "merge"]
    assert sorted(r.properties["flight"] for r in open_recordings(tmp_path / "one.rrd")) == ["0", "1"]
    monkeypatch.setattr(sr, "rerun_command", lambda: ["false"])
    assert not sr.merge_recordings(files, tmp_path / "none.rrd")


def test_simulate_keeps_its_summary_and_csv_when_the_recording_fails(tmp_path, monkeypatch, capsys):
    import flightsim.cli.simulate
    from flightsim.cli.main import main
    from flightsim.recording import RecordingError

    def fails(*a, **k):
        raise RecordingError("no space left on device")

    monkeypatch.setattr(flightsim.cli.simulate, "record_simulation", fails)
    monkeypatch.setenv("FLIGHTSIM_RECORD_IN_PROCESS", "1")
    csv = tmp_path / "f86.csv"
    rc = main(["simulate", "f86", "--duration", "0.5", "--csv", str(csv), "--rrd", str(tmp_path / "f86.rrd")])
    out, err = capsys.readouterr()
    assert rc == 1
    assert "s flown" in out and f"wrote {csv}" in out and csv.stat().st_size > 0
    assert err.strip().splitlines() == ["flightsim: error: recording not written: RecordingError: "
                                        "no space left on device"]
