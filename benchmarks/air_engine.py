"""Table 2 with drag against Table 2 in vacuum, side by side in one invocation (issue 14's speed target:
drag and collisions within 5x the vacuum run, warm).

Rows, medians of --repeat (runs alternated so that all see the same machine load; each engine warmed
once first, so no compile or cache load is counted): the compiled engine in vacuum, the compiled engine
with sphere drag (the scene's `air: {}` defaults, tolerance 1e-3 m) with its default broad phase (the
cells with envelope events) and with all pairs, and with --python the reference engine with drag (one
run: ~1 minute).

    .venv/bin/python benchmarks/air_engine.py [--repeat 5] [--python]   # benchmarks/results/air_engine.{json,md}
    .venv/bin/python benchmarks/air_engine.py --quick                   # 1 s of bursts, to benchmarks/results/quick/
    .venv/bin/python benchmarks/air_engine.py --set bursts.particles_per_burst.mean=200 --repeat 1 \
        --out benchmarks/results/air_2e4                                # 2e4 bombs
"""
from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from ballistic_sim.physics.compiled.simulate import simulate_compiled  # noqa: E402
from ballistic_sim.physics.scene import apply_overrides, load_scene  # noqa: E402
from ballistic_sim.physics.simulate import simulate  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--python", action="store_true", help="also time the reference engine with drag (once)")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="scene override (repeatable)")
    ap.add_argument("--out", type=Path, help="folder for the results (default benchmarks/results/, quick/ with --quick)")
    args = ap.parse_args(argv)
    overrides = (["bursts.last_burst_time=1"] if args.quick else []) + args.set
    vacuum = apply_overrides(load_scene(REPO / "config" / "stromboli_table2.yaml"), overrides)
    drag = apply_overrides(vacuum, ["air={}"])
    kinds = {"compiled, vacuum": (vacuum, "auto"), "compiled, sphere drag (cells)": (drag, "auto"),
             "compiled, sphere drag, all pairs": (drag, "none")}
    runs = {name: (lambda s=s, b=b: simulate_compiled(s, broadphase=b)) for name, (s, b) in kinds.items()}
    times = {name: [] for name in runs}
    last = {}
    for s, b in kinds.values():  # warm (compile or load the cache) on a few bursts
        simulate_compiled(apply_overrides(s, ["bursts.last_burst_time=0.3"]), broadphase=b)
    for _ in range(1 if args.quick else args.repeat):
        for name, run in runs.items():
            last[name] = run()
            times[name].append(last[name].summary["wall_time_s"])
    if args.python:
        start = time.perf_counter()
        last["reference, sphere drag"] = simulate(drag)
        times["reference, sphere drag"] = [time.perf_counter() - start]
    rows = []
    base = statistics.median(times["compiled, vacuum"])
    for name, ts in times.items():
        s = last[name].summary
        rows.append({"run": name, "median_s": statistics.median(ts), "times_s": ts, "vs_vacuum": statistics.median(ts) / base,
                     "collisions": s["collisions"], "events": s["events"], "flights_drag": s.get("flights_drag", 0),
                     "flights_parabola": s.get("flights_parabola", 0), "distance_p99": s["distance_p99"]})
    out = args.out or REPO / "benchmarks" / "results" / ("quick" if args.quick else "")
    out.mkdir(parents=True, exist_ok=True)
    meta = {"machine": platform.processor() or platform.machine(), "python": platform.python_version(),
            "repeat": 1 if args.quick else args.repeat, "scene": "config/stromboli_table2.yaml" + (" (1 s of bursts)" if args.quick else ""),
            "set": args.set}
    (out / "air_engine.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=2) + "\n")
    lines = ["| run | wall time (median) | vs vacuum | collisions | events | flights drag / parabola | p99 distance |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['run']} | {r['median_s']:.3f} s | {r['vs_vacuum']:.0f}x | {r['collisions']} | {r['events']} | "
                     f"{r['flights_drag']} / {r['flights_parabola']} | {r['distance_p99']:.1f} m |")
    (out / "air_engine.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
