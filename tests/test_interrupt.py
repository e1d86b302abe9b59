"""Clean interruptions (issue 16 item 5).

Ctrl-C (SIGINT to the process group, as a terminal sends it) or SIGTERM (to the process, as
``kill`` sends it) while ``flightsim fly`` flies: one line on stderr (``interrupted [at t = … s];
recording written to …``), exit 130, no traceback; the recording of what was flown is written
and readable; the run's temporary folders are gone. The progress marker polled for is the first
flight's file in the run's temporary recording folder (the subprocess gets its own TMPDIR), so
the signal lands mid-run, after a flight and before the last one. The progress marker is the
first flight's file in the folder the run writes beside its target (``run.rrd.partial-*``).
"""

from __future__ import annotations

import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from flightsim.autopilots.base import Autopilot
from flightsim.cli.main import interrupted_line
from flightsim.core.simulate import FlightInterrupted
from flightsim.recording.process import STALE_AFTER_S, clean_stale_temp_folders, temp_folder
from flightsim.recording.replay import open_recordings

FLIGHTSIM = shutil.which("flightsim") or str(Path(sys.executable).with_name("flightsim"))


def _wait_for(pred, timeout: float, proc=None) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        if proc is not None and proc.poll() is not None:
            return False
        time.sleep(0.05)
    return False


def _interrupt_fly(tmp_path: Path, send) -> tuple[int, str, str, Path, Path]:
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    rrd = tmp_path / "run.rrd"
    env = {**os.environ, "TMPDIR": str(tmp), "CI": "true"}
    proc = subprocess.Popen([FLIGHTSIM, "fly", "f86-glidepath-airspeed", "--quick", "--rrd", str(rrd)],
                            cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        flown = _wait_for(lambda: any(tmp_path.glob("run.rrd.partial-*/000.rrd")), 600, proc)
        assert flown, "no flight was recorded (the run ended or took too long)"
        send(proc)
        out, err = proc.communicate(timeout=180)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    return proc.returncode, out, err, rrd, tmp


def _check(rc, out, err, rrd, tmp):
    assert rc == 130, (rc, err[-3000:])
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err[-3000:]
    assert lines[0].startswith("flightsim: interrupted"), lines[0]
    assert lines[0].endswith(f"recording written to {rrd}"), lines[0]
    recs = open_recordings(rrd)  # what was flown, readable
    # stopped mid-run: each flight says so ("stopped by KeyboardInterrupt", or the recording
    # process's "the run stopped before it ended" when its end never came); stopped while the
    # finished run's file was being placed (the quick form flies its flights in its last
    # moments): the completed run
    runs = [str(r.properties.get("run", "")) for r in recs]
    assert recs and (all("stopped" in r for r in runs)
                     or all(r.properties.get("passed") in ("true", "false") and "stopped" not in run
                            for r, run in zip(recs, runs, strict=True))), runs
    # the run's temporary folders are gone (the recording process's as well)
    assert _wait_for(lambda: not list(tmp.glob("flightsim-*")), 30), list(tmp.iterdir())
    assert not list(rrd.parent.glob("run.rrd.partial-*"))


def test_ctrl_c_during_fly(tmp_path):
    _check(*_interrupt_fly(tmp_path, lambda p: os.killpg(p.pid, signal.SIGINT)))


def test_sigterm_during_fly(tmp_path):
    _check(*_interrupt_fly(tmp_path, lambda p: p.send_signal(signal.SIGTERM)))


def test_the_closed_loop_runner_says_when_it_was_stopped():
    """A Ctrl-C inside a flight comes out as FlightInterrupted carrying the time reached (here an
    autopilot's update is interrupted at its first frame at or after 1.25 s, 100 Hz: t = 1.25 s)."""
    from flightsim.analysis.trim import trim
    from flightsim.closedloop.flight import fly
    from flightsim.core.model import load_aircraft
    from flightsim.core.params import build

    params = build(load_aircraft("f86"))
    tp = trim(params, speed_ft_s=275.0, gamma_deg=-3.0)

    class Stopped(Autopilot):
        def __init__(self):
            super().__init__(["phi"], [], ["aileron"], 100.0)

        def reset(self, op):
            pass

        def update(self, t, m, c):
            if t >= 1.25 - 1e-9:
                raise KeyboardInterrupt
            return [0.0]

    with pytest.raises(FlightInterrupted) as info:
        fly(params, tp, Stopped(), None, 5.0, dt=0.01)
    assert isinstance(info.value, KeyboardInterrupt)
    assert info.value.t_s == pytest.approx(1.25, abs=1e-9)


def test_the_interrupted_line(tmp_path):
    f = tmp_path / "r.rrd"
    f.write_bytes(b"x")
    assert interrupted_line(FlightInterrupted(3.25, [str(f)])) == \
        f"flightsim: interrupted at t = 3.250 s; recording written to {f}"
    assert interrupted_line(KeyboardInterrupt()) == "flightsim: interrupted; no recording"
    gone = FlightInterrupted(1.0, [str(tmp_path / "missing.rrd")])  # named but not there: not claimed
    assert interrupted_line(gone) == "flightsim: interrupted at t = 1.000 s; no recording"
    assert not math.isnan(STALE_AFTER_S)


def test_stale_temporary_folders_of_dead_processes_are_removed(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True, check=True)
    dead_pid = int(dead.stdout)
    old = time.time() - 2 * STALE_AFTER_S
    left = tmp_path / f"flightsim-rrd-{dead_pid}-abc"      # its process gone: removed
    young = tmp_path / f"flightsim-rrd-{dead_pid}-def"     # made just now: kept (for now)
    mine = tmp_path / f"flightsim-rrd-{os.getpid()}-ghi"   # a live process's: kept
    other = tmp_path / "flightsim-something"               # not one of ours: kept
    for d in (left, young, mine, other):
        d.mkdir()
        (d / "000.rrd").write_bytes(b"x")
    for d in (left, mine, other):
        os.utime(d, (old, old))
    removed = clean_stale_temp_folders(root=str(tmp_path))
    assert removed == [str(left)]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in (young, mine, other))
    made = Path(temp_folder("rrd"))
    try:
        assert made.name.startswith(f"flightsim-rrd-{os.getpid()}-")
    finally:
        made.rmdir()


