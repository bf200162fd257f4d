"""Cell lists in the flight model's straight-line frame, for the local broad phase.

The flight model gives every trajectory as a straight line in one common frame (``models.frame_line``:
the cells' bound on displacement). For the parabola that frame falls freely with gravity
(``z' = z + g/2 (t - T)^2`` for a reference time ``T``) and the line is exact, so event-driven cell lists
work as in hard-sphere MD. At equal times the frame differs from the ground's by one common shift, so
distances (and contacts) are the same in both. The grid itself moves through that frame at a constant
velocity U (``grid_line``), by default the airborne bombs' mean frame velocity, set at each rebuild
(``set_grid_velocity``): a plume rising at ~40 m/s as a whole then crosses cells only by its spread
about U (issue 18: 2.2 M against 1.4 M crossings on the dense 2e4 scene); any U gives the same contacts. (A model whose trajectories only stay near such a line,
drag's envelope, needs the cells enlarged by its spread and the frame rebuilt before it grows too
large: the cell size bounds and the rebuild interval, set in engine.py.)

The domain is unbounded: integer cell coordinates are hashed into a fixed power-of-two table of
doubly-linked bucket lists (``head``, and the NXT/PRV/SLOT columns); distinct cells that share a bucket
are told apart by each particle's booked cell (CX, CY, CZ). A contact needs centre distances
<= R1 + R2 <= the largest diameter D, so with cell sizes >= D (times a margin against rounding in the
crossing times) every contact partner is within the 27 neighbouring cells at the time of contact.

Size classes (issue 18): a polydisperse plume's cells need only cover the contacts of its small bombs,
if the few large ones (diameter over ``engine.SPLIT`` of the largest) are booked in cells twice the size
(2 x 2 x 2 small ones, in a second table after the first in ``head``). A small bomb's large cell is its
small cell halved (``x >> 1``), so its adjacency to a large bomb changes only at its own crossings or at
the large bomb's: a small bomb gathers its 27 small cells and, in the large table, the 27 large cells
around its large cell (at a crossing, the new layer of each that changed); a large bomb gathers its 27
large cells and the 6 x 6 x 6 small cells they hold. The small cells then only need to be as large as
the largest small diameter (and half the largest). The classes are on only while the cells are below the
largest diameter and (adaptive cells) the pair tests outweigh the crossings (``set_classes``, at each
rebuild): where they do not, a large bomb's block costs more than the small cells save.

The cell a particle is booked in changes only at its crossing events (and when it is re-anchored or
the grid is rebuilt), never by recomputing it from a position: the bookkeeping stays consistent with the
crossing times whatever their rounding. Cell sizes adapt at each rebuild (``adapt_cells``).

Under drag a bomb only stays near its line: within the flight model's *skin* until ``line_ends``
(``compiled/drag.py``: the bound on its deviation from the parabola through its line state), so the
cells are at least D + 2 skin (engine.py) and an envelope event (``schedule_reline``, a crossing-kind
event with code RELINE) restarts its line from where it truly is before the bound runs out; a bomb
that it moves into another cell is then tested against its new neighbours (handlers.on_reline).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .kernels import FLAT, HOT, INLINE
from .layout import (ADAPT, ADAPT_K, AXIS_CROSSINGS, CELL_MAX, CELL_MIN, CELL_RANGE, CELL_X, CELL_Y, CELL_Z, CROSSING, CROSSINGS, CVER, CX, DONE,
                     EMPTY, FOLLOW, FRAME_T, FRAME_U, LARGE_BASE, LARGE_ON, MARK_AXIS, MARK_CROSSINGS, MARK_TESTS, MASK, MASK_LARGE, N_AIR,
                     NXT, OFF_GRID, ONE_CLASS, PAIR_TESTS, PRV, R_SPLIT, RAD, RELINE, SLOT, SPLIT_AT, T0, THETA, THETA_K, TLAND)
from .models import frame_line, line_ends
from .prefetch import prefetch, prefetch_row
from .queue import push
from .state import anchor

_MIX = (np.uint64(0x9E3779B97F4A7C15), np.uint64(0xC2B2AE3D27D4EB4F), np.uint64(0x165667B19E3779F9))


@njit(**INLINE)
def bucket(cx, cy, cz, mask):
    h = np.uint64(cx) * _MIX[0] ^ np.uint64(cy) * _MIX[1] ^ np.uint64(cz) * _MIX[2]
    h ^= h >> np.uint64(29)
    return np.int64(h & np.uint64(mask))


@njit(**INLINE)
def grid_line(S, i):
    """i's line ``a + w (t - t0)`` in the grid's frame: the flight model's frame line seen from a grid
    that moves through that frame at the constant velocity ``pf[FRAME_U:+3]`` from the frame's
    reference time (a Galilean boost: straight lines stay straight, and distances at one instant are
    unchanged, so any velocity gives the same contacts; the bulk velocity of the plume gives the
    fewest crossings, see set_grid_velocity)."""
    F, pf = S.F, S.pf
    a, w = frame_line(S.flight, i, F[i, T0], anchor(F, i), pf[FRAME_T])
    d = F[i, T0] - pf[FRAME_T]
    u0, u1, u2 = pf[FRAME_U], pf[FRAME_U + 1], pf[FRAME_U + 2]
    return (a[0] - u0 * d, a[1] - u1 * d, a[2] - u2 * d), (w[0] - u0, w[1] - u1, w[2] - u2)


@njit(**FLAT)
def set_grid_velocity(S):
    """The grid's velocity for a new frame: the mean frame velocity of the airborne bombs. A plume
    that rises as a whole then crosses cells only by its spread about that velocity."""
    F, air, pf = S.F, S.air, S.pf
    n = S.cnt[N_AIR]
    if not S.pi[FOLLOW] or n == 0:
        return
    s0 = s1 = s2 = 0.0
    for k in range(n):
        i = air[k]
        _, w = frame_line(S.flight, i, F[i, T0], anchor(F, i), pf[FRAME_T])
        s0 += w[0]
        s1 += w[1]
        s2 += w[2]
    pf[FRAME_U], pf[FRAME_U + 1], pf[FRAME_U + 2] = s0 / n, s1 / n, s2 / n


@njit(**INLINE)
def large(S, i):
    """Whether i is booked in the large cells (its size class)."""
    return S.F[i, RAD] > S.pf[R_SPLIT]


@njit(**INLINE)
def cell_size(S, i, axis):
    """The size along ``axis`` of the cells of i's class: a large cell is 2 x 2 x 2 small ones."""
    return 2.0 * S.pf[CELL_X + axis] if large(S, i) else S.pf[CELL_X + axis]


