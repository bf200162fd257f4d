"""Drag in the compiled engine: the reference engine's events bit for bit (it has no filter: every pair
is searched) with all pairs and with cells (whose lines only bound drag flights: envelope events), a
filter that never drops a contact, a knot pool that grows."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ballistic_sim.physics.air.config import Air, Wind
from ballistic_sim.physics.compiled import drag as compiled_drag
from ballistic_sim.physics.compiled import engine as engine_module
from ballistic_sim.physics.compiled.engine import CompiledEngine
from ballistic_sim.physics.compiled.simulate import simulate_compiled
from ballistic_sim.physics.engine import Engine, EngineConfig
from ballistic_sim.physics.sampling import InitialState, sample
from ballistic_sim.physics.scene import apply_overrides, load_scene
from ballistic_sim.physics.simulate import simulate

SHORT = ["bursts.last_burst_time=0.6"]  # six bursts of Table 2: ~120 bombs, tens of collisions
AIRS = {
    "sphere": ["air={}"],
    "wind, Cd table, reduced-drag zone": [
        "air={}", "air.wind.profile=[[0, 2, 90], [100, 15, 120], [300, 25, 200]]",
        "air.drag.model=table", "air.drag.table=[[0, 0.8], [0.5, 1.0], [1.2, 1.4]]",
        "air.drag.reduced_drag_radius=20", "air.atmosphere.vent_altitude=750"],
    "constant Cd, loose tolerance": ["air={}", "air.drag.model=constant", "air.tolerance=0.05"],
}


def scene(air, extra=()):
    return apply_overrides(load_scene("config/stromboli_table2.yaml"), SHORT + list(extra) + air)


def assert_same_tables(a: dict, b: dict):
    assert a.keys() == b.keys()
    for k in a:
        assert np.array_equal(np.asarray(a[k]), np.asarray(b[k]), equal_nan=True), k


@pytest.mark.parametrize("broadphase", ["none", "cells"])
@pytest.mark.parametrize("air", AIRS.values(), ids=AIRS.keys())
def test_compiled_drag_gives_the_reference_engines_events_bit_for_bit(air, broadphase):
    s = scene(air, ["vent.offset_sigma=1.5"])
    reference, compiled = simulate(s), simulate_compiled(s, broadphase=broadphase)
    assert compiled.summary["broadphase"] == broadphase
    assert compiled.summary["collisions"] > 5
    assert_same_tables(reference.deposits, compiled.deposits)
    assert_same_tables(reference.collisions, compiled.collisions)
    for key in ("flights_drag", "flights_parabola", "collisions", "elastic_guard_collisions", "events"):
        assert compiled.summary[key] == reference.summary[key], key
    assert compiled.summary["flights_drag"] > 0


@pytest.mark.parametrize("broadphase", ["none", "cells"])
def test_compiled_drag_passes_the_audit_and_collisions_off(broadphase):
    s = scene(AIRS["sphere"], ["vent.offset_sigma=1.5"])  # a packed vent: many ejection overlaps
    assert simulate_compiled(s, broadphase=broadphase, audit=True).audit["particles"] > 100
    off_ref, off = simulate(s, collisions=False), simulate_compiled(s, collisions=False)
    assert_same_tables(off_ref.deposits, off.deposits) and off.summary["collisions"] == 0


@pytest.mark.parametrize("broadphase", ["none", "cells"])
def test_inelastic_pairs_at_rest_give_the_same_events_in_both_engines(broadphase):
    """C_R = 0 on a packed vent of 1 m bombs: pairs left at contact and pushed together by drag rest
    on the resting-contact rule (docs/air.md, "Resting contacts"): their elastic bounces off the inner
    shell (counted with the guard's) are the same bit for bit in both engines, and the audit passes."""
    s = scene(AIRS["sphere"], ["vent.offset_sigma=1.5", "particles.diameter.mean=1.0", "collisions.restitution=0"])
    reference, compiled = simulate(s), simulate_compiled(s, broadphase=broadphase, audit=True)
    assert compiled.summary["collisions"] > 100 and compiled.summary["elastic_guard_collisions"] > 5
    assert_same_tables(reference.deposits, compiled.deposits)
    assert_same_tables(reference.collisions, compiled.collisions)
    for key in ("collisions", "elastic_guard_collisions", "events"):
        assert compiled.summary[key] == reference.summary[key], key
    assert compiled.audit["max_resting_depth_m"] <= s.air.tolerance * (1 + 1e-9)


def test_a_run_that_fills_the_knot_pool_runs_again_with_a_larger_one(monkeypatch):
    s = scene(AIRS["sphere"], ["vent.offset_sigma=1.5"])
    init, config = sample(s, s.seed), EngineConfig.from_scene(s)
    normal = CompiledEngine(init, config, "cells").run()
    monkeypatch.setattr(compiled_drag, "POOL_PER_BOMB", 0)
    monkeypatch.setattr(compiled_drag, "POOL_BASE", 8)  # 8, 32, 128, ... rows: several runs again
    engine = CompiledEngine(init, config, "cells")
    small = engine.run()
    assert 8 < engine.pool_rows < 4 * int(engine.flight.tally[compiled_drag.TOP]) + 4
    assert len(normal.collision_rows) > 5
    assert np.array_equal(small.collision_rows, normal.collision_rows)
    assert np.array_equal(small.landing, normal.landing)


def test_drag_chooses_cells_and_they_find_what_all_pairs_find():
    """Small cells (the floor: D + 2 skin) and a thin skin: bombs cross cells and outgrow their lines
    all the time, and every contact is still found, bit for bit (without the envelope events a bomb
    strays beyond its cells' reach and contacts are missed)."""
    s = scene(AIRS["wind, Cd table, reduced-drag zone"], ["bursts.last_burst_time=2"])
    assert simulate_compiled(s, broadphase="auto").summary["broadphase"] == "cells"
    init, config = sample(s, s.seed), EngineConfig.from_scene(s)
    every = CompiledEngine(init, config, "none").run()
    floor = (init.diameter.max() * (1 + 2 * engine_module.SKIN_FACTOR)) * (1 + engine_module.CELL_MARGIN)
    cells = CompiledEngine(init, config, "cells", cell_size=floor).run()
    assert len(every.collision_rows) > 20
    assert np.array_equal(every.collision_rows, cells.collision_rows)
    assert np.array_equal(every.landing, cells.landing)
    assert cells.counters["relines"] > 1000 and cells.counters["crossings"] > 10_000
    assert cells.counters["pair_tests"] < every.counters["pair_tests"] / 3
    with pytest.raises(ValueError, match="skin"):
        CompiledEngine(init, config, "cells", cell_size=init.diameter.max() * 1.01)


def _pair(d, rho, p1, v1, p2, v2, t2):
    """Two bombs, the second launched ``t2`` later, with collisions on."""
    return InitialState(np.array([0.0, t2]), np.array([0, 1]), np.array([p1, p2], float), np.array([v1, v2], float),
                        np.array(d, float), np.array(rho, float))


vec = st.tuples(st.floats(-3, 3), st.floats(-3, 3), st.floats(0, 2))
vel = st.tuples(st.floats(-15, 15), st.floats(-15, 15), st.floats(5, 60))


@settings(max_examples=60, deadline=None)
@given(d=st.tuples(st.floats(0.02, 1.5), st.floats(0.02, 1.5)), rho=st.tuples(st.floats(500, 3000), st.floats(500, 3000)),
       p1=vec, v1=vel, p2=vec, v2=vel, t2=st.floats(0.0, 2.0), wind=st.floats(0.0, 20.0))
def test_the_filter_never_drops_a_contact_the_search_finds(d, rho, p1, v1, p2, v2, t2, wind):
    """Every pair the compiled run tests: ``contact_possible`` False implies ``contact_time`` inf, and
    the whole run equals the reference engine's (which searches every pair)."""
    init = _pair(d, rho, p1, v1, p2, v2, t2)
    config = EngineConfig(air=Air(wind=Wind(speed=wind, toward_deg=30.0)))
    reference = list(Engine(init, config).events())
    floor = max(d) * (1 + 2 * engine_module.SKIN_FACTOR) * (1 + engine_module.CELL_MARGIN)
    for broadphase, size in (("none", None), ("cells", floor)):
        engine = CompiledEngine(init, config, broadphase, cell_size=size)
        engine.run()
        compiled = list(engine.events())
        assert [type(e).__name__ for e in compiled] == [type(e).__name__ for e in reference]
        assert [e.t for e in compiled] == [e.t for e in reference]
