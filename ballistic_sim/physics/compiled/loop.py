"""The compiled event loop: pop, validate, dispatch to the handlers, until the queue is empty.

Semantics are the reference engine's (engine.py), line by line: versions invalidate outdated events
(the very rule of ``physics/versions.py``, compiled), ties go bursts < deposits < collisions < ids, a
grazing contact that rounding put on the separating side is a no-op (not counted), the collapse guard,
the watchdog. Only the cell broad phase adds anything, and nothing it adds can reach the outputs:

- crossing events (kind -1, so at one instant they come before every physical event: a contact found
  at a crossing at time t is never behind an event already processed), validated by CVER;
- a rebuild of the grid with a new frame reference time T when the popped event is more than
  THETA after T (the frame velocity of a bomb anchored at t0 is its velocity plus g (t0 - T), so an
  old frame makes ever faster lines and ever more crossings); the popped event is pushed back so
  that the contacts found by the rebuild enter the queue before it;
- a pair may be found twice with unchanged anchors (cells can become adjacent again): both finds
  give the identical row; after a real contact the copy is outdated by the versions, and after a
  no-op the identical copy (popped right after it) is dropped (DUPLICATES).

``run`` is the engine's only compiled entry point (one cached function to load in a new process).
"""
from __future__ import annotations

import types

import numpy as np
from numba import njit

from ..versions import outdated
from .broadphase import rebuild
from .cells import too_coarse
from .handlers import on_burst, on_collision, on_crossing, on_deposit, resolve
from .kernels import FLAT, INLINE
from .layout import (ADAPT, AIRBORNE, BURST, CELLS, COLLISION, COLLISIONS_ON, CROSSING, CROSSINGS, CVER, DEPOSIT,
                     DUPLICATES, F_COLUMNS, FRAME_T, HORIZON, MAX_EVENTS, N_AIR, N_LOG, N_ROWS, OFF_GRID, PROCESSED, PURGED, STALE, STALE_CROSSINGS,
                     STATUS, THETA, VER)
from .prefetch import prefetch_row
from .queue import COUNT, FREE, HEADER, NEAR, OVER, gather, pop, push, spread

OK, STORM, OVERFLOW, ROOM, GROW, PAUSE, RANGE = 0, 1, 2, 3, 4, 5, 6
outdated_compiled = njit(**INLINE)(outdated)


@njit(**INLINE)
def stale(I, kind, a, b, va, vb):
    """Whether a queued event is outdated: a crossing by its bomb's crossing version (or its landing),
    every other kind by the engines' shared rule."""
    if kind == CROSSING:
        return I[a, CVER] != va or I[a, STATUS] != AIRBORNE
    return outdated_compiled(kind, a, b, va, vb, I[:, VER])


@njit(**INLINE)
def prefetch_bomb(S, i):
    """The lines of bomb i's rows: its I row (one line) and its F row (both lines)."""
    prefetch_row(S.I, i, 0)
    prefetch_row(S.F, i, 0)
    prefetch_row(S.F, i, F_COLUMNS - 1)


@njit(**INLINE)
def prefetch_next(S):
    """Start the misses of the next event's particle rows while this one is handled: the next row (the
    queue's root; queue.pop prefetched it one pop ago, as the earliest child of the root then) names
    them. Only a hint: a push before it changes nothing but what was fetched."""
    h, qsize = S.h, S.qsize
    if qsize[NEAR] == 0:
        return
    s = np.int64(S.hk[0, 1])
    kind = h[s, 1]
    if kind == CROSSING or kind == COLLISION:
        prefetch_bomb(S, np.int64(h[s, 2]))
    if kind == COLLISION:
        prefetch_bomb(S, np.int64(h[s, 3]))


@njit(**FLAT)
def purge(S):
    """Drop the queued rows that the versions have already outdated (they would only be popped and
    skipped), counting them as the loop counts such pops, and put the rest back (queue.spread). The
    queue's order is total over distinct rows (ties read all eight fields), so any queue of the same rows
    pops them in the same sequence: purging changes no event, only memory and the cost of each pop."""
    h, hk, qsize, cnt = S.h, S.hk, S.qsize, S.cnt
    n, m = gather(h, hk, qsize), 0  # every key in hk[:n]
    for k in range(n):
        s = np.int64(hk[k, 1])
        kind = int(h[s, 1])
        if stale(S.I, kind, int(h[s, 2]), int(h[s, 3]), int(h[s, 4]), int(h[s, 5])):
            cnt[STALE_CROSSINGS if kind == CROSSING else STALE] += 1
            qsize[HEADER + qsize[FREE]] = s
            qsize[FREE] += 1
        else:
            hk[m, 0], hk[m, 1] = hk[k, 0], hk[k, 1]
            m += 1
    qsize[COUNT] = m
    spread(h, hk, qsize)
    cnt[PURGED] += n - m


