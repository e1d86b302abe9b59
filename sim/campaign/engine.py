"""Campaigns on Dask: chunks of samples flown on workers, streamed back into Parquet.

The default is an embedded ``dask.distributed.LocalCluster`` of ``workers`` processes with one
thread each; ``scheduler="tcp://HOST:PORT"`` uses a running cluster instead. The client
resolves the case once (:func:`flightsim.campaign.sample.prepare`), flies a chunk of one sample
itself (which compiles the batched kernel, :mod:`flightsim.campaign.batch`, into numba's on-disk
cache, or loads it from there), has every worker do the same (:func:`warm_worker`, all at
once), then sends the chunks, a few more than the workers in flight at a time (a million
samples never wait in memory; each chunk's table is released once written). Every worker
process imports :mod:`flightsim` before any kernel (unpickling the case does), so its
``NUMBA_CACHE_DIR`` is the package's, and it loads the compiled kernel from the cache once,
not once per task.

Output folder::

    manifest.json           scenario, dispersion file (and its SHA-256), seed, n, chunk size
    chunks/chunk-NNNNN.parquet   one per finished chunk (the state --resume continues from)
    samples.parquet         every row, streamed per chunk as chunks finish (ParquetWriter)

A chunk's file is written (to a temporary name, then renamed) as soon as its results come
back, so an interrupted campaign keeps its finished chunks; ``resume=True`` flies only the
missing ones and rewrites ``samples.parquet`` with identical rows (sample k depends on the
seed and k alone).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from flightsim.campaign.batch import fly_batch
from flightsim.campaign.dispersions import Dispersions
from flightsim.campaign.kernel import fly_leg
from flightsim.campaign.sample import Prepared

CHUNK_DEFAULT = 50


class CampaignError(ValueError):
    """A campaign that cannot run as asked (bad folder for --resume, ...)."""


def schema(prep: Prepared, disp: Dispersions) -> pa.Schema:
    """The columns of ``samples.parquet``."""
    fields = [pa.field("sample", pa.int64())]
    fields += [pa.field(c, pa.float64()) for c in disp.columns]
    fields += [pa.field(m.name, pa.bool_() if m.kind == "true" else pa.float64()) for m in prep.case.metrics]
    fields += [pa.field("margin", pa.float64()), pa.field("passed", pa.bool_()),
               pa.field("stop_reason", pa.string())]
    return pa.schema(fields)


def kernel_compiles() -> int:
    """How many times this process compiled the campaign kernel instead of loading it from
    numba's cache (0 when every signature came from the cache)."""
    return int(sum(fly_leg.stats.cache_misses.values()) + sum(fly_batch.stats.cache_misses.values()))


def run_chunk(prep: Prepared, disp: Dispersions, seed: int, first: int,
              last: int) -> tuple[int, pa.Table, float, int]:
    """Fly samples ``first .. last-1`` (one batched compiled call): ``(first, table, seconds,
    kernel compiles in this process so far)`` (a Dask task)."""
    t0 = time.perf_counter()
    rows = prep.fly_chunk(disp, seed, first, last)
    sch = schema(prep, disp)
    table = pa.Table.from_pylist(rows, schema=sch)
    return first, table, time.perf_counter() - t0, kernel_compiles()


def warm_worker(prep: Prepared, disp: Dispersions, seed: int) -> int:
    """Load the batched kernel on this worker (flying sample 0, result dropped): the kernel
    compiles in this process so far (a Dask task, one per worker before the chunks; a JSBSim case
    compiles nothing: it loads JSBSim and flies its sample 0)."""
    prep.fly_chunk(disp, seed, 0, 1)
    return kernel_compiles()


def _progress_enabled() -> bool:
    return sys.stderr.isatty() and os.environ.get("CI", "").lower() != "true"


def _file_hash(path: str) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


