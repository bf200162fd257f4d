"""Flight in air (``physics/air``): each bomb integrated with error control from its anchor to the ground.

The second flight model behind the engines' seam (``flight/__init__``). Drag has no closed form, so a
trajectory is a ``air.flights.Flight``: the dense output of one error-controlled integration from an
anchor state down to the flat ground, every position within ``tolerance`` of the exact solution of
dv/dt = -g e_z - (rho_air Cd A / 2m) |v - w| (v - w). The model flies each anchor once and keeps the
flight (``flown``); advancing, landing and contact searches all read that one dense output, so the
engine's answers about a bomb never disagree with each other by more than rounding.

Over a DEM (``dem``) each flight is flown down to a floor under the bomb and ends at the first contact of
its dense output with the terrain (``terrain.flight_landing.fly_onto``, kept in ``landed``); ``ground_z``
is then the DEM's own floor, under every ground, for ``needs_drag``'s bound and the exact parabolas.

Model only what a scene needs: where drag cannot move a bomb's landing point (nor any point before it)
by more than the tolerance (``envelope.needs_drag``, a bound from the anchor state), the bomb flies as
its exact vacuum parabola, held as a flight of one step (a quintic Hermite through a parabola is the
parabola). ``counts()`` says how many anchors flew each way.

Contacts from states at one instant: the flow is autonomous, so the trajectory through a state the model
handed out (``advance``) is the rest of the flight it came from. The model remembers, per bomb, the last
state it handed out and where on which flight it lies, and contact searches continue that flight instead
of integrating anew from a state that already carries up to ``tolerance`` of error; a state it did not
hand out is an anchor, flown from there. Contact times are then the earliest roots of
|dr|^2 - sigma^2 on the two dense outputs (``air.contact``: bracketed by Bernstein hulls, none missed).
"""
from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from ...terrain import flight_landing
from ...terrain.ground import DemGround, encode
from ...terrain.landing import land_compiled
from ..air import contact, flight as air_flight, flights, hermite
from ..air.envelope import needs_drag
from ..air.model import AirModel
from ..ground import FlatGround
from ..landing import register as register_landing
from . import parabola


