"""Bombs in air landing on a DEM (issue 14 on terrain): both engines bit for bit and audited, single bombs
against an independent integration with an event on the surface, a ridge between two knots, walls,
nodata holes and the ground off the DEM, exact parabolas landing as in vacuum, the vent's altitude from
the DEM, and ``simulate --mcap`` on such a scene."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from test_terrain_engines import ROOT, VENT, assert_same_records, dem_scene, grid

import air_reference
from ballistic_sim.physics.compiled import simulate_compiled
from ballistic_sim.physics.engine import EngineConfig
from ballistic_sim.physics.records import DEPOSIT_COLUMNS
from ballistic_sim.physics.sampling import sample
from ballistic_sim.physics.simulate import simulate
from ballistic_sim.terrain import IN_HOLE, OFF_DEM, ON_DEM, WALL_X
from ballistic_sim.terrain import flight_landing

AIR = {"air": {}}


def explicit(*bombs):
    """Explicit particles (position, velocity, diameter, density), all at t = 0, for dem_scene."""
    return {"particles": {"explicit": [{"t": 0.0, "position": list(p), "velocity": list(v), "diameter": d,
                                        "density": rho} for p, v, d, rho in bombs]}, "bursts": None, "vent": None}


@pytest.mark.parametrize("name", ["crater", "cliff", "holes", "small"])
def test_both_engines_give_the_same_records_in_air_on_a_dem(tmp_path, name):
    """The reference and the compiled engine bit for bit on each terrain of the vacuum tests, with drag,
    both audited (deposits on the DEM, no bomb under the ground, no collision missed)."""
    scene = dem_scene(tmp_path, name, **AIR)
    ref = simulate(scene, audit=True)
    assert_same_records(ref, simulate_compiled(scene, audit=True))
    assert ref.summary["flights_drag"] > 0 and ref.summary["collisions"] > 0
    kinds = ref.deposits["landed_on"]
    assert sum(ref.summary[f"landed_{k}"] for k in ("dem", "wall_x", "wall_y", "off_dem", "nodata")) == len(kinds)
    if name == "small":
        assert np.count_nonzero(kinds == OFF_DEM) > 0


def test_the_shipped_dem_scene_in_air_in_both_engines(tmp_path):
    """stromboli_dem with drag, bit for bit: the vent 750 m up, the floor at the sea (the fallback plane)."""
    from ballistic_sim.physics.scene import apply_overrides, load_scene

    scene = apply_overrides(load_scene(ROOT / "config" / "stromboli_dem.yaml"),
                            ["bursts.last_burst_time=0.5", "air={}"])
    ref = simulate(scene)
    assert_same_records(ref, simulate_compiled(scene))
    assert ref.summary["landed_dem"] == ref.summary["particles"]


def dem_plane(scene):
    """The drag model of a one-bomb scene, and its ground."""
    config = EngineConfig.from_scene(scene)
    return config.flight_for(sample(scene)), config.ground


BOMBS = [  # (velocity, diameter, density): up and down the slope, steep and grazing, small and large
    ((20.0, 0.0, 30.0), 0.5, 2000.0),
    ((-25.0, 10.0, 15.0), 0.1, 1500.0),
    ((40.0, -30.0, 8.0), 0.05, 1200.0),  # low and down the incline
    ((60.0, 0.0, 4.0), 0.2, 800.0),  # nearly along the slope: an oblique contact, flown again
    ((-5.0, 3.0, 60.0), 1.0, 2600.0),
]


@pytest.mark.parametrize("wind", [0.0, 12.0])
def test_single_bombs_on_an_inclined_plane_against_dop853(tmp_path, wind):
    """Each bomb's landing on z = 0.3 x - 0.1 y (the incline DEM, in the vent frame) within the tolerance of
    scipy's DOP853 at rtol 1e-12 stopped by an event on the plane."""
    bombs = [((0.0, 0.0, 0.0), v, d, rho) for v, d, rho in BOMBS]
    scene = dem_scene(tmp_path, "incline", air={"wind": {"speed": wind, "toward_deg": 60.0}}, **explicit(*bombs))
    d = simulate(scene, collisions=False, audit=True).deposits
    model, _ = dem_plane(scene)
    tol = model.tolerance
    for k, (p, v, diameter, density) in enumerate(bombs):
        plane = lambda t, y: y[2] - (0.3 * y[0] - 0.1 * y[1])  # noqa: E731
        plane.terminal, plane.direction = True, -1
        sol = solve_ivp(air_reference._rhs(model.air, [(diameter, density)]), (0.0, 100.0), [*p, *v],
                        method="DOP853", rtol=air_reference.RTOL, atol=1e-12, events=plane)
        want = sol.y_events[0][0][:3]
        got = np.array([d["x"][k], d["y"][k], d["z"][k]])
        assert np.linalg.norm(got - want) <= tol, (k, got, want)
        assert d["landed_on"][k] == ON_DEM
    assert np.ptp(d["t_land"]) > 1.0


