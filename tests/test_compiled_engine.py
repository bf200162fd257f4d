"""The compiled engine against the reference engine: identical events and records, bit for bit, for
both broad phases, on Table 2, dense scenes and every hard case; audit of its replayed events; the
watchdog; determinism; the numpy rounding orders its kernels copy."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ballistic_sim.physics.compiled import CompiledEngine, simulate_compiled
from ballistic_sim.physics.collide import dot3 as dot3_numpy
from ballistic_sim.physics.flight.parabola import contact_times
from ballistic_sim.physics.compiled.kernels import dot3
from ballistic_sim.physics.compiled.parabola import contact_time
from ballistic_sim.physics.engine import CollisionEvent, Engine, EngineConfig, EventStormError
from ballistic_sim.physics.sampling import InitialState, sample
from ballistic_sim.physics.scene import apply_overrides, default_scene, load_scene
from ballistic_sim.physics.simulate import simulate

CONFIG = Path(__file__).resolve().parents[1] / "config"
HARD = sorted((CONFIG / "hard_cases").glob("*.yaml"))
TABLE2 = default_scene()
MODES = ("none", "cells")


def dense(restitution: float):
    return apply_overrides(TABLE2, ["bursts.last_burst_time=1", "vent.offset_sigma=1",
                                    "particles.diameter.mean=1.5", f"collisions.restitution={restitution}"])


SCENES = {"table2": TABLE2, **{f"dense-cr{cr}": dense(cr) for cr in (0.0, 0.5, 1.0)},
          **{f"hard-{p.stem}": load_scene(p) for p in HARD}}
_reference: dict = {}


def reference(name):
    if name not in _reference:
        _reference[name] = simulate(SCENES[name])
    return _reference[name]


def assert_same_result(ref, got, same_stale: bool):
    assert list(got.deposits) == list(ref.deposits)
    for key, column in ref.deposits.items():
        assert got.deposits[key].dtype == column.dtype, key
        assert np.array_equal(got.deposits[key], column, equal_nan=True), key
    assert list(got.collisions) == list(ref.collisions)
    for key, column in ref.collisions.items():
        assert got.collisions[key].dtype == column.dtype, key
        assert np.array_equal(got.collisions[key], column), key
    for key, value in ref.summary.items():
        if key in ("wall_time_s", "load_time_s") or (key == "stale_events" and not same_stale):
            continue
        assert got.summary[key] == value, key


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("name", list(SCENES))
def test_identical_to_the_reference_engine(name, mode):
    """Every record bit for bit; the cell broad phase tests other pairs, so only its count of outdated
    queue entries (stale_events) may differ."""
    ref = reference(name)
    got = simulate_compiled(SCENES[name], broadphase=mode)
    assert_same_result(ref, got, same_stale=(mode == "none"))
    if name == "table2":
        assert ref.summary["collisions"] > 100


def _event_key(e):
    fields = {k: v for k, v in vars(e).items()}
    return type(e).__name__, {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in fields.items()}


@pytest.mark.parametrize("mode", MODES)
def test_same_event_sequence_with_every_field(mode):
    """The replayed events equal the reference engine's, field by field (velocities before and after,
    normals, positions of both bombs), in the same order."""
    scene = dense(0.5)
    initial, config = sample(scene, scene.seed), EngineConfig.from_scene(scene)
    ref = [_event_key(e) for e in Engine(initial, config).events()]
    got = [_event_key(e) for e in CompiledEngine(initial, config, mode).events()]
    assert len(got) == len(ref)
    assert sum(k == "CollisionEvent" for k, _ in ref) > 100
    assert got == ref


@pytest.mark.parametrize("cell_factor, reframe", [(1.001, 0.01), (1.001, 10.0), (5.0, 0.002)])
def test_cell_size_and_frame_age_do_not_change_results(cell_factor, reframe):
    """Tight cells (many crossings, contacts right at the margin) and frequent or rare rebuilds of the
    free-fall frame: still the reference engine's events."""
    scene = dense(0.5)
    initial, config = sample(scene, scene.seed), EngineConfig.from_scene(scene)
    ref = [_event_key(e) for e in Engine(initial, config).events()]
    engine = CompiledEngine(initial, config, "cells", cell_size=cell_factor * initial.diameter.max(),
                            reframe_interval=reframe)
    got = [_event_key(e) for e in engine.events()]
    assert got == ref
    assert engine.counters["crossings"] > 0 and engine.counters["rebuilds"] > 0


