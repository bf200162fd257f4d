"""Which pairs are tested for contacts, and the test: all airborne pairs, or the cells' neighbours.

``"none"`` (all pairs) tests a changed particle against every airborne one with ``test_all``, a
vectorised loop over a column-wise copy of their anchors (``FA``, kept by the airborne list below);
``"cells"`` gathers the particles booked in a block of cells (cells.py) into ``cand`` and
``test_candidates`` computes their contact roots in one loop. Either way the root is the flight
model's (``models.contact_time``).

A pair's root is always computed at ``t_ref = max(t0_i, t0_j)``, the later anchor of the two: that is
the instant at which the reference engine tests it (at the event of the later particle), so any broad
phase that tests the pair, at whatever time, gets the very same root, bit for bit.
"""
from __future__ import annotations

import math

from numba import njit

from .cells import adapt_cells, gather_neighbours, gather_new_layer, mark_counts, rebook_all
from .kernels import FLAT, HOT
from .layout import (ADAPT, AIRPOS, CELLS, COLLISION, COLLISIONS_ON, CROSSINGS, DONE, F_FIELDS, HIT_T,
                     MARK_CROSSINGS, MARK_TESTS, N_AIR, PAIR_TESTS, PARTNER, RAD, REBUILDS, T0, TLAND, VER)
from .models import advance, contact_possible, contact_time
from .queue import push
from .state import anchor, mirrored_anchor


# -- the airborne list (and, all pairs, its column-wise mirror FA) ------------------------------------
@njit(**FLAT)
def mirrored(pi):
    """All-pairs broad phase: airborne anchors are mirrored column-wise in FA (see test_all)."""
    return pi[COLLISIONS_ON] != 0 and pi[CELLS] == 0


@njit(**FLAT)
def air_add(S, i):
    n = S.cnt[N_AIR]
    S.air[n] = i
    S.I[i, AIRPOS] = n
    S.cnt[N_AIR] = n + 1


@njit(**FLAT)
def air_remove(S, i):
    air, I, FA, cnt = S.air, S.I, S.FA, S.cnt
    last = air[cnt[N_AIR] - 1]
    k = I[i, AIRPOS]
    air[k] = last
    I[last, AIRPOS] = k
    if mirrored(S.pi):
        for c in range(F_FIELDS):
            FA[c, k] = FA[c, cnt[N_AIR] - 1]
    cnt[N_AIR] -= 1


@njit(**FLAT)
def air_sync(S, i):
    """Copy i's anchor into its column of the mirror, after it changed."""
    if mirrored(S.pi):
        k = S.I[i, AIRPOS]
        for c in range(F_FIELDS):
            S.FA[c, k] = S.F[i, c]


# -- pair tests -------------------------------------------------------------------------------------------
@njit(**HOT)
def test_candidates(S, c, n_cand, now):
    """Schedule c's next contact with each candidate if it comes before both landings (and not before
    ``now``: a root found late, at a crossing, that lies in the past was scheduled when it was found
    first). A pair still anchored at its own mutual contact is never re-tested (phantom repeat)."""
    F, I, flight, cand = S.F, S.I, S.flight, S.cand
    for k in range(n_cand):  # their rows are in flight since the gather found them (cells.gather_block)
        p = cand[k]
        if I[c, PARTNER] == p and I[p, PARTNER] == c:
            continue
        S.cnt[PAIR_TESTS] += 1
        t_ref = max(F[c, T0], F[p, T0])
        sc = anchor(F, c)
        if F[c, T0] < t_ref:  # the later-anchored one is at its anchor (advancing by 0 is the identity)
            sc = advance(flight, c, sc, t_ref - F[c, T0])
        sp = anchor(F, p)
        if F[p, T0] < t_ref:
            sp = advance(flight, p, sp, t_ref - F[p, T0])
        landing = min(F[c, TLAND], F[p, TLAND])
        tau = contact_time(flight, c, sc, t_ref - F[c, T0], p, sp, t_ref - F[p, T0], F[c, RAD] + F[p, RAD],
                           landing - t_ref)
        t_hit = t_ref + tau
        if t_hit < landing and t_hit >= now:
            a, b = (c, p) if c < p else (p, c)
            push(S.h, S.hk, S.qsize, t_hit, COLLISION, a, b, I[a, VER], I[b, VER], t_ref, tau)