@njit(**FLAT, nogil=True)  # the stream computes the next segment on a thread (physics/replay.py)
def run(S):
    """Process events until the queue is empty. Returns ``(status, t_storm)``; ROOM: the log or the
    collision rows are full, GROW: the heap is still over half full after a purge at 3/4, PAUSE: the next
    row is after ``pf[HORIZON]`` (nothing of the next event done yet in each case): the caller enlarges
    them, or takes the outputs so far, and calls again; the loop resumes where it stopped (its whole
    state is in the bundle; a row popped and pushed back pops again, the queue's order being total).

    ``S.rows``/``S.pairs``: collision rows (layout's R_ columns; i < j); the log holds every processed
    event in order: its kind and burst index / particle id / collision row; their fill counts are
    ``cnt[N_ROWS]``, ``cnt[N_LOG]``. ``S.dup``: the last no-op contact (t, a, b, va, vb, t_ref, tau):
    an identical row right after it is its duplicate.
    """
    I, cnt, pf, pi, dup, qsize = S.I, S.cnt, S.pf, S.pi, S.dup, S.qsize
    cells = pi[COLLISIONS_ON] and pi[CELLS]
    while qsize[COUNT] > 0:
        if qsize[OVER]:  # a push found the heap full: the engine runs again with a larger one
            return OVERFLOW, 0.0
        if cnt[OFF_GRID]:  # a bomb beyond the cells' coordinates: the engine runs again with all pairs
            return RANGE, 0.0
        if 4 * qsize[COUNT] > 3 * S.h.shape[0]:  # drop the outdated rows first; grow only if still over half full
            purge(S)
            if 2 * qsize[COUNT] > S.h.shape[0]:
                return GROW, 0.0
        if cnt[N_LOG] == S.log_kind.shape[0] or cnt[N_ROWS] == S.rows.shape[0]:
            return ROOM, 0.0
        t, kind, a, b, va, vb, t_ref, tau = pop(S.h, S.hk, qsize)
        prefetch_next(S)
        if t > pf[HORIZON]:
            push(S.h, S.hk, qsize, t, kind, a, b, va, vb, t_ref, tau)
            return PAUSE, 0.0
        if stale(I, kind, a, b, va, vb):
            cnt[STALE_CROSSINGS if kind == CROSSING else STALE] += 1
            continue
        if (kind == COLLISION and t == dup[0] and a == dup[1] and b == dup[2] and va == dup[3] and vb == dup[4]
                and t_ref == dup[5] and tau == dup[6]):
            cnt[DUPLICATES] += 1
            continue
        if cells and (t - pf[FRAME_T] > pf[THETA] or (pi[ADAPT] and too_coarse(cnt, pf))):
            if cnt[N_AIR] == 0:
                pf[FRAME_T] = t
            else:
                rebuild(S, t)
                push(S.h, S.hk, qsize, t, kind, a, b, va, vb, t_ref, tau)
                continue
        if kind == CROSSING:
            cnt[CROSSINGS] += 1
            on_crossing(S, a, b, t)
            continue
        cnt[PROCESSED] += 1
        if cnt[PROCESSED] > pi[MAX_EVENTS]:
            return STORM, t
        if kind == BURST:
            on_burst(S, a, t)
            ref = a
        elif kind == DEPOSIT:
            on_deposit(S, a, vb, t_ref, tau)
            ref = a
        else:
            r = cnt[N_ROWS]
            if not resolve(S, a, b, t_ref, tau, r):
                cnt[PROCESSED] -= 1
                dup[0], dup[1], dup[2], dup[3], dup[4], dup[5], dup[6] = t, a, b, va, vb, t_ref, tau
                continue
            on_collision(S, a, b, r)
            S.pairs[r, 0], S.pairs[r, 1] = a, b
            ref = r
            cnt[N_ROWS] = r + 1
        n_log = cnt[N_LOG]
        S.log_kind[n_log], S.log_ref[n_log] = kind, ref
        cnt[N_LOG] = n_log + 1
    return OK, 0.0


def _twin(dispatcher, name: str):
    """The same function compiled under another name, so that it keeps its own cache files: numba
    stores every specialisation of a function in one index, and reading it unpickles the types of all
    of them, so the drag loop in ``run``'s index would import the air code at every vacuum start."""
    f = dispatcher.py_func
    twin = types.FunctionType(f.__code__, f.__globals__, name, f.__defaults__, f.__closure__)
    twin.__qualname__ = twin.__name__ = name
    twin.__doc__ = f.__doc__
    return njit(**FLAT, nogil=True)(twin)  # as run


run_air = _twin(run, "run_air")  # ``run`` for the drag flights (compiled/drag.py)