@pytest.mark.parametrize("velocity, cell_factor", [((0.0, 0.0, 0.0), None), ((35.0, -120.0, 400.0), None),
                                                  ((-3.0, 2.0, 61.0), 1.001)])
def test_the_grids_velocity_does_not_change_results(velocity, cell_factor):
    """The cells may move through the free-fall frame at any constant velocity (a Galilean boost):
    at rest, far faster than any bomb, or with tight cells: still the reference engine's events."""
    scene = dense(0.5)
    initial, config = sample(scene, scene.seed), EngineConfig.from_scene(scene)
    ref = [_event_key(e) for e in Engine(initial, config).events()]
    cell_size = None if cell_factor is None else cell_factor * initial.diameter.max()
    engine = CompiledEngine(initial, config, "cells", cell_size=cell_size, grid_velocity=velocity)
    assert [_event_key(e) for e in engine.events()] == ref
    assert engine.counters["crossings"] > 0


def test_the_grid_follows_the_plume():
    """By default the cells move with the airborne bombs' mean frame velocity (set at each rebuild): a
    dense burst rising at ~40 m/s crosses far fewer cells than through cells at rest in the free-fall
    frame, with the same events."""
    scene = apply_overrides(dense(0.5), ["bursts.particles_per_burst.mean=300", "bursts.last_burst_time=0.3"])
    initial, config = sample(scene, scene.seed), EngineConfig.from_scene(scene)
    follow = CompiledEngine(initial, config, "cells")
    still = CompiledEngine(initial, config, "cells", grid_velocity=(0.0, 0.0, 0.0))
    a, b = follow.run(), still.run()
    assert np.array_equal(a.collision_rows, b.collision_rows) and len(a.collision_rows) > 300
    assert follow.counters["rebuilds"] > 0
    assert follow.counters["axis_crossings"][2] < 0.5 * still.counters["axis_crossings"][2]
    assert follow.counters["crossings"] < 0.75 * still.counters["crossings"]


@pytest.mark.parametrize("reframe", [None, 0.01])
def test_adaptive_cells_resize_without_changing_results(reframe):
    """Default cells adapt their size and shape at rebuilds (and rebuild early in a dense burst): the
    cells end up other than where they started, within their bounds, and the events stay the
    reference's."""
    scene = dense(0.5)
    initial, config = sample(scene, scene.seed), EngineConfig.from_scene(scene)
    ref = [_event_key(e) for e in Engine(initial, config).events()]
    engine = CompiledEngine(initial, config, "cells", reframe_interval=reframe)
    assert [_event_key(e) for e in engine.events()] == ref
    sizes, (lo, hi) = engine.counters["cell_size_last"], engine.cell_bounds
    assert engine.counters["rebuilds"] > 1 and sizes != [engine.cell_size] * 3
    assert all(lo <= s <= hi for s in sizes) and hi == 8.0 * initial.diameter.max()


@pytest.mark.parametrize("cell_factor", [0.76, 0.9])
def test_size_classes_find_every_contact(cell_factor):
    """Cells smaller than the largest diameter (fixed, so the size classes are on throughout): the bombs
    over SPLIT of it are booked in cells twice the size, and every contact (small with small, small
    with large, large with large) is still found: the reference engine's events."""
    from ballistic_sim.physics.compiled.engine import SPLIT

    scene = dense(0.5)
    initial, config = sample(scene, scene.seed), EngineConfig.from_scene(scene)
    d = initial.diameter
    large = d > SPLIT * d.max()
    assert 10 < large.sum() < len(d) - 10
    ref = [_event_key(e) for e in Engine(initial, config).events()]
    engine = CompiledEngine(initial, config, "cells", cell_size=cell_factor * d.max())
    assert [_event_key(e) for e in engine.events()] == ref
    assert engine.counters["size_classes"]
    pairs = engine.run().collision_pairs
    assert (large[pairs[:, 0]] != large[pairs[:, 1]]).sum() > 10 and (large[pairs[:, 0]] & large[pairs[:, 1]]).sum() > 0