@njit(**FLAT)
def test_all(S, c, now):
    """All-pairs broad phase: c (anchored at ``now``, the latest anchor of all) against every airborne
    particle. Same roots and pushes as ``test_candidates`` over the non-DONE airborne list, bit for bit,
    but in two passes: a branch-free loop over the column-wise mirror FA (contiguous, so LLVM
    vectorises it; vector lanes round exactly as scalar code, no fast-math) evaluates the flight model's
    cheap ``contact_possible`` (for the parabola: approaching, discriminant >= 0, not separated beyond
    the tolerance, without the root's square root and division) and marks the pairs that pass; a
    scalar pass computes the root of those few with ``contact_time`` itself and pushes the hits."""
    F, I, FA, air, flight = S.F, S.I, S.FA, S.air, S.flight
    n = S.cnt[N_AIR]
    t0c, rc, tlc = F[c, T0], F[c, RAD], F[c, TLAND]
    sc = anchor(F, c)
    for k in range(n):
        t0p = FA[T0, k]
        t_ref = max(t0c, t0p)  # = t0c
        sp = mirrored_anchor(FA, k)
        moved = advance(flight, air[k], sp, t_ref - t0p)
        later = t0p < t_ref  # as test_candidates: advancing only a particle anchored before t_ref
        sp = (moved[0] if later else sp[0], moved[1] if later else sp[1], moved[2] if later else sp[2],
              moved[3] if later else sp[3], moved[4] if later else sp[4], moved[5] if later else sp[5])
        horizon = min(tlc, FA[TLAND, k]) - t_ref
        possible = contact_possible(flight, c, sc, 0.0, air[k], sp, t_ref - t0p, rc + FA[RAD, k], horizon)
        FA[HIT_T, k] = 0.0 if possible else math.inf
    S.cnt[PAIR_TESTS] += n
    for k in range(n):
        if FA[HIT_T, k] != 0.0:
            continue
        p = air[k]
        if I[p, DONE] or (I[c, PARTNER] == p and I[p, PARTNER] == c):
            continue
        t0p = FA[T0, k]
        t_ref = max(t0c, t0p)
        sp = mirrored_anchor(FA, k)
        if t0p < t_ref:
            sp = advance(flight, p, sp, t_ref - t0p)
        landing = min(tlc, FA[TLAND, k])
        tau = contact_time(flight, c, sc, 0.0, p, sp, t_ref - t0p, rc + FA[RAD, k], landing - t_ref)
        t_hit = t_ref + tau
        if t_hit < landing and t_hit >= now:
            a, b = (c, p) if c < p else (p, c)
            push(S.h, S.hk, S.qsize, t_hit, COLLISION, a, b, I[a, VER], I[b, VER], t_ref, tau)


@njit(**FLAT)
def test_pair(S, i, j, now):
    """The pair (i < j) that just collided at ``now``, for a flight model under which it can meet again
    (``models.meets_again``): its next contact, as the reference engine tests it (i first)."""
    F, I = S.F, S.I
    landing = min(F[i, TLAND], F[j, TLAND])
    tau = contact_time(S.flight, i, anchor(F, i), 0.0, j, anchor(F, j), 0.0, F[i, RAD] + F[j, RAD], landing - now)
    t_hit = now + tau
    S.cnt[PAIR_TESTS] += 1
    if t_hit < landing and t_hit >= now:
        push(S.h, S.hk, S.qsize, t_hit, COLLISION, i, j, I[i, VER], I[j, VER], now, tau)


@njit(**FLAT)
def test_changed(S, c, now, newer_only):
    """Contacts of c (just anchored, or after a rebuild) with its possible partners."""
    if S.pi[CELLS]:
        test_candidates(S, c, gather_neighbours(S, c, newer_only), now)
    else:
        test_all(S, c, now)


@njit(**HOT)
def test_new_layer(S, c, axis, direction, now):
    """After c crossed into a new cell along ``axis``: the cells that just became adjacent."""
    test_candidates(S, c, gather_new_layer(S, c, axis, direction), now)


@njit(**FLAT)
def rebuild(S, now):
    """New frame reference time T = now (and, adaptive, a new cell size): re-book every airborne
    bomb and test all neighbours."""
    cnt = S.cnt
    crossings, tests = cnt[CROSSINGS] - cnt[MARK_CROSSINGS], cnt[PAIR_TESTS] - cnt[MARK_TESTS]  # since the last
    if S.pi[ADAPT]:
        adapt_cells(cnt, S.pf)
        mark_counts(cnt)
    rebook_all(S, now, tests / crossings if crossings > 0 else 0.0)
    for k in range(S.cnt[N_AIR]):  # adjacency changed arbitrarily: every neighbouring pair, once
        test_changed(S, S.air[k], now, True)
    S.cnt[REBUILDS] += 1
