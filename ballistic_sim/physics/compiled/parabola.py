"""Compiled kernels of the parabola flight model (``physics/flight/parabola.py``), one bomb at a time.

The interface is ``models.py``'s: a state is ``(x, y, z, vx, vy, vz)``, ``flight`` the ``Parabola``
object itself, ``i``/``j`` the bombs' ids and ``ei``/``ej`` the times of two states since their anchors
(unused: the parabola has no per-bomb parameter, and its contact follows from the states alone). Each
function rounds as its numpy counterpart (see kernels.py).
"""
from __future__ import annotations

import math

from numba import njit

from ..collide import CONTACT_TOLERANCE
from .kernels import INLINE, dot3, maximum0

NEG_TOL2 = -2.0 * CONTACT_TOLERANCE  # as numpy evaluates `-2.0 * CONTACT_TOLERANCE * s2`, left first


@njit(**INLINE)
def advance(flight, i, s, dt):
    """``parabola.advance`` for one bomb."""
    x, y, z, vx, vy, vz = s
    g = flight.gravity
    return x + vx * dt, y + vy * dt, (z + vz * dt) - 0.5 * g * dt * dt, vx, vy, vz - g * dt


@njit(**INLINE)
def time_to_ground(z, vz, ground_z, g):
    """``parabola.time_to_ground`` for one bomb (same branches, same rounding)."""
    h = maximum0(z - ground_z)
    s = math.sqrt(vz * vz + 2.0 * g * h)
    if vz > 0.0:
        return (vz + s) / g
    return 2.0 * h / (s - vz) if s - vz > 0.0 else 0.0


@njit(**INLINE)
def landing_on_plane(flight, ground, i, s):
    """``parabola.landing_on_plane``: the parabola's first contact with a ``FlatGround``, ``(tau, 0)``."""
    return time_to_ground(s[2], s[5], ground.z, flight.gravity), 0


@njit(**INLINE)
def contact_quadratic(si, sj, sigma):
    """``(B, C, discriminant, sigma^2)`` of the pair's contact equation ``|dr + dv tau|^2 = sigma^2`` in
    ``Parabola.contact_times``'s rounding order (B = dr.dv, C = |dr|^2 - sigma^2, Lagrange's identity)."""
    drx, dry, drz = si[0] - sj[0], si[1] - sj[1], si[2] - sj[2]
    dvx, dvy, dvz = si[3] - sj[3], si[4] - sj[4], si[5] - sj[5]
    b = dot3(drx, dry, drz, dvx, dvy, dvz)
    s2 = sigma * sigma
    c = dot3(drx, dry, drz, drx, dry, drz) - s2
    cx = dry * dvz - drz * dvy
    cy = drz * dvx - drx * dvz
    cz = drx * dvy - dry * dvx
    disc = dot3(dvx, dvy, dvz, dvx, dvy, dvz) * s2 - dot3(cx, cy, cz, cx, cy, cz)
    return b, c, disc, s2


@njit(**INLINE)
def contact_time(flight, i, si, ei, j, sj, ej, sigma, horizon):
    """``Parabola.contact_times`` for one pair: inf if the pair never starts a contact (no horizon needed)."""
    b, c, disc, s2 = contact_quadratic(si, sj, sigma)
    if b < 0.0 and disc >= 0.0 and c >= NEG_TOL2 * s2:
        return maximum0(c / (-b + math.sqrt(disc)))
    return math.inf


@njit(**INLINE)
def contact_possible(flight, i, si, ei, j, sj, ej, sigma, horizon):
    """Whether ``contact_time`` returns a root (not inf) for this pair, but without its square root and
    division: its three conditions, branch-free (so that loops over pairs vectorise); whether the root
    comes in time is the caller's test."""
    b, c, disc, s2 = contact_quadratic(si, sj, sigma)
    return (b < 0.0) & (disc >= 0.0) & (c >= NEG_TOL2 * s2)


@njit(**INLINE)
def meets_again(flight):
    """A pair that just collided parts in a straight line (``Parabola.meets_again``)."""
    return False


@njit(**INLINE)
def resting_bounce(flight, dist, sigma):
    """No pair rests in vacuum (``Parabola.resting_bounce``)."""
    return False


@njit(**INLINE)
def frame_line(flight, i, t0, s, T):
    """``Parabola.frame_line`` for one bomb: ``(a, w)``, its straight line in the free-fall frame."""
    x, y, z, vx, vy, vz = s
    g = flight.gravity
    d = t0 - T
    return (x, y, z + 0.5 * g * d * d), (vx, vy, vz + g * d)


@njit(**INLINE)
def line_ends(flight, i, s):
    """The free-fall line is the trajectory itself: it never ends."""
    return math.inf


@njit(**INLINE)
def reline(flight, i, s, e):
    """Nothing to do: the line is exact."""