@njit(**FLAT)
def place(S, i, t):
    """Find the cell (of its class) that holds particle i's frame position at time t."""
    F = S.F
    a, w = grid_line(S, i)
    for axis in range(3):
        c = math.floor((a[axis] + w[axis] * (t - F[i, T0])) / cell_size(S, i, axis))
        if not abs(c) < CELL_RANGE:  # beyond what I's int32 columns hold (or not finite): the loop stops
            S.cnt[OFF_GRID] += 1
            c = 0.0
        S.I[i, CX + axis] = np.int64(c)


@njit(**FLAT)
def link(i, I, head, mask, base):
    s = base + bucket(I[i, CX], I[i, CX + 1], I[i, CX + 2], mask)
    I[i, SLOT] = s
    first = head[s]
    I[i, NXT], I[i, PRV] = first, EMPTY
    if first != EMPTY:
        I[first, PRV] = i
    head[s] = i


@njit(**INLINE)
def table(S, i):
    """(mask, base) of the bucket table of i's class: ``head`` holds the small cells' table, then the
    large cells' from LARGE_BASE (one array, so the state bundle that every call passes does not grow)."""
    return (S.pi[MASK_LARGE], S.pi[LARGE_BASE]) if large(S, i) else (S.pi[MASK], 0)


@njit(**HOT)
def book(S, i):
    """Link i into the bucket list of its cell, in its class's table."""
    mask, base = table(S, i)
    link(i, S.I, S.head, mask, base)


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


