"""The compiled engine's tuning constants, swept side by side in one process (runs alternated; CPU medians).

Sets module constants of ``physics/compiled/engine.py`` (``CELL_MAX_FACTOR``, ``SKIN_FACTOR``, ``K_DRAG``,
``K_PARABOLA``, ``CELL_FACTOR``) before each run, every combination in turn, ``--repeat`` rounds, and
prints CPU seconds per run with the counters that explain them (crossings and pair tests per event).
The events are the same whatever the constants (they only steer the broad phase); the script checks it.

    .venv/bin/python benchmarks/engine_constants.py --const CELL_MAX_FACTOR=8,16,32 --scene 200x100 --scene 2000x10
    .venv/bin/python benchmarks/engine_constants.py --const SKIN_FACTOR=0.125,0.25,0.5 --const K_DRAG=0.5,1,2 \
        --set 'air={}' --seeds 1,2,3,4

A scene ``PxB`` is Table 2 with P bombs per burst and B bursts (as in cells_scaling.py); default Table 2.
"""
from __future__ import annotations

import argparse
import itertools
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import ballistic_sim.physics.compiled.engine as E  # noqa: E402
from ballistic_sim.physics.engine import EngineConfig  # noqa: E402
from ballistic_sim.physics.sampling import sample  # noqa: E402
from ballistic_sim.physics.scene import apply_overrides, load_scene  # noqa: E402

TUNABLE = ("CELL_MAX_FACTOR", "SKIN_FACTOR", "K_DRAG", "K_PARABOLA", "CELL_FACTOR")


def scene(spec: str | None, overrides: list[str]):
    base = load_scene(ROOT / "config" / "stromboli_table2.yaml")
    if spec:
        p, b = map(int, spec.split("x"))
        overrides = [f"bursts.particles_per_burst.mean={p}", f"bursts.last_burst_time={b * 0.1!r}", *overrides]
    return apply_overrides(base, overrides)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--const", action="append", required=True, metavar="NAME=V1,V2,...")
    ap.add_argument("--scene", action="append", metavar="PxB", help="default: Table 2")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="scene override (repeatable)")
    ap.add_argument("--seeds", default="1", help="comma-separated seeds, summed per run")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    names, values = [], []
    for item in args.const:
        name, _, vals = item.partition("=")
        if name not in TUNABLE:
            ap.error(f"--const: {name!r} is not one of {', '.join(TUNABLE)}")
        names.append(name)
        values.append([float(v) for v in vals.split(",")])
    seeds = [int(s) for s in args.seeds.split(",")]
    warm = scene("5x3", args.set)
    E.CompiledEngine(sample(warm, 1), EngineConfig.from_scene(warm), "cells").run()
    for spec in args.scene or [None]:
        sc = scene(spec, args.set)
        cases = [(sample(sc, s), EngineConfig.from_scene(sc)) for s in seeds]
        combos = list(itertools.product(*values))
        cpu = {c: [] for c in combos}
        counts, events = {}, {}
        for _ in range(args.repeat):
            for combo in combos:
                for name, v in zip(names, combo):
                    setattr(E, name, v)
                total, processed, crossings, tests, logs = 0.0, 0, 0, 0, []
                for initial, config in cases:
                    engine = E.CompiledEngine(initial, config, "auto")
                    start = time.process_time()
                    run = engine.run()
                    total += time.process_time() - start
                    processed += engine.processed
                    crossings += engine.counters["crossings"]
                    tests += engine.counters["pair_tests"]
                    logs.append(run.log_ref.tobytes() + run.landing.tobytes())
                cpu[combo].append(total)
                counts[combo] = (processed, crossings / processed, tests / processed)
                events[combo] = logs
        first = events[combos[0]]
        for combo in combos:
            processed, x, t = counts[combo]
            same = "same events" if events[combo] == first else "EVENTS DIFFER"
            label = " ".join(f"{n}={v:g}" for n, v in zip(names, combo))
            print(f"{spec or 'table2'} {label}: cpu {statistics.median(cpu[combo]):.3f} s "
                  f"({1e6 * statistics.median(cpu[combo]) / processed:.1f} us/event), crossings/event {x:.1f}, "
                  f"pair tests/event {t:.0f}, {same}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