# --- open-loop simulate: flown in compiled chunks, so Ctrl-C lands between two -------------------
_SIMULATE_WITH_MARKER = """
import sys
import time
from pathlib import Path
from flightsim.core import integrate
from flightsim.cli.main import console_main
run, calls, marker = integrate.rk4_run, [0], Path(sys.argv[1])
def marked(*a):  # the real kernel; a file says the flight is under way (after 2 chunks), and the
    calls[0] += 1  # chunks after that wait a little (time for the signal to land mid-flight)
    if calls[0] == 3:
        marker.write_text("flying")
    if calls[0] >= 3:
        time.sleep(0.5)
    return run(*a)
integrate.rk4_run = marked
sys.argv = ["flightsim"] + sys.argv[2:]
sys.exit(console_main())
"""


@pytest.mark.parametrize("how", ["SIGINT", "SIGTERM"])
def test_ctrl_c_during_simulate_keeps_what_was_flown(tmp_path, how):
    marker, rrd = tmp_path / "flying", tmp_path / "sim.rrd"
    env = {**os.environ, "CI": "true"}
    proc = subprocess.Popen([sys.executable, "-c", _SIMULATE_WITH_MARKER, str(marker), "simulate", "f86",
                             "--duration", "4000", "--dt", "0.05", "--gamma-deg", "0",
                             "--altitude-ft", "10000", "--speed-fps", "400", "--rrd", str(rrd)],
                            cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        assert _wait_for(marker.exists, 600, proc), proc.communicate()[1][-3000:]
        if how == "SIGINT":
            os.killpg(proc.pid, signal.SIGINT)
        else:
            proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=180)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130, err[-3000:]
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err[-3000:]
    # interrupted after two or more whole chunks of 4096 steps of 0.05 s (204.8 s each)
    head, _, where = lines[0].partition("; ")
    assert head.startswith("flightsim: interrupted at t = "), lines[0]
    t = float(head.split("= ")[1].split()[0])
    assert t >= 2 * 4096 * 0.05 - 1e-6 and t < 4000, lines[0]
    assert where == f"recording written to {rrd}", lines[0]
    rec = open_recordings(rrd)[0]
    assert rec.properties["status"].startswith("interrupted"), rec.properties["status"]
    t_rec, _ = rec.series("/log/states")
    assert t_rec[-1] == pytest.approx(t, abs=1e-3)


