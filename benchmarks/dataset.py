"""Throughput of dataset generation (issue 10): ``python benchmarks/dataset.py [N]``.

Evaluates one representative design (Latin hypercube, ends-dense LHS and a small full
factorial, roughly the reference's mix of ~80 000 LHS + ~50 000 factorial states) of about
N states (default 540) through the dataset's chunk function on the one runner:

- ``serial``: this process (``scheduler="serial"``);
- ``new local``: the default path, a new local Dask cluster of 2 workers for the run
  (its start, the workers' imports and its close are in the wall time);
- ``warm local``: the same 2-worker cluster started and warmed once, used by address, with
  several chunk sizes: the steady rate of a long run.

Columns: ``wall/s`` states per second of wall time; ``steady/s`` the same without the
cluster start; ``cpu ms`` CPU time per state inside the chunk function (where the work
runs); ``share`` CPU time / (wall × workers), the part of the cores the run got (1.0 on an
idle machine); ``130k min`` the projected wall time of the reference's 130 000-state
dataset (start + 130 000 / steady rate). The issue's target: <= 15 min on 2 cores, i.e.
>= 145 states/s. First the chunk function alone is timed (best of a few 64-state chunks):
the per-state cost least disturbed by other processes. The load average is printed with
every row: on a shared machine it explains the spread.
"""

from __future__ import annotations

import functools
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from solver.doe import Chunk, DesignSpace, build_design, evaluate_chunk, run_chunks
from solver.paths import default_model_path
from solver.thrust import load_thrust_bearing

OMEGA = 3600 * 2 * math.pi / 60
TARGET_STATES = 130_000
TARGET_S = 15 * 60
REPEATS = 5  # of the kernel timing (the minimum is the least disturbed by other processes)


def timed(fn, payload):
    """``fn(payload)`` with its CPU time (s) in the result (runs where the chunk runs)."""
    t0 = time.process_time()
    out = dict(fn(payload))
    out["cpu_s"] = np.array([time.process_time() - t0])
    return out


def _warm(payload):
    import solver.thrust  # noqa: F401  (the kernel's imports, once per worker)

    return {"x": np.zeros(1)}


def measure(fn, design, chunk, tmp, scheduler, workers=None):
    """(wall s, CPU s inside the chunk function) of one run of the whole design."""
    n = len(design)
    chunks = [
        Chunk(i, min(chunk, n - s), {"states": design.states[s : s + chunk],
                                     "speed_rad_s": design.speed_rad_s[s : s + chunk]})
        for i, s in enumerate(range(0, n, chunk))
    ]  # fmt: skip
    parts = tmp / f"run-{time.time_ns()}"
    r = run_chunks(functools.partial(timed, fn), chunks, parts, {"bench": str(parts)},
                   scheduler=scheduler, workers=workers, progress=False)  # fmt: skip
    cpu = sum(float(np.load(parts / f"chunk-{i:06d}.npz")["cpu_s"][0]) for i in r.computed)
    return r.wall_s, cpu


def main() -> None:
    from dask.distributed import Client, LocalCluster

    from solver.doe.runner import local_cluster_options

    n = int(sys.argv[1]) if len(sys.argv) > 1 else 540
    spec = load_thrust_bearing(default_model_path())
    space = DesignSpace.of(spec, OMEGA)
    text = f"lhs:{max(n // 2, 1)},ends:{max(n // 10, 1)},factorial:3x3x3x2x2x2"
    design = build_design(text, space, seed=0)
    fn = functools.partial(evaluate_chunk, spec, space.domain)
    print(f"design {text}: {len(design)} states at 3600 rpm, grid {spec.grid.n_radial}x"
          f"{spec.grid.n_circumferential} per pad; {os.cpu_count()} cores")  # fmt: skip
    # the kernel's cost with the least interference: best CPU time of a few 64-state chunks
    payload = {"states": design.states[:64], "speed_rad_s": design.speed_rad_s[:64]}
    best = min(float(timed(fn, payload)["cpu_s"][0]) for _ in range(REPEATS)) / 64
    print(f"chunk function, best of {REPEATS} x 64 states: {1e3 * best:.2f} ms CPU per state "
          f"= {1 / best:.0f} states/s per core (load {os.getloadavg()[0]:.2f})")  # fmt: skip
    rows = []

    def row(name, workers, chunk, wall, cpu, start_s):
        rate = len(design) / max(wall - start_s, 1e-9)  # steady: without the cluster start
        rows.append((name, workers, chunk, wall, len(design) / wall, rate,
                     1e3 * cpu / len(design), cpu / (wall * workers),
                     start_s + TARGET_STATES / rate, os.getloadavg()[0]))  # fmt: skip

    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        for chunk in (64, 256):
            row("serial", 1, chunk, *measure(fn, design, chunk, tmp, "serial"), 0.0)
        # the default path: a new local cluster per run (start and worker imports included)
        t0 = time.perf_counter()
        run_chunks(_warm, [Chunk(0, 1, None)], tmp / "start", {}, workers=2, progress=False)
        start_s = time.perf_counter() - t0
        row("new local", 2, 64, *measure(fn, design, 64, tmp, None, 2), start_s)
        # steady state: the same runs on one started, warmed cluster (by address)
        cluster = LocalCluster(**local_cluster_options(2))
        with cluster, Client(cluster) as client:
            client.run(_warm, None)
            for chunk in (16, 64, 256):
                w, c = measure(fn, design, chunk, tmp, cluster.scheduler_address)
                row("warm local", 2, chunk, w, c, 0.0)
    print(f"new local cluster of 2 (start, worker imports, close): {start_s:.1f} s")
    head = ("runner", "workers", "chunk", "wall s", "wall/s", "steady/s", "cpu ms", "share",
            "130k min", "load")  # fmt: skip
    print("  ".join(f"{h:>10}" for h in head))
    for r in rows:
        print(f"{r[0]:>10}  {r[1]:>10}  {r[2]:>10}  {r[3]:>10.1f}  {r[4]:>10.1f}  "
              f"{r[5]:>10.1f}  {r[6]:>10.2f}  {r[7]:>10.2f}  {r[8] / 60:>10.1f}  "
              f"{r[9]:>10.2f}")  # fmt: skip
    fastest = min((r for r in rows if r[1] == 2), key=lambda r: r[8])
    verdict = "meets" if fastest[8] <= TARGET_S else "misses"
    print(f"projection ({fastest[0]}, chunk {fastest[2]}): {TARGET_STATES} states in "
          f"{fastest[8] / 60:.1f} min ({verdict} the 15 min target, "
          f"{TARGET_STATES / TARGET_S:.0f} states/s); on 2 idle cores at the best kernel cost: "
          f"{TARGET_STATES * best / 2 / 60:.1f} min")  # fmt: skip


if __name__ == "__main__":  # the local cluster's worker processes re-import this file
    main()
