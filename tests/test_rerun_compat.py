"""What differs between the tested rerun-sdk releases is handled in one place; a damaged or
foreign-version recording is named as such, in one line."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest
from flightsim.core.model import load_aircraft
from flightsim.core.params import build
from flightsim.core.simulate import simulate
from flightsim.core.state import make_state
from flightsim.recording import RecordingError
from flightsim.recording import compat as rerun_compat
from flightsim.recording.finished import record_flight_log
from flightsim.recording.replay import open_recordings
from flightsim.validation import rrd_framing_problem

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    p = build(load_aircraft("f86"))
    ref = p.aircraft.reference
    x0 = make_state(p, V=ref["speed"].value, altitude=5000.0, alpha=ref["alpha"].value,
                    theta=ref["alpha"].value + ref["gamma"].value, controls={"throttle": 0.3})
    log = simulate(p, x0, lambda t: {"throttle": 0.3}, 1.0, 1.0 / 120)
    path = tmp_path_factory.mktemp("rrd") / "good.rrd"
    record_flight_log(log, path)
    return path


def test_the_declared_range_is_the_tested_one():
    deps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    (spec,) = [d for d in deps if d.startswith("rerun-sdk")]
    lo, hi = re.fullmatch(r"rerun-sdk>=0\.(\d+),<0\.(\d+)", spec).groups()
    assert (int(lo), int(hi) - 1) == rerun_compat.TESTED_MINORS
    assert rerun_compat.TESTED_MINORS[0] <= rerun_compat.sdk_version()[1] <= rerun_compat.TESTED_MINORS[1]


def test_a_whole_file_has_no_framing_problem_and_names_its_writer(good):
    assert rrd_framing_problem(good) is None
    assert rerun_compat.file_version(good) == rerun_compat.sdk_version()
    assert rerun_compat.version_mismatch(good) is None


def test_a_truncated_file_is_named_truncated(good, tmp_path):
    data = good.read_bytes()
    bad = tmp_path / "cut.rrd"
    # the second message's 16-byte header starts after the 12-byte stream header and the first
    # message (its length is the header's second little-endian u64): cut inside that header,
    # inside that message's body, and at half the file
    first_len = int.from_bytes(data[20:28], "little")
    second = 12 + 16 + first_len
    for cut in (second + 5, second + 16 + 1, len(data) // 2):
        bad.write_bytes(data[:cut])
        assert "truncated" in rrd_framing_problem(bad), cut
    bad.write_bytes(data[: len(data) // 2])
    with pytest.raises(RecordingError,
                       match=r"cut\.rrd: damaged: a Rerun recording, but message \d+ at byte \d+.*truncated"):
        open_recordings(bad)


def test_zeroed_bytes_in_the_middle_are_named_damaged(good, tmp_path):
    data = bytearray(good.read_bytes())
    mid = len(data) // 2
    data[mid:mid + 4096] = bytes(4096)
    bad = tmp_path / "zeroed.rrd"
    bad.write_bytes(bytes(data))
    with pytest.raises(RecordingError, match=r"zeroed\.rrd: damaged"):
        open_recordings(bad)


def test_another_minor_is_named_with_the_version_to_install(good, tmp_path):
    data = bytearray(good.read_bytes())
    other = 44 if rerun_compat.sdk_version()[1] != 44 else 45
    data[5] = other
    f = tmp_path / "other.rrd"
    f.write_bytes(bytes(data))
    msg = rerun_compat.version_mismatch(f)
    assert msg.startswith(f"{f}: written by rerun-sdk 0.{other}.")
    assert msg.endswith(f"python3 -m pip install 'rerun-sdk==0.{other}.*'")
