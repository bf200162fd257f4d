"""Hard cases in air: grazing contacts under drag, simultaneous contacts, a bomb carried by wind into
another, bombs at terminal velocity, very small bombs, Mach close to 1, the reduced-drag zone's edge.

Each case is a tiny scene checked twice: against the independent reference (``tests/air_reference.py``:
scipy's DOP853 at rtol 1e-12 with its event finder, its own right-hand side) for landing points,
contact times and states, and through ``conftest.run_checked`` for the invariants (no NaN, every bomb
ejected and deposited once, momentum and energy per collision, contact at R1 + R2, no interpenetration
beyond 1e-9 of R1 + R2, no phantom repeat) plus the engine's audit (brute-force missed-contact pass).
Where symmetry makes the exact answer known (mirror-image bombs), the case is built on it, so the
expected outcome does not rest on any integrator.

The engines run from ``ENGINES``: the compiled engine is one more entry once it flies air.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from air_reference import acceleration as reference_acceleration
from air_reference import encounter, land
from ballistic_sim.physics.air.model import build
from ballistic_sim.physics.collide import respond
from ballistic_sim.physics.scene import Scene, scene_from_dict, scene_to_dict
from ballistic_sim.physics.simulate import simulate

from .conftest import explicit_scene, run_checked

ENGINES = ["python", "compiled"]
G = 9.81


def air_scene(particles, air: dict | None = None, **kw) -> Scene:
    """``conftest.explicit_scene`` with an ``air`` section (default: ISA, sphere drag, tolerance 1 mm)."""
    data = scene_to_dict(explicit_scene(particles, **kw))
    data["air"] = {} if air is None else air
    return scene_from_dict(data, "air hard case")


def fly(engine: str, scene: Scene, case: str, audit: bool = True):
    """(deposits, collisions, collision events) of ``scene`` on ``engine``, every invariant checked;
    ``audit``: the engine's audit too, with its brute-force search for missed contacts (seconds for
    long flights: left out where bombs fly far apart and only their landings are the question)."""
    if engine == "python":
        run = run_checked(scene, case=case, audit=audit)
        return run.deposits, run.collisions, run.collision_events
    from ballistic_sim.physics.compiled import simulate_compiled

    result = simulate_compiled(scene, audit=audit)
    return result.deposits, result.collisions, []


def model(scene: Scene):
    return build(scene.air, scene.gravity)


def tolerance(scene: Scene) -> float:
    return scene.air.tolerance


def assert_lands_as_reference(scene: Scene, deposits: dict, ids=None, slack: float = 1.0) -> None:
    """Bombs that did not collide land within ``slack`` tolerances of DOP853 from their launch states."""
    m, tol = model(scene), tolerance(scene)
    ids = range(len(deposits["x"])) if ids is None else ids
    for i in ids:
        assert deposits["n_collisions"][i] == 0
        p = [deposits[k][i] for k in ("x0", "y0", "z0")]
        v = [deposits[k][i] for k in ("vx0", "vy0", "vz0")]
        t_ref, y, _ = land(m, deposits["diameter"][i], deposits["density"][i], p, v)
        got = np.array([deposits["x"][i], deposits["y"][i], deposits["z"][i]])
        assert np.linalg.norm(got - y[:3]) <= slack * tol, (i, got, y[:3])
        sink = abs(y[5])  # ~0: lands at once, or after a hop DOP853 does not resolve (2 vz / g for vz ~ 1e-6)
        assert deposits["t_land"][i] - deposits["t_eject"][i] == pytest.approx(t_ref, abs=slack * tol / sink
                                                                                if sink > 1e-6 else 1e-6)


def fly_apart(m, first, second, sigma: float, samples: int = 20001):
    """(t0, state_i, state_j): the bombs flown apart (each alone: they do not interact before their
    contact) on DOP853's dense outputs to a time t0 safely before they come within reach, so that the
    two-body event search (short steps) starts there rather than at the launch. A pair that starts
    within reach (just collided) is searched from before it comes within reach again."""
    sols, ends = [], []
    for d, rho, state in (first, second):
        t_end, _, sol = land(m, d, rho, state[:3], state[3:])
        sols.append(sol)
        ends.append(t_end)
    times = np.linspace(0.0, min(ends), samples)
    a, b = sols[0].sol(times), sols[1].sol(times)
    gap = np.linalg.norm(a[:3] - b[:3], axis=0)
    reach = sigma + np.linalg.norm(a[3:] - b[3:], axis=0) * (times[1] - times[0]) + 0.1 * sigma
    near = gap < reach
    if near[0]:  # starting within reach: the approach that counts comes after the two have parted
        near[:int(np.argmin(near))] = False
    near = np.flatnonzero(near)
    k = max(int(near[0]) - 1, 0) if len(near) else 0
    return float(times[k]), a[:, k], b[:, k]


def contact_reference(m, first, second, sigma: float):
    """(contact time, the 12-vector of both states then) of two bombs (diameter, density, state at 0)."""
    t0, s_i, s_j = fly_apart(m, first, second, sigma)
    t_c, y = encounter(m, [first[:2], second[:2]], [s_i, s_j], sigma)
    assert t_c is not None, "the reference finds no contact"
    return t0 + t_c, y


def assert_contact_as_reference(scene: Scene, event, first, second, t_start: float, slack: float = 2.0) -> None:
    """The collision ``event`` of bombs (``first``, ``second``) happens where and when DOP853's event
    finder puts the contact of the two states given at ``t_start`` (6-vectors); velocities after as
    eq. 7-8 on the reference states."""
    m, tol = model(scene), tolerance(scene)
    (i, d_i, rho_i, s_i), (j, d_j, rho_j, s_j) = first, second
    sigma = 0.5 * (d_i + d_j)
    t_c, y = contact_reference(m, (d_i, rho_i, s_i), (d_j, rho_j, s_j), sigma)
    normal = (y[6:9] - y[:3]) / np.linalg.norm(y[6:9] - y[:3])
    approach = float(np.dot(y[3:6] - y[9:12], normal))
    pos = {event.i: event.position_i, event.j: event.position_j}
    assert np.linalg.norm(pos[i] - y[:3]) <= slack * tol and np.linalg.norm(pos[j] - y[6:9]) <= slack * tol
    assert event.t == pytest.approx(t_start + t_c, abs=slack * tol / approach)
    mass = [rho * math.pi / 6 * d ** 3 for d, rho in ((d_i, rho_i), (d_j, rho_j))]
    ref = respond(y[3:6], y[9:12], mass[0], mass[1], normal, scene.collisions.restitution,
                  scene.collisions.elastic_below)
    after = {event.i: event.velocity_i, event.j: event.velocity_j}
    # a contact found tol / approach early or late moves the normal by about tol / sigma
    speed = float(np.linalg.norm(y[3:6] - y[9:12]))
    assert np.linalg.norm(after[i] - ref.v1) <= 4 * speed * slack * tol / sigma + 1e-9
    assert np.linalg.norm(after[j] - ref.v2) <= 4 * speed * slack * tol / sigma + 1e-9


def terminal_speed(m, d: float, rho: float, z: float) -> float:
    """The falling speed at height ``z`` where the reference's drag balances gravity (bisection)."""
    lo, hi = 0.0, 1000.0
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if reference_acceleration(m, d, rho, [0.0, 0.0, z, 0.0, 0.0, -mid])[2] < 0 else (lo, mid)
    return 0.5 * (lo + hi)


