"""Table 2 with drag on flat ground against the same on the shipped DEM, compiled, in one invocation.

The scenes: ``stromboli_table2`` and ``stromboli_dem`` (Table 2 from the synthetic DEM's central crater),
both with ``air: {}`` (sphere drag, ISA, no wind) and the same atmosphere (the flat scene's vent put at
the DEM's vent altitude, which the DEM scene takes by default), seed 1. The runs alternate in one loop
so that both see the same machine load (the first round untimed, then medians of ``--repeat``); a
vacuum pair gives the reference ratio; the knot pool's rows used and its size (``CompiledEngine.pool_rows``:
a run that fills it runs again) are reported per run (docs/air.md, "On a DEM").

    .venv/bin/python benchmarks/air_dem.py              # writes benchmarks/results/air_dem.{json,md}
    .venv/bin/python benchmarks/air_dem.py --repeat 3 --out /tmp/air_dem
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
sys.path.insert(0, str(REPO / "benchmarks"))

from ballistic_sim.physics.engine import EngineConfig  # noqa: E402
from ballistic_sim.physics.sampling import sample  # noqa: E402
from ballistic_sim.physics.scene import apply_overrides, load_scene  # noqa: E402


def scenes() -> dict:
    dem = load_scene(REPO / "config" / "stromboli_dem.yaml")
    alt = dem.ground.model.vent_altitude
    flat = load_scene(REPO / "config" / "stromboli_table2.yaml")
    air = ["air={}", f"air.atmosphere.vent_altitude={alt!r}"]
    return {"vacuum, flat ground": flat, "vacuum, DEM": dem,
            "drag, flat ground": apply_overrides(flat, air), "drag, DEM": apply_overrides(dem, air)}


def engine_runs(cases: dict, repeat: int) -> dict:
    """Median wall time of the whole compiled run (sampling excluded) per scene, alternated."""
    from ballistic_sim.physics.compiled import CompiledEngine, drag

    prepared = {name: (sample(s, 1), EngineConfig.from_scene(s)) for name, s in cases.items()}
    times = {name: [] for name in cases}
    pools = {}
    for k in range(repeat + 1):  # the first round compiles / loads the cache: untimed
        for name, (init, config) in prepared.items():
            engine = CompiledEngine(init, config, "none")
            t = time.perf_counter()
            engine.run()
            if k:
                times[name].append(time.perf_counter() - t)
            used = int(engine.flight.tally[drag.TOP]) if engine.pool_rows else 0
            pools[name] = {"pool_rows": engine.pool_rows, "pool_rows_used": used}
    return {name: {"median_s": statistics.median(ts), "times_s": ts, **pools[name]} for name, ts in times.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--out", type=Path, default=REPO / "benchmarks" / "results" / "air_dem")
    args = ap.parse_args()
    s = scenes()
    runs = engine_runs(s, args.repeat)
    floor = EngineConfig.from_scene(s["drag, DEM"]).flight_for(sample(s["drag, DEM"], 1)).ground_z
    ms = {name: r["median_s"] * 1e3 for name, r in runs.items()}
    drag, vac = ms["drag, DEM"] / ms["drag, flat ground"], ms["vacuum, DEM"] / ms["vacuum, flat ground"]
    result = {"runs": runs, "ratio_drag": drag, "ratio_vacuum": vac, "floor_m": floor,
              "repeat": args.repeat,
              "machine": platform.processor() or platform.machine(), "python": platform.python_version()}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.with_suffix(".json").write_text(json.dumps(result, indent=1) + "\n")
    lines = [f"Table 2, seed 1, whole compiled run, medians of {args.repeat}, alternated "
             f"(`benchmarks/air_dem.py`; the DEM's own floor, the sea, {-floor:.1f} m under the vent):", "",
             "| flight | flat ground (ms) | DEM (ms) | DEM / flat |", "|---|---:|---:|---:|",
             f"| vacuum | {ms['vacuum, flat ground']:.1f} | {ms['vacuum, DEM']:.1f} | {vac:.2f} |",
             f"| drag | {ms['drag, flat ground']:.1f} | {ms['drag, DEM']:.1f} | {drag:.2f} |", "",
             "Knot pool rows used / allocated: " + ", ".join(
                 f"{name} {r['pool_rows_used']} / {r['pool_rows']}" for name, r in runs.items() if r["pool_rows"]) + "."]
    args.out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
