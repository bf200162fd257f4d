"""Case 4, inelastic collapse: C_R = 0 and 0.1 in dense bursts (200 per burst, D ~ 1.5 m, sigma_r = 1 m).

With C_R < 1 a cluster of three or more bombs can lose its relative normal speed geometrically, so an
exact event-driven code would need infinitely many collisions in a finite time (inelastic collapse,
McNamara & Young 1992). Guard (DynamO-style, collide.respond): a contact whose normal approach speed
is below ``collisions.elastic_below`` (default 1e-3 m/s) is resolved elastically. Every such collision
is counted (``engine.guarded``, summary ``elastic_guard_collisions``) and records ``restitution = 1``,
so the energy check uses the C_R actually applied.

N = 400 is too big for the O(N^2)-per-event audit; the checks here are the conftest's cheaper ones:
conservation and C_R from every collision record, the two partners of every collision against every
airborne bomb, all pairs at every 100th event, ejection/deposition counts and the event bound.
"""
from __future__ import annotations

import numpy as np
import pytest

from ballistic_sim.physics.engine import EventStormError
from ballistic_sim.physics.simulate import simulate

from .conftest import hard_scene, run_checked

N = 400
BOUND = 10 * N  # measured: 2829 events (C_R = 0), 1687 (C_R = 0.1)


@pytest.mark.parametrize("restitution", [0.0, 0.1])
def test_dense_inelastic_bursts_terminate_with_a_bounded_event_count(restitution):
    scene = hard_scene("collapse", {"collisions": {"restitution": restitution}})
    run = run_checked(scene, case=f"4 collapse C_R={restitution}", overlap_every=100, max_events=BOUND)
    assert len(run.engine.initial) == N
    speeds = run.collisions["normal_speed"]
    guarded = int(np.sum(speeds < scene.collisions.elastic_below))
    # the guard fired, exactly where documented, and is reported
    assert run.guarded == guarded == run.engine.guarded > 0
    assert guarded < 0.2 * len(speeds)  # a safety net, not the physics: most collisions keep their C_R
    lost = run.collisions["energy_lost"]
    assert np.all(lost[speeds < scene.collisions.elastic_below] == 0.0)


@pytest.mark.parametrize("seed", [1, 3, 8])
def test_without_the_guard_the_same_bursts_are_an_event_storm(seed):
    """The foil: elastic_below = 0 (no guard) on the case's two 200-bomb bursts. With the guard they
    take 1257-4141 events (seeds 1-10); without, each of those ten seeds passes twice its guarded count,
    collisions piling up in one cluster (one burst alone is too few: 1 seed in 10 storms)."""
    guarded = simulate(hard_scene("collapse", {"seed": seed})).summary["events"]
    storm = hard_scene("collapse", {"seed": seed, "collisions": {"elastic_below": 0.0},
                                    "limits": {"max_events": 2 * guarded}})
    with np.errstate(over="ignore"), pytest.raises(EventStormError):
        simulate(storm)