def mirror_pair(offset: float, *, half_gap=10.0, u=8.0, w=40.0, d=0.5, rho=1500.0):
    """Two equal bombs launched together from x = -/+ ``half_gap`` toward each other, ``offset`` apart in y.
    Mirror images through the plane x = 0 with no motion in y (no wind across, no y velocity): they meet
    at x = 0 with their centres exactly ``offset`` apart, whatever the drag."""
    return [(0.0, (-half_gap, 0.0, 0.0), (u, 0.0, w), d, rho),
            (0.0, (half_gap, offset, 0.0), (-u, 0.0, w), d, rho)]


# -- 1. grazing ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("tol", [1e-3, 1e-6])
@pytest.mark.parametrize("wind", [0.0, 15.0])
def test_grazing_under_drag_hits_inside_and_misses_outside(engine, tol, wind):
    """Closest approach R1 + R2 -/+ 10 tolerances (exactly, by symmetry; a wind toward north moves both
    alike): the inner pair collides, once, at the reference's contact; the outer pair never does."""
    sigma = 0.5
    air = {"tolerance": tol, "wind": {"speed": wind, "toward_deg": 0.0}}
    for sign in (-1, 1):
        scene = air_scene(mirror_pair(sigma + sign * 10 * tol), air)
        deposits, collisions, events = fly(engine, scene, f"air grazing {sign:+d} tol={tol:g} wind={wind:g}")
        if sign > 0:
            assert len(collisions["t"]) == 0
            assert_lands_as_reference(scene, deposits)
            continue
        assert len(collisions["t"]) == 1
        if events:
            init = [np.array([*p, *v], float) for _, p, v, _, _ in mirror_pair(sigma - 10 * tol)]
            assert_contact_as_reference(scene, events[0], (0, 0.5, 1500.0, init[0]), (1, 0.5, 1500.0, init[1]), 0.0)
        if wind == 0.0:  # the swap of y velocities keeps the two mirrored (a wind across would not)
            assert deposits["x"][0] == pytest.approx(-deposits["x"][1], abs=2 * tol)


