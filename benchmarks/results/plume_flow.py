"""Issue 18: how much of the dense plume's crossing speed a deforming grid or coarser cells in its thin
parts could remove, from snapshots of the airborne bombs (one-off analysis; output in plume_flow.txt).

    .venv/bin/python benchmarks/results/plume_flow.py 2000x100 3,6,9

At each time: the bombs' frame velocities about their mean (what a grid moving with the plume leaves:
its crossings go as the L1 norm), what remains after a fitted expansion about the plume's centre (a
diagonal rate per axis, and a full affine flow), and, bombs ranked by the neighbours in their 27 cells
of 2.01 m, the share of the crossings (L1 speed) and of the collisions (neighbours x speed) of the
sparsest quarter, half, three quarters.
"""
import sys
from collections import Counter
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
from ballistic_sim.physics.compiled import layout as L  # noqa: E402
from ballistic_sim.physics.compiled.engine import CompiledEngine  # noqa: E402
from ballistic_sim.physics.engine import EngineConfig  # noqa: E402
from ballistic_sim.physics.sampling import sample  # noqa: E402
from ballistic_sim.physics.scene import load_scene  # noqa: E402

per_burst, bursts = (int(x) for x in sys.argv[1].split("x"))
scene = load_scene(ROOT / "config" / "stromboli_table2.yaml",
                   [f"bursts.particles_per_burst.mean={per_burst}", f"bursts.last_burst_time={bursts * 0.1!r}"])
engine = CompiledEngine(sample(scene, 1), EngineConfig.from_scene(scene), "cells")
g = scene.gravity
for T in (float(x) for x in sys.argv[2].split(",")):
    engine.advance(T)
    S = engine._S
    F = S.F[S.air[:S.cnt[L.N_AIR]]]
    w = F[:, L.VX:L.VZ + 1].copy()
    w[:, 2] += g * (F[:, L.T0] - T)  # the free-fall frame's velocity
    x = F[:, L.PX:L.PZ + 1] + w * (T - F[:, L.T0])[:, None]  # and position at T (a common shift aside)
    wm, xm = w - w.mean(0), x - x.mean(0)
    H = (wm * xm).sum(0) / (xm * xm).sum(0)
    A, *_ = np.linalg.lstsq(xm, wm, rcond=None)
    print(f"t={T}: airborne {len(F)}, L1 speed about the mean {np.abs(wm).sum(1).mean():.1f} m/s, after a diagonal "
          f"expansion (rates {H.round(3)} /s) {np.abs(wm - H * xm).sum(1).mean():.1f}, after an affine flow "
          f"{np.abs(wm - xm @ A).sum(1).mean():.1f}; extent (sd) {xm.std(0).round(1)} m")
    c = np.floor(x / 2.01).astype(np.int64)
    key = lambda d: ((c[:, 0] + d[0]) * 1000003 + c[:, 1] + d[1]) * 1000003 + c[:, 2] + d[2]  # noqa: E731
    count = Counter(key((0, 0, 0)).tolist())
    n27 = sum(np.array([count.get(k, 0) for k in key((dx, dy, dz)).tolist()])
              for dx in (-1, 0, 1) for dy in (-1, 0, 1) for dz in (-1, 0, 1)) - 1
    speed, coll = np.abs(wm).sum(1), n27 * np.sqrt((wm ** 2).sum(1))
    order = np.argsort(n27, kind="stable")
    cs, cc = np.cumsum(speed[order]) / speed.sum(), np.cumsum(coll[order]) / coll.sum()
    for q in (0.25, 0.5, 0.75):
        k = int(q * len(F))
        print(f"   sparsest {q:.0%} of the bombs (<= {n27[order][k]} neighbours): {cs[k]:.0%} of the crossings, "
              f"{cc[k]:.0%} of the collisions")