@dataclass
class CampaignRun:
    """What :func:`run` did."""

    out: Path
    table: Path
    n: int
    chunks_flown: int
    chunks_resumed: int
    wall_s: float
    flight_s: float
    workers: int
    scheduler: str
    fly_wall_s: float = 0.0  # from the first chunk sent to the last result (no start-up, no warm-up)
    worker_compiles: int = 0  # kernel compilations on the workers (0: all loaded from the cache)
    startup_s: float = 0.0  # from the call to the first chunk sent: design reuse, cluster, warm-up


def chunk_path(out: Path, first: int) -> Path:
    return out / "chunks" / f"chunk-{first:09d}.parquet"


def run(prep: Prepared, disp: Dispersions, n: int, seed: int, out: str | Path, *, workers: int = 2,
        scheduler: str | None = None, resume: bool = False, chunk: int = CHUNK_DEFAULT,
        progress: bool | None = None, on_chunk=None) -> CampaignRun:
    """Fly ``n`` samples on Dask into ``out`` (see the module docstring).

    ``on_chunk(samples done, n)`` is called after each chunk is written. A
    :class:`KeyboardInterrupt` (Ctrl-C) leaves the finished chunks in ``out/chunks`` and carries
    ``chunks_kept`` and ``chunks_total``; ``resume=True`` completes the campaign."""
    from dask.distributed import Client, LocalCluster, as_completed

    out = Path(out)
    t0 = time.perf_counter()
    manifest = {"format": "flightsim-campaign-1", "scenario": prep.case.scenario,
                "dispersions": str(disp.path), "dispersions_sha256": _file_hash(disp.path),
                "seed": int(seed), "n": int(n), "chunk": int(chunk)}
    mpath = out / "manifest.json"
    if resume and mpath.exists():
        old = json.loads(mpath.read_text())
        for k in ("scenario", "dispersions_sha256", "seed", "chunk"):
            if old.get(k) != manifest[k]:
                raise CampaignError(f"{out}: --resume: the folder holds a campaign with {k} "
                                    f"{old.get(k)!r}, this one has {manifest[k]!r}")
    elif not resume and (out / "chunks").exists() and any((out / "chunks").iterdir()):
        for p in (out / "chunks").glob("chunk-*.parquet"):
            p.unlink()
    (out / "chunks").mkdir(parents=True, exist_ok=True)
    mpath.write_text(json.dumps(manifest, indent=2) + "\n")
    bounds = [(a, min(a + chunk, n)) for a in range(0, n, chunk)]
    sch = schema(prep, disp)
    done = {a for a, _ in bounds if chunk_path(out, a).exists()} if resume else set()
    todo = [(a, b) for a, b in bounds if a not in done]
    show = _progress_enabled() if progress is None else progress
    # the kernel compiled (or loaded from the cache) here, before any worker needs it
    prep.fly_chunk(disp, seed, 0, 1)
    table_path = out / "samples.parquet"
    tmp_table = out / "samples.parquet.part"
    writer = pq.ParquetWriter(tmp_table, sch)
    n_done = 0
    n_pass = 0
    flight_s = 0.0
    worker_compiles = 0
    try:
        for a, _ in bounds:
            if a in done:
                t = pq.read_table(chunk_path(out, a), schema=sch)
                writer.write_table(t)
                n_done += t.num_rows
                n_pass += int(np.sum(t.column("passed").to_numpy(zero_copy_only=False)))
        if todo:
            if scheduler:
                client = Client(scheduler, timeout="30s")
                cluster = None
            else:
                cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                       dashboard_address=None, silence_logs=40)
                client = Client(cluster)
            try:
                names = list(client.scheduler_info()["workers"])
                n_workers = len(names)
                fp, fd = client.scatter([prep, disp], broadcast=True)
                # each worker imports flightsim and loads the kernels from the cache (1-2 s, once)
                # before the first chunk is sent, all at once: fly_wall_s then times the flights
                warm = [client.submit(warm_worker, fp, fd, seed, workers=[w], allow_other_workers=False,
                                      pure=False) for w in names]
                worker_compiles = max(client.gather(warm), default=0)
                warm_s = time.perf_counter() - t0
                # a bounded number of chunks in flight: a million samples never wait in memory
                window = max(4, 3 * n_workers)
                queue = iter(todo)
                t_start = time.perf_counter()
                pending = as_completed([client.submit(run_chunk, fp, fd, seed, a, b, pure=False)
                                        for a, b in itertools.islice(queue, window)])
                for fut in pending:
                    a, table, secs, compiles = fut.result()
                    fut.release()
                    nxt = next(queue, None)
                    if nxt is not None:
                        pending.add(client.submit(run_chunk, fp, fd, seed, *nxt, pure=False))
                    worker_compiles = max(worker_compiles, compiles)
                    flight_s += secs
                    p = chunk_path(out, a)
                    part = p.with_suffix(".part")
                    pq.write_table(table, part)
                    part.replace(p)
                    writer.write_table(table)
                    n_done += table.num_rows
                    n_pass += int(np.sum(table.column("passed").to_numpy(zero_copy_only=False)))
                    if on_chunk is not None:
                        on_chunk(n_done, n)
                    if show:
                        el = time.perf_counter() - t_start
                        flown = n_done - sum(min(a2 + chunk, n) - a2 for a2 in done)
                        rate = flown / el if el > 0 else 0.0
                        eta = (n - n_done) / rate if rate > 0 else float("nan")
                        print(f"\r{n_done}/{n} samples, {n_pass} passed, ETA {eta:.0f} s   ",
                              end="", file=sys.stderr, flush=True)
                fly_wall = time.perf_counter() - t_start
                if show:
                    print(file=sys.stderr)
            finally:
                client.close()
                if cluster is not None:
                    cluster.close()
        else:
            n_workers = 0
            fly_wall = 0.0
            warm_s = time.perf_counter() - t0
    except KeyboardInterrupt as exc:
        exc.chunks_kept = sum(chunk_path(out, a).exists() for a, _ in bounds)
        exc.chunks_total = len(bounds)
        raise
    finally:
        writer.close()
    tmp_table.replace(table_path)
    return CampaignRun(out, table_path, n, len(todo), len(done), time.perf_counter() - t0, flight_s,
                       n_workers, scheduler or f"LocalCluster({workers} processes)", fly_wall,
                       worker_compiles, warm_s)


