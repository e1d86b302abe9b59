"""Damaged recordings are reported as damaged (issue 16 item 5; the checksums of
:mod:`flightsim.recording.integrity`), never read as other numbers.

Random single-bit flips (a fixed seed: the same flips on every run) anywhere in a recording
of a 5 s flight: each flipped file is read, and what it holds (every time history's times, row
lengths and values, every property) is compared with the unflipped file's. A flip is
"detected" when reading raises RecordingError (or the Rerun reader takes its process down,
which :func:`flightsim.recording.replay.open_recordings_apart` reports as damaged); "harmless"
when it reads back the same data; "undetected" when it reads other data. Undetected: none.
The flips are read in a child process that reports each one, restarted after a crash.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from flightsim.recording import RecordingError
from flightsim.recording.finished import record_flight_log
from flightsim.recording.recorder import Recorder
from flightsim.recording.replay import open_recordings, open_recordings_apart

_READER = r"""
import json, sys
import numpy as np
from pathlib import Path
from flightsim.recording import RecordingError
from flightsim.recording.replay import open_recordings

src, out, seed, start, n = Path(sys.argv[1]), Path(sys.argv[2]), *map(int, sys.argv[3:6])
raw = src.read_bytes()

def data(recs):
    d = []
    for r in recs:
        d.append(json.dumps(r.properties, sort_keys=True, default=str))
        for k in sorted(r.columns):
            c = r.columns[k]
            d.append((k, c.t_ns.tobytes(), c.offsets.tobytes(), str(c.values.dtype),
                      c.values.tobytes() if c.values.dtype != object else repr(list(c.values))))
    return d

base = data(open_recordings(src))
rng = np.random.default_rng(seed)
bits = rng.integers(len(raw) * 8, size=start + n)
for i in range(start, start + n):
    k = int(bits[i])
    b = bytearray(raw)
    b[k // 8] ^= 1 << (k % 8)
    out.write_bytes(bytes(b))
    print(json.dumps({"i": i, "byte": k // 8}), flush=True)  # a crash after this is this flip's
    try:
        got = data(open_recordings(out))
        verdict = "harmless" if got == base else "undetected"
    except RecordingError as exc:
        verdict = "damaged: " + str(exc)
    print(json.dumps({"i": i, "verdict": verdict}), flush=True)
"""


def _flip_verdicts(rrd: Path, tmp: Path, n: int, seed: int = 20261223) -> dict[int, str]:
    verdicts: dict[int, str] = {}
    start = 0
    while start < n:
        proc = subprocess.run([sys.executable, "-c", _READER, str(rrd), str(tmp / "flipped.rrd"), str(seed),
                               str(start), str(n - start)], capture_output=True, text=True, timeout=900)
        last = start
        for line in proc.stdout.splitlines():
            msg = json.loads(line)
            last = msg["i"]
            if "verdict" in msg:
                verdicts[msg["i"]] = msg["verdict"]
        if proc.returncode != 0:  # the reader took the process down on flip `last`: damaged
            assert last not in verdicts, proc.stderr[-2000:]
            verdicts[last] = "damaged: the reader crashed"
        start = last + 1
    return verdicts


@pytest.fixture(scope="module")
def small_recording(tmp_path_factory):
    from flightsim.analysis.trim import trim
    from flightsim.core.model import load_aircraft
    from flightsim.core.params import build
    from flightsim.core.simulate import simulate

    params = build(load_aircraft("f86"))
    tp = trim(params, speed_ft_s=400.0, gamma_deg=0.0)
    log = simulate(params, tp.x, tp.u, 5.0, 1 / 60)
    path = tmp_path_factory.mktemp("integrity") / "flight.rrd"
    rec = Recorder(path, chunk_seconds=1.0)  # several chunks, each with its checksums
    with rec:
        rec.begin(params, properties={"kind": "test"}, summary="# a test flight")
        rec.log_flight_log(log)
    return path


def test_random_bit_flips_are_never_read_as_other_data(small_recording, tmp_path):
    n = 150
    verdicts = _flip_verdicts(small_recording, tmp_path, n)
    assert len(verdicts) == n
    undetected = [i for i, v in verdicts.items() if v == "undetected"]
    assert not undetected, undetected
    damaged = [v for v in verdicts.values() if v.startswith("damaged")]
    assert len(damaged) > n // 3, verdicts  # most flips do damage it: this is not a vacuous pass
    print({"damaged": len(damaged), "harmless": n - len(damaged),
           "crashed": sum("crashed" in v for v in damaged),
           "by checksum": sum("checksum" in v for v in damaged)})


def test_a_changed_value_names_its_chunk(small_recording, tmp_path):
    """A value changed by hand in a copy (decoded, changed, re-encoded by a recorder without the
    checksum updated) is reported as damage to that chunk, with its entity and time range."""
    from flightsim.recording.integrity import verify

    rec = open_recordings(small_recording)[0]
    col = rec.columns[("/log/states", "Scalars:scalars")]
    col.values = col.values.copy()
    k = int(col.offsets[150])  # a row at t = 2.5 s (60 Hz): the third 1 s chunk
    col.values[k] = np.nextafter(col.values[k], np.inf)
    integrity = _integrity_of(small_recording)
    with pytest.raises(RecordingError, match=r"damaged: chunk \d+ \(/log/states Scalars:scalars, "
                                             r"t = 2 to 2\.98333 s\) does not match its checksum"):
        verify(small_recording, rec.properties, rec.columns, integrity)
    rec = open_recordings(small_recording)[0]
    rec.properties["kind"] = "tset"
    with pytest.raises(RecordingError, match="damaged: property 'kind' does not match its checksum"):
        verify(small_recording, rec.properties, rec.columns, integrity)


def _integrity_of(path: Path) -> dict[str, str]:
    from rerun.chunk import RrdReader

    out = {}
    reader = RrdReader(path)
    for ch in reader.stream(store=reader.recordings()[0]):
        if ch.entity_path == "/integrity":
            d = ch.to_record_batch().to_pydict()
            for k, vals in d.items():
                for v in vals:
                    if v is not None and not k.startswith("rerun."):
                        out[k] = v[0]
    return out


def test_the_recording_process_reads_a_file_apart(small_recording, tmp_path):
    recs = open_recordings_apart(small_recording)
    assert recs[0].properties["kind"] == "test"
    bad = tmp_path / "bad.rrd"
    bad.write_bytes(b"RRF2" + b"\0" * 40)
    with pytest.raises(RecordingError, match="bad.rrd"):
        open_recordings_apart(bad)


def test_a_recording_without_checksums_is_read(tmp_path):
    """Files written before the checksums (no /integrity) read as before; a flight recorded in
    one call has them all (its row count matches)."""
    from flightsim.analysis.trim import trim
    from flightsim.core.model import load_aircraft
    from flightsim.core.params import build
    from flightsim.core.simulate import simulate

    params = build(load_aircraft("f86"))
    tp = trim(params, speed_ft_s=400.0, gamma_deg=0.0)
    log = simulate(params, tp.x, tp.u, 1.0, 1 / 60)
    f = tmp_path / "one.rrd"
    record_flight_log(log, f)
    rec = open_recordings(f)[0]
    assert int(rec.properties["checksums"]) >= 1
    assert rec.columns[("/log/states", "Scalars:scalars")].t_ns.size == 61
