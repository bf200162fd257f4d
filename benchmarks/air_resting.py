"""Table 2 in air, before and after a change to the drag contact search: every output bit for bit, and
the C_R = 0 runs' event counts (the resting-contact rule, docs/air.md "Resting contacts").

    .venv/bin/python benchmarks/air_resting.py save /tmp/air_before.npz     # on the old revision
    .venv/bin/python benchmarks/air_resting.py check /tmp/air_before.npz    # on the new one: lists every
                                                                            # array that differs, exit 1

Runs the compiled engine (both broad phases) on Table 2 with ``air={}`` for ``--seeds`` (default 1-3), with
the scene's C_R = 1 and with ``--set restitution=0``, and keeps deposits, collisions and the summary (less
timings). ``--python``: the reference engine too (about a minute a run; before this rule its C_R = 0 runs
stormed: ``--restitution 1``).
"""
from __future__ import annotations

import argparse
import sys

import numpy as np


def runs(seeds, python: bool, restitutions=("1", "0")) -> dict[str, np.ndarray]:
    from ballistic_sim.physics.compiled import simulate_compiled
    from ballistic_sim.physics.engine import EventStormError
    from ballistic_sim.physics.scene import apply_overrides, default_scene
    from ballistic_sim.physics.simulate import simulate

    out = {}
    for cr in restitutions:
        scene = apply_overrides(default_scene(), ["air={}", f"collisions.restitution={cr}"])
        for seed in seeds:
            engines = {"cells": lambda: simulate_compiled(scene, seed, broadphase="cells"),
                       "none": lambda: simulate_compiled(scene, seed, broadphase="none")}
            if python:
                engines["python"] = lambda: simulate(scene, seed)
            for name, go in engines.items():
                key = f"cr{cr}-seed{seed}-{name}"
                try:
                    result = go()
                except EventStormError as e:  # the watchdog: kept as the outcome
                    out[f"{key}/storm"] = np.asarray(str(e))
                    print(key, "EventStormError:", e, flush=True)
                    continue
                for table, cols in (("deposits", result.deposits), ("collisions", result.collisions)):
                    for col, values in cols.items():
                        out[f"{key}/{table}/{col}"] = np.asarray(values)
                summary = {k: v for k, v in result.summary.items() if not k.endswith("_time_s")}
                for k, v in summary.items():
                    if isinstance(v, (int, float, bool, np.integer, np.floating)):
                        out[f"{key}/summary/{k}"] = np.asarray(v)
                print(key, {k: summary[k] for k in ("events", "collisions", "elastic_guard_collisions")
                            if k in summary}, flush=True)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("action", choices=("save", "check"))
    ap.add_argument("path")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--python", action="store_true")
    ap.add_argument("--restitution", nargs="+", default=["1", "0"], help="C_R values run (default: 1 0)")
    args = ap.parse_args(argv)
    now = runs(args.seeds, args.python, args.restitution)
    if args.action == "save":
        np.savez(args.path, **now)
        return 0
    old = dict(np.load(args.path))
    differ = sorted(k for k in set(old) | set(now)
                    if k not in old or k not in now or old[k].dtype != now[k].dtype
                    or not np.array_equal(old[k], now[k], equal_nan=old[k].dtype.kind == "f"))
    for k in differ:
        print("differs:", k, old.get(k, "missing") if np.size(old.get(k, 0)) == 1 else "")
    print(f"{len(differ)} of {len(set(old) | set(now))} arrays differ")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
