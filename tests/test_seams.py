"""The engine's seams: flight model, ground, landing dispatch, trajectory store, stale-event rule, and
the compiled engine's cache keyed to all its sources."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ballistic_sim.physics import landing
from ballistic_sim.physics.engine import CollisionEvent, Engine, EngineConfig
from ballistic_sim.physics.flight.parabola import Parabola, time_to_ground
from ballistic_sim.physics.ground import FlatGround, Ground
from ballistic_sim.physics.sampling import sample
from ballistic_sim.physics.scene import apply_overrides, default_scene
from ballistic_sim.physics.trajectories import TrajectoryStore
from ballistic_sim.physics.versions import BURST, COLLISION, DEPOSIT, outdated

ROOT = Path(__file__).resolve().parents[1]
finite = st.floats(-1e3, 1e3, allow_nan=False)
vector = st.tuples(finite, finite, finite)


# -- flight model and ground --------------------------------------------------------------------------
@settings(max_examples=200, deadline=None)
@given(p=vector, v=vector, t0=st.floats(-50, 50), T=st.floats(-50, 50), dt=st.floats(0, 30), g=st.floats(0.1, 30))
def test_parabola_is_a_straight_line_in_the_free_fall_frame(p, v, t0, T, dt, g):
    """The property the cells broad phase relies on: shifted by g/2 (t - T)^2, the parabola anchored at
    (t0, p, v) is the line ``frame_line`` gives, at every time."""
    flight = Parabola(g)
    p, v = np.array([p]), np.array([v])
    a, w = flight.frame_line(p, v, t0, T, [0])
    q, _ = flight.advance(p, v, dt, [0])
    q[0, 2] += 0.5 * g * (t0 + dt - T) ** 2
    scale = 1.0 + np.abs(p).max() + np.abs(v).max() * dt + g * (abs(t0 - T) + dt) ** 2
    assert np.allclose(q, a + w * dt, rtol=0.0, atol=1e-12 * scale)


def test_compiled_parabola_kernels_round_as_the_reference():
    """advance, landing and frame line, one bomb at a time in numba, equal the numpy model bit for bit."""
    from ballistic_sim.physics.compiled import flat_ground, parabola as kernels

    rng = np.random.default_rng(3)
    p, v = rng.normal(0, 100, (500, 3)), rng.normal(0, 40, (500, 3))
    p[:, 2] = np.abs(p[:, 2])
    dt, t0 = rng.uniform(0, 20, 500), rng.uniform(0, 1e4, 500)
    flight, ground = Parabola(9.81), FlatGround(-3.0)
    ids = np.arange(500)
    ref_p, ref_v = flight.advance(p, v, dt, ids)
    ref_tau, ref_where = landing.first_contact(flight, ground, p, v, ids)
    ref_a, ref_w = flight.frame_line(p, v, t0, 5e3, ids)
    for k in range(500):
        s = (*p[k], *v[k])
        assert kernels.advance(flight, k, s, dt[k]) == (*ref_p[k], *ref_v[k])
        assert kernels.landing_on_plane(flight, ground, k, s) == (ref_tau[k], ref_where[k]) == (ref_tau[k], 0)
        assert kernels.frame_line(flight, k, t0[k], s, 5e3) == (tuple(ref_a[k]), tuple(ref_w[k]))
    assert flat_ground.height(ground, 1.0, 2.0) == ground.height(1.0, 2.0) == -3.0
    assert flat_ground.normal(ground, 1.0, 2.0) == tuple(ground.normal(1.0, 2.0)) == (0.0, 0.0, 1.0)
    assert flat_ground.rest(ground, 0, 1.0, 2.0, -2.9) == ground.rest(0, 1.0, 2.0, -2.9) == -3.0


def test_a_landing_solver_for_each_pair_and_any_ground():
    """landing picks the solver of the (flight, ground) pair, else the flight model's one for any ground,
    and names the pair it lacks."""
    class Drifting(NamedTuple):
        gravity: float

    class Terrain(NamedTuple):
        z: float

    p, v = np.array([[0.0, 0.0, 10.0]]), np.array([[1.0, 0.0, 0.0]])
    tau, where = landing.first_contact(Parabola(10.0), FlatGround(0.0), p, v, [0])
    assert tau == pytest.approx(np.sqrt(2.0)) and tau[0] == time_to_ground(10.0, 0.0, 0.0, 10.0) and where[0] == 0
    with pytest.raises(TypeError, match="no landing solver for Drifting over FlatGround"):
        landing.first_contact(Drifting(1.0), FlatGround(0.0), p, v, [0])
    solvers = dict(landing.SOLVERS)
    try:
        landing.SOLVERS[(Drifting, Ground)] = lambda flight, ground, p, v, ids: (np.full(len(p), 7.0), np.ones(len(p)))
        assert landing.first_contact(Drifting(1.0), Terrain(0.0), p, v, [0])[0][0] == 7.0
        with pytest.raises(TypeError, match="Parabola over Terrain"):
            landing.first_contact(Parabola(1.0), Terrain(0.0), p, v, [0])
    finally:
        landing.SOLVERS.clear()
        landing.SOLVERS.update(solvers)


def test_compiled_dispatch_names_a_missing_model():
    from ballistic_sim.physics.compiled import models

    class Unknown(NamedTuple):
        k: float

    from numba import typeof
    with pytest.raises(TypeError, match="no advance for .*Unknown"):
        models._kernel(models.FLIGHT, typeof(Unknown(1.0)), "advance")
    assert models._kernel(models.FLIGHT, typeof(Parabola(1.0)), "advance") is models.parabola.advance.py_func


def test_engine_config_carries_the_ground_and_the_flight_model():
    scene = apply_overrides(default_scene(), ["ground.z=-50", "gravity=3.7"])
    config = EngineConfig.from_scene(scene)
    assert config.ground == FlatGround(-50.0) and config.flight == Parabola(3.7)
    assert not hasattr(config, "ground_z")


# -- the stale-event rule -----------------------------------------------------------------------------
def test_one_stale_rule_for_both_engines():
    from ballistic_sim.physics.compiled.loop import outdated_compiled

    version = np.array([3, 5])
    cases = [(BURST, 7, 9, False), (DEPOSIT, 3, 0, False), (DEPOSIT, 2, 5, True),
             (COLLISION, 3, 5, False), (COLLISION, 3, 4, True), (COLLISION, 2, 5, True)]
    for kind, va, vb, expected in cases:
        assert bool(outdated(kind, 0, 1, va, vb, version)) is expected
        assert outdated_compiled(kind, 0, 1, va, vb, version) is expected


# -- the trajectory store -----------------------------------------------------------------------------
def test_trajectory_store_pieces_and_present_state_agree_with_the_engine():
    """Built from the event stream alone: one piece per burst member and two per collision, each ending
    where its bomb's next begins; its present state equals the engine's between events, and its
    history gives the same state at any earlier time."""
    scene = apply_overrides(default_scene(), ["bursts.last_burst_time=1", "vent.offset_sigma=1",
                                              "particles.diameter.mean=1.5"])
    initial, config = sample(scene, 1), EngineConfig.from_scene(scene)
    engine = Engine(initial, config)
    store = TrajectoryStore(initial, config.flight, engine.origin)
    checked, collisions = [], 0
    for event in engine.events():
        store.record(event, engine.now_local)
        collisions += isinstance(event, CollisionEvent)
        if len(checked) < 40 and engine.next_event_time() < np.inf:
            t = 0.5 * (engine.now + engine.next_event_time())
            ids, p, v = engine.airborne_state(t)
            got = store.state_local(t - engine.origin)
            assert np.array_equal(got[0], ids) and np.array_equal(got[1], p) and np.array_equal(got[2], v)
            checked.append((t, ids, p))
    q = store.pieces()
    assert collisions > 50 and len(q.id) == len(initial) + 2 * collisions
    assert np.all(np.diff(q.id) >= 0) and np.all(q.t0 < q.t1)
    same = q.id[1:] == q.id[:-1]
    assert np.array_equal(q.t1[:-1][same], q.t0[1:][same]) and np.array_equal(q.t1[-1:], store.t_land[q.id[-1:]])
    assert np.array_equal(np.bincount(q.id, minlength=len(initial)) - 1, store.n_collisions)
    for t, ids, p in checked:
        got_ids, got_p, _ = store.state(t)
        assert np.array_equal(got_ids, ids) and np.allclose(got_p, p, rtol=0, atol=1e-9)
    with pytest.raises(ValueError, match="no history"):
        TrajectoryStore(initial, config.flight, engine.origin, history=False).pieces()


# -- the compiled engine's cache ------------------------------------------------------------------------
PROBE = r"""
import json, numpy as np
from ballistic_sim.physics.compiled import handlers, layout as L, state
from ballistic_sim.physics.engine import EngineConfig
from ballistic_sim.physics.sampling import InitialState