class Drag(NamedTuple):
    """Flight under drag (see the module doc); per-bomb ``diameter``, ``density`` by bomb id."""

    gravity: float
    meets_again = True  # drag can bring a pair that just collided together again (a light bomb slowed ahead)
    air: AirModel
    tolerance: float  # m: the largest position error of any trajectory, at any time and at landing
    ground_z: float  # the flat ground every flight ends on
    diameter: np.ndarray
    density: np.ndarray
    flown: dict  # (id, anchor bytes) -> Flight
    handed: dict  # id -> (state bytes, Flight, time on it) of the last state ``advance`` gave out
    tally: dict  # "drag" / "parabola": anchors flown each way
    dem: Any = None  # a DemGround the flights land on (ground_z: its floor), or None: the plane ground_z
    landed: Any = None  # with a DEM: (id, anchor bytes) -> (tau, where) of the flight's landing on it

    @classmethod
    def of(cls, gravity, air, tolerance, ground_z, diameter, density, dem=None) -> "Drag":
        """``dem``: flights end on this DEM (flown down to ``ground_z``, its ``flight_landing.floor``)."""
        return cls(float(gravity), air, float(tolerance), float(ground_z), np.asarray(diameter, float),
                   np.asarray(density, float), {}, {}, {"drag": 0, "parabola": 0}, dem, {})

    # -- the flights ---------------------------------------------------------------------------------
    def flight(self, i: int, p: np.ndarray, v: np.ndarray) -> flights.Flight:
        """Bomb ``i``'s flight from the anchor state ``(p, v)``, flown once."""
        key = (i, p.tobytes(), v.tobytes())
        f = self.flown.get(key)
        if f is None:
            d, rho = float(self.diameter[i]), float(self.density[i])
            if needs_drag(self.air, d, rho, *map(float, p), *map(float, v), self.ground_z, self.tolerance):
                if self.dem is None:
                    f = flights.integrate(self.air, d, rho, p, v, self.ground_z, self.tolerance)
                else:
                    f = self._fly_onto_dem(d, rho, p, v, key)
                self.tally["drag"] += 1
            else:
                f = vacuum_flight(p, v, self.ground_z, self.gravity)
                self.tally["parabola"] += 1
                if self.dem is not None:  # an exact parabola lands as in vacuum
                    tau, ci, cj, kind = land_compiled(*self.dem.kernel_args, *map(float, p), *map(float, v),
                                                      self.gravity)
                    self.landed[key] = (float(tau), int(encode(ci, cj, kind, self.dem.shape[1] - 1)))
            self.flown[key] = f
        return f

    def _fly_onto_dem(self, d: float, rho: float, p, v, key) -> flights.Flight:
        """The flight onto the DEM (``terrain.flight_landing.fly_onto``: floors around the bomb, the first
        contact, refits for oblique contacts) in a buffer that grows as ``flights.integrate``'s."""
        capacity = flights.CAPACITY
        while True:
            knots = np.empty((capacity, hermite.WIDTH))
            status, n, tau_end, tau, ci, cj, kind, bound, evals = flight_landing.fly_onto_compiled(
                self.air, d, rho, *map(float, p), *map(float, v), self.ground_z, self.tolerance,
                *self.dem.kernel_args, knots, np.empty(air_flight.WORK_SHAPE))
            if status != air_flight.BUFFER_FULL:
                break
            if capacity >= flights.MAX_CAPACITY:
                raise flights.FlightError(f"flight needs more than {flights.MAX_CAPACITY} steps")
            capacity *= 8
        if status == air_flight.STEP_UNDERFLOW:
            raise flights.FlightError(f"step size underflow {float(tau_end):g} s after the anchor")
        self.landed[key] = (float(tau), int(encode(ci, cj, kind, self.dem.shape[1] - 1)))
        return flights.Flight(knots[:n].copy(), float(tau_end), float(bound), int(evals), int(status))

    def located(self, i: int, p: np.ndarray, v: np.ndarray) -> tuple[flights.Flight, float]:
        """The flight that the state ``(p, v)`` of bomb ``i`` lies on, and the time on it."""
        handed = self.handed.get(i)
        if handed is not None and handed[0] == p.tobytes() + v.tobytes():
            return handed[1], handed[2]
        return self.flight(i, p, v), 0.0

    def counts(self) -> dict:
        """Trajectories (anchors: launches and collisions) flown with drag and as exact parabolas."""
        return {"flights_drag": self.tally["drag"], "flights_parabola": self.tally["parabola"]}

    # -- the seam ------------------------------------------------------------------------------------
    def advance(self, p, v, dt, ids):
        p2, v2 = np.atleast_2d(np.asarray(p, float)), np.atleast_2d(np.asarray(v, float))
        ids = np.atleast_1d(ids)
        dt = np.broadcast_to(np.asarray(dt, float), ids.shape)
        out_p, out_v = np.empty_like(p2), np.empty_like(v2)
        for k, i in enumerate(ids.tolist()):
            f = self.flight(i, p2[k], v2[k])
            out_p[k], out_v[k] = f.state(float(dt[k]))
            self.handed[i] = (out_p[k].tobytes() + out_v[k].tobytes(), f, float(dt[k]))
        return (out_p[0], out_v[0]) if np.ndim(p) == 1 else (out_p, out_v)

    def contact_times(self, p1, v1, p2, v2, sigma, horizon, ids1, ids2):
        p1, v1 = np.broadcast_to(p1, np.shape(p2)), np.broadcast_to(v1, np.shape(v2))
        ids1 = np.broadcast_to(ids1, np.shape(sigma))
        horizon = np.broadcast_to(horizon, np.shape(sigma))
        tau = np.full(len(sigma), np.inf)
        work = np.empty(contact.WORK_SHAPE)
        for k in range(len(sigma)):
            f1, e1 = self.located(int(ids1[k]), np.ascontiguousarray(p1[k]), np.ascontiguousarray(v1[k]))
            f2, e2 = self.located(int(ids2[k]), np.ascontiguousarray(p2[k]), np.ascontiguousarray(v2[k]))
            if ids2[k] < ids1[k]:  # on the lower id's time axis: the same root whichever is tested first
                f1, e1, f2, e2 = f2, e2, f1, e1
            end = e1 + min(float(horizon[k]), f1.landing_time - e1, f2.landing_time - e2)
            t = flights._contact_compiled(f1.knots, len(f1.knots), f2.knots, len(f2.knots), e1 - e2, e1, end,
                                          float(sigma[k]), work, self.tolerance)  # with resting contacts
            tau[k] = t - e1
        return tau

    def resting_bounce(self, dist, sigma) -> bool:
        """A contact at the resting depth (``air.contact``: a pair at rest in contact, sunk in by h) bounces."""
        return contact.resting_bounce(float(dist), float(sigma), self.tolerance)

    def frame_line(self, p, v, t0, T, ids):
        """The local parabola's line in the frame falling from ``T``: the centre of the envelope whose
        radius grows as ``envelope.deviation_bound`` (+ the tolerance). The reference engine tests all
        pairs; the compiled cells restart each bomb's line before its envelope outgrows their skin
        (``compiled/drag.py``, ``line_ends``)."""
        return parabola.Parabola(self.gravity).frame_line(p, v, t0, T, ids)