# The crossing's steps (next_crossing, schedule_crossing, cross) are HOT, not left to LLVM's inliner:
# measured, issue 18: dense 2e5 0.83-1.00x run by run (benchmarks/results/rows_space_order.txt)
@njit(**HOT)
def next_crossing(S, i, now):
    """(time, axis, direction) of particle i's next cell-face crossing; time inf if it never crosses."""
    F, I = S.F, S.I
    best, best_axis, best_dir = math.inf, 0, 0
    a, w = grid_line(S, i)
    for axis in range(3):
        size = cell_size(S, i, axis)
        if w[axis] > 0.0:
            dt, direction = ((I[i, CX + axis] + 1) * size - a[axis]) / w[axis], 1
        elif w[axis] < 0.0:
            dt, direction = (I[i, CX + axis] * size - a[axis]) / w[axis], -1
        else:
            continue
        t = F[i, T0] + dt
        if t < best:
            best, best_axis, best_dir = t, axis, direction
    if best < now:  # rounding put the face a hair behind the particle: cross now
        best = now
    return best, best_axis, best_dir


@njit(**HOT)
def schedule_crossing(S, i, now):
    t, axis, direction = next_crossing(S, i, now)
    if t < S.F[i, TLAND]:
        push(S.h, S.hk, S.qsize, t, CROSSING, i, 2 * axis + (1 if direction > 0 else 0), S.I[i, CVER], 0, t, 0.0)


@njit(**FLAT)
def schedule_reline(S, i):
    """The envelope event of i's current line (a crossing-kind event, so its CVER outdates it with the
    line): when the flight model stops vouching that i stays within its skin of the line. Never for
    an exact line (line_ends is inf)."""
    F = S.F
    t = F[i, T0] + line_ends(S.flight, i, anchor(F, i))
    if t < F[i, TLAND]:
        push(S.h, S.hk, S.qsize, t, CROSSING, i, RELINE, S.I[i, CVER], 0, t, 0.0)


@njit(**FLAT)
def grid_enter(S, i, now):
    """Book i (just anchored or relined at ``now``) in its cell and schedule its first crossing and the
    end of its line."""
    place(S, i, now)
    book(S, i)
    schedule_crossing(S, i, now)
    schedule_reline(S, i)


@njit(**FLAT)
def grid_leave(S, i):
    unlink(i, S.I, S.head)
    S.I[i, CVER] += 1  # outdates i's pending crossing


# Chain levels whose rows are prefetched before a gather walks its cells' chains (issue 18: at 2e5 each
# link is a cache miss, and the walk of one chain is a chain of dependent misses; prefetching level by
# level, across all the block's cells at once, makes each level's misses independent of each other).
# Only for tables of CHAIN_FROM buckets or more (over ~1e5 bombs: rows beyond the L3): below, the rows
# are cached and the re-walks only cost (measured: 2e3 and dense 2e4 faster without them, 2e5 5 % slower).
CHAIN_PREFETCH = 2
CHAIN_FROM = 1 << 18


@njit(**INLINE)
def prefetch_heads(lo0, hi0, lo1, hi1, lo2, hi2, head, mask, base):
    """The bucket heads of every cell of a block (independent loads: all in flight at once)."""
    for x in range(lo0, hi0 + 1):
        for y in range(lo1, hi1 + 1):
            for z in range(lo2, hi2 + 1):
                prefetch(head, base + bucket(x, y, z, mask))


@njit(**INLINE)
def _prefetch_chains(lo0, hi0, lo1, hi1, lo2, hi2, I, head, mask, base):
    """Start the misses of a gather's walk early: the bucket heads of every cell of the block, then, one
    level at a time, the I rows of the first CHAIN_PREFETCH links of every chain (each pass re-walks
    the levels the previous passes brought in). Reads nothing it writes; the walk itself is unchanged."""
    prefetch_heads(lo0, hi0, lo1, hi1, lo2, hi2, head, mask, base)
    for level in range(CHAIN_PREFETCH):
        for x in range(lo0, hi0 + 1):
            for y in range(lo1, hi1 + 1):
                for z in range(lo2, hi2 + 1):
                    p = head[base + bucket(x, y, z, mask)]
                    for _ in range(level):
                        if p == EMPTY:
                            break
                        p = I[p, NXT]
                    if p != EMPTY:
                        prefetch_row(I, p, 0)  # its row: one line (layout.I_COLUMNS)


