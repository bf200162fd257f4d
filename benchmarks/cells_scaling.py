"""Cost per event against N, this checkout against other revisions, in one invocation.

Each run is a fresh process (``--worker``) that times ``CompiledEngine.run()`` alone (after a warm-up
on a tiny scene, so no compilation is timed). Each baseline revision (``--baseline A,B``: several) is
exported with ``git archive`` to a temporary folder and run from there (its own numba cache: its first
run compiles). Runs alternate baselines/current, so that a noisy, shared machine affects both alike; each figure is the
median of ``--repeat`` runs (each the fastest of ``--inner`` runs in its process); ``cpu`` is the
process's CPU time for the run, which a loaded machine disturbs less than the wall time. Memory: the
run's peak resident set above the process's size before it (ru_maxrss), and the peak of numpy's
allocations (tracemalloc, which counts an array grown in place by realloc twice for a moment, so it
overstates buffers grown that way).

    .venv/bin/python benchmarks/cells_scaling.py --baseline HEAD~3 --scene 20x100 --scene 2000x10
    .venv/bin/python benchmarks/cells_scaling.py --baseline none --scene 2000x100 --repeat 1   # current only
    .venv/bin/python benchmarks/cells_scaling.py --baseline main,HEAD~1 --scene 2000x10 --repeat 5   # three trees
    .venv/bin/python benchmarks/cells_scaling.py --baseline main --mode none --scene 20x100 --repeat 9 --inner 20
    /usr/bin/time -v .venv/bin/python benchmarks/cells_scaling.py --worker 2000x1000 --segment 1   # 2e6, in segments

A scene ``PxB`` is Table 2 with P bombs per burst and B bursts (``2000x100`` is the 2e5 scene of
benchmarks/speed.py). ``--mode cells|none`` picks the broad phase.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def worker(per_burst: int, bursts: int, mode: str, inner: int = 1, segment: float = 0.0) -> dict:
    import resource
    import time
    import tracemalloc

    from ballistic_sim.physics.compiled.engine import CompiledEngine
    from ballistic_sim.physics.engine import EngineConfig
    from ballistic_sim.physics.sampling import sample
    from ballistic_sim.physics.scene import load_scene

    def scene(p, b):
        return load_scene(ROOT / "config" / "stromboli_table2.yaml",
                          [f"bursts.particles_per_burst.mean={p}", f"bursts.last_burst_time={b * 0.1!r}"])

    tiny = scene(5, 3)
    CompiledEngine(sample(tiny, 1), EngineConfig.from_scene(tiny), mode).run()
    sc = scene(per_burst, bursts)
    initial, config = sample(sc, 1), EngineConfig.from_scene(sc)
    with open("/proc/self/statm") as f:
        rss0 = int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    engine = CompiledEngine(initial, config, mode)
    start, cpu0 = time.perf_counter(), time.process_time()
    run_through(engine, segment)
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu0
    peak = tracemalloc.get_traced_memory()[1] - base
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 - rss0
    tracemalloc.stop()
    walls, cpus = [wall], [cpu]
    for _ in range(inner - 1):  # the least disturbed of several runs in this process
        again = CompiledEngine(initial, config, mode)
        start, cpu0 = time.perf_counter(), time.process_time()
        run_through(again, segment)
        walls.append(time.perf_counter() - start)
        cpus.append(time.process_time() - cpu0)
    wall, cpu = min(walls), min(cpus)
    n, events = len(initial), engine.processed
    return {"particles": n, "events": events, "wall_s": wall, "cpu_s": cpu, "us_per_event": 1e6 * wall / events,
            "events_per_s": events / wall, "peak_bytes_per_particle": peak / n,
            "peak_rss_per_particle": rss / n, "counters": engine.counters}


def run_through(engine, segment: float) -> None:
    """The whole eruption: one ``run()``, or (``segment`` > 0) ``advance`` by ``segment`` s of the engine's
    clock at a time, each segment's events dropped (as a stream does once it has sent them: the memory of a
    run too large to hold)."""
    if segment <= 0:
        engine.run()
        return
    horizon = 0.0
    while not engine.advance(horizon).done:
        horizon += segment


def run_one(src: Path, per_burst: int, bursts: int, mode: str, timeout: float, inner: int = 1,
            cpu: int | None = None) -> dict:
    env = dict(os.environ, PYTHONPATH=str(src))
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", f"{per_burst}x{bursts}", "--mode", mode,
           "--inner", str(inner)]
    if cpu is not None:
        cmd = ["taskset", "-c", str(cpu), *cmd]
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout, check=True, cwd=src)
    return json.loads(out.stdout.strip().splitlines()[-1])


def export(rev: str, into: Path) -> Path:
    archive = subprocess.run(["git", "archive", rev, "ballistic_sim", "config"], cwd=ROOT, capture_output=True,
                             check=True).stdout
    into.mkdir(parents=True, exist_ok=True)
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive, check=True)
    return into


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worker", metavar="PxB", help=argparse.SUPPRESS)
    ap.add_argument("--baseline", default="HEAD", help="git revisions to compare against (comma-separated), or 'none'")
    ap.add_argument("--scene", action="append", metavar="PxB", help="bombs per burst x bursts (repeatable)")
    ap.add_argument("--mode", default="cells", choices=("cells", "none"))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--inner", type=int, default=1,
                    help="runs per process; a process reports its fastest (for short scenes on a busy machine)")
    ap.add_argument("--segment", type=float, default=0.0, metavar="S",
                    help="run in segments of S s of sim time, each dropped once run (worker only; 0: one run())")
    ap.add_argument("--timeout", type=float, default=1800.0, help="seconds per run")
    ap.add_argument("--side-by-side", action="store_true",
                    help="run the trees at the same time, each pinned to its own core (at most one tree a core): "
                         "both see the machine's same state, but share its L3 and memory bandwidth")
    args = ap.parse_args()
    if args.worker:
        p, b = map(int, args.worker.split("x"))
        print(json.dumps(worker(p, b, args.mode, args.inner, args.segment)))
        return
    scenes = args.scene or ["20x100", "200x100", "2000x10"]
    trees = 1 + (0 if args.baseline == "none" else len(args.baseline.split(",")))
    if args.side_by_side and trees > (os.cpu_count() or 1):
        ap.error(f"--side-by-side runs {trees} trees at once, a core each: this machine has {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory() as tmp:
        sources = {"current": ROOT}
        if args.baseline != "none":
            revs = args.baseline.split(",")
            sources = {**{f"baseline ({rev})": export(rev, Path(tmp) / str(k)) for k, rev in enumerate(revs)}, **sources}
        results = []
        for spec in scenes:
            p, b = map(int, spec.split("x"))
            runs = {name: [] for name in sources}
            for k in range(args.repeat):
                if args.side_by_side:  # all at once, a core each (swapped every repeat): one machine state
                    with ThreadPoolExecutor(len(sources)) as pool:
                        futures = {name: pool.submit(run_one, src, p, b, args.mode, args.timeout, args.inner,
                                                     (j + k) % len(sources)) for j, (name, src) in enumerate(sources.items())}
                    for name, f in futures.items():
                        runs[name].append(f.result())
                    continue
                for name, src in sources.items():
                    runs[name].append(run_one(src, p, b, args.mode, args.timeout, args.inner))
            for name, rs in runs.items():
                med = statistics.median(r["wall_s"] for r in rs)
                cpu = statistics.median(r["cpu_s"] for r in rs)
                r = rs[0]
                row = {"scene": spec, "code": name, "particles": r["particles"], "events": r["events"],
                       "wall_s": med, "cpu_s": cpu, "us_per_event": 1e6 * med / r["events"], "events_per_s": r["events"] / med,
                       "peak_bytes_per_particle": max(x["peak_bytes_per_particle"] for x in rs),
                       "peak_rss_per_particle": max(x["peak_rss_per_particle"] for x in rs),
                       "walls_s": [x["wall_s"] for x in rs], "counters": r["counters"]}
                results.append(row)
                print(f"{spec:>9s} N={row['particles']:7d} {name:22s} events={row['events']:8d} "
                      f"wall={med:8.3f} s (cpu {cpu:8.3f} s)  {row['us_per_event']:7.1f} us/event  {row['events_per_s']:9.0f} events/s  "
                      f"peak RSS {row['peak_rss_per_particle'] / 1e3:6.2f} kB/particle "
                      f"(numpy {row['peak_bytes_per_particle'] / 1e3:.2f})  crossings={r['counters']['crossings']} "
                      f"tests={r['counters']['pair_tests']}", flush=True)
    print(json.dumps(results))


if __name__ == "__main__":
    main()
