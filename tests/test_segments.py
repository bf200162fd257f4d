"""The compiled run in segments (CompiledEngine.advance, what the stream computes as it goes): the
segments' events, rows and records, put together, are one run()'s bit for bit, whatever the horizons,
for both broad phases, under drag, and when a queue or knot pool too small makes it start again and
catch up unseen; misuse is refused."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

import ballistic_sim.physics.compiled.engine as compiled_engine
from ballistic_sim.physics.compiled import CompiledEngine
from ballistic_sim.physics.compiled import layout as L
from ballistic_sim.physics.engine import EngineConfig, EventStormError
from ballistic_sim.physics.sampling import sample
from ballistic_sim.physics.scene import apply_overrides, default_scene

SHORT = apply_overrides(default_scene(), ["bursts.last_burst_time=4.0"])
DENSE = apply_overrides(default_scene(), ["bursts.last_burst_time=1", "vent.offset_sigma=1",
                                          "particles.diameter.mean=1.5", "collisions.restitution=0.5"])
AIR = apply_overrides(default_scene(), ["bursts.last_burst_time=1.0", "air={}", "air.wind.speed=8"])
COUNTERS = ("processed", "stale", "guarded", "crossings", "stale_crossings", "rebuilds", "relines", "pair_tests",
            "duplicates")


def engine_of(scene, mode="auto"):
    initial = sample(scene, scene.seed)
    return CompiledEngine(initial, EngineConfig.from_scene(scene), mode)


def in_segments(engine, horizons):
    """Advance through ``horizons`` (engine clock), then to the end: the log, rows and pairs put together
    (collision references renumbered into the whole), and the number of segments."""
    kinds, refs, rows, pairs, n_rows = [], [], [], [], 0
    for h in [*horizons, np.inf]:
        if engine.done:
            break
        s = engine.advance(h)
        ref = s.log_ref.astype(np.int64).copy()
        ref[s.log_kind == L.COLLISION] += n_rows
        n_rows += len(s.collision_rows)
        kinds.append(s.log_kind), refs.append(ref), rows.append(s.collision_rows), pairs.append(s.collision_pairs)
    return np.concatenate(kinds), np.concatenate(refs), np.concatenate(rows), np.concatenate(pairs), len(kinds)


def assert_same_run(engine, whole, got):
    kind, ref, rows, pairs, _ = got
    assert np.array_equal(kind, whole.log_kind) and np.array_equal(ref, whole.log_ref)
    assert rows.tobytes() == whole.collision_rows.tobytes() and np.array_equal(pairs, whole.collision_pairs)
    assert engine.landing.tobytes() == whole.landing.tobytes()
    assert np.array_equal(engine.n_collisions, whole.n_collisions)
    assert {k: engine.counters[k] for k in COUNTERS} == {k: whole.counters[k] for k in COUNTERS}


_whole: dict = {}


def whole_run(name, scene, mode):
    if (name, mode) not in _whole:
        _whole[name, mode] = engine_of(scene, mode).run()
    return _whole[name, mode]


@pytest.mark.parametrize("mode", ["none", "cells"])
@pytest.mark.parametrize("name, scene", [("short", SHORT), ("dense", DENSE)])
def test_segments_put_together_are_the_whole_run(name, scene, mode):
    whole = whole_run(name, scene, mode)
    for step in (0.013, 0.25, 3.0):
        engine = engine_of(scene, mode)
        got = in_segments(engine, np.arange(1, 400) * step)
        assert_same_run(engine, whole, got)
        assert got[4] > 2 and engine.done


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.floats(-1.0, 12.0), min_size=1, max_size=12))
def test_any_horizons_give_the_whole_run(horizons):
    """Horizons in any order, repeated, before the start or at event times: each segment takes what
    is at or before its horizon and nothing is lost or repeated."""
    whole = whole_run("dense", DENSE, "cells")
    engine = engine_of(DENSE, "cells")
    assert_same_run(engine, whole, in_segments(engine, horizons))


@pytest.mark.parametrize("mode", ["none", "cells"])
def test_a_queue_too_small_starts_again_and_catches_up_unseen(mode, monkeypatch):
    """With no queue room to start with, some later segment overflows it: the run starts again with a
    larger queue, runs the events handed out already without handing them out again, and goes on."""
    whole = whole_run("dense", DENSE, mode)
    monkeypatch.setattr(compiled_engine, "HEAP_ROWS", 0)
    engine = engine_of(DENSE, mode)
    starts = []
    new_state = engine._new_state
    monkeypatch.setattr(engine, "_new_state", lambda capacity: starts.append(engine._horizon) or new_state(capacity))
    assert_same_run(engine, whole, in_segments(engine, np.arange(1, 200) * 0.01))
    assert len(starts) > 1 and max(starts) > 0.0, "a restart after segments were handed out"


def test_drag_segments_and_a_knot_pool_too_small():
    """Under drag (loop.run_air), and with a knot pool that fills: the same run, segment by segment."""
    whole = engine_of(AIR).run()
    engine = engine_of(AIR)
    engine.pool_rows = 4  # a few knots in all: the pool fills in some segment and the run starts again
    got = in_segments(engine, np.arange(1, 100) * 0.05)
    assert_same_run(engine, whole, got)
    assert engine.pool_rows > 4 and got[4] > 10


def test_misuse_is_refused():
    engine = engine_of(SHORT)
    engine.advance(0.5)
    with pytest.raises(RuntimeError, match="segments"):
        engine.run()
    engine.advance(np.inf)
    with pytest.raises(RuntimeError, match="over"):
        engine.advance(np.inf)


def test_the_watchdog_stops_a_segment():
    scene = apply_overrides(SHORT, ["limits.max_events=100"])
    engine = engine_of(scene)
    with pytest.raises(EventStormError, match="max_events"):
        for h in np.arange(1, 100) * 0.1:
            engine.advance(h)


def test_a_storm_in_a_later_segment_reaches_the_stream():
    """The stream computes segments on a thread as it goes: an error there (the watchdog) is raised
    where the stream needs the segment, not lost."""
    from ballistic_sim.ros.stream import EruptionStream, StreamConfig

    scene = apply_overrides(SHORT, ["limits.max_events=300"])
    stream = EruptionStream(StreamConfig(scene=scene, seed=scene.seed, segment_events=20))
    with pytest.raises(EventStormError, match="max_events"):
        for _ in stream.messages():
            pass
    assert stream.counts["bursts"] > 0, "it streamed before the storm"