@njit(**INLINE)
def layer(x, y, z, axis, direction):
    """The block of the 9 cells that become adjacent when a bomb enters cell (x, y, z) moving one cell
    along ``axis`` in ``direction``: its far face's layer of the 27."""
    lo0, hi0, lo1, hi1, lo2, hi2 = x - 1, x + 1, y - 1, y + 1, z - 1, z + 1
    if axis == 0:
        lo0 = hi0 = x + direction
    elif axis == 1:
        lo1 = hi1 = y + direction
    else:
        lo2 = hi2 = z + direction
    return lo0, hi0, lo1, hi1, lo2, hi2


@njit(**HOT)
def cross(S, i, axis, direction):
    """Move i's booking one cell along ``axis`` (its crossing event)."""
    S.cnt[AXIS_CROSSINGS + axis] += 1
    x, y, z = S.I[i, CX], S.I[i, CX + 1], S.I[i, CX + 2]
    if axis == 0:
        x += direction
    elif axis == 1:
        y += direction
    else:
        z += direction
    mask, base = table(S, i)  # the new cell's head (link reads it) and, small, the new layer's come in meanwhile
    prefetch(S.head, base + bucket(x, y, z, mask))
    if not large(S, i):
        lo0, hi0, lo1, hi1, lo2, hi2 = layer(x, y, z, axis, direction)
        prefetch_heads(lo0, hi0, lo1, hi1, lo2, hi2, S.head, S.pi[MASK], 0)
    unlink(i, S.I, S.head)
    S.I[i, CX + axis] += direction
    book(S, i)


# Size classes pay where the pair tests dominate (measured, issue 18: dense 2e5 0.80x, dense 2e4 0.85x,
# with 27 and 14 pair tests per crossing) and cost where they do not (2e4, 3 a crossing: 1.13x), so with
# adaptive cells they come on above CLASSES_ON pair tests per crossing since the last rebuild and go
# off below CLASSES_OFF (they halve the pair tests themselves: dense 2e4 7 a crossing with them).
CLASSES_ON, CLASSES_OFF = 8.0, 4.0


@njit(**FLAT)
def set_classes(S, tests_per_crossing):
    """Size classes on while the cells are smaller than every contact needs (the scene has large bombs
    and the cells are below ONE_CLASS) and, for adaptive cells, the pair tests outweigh the crossings;
    off otherwise (a large bomb's block of small cells would cost more than the small cells save)."""
    pf, pi = S.pf, S.pi
    on = pf[SPLIT_AT] < math.inf and min(pf[CELL_X], pf[CELL_Y], pf[CELL_Z]) < pf[ONE_CLASS]
    if on and pi[ADAPT]:
        on = tests_per_crossing > (CLASSES_OFF if pi[LARGE_ON] else CLASSES_ON)
    pf[R_SPLIT] = pf[SPLIT_AT] if on else math.inf
    pi[LARGE_ON] = on


@njit(**FLAT)
def rebook_all(S, now, tests_per_crossing):
    """New frame reference time T = now: book every airborne bomb again and schedule its crossing."""
    I, air = S.I, S.air
    n = S.cnt[N_AIR]
    S.pf[FRAME_T] = now
    set_grid_velocity(S)
    for k in range(n):
        S.head[I[air[k], SLOT]] = EMPTY  # either table: SLOT is the index in head
    set_classes(S, tests_per_crossing)
    for k in range(n):
        i = air[k]
        place(S, i, now)
        book(S, i)
        I[i, CVER] += 1
        schedule_crossing(S, i, now)
        schedule_reline(S, i)


@njit(**FLAT)
def gather_block(c, lo0, hi0, lo1, hi1, lo2, hi2, newer_only, F, I, head, cand, mask, base, n):
    """Append to ``cand[:n]`` the particles booked in the block of cells [lo, hi] (inclusive) of the
    table of ``head`` from ``base``, other than c and not DONE; ``newer_only``: only larger ids than c (each pair once
    when every particle gathers). Returns the new count. Each candidate's F row (what its pair test
    reads) is prefetched as it is found, so its misses overlap the rest of the walk."""
    if mask >= CHAIN_FROM - 1:
        _prefetch_chains(lo0, hi0, lo1, hi1, lo2, hi2, I, head, mask, base)
    for x in range(lo0, hi0 + 1):
        for y in range(lo1, hi1 + 1):
            for z in range(lo2, hi2 + 1):
                p = head[base + bucket(x, y, z, mask)]
                while p != EMPTY:
                    if (I[p, CX] == x and I[p, CX + 1] == y and I[p, CX + 2] == z and p != c and not I[p, DONE]
                            and (not newer_only or p > c)):
                        prefetch_row(F, p, T0)
                        prefetch_row(F, p, TLAND)
                        cand[n] = p
                        n += 1
                    p = I[p, NXT]
    return n


