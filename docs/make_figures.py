"""Figures for the README that are not plain run outputs: what /eruption/particles carries.

    .venv/bin/python docs/make_figures.py      # writes docs/airborne_snapshot.png
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ballistic_sim.physics.engine import Engine, EngineConfig  # noqa: E402
from ballistic_sim.physics.sampling import sample  # noqa: E402
from ballistic_sim.physics.scene import load_scene  # noqa: E402
from ballistic_sim.physics.timeline import StateTick, Timeline  # noqa: E402

HERE = Path(__file__).resolve().parent


def snapshot(times=(2.0, 6.0, 12.0)):
    scene = load_scene(HERE.parent / "config" / "stromboli_table2.yaml")
    initial = sample(scene)
    engine = Engine(initial, EngineConfig.from_scene(scene))
    timeline = Timeline(engine, 1.0)  # one state tick per second of sim time
    fig = plt.figure(figsize=(13, 4.6))
    k = 0
    while (item := timeline.next()) is not None and k < len(times):
        if isinstance(item, StateTick) and item.t >= times[k]:
            ax = fig.add_subplot(1, len(times), k + 1, projection="3d")
            n = engine.n_collisions[item.ids]
            p = item.position
            ax.scatter(p[:, 0], p[:, 1], p[:, 2], s=4 + 40 * initial.diameter[item.ids], c=np.minimum(n, 4),
                       cmap="plasma", vmin=0, vmax=4, depthshade=False)
            ax.set_title(f"t = {item.t:.0f} s: {len(item.ids)} airborne")
            ax.set_xlim(-150, 150), ax.set_ylim(-150, 150), ax.set_zlim(0, 160)
            ax.set_xlabel("x (m)"), ax.set_ylabel("y (m)"), ax.set_zlabel("z (m)")
            k += 1
    fig.suptitle("Table 2 eruption, airborne bombs (size ~ diameter, colour = collisions so far, 0 to 4+)")
    fig.tight_layout()
    out = HERE / "airborne_snapshot.png"
    fig.savefig(out, dpi=90)
    print(out)


if __name__ == "__main__":
    snapshot()