# -- 2. simultaneous contacts ----------------------------------------------------------------------------------
@pytest.mark.parametrize("engine", ENGINES)
def test_two_bombs_strike_a_third_at_one_instant(engine):
    """A mirror pair strikes a twin rising on the mirror plane at one instant, nearly head-on (drag
    holds the faster pair a little lower): the two contacts at the reference's time, in tie order (0-2,
    then 1-2, then 0-2 again: Newton's cradle), and each bomb lands where the reference lands it after
    the same three responses applied at the reference's contact. (The sequence is not mirror-symmetric:
    with normals tilted by the height difference the outer two land 1.8 cm apart from mirrored.)"""
    tol = 1e-6
    pair = mirror_pair(0.0, half_gap=6.0, u=10.0, w=38.0)
    middle = (0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 38.0), 0.5, 1500.0)
    scene = air_scene([*pair, middle], {"tolerance": tol})
    deposits, collisions, events = fly(engine, scene, "air simultaneous")
    pairs = list(zip(collisions["i"].tolist(), collisions["j"].tolist()))
    assert [tuple(sorted(q)) for q in pairs] == [(0, 2), (1, 2), (0, 2)]
    assert np.ptp(collisions["t"]) <= 2 * tol / 10.0  # one instant, up to the tolerance's time
    m = model(scene)
    init = [np.array([*p, *v], float) for _, p, v, _, _ in (*pair, middle)]
    t_c, y = contact_reference(m, (0.5, 1500.0, init[0]), (0.5, 1500.0, init[2]), 0.5)
    other = land(m, 0.5, 1500.0, init[1][:3], init[1][3:])[2].sol(t_c)  # bomb 1 meets bomb 2 then too
    p, v = [y[:3], other[:3], y[6:9]], [y[3:6], other[3:], y[9:12]]
    mass = 1500.0 * math.pi / 6 * 0.5 ** 3
    for a, b in ((0, 2), (1, 2), (0, 2)):
        normal = (p[b] - p[a]) / np.linalg.norm(p[b] - p[a])
        ref = respond(v[a], v[b], mass, mass, normal, 1.0, 1e-3)
        v[a], v[b] = ref.v1, ref.v2
    for k in range(3):
        _, end, _ = land(m, 0.5, 1500.0, p[k], v[k])
        got = np.array([deposits["x"][k], deposits["y"][k], deposits["z"][k]])
        assert np.linalg.norm(got - end[:3]) <= 1e-3, (k, got, end[:3])  # 1.8 cm for a wrong order
    assert abs(collisions["t"][0] - t_c) <= 2 * tol / 10.0


# -- 3. carried by the wind ------------------------------------------------------------------------------------
@pytest.mark.parametrize("engine", ENGINES)
def test_a_small_bomb_carried_by_wind_into_a_big_one(engine):
    """Two bombs thrown straight up 5 m apart along the wind: in vacuum they never meet; a 25 m/s wind
    carries the small one onto the big one, at the reference's contact."""
    tol = 1e-3
    small = (0.0, (-5.0, 0.0, 0.0), (0.0, 0.0, 30.0), 0.05, 800.0)
    big = (0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 25.0), 1.2, 2600.0)
    scene = air_scene([small, big], {"tolerance": tol, "wind": {"speed": 25.0, "toward_deg": 90.0}})
    vacuum = run_checked(explicit_scene([small, big]), case="air wind (vacuum foil)")
    assert len(vacuum.collision_events) == 0
    deposits, collisions, events = fly(engine, scene, "air wind")
    assert len(collisions["t"]) >= 1
    if events:
        s = [np.array([*p, *v], float) for _, p, v, _, _ in (small, big)]
        assert_contact_as_reference(scene, events[0], (0, 0.05, 800.0, s[0]), (1, 1.2, 2600.0, s[1]), 0.0)


