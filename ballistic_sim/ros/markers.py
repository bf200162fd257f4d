"""What /eruption/markers shows, as arrays: ``MarkerBook`` turns ticks and events into ``MarkerSpec``s,
which ``wire.marker_array`` encodes as CDR bytes (and ``conversions.marker_array`` as rclpy objects)."""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..physics.engine import CollisionEvent, DepositEvent

# visualization_msgs/Marker constants
SPHERE, SPHERE_LIST = 2, 7
ADD, DELETE, DELETEALL = 0, 2, 3


def collision_colour(n: int) -> tuple[float, float, float, float]:
    """Orange for a bomb that never collided, through red to magenta after 4+ collisions."""
    k = min(n, 4) / 4.0
    return (1.0, 0.55 * (1.0 - k), 0.8 * k, 1.0)


PALETTE = np.array([collision_colour(n) for n in range(5)])  # RGBA by collision count 0..4+
_PALETTE32 = PALETTE.astype(np.float32)
_NEVER_COLLIDED = tuple(PALETTE[0].tolist())
FLASH = (1.0, 1.0, 0.6, 0.8)


class MarkerSpec(NamedTuple):
    """One visualization_msgs/Marker; the fields not named here keep the message's defaults (identity
    orientation, no text, mesh or texture). ``scale`` is the same on all three axes."""

    ns: str
    id: int
    type: int = 0
    action: int = ADD
    scale: float = 0.0
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    colour: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    lifetime: tuple[int, int] = (0, 0)  # (sec, nanosec)
    points: np.ndarray | None = None  # (n, 3) float64
    colours: np.ndarray | None = None  # (n, 4) float32 RGBA


def delete_all() -> list[MarkerSpec]:
    return [MarkerSpec(ns="", id=0, action=DELETEALL)]


class MarkerBook:
    """Builds the marker topic for RViz/Foxglove, tick by tick.

    - ns 'bombs': airborne bombs as SPHERE_LISTs, one per diameter class (id = class; the class's
      geometric-mean diameter is the sphere size, within a factor 2**(1/4) of every member's), points
      coloured by collision count. A class that empties is DELETEd, so nothing outlives its bombs.
    - ns 'collisions': one short-lived sphere per collision (id = collision number, with a lifetime).
    - ns 'deposits': one SPHERE_LIST per tick at which bombs landed (id = batch number), holding only
      those bombs; markers without lifetime stay, so the viewer shows them all while each is sent once
      (resending the whole growing list made markers the largest part of a recording).
    A new eruption starts with ``delete_all()`` and a new book.
    """

    FLASH_LIFETIME_S = 0.3
    CLASSES_PER_OCTAVE = 4

    def __init__(self, initial):
        self.diameter = initial.diameter
        step = 1.0 / self.CLASSES_PER_OCTAVE
        self._class = np.floor(np.log2(initial.diameter) / step).astype(np.int64)
        self._class_diameter = {int(c): float(2.0 ** ((c + 0.5) * step)) for c in np.unique(self._class)}
        # each bomb's class as its rank among the classes, in 16 bits: numpy's stable sort of such small
        # integers is a radix sort
        classes, rank = np.unique(self._class, return_inverse=True)
        self._rank, self._classes = rank.astype(np.int16), classes
        self._shown: set[int] = set()
        self._landed: list[tuple[np.ndarray, np.ndarray]] = []  # (positions, ids) landed since the last tick
        self._flashes: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # (points, i, j) since the last tick
        self._deposit_batches = 0
        self._collision_count = 0

    def on_event(self, event) -> None:
        if isinstance(event, DepositEvent):
            self.landed(event.position[None, :], np.array([event.id]))
        elif isinstance(event, CollisionEvent):
            self.collided(event.point[None, :], np.array([event.i]), np.array([event.j]))

    def landed(self, positions: np.ndarray, ids: np.ndarray) -> None:
        """Bombs ``ids`` landed at ``positions`` (in event order)."""
        self._landed.append((positions, ids))

    def collided(self, points: np.ndarray, i: np.ndarray, j: np.ndarray) -> None:
        """Collisions of bombs ``i`` and ``j`` at contact ``points`` (in event order)."""
        self._flashes.append((points, i, j))

    def tick(self, tick, n_collisions: np.ndarray) -> list[MarkerSpec]:
        return self.frame(tick.ids, tick.position, n_collisions.take(tick.ids), n_collisions)

    def frame(self, ids: np.ndarray, position: np.ndarray, tick_collisions: np.ndarray,
              n_collisions: np.ndarray) -> list[MarkerSpec]:
        """The markers of a tick at which bombs ``ids`` (increasing) are at ``position``, with
        ``tick_collisions`` collisions each; ``n_collisions`` (by id) shades what landed since the last."""
        out = []
        rank = self._rank.take(ids)
        order = np.argsort(rank, kind="stable")  # by class; each class's bombs in tick order
        classes = self._classes.take(rank.take(order))
        points = position.take(order, axis=0)  # take: a fraction of fancy indexing's cost on rows
        colours = _PALETTE32.take(np.minimum(tick_collisions.take(order), 4), axis=0)
        cuts = (np.flatnonzero(classes[1:] != classes[:-1]) + 1).tolist()
        present = classes[[0] + cuts].tolist() if len(ids) else []
        for c, a, b in zip(present, [0] + cuts, cuts + [len(ids)]):
            out.append(MarkerSpec("bombs", c, SPHERE_LIST, scale=self._class_diameter[c], colour=_NEVER_COLLIDED,
                                  points=points[a:b], colours=colours[a:b]))
        shown = set(present)
        out += [MarkerSpec("bombs", c, action=DELETE) for c in sorted(self._shown - shown)]
        self._shown = shown
        if self._landed:
            landed = np.concatenate([ids for _, ids in self._landed])
            shade = np.minimum(n_collisions.take(landed), 4)
            out.append(MarkerSpec("deposits", self._deposit_batches, SPHERE_LIST, scale=0.5, colour=_NEVER_COLLIDED,
                                  points=np.concatenate([p for p, _ in self._landed]).astype(float).reshape(-1, 3),
                                  colours=_PALETTE32[shade]))
            self._deposit_batches += 1
        if self._flashes:
            sec = int(self.FLASH_LIFETIME_S)
            lifetime = (sec, int(round((self.FLASH_LIFETIME_S - sec) * 1e9)))
            d = self.diameter
            points = np.concatenate([p for p, _, _ in self._flashes]).tolist()
            i, j = (np.concatenate([f[k] for f in self._flashes]) for k in (1, 2))
            scales = (2.0 * (d.take(i) + d.take(j))).tolist()
            for point, scale in zip(points, scales):
                out.append(MarkerSpec("collisions", self._collision_count, SPHERE, scale=scale, position=tuple(point),
                                      colour=FLASH, lifetime=lifetime))
                self._collision_count += 1
        self._landed.clear()
        self._flashes.clear()
        return out