def test_one_size_class_where_the_bombs_are_alike():
    """Equal diameters: no bomb is large, the cells must cover the whole diameter (as without classes)."""
    scene = apply_overrides(dense(0.5), ["particles.diameter={mean: 1.0, sigma: 0.0}"])
    initial, config = sample(scene, scene.seed), EngineConfig.from_scene(scene)
    with pytest.raises(ValueError, match="cell_size must be >= the largest diameter"):
        CompiledEngine(initial, config, "cells", cell_size=0.9)
    engine = CompiledEngine(initial, config, "cells")
    engine.run()
    assert not engine.counters["size_classes"] and engine.cell_bounds[0] == pytest.approx(1.001)


def test_heap_purge_keeps_the_outdated_count():
    """Outdated rows purged from the heap are counted as the pops that would have skipped them: with
    a tiny heap (many purges) the all-pairs run's stale count is still the reference engine's."""
    import ballistic_sim.physics.compiled.engine as compiled_engine
    scene = dense(1.0)
    initial, config = sample(scene, scene.seed), EngineConfig.from_scene(scene)
    ref = Engine(initial, config)
    keys = [_event_key(e) for e in ref.events()]
    small = CompiledEngine(initial, config, "none")
    small_rows, compiled_engine.HEAP_ROWS = compiled_engine.HEAP_ROWS, 1
    try:
        assert [_event_key(e) for e in small.events()] == keys
    finally:
        compiled_engine.HEAP_ROWS = small_rows
    assert small.counters["purged"] > 0 and small.stale == ref.stale


@pytest.mark.parametrize("mode", MODES)
def test_replayed_events_pass_the_audit(mode):
    scene = apply_overrides(TABLE2, ["bursts.last_burst_time=0.5", "vent.offset_sigma=2",
                                     "particles.diameter={mean: 1.0, sigma: 0.3}", "collisions.restitution=0.5"])
    result = simulate_compiled(scene, broadphase=mode, audit=True)
    assert result.summary["particles"] <= 150
    assert result.summary["collisions"] >= 10
    assert result.audit["max_momentum_error"] <= 1e-12


def test_audit_sees_the_engine_clock_during_replay():
    scene = dense(1.0)
    engine = CompiledEngine(sample(scene, 1), EngineConfig.from_scene(scene))
    seen = []
    for event in engine.events():
        seen.append((engine.now_local, engine.now, event.t))
    assert all(now == t for _, now, t in seen)
    assert [local for local, _, _ in seen] == sorted(local for local, _, _ in seen)


@pytest.mark.parametrize("mode", MODES)
def test_event_storm_raises(mode):
    scene = apply_overrides(dense(0.0), ["limits.max_events=300"])
    with pytest.raises(EventStormError, match="more than 300 events"):
        CompiledEngine(sample(scene, 1), EngineConfig.from_scene(scene), mode).run()
    with pytest.raises(EventStormError, match="more than 300 events"):  # as the reference engine does
        for _ in Engine(sample(scene, 1), EngineConfig.from_scene(scene)).events():
            pass


@pytest.mark.parametrize("mode", MODES)
def test_deterministic(mode):
    a = simulate_compiled(dense(0.5), broadphase=mode)
    b = simulate_compiled(dense(0.5), broadphase=mode)
    assert_same_result(a, b, same_stale=True)


def test_collisions_off_and_empty_outputs():
    ref = simulate(TABLE2, collisions=False)
    for mode in MODES:
        got = simulate_compiled(TABLE2, collisions=False, broadphase=mode)
        assert_same_result(ref, got, same_stale=True)
        assert got.summary["collisions"] == 0 and got.collisions["t"].dtype == float


