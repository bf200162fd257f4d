"""Exact parabolic flight under uniform gravity (no drag), as in the paper's eq. 2, and its contacts.

Every trajectory is anchored at its last event (time ``t0``, position ``p0``, velocity ``v0``) and is
only ever evaluated at ``dt = t - t0`` measured from that anchor, so precision does not decay with the
absolute time of the eruption.

Under one uniform gravity field the difference of two parabolas is linear in time (eq. 3), so the
contact time of a pair is the earliest root of ``|dr + dv*tau|^2 = sigma^2`` with ``dr``, ``dv`` the
relative position and velocity at the current time (never eq. 4's absolute-time form, which loses all
precision at late times). For the same reason every trajectory is a straight line in the frame that
falls freely with gravity: the cells broad phase works in that frame (``frame_line``).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..collide import CONTACT_TOLERANCE, dot3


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


def contact_times(dr: np.ndarray, dv: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """Time until each pair's surfaces first touch while approaching, ``inf`` if never, for pairs in
    straight-line relative motion.

    ``dr``, ``dv``: (n, 3) relative position and velocity now; ``sigma``: (n,) sum of radii.

    The discriminant is written with Lagrange's identity, ``A*sigma^2 - |dr x dv|^2``, which compares
    the impact parameter with ``sigma`` directly instead of subtracting two large nearly equal numbers,
    so grazing pairs are decided consistently and never give a NaN. The root ``C / (-B + sqrt(disc))``
    is the smaller root in cancellation-free form (B < 0 for an approaching pair).
    """
    tau = np.full(len(sigma), np.inf)
    b = dot3(dr, dv)
    near = np.flatnonzero(b < 0.0)  # only approaching pairs can start a contact
    if len(near) == 0:
        return tau
    dr, dv, s2, b = dr[near], dv[near], sigma[near] ** 2, b[near]
    c = dot3(dr, dr) - s2
    cross = np.cross(dr, dv)
    disc = dot3(dv, dv) * s2 - dot3(cross, cross)
    # deeper overlaps than the tolerance are pass-through pairs (overlap policy): |dr| < sigma*(1 - tol)
    hit = (disc >= 0.0) & (c >= -2.0 * CONTACT_TOLERANCE * s2)
    root = c[hit] / (-b[hit] + np.sqrt(disc[hit]))
    tau[near[hit]] = np.maximum(root, 0.0)  # a rounding-deep contact that is still approaching: now
    return tau


class Parabola(NamedTuple):
    """The exact vacuum flight model (see ``flight`` for the interface)."""

    gravity: float
    meets_again = False  # a pair that just collided parts in a straight line: it never meets again

    def advance(self, p, v, dt, ids):
        return advance(p, v, dt, self.gravity)

    def counts(self):
        return {}  # one way of flying: nothing to count

    def contact_times(self, p1, v1, p2, v2, sigma, horizon, ids1, ids2):
        return contact_times(p1 - p2, v1 - v2, sigma)  # the closed form needs no horizon

    def resting_bounce(self, dist, sigma):
        return False  # every contact is found at sigma: no pair rests in vacuum

    def frame_line(self, p, v, t0, T, ids):
        """In the frame falling freely from reference time ``T`` (``z' = z + g/2 (t - T)^2``) the
        parabola anchored at ``(t0, p, v)`` is exactly ``a + w (t - t0)``, with ``a = p + (0, 0, g d^2/2)``
        and ``w = v + (0, 0, g d)``, ``d = t0 - T``."""
        d = np.asarray(t0, dtype=float) - T
        a, w = np.array(p, dtype=float), np.array(v, dtype=float)
        a[..., 2] += 0.5 * self.gravity * d * d
        w[..., 2] += self.gravity * d
        return a, w


def landing_on_plane(flight: Parabola, ground, p, v, ids):
    """First contact of parabolas with a flat ground (``landing``'s solver for this pair): (tau, where 0)."""
    tau = time_to_ground(p[..., 2], v[..., 2], ground.z, flight.gravity)
    return tau, np.zeros(np.shape(tau), dtype=np.int64)
