"""Interrupted campaigns: Ctrl-C keeps the finished chunks and --resume completes the table with
the same rows; a worker killed mid-campaign costs nothing but time (Dask re-runs its chunks)."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from flightsim.campaign import batch, engine, report
from flightsim.campaign import dispersions as dp

NAME = "x15-lateral-decoupling"
DELAY = ('format = "flightsim-dispersions-1"\nscenario = "x15-lateral-decoupling"\n'
         '[[dispersion]]\ntarget = "computation.delay"\ndistribution = "uniform"\nlow = 0.0\n'
         'high = 2.0\nunit = "frames"\nassumed = "test"\n')


def _exe():
    return str(Path(sys.executable).with_name("flightsim"))


@pytest.mark.slow  # a campaign interrupted, then resumed, from the command line: ~1-2 min
def test_ctrl_c_keeps_finished_chunks_and_resume_completes_the_same_table(tmp_path):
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
    rows = report.table_rows(out / "samples.parquet")
    assert [x["sample"] for x in rows] == list(range(30))
    # the whole campaign, uninterrupted, from the command line too, in one chunk
    whole = tmp_path / "whole"
    uninterrupted = [_exe(), "campaign", NAME, "--dispersions", str(disp_file), "-n", "30", "--chunk", "30",
                     "--workers", "1", "--seed", "4", "--out", str(whole), "--no-png", "--record-worst", "0"]
    r = subprocess.run(uninterrupted, capture_output=True, text=True, timeout=900)
    assert r.returncode in (0, 1), r.stderr
    assert report.same_rows(rows, report.table_rows(whole / "samples.parquet"))
    # the kept chunks were not flown again
    assert report.same_rows([rows[k] for k in kept_rows], list(kept_rows.values()))


@pytest.mark.slow  # a scheduler and two workers as processes, one killed mid-campaign: ~1-2 min
def test_a_killed_worker_loses_nothing(tmp_path, case, prep):
    d = dp.load(case.default_dispersions, case)
    killed = []
    with engine.localhost_scheduler(2, nanny=False, timeout_s=90) as (addr, workers):
        def kill_one(done, n):
            if not killed and done >= 2:
                workers[0].kill()  # SIGKILL: no goodbye to the scheduler
                killed.append(done)

        r = engine.run(prep, d, 12, 6, tmp_path / "remote", scheduler=addr, chunk=1, progress=False,
                       on_chunk=kill_one)
    assert killed and killed[0] < 12  # it died mid-campaign
    rows = report.table_rows(r.table)
    assert [x["sample"] for x in rows] == list(range(12))
    assert report.same_rows(rows, batch.fly_chunk(prep, d, 6, 0, 12))