# -- 4. terminal velocity --------------------------------------------------------------------------------------
@pytest.mark.parametrize("engine", ENGINES)
def test_bombs_at_terminal_velocity_land_and_overtake(engine):
    """Dropped from 1.5 km, each bomb falls at its terminal speed most of the way; the reference lands
    the lone ones. A dense bomb above a light one overtakes it at terminal speeds: the contact is the
    reference's."""
    tol = 1e-3
    lone = [(0.0, (50.0 * k, 0.0, 1500.0), (0.0, 0.0, 0.0), d, rho)
            for k, (d, rho) in enumerate([(0.1, 1000.0), (0.2, 1000.0), (0.03, 600.0)])]
    m = model(air_scene(lone, {"tolerance": tol}))
    # a dense bomb falling at its terminal speed (~80 m/s) overtakes a light one at its own (~27 m/s)
    light = (0.0, (-200.0, 0.0, 1000.0), (0.0, 0.0, -terminal_speed(m, 0.1, 600.0, 1000.0)), 0.1, 600.0)
    dense = (0.0, (-200.0, 0.05, 1200.0), (0.0, 0.0, -terminal_speed(m, 0.3, 2700.0, 1200.0)), 0.3, 2700.0)
    scene = air_scene([*lone, light, dense], {"tolerance": tol})
    deposits, collisions, events = fly(engine, scene, "air terminal velocity")
    assert_lands_as_reference(scene, deposits, ids=range(3))
    for i, (_, p, v, d, rho) in enumerate(lone):  # at terminal speed: drag balances gravity on landing (to
        # 3 %: the air thickens downwards, so the local terminal speed falls and the bomb lags it a little)
        _, y, _ = land(m, d, rho, p, v)
        assert np.linalg.norm(reference_acceleration(m, d, rho, y)) < 0.03 * G, i
    assert len(collisions["t"]) >= 1
    if events:
        s = [np.array([*p, *v], float) for _, p, v, _, _ in (light, dense)]
        assert_contact_as_reference(scene, events[0], (3, 0.1, 600.0, s[0]), (4, 0.3, 2700.0, s[1]), 0.0)
        for v in (events[0].velocity_before_i, events[0].velocity_before_j):  # both near terminal speed
            state = np.concatenate([events[0].position_i, v])
            d, rho = (0.1, 600.0) if v is events[0].velocity_before_i else (0.3, 2700.0)
            assert np.linalg.norm(reference_acceleration(m, d, rho, state)) < 0.05 * G


# -- 5. very small bombs ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("engine", ENGINES)
def test_very_small_bombs_dominated_by_drag(engine):
    """2 cm lapilli thrown at 100-200 m/s lose most of their speed in the first second: each lands where
    the reference says, with and without wind, with the tolerance at 1 mm and at 1 micrometre."""
    for tol, wind in ((1e-3, 0.0), (1e-6, 10.0)):
        bombs = [(0.1 * k, (3.0 * k, 0.0, 0.0), (speed * math.sin(a), 0.0, speed * math.cos(a)), 0.02, rho)
                 for k, (speed, a, rho) in enumerate([(100.0, 0.2, 800.0), (200.0, 0.7, 2500.0), (150.0, 1.3, 400.0)])]
        scene = air_scene(bombs, {"tolerance": tol, "wind": {"speed": wind, "toward_deg": 45.0}})
        deposits, collisions, _ = fly(engine, scene, f"air small bombs tol={tol:g}", audit=False)
        assert len(collisions["t"]) == 0
        assert_lands_as_reference(scene, deposits)


