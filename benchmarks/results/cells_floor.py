"""The ceiling of size classes (issue 18): the dense scenes run with the cells' floor lowered below the
largest diameter, as if the small bombs had cells of their own and the large ones cost nothing.

Not a valid run below the floor: a pair whose contact distance exceeds the cell size can be missed
(the events differ: the counts printed say by how much), so this measures only what smaller cells
would save in crossings and pair tests, an upper bound on what a hierarchy of cells could gain.
``CELL_MARGIN`` is the engine's margin above the largest diameter (1e-3); -0.45 puts the floor at
0.55 of it. One process per scene, the margins alternated, CPU seconds of ``run()`` alone. Measured on
57c74d6, before the size classes: since them the margin lowers the classes' floor as well, so on a later
tree this no longer measures the single grid's ceiling.

    .venv/bin/python benchmarks/results/cells_floor.py 2000x10 0.001,-0.25,-0.45,0.001,-0.25,-0.45
    .venv/bin/python benchmarks/results/cells_floor.py 2000x100 -0.45,0.001
"""
import sys
import time
from pathlib import Path

import ballistic_sim.physics.compiled.engine as E
from ballistic_sim.physics.engine import EngineConfig
from ballistic_sim.physics.sampling import sample
from ballistic_sim.physics.scene import load_scene

TABLE2 = Path(__file__).resolve().parents[2] / "config" / "stromboli_table2.yaml"
p, b = map(int, sys.argv[1].split("x"))
scene = load_scene(TABLE2, [f"bursts.particles_per_burst.mean={p}", f"bursts.last_burst_time={b * 0.1!r}"])
initial, config = sample(scene, 1), EngineConfig.from_scene(scene)
E.CompiledEngine(sample(load_scene(TABLE2, ["bursts.particles_per_burst.mean=5"]), 1), config, "cells").run()  # compile
for margin in map(float, sys.argv[2].split(",")):
    E.CELL_MARGIN = margin
    engine = E.CompiledEngine(initial, config, "cells")
    start = time.process_time()
    run = engine.run()
    cpu = time.process_time() - start
    c, n = engine.counters, engine.processed
    print(f"floor {1 + margin:.3f} x d_max: cpu {cpu:7.2f} s, events {n}, collisions {len(run.collision_rows)}, "
          f"crossings/event {c['crossings'] / n:.1f}, pair tests/event {c['pair_tests'] / n:.0f}", flush=True)