def test_peak_airborne_counts_overlapping_flights():
    """The most bombs in the air at once without collisions: brute force over every launch instant."""
    from ballistic_sim.physics.flight.parabola import time_to_ground
    from ballistic_sim.physics.compiled.engine import peak_airborne

    scene = apply_overrides(TABLE2, ["bursts.last_burst_time=3.0", "bursts.particles_per_burst.mean=7"])
    initial, config = sample(scene, 3), EngineConfig.from_scene(scene)
    start = np.asarray(initial.burst_times)[initial.burst]
    end = start + time_to_ground(initial.position[:, 2], initial.velocity[:, 2], config.ground.z, config.gravity)
    brute = max(int(np.sum((start <= t) & (end > t))) for t in start)
    assert peak_airborne(initial, config) == brute > 0


def test_auto_picks_cells_only_above_the_threshold(monkeypatch):
    from ballistic_sim.physics.compiled import engine as compiled_engine

    initial = sample(TABLE2, 1)
    on, off = EngineConfig.from_scene(TABLE2), EngineConfig.from_scene(TABLE2, collisions=False)
    assert CompiledEngine(initial, on, "auto").broadphase == "none"  # Table 2: ~1,600 in the air at most
    assert simulate_compiled(TABLE2).summary["broadphase"] == "none"
    monkeypatch.setattr(compiled_engine, "AUTO_CELLS_AIRBORNE", 100)
    assert CompiledEngine(initial, on, "auto").broadphase == "cells"
    assert CompiledEngine(initial, off, "auto").broadphase == "none"  # no contact search at all


def test_bad_arguments_say_what_is_wrong():
    initial, config = sample(TABLE2, 1), EngineConfig.from_scene(TABLE2)
    with pytest.raises(ValueError, match="broadphase"):
        CompiledEngine(initial, config, "octree")
    with pytest.raises(ValueError, match="cell_size"):
        CompiledEngine(initial, config, "cells", cell_size=0.5 * initial.diameter.max())
    for velocity in ((1.0, 2.0), (0.0, math.nan, 0.0)):
        with pytest.raises(ValueError, match="grid_velocity must be three finite numbers"):
            CompiledEngine(initial, config, "cells", grid_velocity=velocity)


def test_kernels_round_as_the_reference():
    """The compiled dot product and contact root round exactly as the reference's element-wise numpy
    (no fused multiply-add, no CPU-dependent reduction order), on vectors spanning many magnitudes."""
    rng = np.random.default_rng(7)
    a = rng.normal(size=(2000, 3)) * rng.lognormal(0.0, 3.0, (2000, 1))
    b = rng.normal(size=(2000, 3))
    assert [dot3(*x, *y) for x, y in zip(a.tolist(), b.tolist())] == dot3_numpy(a, b).tolist()
    sigma = rng.lognormal(0.0, 1.0, 2000)
    dr = -a * 0.01 + b * 0.1  # a mix of approaching, grazing and missing pairs
    dv = a
    ref = contact_times(dr, dv, sigma)
    assert np.isfinite(ref).sum() > 100
    flight, zero = EngineConfig().flight, (0.0,) * 6
    got = [contact_time(flight, 0, (*x, *y), 0.0, 1, zero, 0.0, s, np.inf)
           for x, y, s in zip(dr.tolist(), dv.tolist(), sigma.tolist())]
    assert got == ref.tolist()


@pytest.mark.parametrize("mode", MODES)
def test_heap_growth_and_overflow_retry(mode, monkeypatch):
    """A heap far too small to start with: grown while running, and where one event overflows it, the
    run is redone with a larger one; the events are still the reference engine's."""
    import ballistic_sim.physics.compiled.engine as compiled_engine
    monkeypatch.setattr(compiled_engine, "HEAP_ROWS", 0)
    scene = dense(0.5)
    initial, config = sample(scene, scene.seed), EngineConfig.from_scene(scene)
    ref = [_event_key(e) for e in Engine(initial, config).events()]
    engine = CompiledEngine(initial, config, mode)
    assert [_event_key(e) for e in engine.events()] == ref
    assert engine.counters["heap_capacity"] > len(initial.burst_times) + 16


