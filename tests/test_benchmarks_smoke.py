"""Smoke test of benchmarks/: every benchmark function runs on a tiny scene and returns well-formed
rows. No timing is asserted (timings belong to `make bench`, not to the test suite)."""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

import air_fixed_step  # noqa: E402
import fixed_step  # noqa: E402
import speed  # noqa: E402
from ballistic_sim.physics.sampling import sample  # noqa: E402
from ballistic_sim.physics.scene import load_scene, scene_from_dict  # noqa: E402
from ballistic_sim.physics.simulate import simulate  # noqa: E402


@pytest.fixture(scope="module")
def tiny():
    return load_scene(speed.TABLE2, ["bursts.last_burst_time=0.3", "bursts.particles_per_burst.mean=6"])


def test_scaling_rows(tiny):
    rows, notes = speed.bench_scaling(tiny, [2, 4], [speed.PYTHON], seed=1, repeat=2, slow_s=math.inf,
                                      max_run_s=math.inf)
    assert [r["particles_per_burst"] for r in rows] == [2, 4]
    for r in rows:
        assert r["engine"] == speed.PYTHON.name
        assert r["particles"] == 3 * r["particles_per_burst"]
        assert r["events"] > 0 and r["wall_time_s"] > 0 and len(r["wall_times_s"]) == 2
        assert r["us_per_event"] == pytest.approx(1e6 * r["wall_time_s"] / r["events"])
    assert notes == []


def test_scaling_skips_sizes_projected_too_slow(tiny):
    rows, notes = speed.bench_scaling(tiny, [2, 200], [speed.PYTHON], seed=1, repeat=1, slow_s=math.inf,
                                      max_run_s=1e-9)
    assert len(rows) == 1 and len(notes) == 1 and "skipped" in notes[0]


def test_close_pairs_matches_brute_force():
    rng = np.random.default_rng(3)
    pos = rng.uniform(-5, 5, (300, 3))
    reach = rng.uniform(0.1, 0.6, 300)
    a, b = fixed_step.close_pairs(pos, reach)
    found = {(min(i, j), max(i, j)) for i, j in zip(a.tolist(), b.tolist())}
    assert len(found) == len(a)  # each pair once
    d = np.linalg.norm(pos[:, None] - pos[None], axis=2)
    i, j = np.nonzero(np.triu(d < reach[:, None] + reach[None], k=1))
    assert found == set(zip(i.tolist(), j.tolist()))


def test_fixed_step_without_collisions_lands_exactly(tiny):
    exact = simulate(tiny, seed=1, collisions=False)
    result = fixed_step.run_fixed_step(sample(tiny, 1), tiny, 0.01, collisions=False)
    assert result.complete and not result.collisions["t"].size
    np.testing.assert_allclose(result.landing[:, 0], exact.deposits["x"], atol=1e-9)
    np.testing.assert_allclose(result.t_land, exact.deposits["t_land"], atol=1e-9)


def test_fixed_step_converges_on_a_head_on_pair():
    scene = load_scene(Path(speed.ROOT) / "config" / "fig4_encounter.yaml")
    exact = simulate(scene)
    coarse, fine = (fixed_step.compare(exact.deposits, exact.collisions,
                                       fixed_step.run_fixed_step(sample(scene), scene, dt))
                    for dt in (1e-2, 1e-4))
    assert fine["landing_error_p99_m"] < coarse["landing_error_p99_m"] or coarse["landing_error_p99_m"] < 1e-9
    assert fine["collisions_missed"] == 0


def test_match_collisions_counts():
    exact = {"t": np.array([1.0, 2.0]), "i": np.array([0, 1]), "j": np.array([1, 2])}
    approx = {"t": np.array([1.001, 5.0]), "i": np.array([1, 3]), "j": np.array([0, 4])}
    assert fixed_step.match_collisions(exact, approx, 0.01) == (1, 1, 1)


def test_speed_vs_error_study(tiny):
    study = speed.bench_fixed_step(tiny, 1, [0.05, 0.01], [speed.PYTHON], repeat=1, cap_s=math.inf)
    assert study["particles"] == 18 and study["exact"][0]["engine"] == speed.PYTHON.name
    for row in study["fixed_step"]:
        assert row["complete"] and row["landing_error_p99_m"] >= 0
        assert row["collisions_matched"] + row["collisions_missed"] == row["collisions_exact"]
    assert set(study["ratio_at_1mm"][speed.PYTHON.name]) == {"landing_error_p99_m",
                                                           "landing_error_median_collided_m"}