# -- 6. Mach close to 1 ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("engine", ENGINES)
def test_mach_close_to_one(engine):
    """Launches at Mach 0.85-1.6 (the sphere curve switches formula at 0.89 and 1.45): landings as the
    reference's; a bomb at Mach ~1 catching a slow one from below collides at the reference's contact."""
    tol = 1e-3
    speeds = [290.0, 330.0, 345.0, 360.0, 500.0, 545.0]
    bombs = [(0.0, (30.0 * k, 0.0, 0.0), (0.3 * v, 0.0, 0.95 * v), 0.8, 2600.0) for k, v in enumerate(speeds)]
    slow = (0.0, (-500.0, 0.0, 0.0), (0.0, 0.0, 60.0), 0.5, 1500.0)
    fast = (1.0, (-500.0, 0.1, 0.0), (0.0, 0.0, 345.0), 0.6, 2700.0)
    scene = air_scene(bombs, {"tolerance": tol})
    deposits, collisions, _ = fly(engine, scene, "air Mach 1 landings", audit=False)
    assert len(collisions["t"]) == 0
    assert_lands_as_reference(scene, deposits)
    scene = air_scene([slow, fast], {"tolerance": tol})
    deposits, collisions, events = fly(engine, scene, "air Mach 1 contact")
    assert len(collisions["t"]) >= 1
    if events:
        n = 0
        hit = next(e for e in events if {e.i, e.j} == {n, n + 1})
        m = model(scene)
        assert hit.position_j[2] > 0 and np.linalg.norm(hit.velocity_before_j) / 340.0 > 0.85  # Mach at contact
        _, _, sol = land(m, 0.5, 1500.0, slow[1], slow[2])
        assert_contact_as_reference(scene, hit, (n, 0.5, 1500.0, sol.sol(1.0)),
                                    (n + 1, 0.6, 2700.0, np.array([*fast[1], *fast[2]])), 1.0)


# -- 7. the reduced-drag zone's edge ---------------------------------------------------------------------------
@pytest.mark.parametrize("engine", ENGINES)
def test_reduced_drag_zone_edge_crossed_mid_step(engine):
    """Within 40 m of the vent Cd scales with (r / 40 m)^2: bombs from inside and outside the zone, fast
    and slow, land as the reference's (min(1, r^2/R^2) on its own); a pair meeting just outside the edge
    collides at the reference's contact."""
    tol = 1e-4
    bombs = [(0.0, (x0, 0.0, 0.0), (vx, 0.0, vz), 0.1, 1500.0)
             for x0, vx, vz in [(0.0, 5.0, 80.0), (10.0, 30.0, 30.0), (-39.9, -1.0, 20.0), (45.0, -20.0, 15.0),
                                (0.0, 0.0, 150.0)]]
    pair = mirror_pair(0.45, half_gap=35.0, u=25.0, w=38.0, d=0.5)  # from r = 35 m, meeting at r = 43 m
    scene = air_scene([*bombs, *pair], {"tolerance": tol, "drag": {"reduced_drag_radius": 40.0}})
    deposits, collisions, events = fly(engine, scene, "air reduced-drag zone")
    assert_lands_as_reference(scene, deposits, ids=range(len(bombs)))
    assert len(collisions["t"]) == 1
    if events:
        n = len(bombs)
        s = [np.array([*p, *v], float) for _, p, v, _, _ in pair]
        assert_contact_as_reference(scene, events[0], (n, 0.5, 1500.0, s[0]), (n + 1, 0.5, 1500.0, s[1]), 0.0)
        r = np.linalg.norm(events[0].point)
        assert 40.0 < r < 50.0, r  # just outside the edge, as built


# -- 8. random scenes in air -----------------------------------------------------------------------------------
coordinate = st.one_of(st.sampled_from([0.0, 0.5, -0.5, 1.0, 3.0]), st.floats(-6.0, 6.0, allow_nan=False))
horizontal = st.one_of(st.sampled_from([0.0, -0.0, 1.0, -2.0]), st.floats(-15.0, 15.0, allow_nan=False))
vertical = st.one_of(st.sampled_from([0.0, -0.0, 0.1, 25.0]), st.floats(0.0, 35.0, allow_nan=False))
bomb = st.tuples(
    st.sampled_from([0.0, 0.0, 0.0, 0.3, 1.0]),
    st.tuples(coordinate, coordinate, st.sampled_from([0.0, 0.0, 2.0])),
    st.tuples(horizontal, horizontal, vertical),
    st.sampled_from([0.02, 0.1, 0.5, 0.5, 1.0, 2.0]),
    st.sampled_from([300.0, 1450.0, 1450.0, 3000.0]),
)
air_section = st.fixed_dictionaries({
    "tolerance": st.sampled_from([1e-2, 1e-3, 1e-6]),
    "drag": st.fixed_dictionaries({"model": st.sampled_from(["sphere", "sphere", "constant"]),
                                   "reduced_drag_radius": st.sampled_from([0.0, 0.0, 5.0, 20.0])}),
    "wind": st.fixed_dictionaries({"speed": st.sampled_from([0.0, 0.0, 5.0, 20.0]),
                                   "toward_deg": st.sampled_from([0.0, 90.0, 225.0])}),
})