@pytest.mark.parametrize("segment", [0.0, 0.002])
def test_bombs_beyond_the_cells_coordinates_run_with_all_pairs(segment):
    """Tenth-of-a-millimetre bombs 500 km out are 5e9 cells of their size from the origin, more than the
    cells' int32 coordinates hold: the run starts again with all pairs, the same events (in segments
    too: the events handed out before are caught up unseen)."""
    x = 5e5
    initial = InitialState(burst_times=np.array([0.0]), burst=np.zeros(3, int),
                           position=np.array([[x, 0.0, 10.0], [x + 0.01, 0.0, 10.0], [0.0, 0.0, 10.0]]),
                           velocity=np.array([[1.0, 0.0, 10.0], [-1.0, 0.0, 10.0], [0.0, 0.0, 10.0]]),
                           diameter=np.full(3, 1e-4), density=np.full(3, 2500.0))
    config = EngineConfig()
    events = list(Engine(initial, config).events())
    ref = [_event_key(e) for e in events]
    assert any(isinstance(e, CollisionEvent) for e in events)
    engine = CompiledEngine(initial, config, "cells")
    if segment:
        horizon = 0.0
        while not engine.advance(horizon).done:
            horizon += segment
        assert engine.counters["processed"] == len(ref)
    else:
        assert [_event_key(e) for e in engine.events()] == ref
    assert engine.broadphase == "none" and engine.counters["crossings"] == 0


def test_collision_events_rebuilt_from_rows():
    scene = dense(0.5)
    engine = CompiledEngine(sample(scene, 1), EngineConfig.from_scene(scene))
    collisions = [e for e in engine.events() if isinstance(e, CollisionEvent)]
    assert len(collisions) == len(engine.run().collision_pairs) == engine.n_collisions.sum() // 2
    assert all(e.i < e.j for e in collisions)


@pytest.mark.parametrize("name", ["table2", "dense-cr0.5"])
def test_a_stepped_run_streams_as_the_reference_engine_steps(name):
    """SteppedRun (the compiled run replayed for streaming sinks) through a Timeline: every event and
    every state tick equal to the reference engine's, bit for bit, and the running counters with them."""
    from ballistic_sim.physics.compiled import SteppedRun
    from ballistic_sim.physics.timeline import StateTick, Timeline

    scene = SCENES[name]
    initial, config = sample(scene, 1), EngineConfig.from_scene(scene)
    ref, got = Engine(initial, config), SteppedRun(initial, config)
    a, b = Timeline(ref, 7.0), Timeline(got, 7.0)
    items = collisions = 0
    while True:
        assert a.peek_time() == b.peek_time()
        x, y = a.next(), b.next()
        if x is None:
            assert y is None and got.done and got.step() is None
            break
        assert type(x) is type(y) and x.t == y.t
        if isinstance(x, StateTick):
            assert (x.index, x.final) == (y.index, y.final)
            for f in ("ids", "position", "velocity"):
                assert np.array_equal(getattr(x, f), getattr(y, f))
        else:
            for f, v in vars(x).items():
                assert np.array_equal(v, getattr(y, f)), f
            collisions += isinstance(x, CollisionEvent)
        assert (ref.now, ref.now_local, ref.processed) == (got.now, got.now_local, got.processed)
        assert np.array_equal(ref.n_collisions, got.n_collisions)
        t = x.t + 0.013  # between events too
        assert all(np.array_equal(p, q) for p, q in zip(ref.airborne_state(t), got.airborne_state(t)))
        items += 1
    assert collisions > 0 and items > 100


def test_numba_starts_without_its_blas_probe_and_blas_still_works():
    """compiled/numba_start.py: the engine loads without importing scipy.linalg (start-up), and
    compiled code that does use BLAS (np.dot) still gets it when it is compiled."""
    import subprocess
    import sys

    code = ("import sys, numpy as np, numba\n"
            "from ballistic_sim.physics.compiled.simulate import load_engine\n"
            "load_engine()\n"
            "assert 'scipy.linalg' not in sys.modules, 'scipy.linalg imported'\n"
            "print(numba.njit(lambda a, b: np.dot(a, b))(np.arange(3.0), np.arange(3.0)))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "5.0"
