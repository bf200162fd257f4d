"""The discrete-event simulation (paper §2.3): burst, collision and deposition events in time order.

State is kept as flat arrays (one row per particle): each particle's trajectory is anchored at its
last event and is exact in between. Scheduled events carry the versions of the particles they involve;
any later event of a particle bumps its version, so outdated events are recognised and dropped when
popped instead of being searched for in the queue.

Ties at one instant are processed in a fixed order: bursts, then depositions, then collisions, then
by particle ids. So a particle reaching the ground at the exact time of a contact is deposited first.

How bombs move and where they land is not written here: the run's flight model (``flight/``) and
ground (``ground.py``, ``landing.py``) answer every such question, so another model is another piece
beside these, not an edit of this loop.

The engine knows nothing about outputs: ``events()`` yields typed events with their exact sim time,
``airborne_state(t)`` answers where every airborne bomb is at any instant up to the next event.
"""
from __future__ import annotations

import heapq
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Iterator, Union

import numpy as np

from ..errors import UserError
from .air.config import Air
from .collide import dot3, respond
from .flight.parabola import Parabola
from .ground import FlatGround, Ground
from .landing import first_contact
from .sampling import InitialState
from .versions import BURST, COLLISION, DEPOSIT, outdated

if TYPE_CHECKING:  # drag (and numba with it) is imported only when a scene has air: vacuum costs nothing
    from .flight.drag import Drag

PENDING, AIRBORNE, DEPOSITED = 0, 1, 2


class EventStormError(UserError, RuntimeError):
    """More events than the scene's limit: a watchdog against runaway event sequences."""


@dataclass(frozen=True)
class EngineConfig:
    gravity: float = 9.81
    ground: Ground = FlatGround(0.0)
    collisions: bool = True
    restitution: float = 1.0
    elastic_below: float = 1e-3
    max_events: int = 0  # 0: automatic bound, see Engine.max_events
    air: Air | None = None  # None: vacuum

    @classmethod
    def from_scene(cls, scene, collisions: bool | None = None) -> "EngineConfig":
        c = scene.collisions
        return cls(
            gravity=scene.gravity,
            ground=scene.ground.model,
            collisions=c.enabled if collisions is None else collisions,
            restitution=c.restitution,
            elastic_below=c.elastic_below,
            max_events=scene.limits.max_events,
            air=scene.air,
        )

    def flight_for(self, initial: InitialState) -> Parabola | Drag:
        """The flight model of a run of these bombs (the one place that chooses it): the parabola in
        vacuum, drag (with the bombs' own diameters and densities) in air. A new model has flown nothing."""
        if self.air is None:
            return Parabola(self.gravity)
        from .air.model import build as build_air
        from .flight.drag import Drag

        air, dem = self.air, None
        if isinstance(self.ground, FlatGround):
            ground_z = self.ground.z
        else:  # a DEM: flights are flown down to its floor, then land on it
            from ..terrain.flight_landing import floor
            from ..terrain.ground import DemGround

            if not isinstance(self.ground, DemGround):
                raise UserError(f"air: bombs in air land on a flat ground or a DEM, not on "
                                f"{type(self.ground).__name__}")
            dem, ground_z = self.ground, floor(self.ground)
            if air.atmosphere.vent_altitude == 0.0:  # not given: the DEM knows it (docs/air.md)
                air = replace(air, atmosphere=replace(air.atmosphere, vent_altitude=dem.vent_altitude))
        return Drag.of(self.gravity, build_air(air, self.gravity), air.tolerance, ground_z, initial.diameter,
                       initial.density, dem)

    @property
    def flight(self) -> Parabola:
        """The vacuum flight model, for what models vacuum only (the observation fit): a scene with air
        is refused there in one line."""
        if self.air is not None:
            raise UserError("air: this models flight in vacuum only; remove the scene's air section (air: null)")
        return Parabola(self.gravity)


@dataclass(frozen=True)
class BurstEvent:
    t: float
    burst: int
    ids: np.ndarray


@dataclass(frozen=True)
class DepositEvent:
    t: float
    id: int
    position: np.ndarray
    velocity: np.ndarray
    where: int = 0  # the ground's label of the contact (physics/ground.py): what the records say of it


@dataclass(frozen=True)
class CollisionEvent:
    t: float
    i: int
    j: int
    point: np.ndarray  # contact point, on the line of centres
    normal: np.ndarray  # unit vector from i to j
    normal_speed: float
    energy_lost: float
    restitution: float  # C_R applied (1.0 where the collapse guard made it elastic)
    same_burst: bool
    position_i: np.ndarray
    position_j: np.ndarray
    velocity_before_i: np.ndarray
    velocity_before_j: np.ndarray
    velocity_i: np.ndarray
    velocity_j: np.ndarray


