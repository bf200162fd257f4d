"""Flight models: how a bomb moves between its events, behind one small interface.

The engines never write a trajectory formula themselves: they ask the run's flight model
(``EngineConfig.flight``). A model is a ``typing.NamedTuple`` of its parameters, so the compiled
engine takes the very same object and picks its kernels by the object's type when it compiles
(``compiled/models.py``: the same four operations, one bomb at a time). Every trajectory is anchored
at its bomb's last event and evaluated only relative to it. Methods are vectorised over bombs
(positions and velocities of shape (n, 3), times (n,)); ``ids`` says which bombs they are, for models
with per-bomb parameters (drag: each bomb's ballistic coefficient).

- ``advance(p, v, dt, ids) -> (p, v)``: the state ``dt`` after the anchor state ``(p, v)``.
- ``contact_times(p1, v1, p2, v2, sigma, horizon, ids1, ids2) -> tau``: from the states of two bombs
  at one instant, the time until their surfaces (centre distance ``sigma``) first touch while
  approaching; ``inf`` if never, and any value beyond ``horizon`` (the earlier of their landings: the
  caller drops those) may be given as ``inf`` too, so a numeric model need not search past it.
- ``frame_line(p, v, t0, T, ids) -> (a, w)``: the bound on displacement the cells broad phase works
  with: a straight line ``a + w (t - t0)`` in the broad phase's frame of reference time ``T`` that the
  bomb anchored at ``(t0, p, v)`` follows (the parabola: exactly, in the frame falling with gravity; a
  model without such a frame gives the line of its envelope, and the cells need room for its spread).
- ``meets_again``: whether two bombs that just collided can touch again with no other event between
  (drag: yes, a light bomb slowed ahead of a heavy one; the parabola: no, they part in a straight line),
  so the engines search that pair too after its collision.
- ``resting_bounce(dist, sigma) -> bool``: whether a contact found at centre distance ``dist`` is a
  resting pair's re-contact, resolved elastically (drag: at the resting depth, docs/air.md; the
  parabola: never).
- ``counts() -> {name: int}``: the model's own counters for summary.json (drag: trajectories flown
  with drag and as exact parabolas); ``{}`` for the parabola.
- Reaching a surface: ``landing.first_contact(flight, ground, p, v, ids)``, one solver per pair of
  flight model and ground (see landing.py for why the pair, not either side, owns it).

Models: ``parabola.Parabola``, the exact vacuum flight of the paper's eq. 2; ``drag.Drag``, flight in air
(integrated with error control; compiled as ``compiled/drag.py``).
"""
from __future__ import annotations

from typing import Protocol

import numpy as np


class FlightModel(Protocol):
    def advance(self, p: np.ndarray, v: np.ndarray, dt, ids) -> tuple[np.ndarray, np.ndarray]: ...

    def contact_times(self, p1: np.ndarray, v1: np.ndarray, p2: np.ndarray, v2: np.ndarray, sigma: np.ndarray,
                      horizon: np.ndarray, ids1, ids2) -> np.ndarray: ...

    def frame_line(self, p: np.ndarray, v: np.ndarray, t0, T: float, ids) -> tuple[np.ndarray, np.ndarray]: ...
