"""Where a compiled drag run spends its time: the flights, the pair filter, the Bernstein contact search.

As ``profile_cells.py`` (whose cycle-counter intrinsic it uses): copies this checkout's ``ballistic_sim``
and ``config`` to a temporary folder, inserts ``llvm.readcyclecounter`` reads around ``drag._fly`` (a
flight integrated, or flown as the exact parabola), the filter ``contact_possible`` and the search that
follows it, keeps the counts in spare slots of the flights' tally, and runs Table 2 with the default air
(seeds 1-4) there. Shares of the whole run's cycles; the rest is the event loop and the cells (heap,
crossings, envelope events, gathers). The checkout itself is not touched.

    .venv/bin/python benchmarks/profile_drag.py
"""
from __future__ import annotations

import sys

from profile_cells import CYCLES, run_patched

# (file, old, new): each old text must occur in the source, or the profile refuses to run
PATCHES = [
    ("kernels.py", "JIT = dict(", CYCLES + "JIT = dict("),
    ("drag.py", "from .kernels import", "from .kernels import cycles\nfrom .kernels import"),
    ("drag.py", "np.array([0, 0, 0, -1, 0, 0], np.int64))", "np.array([0, 0, 0, -1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0], np.int64))"),
    ("drag.py", """def _fly(f, i, s):
    x, y, z, vx, vy, vz = s""", """def _fly(f, i, s):
    c0 = cycles()
    r = _fly0(f, i, s)
    f.tally[8] += cycles() - c0
    f.tally[9] += 1
    return r


@njit(**FLAT)
def _fly0(f, i, s):
    x, y, z, vx, vy, vz = s"""),
    ("drag.py", """    if not contact_possible(flight, i, si, ei, j, sj, ej, sigma, horizon):
        return math.inf
    if j < i:
        return _search(flight, j, ej, i, ei, sigma, horizon) - ej
    return _search(flight, i, ei, j, ej, sigma, horizon) - ei""", """    c0 = cycles()
    ok = contact_possible(flight, i, si, ei, j, sj, ej, sigma, horizon)
    c1 = cycles()
    flight.tally[10] += c1 - c0
    flight.tally[11] += 1
    if not ok:
        return math.inf
    if j < i:
        r = _search(flight, j, ej, i, ei, sigma, horizon) - ej
    else:
        r = _search(flight, i, ei, j, ej, sigma, horizon) - ei
    flight.tally[12] += cycles() - c1
    flight.tally[13] += 1
    return r"""),
]
WORKER = r'''
import sys, time
from pathlib import Path
import numpy as np
from ballistic_sim.physics.compiled.engine import CompiledEngine
from ballistic_sim.physics.engine import EngineConfig
from ballistic_sim.physics.sampling import sample
from ballistic_sim.physics.scene import apply_overrides, load_scene
from ballistic_sim.physics.compiled.kernels import cycles
from numba import njit
@njit
def now(): return cycles()
base = apply_overrides(load_scene(Path("config/stromboli_table2.yaml")), ["air={}"])
w = apply_overrides(base, ["bursts.last_burst_time=0.3"])
CompiledEngine(sample(w, 1), EngineConfig.from_scene(w), "auto").run()
now()
t = time.perf_counter(); c = now(); time.sleep(0.5); rate = (now() - c) / (time.perf_counter() - t)
for seed in (1, 2, 3, 4):
    e = CompiledEngine(sample(base, seed), EngineConfig.from_scene(base), "auto")
    c0 = now(); e.run(); total = now() - c0
    tl = e.flight.tally
    print(f"seed {seed}: run {total / rate:.3f} s; flights {tl[9]} {tl[8] / total:.0%}; filter {tl[11]} calls {tl[10] / total:.0%} "
          f"({tl[10] / max(tl[11], 1):.0f} cycles each); search {tl[13]} calls {tl[12] / total:.0%} ({tl[12] / max(tl[13], 1):.0f} each); "
          f"events {e.processed}, crossings {e.counters['crossings']}, relines {e.counters['relines']}")
'''


def main() -> int:
    return run_patched("profile_drag", PATCHES, WORKER)


if __name__ == "__main__":
    sys.exit(main())