Event = Union[BurstEvent, DepositEvent, CollisionEvent]


class Engine:
    """One eruption. Iterate ``events()`` once to run it."""

    def __init__(self, initial: InitialState, config: EngineConfig):
        n = len(initial)
        self.initial = initial
        self.config = config
        self.flight, self.ground = config.flight_for(initial), config.ground
        # Internal clock starts at the first burst, so a late eruption keeps small, exact times.
        self.origin = float(initial.burst_times[0]) if n else 0.0
        self._t0 = np.zeros(n)
        self._p0 = initial.position.copy()
        self._v0 = initial.velocity.copy()
        self._radius = 0.5 * initial.diameter
        self._mass = initial.mass
        self._burst_of = initial.burst
        self._status = np.full(n, PENDING, dtype=np.int8)
        self._version = np.zeros(n, dtype=np.int64)
        self._t_land = np.full(n, np.inf)
        self.n_collisions = np.zeros(n, dtype=np.int64)
        self._members = np.split(np.argsort(initial.burst, kind="stable"),
                                 np.cumsum(np.bincount(initial.burst, minlength=len(initial.burst_times)))[:-1])
        self._queue: list[tuple] = [
            (float(t) - self.origin, BURST, b, -1, 0, 0, 0.0, 0.0) for b, t in enumerate(initial.burst_times)
        ]
        heapq.heapify(self._queue)
        self.now = self.origin
        self.now_local = 0.0
        self.processed = 0
        self.stale = 0
        self.guarded = 0  # collisions made elastic by the collapse guard
        self.max_events = config.max_events or 1000 * n + 100_000

    # -- queries -----------------------------------------------------------------------------------
    def airborne_state(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Ids, positions and velocities of the airborne particles at sim time ``t``.

        Exact for any ``t`` between the last processed event and the next one.
        """
        ids = np.flatnonzero(self._status == AIRBORNE)
        # At the current event use the exact engine clock: `now` is rounded to ulp(t) at late times
        # (1.9e-9 s at 1e7 s), and `now - origin` would put the particles off contact by ~v*ulp.
        local = self.now_local if t == self.now else t - self.origin
        p, v = self.flight.advance(self._p0[ids], self._v0[ids], local - self._t0[ids], ids)
        return ids, p, v

    def next_event_time(self) -> float:
        """Sim time of the next valid event (outdated queue entries are dropped); inf when done."""
        queue, version = self._queue, self._version
        while queue:
            _, kind, a, b, va, vb, _, _ = queue[0]
            if not outdated(kind, a, b, va, vb, version):
                return queue[0][0] + self.origin
            heapq.heappop(queue)
            self.stale += 1
        return np.inf

    @property
    def done(self) -> bool:
        return self.next_event_time() == np.inf

    # -- the loop ----------------------------------------------------------------------------------
    def step(self) -> Event | None:
        """Process the next valid event and return it; None if it changed nothing (a grazing touch
        that rounding put on the separating side) or if the eruption is over."""
        if self.next_event_time() == np.inf:
            return None
        t, kind, a, b, _, vb, t_ref, tau = heapq.heappop(self._queue)
        self.processed += 1
        if self.processed > self.max_events:
            raise EventStormError(
                f"more than {self.max_events} events at t = {t + self.origin:.9g} s: raise limits.max_events "
                "if this scene really needs them"
            )
        self.now_local = t  # exact; `now` (absolute) is rounded at late times
        self.now = t + self.origin
        if kind == BURST:
            return self._burst(a, t)
        if kind == DEPOSIT:
            return self._deposit(a, vb, t_ref, tau)
        event = self._collide(a, b, t_ref, tau)
        if event is None:
            self.processed -= 1
        return event

    def events(self) -> Iterator[Event]:
        """Run the eruption to its end, yielding every event in time order."""
        while not self.done:
            event = self.step()
            if event is not None:
                yield event

    # -- event handlers ----------------------------------------------------------------------------
    def _burst(self, b: int, t: float) -> BurstEvent:
        ids = self._members[b]
        self._t0[ids] = t
        self._status[ids] = AIRBORNE
        self._schedule_deposits(ids)
        if self.config.collisions:
            self._schedule_collisions(ids, t)
        return BurstEvent(t=t + self.origin, burst=b, ids=ids)

    def _deposit(self, i: int, where: int, t_ref: float, tau: float) -> DepositEvent:
        p, v = self.flight.advance(self._p0[i], self._v0[i], tau, i)
        p[2] = self.ground.rest(where, p[0], p[1], p[2])  # the centre ends exactly on the surface
        self._status[i] = DEPOSITED
        self._version[i] += 1
        return DepositEvent(t=t_ref + tau + self.origin, id=i, position=p, velocity=v, where=int(where))

    def _collide(self, i: int, j: int, t_ref: float, tau: float) -> CollisionEvent | None:
        t0, flight = self._t0, self.flight
        pi, vi = flight.advance(self._p0[i], self._v0[i], (t_ref - t0[i]) + tau, i)
        pj, vj = flight.advance(self._p0[j], self._v0[j], (t_ref - t0[j]) + tau, j)
        d = pj - pi
        dist = np.sqrt(dot3(d, d))
        normal = d / dist
        restitution = self.config.restitution
        if self.flight.resting_bounce(dist, self._radius[i] + self._radius[j]):
            restitution = 1.0  # a resting pair's re-contact bounces (flight/drag.py)
        impulse = respond(vi, vj, self._mass[i], self._mass[j], normal, restitution, self.config.elastic_below)
        if impulse is None:
            return None
        t = t_ref + tau
        pair = np.array([i, j])
        t0[pair] = t
        self._p0[pair] = pi, pj
        self._v0[pair] = impulse.v1, impulse.v2
        self._version[pair] += 1
        self.n_collisions[pair] += 1
        self.guarded += impulse.restitution != self.config.restitution
        self._schedule_deposits(pair)
        self._schedule_collisions(pair, t, exclude_pair=not self.flight.meets_again)
        return CollisionEvent(
            t=t + self.origin, i=i, j=j,
            point=pi + self._radius[i] * normal, normal=normal,
            normal_speed=impulse.normal_speed, energy_lost=impulse.energy_lost,
            restitution=impulse.restitution, same_burst=bool(self._burst_of[i] == self._burst_of[j]),
            position_i=pi, position_j=pj, velocity_before_i=vi, velocity_before_j=vj,
            velocity_i=impulse.v1, velocity_j=impulse.v2,
        )

    # -- scheduling --------------------------------------------------------------------------------
    def _schedule_deposits(self, ids: np.ndarray) -> None:
        """Landing of particles just (re-)anchored at their current time. The event carries where the
        bomb meets the ground (the ground's label, in the place of a second version)."""
        tau, where = first_contact(self.flight, self.ground, self._p0[ids], self._v0[ids], ids)
        t0 = self._t0[ids]
        self._t_land[ids] = t0 + tau
        for i, t, dt, w in zip(ids.tolist(), t0.tolist(), tau.tolist(), where.tolist()):
            heapq.heappush(self._queue, (t + dt, DEPOSIT, i, -1, int(self._version[i]), w, t, dt))

    def _schedule_collisions(self, changed: np.ndarray, t: float, exclude_pair: bool = False) -> None:
        """Future contacts of the particles in ``changed`` (anchored at ``t``) with every airborne one.

        This is the paper's all-pairs update, O(airborne) per changed particle. In vacuum a pair that
        just collided is not re-tested (``exclude_pair``): it is at contact and separating (or, for
        C_R = 0, sliding), so a rounding-level root at tau = 0 would be a phantom repeat. Under drag it
        is (the flight model's ``meets_again``): the drag contact search counts only an entry after
        the pair has parted, and drag can bring the two together again.
        """
        airborne = np.flatnonzero(self._status == AIRBORNE)
        done = np.zeros(len(self._status), dtype=bool)  # pairs within `changed` are tested once
        if exclude_pair:
            done[changed] = True
        for c in changed.tolist():
            done[c] = True
            partners = airborne[~done[airborne]]
            if len(partners) == 0:
                continue
            pj, vj = self.flight.advance(self._p0[partners], self._v0[partners], t - self._t0[partners], partners)
            landing = np.minimum(self._t_land[c], self._t_land[partners])
            tau = self.flight.contact_times(self._p0[c], self._v0[c], pj, vj, self._radius[c] + self._radius[partners],
                                            landing - t, c, partners)
            t_hit = t + tau
            ok = t_hit < landing
            vc = int(self._version[c])
            for p, th, dt in zip(partners[ok].tolist(), t_hit[ok].tolist(), tau[ok].tolist()):
                vp = int(self._version[p])
                entry = (th, COLLISION, c, p, vc, vp, t, dt) if c < p else (th, COLLISION, p, c, vp, vc, t, dt)
                heapq.heappush(self._queue, entry)