def test_ratio_interpolates_and_bounds():
    curve = [{"dt": 1e-2, "wall_time_s": 1.0, "err": 1e-1, "complete": True},
             {"dt": 1e-3, "wall_time_s": 10.0, "err": 1e-2, "complete": True}]
    out = speed.ratio_at(0.5, curve, "err", target=3e-2)
    assert out["status"] == "interpolated" and 1.0 < out["fixed_step_wall_s"] < 10.0
    out = speed.ratio_at(0.5, curve, "err", target=1e-3)
    assert out["ratio_lower_bound"] == pytest.approx(20.0)
    assert out["extrapolated_ratio"] == pytest.approx(200.0)


def test_ensemble_rows(tiny):
    row = speed.eruptions_per_second(speed.PYTHON, tiny, workers=1, count=2)
    assert row["eruptions"] == 2 and row["workers"] == 1 and row["events_total"] > 0
    assert row["projected_1000_s"] == pytest.approx(1000.0 / row["eruptions_per_s"])


def test_report_files(tmp_path, tiny, monkeypatch):
    plan = speed.Plan(per_burst=[2], repeat=1, slow_s=math.inf, max_run_s=math.inf,
                      error_scene_overrides=["bursts.last_burst_time=0.3", "bursts.particles_per_burst.mean=4"],
                      dts=[0.05], fixed_cap_s=math.inf, ensemble_python=2, ensemble_budget_s=0.1, workers=[1],
                      startup_repeat=0)  # test_startup_rows runs the start-up section
    monkeypatch.setattr(speed, "load_scene", lambda path, overrides=(): tiny)
    monkeypatch.setattr(speed, "available_engines", lambda: [speed.PYTHON])
    report = speed.run(plan, tmp_path, "smoke")
    saved = json.loads((tmp_path / "speed.json").read_text())
    assert saved["machine"]["nproc"] >= 1 and saved["machine"]["engines"] == [speed.PYTHON.name]
    assert {"scaling", "speed_vs_error", "ensemble"} <= set(saved)
    assert (tmp_path / "speed_scaling.png").stat().st_size > 0
    assert (tmp_path / "speed_vs_error.png").stat().st_size > 0
    assert "| engine |" in (tmp_path / "speed.md").read_text()
    assert report["mode"] == "smoke"


@pytest.mark.parametrize("tool", ["profile_cells", "profile_drag"])
def test_the_cycle_profile_still_patches_the_engine(tool):
    """benchmarks/profile_cells.py and profile_drag.py instrument a copy of the compiled engine by text
    substitution: every text they replace must still be in the engine's source (running them would
    compile a copy)."""
    import importlib

    import profile_cells

    compiled = Path(profile_cells.ROOT) / "ballistic_sim" / "physics" / "compiled"
    for name, old, _ in importlib.import_module(tool).PATCHES:
        assert old in (compiled / name).read_text(), (name, old)


def test_startup_rows():
    import startup

    report = startup.bench_startup(repeat=1, extra=("--set", "bursts.last_burst_time=0.3"))
    rows = {r["command"]: r for r in report["rows"]}
    assert set(rows) == {"python -c pass", "simulate (compiled)", "simulate --engine python"}
    assert rows["python -c pass"]["ratio_to_python"] == 1.0
    for name in ("simulate (compiled)", "simulate --engine python"):
        assert rows[name]["wall_s"] > 0 and rows[name]["wall_time_s"] > 0 and rows[name]["load_time_s"] >= 0
        assert report["heavy_imports"][name] and all(r["cumulative_s"] >= 0 for r in report["heavy_imports"][name])
    assert rows["simulate --engine python"]["load_time_s"] == 0.0
    assert "| simulate (compiled) |" in startup.markdown(report)


