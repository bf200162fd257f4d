"""The air model on single bombs: ISA values, the drag curve, wind, the error-controlled flight against an
independent DOP853 integration, and the envelope and landing-shift bounds (hypothesis)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from air_reference import land
from ballistic_sim.physics.air import flights
from ballistic_sim.physics.air.atmosphere import properties
from ballistic_sim.physics.air.config import Air, AirError, Atmosphere, Drag, Wind
from ballistic_sim.physics.air.drag import sphere_cd
from ballistic_sim.physics.air.envelope import deviation_bound, landing_shift_bound
from ballistic_sim.physics.air.model import build
from ballistic_sim.physics.air.wind import wind_at, wind_piece
from ballistic_sim.physics.flight.parabola import advance as parabola_advance

G = 9.81
ROCK = 2500.0  # kg/m^3
STANDARD = build(Air(), G)
WINDY = build(Air(wind=Wind(profile=((0.0, 5.0, 90.0), (1000.0, 20.0, 45.0), (3000.0, 30.0, 0.0)))), G)
ZONE = build(Air(drag=Drag(reduced_drag_radius=150.0)), G)


# -- atmosphere ------------------------------------------------------------------------------------------
# ISA (ICAO Doc 7488 / US Standard Atmosphere 1976) at geopotential altitudes: T (K), p (Pa), rho (kg/m^3),
# mu (Pa s), a (m/s)
ISA = [
    (0.0, 288.15, 101325.0, 1.2250, 1.7894e-5, 340.29),
    (1000.0, 281.65, 89874.6, 1.1116, 1.7579e-5, 336.43),
    (5000.0, 255.65, 54019.9, 0.73612, 1.6282e-5, 320.53),
    (11000.0, 216.65, 22632.1, 0.36392, 1.4216e-5, 295.07),
    (15000.0, 216.65, 12044.6, 0.19367, 1.4216e-5, 295.07),
]


@pytest.mark.parametrize("h, t, p, rho, mu, a", ISA)
def test_standard_atmosphere_matches_the_isa_table(h, t, p, rho, mu, a):
    got = properties(build(Air(), 9.80665), h)  # the ISA's standard gravity (a scene's own gravity is used in runs)
    assert got["temperature"] == pytest.approx(t, rel=1e-5)
    assert got["pressure"] == pytest.approx(p, rel=2e-4)
    assert got["density"] == pytest.approx(rho, rel=3e-4)
    assert got["viscosity"] == pytest.approx(mu, rel=5e-4)
    assert got["sound_speed"] == pytest.approx(a, rel=2e-4)


def test_vent_altitude_shifts_the_atmosphere():
    high = build(Air(atmosphere=Atmosphere(vent_altitude=750.0)), G)
    assert properties(high, 250.0)["density"] == pytest.approx(properties(STANDARD, 1000.0)["density"], rel=1e-12)


def test_constant_atmosphere_is_uniform():
    m = build(Air(atmosphere=Atmosphere(model="constant", density=1.0, sea_level_temperature=300.0)), G)
    for z in (0.0, 3000.0):
        got = properties(m, z)
        assert (got["density"], got["temperature"]) == (1.0, 300.0)
        assert got["sound_speed"] == pytest.approx(math.sqrt(1.4 * 287.05 * 300.0))


# -- drag curve ------------------------------------------------------------------------------------------
def clift_gauvin(re):
    return 24.0 / re * (1.0 + 0.15 * re ** 0.687) + 0.42 / (1.0 + 42500.0 * re ** -1.16)


@pytest.mark.parametrize("re", [1.0, 10.0, 1e2, 1e3, 1e4, 1e5, 3e5])
def test_sphere_curve_is_clift_gauvin_at_low_mach(re):
    assert sphere_cd(re, 1e-3) == pytest.approx(clift_gauvin(re), rel=2e-3)


@pytest.mark.parametrize("re, cd", [(1e2, 1.09), (1e3, 0.47), (1e4, 0.41), (1e5, 0.48)])
def test_sphere_curve_near_measured_sphere_drag(re, cd):
    # standard sphere drag (Schlichting; Clift, Grace & Weber 1978, table 5.2), incompressible
    assert sphere_cd(re, 0.0) == pytest.approx(cd, rel=0.1)


def test_sphere_curve_has_no_drag_crisis_and_rises_through_the_transonic():
    supercritical = [sphere_cd(re, 0.1) for re in (3e5, 1e6, 3e6, 1e7)]
    assert all(0.4 < cd < 0.5 for cd in supercritical)  # continued, no fall to 0.1
    assert all(b <= a for a, b in zip(supercritical, supercritical[1:]))
    machs = [0.1, 0.5, 0.8, 0.95, 1.2]
    cds = [sphere_cd(1e6, m) for m in machs]
    assert all(b > a for a, b in zip(cds, cds[1:]))
    assert 0.7 < sphere_cd(1e6, 1.0) < 1.1  # sphere data at M = 1 (Miller & Bailey 1979): ~0.8-1.0


# -- wind ------------------------------------------------------------------------------------------------
def test_uniform_wind_components_follow_toward_clockwise_from_north():
    m = build(Air(wind=Wind(speed=10.0, toward_deg=90.0)), G)  # toward the east
    wx, wy = wind_at(m, wind_piece(m, 500.0), 500.0)
    assert wx == pytest.approx(10.0) and wy == pytest.approx(0.0, abs=1e-12)


def test_wind_profile_interpolates_components_and_holds_the_ends():
    def w(h):
        return np.array(wind_at(WINDY, wind_piece(WINDY, h), h))

    assert w(-50.0) == pytest.approx([5.0, 0.0], abs=1e-12)
    assert w(5000.0) == pytest.approx([0.0, 30.0], abs=1e-12)
    top = np.array([20.0 * math.sin(math.pi / 4), 20.0 * math.cos(math.pi / 4)])
    assert w(500.0) == pytest.approx(0.5 * (np.array([5.0, 0.0]) + top))


@pytest.mark.parametrize("air, path", [
    (Air(tolerance=0.0), "air.tolerance"),
    (Air(atmosphere=Atmosphere(model="isa")), "air.atmosphere.model"),
    (Air(atmosphere=Atmosphere(sea_level_temperature=-5.0)), "air.atmosphere.sea_level_temperature"),
    (Air(atmosphere=Atmosphere(density=0.0)), "air.atmosphere.density"),
    (Air(drag=Drag(model="table", table=((0.5, 1.0), (0.2, 1.0)))), "air.drag.table[1]"),
    (Air(drag=Drag(model="table", table=((0.5, 0.0),))), "air.drag.table[0]"),
    (Air(drag=Drag(model="cube")), "air.drag.model"),
    (Air(wind=Wind(profile=((100.0, 1.0, 0.0), (50.0, 1.0, 0.0)))), "air.wind.profile[1]"),
])
def test_invalid_values_name_their_key(air, path):
    with pytest.raises(AirError) as err:
        build(air, G)
    assert err.value.path == path and "\n" not in str(err.value)


# -- single bombs against DOP853 -------------------------------------------------------------------------
def launch(speed, elevation_deg, azimuth_deg=30.0):
    e, a = math.radians(elevation_deg), math.radians(azimuth_deg)
    return [speed * math.cos(e) * math.sin(a), speed * math.cos(e) * math.cos(a), speed * math.sin(e)]


def landing_error(m, diameter, v, tolerance, p=(0.0, 0.0, 0.0)):
    f = flights.integrate(m, diameter, ROCK, p, v, 0.0, tolerance)
    t_ref, y_ref, _ = land(m, diameter, ROCK, p, v)
    return float(np.linalg.norm(f.landing[0] - y_ref[:3])), f


GRID = [(d, s, e) for d in (0.02, 0.2, 2.0) for s in (10.0, 100.0, 300.0) for e in (5.0, 45.0, 90.0)]


@pytest.mark.parametrize("diameter, speed, elevation", GRID)
def test_landing_within_tolerance_in_still_air(diameter, speed, elevation):
    err, f = landing_error(STANDARD, diameter, launch(speed, elevation), 1e-3)
    assert f.status == 0 and err <= 1e-3


@pytest.mark.parametrize("diameter, speed, elevation", GRID[::2])
@pytest.mark.parametrize("m", [WINDY, ZONE], ids=["wind-profile", "reduced-drag-zone"])
def test_landing_within_tolerance_with_wind_and_zone(m, diameter, speed, elevation):
    err, f = landing_error(m, diameter, launch(speed, elevation), 1e-3)
    assert f.status == 0 and err <= 1e-3


@pytest.mark.parametrize("tolerance", [1e-1, 1e-2, 1e-4, 1e-5])
def test_global_error_follows_the_tolerance(tolerance):
    for d, s, e in [(0.05, 150.0, 50.0), (1.0, 250.0, 20.0)]:
        err, f = landing_error(WINDY, d, launch(s, e), tolerance)
        assert err <= tolerance and f.error_bound <= tolerance


@pytest.mark.parametrize("name, m, diameter, p, v", [
    ("terminal velocity from 3 km", STANDARD, 0.02, (0.0, 0.0, 3000.0), (0.0, 0.0, 0.0)),
    ("tiny, dominated by drag", STANDARD, 0.002, (0.0, 0.0, 0.0), launch(100.0, 60.0)),
    ("Mach above 1 at launch", STANDARD, 1.0, (0.0, 0.0, 0.0), launch(380.0, 50.0)),
    ("zone boundary mid-step", ZONE, 0.3, (0.0, 0.0, 0.0), launch(120.0, 80.0)),
    ("carried by a strong wind", build(Air(wind=Wind(speed=40.0, toward_deg=200.0)), G), 0.05,
     (0.0, 0.0, 0.0), launch(60.0, 70.0)),
])
def test_hard_single_bombs(name, m, diameter, p, v):
    err, f = landing_error(m, diameter, v, 1e-3, p)
    assert f.status == 0 and err <= 1e-3, name


def assert_within_tolerance_all_along(m, diameter, density, p, v, tol):
    """The flight's dense output within ``tol`` of DOP853's at 400 times, and its landing time within
    tol / sink (a vertical error at landing shows there, not in the landing point of a steep throw)."""
    f = flights.integrate(m, diameter, density, p, v, 0.0, tol)
    t_ref, y_ref, sol = land(m, diameter, density, p, v)
    ts = np.linspace(0.0, min(t_ref, f.landing_time), 400)
    got, _ = f.states(ts)
    assert f.status == 0
    assert np.max(np.linalg.norm(got - sol.sol(ts)[:3].T, axis=1)) <= tol
    assert abs(f.landing_time - t_ref) * abs(y_ref[5]) <= tol


STEEP = [(d, s, i) for d in (0.5, 2.0) for s in (15.0, 26.0, 40.0) for i in (1.0, 5.0, 15.0)]


@pytest.mark.parametrize("diameter, speed, inclination", STEEP)
def test_steep_light_bombs_stay_within_a_loose_tolerance_all_along(diameter, speed, inclination):
    """Light bombs thrown nearly vertically from inside a reduced-drag zone, tolerance 1 cm: the slow
    apex (|u| ~ speed sin(inclination)) is where the drag law varies fastest; a step spanning it once
    misjudged its error 20-90x (tests/hard_cases: the zone's loose-tolerance bug; 2 of these failed)."""
    m = build(Air(drag=Drag(reduced_drag_radius=5.0)), G)
    assert_within_tolerance_all_along(m, diameter, 300.0, (0.5, 0.7, 0.0), launch(speed, 90.0 - inclination, 200.0),
                                      1e-2)


@pytest.mark.parametrize("diameter, density, v", [
    (0.3972854849294141, 1498.8710340333037, (-1.14241569e-02, 2.56835939e-01, 3.62768133e+01)),
    (0.5182146437026285, 1345.1488171215024, (0.56091003, 0.17490943, 37.31532652)),
    (0.47948389848231915, 1476.0162349766968, (-1.68998208, -0.76603893, 27.34657011)),
])
def test_table2_steep_throws_within_the_default_tolerance_all_along(diameter, density, v):
    """Three of Table 2's draws (seed 1), nearly vertical: their error at landing was 1.04-1.49x the
    default 1 mm tolerance (a landing time late by that over the sink), their landing points within it."""
    assert_within_tolerance_all_along(STANDARD, diameter, density, (0.0, 0.0, 0.0), v, 1e-3)


def test_compiled_and_python_flights_agree_bit_for_bit():
    a = flights.integrate(WINDY, 0.3, ROCK, (0.0, 0.0, 0.0), launch(180.0, 55.0), 0.0, 1e-3, compiled=True)
    b = flights.integrate(WINDY, 0.3, ROCK, (0.0, 0.0, 0.0), launch(180.0, 55.0), 0.0, 1e-3, compiled=False)
    assert np.array_equal(a.knots, b.knots) and a.landing_time == b.landing_time


# -- envelope and landing-shift bounds (properties of the true trajectory) -------------------------------
bombs = st.tuples(
    st.floats(0.01, 2.0), st.floats(5.0, 300.0), st.floats(5.0, 90.0), st.floats(0.0, 360.0),
    st.sampled_from([STANDARD, WINDY, ZONE]),
)


@settings(max_examples=40, deadline=None)
@given(bombs, st.floats(0.05, 1.0))
def test_envelope_bounds_the_drag_deviation_from_the_local_parabola(bomb, share):
    diameter, speed, elevation, azimuth, m = bomb
    v = launch(speed, elevation, azimuth)
    _, _, sol = land(m, diameter, ROCK, (0.0, 0.0, 0.0), v)
    t_land = sol.t[-1]
    taus = np.linspace(0.0, share * t_land, 9)[1:]
    for tau in taus:
        true = sol.sol(tau)[:3]
        parabola, _ = parabola_advance(np.zeros(3), np.array(v), tau, G)
        bound = deviation_bound(m, diameter, ROCK, 0.0, 0.0, 0.0, *v, tau, 0.0)
        assert np.linalg.norm(true - parabola) <= bound * (1 + 1e-9) + 1e-9


def test_the_landing_shift_bound_vanishes_with_the_drag():
    """Tight as drag vanishes (it once kept 5 % of the flight time's horizontal travel, metres, whatever
    the air, so that hardly any bomb flew as its exact parabola): in a near-vacuum a bomb needs no drag."""
    v = launch(60.0, 45.0, 30.0)
    thin = [Air(atmosphere=Atmosphere(model="constant", density=rho), drag=Drag(model="constant"))
            for rho in (1e-3, 1e-6, 1e-9)]  # a constant Cd: drag in proportion to the density
    bounds = [landing_shift_bound(build(air, G), 1.0, ROCK, 0.0, 0.0, 0.0, *v, 0.0) for air in thin]
    assert bounds[0] > bounds[1] > bounds[2] and bounds[2] < 1e-6
    assert bounds[1] == pytest.approx(1e-3 * bounds[0], rel=0.05)  # linear in the drag


@settings(max_examples=40, deadline=None)
@given(bombs)
def test_landing_shift_bound_holds(bomb):
    diameter, speed, elevation, azimuth, m = bomb
    v = launch(speed, elevation, azimuth)
    bound = landing_shift_bound(m, 50.0 * diameter, 50.0 * ROCK, 0.0, 0.0, 0.0, *v, 0.0)  # heavy: finite bounds
    if math.isinf(bound):
        return
    _, y, _ = land(m, 50.0 * diameter, 50.0 * ROCK, (0.0, 0.0, 0.0), v)
    t_vac = 2.0 * v[2] / G
    vacuum = np.array([v[0] * t_vac, v[1] * t_vac, 0.0])
    assert np.linalg.norm(y[:3] - vacuum) <= bound * (1 + 1e-9) + 1e-9
