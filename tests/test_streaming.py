"""Flights recorded while they fly: chunked flights, the background recorder, live streaming.

The X-15 flies an LQI lateral law (designed on its exact linearization) in segments; the
segments must give the very flight of one call, a recording streamed chunk by chunk from a
thread must hold the rows of the recording made after the flight, a recorder that fails or a
flight that is interrupted must still leave a readable file, and a viewer (a Rerun server run
headless) must receive the first rows of a flight before the flight ends.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from flightsim.analysis.linearize import linearize
from flightsim.analysis.trim import trim
from flightsim.closedloop.flight import fly
from flightsim.closedloop.preflight import FlightError
from flightsim.closedloop.profiles import Step
from flightsim.core.model import load_aircraft
from flightsim.core.params import build
from flightsim.recording import RecordingError
from flightsim.recording.finished import closed_loop_channels
from flightsim.recording.recorder import Recorder
from flightsim.recording.replay import open_recording
from flightsim.recording.streaming import BackgroundRecorder, FlightStream, Pacer, channels_of
from test_flight import LAT, lqi

DEG = math.pi / 180.0


@pytest.fixture(scope="module")
def setup():
    params = build(load_aircraft("x15"))
    ref = params.aircraft.reference
    tp = trim(params, speed_ft_s=ref["speed"].value, altitude_ft=ref["altitude"].value, gamma_deg=0.0)
    lat = linearize(tp, states=LAT, inputs=["aileron", "rudder"])
    plant = linearize(tp, states=LAT + ["act_aileron", "act_rudder"], inputs=["aileron", "rudder"],
                      outputs=LAT)
    ap = lqi(lat)
    cmds = {"phi": Step(5 * DEG, 0.5), "beta": Step(1 * DEG, 2.0)}

    def go(duration=4.0, path="compiled", **kw):
        return fly(params, tp, ap, cmds, duration, linear=plant, path=path, **kw)

    return params, tp, ap, go


def _same(a, b) -> bool:
    return (all(np.array_equal(getattr(a.log, k), getattr(b.log, k)) for k in ("t", "X", "Y", "U"))
            and np.array_equal(a.controller_output, b.controller_output)
            and np.array_equal(a.measured, b.measured) and np.array_equal(a.linear.Y, b.linear.Y)
            and a.reason == b.reason)


@pytest.mark.parametrize("path", ["compiled", "python"])
def test_a_chunked_flight_is_the_same_flight(setup, path):
    _, _, _, go = setup
    ref = go(path=path)
    calls = []

    def hook(f, k0, k1):
        assert len(f.t) == k1 and len(f.linear.t) == k1  # the flight so far, cut consistently
        calls.append((k0, k1))

    got = go(path=path, on_chunk=hook, chunk_s=0.37)  # rounds to whole 10 ms control frames
    assert _same(ref, got)
    assert calls[0][0] == 0 and calls[-1][1] == len(ref.t)
    assert all(a[1] == b[0] for a, b in zip(calls, calls[1:], strict=False))  # contiguous
    assert {k1 - k0 for k0, k1 in calls[:-1]} == {74}  # 0.37 s at 5 ms steps, 2 steps a frame
    assert len(calls) == math.ceil((len(ref.t) - 1) / 74)


def test_chunk_size_is_checked(setup):
    _, _, _, go = setup
    with pytest.raises(FlightError, match="chunk_s"):
        go(on_chunk=lambda *a: None, chunk_s=0.0)


def test_a_diverging_flight_reports_its_rows_to_the_last_chunk(setup):
    params, tp, ap, _ = setup
    cmds = {"beta": Step(25 * DEG, 0.2)}  # far beyond what the law handles: leaves the envelope
    whole = fly(params, tp, ap, cmds, 30.0)
    assert not whole.completed
    seen = []
    f = fly(params, tp, ap, cmds, 30.0, on_chunk=lambda fl, k0, k1: seen.append((k0, k1, fl.reason)),
            chunk_s=0.5)
    assert _same_log(whole, f) and seen[-1][1] == len(whole.t) and seen[-1][2] == whole.reason


def _same_log(a, b) -> bool:
    return all(np.array_equal(getattr(a.log, k), getattr(b.log, k)) for k in ("t", "X", "Y", "U"))


def _columns_equal(p, q) -> None:
    a, b = open_recording(p), open_recording(q)
    assert set(a.columns) == set(b.columns)
    for k in a.columns:
        np.testing.assert_array_equal(a.columns[k].t_ns, b.columns[k].t_ns, err_msg=str(k))
        np.testing.assert_array_equal(a.columns[k].values, b.columns[k].values, err_msg=str(k))


@pytest.mark.parametrize("chunk_s", [0.5, 1.7])
def test_a_streamed_recording_holds_the_rows_of_one_made_after_the_flight(setup, tmp_path, chunk_s):
    params, _, _, go = setup
    flight = go()
    after = tmp_path / "after.rrd"
    with Recorder(after) as rec:
        rec.begin(params, channels=closed_loop_channels(flight), properties={"kind": "test"})
        rec.log_closed_loop(flight)
        rec.status = flight.reason
    live = tmp_path / "live.rrd"
    rec = BackgroundRecorder(live)
    rec.begin(params, channels=closed_loop_channels(flight), properties={"kind": "test"})
    with rec:
        streamed = go(on_chunk=FlightStream(rec), chunk_s=chunk_s)
        rec.status = streamed.reason
    assert _same(flight, streamed)
    _columns_equal(after, live)
    r = open_recording(live)
    assert r.properties["status"] == "completed" and r.properties["rows"] == len(flight.t)


def test_channels_of_an_autopilot_before_it_flies(setup):
    params, _, ap, go = setup
    assert channels_of(ap, params) == closed_loop_channels(go(duration=0.1))


def test_an_interrupted_streamed_flight_leaves_what_it_flew(setup, tmp_path):
    params, _, ap, go = setup
    path = tmp_path / "cut.rrd"
    rec = BackgroundRecorder(path)
    rec.begin(params, channels=channels_of(ap, params), properties={"kind": "test"})
    stream = FlightStream(rec)

    def hook(f, k0, k1):
        stream(f, k0, k1)
        if f.t[-1] >= 2.0:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt), rec:
        go(on_chunk=hook, chunk_s=0.5)
    r = open_recording(path)
    assert r.properties["status"] == "interrupted (Ctrl-C)"
    assert r.properties["rows"] == stream.rows == 500  # five 0.5 s chunks (the 5th passes 2 s)
    assert r.series("/log/states")[1].shape[0] == 500


def test_a_failing_recorder_call_is_raised_and_the_file_is_still_closed(setup, tmp_path):
    params, _, ap, go = setup
    path = tmp_path / "bad.rrd"
    rec = BackgroundRecorder(path)
    rec.begin(params, channels=channels_of(ap, params), properties={"kind": "test"})
    rec.log_channel("nope", np.zeros(2), command=np.zeros(2))  # fails on the recorder's thread
    with pytest.raises(RecordingError, match="nope"):
        rec.wait()
    with pytest.raises(RecordingError, match="nope"):
        rec.close("broken")
    assert open_recording(path).properties["status"] == "broken"


def test_the_switch_interval_is_short_while_recording_and_restored_after(setup, tmp_path):
    import sys

    params, _, ap, _ = setup
    before = sys.getswitchinterval()
    rec = BackgroundRecorder(tmp_path / "x.rrd")
    assert sys.getswitchinterval() <= 0.0005 + 1e-12
    rec.begin(params, channels=channels_of(ap, params))
    rec.close()
    assert sys.getswitchinterval() == before


def test_pacer_holds_real_time(monkeypatch):
    """On a fake clock (no wall-clock assertion): at 4x real time, 0.4 s of flight waits 0.1 s,
    less whatever the flight itself took."""
    from flightsim.recording import streaming

    clock = [100.0]
    slept = []
    monkeypatch.setattr(streaming.time, "monotonic", lambda: clock[0])

    def sleep(s):
        slept.append(s)
        clock[0] += s

    monkeypatch.setattr(streaming.time, "sleep", sleep)
    pace = Pacer(4.0)
    pace(0.0)
    clock[0] += 0.01  # the flight's own work between calls
    pace(0.2)
    assert slept == [pytest.approx(0.04)]
    pace(0.4)
    assert sum(slept) == pytest.approx(0.09) and clock[0] == pytest.approx(100.1)
    clock[0] += 0.5  # slower than real time: no wait
    pace(0.6)
    assert len(slept) == 2
    with pytest.raises(ValueError):
        Pacer(0.0)


def test_a_viewer_sees_the_flight_while_it_flies(setup, rerun_server):
    """A Rerun server (the viewer's, headless) holds the first rows before a paced flight ends."""
    params, _, ap, go = setup
    url, got = rerun_server
    seen_during = []
    rec = BackgroundRecorder(connect=url, chunk_seconds=0.25)
    rec.begin(params, channels=channels_of(ap, params), properties={"kind": "test"})
    stream = FlightStream(rec, pace=Pacer(1.0))

    def hook(f, k0, k1):
        stream(f, k0, k1)
        if 2.0 <= f.t[-1] < 2.3 and not seen_during:  # mid-flight: what has the viewer got?
            rec.wait()
            t_end = time.monotonic() + 5.0
            while time.monotonic() < t_end:
                try:
                    rows = open_recording(got).series("/log/states")[1].shape[0]
                except (RecordingError, KeyError):
                    rows = 0
                if rows:
                    seen_during.append(rows)
                    break
                time.sleep(0.1)

    with rec:
        flight = go(duration=3.0, on_chunk=hook, chunk_s=0.25)
    assert seen_during and 0 < seen_during[0] < len(flight.t), seen_during
    deadline = time.monotonic() + 20.0
    while True:  # the server writes what it receives as it comes
        try:
            if open_recording(got).series("/log/states")[1].shape[0] == len(flight.t):
                break
        except (RecordingError, KeyError):
            pass
        assert time.monotonic() < deadline, "the server did not get the whole flight"
        time.sleep(0.2)


def test_a_scenario_with_a_viewer_streams_every_flight_live(rerun_server):
    """``flightsim fly NAME --connect``: each flight goes to the viewer as it flies, then the record."""
    from flightsim.recording.replay import open_recordings
    from flightsim.scenario.base import RunOptions
    from flightsim.scenario.discovery import get

    url, got = rerun_server
    result = get("f86-glidepath-airspeed").execute(RunOptions(quick=True, connect=url))
    assert result.error is None and result.passed
    deadline = time.monotonic() + 20.0
    while True:  # the server writes what it receives as it comes
        try:
            recs = open_recordings(got)
            kinds = [r.properties.get("kind") for r in recs]
            if kinds.count("scenario") == len(result.record) and all(
                    r.properties.get("status") == "completed" for r in recs):
                break
        except RecordingError:
            pass
        assert time.monotonic() < deadline, "the server did not get every recording"
        time.sleep(0.2)
    live = [r for r in recs if r.properties.get("kind") == "live"]
    assert len(live) >= len(result.record)
    assert all(r.properties["rows"] > 0 for r in live)