def test_io_costs_cases_run(tmp_path, tiny):
    """benchmarks/io_costs.py's cases on a tiny recording: each reads or writes what it says."""
    import io_costs
    from ballistic_sim.recording.offline import record_offline
    from ballistic_sim.ros.stream import StreamConfig

    path = tmp_path / "tiny.mcap"
    record_offline(StreamConfig(scene=tiny, seed=1), path)
    for case in (io_costs.open_checked, io_costs.read_checked, io_costs.read_unchecked):
        assert io_costs.timed(lambda: case(path)) > 0
    data = path.read_bytes()
    io_costs.write_as_output(data, tmp_path / "a.mcap")
    io_costs.write_plain(data, tmp_path / "b.mcap")
    assert (tmp_path / "a.mcap").read_bytes() == data == (tmp_path / "b.mcap").read_bytes()


# -- the fixed-step competitor in air (benchmarks/air_fixed_step.py) -----------------------------------------
@pytest.fixture(scope="module")
def tiny_air():
    return air_fixed_step.tiny_scene()


def test_air_rk4_without_collisions_lands_where_the_des_does(tiny_air):
    exact = simulate(air_fixed_step.with_tolerance(tiny_air, 1e-7), seed=1, collisions=False)
    result = air_fixed_step.run_air_fixed_step(sample(tiny_air, 1), tiny_air, 1e-3, collisions=False)
    assert result.complete and not result.collisions["t"].size
    landing, _ = fixed_step.landing_arrays(exact.deposits)
    # RK4's error at 1 ms is ~dt^4-small: the landing cubic's, not the steps', dominates
    np.testing.assert_allclose(result.landing, landing, atol=1e-5)
    np.testing.assert_allclose(result.t_land, exact.deposits["t_land"], atol=1e-6)


def _air_pair():
    """test_air_engine's Fig. 4-like encounter: a later, faster bomb catches an earlier one from below."""
    return scene_from_dict({"name": "air-pair", "air": {}, "particles": {"explicit": [
        {"t": 0.0, "position": [0.0, 0.0, 0.0], "velocity": [0.1, 0.0, 40.0], "diameter": 0.4, "density": 1200.0},
        {"t": 1.0, "position": [0.35, 0.05, 0.0], "velocity": [0.0, 0.0, 70.0], "diameter": 0.3, "density": 2000.0},
    ]}})


def test_air_rk4_converges_on_an_encounter_under_drag():
    scene = _air_pair()
    exact = simulate(air_fixed_step.with_tolerance(scene, 1e-7))
    assert len(exact.collisions["t"]) == 1
    rows = [fixed_step.compare(exact.deposits, exact.collisions,
                               air_fixed_step.run_air_fixed_step(sample(scene), scene, dt)) for dt in (1e-2, 1e-4)]
    assert rows[1]["collisions_missed"] == rows[1]["collisions_spurious"] == 0
    assert rows[1]["landing_error_max_m"] < 0.1 * rows[0]["landing_error_max_m"]


def test_air_rk4_lets_a_pair_overlapping_at_ejection_pass_through():
    """Two bombs launched on one point with diverging velocities: no collision in the DES, none in RK4."""
    scene = scene_from_dict({"name": "air-overlap", "air": {}, "particles": {"explicit": [
        {"t": 0.05, "position": [0.0, 0.0, 0.0], "velocity": [-3.0, 0.0, 30.0], "diameter": 0.5, "density": 1500.0},
        {"t": 0.05, "position": [0.1, 0.0, 0.0], "velocity": [3.0, 0.0, 30.0], "diameter": 0.5, "density": 1500.0},
    ]}})
    exact = simulate(scene)
    result = air_fixed_step.run_air_fixed_step(sample(scene), scene, 1e-3)
    assert len(exact.collisions["t"]) == 0 and len(result.collisions["t"]) == 0


def test_first_step_at_or_after():
    for t, dt in ((0.0, 0.1), (0.3, 0.1), (0.30000000000000004, 0.1), (1e-3, 1e-5), (7.7, 1e-4)):
        k = air_fixed_step.first_step_at_or_after(t, dt)
        assert k * dt >= t and (k == 0 or (k - 1) * dt < t)


def test_the_air_benchmark_picks_the_compiled_engine():
    assert air_fixed_step.default_engine() == "compiled"  # it flies air