def test_a_ridge_between_two_knots_is_not_tunnelled_through(tmp_path):
    """An 80 m ridge one cell wide across the path of a bomb flown at a loose tolerance: the step of its
    dense output that meets the ridge starts and ends above the ground (a sampler of knots would go
    through), and it lands on the ridge's face where DOP853, stopped by an event on the surface, does."""
    x, y = grid()
    ridge = 300.0 + np.where(np.abs(x - 60.0) < 1.0, 80.0, 0.0)  # the node column at x = 60
    bomb = ((0.0, 0.0, 0.0), (30.0, 0.0, 40.0), 0.3, 1000.0)
    scene = dem_scene(tmp_path, "ridge1", altitudes=ridge, air={"tolerance": 0.5}, **explicit(bomb))
    model, ground = dem_plane(scene)
    d = simulate(scene, audit=True).deposits
    assert simulate_compiled(scene).deposits["t_land"][0] == d["t_land"][0]
    assert 50.0 < d["x"][0] < 60.0 and d["z"][0] > 30.0 and d["landed_on"][0] == ON_DEM  # the near flank
    knots = model.flight(0, np.array(bomb[0]), np.array(bomb[1])).knots
    k = np.searchsorted(knots[:, 0], d["t_land"][0]) - 1
    for end in knots[k:k + 2, 1:4]:
        assert end[2] > ground.height(end[:1], end[1:2])[0] + 10.0
    assert knots[k, 1] < 50.0 and knots[k + 1, 1] > 70.0
    surface = lambda t, y: y[2] - ground.height(np.array([y[0]]), np.array([y[1]]))[0]  # noqa: E731
    surface.terminal, surface.direction = True, -1
    sol = solve_ivp(air_reference._rhs(model.air, [(bomb[2], bomb[3])]), (0.0, 100.0), [*bomb[0], *bomb[1]],
                    method="DOP853", rtol=air_reference.RTOL, atol=1e-12, events=surface, max_step=1e-3)
    assert np.linalg.norm(sol.y_events[0][0][:3] - [d["x"][0], d["y"][0], d["z"][0]]) <= model.tolerance


def test_walls_nodata_holes_and_the_ground_off_the_dem(tmp_path):
    """A nodata block (the fallback plane 20 m under the DEM there): a bomb falling into it lands in the
    hole, one that falls in near its far side hits the block's far face (a wall), one thrown beyond the DEM
    lands on the fallback plane off it. Both engines, audited (a wall landing lies on the cell's edge)."""
    x, y = grid()
    alt = np.full_like(x, 500.0)
    alt[(x > 40.0) & (x < 130.0) & (np.abs(y) < 60.0)] = np.nan  # nodes 50..120 m east: hole cells 40..130
    bombs = [((0.0, 0.0, 0.0), (18.0, 0.0, 20.0), 0.5, 2500.0),  # lands well inside: the hole
             ((0.0, 0.0, 0.0), (30.0, 0.0, 20.0), 0.5, 2500.0),  # falls in near its far side: the wall at x = 130
             ((0.0, 0.0, 0.0), (0.0, 60.0, 50.0), 0.5, 2500.0)]  # north beyond the DEM's edge at 200 m
    scene = dem_scene(tmp_path, "pit", altitudes=alt, air={}, **explicit(*bombs),
                      ground={"dem": "pit.tif", "vent": list(VENT), "fallback_altitude": 480.0})
    ref = simulate(scene, collisions=False, audit=True)
    assert_same_records(ref, simulate_compiled(scene, collisions=False, audit=True))
    d = ref.deposits
    assert d["landed_on"].tolist() == [IN_HOLE, WALL_X, OFF_DEM]
    assert d["z"][0] == -20.0 and d["z"][2] == -20.0  # the fallback plane, 20 m under the vent
    assert d["x"][1] == pytest.approx(130.0, abs=1e-6) and -20.0 < d["z"][1] < 0.0
    assert d["y"][2] > 200.0


def test_exact_parabolas_land_as_in_vacuum(tmp_path):
    """Where drag cannot move a bomb by the tolerance (Cd = 1e-9 and 100 m here), it flies as its exact parabola and
    lands at the vacuum kernel's time, bit for bit, where the vacuum engine puts it (to the rounding of the
    dense output)."""
    vacuum = dem_scene(tmp_path, "crater")
    air = dem_scene(tmp_path, "crater", air={"drag": {"model": "constant", "coefficient": 1e-9},
                                                      "tolerance": 100.0})
    a, b = simulate(vacuum, collisions=False), simulate(air, collisions=False)
    assert b.summary["flights_drag"] == 0 and b.summary["flights_parabola"] == b.summary["particles"]
    assert np.array_equal(a.deposits["t_land"], b.deposits["t_land"])
    assert np.array_equal(a.deposits["landed_on"], b.deposits["landed_on"])
    for c in ("x", "y", "z"):
        np.testing.assert_allclose(a.deposits[c], b.deposits[c], rtol=0, atol=1e-9)
    assert_same_records(b, simulate_compiled(air, collisions=False), columns=list(DEPOSIT_COLUMNS))


def test_the_atmosphere_stands_on_the_dem(tmp_path):
    """Without an explicit vent_altitude the atmosphere's vent level is the DEM's height at the vent (above
    sea level, as the DEM gives heights); an explicit one is kept."""
    scene = dem_scene(tmp_path, "incline", **AIR)
    model, ground = dem_plane(scene)
    assert model.air.vent_altitude == ground.vent_altitude == pytest.approx(300.0)
    assert model.ground_z == flight_landing.floor(ground) == pytest.approx(float(np.nanmin(ground.heights)))
    scene = dem_scene(tmp_path, "incline", air={"atmosphere": {"vent_altitude": 1200.0}})
    assert dem_plane(scene)[0].air.vent_altitude == 1200.0


def test_simulate_with_mcap_on_a_dem_scene_in_air(tmp_path):
    out = subprocess.run([sys.executable, "-m", "ballistic_sim.cli", "simulate", "stromboli_dem", "--out",
                          str(tmp_path / "run"), "--mcap", str(tmp_path / "run.mcap"), "--set",
                          "bursts.last_burst_time=0.5", "--set", "air={}", "--audit"], capture_output=True, text=True,
                         cwd=ROOT)
    assert out.returncode == 0, out.stderr
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["flights_drag"] > 0 and summary["landed_dem"] == summary["particles"]
    assert (tmp_path / "run.mcap").stat().st_size > 0

