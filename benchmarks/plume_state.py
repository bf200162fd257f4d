"""What the cells broad phase faces, second by second of a dense eruption: its work per event and the
plume's state (issue 18: which contact search suits this plume).

Runs a Table 2 scene ``PxB`` (P bombs per burst, B bursts, as cells_scaling.py) with ``advance`` in
steps of ``--step`` s and prints, per step: bombs in the air, the cells' size and velocity (the
grid moves with the plume, cells.set_grid_velocity), events, crossings and pair tests per event, and
the plume: speed relative to the grid (rms), collisions per airborne bomb and second, and the free
path between them (that speed over that rate) against the cell size. A neighbour list with a skin
(Smallenburg 2022) pays where bombs collide many times within their skin; where the free path spans
several cells, every bomb would need a skin of several cells to keep its list for one collision.

    .venv/bin/python benchmarks/plume_state.py 2000x100 --step 1 --json benchmarks/results/plume_state_2e5.json
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def plume_rows(per_burst: int, bursts: int, step: float, seed: int = 1) -> list[dict]:
    from ballistic_sim.physics.compiled import layout as L
    from ballistic_sim.physics.compiled.engine import CompiledEngine
    from ballistic_sim.physics.engine import EngineConfig
    from ballistic_sim.physics.sampling import sample
    from ballistic_sim.physics.scene import load_scene

    scene = load_scene(ROOT / "config" / "stromboli_table2.yaml",
                       [f"bursts.particles_per_burst.mean={per_burst}", f"bursts.last_burst_time={bursts * 0.1!r}"])
    engine = CompiledEngine(sample(scene, seed), EngineConfig.from_scene(scene), "cells")
    g = scene.gravity
    rows, before, horizon = [], {}, 0.0
    while not engine.done:
        horizon += step
        segment = engine.advance(horizon)
        S, counts = engine._S, engine.counters
        now = {k: counts[k] for k in ("processed", "crossings", "pair_tests")}
        done = {k: now[k] - before.get(k, 0) for k in now}
        before = now
        air = S.air[:S.cnt[L.N_AIR]]
        F = S.F[air]
        w = F[:, L.VX:L.VZ + 1].copy()  # the lines' velocities in the free-fall frame, then the grid's
        w[:, 2] += g * (F[:, L.T0] - S.pf[L.FRAME_T])
        w -= S.pf[L.FRAME_U:L.FRAME_U + 3]
        speed = float(np.sqrt((w * w).sum(axis=1).mean())) if len(air) else 0.0
        rate = 2.0 * len(segment.collision_rows) / (len(air) * step) if len(air) else 0.0  # per airborne bomb and second
        cells = S.pf[L.CELL_X:L.CELL_Z + 1].tolist()
        events = max(done["processed"], 1)
        rows.append({"t": horizon, "airborne": int(len(air)), "cell_size_m": cells,
                     "grid_velocity_m_s": S.pf[L.FRAME_U:L.FRAME_U + 3].tolist(), "events": done["processed"],
                     "collisions": len(segment.collision_rows),
                     "crossings_per_event": done["crossings"] / events, "tests_per_event": done["pair_tests"] / events,
                     "speed_rms_m_s": speed, "collisions_per_bomb_s": rate,
                     "free_path_m": speed / rate if rate > 0 else float("inf"),
                     "free_path_cells": (speed / rate) / min(cells) if rate > 0 else float("inf")})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scene", help="PxB: P bombs per burst, B bursts of Table 2 (e.g. 2000x100)")
    parser.add_argument("--step", type=float, default=1.0, help="seconds of the eruption per row")
    parser.add_argument("--json", type=Path, help="write the rows here too")
    args = parser.parse_args()
    per_burst, bursts = (int(x) for x in args.scene.split("x"))
    rows = plume_rows(per_burst, bursts, args.step)
    print(f"{'t s':>6} {'airborne':>8} {'cell m':>6} {'U_z m/s':>7} {'events':>8} {'cross/ev':>8} {'tests/ev':>8} "
          f"{'speed':>6} {'coll/s':>6} {'path m':>6} {'cells':>5}")
    for r in rows:
        print(f"{r['t']:6.1f} {r['airborne']:8d} {min(r['cell_size_m']):6.2f} {r['grid_velocity_m_s'][2]:7.1f} "
              f"{r['events']:8d} {r['crossings_per_event']:8.1f} {r['tests_per_event']:8.1f} {r['speed_rms_m_s']:6.1f} "
              f"{r['collisions_per_bomb_s']:6.2f} {r['free_path_m']:6.1f} {r['free_path_cells']:5.1f}")
    busy = [r for r in rows if r["collisions"]]
    path = float(np.average([r["free_path_cells"] for r in busy], weights=[r["collisions"] for r in busy]))
    print(f"free path between collisions, the steps weighted by their collisions: {path:.1f} cells")
    if args.json:
        from ballistic_sim.io.outputs import output_file

        with output_file(args.json) as out:  # beside the target, renamed when complete
            out.write_text(json.dumps({"scene": args.scene, "step_s": args.step, "rows": rows,
                                       "free_path_cells_by_collisions": path}, indent=1) + "\n")


if __name__ == "__main__":
    main()