initial = InitialState(burst_times=np.array([0.0]), burst=np.array([0]), position=np.array([[0.0, 0.0, 10.0]]),
                       velocity=np.array([[1.0, 0.0, 5.0]]), diameter=np.array([1.0]), density=np.array([2500.0]))
S = state.new_state(initial, EngineConfig(), EngineConfig().flight, capacity=16, origin=0.0, cells=False,
                    max_events=10, theta=1.0, cell_size=2.0, cell_bounds=(1.0, 8.0), theta_k=0.0, adaptive=False, adapt_k=4.0,
                    members=np.array([0]), mstart=np.array([0, 1]))
handlers.schedule_deposit(S, 0)
stats = handlers.schedule_deposit.stats
print(json.dumps({"t_land": S.F[0, L.TLAND], "hits": sum(stats.cache_hits.values()),
                  "misses": sum(stats.cache_misses.values())}))
"""


def _probe(root: Path) -> dict:
    out = subprocess.run([sys.executable, "-c", PROBE], cwd=root, env=dict(os.environ, PYTHONPATH=str(root)),
                         capture_output=True, text=True, check=True, timeout=600)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_an_edit_to_an_inlined_helper_in_another_file_recompiles(tmp_path):
    """numba alone checks a cached function against its own file only: handlers.schedule_deposit inlines
    the parabola's landing root from parabola.py, and an edit there kept the stale machine code. Keyed to
    every source of the compiled engine, the next process recompiles (and, unedited, loads the cache)."""
    shutil.copytree(ROOT / "ballistic_sim", tmp_path / "ballistic_sim", ignore=shutil.ignore_patterns("__pycache__"))
    first = _probe(tmp_path)
    assert first["misses"] == 1 and first["t_land"] == pytest.approx(5.0 / 9.81 + np.sqrt(2 * (10.0 + 25 / 19.62) / 9.81))
    again = _probe(tmp_path)
    assert again == {**first, "hits": 1, "misses": 0}
    kernels = tmp_path / "ballistic_sim" / "physics" / "compiled" / "parabola.py"
    text = kernels.read_text()
    assert text.count("        return (vz + s) / g\n") == 1
    kernels.write_text(text.replace("        return (vz + s) / g\n", "        return (vz + s) / g + 1.0\n"))
    edited = _probe(tmp_path)
    assert edited["misses"] == 1 and edited["t_land"] == first["t_land"] + 1.0


def test_the_cache_key_covers_what_compiled_code_takes_from_outside_the_package():
    """Every module the compiled package imports from the rest of physics is either hashed into the
    cache stamp or a Python-only module whose code never reaches machine code."""
    import ast

    from ballistic_sim.physics.compiled import cache

    python_only = {"engine", "sampling", "scene", "simulate", "audit", "records", "trajectories", "landing", "memory"}
    hashed = {p.resolve() for p in cache.SOURCES}
    physics = ROOT / "ballistic_sim" / "physics"
    for path in sorted((physics / "compiled").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level == 2:
                module = node.module.split(".")
                folder = physics.joinpath(*module)
                targets = ([folder / f"{a.name}.py" for a in node.names] if folder.is_dir()  # from ..air import x
                           else [physics.joinpath(*module[:-1], module[-1] + ".py")])
                for target in targets:
                    assert module[0] in python_only or target.resolve() in hashed, (path.name, node.module)
            if isinstance(node, ast.ImportFrom) and node.level == 3 and node.module != "errors":
                # the DEM's kernels (terrain/); errors: exception classes raised from Python only
                folder = physics.parent.joinpath(*node.module.split("."))
                targets = ([folder / f"{a.name}.py" for a in node.names] if folder.is_dir()  # from ...terrain import x
                           else [folder.with_suffix(".py")])
                for target in targets:
                    assert target.resolve() in hashed, (path.name, node.module)