@st.composite
def air_scenes(draw):
    rows = draw(st.lists(bomb, min_size=2, max_size=5))
    rate = draw(st.sampled_from([0.0, 0.5, 1.0]))
    if rate:  # aim every bomb at the vertical axis, all arriving about together: many-body contacts
        rows = [(t, p, (v[0] - rate * p[0], v[1] - rate * p[1], v[2]), d, rho) for t, p, v, d, rho in rows]
    if draw(st.booleans()):  # an exact twin: same place, time and velocity (overlaps for its whole flight)
        rows.append(rows[draw(st.integers(0, len(rows) - 1))])
    restitution = draw(st.sampled_from([0.0, 0.5, 1.0]))
    return air_scene(rows, draw(air_section), restitution=restitution, max_events=20_000)


@settings(max_examples=25, deadline=None, derandomize=True, database=None, phases=[Phase.generate],
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(air_scenes())
def test_random_air_scenes_hold_every_invariant(scene):
    """Every invariant and the audit on hypothesis scenes in air (ties, twins, coincident centres, zero
    speeds, 2 cm ... 2 m, wind, the zone, C_R 0 ... 1); the same records again from ``simulate``; every
    bomb that never collided lands as DOP853's."""
    deposits, collisions, _ = fly("python", scene, "air random scenes (last example)")
    again = simulate(scene, audit=True)
    for table, ours in (("deposits", deposits), ("collisions", collisions)):
        for k in ours:
            assert np.array_equal(ours[k], getattr(again, table)[k]), f"{table}.{k} differs between runs"
    free = np.flatnonzero(deposits["n_collisions"] == 0)
    assert_lands_as_reference(scene, deposits, ids=free.tolist())


# -- known bugs in physics/ (found by these cases; strict xfails, so that a fix shows up) ---------------------
# A pair that just collided meets again under drag (both engines search it after its collision:
# the flight model's ``meets_again``; these two were strict xfails until that was built).


@pytest.mark.parametrize("engine", ENGINES)
def test_a_pair_meets_again_under_drag(engine):
    """A heavy bomb hits a light one head-on from below (C_R = 1); drag slows the light one within a
    second and the heavy one, still rising, hits it again: DOP853 puts the second contact at ~2.9 s (the
    engines once let the two pass through each other: the audit found 0.97 of the contact distance)."""
    heavy = (0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 40.0), 1.0, 2500.0)
    light = (0.0, (0.0, 1e-3, 5.0), (0.0, 0.0, 0.0), 0.05, 500.0)
    scene = air_scene([heavy, light], {"tolerance": 1e-3})
    m = model(scene)
    t1, y = contact_reference(m, (1.0, 2500.0, np.array([*heavy[1], *heavy[2]])),
                              (0.05, 500.0, np.array([*light[1], *light[2]])), 0.525)
    mass = [2500.0 * math.pi / 6, 500.0 * math.pi / 6 * 0.05 ** 3]
    normal = (y[6:9] - y[:3]) / np.linalg.norm(y[6:9] - y[:3])
    ref = respond(y[3:6], y[9:12], mass[0], mass[1], normal, 1.0, 1e-3)
    t2, _ = contact_reference(m, (1.0, 2500.0, np.concatenate([y[:3], ref.v1])),
                              (0.05, 500.0, np.concatenate([y[6:9], ref.v2])), 0.525)
    assert 2.5 < t1 + t2 < 3.5  # the reference's second contact: the case is what it says
    deposits, collisions, events = fly(engine, scene, "meets again")
    assert len(collisions["t"]) == 2
    assert collisions["t"][1] == pytest.approx(t1 + t2, abs=0.01)


