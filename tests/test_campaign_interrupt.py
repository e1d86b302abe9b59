"""Interrupted campaigns: Ctrl-C keeps the finished chunks and --resume completes the table with
the same rows; a worker killed mid-campaign costs nothing but time (Dask re-runs its chunks)."""

from __future__ import annotations

import math
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from flightsim.campaign import batch, engine
from flightsim.campaign import dispersions as dp
from flightsim.campaign import sample as sp

NAME = "x15-lateral-decoupling"
DELAY = ('format = "flightsim-dispersions-1"\nscenario = "x15-lateral-decoupling"\n'
         '[[dispersion]]\ntarget = "computation.delay"\ndistribution = "uniform"\nlow = 0.0\n'
         'high = 2.0\nunit = "frames"\nassumed = "test"\n')


@pytest.fixture(scope="module")
def case():
    from flightsim.scenario.discovery import get

    return get(NAME).campaign_case()


@pytest.fixture(scope="module")
def prep(case):
    return sp.prepare(case)


def _rows(path):
    return pq.read_table(path).sort_by("sample").to_pylist()


def _same(a: list[dict], b: list[dict]) -> bool:
    """Rows equal to the bit (NaN equal to NaN: a flight that left its envelope has NaN metrics)."""
    def eq(x, y):
        return x == y or (isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y))

    return len(a) == len(b) and all(r.keys() == q.keys() and all(eq(r[k], q[k]) for k in r)
                                    for r, q in zip(a, b, strict=True))


def _exe():
    return str(Path(sys.executable).with_name("flightsim"))


@pytest.mark.slow  # a campaign interrupted, then resumed, from the command line: ~1-2 min
def test_ctrl_c_keeps_finished_chunks_and_resume_completes_the_same_table(tmp_path, case, prep):
    disp_file = tmp_path / "delay.toml"
    disp_file.write_text(DELAY)
    out = tmp_path / "c"
    argv = [_exe(), "campaign", NAME, "--dispersions", str(disp_file), "-n", "30", "--chunk", "1",
            "--workers", "1", "--seed", "4", "--out", str(out), "--no-png", "--record-worst", "0"]
    p = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 600
    while len(list((out / "chunks").glob("chunk-*.parquet"))) < 3:
        assert p.poll() is None, p.communicate()
        assert time.monotonic() < deadline, "no chunk finished within 10 min"
        time.sleep(0.2)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=300)
    assert p.returncode == 130, err
    line = err.strip().splitlines()[-1]
    assert "interrupted" in line and "--resume" in line, err
    kept = sorted((out / "chunks").glob("chunk-*.parquet"))
    assert 3 <= len(kept) < 30 and not (out / "samples.parquet").exists()
    kept_rows = {r["sample"]: r for f in kept for r in pq.read_table(f).to_pylist()}
    r = subprocess.run([*argv, "--resume", "--json"], capture_output=True, text=True, timeout=900)
    assert r.returncode in (0, 1), r.stderr
    rows = _rows(out / "samples.parquet")
    assert [x["sample"] for x in rows] == list(range(30))
    d = dp.load(disp_file, case)
    fresh = batch.fly_chunk(prep, d, 4, 0, 30)  # the whole campaign, uninterrupted, in one call
    assert _same(rows, fresh)
    # the kept chunks were not flown again
    assert _same([rows[k] for k in kept_rows], list(kept_rows.values()))


@pytest.mark.slow  # a scheduler and two workers as processes, one killed mid-campaign: ~1-2 min
def test_a_killed_worker_loses_nothing(tmp_path, case, prep):
    d = dp.load(case.default_dispersions, case)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    addr = f"tcp://127.0.0.1:{port}"
    dask = str(Path(sys.executable).with_name("dask"))
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "env": os.environ.copy()}
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], **quiet)]
    workers = [subprocess.Popen([dask, "worker", addr, "--nthreads", "1", "--no-nanny", "--no-dashboard"],
                                **quiet) for _ in range(2)]
    procs += workers
    killed = []
    try:
        from dask.distributed import Client

        deadline = time.monotonic() + 90
        while True:
            try:
                with Client(addr, timeout="5s") as c:
                    if len(c.scheduler_info()["workers"]) == 2:
                        break
            except OSError:
                pass
            assert time.monotonic() < deadline, "the scheduler and two workers did not come up in 90 s"
            time.sleep(0.5)

        def kill_one(done, n):
            if not killed and done >= 2:
                workers[0].kill()  # SIGKILL: no goodbye to the scheduler
                killed.append(done)

        r = engine.run(prep, d, 12, 6, tmp_path / "remote", scheduler=addr, chunk=1, progress=False,
                       on_chunk=kill_one)
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
    assert killed and killed[0] < 12  # it died mid-campaign
    rows = _rows(r.table)
    assert [x["sample"] for x in rows] == list(range(12))
    assert _same(rows, batch.fly_chunk(prep, d, 6, 0, 12))