@pytest.mark.parametrize("engine", ["python", "compiled"])
def test_air_study_writes_its_report(tmp_path, tiny_air, engine):
    result = air_fixed_step.study(tiny_air, 1, [1e-2], [2e-2, 1e-2], engine, repeat=1, reference_tolerance=1e-5)
    assert result["particles"] == 8 and result["engine"] == engine
    des, = result["des"]
    assert des["collisions_matched"] + des["collisions_missed"] == des["collisions_exact"]
    assert set(des["rk4_at_equal_error"]) == {"landing_error_median_m", "landing_error_p99_m"}
    assert all(r["complete"] and r["landing_error_p99_m"] >= 0 for r in result["rk4"])
    air_fixed_step.write({"overrides": ["air={}"], "repeat": 1, "study": result, "machine": "test",
                          "command": "smoke"}, tmp_path)
    assert json.loads((tmp_path / "air_fixed_step.json").read_text())["study"]["particles"] == 8
    assert "| DES | 0.01 m |" in (tmp_path / "air_fixed_step.md").read_text()
    assert (tmp_path / "air_fixed_step.png").stat().st_size > 0


def test_the_drag_speed_benchmark_writes_its_table(tmp_path):
    import air_engine

    assert air_engine.main(["--quick", "--out", str(tmp_path)]) == 0
    rows = json.loads((tmp_path / "air_engine.json").read_text())["rows"]
    assert [r["run"] for r in rows] == ["compiled, vacuum", "compiled, sphere drag (cells)",
                                        "compiled, sphere drag, all pairs"]
    assert rows[1]["flights_drag"] > 0 and rows[0]["flights_drag"] == 0
    assert rows[1]["collisions"] == rows[2]["collisions"]
    assert "| compiled, sphere drag (cells) |" in (tmp_path / "air_engine.md").read_text()


def test_cells_scaling_in_segments_runs_the_same_eruption(tiny):
    import cells_scaling
    from ballistic_sim.physics.compiled.engine import CompiledEngine
    from ballistic_sim.physics.engine import EngineConfig

    initial, config = sample(tiny, 1), EngineConfig.from_scene(tiny)
    whole, segmented = CompiledEngine(initial, config), CompiledEngine(initial, config)
    cells_scaling.run_through(whole, 0.0)
    cells_scaling.run_through(segmented, 0.05)
    assert segmented.done and segmented.counters == whole.counters
    np.testing.assert_array_equal(segmented.landing, whole.landing)


def test_replay_rtf_counts_every_message(tmp_path, tiny):
    import replay_rtf

    path = tmp_path / "tiny.mcap"
    made = replay_rtf.make_recording(speed.TABLE2, ["bursts.last_burst_time=0.3", "bursts.particles_per_burst.mean=6"],
                                     "batched", path)
    run = replay_rtf.run_once(path, 1e6)
    assert run["complete"] and run["messages"] == made["messages"] and run["lost"] == {}
    assert run["real_time_factor"] > 0 and run["first_message_s"] > 0 and run["replay_peak_rss_mb"] > 0


def test_node_rtf_counts_every_event(tmp_path, tiny):
    import node_rtf
    from ballistic_sim.physics.scene import dump_scene

    path = tmp_path / "tiny.yaml"
    dump_scene(tiny, path)
    run = node_rtf.run_once(str(path), subscribe_all=True, events="batched")
    assert run["events_complete"] and run["real_time_factor"] > 0 and run["node_peak_rss_mb"] > 0
    assert run["messages_received"]["/eruption/particles"] > 0


def test_plume_state_rows_add_up():
    """benchmarks/plume_state.py: its steps together hold the whole eruption's events, and the free path
    is the speed over the collision rate."""
    import plume_state
    from ballistic_sim.physics.compiled.engine import CompiledEngine
    from ballistic_sim.physics.engine import EngineConfig

    rows = plume_state.plume_rows(40, 3, 0.5)
    scene = load_scene(speed.TABLE2, ["bursts.particles_per_burst.mean=40", "bursts.last_burst_time=0.30000000000000004"])
    whole = CompiledEngine(sample(scene, 1), EngineConfig.from_scene(scene), "cells")
    whole.run()
    assert sum(r["events"] for r in rows) == whole.processed
    busy = [r for r in rows if r["collisions_per_bomb_s"] > 0]
    assert busy and all(r["free_path_m"] == pytest.approx(r["speed_rms_m_s"] / r["collisions_per_bomb_s"]) for r in busy)