def vacuum_flight(p, v, ground_z: float, gravity: float) -> flights.Flight:
    """The exact parabola from ``(p, v)`` to the ground as a one-step flight."""
    tau = float(parabola.time_to_ground(p[2], v[2], ground_z, gravity))
    knots = np.zeros((2 if tau > 0.0 else 1, hermite.WIDTH))
    end_p, end_v = parabola.advance(np.asarray(p, float), np.asarray(v, float), tau, gravity)
    for row, t, q, w in zip(knots, (0.0, tau), (p, end_p), (v, end_v)):
        row[hermite.T], row[hermite.X:hermite.X + 3], row[hermite.V:hermite.V + 3] = t, q, w
        row[hermite.A_OUT + 2] = row[hermite.A_IN + 2] = -gravity
    return flights.Flight(knots, tau, 0.0, 0, 0)


def landing_on_plane(flight: Drag, ground, p, v, ids):
    """First contact of drag flights with the flat ground (``landing``'s solver for this pair): the
    flights end there, so it is their landing time."""
    if ground.z != flight.ground_z:
        raise ValueError(f"drag flights end at z = {flight.ground_z!r}, not on this ground (z = {ground.z!r})")
    p, v, ids = np.atleast_2d(p), np.atleast_2d(v), np.atleast_1d(ids)
    tau = np.array([flight.flight(i, p[k], v[k]).landing_time for k, i in enumerate(ids.tolist())])
    return tau, np.zeros(len(tau), dtype=np.int64)


def landing_on_dem(flight: Drag, ground: DemGround, p, v, ids):
    """First contact of drag flights with the DEM (``landing``'s solver for this pair): found when each
    flight is flown (``Drag.flight``: ``terrain.flight_landing``; exact parabolas by the vacuum kernel)."""
    if flight.dem is None or flight.dem.heights is not ground.heights:
        raise ValueError("these drag flights were flown for another ground than this DEM")
    p, v, ids = np.atleast_2d(p), np.atleast_2d(v), np.atleast_1d(ids)
    tau, where = np.empty(len(ids)), np.empty(len(ids), np.int64)
    for k, i in enumerate(ids.tolist()):
        flight.flight(i, p[k], v[k])
        tau[k], where[k] = flight.landed[(i, p[k].tobytes(), v[k].tobytes())]
    return tau, where


register_landing(Drag, FlatGround, landing_on_plane)
register_landing(Drag, DemGround, landing_on_dem)