# -- resting contacts (docs/air.md, "Resting contacts") ---------------------------------------------------------
def resting_run(engine: str, scene: Scene, samples: int = 20001):
    """(events, audit numbers, deepest overlap): one audited run of ``scene``, and the largest
    R1 + R2 - |dr| over every pair of its trajectories rebuilt from the events alone, on ``samples``
    instants from the first burst to the last landing (metres; negative: no pair ever touched)."""
    from ballistic_sim.physics.audit import Audit
    from ballistic_sim.physics.compiled.engine import CompiledEngine
    from ballistic_sim.physics.engine import Engine, EngineConfig
    from ballistic_sim.physics.sampling import sample
    from ballistic_sim.physics.trajectories import TrajectoryStore

    initial, config = sample(scene, scene.seed), EngineConfig.from_scene(scene)
    if engine == "python":
        run = Engine(initial, config)
    else:
        run = CompiledEngine(initial, config, "auto")
        run.run()
    audit, store = Audit(run), TrajectoryStore(initial, config.flight_for(initial), run.origin)
    events = []
    for event in run.events():  # the engine clock (now_local) at each, as the audit reads it
        audit(event)
        store.record(event, run.now_local)
        events.append(event)
    numbers = audit.finish()
    radius = 0.5 * initial.diameter
    deepest = -np.inf
    for t in np.linspace(store.t_start, store.t_end, samples):
        ids, p, _ = store.state(t)
        for a in range(len(ids)):
            for b in range(a + 1, len(ids)):
                gap = radius[ids[a]] + radius[ids[b]] - float(np.linalg.norm(p[a] - p[b]))
                deepest = max(deepest, gap)
    return events, numbers, deepest


def same_events(a, b) -> None:
    """Two engines' event streams are the same, every field bit for bit."""
    assert [type(e).__name__ for e in a] == [type(e).__name__ for e in b]
    for x, y in zip(a, b):
        for key, value in vars(x).items():
            assert np.array_equal(np.asarray(value), np.asarray(vars(y)[key])), (type(x).__name__, key)


@pytest.mark.parametrize("engine", ENGINES)
def test_an_inelastic_pair_pushed_together_by_the_zone(engine):
    """Found by the random scenes: two 2 cm bombs on one vertical line inside a 5 m reduced-drag zone
    collide with C_R = 0; the lower one, nearer the vent, feels less drag and pushes into the upper one
    at once (once missed: the audit found 0.89 of the contact distance at 0.46 s, a strict xfail).

    The resting-contact rule: a pair that is at contact after its collision and has not parted (by
    the resting depth h = min(tolerance, sigma / 2) beyond contact) is next in contact when it has sunk
    h into itself; that re-contact bounces elastically (counted with the guard's), so the pair's overlap
    never exceeds h: here one bounce at 7.8 mm/s, then the zone's push fades and the pair parts."""
    rows = [(0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 25.0), 0.02, 300.0), (0.0, (0.0, 0.0, 2.0), (0.0, 0.0, 0.0), 0.02, 300.0)]
    tol = 1e-3
    scene = air_scene(rows, {"tolerance": tol, "drag": {"reduced_drag_radius": 5.0}}, restitution=0.0)
    events, audit, deepest = resting_run(engine, scene)
    collisions = [e for e in events if type(e).__name__ == "CollisionEvent"]
    assert len(collisions) >= 2
    assert collisions[0].restitution == 0.0 and collisions[1].restitution == 1.0  # the re-contact bounces
    sigma = 0.02
    assert np.linalg.norm(collisions[1].position_j - collisions[1].position_i) == pytest.approx(sigma - tol, abs=1e-12)
    assert 0.5 * tol < deepest <= tol * (1.0 + 1e-6)  # it did sink, and never by more than the tolerance
    assert audit["max_resting_depth_m"] <= tol * (1.0 + 1e-9)
    if engine == "compiled":
        same_events(events, resting_run("python", scene, samples=2)[0])


rest_bomb = st.tuples(st.sampled_from([0.02, 0.1, 0.5, 1.0]), st.sampled_from([300.0, 1450.0, 3000.0]))


