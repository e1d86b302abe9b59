"""Rerun recordings: what a flight recording holds, read back with the Rerun SDK's own reader.

Flights here are short F-86 flights from its reference state (Darcy & Forbes
App. II: 275 ft/s, sea level, alpha 9.5 deg, gamma -3 deg) with an elevator
and an aileron pulse, and a short closed-loop X-15 flight; every check opens
the written ``.rrd`` with ``rerun.chunk.RrdReader`` (directly or through
``flightsim.recording.replay.open_recording``).
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import free_port
from flightsim.core.model import load_aircraft
from flightsim.core.params import build
from flightsim.core.simulate import simulate
from flightsim.core.state import make_state
from flightsim.recording import RecordingError
from flightsim.recording.finished import record_closed_loop, record_flight_log
from flightsim.recording.recorder import LIVE_CHUNK_S, Recorder
from flightsim.recording.replay import blueprint_views, open_recording
from flightsim.recording.targets import default_recording_path, recording_target
from flightsim.recording.view import matrix_markdown
from rerun.chunk import RrdReader

DEG = math.pi / 180.0
DT = 1.0 / 120.0
LOG = ("/log/states", "/log/inputs")
SHOWN = ("/state/airspeed", "/state/aero_angles", "/state/attitude", "/state/rates", "/state/altitude",
         "/state/load_factor", "/controls/throttle", "/controls/elevator", "/controls/aileron",
         "/controls/rudder", "/world/aircraft", "/attitude/aircraft")


@pytest.fixture(scope="module")
def f86():
    return build(load_aircraft("f86"))


def pulses(t):
    return {"throttle": 0.3, "elevator": -2.0 * DEG if 0.5 <= t < 1.0 else 0.0,
            "aileron": 3.0 * DEG if 1.0 <= t < 1.5 else 0.0}


def flight(params, duration=2.0, **state):
    ref = params.aircraft.reference
    kw = dict(V=ref["speed"].value, altitude=5000.0, alpha=ref["alpha"].value,
              theta=ref["alpha"].value + ref["gamma"].value, controls={"throttle": 0.3})
    kw.update(state)
    x0 = make_state(params, **kw)
    return simulate(params, x0, pulses, duration, DT)


def rows_per_entity(path):
    """Rows of every temporal entity, counted from the chunks the SDK reads."""
    out = {}
    for ch in RrdReader(path).stream():
        if not ch.is_static:
            out[ch.entity_path] = out.get(ch.entity_path, 0) + ch.num_rows
    return out


def test_recording_holds_the_entities_rows_and_values(f86, tmp_path):
    log = flight(f86)
    n = len(log)
    assert n == 241 and log.completed
    path = tmp_path / "f.rrd"
    record_flight_log(log, path, properties={"kind": "test", "seed": "none"})
    rows = rows_per_entity(path)
    assert set(LOG + SHOWN) <= set(rows)
    # the log: every step; what is shown: one row per 1/50 s of flight from the start (the 120 Hz
    # step puts exactly one sample in each 20 ms bin), the last at t = 2 s
    shown = np.flatnonzero(np.rint(log.t * 1e9).astype(np.int64) % 20_000_000 < 8_333_333)
    assert shown.size == 101 and shown[-1] == n - 1
    for e in LOG:
        assert rows[e] == n, e
    for e in SHOWN:
        assert rows[e] == shown.size, e
    # the path: one strip per second of flight; the limits at the start and at each strip's end
    assert rows["/world/path"] == 3  # [0, 1), [1, 2), [2, 2]
    assert all(rows[f"/controls/{c}/limits"] == 4 for c in f86.input_names)
    rec = open_recording(path)
    # the flight log itself, bit for bit
    t, X = rec.series("/log/states")
    np.testing.assert_array_equal(X, log.X)
    np.testing.assert_array_equal(rec.series("/log/inputs")[1], log.U)
    np.testing.assert_array_equal(t, np.rint(log.t * 1e9) / 1e9)  # the timeline holds integer ns
    log_cols = rec.log()
    np.testing.assert_array_equal(log_cols["u"], log["u"])
    np.testing.assert_array_equal(log_cols["elevator_cmd"], log["elevator_cmd"])
    # display series in display units, at the shown rows
    ts, ab = rec.series("/state/aero_angles")
    np.testing.assert_array_equal(ts, t[shown])
    np.testing.assert_array_equal(ab, np.degrees(np.column_stack([log["alpha"], log["beta"]]))[shown])
    _, elev = rec.series("/controls/elevator")
    np.testing.assert_array_equal(elev, np.degrees(np.column_stack([log["elevator"],
                                                                    log["elevator_cmd"]]))[shown])
    assert elev[int(0.75 / 0.02), 1] == pytest.approx(-2.0, abs=1e-12)
    _, lim = rec.series("/controls/elevator/limits")
    ctl = f86.aircraft.controls["elevator"]
    np.testing.assert_array_equal(lim[0], np.degrees([ctl.min, ctl.max]))
    assert rec.names["/state/aero_angles"] == ["α", "β"]
    # the pose: NED from the start point, float32
    c = rec.columns[("/world/aircraft", "Transform3D:translation")]
    ned = np.column_stack([log["north"], log["east"], log["down"]])[shown]
    np.testing.assert_allclose(c.values.reshape(shown.size, 3), ned - ned[0], rtol=1e-6, atol=1e-3)
    assert c.values.dtype == np.float32
    # every step shown when asked
    full = tmp_path / "full.rrd"
    with Recorder(full, display_hz=None) as r:
        r.begin(f86)
        r.log_flight_log(log)
    assert rows_per_entity(full)["/state/aero_angles"] == n
    assert rec.texts["/summary"].startswith("# F-86 open-loop flight")


def test_recording_properties_make_the_flight_reproducible(f86, tmp_path):
    log = flight(f86)
    path = tmp_path / "f.rrd"
    record_flight_log(log, path, properties={"kind": "test", "seed": "none", "args": json.dumps({"a": 1})})
    p = open_recording(path).properties
    assert p["format"] == "flightsim-recording-1" and p["status"] == "completed" and p["rows"] == len(log)
    assert p["aircraft"] == "F-86" and p["kind"] == "test" and json.loads(p["args"]) == {"a": 1}
    sha = hashlib.sha256(open(f86.aircraft.path, "rb").read()).hexdigest()
    assert p["aircraft_sha256"] == sha
    versions = json.loads(p["versions"])
    assert {"python", "numpy", "scipy", "numba", "rerun-sdk", "flightsim"} <= set(versions)
    assert versions["rerun-sdk"].startswith("0.")
    assert p["x0"] == log.X[0].tolist() and p["u0"] == log.U[0].tolist()  # exact floats
    assert p["dt"] == DT and p["state_names"] == f86.state_names and p["input_names"] == f86.input_names


def test_pose_follows_the_ned_convention(f86, tmp_path):
    """Nose 10 deg up heading 30 deg, banked 20 deg right: the recorded rotation maps body axes into NED."""
    from scipy.spatial.transform import Rotation

    theta, psi, phi = 10 * DEG, 30 * DEG, 20 * DEG
    log = flight(f86, duration=0.05, theta=theta, psi=psi, phi=phi)
    path = tmp_path / "pose.rrd"
    record_flight_log(log, path)
    q = open_recording(path).columns[("/world/aircraft", "Transform3D:quaternion")].values[:4]
    R = Rotation.from_quat(q.astype(float)).as_matrix()  # scalar-last (x, y, z, w), as Rerun
    nose = np.array([math.cos(theta) * math.cos(psi), math.cos(theta) * math.sin(psi), -math.sin(theta)])
    np.testing.assert_allclose(R @ [1, 0, 0], nose, atol=1e-6)  # nose up = negative down
    # right wing: level but for the bank, dipping (positive down) when banked right
    assert (R @ [0, 1, 0])[2] == pytest.approx(math.sin(phi) * math.cos(theta), abs=1e-6)
    # the world frame is declared NED-like (x forward/north, y right/east, z down)
    for ch in RrdReader(path).stream():
        if ch.entity_path == "/world" and ch.is_static:
            assert "ViewCoordinates:xyz" in ch.to_record_batch().schema.names


def test_default_blueprint_has_a_view_per_channel_controls_3d_and_summary(f86, tmp_path):
    log = flight(f86, duration=0.5)
    path = tmp_path / "open.rrd"
    record_flight_log(log, path)
    views = blueprint_views(path)
    kinds = [k for k, _ in views]
    assert kinds.count("3D") == 2 and kinds.count("TextDocument") == 1
    names = {n for _, n in views}
    assert {"V [ft/s]", "α, β [deg]", "φ, θ, ψ, γ [deg]", "p, q, r [deg/s]", "h [ft]", "n_z [g]",
            "elevator [deg]", "aileron [deg]", "rudder [deg]", "throttle [0..1]"} <= names
    assert kinds.count("TimeSeries") == 10
    # every plot opens on the whole flight (not the viewer's window at the time cursor, which
    # opens a finished flight on its end), its time axis linked to the others'
    axes = []
    reader = RrdReader(path)
    for store in reader.blueprints():
        for ch in reader.stream(store=store):
            if ch.entity_path.endswith("/TimeAxis"):
                rb = ch.to_record_batch()
                axes.append((rb.column("TimeAxis:link").to_pylist()[-1],
                             rb.column("TimeAxis:view_range").to_pylist()[-1]))
    assert len(axes) == 10
    assert all(link == [2] and rng == [{"start": None, "end": None}] for link, rng in axes), axes


class _FakeClosedLoop:
    """What Recorder.log_closed_loop reads of a flightsim.closedloop.records.Flight (commands, trim,
    responses)."""

    def __init__(self, log, linear=True):
        self.log, self.commands, self.signals = log, ("phi", "beta"), {}
        self.trim = {"phi": 0.0, "beta": 0.0}
        self.meta, self.reason, self._linear = {"seed": 0}, log.status, linear

    @property
    def t(self):
        return self.log.t

    def command(self, name):
        return np.where(self.log.t >= 0.5, 1.0 * DEG, 0.0)

    def response(self, name):
        return self.log[name]

    def linear_response(self, name):
        if not self._linear:
            raise KeyError(name)
        return 0.9 * self.log[name]


def test_closed_loop_channels_are_recorded_with_their_linear_prediction(f86, tmp_path):
    log = flight(f86)
    path = tmp_path / "cl.rrd"
    record_closed_loop(_FakeClosedLoop(log), path, properties={"kind": "test"})
    rows = rows_per_entity(path)
    for ch in ("phi", "beta"):
        for kind in ("command", "nonlinear", "linear"):
            assert rows[f"/channels/{ch}/{kind}"] == rows["/state/airspeed"] == 101  # shown rows
    rec = open_recording(path)
    t_shown = rec.series("/state/airspeed")[0]
    shown = np.searchsorted(np.rint(log.t * 1e9), np.rint(t_shown * 1e9))
    np.testing.assert_array_equal(rec.series("/channels/phi/nonlinear")[1][:, 0],
                                  np.degrees(log["phi"])[shown])
    np.testing.assert_array_equal(rec.series("/channels/beta/linear")[1][:, 0],
                                  np.degrees(0.9 * log["beta"])[shown])
    assert rec.properties["seed"] == "0"
    views = blueprint_views(path)
    assert ("TimeSeries", "phi [deg]") in views and ("TimeSeries", "beta [deg]") in views
    assert [k for k, _ in views].count("TimeSeries") == 2 + 6 + 4  # channels, flight state, controls
    # no linear prediction: no linear series
    path2 = tmp_path / "cl2.rrd"
    record_closed_loop(_FakeClosedLoop(log, linear=False), path2)
    assert "/channels/phi/linear" not in rows_per_entity(path2)


def test_live_streaming_sends_half_second_chunks(f86, tmp_path):
    """A viewer watching live gets chunks of 0.5 s of flight as they are flown, not one per sample."""
    log = flight(f86)
    path = tmp_path / "live.rrd"
    rec = Recorder(path, chunk_seconds=LIVE_CHUNK_S)
    with rec:
        rec.begin(f86)
        for k in range(0, len(log), 6):  # the runner hands over 0.05 s at a time
            sl = slice(k, k + 6)
            rec.append(log.t[sl], log.X[sl], log.Y[sl], log.U[sl])
    chunks = [ch.num_rows for ch in RrdReader(path).stream()
              if ch.entity_path == "/log/states" and not ch.is_static]
    assert sum(chunks) == len(log)
    assert len(chunks) == 4  # 0.5 s each (66 rows: 0 .. 0.55 s), the last with the rest
    assert all(r <= 0.5 / DT + 7 for r in chunks)


@pytest.mark.parametrize("exc, status", [(KeyboardInterrupt(), "interrupted (Ctrl-C)"),
                                          (RuntimeError("boom"), "stopped by RuntimeError: boom")])
def test_an_interrupted_flight_leaves_a_readable_recording(f86, tmp_path, exc, status):
    log = flight(f86)
    path = tmp_path / "cut.rrd"
    sent = 0
    with pytest.raises(type(exc)):
        with Recorder(path) as rec:  # file only: chunks of 60 s, so all of it is still buffered
            rec.begin(f86, properties={"kind": "test"})
            for k in range(0, len(log), 12):
                sl = slice(k, k + 12)
                rec.append(log.t[sl], log.X[sl], log.Y[sl], log.U[sl])
                sent += log.t[sl].size
                if k >= 120:
                    raise exc
    r = open_recording(path)
    assert r.complete and r.properties["status"] == status and r.properties["rows"] == sent == 132
    np.testing.assert_array_equal(r.series("/log/states")[1], log.X[:sent])
    shown = rows_per_entity(path)["/world/aircraft"]
    assert shown == 56  # 1/50 s bins of 1.1 s, and the last row flown (t = 1.091 s)


def test_a_diverging_flight_records_up_to_where_it_stopped(f86, tmp_path):
    ac = load_aircraft("f86")
    ac.envelope["V_max"] = 276.0  # the reference flight speeds up past this within a second or two
    p = build(ac)
    log = flight(p, duration=10.0)
    assert not log.completed and log.status == "airspeed above the envelope"
    path = tmp_path / "div.rrd"
    record_flight_log(log, path)
    r = open_recording(path)
    assert r.properties["status"] == "airspeed above the envelope" and r.properties["rows"] == len(log)
    assert rows_per_entity(path)["/log/states"] == len(log) < 1201


def test_unreadable_files_give_clear_errors(f86, tmp_path):
    log = flight(f86, duration=0.5)
    good = tmp_path / "good.rrd"
    record_flight_log(log, good)
    data = good.read_bytes()
    cases = {"missing.rrd": None, "empty.rrd": b"", "truncated.rrd": data[: len(data) // 2],
             "foreign.rrd": b"col1,col2\n1,2\n" * 20}
    for name, content in cases.items():
        p = tmp_path / name
        if content is not None:
            p.write_bytes(content)
        with pytest.raises(RecordingError, match=name):
            open_recording(p)
    with pytest.raises(RecordingError, match="no such recording file"):
        open_recording(tmp_path / "missing.rrd")
    with pytest.raises(RecordingError, match="damaged: a Rerun recording, but .* truncated"):
        open_recording(tmp_path / "truncated.rrd")
    # a Rerun recording, but not a flight
    import rerun as rr

    other = rr.RecordingStream("someone-else")
    other.save(str(tmp_path / "other.rrd"))
    other.log("points", rr.Points3D([[0, 0, 0]]))
    other.flush()
    other.disconnect()
    with pytest.raises(RecordingError, match="not a flightsim one"):
        open_recording(tmp_path / "other.rrd")


def test_recorder_misuse_is_refused(f86, tmp_path):
    with pytest.raises(RecordingError, match="expected a file path"):
        Recorder()
    rec = Recorder(tmp_path / "x.rrd")
    with pytest.raises(RecordingError, match="begin"):
        rec.log_summary_markdown("x")
    rec.begin(f86)
    with pytest.raises(RecordingError, match="not a channel"):
        rec.log_channel("phi", [0.0], command=[0.0])
    with pytest.raises(RecordingError, match="rows of values"):
        rec.log_series("x", [0.0, 1.0], [1.0])
    rec.close()
    with pytest.raises(RecordingError, match="closed"):
        rec.append([0.0], np.zeros(f86.nx), np.zeros(f86.ny), np.zeros(f86.nu))


def test_recording_target_and_default_path():
    from datetime import UTC, datetime
    from types import SimpleNamespace

    p = default_recording_path("f86", datetime(2024, 5, 6, 7, 8, 9, tzinfo=UTC))
    assert str(p) == "runs/f86-20240506T070809Z.rrd"
    assert default_recording_path("x15 lateral/decoupling").name.startswith("x15-lateral-decoupling-")
    ns = SimpleNamespace
    path, spawn, connect = recording_target(ns(rrd=None, no_rrd=False, spawn=False, connect=None), "f86")
    assert path.parent.name == "runs" and path.suffix == ".rrd" and not spawn and connect is None
    assert recording_target(ns(rrd="a.rrd", no_rrd=False, spawn=True, connect="default"), "f86")[1:] == (
        True, "default")
    assert recording_target(ns(rrd=None, no_rrd=True, spawn=False, connect=None), "f86")[0] is None
    with pytest.raises(RecordingError, match="--rrd and --no-rrd"):
        recording_target(ns(rrd="a.rrd", no_rrd=True, spawn=False, connect=None), "f86")


def test_matrix_markdown():
    md = matrix_markdown([[1.0, -0.5], [2.25, 0.0]], ["beta", "p"], ["beta", "p"], fmt=".3g", title="A")
    assert md.splitlines() == ["| A | beta | p |", "|---|---:|---:|", "| beta | 1 | -0.5 |",
                               "| p | 2.25 | 0 |"]
    with pytest.raises(ValueError, match="2 rows"):
        matrix_markdown(np.eye(3), ["a", "b"], ["a", "b", "c"])


def test_connect_streams_to_a_running_viewer(f86, rerun_server):
    """``--connect``: a Rerun server (the viewer's, run headless here) receives the whole flight."""
    import time

    url, got = rerun_server
    log = flight(f86)
    record_flight_log(log, None, connect=url)  # returns once flushed to the server
    deadline = time.monotonic() + 20.0
    while True:  # the server writes what it receives as it comes
        try:
            if open_recording(got).properties.get("status") == "completed":
                break
        except RecordingError:
            pass
        assert time.monotonic() < deadline, "the server did not get the recording"
        time.sleep(0.2)
    r = open_recording(got)
    assert r.properties["status"] == "completed" and r.properties["rows"] == len(log)
    np.testing.assert_array_equal(r.series("/log/states")[1], log.X)


def test_connect_to_nothing_is_a_clear_error(f86):
    with pytest.raises(RecordingError, match="no Rerun viewer is listening"):
        record_flight_log(flight(f86, duration=0.1), None,
                          connect=f"rerun+http://127.0.0.1:{free_port()}/proxy")


def test_recording_overhead_benchmark_runs(capsys):
    """The quick version of tools/bench_recording.py: three flights timed with and without a recording."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "tools" / "bench_recording.py"
    spec = importlib.util.spec_from_file_location("bench_recording", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    assert bench.main(["--quick", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["seconds"] == 2.0 and set(res["flights"]) == {"fly", "fly_python", "simulate"}
    for name, r in res["flights"].items():
        assert r["rows"] == (401 if name.startswith("fly") else 241), name
        assert 0 < r["flight_s"] < 60 and 0 < r["recording_s"] < 60
        assert r["overhead_percent"] == pytest.approx(100 * r["recording_s"] / r["flight_s"])
        assert r["rrd_bytes"] > 10_000


def test_a_flights_rows_and_layout_record_the_same_as_its_log(f86, tmp_path):
    """What the recording process is sent (FlightRows: plain rows and a FlightLayout, with the
    summary written here) records exactly what the FlightLog does."""
    from flightsim.recording.layout import FlightRows, layout_of, rows_of
    from flightsim.recording.view import flight_summary_markdown

    log = flight(f86, duration=1.0)
    lay = layout_of(f86)
    assert lay.state_names == tuple(f86.state_names) and lay.input_names == tuple(f86.input_names)
    assert lay.sidx == f86.state_indices and lay.yidx == f86.output_indices
    assert (lay.nx, lay.ny, lay.nu) == (f86.nx, f86.ny, f86.nu)
    ctl = f86.aircraft.controls["elevator"]
    assert (lay.controls["elevator"].kind, lay.controls["elevator"].min, lay.controls["elevator"].max) == (
        ctl.kind, ctl.min, ctl.max)
    assert lay.aircraft_sha256 == hashlib.sha256(Path(f86.aircraft.path).read_bytes()).hexdigest()
    rows = rows_of(log)
    assert isinstance(rows, FlightRows) and rows.layout == lay and len(rows) == len(log)
    a, b = tmp_path / "log.rrd", tmp_path / "rows.rrd"
    record_flight_log(log, a)
    record_flight_log(rows, b, summary=flight_summary_markdown(log))
    ra, rb = open_recording(a), open_recording(b)
    assert ra.columns.keys() == rb.columns.keys() and ra.texts == rb.texts
    for k in ra.columns:
        np.testing.assert_array_equal(ra.columns[k].values, rb.columns[k].values, err_msg=str(k))
        np.testing.assert_array_equal(ra.columns[k].t_ns, rb.columns[k].t_ns, err_msg=str(k))
    assert {k: v for k, v in ra.properties.items() if k != "versions"} == {
        k: v for k, v in rb.properties.items() if k != "versions"}
    with pytest.raises(RecordingError, match="summary"):
        record_flight_log(rows, tmp_path / "none.rrd")
    # rows of another model are refused, as a log of other params is
    other = rows_of(flight(build(load_aircraft("x15")), duration=0.1))
    with Recorder(tmp_path / "mix.rrd") as r:
        r.begin(lay)
        with pytest.raises(RecordingError, match="other params"):
            r.log_flight_log(other)


def test_flight_rows_unpickle_without_the_dynamics(f86, tmp_path):
    """The recording process imports Rerun and the recorder, not numba: what it is sent must not
    pull the compiled flight code in (that import is a third of its start-up)."""
    import pickle
    import subprocess
    import sys

    from flightsim.recording.layout import rows_of

    (tmp_path / "rows.pkl").write_bytes(pickle.dumps(rows_of(flight(f86, duration=0.2))))
    code = ("import pickle, sys; import flightsim.recording.finished, flightsim.recording.streaming, "
            "flightsim.scenario.recording; "
            f"r = pickle.loads(open({str(tmp_path / 'rows.pkl')!r}, 'rb').read()); "
            "print(len(r), r.layout.aircraft, sorted(m for m in "
            "('numba', 'flightsim.core.params', 'flightsim.core.dynamics') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    n, name, loaded = out.stdout.split(" ", 2)
    assert int(n) == 25 and name == f86.aircraft.name and loaded.strip() == "[]"
