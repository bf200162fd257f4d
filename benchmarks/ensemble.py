"""Ensemble throughput for the Table 2 scene: a plain in-process loop, a multiprocessing pool, and the
Dask runner (embedded LocalCluster) with 1 and 2 workers, in one invocation; medians of --repeat.

One "eruption" is what `ballistic-sim ensemble` does per run: the eruption simulated with collisions
on and with collisions off from the same seed (compiled engine, all pairs) and both counted into the
hazard accumulator (default grid). Every method reduces to the identical accumulator (checked).
Worker start-up and the numba warm-up are excluded from the rates and reported separately.

    .venv/bin/python benchmarks/ensemble.py            # writes benchmarks/results/ensemble.json
    .venv/bin/python benchmarks/ensemble.py --runs 40 --repeat 1 --out /tmp/quick.json
"""
from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import platform
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from ballistic_sim.ensemble.hazard import HazardAccumulator, HazardSpec  # noqa: E402
from ballistic_sim.ensemble.runner import Ensemble, dask_client, run_batch, warm_up  # noqa: E402
from ballistic_sim.physics.scene import default_scene  # noqa: E402

ROOT = 1


def timed(fn) -> tuple[float, object]:
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


def in_process(scene, runs, spec, batch):
    acc = HazardAccumulator(spec)
    for first in range(0, runs, batch):
        acc.merge(run_batch(scene, ROOT, range(first, min(first + batch, runs)), spec))
    return acc


def pool_run(pool, scene, runs, spec, batch):
    acc = HazardAccumulator(spec)
    futures = [pool.submit(run_batch, scene, ROOT, list(range(f, min(f + batch, runs))), spec)
               for f in range(0, runs, batch)]
    for f in futures:
        acc.merge(f.result())
    return acc


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--out", type=Path, default=REPO / "benchmarks" / "results" / "ensemble.json")
    a = ap.parse_args()
    scene, spec = default_scene(), HazardSpec()
    batch_for = {w: max(1, min(50, a.runs // (8 * w))) for w in a.workers}  # the runner's default
    rows, reference = [], None

    def record(method, workers, walls, acc, startup_s=None):
        nonlocal reference
        if reference is None:
            reference = acc
        assert acc.equals(reference), f"{method} with {workers} workers gave a different result"
        med = statistics.median(walls)
        rows.append({"method": method, "workers": workers, "runs": a.runs, "wall_s": walls, "median_wall_s": med,
                     "eruptions_per_s": a.runs / med, "startup_s": startup_s})
        print(f"{method:>16} x{workers}: {a.runs / med:7.1f} eruptions/s (median of {len(walls)}, "
              f"{med:.2f} s; start-up {startup_s if startup_s is None else round(startup_s, 2)} s)", flush=True)

    warm_up()
    walls, acc = [], None
    for _ in range(a.repeat):
        w, acc = timed(lambda: in_process(scene, a.runs, spec, batch_for[1]))
        walls.append(w)
    record("in-process loop", 1, walls, acc)

    ctx = multiprocessing.get_context("spawn")
    for k in a.workers:
        t = time.perf_counter()
        with ProcessPoolExecutor(k, mp_context=ctx, initializer=warm_up) as pool:
            list(pool.map(time.sleep, [0.01] * k))  # every worker started and warmed
            startup = time.perf_counter() - t
            walls = []
            for _ in range(a.repeat):
                w, acc = timed(lambda: pool_run(pool, scene, a.runs, spec, batch_for[k]))
                walls.append(w)
        record("multiprocessing", k, walls, acc, startup)

    for k in a.workers:
        t = time.perf_counter()
        with dask_client(workers=k) as client:
            ens = Ensemble(client, progress=False)
            startup = time.perf_counter() - t
            walls = []
            for _ in range(a.repeat):
                w, (acc, _) = timed(lambda: ens.run(scene, a.runs, spec, root_seed=ROOT))
                walls.append(w)
        record("dask", k, walls, acc, startup)

    by = {(r["method"], r["workers"]): r["eruptions_per_s"] for r in rows}
    overhead = {}
    for k in a.workers:
        base = by[("in-process loop", 1)] if k == 1 else by[("multiprocessing", k)]
        overhead[f"dask_vs_{'in_process' if k == 1 else 'multiprocessing'}_{k}_workers"] = \
            1.0 - by[("dask", k)] / base
    report = {
        "command": " ".join(["benchmarks/ensemble.py"] + sys.argv[1:]),
        "machine": f"{platform.machine()}, {os.cpu_count()} CPUs, {platform.system()}, Python {platform.python_version()}",
        "scene": scene.name, "what": "eruptions/s; one eruption = collisions on + off from one seed, accumulated",
        "batch_size": batch_for, "rows": rows, "dask_overhead_fraction": overhead,
    }
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(report, indent=2) + "\n")
    print(json.dumps(overhead, indent=2))
    print(f"-> {a.out}")


if __name__ == "__main__":
    main()