@st.composite
def resting_scenes(draw):
    """A C_R = 0 pair thrown at each other nearly head-on (the lower one from the vent, the upper one
    slow above it), and sometimes a third bomb thrown after them, under drag, the zone and wind."""
    (d1, rho1), (d2, rho2) = draw(rest_bomb), draw(rest_bomb)
    off = st.floats(-0.2, 0.2, allow_nan=False)
    sigma = 0.5 * (d1 + d2)
    rows = [(0.0, (0.0, 0.0, 0.0), (draw(off), draw(off), draw(st.floats(10.0, 35.0))), d1, rho1),
            (0.0, (draw(off) * sigma, draw(off) * sigma, sigma + draw(st.floats(0.5, 3.0))),
             (draw(off), draw(off), draw(st.floats(0.0, 5.0))), d2, rho2)]
    if draw(st.booleans()):
        d3, rho3 = draw(rest_bomb)
        rows.append((draw(st.sampled_from([0.05, 0.2])), (0.0, 0.0, 0.0), (0.0, 0.0, draw(st.floats(20.0, 40.0))),
                     d3, rho3))
    air = {"tolerance": draw(st.sampled_from([1e-2, 1e-3, 1e-6])),
           "drag": {"model": draw(st.sampled_from(["sphere", "constant"])),
                    "reduced_drag_radius": draw(st.sampled_from([0.0, 5.0, 20.0]))},
           "wind": {"speed": draw(st.sampled_from([0.0, 5.0, 20.0])), "toward_deg": draw(st.sampled_from([0.0, 225.0]))}}
    return air_scene(rows, air, restitution=0.0, max_events=20_000)


@settings(max_examples=20, deadline=None, derandomize=True, database=None, phases=[Phase.generate],
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(resting_scenes())
def test_random_inelastic_pairs_under_drag_rest_within_the_tolerance(scene):
    """C_R = 0 pairs (and a third bomb) under drag, the zone and wind, audited in both engines: the
    same events bit for bit, no pair ever deeper than its resting depth (sampled on the rebuilt
    trajectories), and a sane number of events (no Zeno storm: the resting bounces are spaced by
    2 sqrt(2 h / a), a the push)."""
    from ballistic_sim.physics.air.contact import resting_depth

    ref, _, deepest = resting_run("python", scene, samples=4001)
    events, audit, _ = resting_run("compiled", scene, samples=2)
    same_events(ref, events)
    tol = tolerance(scene)
    diameter = np.array([row.diameter for row in scene.particles.explicit])
    allowed = max(resting_depth(0.5 * (a + b), tol) for a in diameter for b in diameter)
    assert deepest <= allowed + 1e-9
    assert len(events) < 2000


@pytest.mark.parametrize("engine", ENGINES)
def test_known_bug_position_error_above_a_loose_tolerance_in_the_zone(engine):
    """Found by the random scenes: a 2 m, 300 kg/m^3 bomb thrown up at 26 m/s from 0.9 m off the vent
    centre, inside a 5 m reduced-drag zone, tolerance 1 cm: its landing time was off by more than the
    tolerance over the sink rate (2.3 cm of position error). One 4.2 s step spanned the apex, where
    |u| = 2 m/s puts the drag law's singularity 0.2 s away, and the Dormand-Prince estimate was 20-90x
    too small there; steps now resolve |u| / |a| (flight._drag_scale_step)."""
    rows = [(0.0, (0.5, 0.7191517899282065, 0.0), (0.0, -2.0, 25.9512368967545), 2.0, 300.0)]
    scene = air_scene(rows, {"tolerance": 1e-2, "drag": {"reduced_drag_radius": 5.0}})
    deposits, _, _ = fly(engine, scene, "known bug: loose tolerance in the zone")
    assert_lands_as_reference(scene, deposits)


@pytest.mark.parametrize("engine", ENGINES)
def test_the_audit_keeps_an_ejection_overlap_across_a_collision(engine):
    """Found by the random scenes: bombs 1 and 2 leave overlapping (pass-through, the overlap policy) and
    bomb 1 hits bomb 0 at 0.014 s while still inside bomb 2. The audit's air branch once exempted the
    overlap over the pair's first common span only and reported the rest as a missed collision; it now
    carries the exemption across spans until the pair parts, as its vacuum branch does."""
    rows = [(0.0, (-0.5, 0.0, 2.0), (-1.5, 0.0, 0.0), 2.0, 1450.0),
            (0.0, (0.5, -0.5, 0.0), (10.190047083064634, -6.03957923598265, 34.0), 2.0, 1450.0),
            (0.0, (0.0, 0.5, 0.0), (0.0, -1.9533272617670097, 3.5), 1.0, 300.0)]
    air = {"tolerance": 0.01, "wind": {"toward_deg": 225.0}}
    fly(engine, air_scene(rows[1:], air, restitution=0.5), "ejection overlap, alone")
    deposits, collisions, _ = fly(engine, air_scene(rows, air, restitution=0.5), "ejection overlap, with a third")
    assert [tuple(q) for q in zip(collisions["i"], collisions["j"])][:1] == [(0, 1)]
