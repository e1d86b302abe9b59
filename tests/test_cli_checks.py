"""Arguments and outputs are checked before anything flies (issue 16 item 3).

Each bad command line gives one line on stderr, names the option, what was expected and what
was found, and exits 2, before a trim or a flight (the output folder is checked first: nothing
is flown, and nothing is written, when it cannot be written).
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from flightsim.cli.main import main
from flightsim.output_checks import OutputPathError, check_log_size, check_output


def _refused(capsys, argv, *words):
    capsys.readouterr()
    assert main(argv) == 2, argv
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err and out == "", (out, err)
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


SIM = ["simulate", "f86", "--duration", "0.5", "--no-rrd"]


@pytest.mark.parametrize("extra, words", [
    (["--dt", "10", "--duration", "1"], ("--dt 10", "no longer than --duration")),
    (["--dt", "0"], ("--dt", "positive", "found 0")),
    (["--dt", "-0.01"], ("--dt", "positive")),
    (["--duration", "0"], ("--duration", "positive")),
    (["--duration", "nan"], ("--duration", "finite")),
    (["--speed-fps", "inf"], ("--speed-fps", "finite")),
    (["--control", "elevator=1e9"], ("--control elevator=1e9", "limits [-25, 15] deg", "found 1e+09 deg")),
    (["--control", "throttle=3"], ("--control throttle=3", "throttle's limits", "found 3")),
    (["--control", "elevator=nan"], ("--control elevator=nan", "finite")),
    (["--control", "flaps=1"], ("--control flaps", "unknown control", "elevator")),
    (["--alpha-deg", "3"], ("--alpha-deg", "no effect without --no-trim")),
])
def test_simulate_arguments(capsys, extra, words):
    _refused(capsys, SIM + extra, *words)


def test_a_log_that_would_not_fit_in_memory_says_its_size(capsys):
    line = _refused(capsys, ["simulate", "f86", "--duration", "1e12", "--no-rrd"],
                    "--duration 1e+12", "would need", "PiB", "available")
    # 1e12 s at 1/120 s: 1.2e14 rows of 82 float64 columns (the F-86's 20 states, 54 outputs,
    # and its 4 inputs twice): 78.7e15 bytes = 69.9 PiB
    assert "69.9 PiB" in line and "82 columns" in line


def test_check_log_size_against_half_the_available_memory():
    avail = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    check_log_size(avail / 8 / 10 / 4, 10, "fits")  # a quarter of what is available
    with pytest.raises(ValueError, match="would need"):
        check_log_size(avail / 8 / 10 * 0.6, 10, "too big")  # 60 %
    with pytest.raises(ValueError, match="would need"):
        check_log_size(float("inf"), 10, "endless")


def test_trim_arguments(capsys):
    _refused(capsys, ["trim", "f86", "--fix", "elevator=100"], "--fix elevator=100", "limits",
             "found 100 deg")
    _refused(capsys, ["trim", "f86", "--speed-fps", "nan"], "--speed-fps", "finite")
    _refused(capsys, ["trim", "f86", "--speed-fps", "-5"], "--speed-fps", "positive")
    # above the envelope's V_max (560 ft/s in aircraft/f86.toml): refused, naming the key
    _refused(capsys, ["trim", "f86", "--speed-fps", "700"], "V_max", "560", "700")
    _refused(capsys, ["trim", "f86", "--speed-fps", "150"], "V_min", "170")
    capsys.readouterr()
    assert main(["trim", "f86", "--speed-fps", "700", "--no-envelope"]) == 0  # asked for
    assert main(["trim", "f86", "--speed-fps", "500"]) == 0  # inside: trims


@pytest.mark.parametrize("argv, words", [
    (SIM + ["--csv", "/proc/x.csv"], ("--csv /proc/x.csv", "can be written")),
    (SIM + ["--csv", "missing/dir/x.csv"], ("--csv missing/dir/x.csv", "no folder 'missing/dir'")),
    (SIM + ["--csv", "/dev/full"], ("--csv /dev/full", "No space left")),
    (["simulate", "f86", "--duration", "0.5", "--rrd", "/proc/x.rrd"], ("--rrd /proc/x.rrd",)),
    (["simulate", "f86", "--duration", "0.5", "--rrd", "nowhere/x.rrd"],
     ("--rrd nowhere/x.rrd", "no folder")),
    (["export-jsbsim", "f86", "-o", "/proc/j"], ("--out /proc/j", "folder")),
    (["design", "falb-wolovich", "--plant", "PLANT", "--png", "/proc/x"], ("--png /proc/x", "folder")),
    (["validate", "--junit", "/proc/j.xml"], ("--junit /proc/j.xml",)),
    (["validate", "--json", "missing/r.json"], ("--json missing/r.json", "no folder")),
    (["fly", "f86-glidepath-airspeed", "--quick", "--no-rrd", "--png", "/proc/x"], ("--png /proc/x",)),
    (["nesc", "1", "--csv", "/proc/c"], ("--csv /proc/c",)),
    (["replay", "REC", "--keep", "/proc/k.rrd"], ("--keep /proc/k.rrd",)),
])
def test_outputs_that_cannot_be_written(capsys, tmp_path, monkeypatch, argv, words):
    monkeypatch.chdir(tmp_path)
    plant = Path(__file__).parent / "data" / "f86_darcy.toml"
    argv = [str(plant) if a == "PLANT" else ("missing.rrd" if a == "REC" else a) for a in argv]
    _refused(capsys, argv, *words)
    assert sorted(p.name for p in tmp_path.iterdir()) == [], "something was written"


def test_check_output_opens_without_changing(tmp_path):
    f = tmp_path / "kept.csv"
    f.write_text("old contents\n")
    assert check_output(f, "--csv") == f
    assert f.read_text() == "old contents\n"  # opened for writing, not truncated
    new = tmp_path / "new.csv"
    check_output(new, "--csv")
    assert not new.exists()  # the probe leaves nothing behind
    check_output("/dev/null", "--csv")
    with pytest.raises(OutputPathError, match="found a folder"):
        check_output(tmp_path, "--csv")
    with pytest.raises(OutputPathError, match="found a file there"):
        check_output(f, "--png", folder=True)
    d = tmp_path / "pngs"
    assert check_output(d, "--png", folder=True).is_dir()  # the named folder itself is made
    assert list(d.iterdir()) == []
    with pytest.raises(OutputPathError, match="parent exists"):
        check_output(tmp_path / "a" / "b", "--png", folder=True)
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        if os.geteuid() != 0:  # root writes anywhere
            with pytest.raises(OutputPathError, match="can be written"):
                check_output(ro / "x.csv", "--csv")
    finally:
        ro.chmod(0o700)
