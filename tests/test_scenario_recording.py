"""A scenario's recording: written by a second process (Rerun imported there while the run
flies), identical to one written in process; failures there come back as clear errors."""

from __future__ import annotations

import os

import numpy as np
import pytest
from flightsim.replay import open_recordings
from flightsim.scenario import RunOptions, get
from flightsim.scenario_recording import RecordingError, RecordingProcess, recording_jobs, write_jobs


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
    files, notes = write_jobs(recording_jobs(result, opts), tmp / "here.rrd")
    assert files == [str(tmp / "here.rrd")] and not notes
    a, b = _series(tmp / "proc.rrd"), _series(tmp / "here.rrd")
    assert set(a) == set(b) and len({k[0] for k in a}) == len(result.record)
    for k in a:
        np.testing.assert_array_equal(a[k][0], b[k][0], err_msg=str(k))
        np.testing.assert_array_equal(a[k][1], b[k][1], err_msg=str(k))


def test_in_process_on_request(monkeypatch, tmp_path):
    monkeypatch.setenv("FLIGHTSIM_RECORD_IN_PROCESS", "1")
    import flightsim.scenario_recording as sr

    def refuse(*a, **k):
        raise AssertionError("no recording process was asked for")

    monkeypatch.setattr(sr, "RecordingProcess", refuse)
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
    from flightsim.recording import DEFAULT_GRPC_URL, viewer_listening

    if viewer_listening(DEFAULT_GRPC_URL, 0.2):
        pytest.skip("a Rerun viewer is already listening on the default port")
    out = tmp_path / "s.rrd"
    r = get("f86-glidepath-airspeed").execute(RunOptions(quick=True, rrd=out, spawn=True))
    assert r.error is None and r.recording == [str(out)], r.notes
    assert any("did not start" in n for n in r.notes)
    assert len([x for x in open_recordings(out) if x.properties["kind"] == "scenario"]) == len(r.record)


def test_a_recording_process_that_died_is_replaced_by_this_one(f86_quick, tmp_path):
    from flightsim.scenario_recording import write_recording

    result, opts, _ = f86_quick
    p = RecordingProcess()
    p._proc.kill()
    p._proc.wait()
    out = tmp_path / "fallback.rrd"
    files = write_recording(result, RunOptions(quick=True, rrd=out), p)
    p.close()
    assert files == [out]
    assert len([r for r in open_recordings(out) if r.properties["kind"] == "scenario"]) == len(result.record)