@njit(**HOT)
def gather_small(S, c, lo0, hi0, lo1, hi1, lo2, hi2, newer_only, n):
    """``gather_block`` over a block of the small cells' table."""
    return gather_block(c, lo0, hi0, lo1, hi1, lo2, hi2, newer_only, S.F, S.I, S.head, S.cand, S.pi[MASK], 0, n)


@njit(**HOT)
def gather_large(S, c, lo0, hi0, lo1, hi1, lo2, hi2, newer_only, n):
    """``gather_block`` over a block of the large cells' table."""
    return gather_block(c, lo0, hi0, lo1, hi1, lo2, hi2, newer_only, S.F, S.I, S.head, S.cand, S.pi[MASK_LARGE],
                        S.pi[LARGE_BASE], n)


@njit(**HOT)
def gather_for_large(S, c, lo0, hi0, lo1, hi1, lo2, hi2, newer_only):
    """A large bomb's candidates over a block of large cells: the large bombs booked there, and the small
    bombs of the small cells the block holds (2 x 2 x 2 each). Returns their count."""
    n = gather_large(S, c, lo0, hi0, lo1, hi1, lo2, hi2, newer_only, 0)
    return gather_small(S, c, 2 * lo0, 2 * hi0 + 1, 2 * lo1, 2 * hi1 + 1, 2 * lo2, 2 * hi2 + 1, newer_only, n)


@njit(**HOT)
def gather_neighbours(S, c, newer_only):
    """Into ``S.cand``: c's possible partners, the bombs in the cells adjacent to its own. A small bomb's
    are the small bombs of its 27 small cells and the large bombs of the 27 large cells around the
    large cell that holds its small one; a large bomb's, the large bombs of its 27 large cells and the
    small bombs of the 6 x 6 x 6 small cells they hold. Returns their count."""
    x, y, z = S.I[c, CX], S.I[c, CX + 1], S.I[c, CX + 2]
    if large(S, c):
        return gather_for_large(S, c, x - 1, x + 1, y - 1, y + 1, z - 1, z + 1, newer_only)
    n = gather_small(S, c, x - 1, x + 1, y - 1, y + 1, z - 1, z + 1, newer_only, 0)
    if S.pi[LARGE_ON]:
        x, y, z = x >> 1, y >> 1, z >> 1  # floor(x / 2): the large cell
        n = gather_large(S, c, x - 1, x + 1, y - 1, y + 1, z - 1, z + 1, newer_only, n)
    return n


@njit(**HOT)
def gather_new_layer(S, c, axis, direction):
    """Into ``S.cand``: the bombs that became adjacent to c when it crossed into its cell along
    ``axis`` (the far layer of its new block; for a small bomb whose large cell changed with it, the
    large bombs of that cell's far layer too). Returns their count."""
    x, y, z = S.I[c, CX], S.I[c, CX + 1], S.I[c, CX + 2]
    lo0, hi0, lo1, hi1, lo2, hi2 = layer(x, y, z, axis, direction)
    if large(S, c):
        return gather_for_large(S, c, lo0, hi0, lo1, hi1, lo2, hi2, False)
    n = gather_small(S, c, lo0, hi0, lo1, hi1, lo2, hi2, False, 0)
    now = S.I[c, CX + axis]
    if S.pi[LARGE_ON] and (now >> 1) != ((now - direction) >> 1):
        lo0, hi0, lo1, hi1, lo2, hi2 = layer(x >> 1, y >> 1, z >> 1, axis, direction)
        n = gather_large(S, c, lo0, hi0, lo1, hi1, lo2, hi2, False, n)
    return n


