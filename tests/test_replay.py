"""Replay: re-flying a recording bit for bit, naming the first difference, and flying recorded inputs.

Flights are short F-86 flights (Darcy & Forbes App. II reference state). A
recording is read back only through the Rerun SDK's reader.
"""

from __future__ import annotations

import csv
import json
import math
import re

import numpy as np
import pytest
from flightsim.cli.main import build_parser, main
from flightsim.cli.simulate import record_simulation, simulate_from_args, simulation_properties
from flightsim.core.model import load_aircraft
from flightsim.core.params import build
from flightsim.core.simulate import simulate
from flightsim.core.state import make_state
from flightsim.recording import RecordingError
from flightsim.recording.finished import record_flight_log
from flightsim.recording.recorder import Recorder
from flightsim.recording.replay import compare_recordings, open_recording, replay
from flightsim.recording.replay_inputs import (
    JSBSIM_SIGNALS,
    FlightFileError,
    fly_inputs,
    parse_mapping,
    record_inputs_flight,
)

DEG = math.pi / 180.0
SIM = ["simulate", "f86", "--no-trim", "--duration", "2", "--control", "elevator=-1.5"]


def sim_args(extra=()):
    return build_parser().parse_args(SIM + list(extra))


def test_replay_of_a_simulate_recording_is_bit_identical(tmp_path, capsys):
    out = tmp_path / "s.rrd"
    assert main(SIM + ["--rrd", str(out)]) == 0
    res = replay(out, keep=tmp_path / "again.rrd")
    assert res.identical and res.difference is None and not res.aircraft_changed and not res.prefix_only
    assert res.rows == 241 and res.signals == 20
    # the re-flown recording itself holds the same flight, and compares identical both ways
    a, b = open_recording(out), open_recording(tmp_path / "again.rrd")
    assert compare_recordings(b, a) is None
    np.testing.assert_array_equal(a.series("/log/states")[1], b.series("/log/states")[1])
    props = a.properties
    assert props["kind"] == "simulate" and props["replay_entry"] == "simulate"
    assert json.loads(props["args"])["control"] == ["elevator=-1.5"]
    assert props["command"] == "flightsim simulate f86 --control elevator=-1.5 --no-trim --duration 2.0 " \
                               "--dt 0.008333333333333333"
    capsys.readouterr()
    assert main(["replay", str(out)]) == 0
    assert "bit-for-bit identical" in capsys.readouterr().out
    assert main(["replay", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["identical"] is True


def test_replay_names_the_first_signal_and_time_that_differ(tmp_path, capsys):
    args = sim_args()
    log = simulate_from_args(args)
    k, iu = 100, log.params.state_index("u")
    good = log.X[k, iu]
    log.X[k, iu] = np.nextafter(good, np.inf)  # one ulp in one state at one time
    out = tmp_path / "tampered.rrd"
    record_simulation(log, args, out)
    res = replay(out)
    assert not res.identical
    d = res.difference
    assert d.signal == "u" and d.entity == "/log/states"
    assert d.t == pytest.approx(k / 120.0, abs=1e-9)
    assert d.recorded == np.nextafter(good, np.inf) and d.reflown == good
    capsys.readouterr()
    assert main(["replay", str(out)]) == 1
    msg = capsys.readouterr().out
    assert "first difference in u at t = 0.833333333 s" in msg


def test_a_difference_in_a_display_series_is_named_too(tmp_path):
    args = sim_args()
    log = simulate_from_args(args)
    log.Y[48, log.params.output_index("alpha")] += 1e-9  # outputs are not in /log, but alpha is shown
    out = tmp_path / "alpha.rrd"  # (at 50 Hz from the start: the row at t = 0.4 s is)
    record_simulation(log, args, out)
    d = replay(out).difference
    assert d.signal == "α (/state/aero_angles)" and d.t == pytest.approx(48 / 120.0, abs=1e-9)


def test_replay_of_an_interrupted_recording_compares_what_was_flown(tmp_path):
    args = sim_args()
    log = simulate_from_args(args)
    out = tmp_path / "cut.rrd"
    with pytest.raises(KeyboardInterrupt):
        with Recorder(out) as rec:
            rec.begin(log.params, properties=simulation_properties(log, args))
            rec.append(log.t[:100], log.X[:100], log.Y[:100], log.U[:100])
            raise KeyboardInterrupt
    rec_ = open_recording(out)
    assert rec_.properties["status"] == "interrupted (Ctrl-C)" and rec_.properties["rows"] == 100
    res = replay(out)
    assert res.identical and res.prefix_only and res.rows == 100


def test_a_live_recording_replays_identical_to_a_file_one(tmp_path):
    """Streamed in 0.5 s chunks (as to a watching viewer), re-flown into one file chunk: same rows."""
    args = sim_args()
    log = simulate_from_args(args)
    out = tmp_path / "live.rrd"
    with Recorder(out, chunk_seconds=0.5) as rec:
        rec.begin(log.params, properties=simulation_properties(log, args))
        for k in range(0, len(log), 7):
            rec.append(log.t[k:k + 7], log.X[k:k + 7], log.Y[k:k + 7], log.U[k:k + 7])
    res = replay(out)
    assert res.identical and not res.prefix_only


def test_replay_detects_a_changed_aircraft_file(tmp_path):
    src = load_aircraft("f86").path
    mine = tmp_path / "mine.toml"
    mine.write_text(open(src).read())
    args = build_parser().parse_args(["simulate", str(mine), "--no-trim", "--duration", "1"])
    out = tmp_path / "mine.rrd"
    record_simulation(simulate_from_args(args), args, out)
    assert replay(out).identical
    text = mine.read_text().replace('name = "F-86"', 'name = "F-86 (edited)"')
    assert text != mine.read_text()
    mine.write_text(text)
    res = replay(out)
    assert res.aircraft_changed and res.identical  # the name does not enter the flight


def test_a_recorded_aircraft_path_that_is_gone_is_not_a_changed_aircraft(tmp_path):
    """Recorded by another install (its aircraft file is gone here), re-flown by the aircraft's
    name from the same file's contents: the aircraft did not change."""
    args = build_parser().parse_args(["simulate", "f86", "--no-trim", "--duration", "1"])
    log = simulate_from_args(args)
    out = tmp_path / "elsewhere.rrd"
    record_flight_log(log, out, properties={**simulation_properties(log, args, "flightsim simulate f86"),
                                            "aircraft_file": str(tmp_path / "gone" / "f86.toml")})
    res = replay(out)
    assert res.identical and not res.aircraft_changed


def test_replay_bad_input_exits_2_with_one_line(tmp_path, capsys):
    good = tmp_path / "g.rrd"
    assert main(SIM + ["--rrd", str(good)]) == 0
    data = good.read_bytes()
    (tmp_path / "t.rrd").write_bytes(data[: len(data) // 3])  # (mid-file: inside a message)
    (tmp_path / "f.rrd").write_text("not a recording\n" * 10)
    log = simulate_from_args(sim_args())
    record_flight_log(log, tmp_path / "noreplay.rrd")  # no replay_entry
    record_flight_log(log, tmp_path / "evil.rrd", properties={"replay_entry": "os:system"})
    cases = {"missing.rrd": "no such recording file", "t.rrd": "damaged: a Rerun recording, but",
             "f.rrd": "found a file of another kind (not a recording)",
             "noreplay.rrd": "does not say how to re-fly it",
             "evil.rrd": "not a registered re-flyer"}
    capsys.readouterr()
    for name, text in cases.items():
        assert main(["replay", str(tmp_path / name)]) == 2, name
        err = capsys.readouterr().err
        assert text in err and err.count("\n") == 1, err
    assert main(["replay", str(good), "--dt", "0.01"]) == 2
    assert "--dt goes with --inputs" in capsys.readouterr().err


# ------------------------------------------------------------------------------- recorded inputs
def pulsed_flight(params, duration=3.0):
    ref = params.aircraft.reference
    x0 = make_state(params, V=ref["speed"].value, altitude=2000.0, alpha=ref["alpha"].value,
                    theta=ref["alpha"].value + ref["gamma"].value, controls={"throttle": 0.4})

    def ctl(t):
        return {"throttle": 0.4, "elevator": -2 * DEG if 0.5 <= t < 1.0 else 0.0,
                "aileron": 2 * DEG if 1.5 <= t < 2.0 else 0.0, "rudder": 0.0}

    return simulate(params, x0, ctl, duration, 1.0 / 120.0)


def test_flightsim_csv_inputs_re_fly_the_flight(tmp_path, capsys):
    params = build(load_aircraft("f86"))
    log = pulsed_flight(params)
    csv_path = log.to_csv(tmp_path / "flight.csv")
    fl = fly_inputs(csv_path, "f86")
    assert fl.file.kind == "flightsim" and fl.controls == params.input_names and fl.held == []
    assert len(fl.log) == len(log) and fl.log.completed
    # the CSV holds every state and the exact commands (repr floats), so the flight is the same
    # one up to the step recovered from the file's times (1/120 s, exact to an ulp)
    for name in ("V", "alpha", "theta", "q", "h", "phi", "elevator"):
        assert fl.max_difference[name] < 1e-9 * max(1.0, float(np.max(np.abs(log[name])))), name
    out = tmp_path / "inputs.rrd"
    record_inputs_flight(fl, out, args={"aircraft": "f86", "dt": None, "mapping": {}})
    rec = open_recording(out)
    t, alpha_rec = rec.series("/recorded/aero_angles/alpha")
    assert t.size == len(log)
    np.testing.assert_allclose(alpha_rec[:, 0], np.degrees(log["alpha"]), rtol=1e-15)
    assert rec.series("/recorded/controls/elevator")[1].shape == (len(log), 1)
    views = __import__("flightsim.recording.replay").recording.replay.blueprint_views(out)
    assert ("TimeSeries", "α, β [deg]") in views
    # the CLI, and the replay of its recording
    rrd = tmp_path / "cli.rrd"
    capsys.readouterr()
    assert main(["replay", "--inputs", str(csv_path), "f86", "--rrd", str(rrd)]) == 0
    text = capsys.readouterr().out
    assert "largest |flown - recorded|" in text and f"wrote {rrd}" in text
    assert main(["replay", str(rrd)]) == 0
    assert "bit-for-bit identical" in capsys.readouterr().out


def write_jsbsim_csv(path, log, elevator_column="fcs/elevator-pos-rad", elevator_factor=1.0):
    """A JSBSim-style CSV log of a flightsim flight: property names, JSBSim's units."""
    cols = {"Time": log.t, "velocities/vt-fps": log["V"], "aero/alpha-deg": np.degrees(log["alpha"]),
            "aero/beta-rad": log["beta"], "attitude/theta-rad": log["theta"],
            "attitude/phi-deg": np.degrees(log["phi"]), "velocities/q-rad_sec": log["q"],
            "position/h-sl-ft": log["h"], elevator_column: log["elevator_cmd"] * elevator_factor,
            "fcs/left-aileron-pos-rad": log["aileron_cmd"], "fcs/throttle-pos-norm[0]": log["throttle_cmd"]}
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(list(cols))
        w.writerows(np.column_stack(list(cols.values())).tolist())


def test_jsbsim_csv_columns_are_mapped_and_converted(tmp_path):
    params = build(load_aircraft("f86"))
    log = pulsed_flight(params)
    path = tmp_path / "jsbsim.csv"
    write_jsbsim_csv(path, log)
    fl = fly_inputs(path, "f86")
    assert fl.file.kind == "jsbsim"
    assert fl.controls == ["throttle", "elevator", "aileron"] and fl.held == ["rudder"]
    assert set(fl.overlay) == {"V", "alpha", "beta", "theta", "phi", "q", "h"}
    np.testing.assert_allclose(fl.overlay["alpha"], log["alpha"], rtol=1e-14)  # deg -> rad
    # the initial state is rebuilt from V, alpha, theta, q, h (u, v, w, the quaternion, sensor and
    # actuator states in equilibrium), so the flight agrees to round-off of that reconstruction
    assert fl.max_difference["V"] < 1e-6 and fl.max_difference["alpha"] < 1e-9
    assert fl.max_difference["h"] < 1e-6
    # a column with another name and sign, mapped by hand
    path2 = tmp_path / "custom.csv"
    write_jsbsim_csv(path2, log, elevator_column="fcs/my-elevator", elevator_factor=-1.0)
    fl2 = fly_inputs(path2, "f86", mapping=parse_mapping(["fcs/my-elevator=elevator*-1"]))
    assert "elevator" in fl2.controls and fl2.max_difference["alpha"] < 1e-9
    assert JSBSIM_SIGNALS["aero/alpha-deg"] == ("alpha", DEG)


def test_inputs_bad_input(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("when,elevator\n0,0\n1,0\n")
    with pytest.raises(FlightFileError, match="first column 't \\[s\\]'"):
        fly_inputs(bad, "f86")
    nocontrols = tmp_path / "noctl.csv"
    nocontrols.write_text("Time,velocities/vt-fps\n0,275\n0.1,275\n0.2,275\n")
    with pytest.raises(FlightFileError, match="no control columns"):
        fly_inputs(nocontrols, "f86")
    for item, text in (("x", "COLUMN=NAME"), ("a=b*two", "COLUMN=NAME")):
        with pytest.raises(FlightFileError, match=text):
            parse_mapping([item])
    with pytest.raises(FlightFileError, match="no such column"):
        fly_inputs(nocontrols, "f86", mapping={"fcs/nothing": ("elevator", 1.0)})
    with pytest.raises(FlightFileError, match="neither a control"):
        fly_inputs(nocontrols, "f86", mapping={"velocities/vt-fps": ("flaps", 1.0)})
    capsys.readouterr()
    assert main(["replay", "--inputs", str(bad), "f86", "--no-rrd"]) == 2
    assert "first column" in capsys.readouterr().err
    with pytest.raises(RecordingError):
        open_recording(bad)


def test_csv_inputs_are_checked_line_by_line(tmp_path, capsys):
    """Every bad CSV input is one line naming the file, the line and column, what was expected
    and what was found, and exit 2 (the validation layer's read_csv_table and the mapping)."""
    params = build(load_aircraft("f86"))
    log = pulsed_flight(params, duration=0.5)
    good = log.to_csv(tmp_path / "good.csv").read_text().splitlines()
    head = good[0].split(",")
    col = {h.rsplit(" [", 1)[0]: j for j, h in enumerate(head)}

    def with_cell(line, name, value):
        rows = [r.split(",") for r in good]
        rows[line - 1][col[name]] = value
        return "\n".join(",".join(r) for r in rows) + "\n"

    def headed(old, new):
        return "\n".join([good[0].replace(old, new)] + good[1:]) + "\n"

    rad = "[rad]"
    cases = {
        "nan.csv": (with_cell(3, "alpha", "nan"),
                    f"line 3, column 'alpha {rad}': expected a finite number, found nan"),
        "word.csv": (with_cell(4, "q", "fast"),
                     "line 4, column 'q [rad/s]': expected a number, found 'fast'"),
        "time.csv": (with_cell(5, "t", "0"),
                     "line 5, column 't [s]': expected a time after the previous line's"),
        "limit.csv": (with_cell(6, "elevator_cmd", "1.5"),
                      f"line 6, column 'elevator_cmd {rad}': expected elevator within its limits"),
        "unknown.csv": (headed("alpha [rad]", "alfa [rad]"),
                        f"column 'alfa {rad}': expected a column of F-86's flight log (a signal, a state "
                        "or a <control>_cmd) (did you mean 'alpha'?), found an unknown name"),
        "unit.csv": (headed("alpha [rad]", "alpha [deg]"),
                     "column 'alpha [deg]': expected alpha in [rad], found [deg]"),
        "twice.csv": (headed("beta [rad]", "alpha [rad]"),
                      f"expected unique column names, found 'alpha {rad}'"),
        "short.csv": ("\n".join(good[:2]) + "\n",
                      "expected a header and at least two lines of data, found 1"),
        "latin1.csv": (None, "not a text CSV file"),
    }
    for name, (text, message) in cases.items():
        f = tmp_path / name
        if text is None:
            f.write_bytes(("\n".join(good) + "\n").encode().replace(b"t [s]", b"t [s]\xe9", 1))
        else:
            f.write_text(text)
        with pytest.raises(FlightFileError, match=re.escape(message)):
            fly_inputs(f, "f86")
        capsys.readouterr()
        assert main(["replay", "--inputs", str(f), "f86", "--no-rrd"]) == 2, name
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and str(f) in err and message in err, err


def test_recordings_are_checked_before_the_reader_sees_them(tmp_path):
    """Foreign files, older formats, empty and damaged ones, and a size bound: one line each."""
    from flightsim.validation import check_recording_file

    f = tmp_path / "x.rrd"
    unknown_kind = b"RRF2" + bytes(8) + (7).to_bytes(8, "little") + bytes(8)
    for content, message in ((b"", "found an empty file"), (b"PK\x03\x04zipzip", "a file of another kind"),
                             (b"RRF1" + bytes(40), "an older Rerun format (RRF1)"),
                             (unknown_kind, "but message 0 at byte 12: unknown kind 7")):
        f.write_bytes(content)
        with pytest.raises(RecordingError, match=re.escape(message)):
            open_recording(f)
    f.write_bytes(b"RRF2" + bytes(100))
    with pytest.raises(RecordingError, match="expected a recording of at most 50 bytes"):
        check_recording_file(f, RecordingError, max_bytes=50)
    with pytest.raises(RecordingError, match="found a folder"):
        open_recording(tmp_path)


@pytest.mark.slow
def test_a_scenario_flight_re_flies_bit_for_bit(tmp_path):
    """``flightsim fly NAME`` recordings: the scenario flown twice records identical time histories.

    The F-86 glide-path/airspeed scenario (quick form) is flown by the CLI, then re-flown by
    ``refly_scenario`` from the properties a fly recording carries; every recording (flight) in
    the two files is compared.
    """
    from flightsim.recording.replay import open_recordings
    from flightsim.scenario.refly import refly_scenario, scenario_replay_properties

    first = tmp_path / "fly.rrd"
    assert main(["fly", "f86-glidepath-airspeed", "--quick", "--rrd", str(first)]) == 0
    props = scenario_replay_properties("f86-glidepath-airspeed", quick=True, extra={})
    again = tmp_path / "again.rrd"
    refly_scenario(props, again)
    a, b = open_recordings(first), open_recordings(again)
    assert len(a) == len(b) >= 2
    by_flight = {r.properties["flight"]: r for r in b}
    for r in a:
        assert compare_recordings(r, by_flight[r.properties["flight"]]) is None, r.properties["flight"]