@contextmanager
def localhost_scheduler(workers: int = 2, nanny: bool = True,
                        timeout_s: float = 120.0) -> Iterator[tuple[str, list[subprocess.Popen]]]:
    """A ``dask scheduler`` and ``workers`` one-thread ``dask worker`` processes on localhost, as a
    user starts them for ``--scheduler``: yields ``(address, worker processes)`` once all have
    registered, and stops them on leaving. ``nanny=False``: workers without a nanny (killing one
    kills the worker, not a process that restarts it)."""
    from dask.distributed import Client  # lazy: Dask's client is only needed here and in run

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    addr = f"tcp://127.0.0.1:{port}"
    dask = Path(sys.executable).with_name("dask")
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "env": os.environ.copy()}
    procs = [subprocess.Popen([str(dask), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], **quiet)]
    extra = ["--nworkers", "1"] if nanny else ["--no-nanny"]
    procs += [subprocess.Popen([str(dask), "worker", addr, "--nthreads", "1", *extra,
                                "--no-dashboard"], **quiet) for _ in range(workers)]
    try:
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                with Client(addr, timeout="5s") as c:
                    if len(c.scheduler_info()["workers"]) == workers:
                        break
            except OSError:
                pass
            if time.monotonic() > deadline:
                raise RuntimeError(f"the localhost scheduler and its {workers} workers did not come up "
                                   f"within {timeout_s:g} s")
            time.sleep(0.5)
        yield addr, procs[1:]
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