# Adaptive cells: per particle and second, crossings go as 1/s with the cell size s and pair tests about
# as s^P (P ~ 2-2.5: 27 cells of s^3, less the fixed share); with a crossing costing ~10 pair tests
# (measured: 0.7-2 us against 0.1-0.13 us on a 2-core Xeon), the cost a C + b T is least when
# a C = P b T, so each rebuild scales the cell volume by (K C / T)^(3 / (1 + P)), K = a / (P b) = 4,
# from the counts since the last rebuild. Its shape: for a given volume (so, given pair tests), the
# crossings sum_a u_a / s_a (u_a = C_a s_a, the axis's crossing rate times its size) are fewest for
# s_a proportional to u_a: tall cells for plumes that rise and fall fast and spread slowly. Each size
# moves by a factor within [1/2, 2] and stays in [CELL_MIN, CELL_MAX].
ADAPT_POWER = 1.0 / 3.5
K_PARABOLA, K_DRAG = 4.0, 1.0  # K (the run's is pf[ADAPT_K], engine.py): drag's pair test costs ~1 us (its filter)


@njit(**FLAT)
def adapt_cells(cnt, pf):
    crossings, tests = cnt[CROSSINGS] - cnt[MARK_CROSSINGS], cnt[PAIR_TESTS] - cnt[MARK_TESTS]
    if crossings == 0 and tests == 0:
        return
    step = (pf[ADAPT_K] * crossings / tests) ** ADAPT_POWER if tests > 0 else 2.0
    old0, old1, old2 = pf[CELL_X], pf[CELL_Y], pf[CELL_Z]
    # u_a, and the sizes s_a = lam u_a of the target volume; an axis that a bound (or the step limits)
    # clamps is fixed there and the others share the rest of the volume (at most 3 rounds)
    u0 = (cnt[AXIS_CROSSINGS] - cnt[MARK_AXIS] + 1.0) * old0  # + 1: an axis nobody crosses
    u1 = (cnt[AXIS_CROSSINGS + 1] - cnt[MARK_AXIS + 1] + 1.0) * old1
    u2 = (cnt[AXIS_CROSSINGS + 2] - cnt[MARK_AXIS + 2] + 1.0) * old2
    volume = step * step * step * old0 * old1 * old2
    fixed = 0  # bit per axis
    for _ in range(3):
        free_u, fixed_v, k = 1.0, 1.0, 0
        for axis, u in ((0, u0), (1, u1), (2, u2)):
            if fixed >> axis & 1:
                fixed_v *= pf[CELL_X + axis]
            else:
                free_u *= u
                k += 1
        if k == 0:
            break
        lam = (volume / (fixed_v * free_u)) ** (1.0 / k)
        clamped = False
        for axis, u, old in ((0, u0, old0), (1, u1, old1), (2, u2, old2)):
            if fixed >> axis & 1:
                continue
            lo, hi = max(pf[CELL_MIN], 0.5 * old), min(pf[CELL_MAX], 2.0 * old)
            size = lam * u
            if size <= lo or size >= hi:
                size = lo if size <= lo else hi
                fixed |= 1 << axis
                clamped = True
            pf[CELL_X + axis] = size
        if not clamped:
            break
    if pf[THETA_K] > 0.0:
        pf[THETA] = pf[THETA_K] * math.sqrt(pf[CELL_Z])


@njit(**FLAT)
def mark_counts(cnt):
    """Remember the counts at this rebuild, for the next ``adapt_cells``."""
    cnt[MARK_CROSSINGS], cnt[MARK_TESTS] = cnt[CROSSINGS], cnt[PAIR_TESTS]
    for axis in range(3):
        cnt[MARK_AXIS + axis] = cnt[AXIS_CROSSINGS + axis]


@njit(**FLAT)
def too_coarse(cnt, pf):
    """Adaptive cells: rebuild before THETA is up when the counts since the last rebuild would halve
    the cells (for the parabola: pair tests > 45 crossings, see K_PARABOLA) and already outweigh a rebuild (64 tests per
    airborne bomb): a dense burst is not left to crowd coarse cells until the next frame rebuild."""
    if max(pf[CELL_X], pf[CELL_Y], pf[CELL_Z]) <= pf[CELL_MIN]:
        return False
    tests = cnt[PAIR_TESTS] - cnt[MARK_TESTS]
    crossings = cnt[CROSSINGS] - cnt[MARK_CROSSINGS]
    return tests > 64 * cnt[N_AIR] and tests * 0.5 ** (1.0 / ADAPT_POWER) > pf[ADAPT_K] * crossings
