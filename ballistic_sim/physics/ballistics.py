"""Exact parabolic flight under uniform gravity (no drag), as in the paper's eq. 2.

Every trajectory is anchored at its last event (time ``t0``, position ``p0``, velocity ``v0``) and is
only ever evaluated at ``dt = t - t0`` measured from that anchor, so precision does not decay with the
absolute time of the eruption.
"""
from __future__ import annotations

import numpy as np


def advance(p0: np.ndarray, v0: np.ndarray, dt, gravity: float) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity ``dt`` after the anchor (arrays of shape (..., 3), ``dt`` broadcastable)."""
    dt = np.asarray(dt, dtype=float)
    p = p0 + v0 * dt[..., None]
    p[..., 2] -= 0.5 * gravity * dt * dt
    v = v0.copy()
    v[..., 2] -= gravity * dt
    return p, v


def time_to_ground(z, vz, ground_z: float, gravity: float):
    """Time after the anchor at which the centre reaches ``z = ground_z`` on the way down.

    Solves ``z + vz*t - g*t**2/2 = ground_z`` for the non-negative root without cancellation:
    rising particles use ``(vz + s)/g``, falling ones the equivalent ``2h/(s - vz)``, with
    ``s = sqrt(vz**2 + 2 g h)``. A particle at the ground (h = 0) that is not rising lands at once.
    """
    z = np.asarray(z, dtype=float)
    vz = np.asarray(vz, dtype=float)
    h = np.maximum(z - ground_z, 0.0)  # rounding can put a collision a hair below the ground
    s = np.sqrt(vz * vz + 2.0 * gravity * h)
    with np.errstate(divide="ignore", invalid="ignore"):
        falling = np.where(s - vz > 0.0, 2.0 * h / (s - vz), 0.0)
    return np.where(vz > 0.0, (vz + s) / gravity, falling)
