"""One eruption from a scene: sample, run the engine, collect the records."""
from __future__ import annotations

import time
from dataclasses import dataclass, field

from .audit import Audit
from .engine import Engine, EngineConfig
from .records import Recorder, summarize
from .sampling import sample
from .scene import Scene


@dataclass
class RunResult:
    scene: Scene
    seed: int
    collisions_enabled: bool
    deposits: dict
    collisions: dict
    summary: dict
    audit: dict | None = field(default=None)


def simulate(scene: Scene, seed: int | None = None, collisions: bool | None = None,
             audit: bool = False) -> RunResult:
    """Run one eruption. ``seed`` and ``collisions`` override the scene's values.

    ``audit=True`` checks the invariants at every event and, after the run, brute-forces all pairs of
    piecewise trajectories for missed contacts; it raises ``AuditError`` on any violation. It is
    O(N^2) per event: for small scenes and tests.
    """
    seed = scene.seed if seed is None else seed
    start = time.perf_counter()
    engine = Engine(sample(scene, seed), EngineConfig.from_scene(scene, collisions))
    recorder = Recorder(engine)
    auditor = Audit(engine) if audit else None
    for event in engine.events():
        recorder(event)
        if auditor is not None:
            auditor(event)
    wall = time.perf_counter() - start
    deposits, collision_rows = recorder.deposits(), recorder.collisions()
    return RunResult(
        scene=scene,
        seed=seed,
        collisions_enabled=engine.config.collisions,
        deposits=deposits,
        collisions=collision_rows,
        summary=summarize(deposits, collision_rows, engine, wall, seed),
        audit=auditor.finish() if auditor is not None else None,
    )
