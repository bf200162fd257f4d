"""Case 6, late times: events at t ~ 1e5 ... 1e7 s.

The paper's eq. 2-4 write every trajectory in absolute time: a = r1 - r2 - v1 t1 + v2 t2 + g (t1^2 - t2^2)/2,
terms of size g t^2 / 2 ~ 5e14 m at t = 1e7 s, whose rounding (0.06 m) swamps the answer. Ours anchors
every trajectory at its last event and only ever evaluates dt = t - t_anchor; the engine clock starts
at the first burst (so a late single burst is computed exactly as an early one), and event times in
absolute seconds are only used for reporting.
"""
from __future__ import annotations

import copy
from decimal import Decimal, getcontext

import numpy as np
import pytest

from ballistic_sim.physics.engine import CollisionEvent, Engine, EngineConfig
from ballistic_sim.physics.sampling import sample
from ballistic_sim.physics.scene import scene_from_dict, scene_to_dict

from .conftest import hard_scene, run_checked

getcontext().prec = 50


def closed_form_landing(p0, v0, g, ground=0.0) -> np.ndarray:
    """Landing point of the parabola from (p0, v0), in 50-digit decimals."""
    x, y, z = (Decimal(float(c)) for c in p0)
    vx, vy, vz = (Decimal(float(c)) for c in v0)
    g, h = Decimal(g), z - Decimal(ground)
    t = (vz + (vz * vz + 2 * g * h).sqrt()) / g
    return np.array([float(x + vx * t), float(y + vy * t)])


def naive_eq4_landing(p0, v0, t_eject, g) -> np.ndarray:
    """The foil: eq. 2 expanded in absolute time t (as eq. 4 does), z(t) = A + B t - g t^2 / 2 = 0."""
    a = p0[2] - v0[2] * t_eject - 0.5 * g * t_eject * t_eject
    b = v0[2] + g * t_eject
    t = (b + np.sqrt(b * b + 2.0 * g * a)) / g  # the later root, in absolute time
    return np.array([p0[0] - v0[0] * t_eject + v0[0] * t, p0[1] - v0[1] * t_eject + v0[1] * t])


LONG = {"1e7": {}, "1e5": {"bursts": {"interval": {"mean": 200.0, "sigma": 0.0}, "last_burst_time": 1e5}}}


@pytest.mark.parametrize("t_l", sorted(LONG))
def test_landing_points_match_the_closed_form_at_late_times(t_l):
    scene = hard_scene("late_long_tl", LONG[t_l])
    run = run_checked(scene, case=f"6 long eruption T_l={t_l}", max_events=2 * 2000 + 1000)
    init, dep = run.engine.initial, run.deposits
    # each bomb's last anchor: its ejection, or its last collision (position and velocity after it)
    anchor_p, anchor_v = init.position.copy(), init.velocity.copy()
    for e in run.collision_events:
        anchor_p[e.i], anchor_v[e.i], anchor_p[e.j], anchor_v[e.j] = e.position_i, e.velocity_i, e.position_j, e.velocity_j
    landed = np.stack([dep["x"], dep["y"]], axis=1)
    ours, naive = [], []
    late = np.flatnonzero(init.t_eject >= 0.5 * float(t_l))
    for i in late.tolist():
        ref = closed_form_landing(anchor_p[i], anchor_v[i], scene.gravity)
        scale = np.linalg.norm(ref - anchor_p[i, :2]) + 1.0  # flight range (m), +1 m for vertical shots
        ours.append(np.linalg.norm(landed[i] - ref) / scale)
        if dep["n_collisions"][i] == 0:
            naive.append(np.linalg.norm(naive_eq4_landing(init.position[i], init.velocity[i], init.t_eject[i],
                                                          scene.gravity) - ref) / scale)
    assert max(ours) <= 1e-12, max(ours)  # required: 1e-9
    assert np.median(naive) > 1e-9, np.median(naive)  # the absolute-time foil fails the requirement
    assert int(np.sum(dep["n_collisions"][late] > 0)) > 0  # collisions at engine times ~ t_l covered too


def _shifted(data: dict, dt: float) -> dict:
    out = copy.deepcopy(data)
    for row in out["particles"]["explicit"]:
        row["t"] = float(row["t"]) - dt  # exact: every t here is within a factor 2 of 1e7
    return out


def test_a_late_single_burst_gives_the_early_records_exactly():
    data = scene_to_dict(hard_scene("late_single_burst"))
    late = run_checked(scene_from_dict(data), case="6 single burst at 1e7 s", audit=True, max_events=60)
    early = run_checked(scene_from_dict(_shifted(data, 1e7)), audit=True)
    assert len(late.collision_events) >= 4
    for k in ("x", "y", "z", "vx", "vy", "vz", "distance", "impact_speed", "n_collisions"):
        assert np.array_equal(late.deposits[k], early.deposits[k]), k
    for k in ("x", "y", "z", "normal_speed", "energy_lost", "i", "j"):
        assert np.array_equal(late.collisions[k], early.collisions[k]), k
    # reported absolute times agree to the resolution of a double at 1e7 s
    ulp = np.spacing(1e7)
    assert np.all(np.abs(late.deposits["t_land"] - 1e7 - early.deposits["t_land"]) <= ulp)


def test_airborne_state_is_exact_at_late_event_times():
    """engine.airborne_state(engine.now) at a collision gives the pair at contact, even at 1e7 s
    (it used to rebuild the clock as now - origin, off by up to ulp(1e7)/2 = 9e-10 s)."""
    scene = hard_scene("late_single_burst")
    engine = Engine(sample(scene), EngineConfig.from_scene(scene))
    worst_naive = 0.0
    collisions = 0
    for ev in engine.events():
        if not isinstance(ev, CollisionEvent):
            continue
        collisions += 1
        ids, p, _ = engine.airborne_state(engine.now)
        pi, pj = p[np.searchsorted(ids, ev.i)], p[np.searchsorted(ids, ev.j)]
        assert np.array_equal(pi, ev.position_i) and np.array_equal(pj, ev.position_j)
        # the foil: the same query through the rounded absolute clock
        dt = (engine.now - engine.origin) - engine.now_local
        gap = np.linalg.norm((pj + ev.velocity_j * dt) - (pi + ev.velocity_i * dt))
        sigma = np.linalg.norm(ev.position_j - ev.position_i)
        worst_naive = max(worst_naive, abs(gap / sigma - 1.0))
    assert collisions >= 4
    assert worst_naive > 1e-9  # off contact by more than the tolerance: what the fix removes