def test_simulate_is_the_same_bits_whatever_its_chunks(monkeypatch):
    """The open-loop flight in compiled chunks of 4096 steps, of 7 steps and in one call: identical
    states and outputs, bit for bit (the model is autonomous; each chunk starts from the last row)."""
    import numpy as np
    from flightsim.analysis.trim import trim
    from flightsim.core import simulate as sim
    from flightsim.core.model import load_aircraft
    from flightsim.core.params import build

    params = build(load_aircraft("f86"))
    tp = trim(params, speed_ft_s=400.0, gamma_deg=0.0)
    logs = []
    for steps in (4096, 7, 10**9):
        monkeypatch.setattr(sim, "INTERRUPT_STEPS", steps)
        logs.append(sim.simulate(params, tp.x, tp.u, 30.0, 1 / 120))
    for log in logs[1:]:
        assert log.status == logs[0].status and len(log) == len(logs[0]) == 3601
        assert np.array_equal(log.X.view(np.uint64), logs[0].X.view(np.uint64))
        assert np.array_equal(log.Y.view(np.uint64), logs[0].Y.view(np.uint64))


def test_simulate_interrupted_carries_its_log(monkeypatch):
    """A Ctrl-C in the third compiled call: FlightInterrupted at the end of the second chunk, with
    the log of the rows flown (the end of chunk two), status interrupted."""
    from flightsim.analysis.trim import trim
    from flightsim.core import integrate
    from flightsim.core import simulate as sim
    from flightsim.core.model import load_aircraft
    from flightsim.core.params import build

    params = build(load_aircraft("f86"))
    tp = trim(params, speed_ft_s=400.0, gamma_deg=0.0)
    run, calls = integrate.rk4_run, [0]

    def stop_third(*a):
        calls[0] += 1
        if calls[0] == 3:
            raise KeyboardInterrupt
        return run(*a)

    monkeypatch.setattr(integrate, "rk4_run", stop_third)
    monkeypatch.setattr(sim, "INTERRUPT_STEPS", 100)
    with pytest.raises(FlightInterrupted) as info:
        sim.simulate(params, tp.x, tp.u, 30.0, 0.01)
    exc = info.value
    assert exc.t_s == pytest.approx(2.0, abs=1e-12)
    assert len(exc.log) == 201 and exc.log.status.startswith("interrupted")
    assert exc.log.t[-1] == pytest.approx(2.0, abs=1e-12)


def test_sigkill_leaves_what_was_recorded_beside_the_target(tmp_path):
    """SIGKILL of the whole process group (the command and its recording process) mid-run: the
    flights recorded so far are readable in ``run.rrd.partial-*`` beside the target, and no
    temporary folder is left in the temporary directory (there is none to leave)."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    rrd = tmp_path / "run.rrd"
    env = {**os.environ, "TMPDIR": str(tmp), "CI": "true"}
    proc = subprocess.Popen([FLIGHTSIM, "fly", "f86-glidepath-airspeed", "--quick", "--rrd", str(rrd)],
                            cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True)
    try:
        # the second flight's file begun: the first one's is whole (they are written in turn)
        second = lambda: list(tmp_path.glob("run.rrd.partial-*/001.rrd"))  # noqa: E731
        assert _wait_for(second, 600, proc), "no flight was recorded (the run ended or took too long)"
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == -signal.SIGKILL
    partial = list(tmp_path.glob("run.rrd.partial-*"))
    assert len(partial) == 1 and not rrd.exists()
    files = sorted(partial[0].glob("[0-9][0-9][0-9].rrd"))
    assert files
    recs = open_recordings(files[0])  # the first flight, whole (written before the kill)
    assert recs and recs[0].columns[("/log/states", "Scalars:scalars")].t_ns.size > 1
    assert not [p for p in tmp.iterdir() if p.name.startswith("flightsim-")], list(tmp.iterdir())
