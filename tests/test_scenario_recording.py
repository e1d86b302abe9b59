"""A scenario's recording: written by a second process (Rerun imported there, each flight
written while the run flies on), identical to one written in process; failures there come back
as clear errors; a run that stops or fails, or a parent that dies, still leaves what was flown."""

from __future__ import annotations

import os
import subprocess
import sys
import time

import numpy as np
import pytest
from flightsim.recording import RecordingError
from flightsim.recording.process import RecordingProcess
from flightsim.recording.replay import open_recordings
from flightsim.scenario.base import RunOptions, Scenario
from flightsim.scenario.discovery import get
from flightsim.scenario.recording import RunRecording, _child_open


def _series(path):
    out = {}
    for r in open_recordings(path):
        for k, c in r.columns.items():
            out[(r.properties["flight"], k)] = (c.t_ns, c.values)
    return out


@pytest.fixture(scope="module")
def f86_quick(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("rec")
    opts = RunOptions(quick=True, rrd=tmp / "proc.rrd")
    result = get("f86-glidepath-airspeed").execute(opts)
    assert result.error is None and result.recording == [str(tmp / "proc.rrd")]
    return result, opts, tmp


def test_the_recording_process_writes_what_this_process_would(f86_quick):
    result, opts, tmp = f86_quick
    here = RunRecording(result.name, RunOptions(quick=True, rrd=tmp / "here.rrd"))  # no process: here
    files, notes = here.finish(result.record, result.markdown(), {"passed": result.passed})
    assert files == [tmp / "here.rrd"] and not notes
    a, b = _series(tmp / "proc.rrd"), _series(tmp / "here.rrd")
    assert set(a) == set(b) and len({k[0] for k in a}) == len(result.record)
    for k in a:
        np.testing.assert_array_equal(a[k][0], b[k][0], err_msg=str(k))
        np.testing.assert_array_equal(a[k][1], b[k][1], err_msg=str(k))
    # the summary and the verdict, sent there when the run ended, are each flight's as here
    assert _ends(tmp / "proc.rrd") == _ends(tmp / "here.rrd")


def _ends(path):
    """Each flight's summary and properties (but the versions), by flight."""
    return {r.properties["flight"]: (r.texts, {k: v for k, v in r.properties.items() if k != "versions"})
            for r in open_recordings(path)}


def _jobs(result):
    from flightsim.scenario.jobs import recording_job
    from flightsim.scenario.refly import run_properties

    base = run_properties(result.name, RunOptions(quick=True))
    return [recording_job(rf, result.name, base) for rf in result.record]


@pytest.mark.parametrize("written", ["before the end", "after the end"])
def test_a_runs_file_is_joined_as_its_flights_come(f86_quick, tmp_path, monkeypatch, written):
    """Each flight is closed once written and joined into the run's file at once; the summary
    and verdict follow as a continuation of each recording (or, for a flight not written yet
    when the run ends, go in with it): one file, each flight once, with the end's summary and
    properties, and no merge at the end."""
    import flightsim.scenario.join as join
    import flightsim.scenario.writer as sw

    result, _, _ = f86_quick
    monkeypatch.setattr(join, "merge_recordings", lambda *a: pytest.fail("merged at the end"))
    w = sw.FlightWriter(tmp_path / "run.rrd")
    if written == "after the end":
        write = sw.write_job

        def late(job, path):
            while w._end is None:
                time.sleep(0.005)
            return write(job, path)

        monkeypatch.setattr(sw, "write_job", late)
    jobs = _jobs(result)
    for k, job in enumerate(jobs):
        w.add(k, job)
    if written == "before the end":
        deadline = time.monotonic() + 60.0
        while len(w._ids) < len(jobs) and time.monotonic() < deadline:
            time.sleep(0.01)
    files, notes = w.finish(None, "# the end", {"passed": True, "run": "completed"})
    # held until the end came, the first flight got a continuation; the others, still queued, not
    assert w._with_end == (set(range(1, len(jobs))) if written == "after the end" else set())
    assert files == [str(tmp_path / "run.rrd")] and not notes
    ends = _ends(tmp_path / "run.rrd")
    assert sorted(ends) == sorted(rf.label for rf in result.record)
    for texts, props in ends.values():
        assert texts == {"/summary": "# the end"}
        assert (props["passed"], props["run"], props["status"]) == ("true", "completed", "completed")
    assert len(open_recordings(tmp_path / "run.rrd")) == len(result.record)
    assert not list(tmp_path.glob("flightsim-rrd-*"))
    # the viewer makes each recording active as the file announces it: the last one announced
    # is the run's first flight, the one it opens on
    announced = _announced(tmp_path / "run.rrd")
    assert set(announced) == set(w._ids.values()) and announced[-1] == w._ids[0], announced


def _announced(path) -> list[str]:
    """The recording ids of a file's StoreInfo messages, in the file's order (``rerun rrd print``)."""
    import re

    from flightsim.scenario.join import rerun_command

    out = subprocess.run([*rerun_command(), "rrd", "print", str(path)], capture_output=True, text=True,
                         timeout=120).stdout
    return re.findall(r'StoreId\(\s*Recording,\s*"[^"]*",\s*"([^"]+)"', out)


def test_without_the_joiner_the_flights_are_merged_at_the_end(f86_quick, tmp_path, monkeypatch):
    import flightsim.scenario.writer as sw

    result, _, _ = f86_quick

    def no_tool(out):
        raise OSError("no rerun tool")

    monkeypatch.setattr(sw, "Joiner", no_tool)
    w = sw.FlightWriter(tmp_path / "run.rrd")
    for k, job in enumerate(_jobs(result)):
        w.add(k, job)
    files, _ = w.finish(None, "# merged", {"passed": False})
    assert files == [str(tmp_path / "run.rrd")]
    ends = _ends(tmp_path / "run.rrd")
    assert len(ends) == len(result.record)
    assert all(t == {"/summary": "# merged"} and p["passed"] == "false" for t, p in ends.values())


def test_the_recording_process_writes_without_the_dynamics(f86_quick):
    """It is sent plain rows (FlightRows): writing a run's flights never imports numba there,
    so it is ready in two thirds of the time (a short command waits for it at its end)."""
    result, opts, tmp = f86_quick
    with RecordingProcess() as p:
        run = RunRecording(result.name, RunOptions(quick=True, rrd=tmp / "bare.rrd"), process=p)
        for rf in result.record:
            run.add(rf)
        files, notes = run.finish(result.record, result.markdown(), {"passed": result.passed})
        loaded = p.call(eval, "sorted(m for m in ('numba', 'flightsim.core.params', "
                              "'flightsim.core.dynamics', 'flightsim.core.simulate') "
                              "if m in __import__('sys').modules)")
    assert files == [tmp / "bare.rrd"] and not notes and loaded == []
    assert _series(tmp / "bare.rrd").keys() == _series(tmp / "proc.rrd").keys()


def test_in_process_on_request(monkeypatch, tmp_path):
    monkeypatch.setenv("FLIGHTSIM_RECORD_IN_PROCESS", "1")
    import flightsim.recording.process as rp

    def refuse(*a, **k):
        raise AssertionError("no recording process was asked for")

    monkeypatch.setattr(rp, "RecordingProcess", refuse)
    r = get("f86-glidepath-airspeed").execute(RunOptions(quick=True, rrd=tmp_path / "x.rrd"))
    assert r.error is None and r.recording == [str(tmp_path / "x.rrd")]


def test_an_error_in_the_process_comes_back_and_it_goes_on():
    with RecordingProcess() as p:
        with pytest.raises(RecordingError, match="ValueError: invalid literal"):
            p.call(int, "x")
        with pytest.raises(RecordingError, match="ModuleNotFoundError"):  # not importable there
            p.call(_here, 3)
        assert p.call(int, "42") == 42  # still serving
        assert p.alive


def test_the_warm_up_leaves_nothing_behind(tmp_path, monkeypatch):
    """The process writes a throw-away recording first (Rerun's first-use costs, paid while the
    parent designs), in a temporary folder of its own that it removes."""
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    with RecordingProcess() as p:
        # nothing may be sent before the warm-up starts (a waiting message skips it): its folder
        # appearing, then going, is the marker polled for (bounded), not a fixed sleep
        ask = "__import__('flightsim.scenario.recording').scenario.recording._WARMED"
        end = time.monotonic() + 120.0
        while not list(tmp_path.glob("flightsim-warm-*")) and time.monotonic() < end:
            time.sleep(0.005)
        while list(tmp_path.glob("flightsim-warm-*")) and time.monotonic() < end:
            time.sleep(0.05)
        assert p.call(eval, ask)
    assert list(tmp_path.iterdir()) == []


def test_the_command_starts_the_process_before_numpy():
    """``flightsim fly NAME`` starts the recording process first thing: the module that starts
    it imports only the standard library (NumPy alone is 50 ms, the aircraft model with numba
    a quarter of a second), so Rerun's import over there starts at once."""
    code = ("import sys\n"
            "import flightsim.cli.main\n"
            "from flightsim.recording.process import prestart, take_prestarted\n"
            "prestart()\n"
            "assert 'numpy' not in sys.modules, sorted(m for m in sys.modules if 'numpy' in m)[:3]\n"
            "p = take_prestarted()\n"
            "assert p.call(int, '5') == 5\n"
            "p.close()\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]


def _here(x):
    return x


def test_a_dead_process_is_a_clear_error():
    p = RecordingProcess()
    p._proc.kill()
    p._proc.wait()
    with pytest.raises(RecordingError, match="went away"):
        p.call(int, "1")
    p.close()


@pytest.mark.skipif(bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")),
                    reason="a display would open a real viewer window")
def test_spawn_without_a_display_still_writes_the_file(tmp_path):
    """``--spawn --rrd``: with no display the viewer cannot start; the file is written all the same."""
    from flightsim.recording.targets import DEFAULT_GRPC_URL, viewer_listening

    if viewer_listening(DEFAULT_GRPC_URL, 0.2):
        pytest.skip("a Rerun viewer is already listening on the default port")
    out = tmp_path / "s.rrd"
    r = get("f86-glidepath-airspeed").execute(RunOptions(quick=True, rrd=out, spawn=True))
    assert r.error is None and r.recording == [str(out)], r.notes
    assert any("did not start" in n for n in r.notes)
    assert len([x for x in open_recordings(out) if x.properties["kind"] == "scenario"]) == len(r.record)


def test_a_recording_process_that_died_is_replaced_by_this_one(f86_quick, tmp_path):
    result, _, _ = f86_quick
    out = tmp_path / "fallback.rrd"
    p = RecordingProcess()
    rec = RunRecording(result.name, RunOptions(quick=True, rrd=out), p)
    rec.add(result.record[0])  # sent there, then the process dies with it half written
    p._proc.kill()
    p._proc.wait()
    files, notes = rec.finish(result.record, result.markdown(), {"passed": result.passed})
    p.close()
    assert files == [out] and any("recording process stopped" in n for n in notes)
    got = [r for r in open_recordings(out) if r.properties["kind"] == "scenario"]
    assert sorted(r.properties["flight"] for r in got) == sorted(rf.label for rf in result.record)


def test_flights_are_written_there_while_the_run_goes_on(f86_quick, tmp_path):
    """A flight handed over is begun in the recording process at once, not when the run ends;
    the verdict and summary sent at the end reach every flight's recording."""
    result, _, _ = f86_quick
    out = tmp_path / "early.rrd"
    with RecordingProcess() as p:
        rec = RunRecording(result.name, RunOptions(quick=True, rrd=out), p)
        rec.add(result.record[0])
        rec.add(result.record[1])
        rec.add(result.record[0])  # again: nothing more
        assert p.call(_child_open, rec._id) == [0, 1]
        assert not out.exists()
        files, _ = rec.finish(result.record[:2], "# the summary", {"passed": True})
        assert p.call(_child_open, rec._id) == []
    assert files == [out]
    got = [r for r in open_recordings(out) if r.properties["kind"] == "scenario"]
    assert sorted(r.properties["flight"] for r in got) == sorted(rf.label for rf in result.record[:2])
    assert all(r.properties["passed"] == "true" and r.texts["/summary"] == "# the summary" for r in got)


class _Stops(Scenario):
    """Records the flights it is given, then stops with ``exc``."""

    name = "stops-midway"
    title = "stops midway"

    def __init__(self, flights, exc):
        self.flights, self.exc = flights, exc

    def run(self, options):
        res = self.new_result()
        for rf in self.flights:
            res.record_flight(rf.label, rf.flight, rf.channels, rf.baseline)
        raise self.exc


@pytest.mark.parametrize("where", ["process", "here"])
def test_a_run_stopped_by_ctrl_c_keeps_what_it_recorded(f86_quick, tmp_path, monkeypatch, where):
    result, _, _ = f86_quick
    if where == "here":
        monkeypatch.setenv("FLIGHTSIM_RECORD_IN_PROCESS", "1")
    out = tmp_path / "stopped.rrd"
    with pytest.raises(KeyboardInterrupt):
        _Stops(result.record[:2], KeyboardInterrupt()).execute(RunOptions(quick=True, rrd=out))
    got = [r for r in open_recordings(out) if r.properties["kind"] == "scenario"]
    assert sorted(r.properties["flight"] for r in got) == sorted(rf.label for rf in result.record[:2])
    assert all(r.properties["passed"] == "false" and r.properties["run"] == "stopped by KeyboardInterrupt"
               and r.properties["status"] == "completed" for r in got)
    assert "The run was stopped" in got[0].texts["/summary"]


def test_a_run_that_fails_keeps_what_it_recorded(f86_quick, tmp_path):
    result, _, _ = f86_quick
    out = tmp_path / "failed.rrd"
    r = _Stops(result.record[:1], RuntimeError("boom")).execute(RunOptions(quick=True, rrd=out))
    assert r.error == "RuntimeError: boom" and r.recording == [str(out)]
    (got,) = [x for x in open_recordings(out) if x.properties["kind"] == "scenario"]
    assert got.properties["run"] == "failed: RuntimeError: boom" and got.properties["passed"] == "false"
    assert "**The run failed**: RuntimeError: boom" in got.texts["/summary"]


def test_the_recording_outlives_a_parent_that_dies(tmp_path):
    """The parent killed mid-run (no Ctrl-C handler ran): the recording process still closes and
    places what it was sent."""
    out = tmp_path / "orphan.rrd"
    script = tmp_path / "dies.py"
    script.write_text(
        "import os, sys\n"
        "from pathlib import Path\n"
        "from flightsim.scenario.base import RunOptions\n"
        "from flightsim.scenario.discovery import get\n"
        "from flightsim.recording.process import RecordingProcess\n"
        "from flightsim.scenario.recording import RunRecording, _child_open\n"
        "res = get('f86-glidepath-airspeed').execute(RunOptions(quick=True))\n"
        "p = RecordingProcess()\n"
        f"rec = RunRecording(res.name, RunOptions(quick=True, rrd=Path({str(out)!r})), p)\n"
        "rec.add(res.record[0])\n"
        "assert p.call(_child_open, rec._id) == [0]\n"
        "os._exit(3)\n")
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 3, proc.stderr
    deadline = time.monotonic() + 60
    while not out.exists() and time.monotonic() < deadline:
        time.sleep(0.1)
    time.sleep(0.5)  # the move is atomic; let the process exit
    (got,) = [r for r in open_recordings(out) if r.properties["kind"] == "scenario"]
    assert got.properties["run"] == "the run stopped before it ended"
    assert got.properties["status"] == "completed"


class _Records(Scenario):
    """Records the flights it is given and passes."""

    name = "records"
    title = "records"

    def __init__(self, flights):
        self.flights = flights

    def run(self, options):
        res = self.new_result()
        for rf in self.flights:
            res.record_flight(rf.label, rf.flight, rf.channels, rf.baseline)
        return res


def test_a_recording_that_cannot_be_written_is_not_a_success(f86_quick, tmp_path, monkeypatch, capsys):
    import argparse

    from flightsim.scenario.base import add_run_arguments, run_and_report

    result, _, _ = f86_quick

    def full(self, *a, **k):
        raise RecordingError("no space left on device")

    monkeypatch.setattr(RunRecording, "finish", full)
    monkeypatch.setenv("FLIGHTSIM_RECORD_IN_PROCESS", "1")
    ap = argparse.ArgumentParser()
    add_run_arguments(ap)
    args = ap.parse_args(["--quick", "--rrd", str(tmp_path / "x.rrd")])
    rc = run_and_report(_Records(result.record[:1]), args)
    out, err = capsys.readouterr()
    assert rc == 1
    assert "records: PASSED" in out  # the metrics and verdict still print
    assert err.strip().splitlines() == ["flightsim: error: recording not written: RecordingError: "
                                        "no space left on device"]


def test_one_recording_error_for_the_recorder_the_process_and_replay():
    """Issue 15 item 6: one RecordingError, defined once, raised by the recording process, the
    recorder and replay alike (a ValueError: a recording that cannot be written or read)."""
    import flightsim.recording as package
    from flightsim.recording import process, recorder, replay, streaming

    for mod in (process, recorder, replay, streaming):
        assert mod.RecordingError is package.RecordingError
    assert RecordingError is package.RecordingError and issubclass(RecordingError, ValueError)
    with RecordingProcess() as p, pytest.raises(package.RecordingError, match="ZeroDivisionError"):
        p.call(divmod, 1, 0)
