"""Cell lists in the frame that falls freely with gravity, for the local broad phase.

In that frame (``z' = z + g/2 (t - T)^2`` for a reference time ``T``) every ballistic trajectory is a
straight line, ``X'(t) = A + W (t - t0)`` from its anchor ``t0``, with ``A = p0 + (0, 0, g d^2/2)`` and
``W = v0 + (0, 0, g d)``, ``d = t0 - T``; so event-driven cell lists work as in hard-sphere MD. At equal
times both frames differ by one common shift, so distances (and contacts) are the same in both.

The domain is unbounded: integer cell coordinates are hashed into a fixed power-of-two table of
doubly-linked bucket lists (``head``, and the NXT/PRV/SLOT columns); distinct cells that share a bucket
are told apart by each particle's booked cell (CX, CY, CZ). A contact needs centre distances
<= R1 + R2 <= the largest diameter D, so with cell sizes >= D (times a margin against rounding in the
crossing times) every contact partner is within the 27 neighbouring cells at the time of contact.

The cell a particle is booked in changes only at its crossing events (and when it is re-anchored or
the grid is rebuilt), never by recomputing it from a position: the bookkeeping stays consistent with the
crossing times whatever their rounding.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .kernels import FLAT, INLINE
from .layout import CELL_X, CX, EMPTY, FRAME_T, G_, NXT, PRV, PX, SLOT, T0, VX

_MIX = (np.uint64(0x9E3779B97F4A7C15), np.uint64(0xC2B2AE3D27D4EB4F), np.uint64(0x165667B19E3779F9))


def table_size(n: int) -> int:
    """Power of two >= 2n buckets (load <= 1/2)."""
    return 1 << max(10, int(2 * max(n, 1) - 1).bit_length())


@njit(**INLINE)
def bucket(cx, cy, cz, mask):
    h = np.uint64(cx) * _MIX[0] ^ np.uint64(cy) * _MIX[1] ^ np.uint64(cz) * _MIX[2]
    h ^= h >> np.uint64(29)
    return np.int64(h & np.uint64(mask))


@njit(**FLAT)
def place(i, t, F, I, pf):
    """Book particle i in the cell that holds its free-fall position at time t."""
    d = F[i, T0] - pf[FRAME_T]
    for axis in range(3):
        a, w = F[i, PX + axis], F[i, VX + axis]
        if axis == 2:
            a, w = a + 0.5 * pf[G_] * d * d, w + pf[G_] * d
        I[i, CX + axis] = np.int64(math.floor((a + w * (t - F[i, T0])) / pf[CELL_X + axis]))


@njit(**FLAT)
def link(i, I, head, mask):
    s = bucket(I[i, CX], I[i, CX + 1], I[i, CX + 2], mask)
    I[i, SLOT] = s
    first = head[s]
    I[i, NXT], I[i, PRV] = first, EMPTY
    if first != EMPTY:
        I[first, PRV] = i
    head[s] = i


@njit(**FLAT)
def unlink(i, I, head):
    nxt, prv = I[i, NXT], I[i, PRV]
    if prv != EMPTY:
        I[prv, NXT] = nxt
    else:
        head[I[i, SLOT]] = nxt
    if nxt != EMPTY:
        I[nxt, PRV] = prv
    I[i, SLOT] = EMPTY


@njit(**FLAT)
def next_crossing(i, now, F, I, pf):
    """(time, axis, direction) of particle i's next cell-face crossing; time inf if it never crosses."""
    best, best_axis, best_dir = math.inf, 0, 0
    d = F[i, T0] - pf[FRAME_T]
    for axis in range(3):
        a, w = F[i, PX + axis], F[i, VX + axis]
        if axis == 2:
            a, w = a + 0.5 * pf[G_] * d * d, w + pf[G_] * d
        size = pf[CELL_X + axis]
        if w > 0.0:
            dt, direction = ((I[i, CX + axis] + 1) * size - a) / w, 1
        elif w < 0.0:
            dt, direction = (I[i, CX + axis] * size - a) / w, -1
        else:
            continue
        t = F[i, T0] + dt
        if t < best:
            best, best_axis, best_dir = t, axis, direction
    if best < now:  # rounding put the face a hair behind the particle: cross now
        best = now
    return best, best_axis, best_dir
