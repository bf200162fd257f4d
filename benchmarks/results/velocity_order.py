"""Issue 18 experiment: does ordering the bombs' rows by launch velocity cut a dense run's cost?

In the free-fall frame a bomb of burst k is at vent + v (t - t_k) until it collides, so within a burst
nearness in launch velocity is nearness in space; numbering each burst's bombs along a Morton curve of
their launch velocities would put the bombs a gather reads in neighbouring rows. The engine's
records are the same physics either way (the same collision count; ids permuted). One run per process,
CPU seconds of ``CompiledEngine.run()`` (the fastest of INNER), after a warm-up:

    .venv/bin/python benchmarks/results/velocity_order.py P B id|burst INNER     # P bombs per burst, B bursts

Result (benchmarks/results/velocity_order.txt): no gain; dense 2e5 slower in that order.
"""
import dataclasses
import sys
import time

import numpy as np
from ballistic_sim.physics.compiled.engine import CompiledEngine
from ballistic_sim.physics.engine import EngineConfig
from ballistic_sim.physics.sampling import sample
from ballistic_sim.physics.scene import load_scene

def scene(p, b):
    return load_scene("config/stromboli_table2.yaml",
                      [f"bursts.particles_per_burst.mean={p}", f"bursts.last_burst_time={b * 0.1!r}"])

def morton(v, bits=10):
    lo, hi = v.min(0), v.max(0)
    q = ((v - lo) / (hi - lo + 1e-12) * ((1 << bits) - 1)).astype(np.uint64)
    code = np.zeros(len(v), np.uint64)
    for b in range(bits):
        for d in range(3):
            code |= ((q[:, d] >> np.uint64(b)) & np.uint64(1)) << np.uint64(3 * b + d)
    return code

def permuted(ini, how):
    """``how``: "id" (as sampled) or "burst" (each burst's bombs in Morton order of launch velocity)."""
    if how == "id":
        return ini
    code = morton(ini.velocity)
    if how == "burst":   # within each burst
        order = np.lexsort((code, ini.burst))
    return dataclasses.replace(ini, burst=ini.burst[order], position=ini.position[order], velocity=ini.velocity[order],
                               diameter=ini.diameter[order], density=ini.density[order])

p, b, how, inner = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3], int(sys.argv[4])
tiny = scene(5, 3)
CompiledEngine(sample(tiny, 1), EngineConfig.from_scene(tiny), "cells").run()
sc = scene(p, b)
ini, cfg = permuted(sample(sc, 1), how), EngineConfig.from_scene(sc)
best = 1e9
for _ in range(inner):
    e = CompiledEngine(ini, cfg, "cells")
    c0 = time.process_time(); e.run(); best = min(best, time.process_time() - c0)
print(how, p, b, f"cpu {best:.3f} s", "collisions", int(e.n_collisions.sum()) // 2)
