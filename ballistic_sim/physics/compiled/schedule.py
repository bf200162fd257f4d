"""Scheduling: deposits, cell crossings, and the contact tests of one changed particle.

Broad phase and narrow phase: ``"cells"`` gathers the particles booked in a block of cells into
``cand`` and ``test_candidates`` computes their contact roots in one loop; ``"none"`` tests every
airborne particle with ``test_all``, a vectorised loop over a column-wise copy of their anchors.

A pair's root is always computed at ``t_ref = max(t0_i, t0_j)``, the later anchor of the two: that is
the instant at which the reference engine tests it (at the event of the later particle), so any broad
phase that tests the pair, at whatever time, gets the very same root, bit for bit.
"""
from __future__ import annotations

import math

from numba import njit

from .cells import bucket, next_crossing
from .kernels import FLAT, advance, contact_possible, contact_time, time_to_ground
from .layout import (HIT_T, CELLS, COLLISION, CROSSING, CVER, CX, DEPOSIT, DONE, EMPTY, G_, GROUND, MASK,
                     N_AIR, NXT, PAIR_TESTS, PARTNER, PX, PY, PZ, RAD, T0, TLAND, VER, VX, VY, VZ)
from .queue import push


@njit(**FLAT)
def schedule_deposit(i, F, I, h, hk, qsize, pf):
    """Landing of particle i, just (re-)anchored."""
    tau = time_to_ground(F[i, PZ], F[i, VZ], pf[GROUND], pf[G_])
    F[i, TLAND] = F[i, T0] + tau
    push(h, hk, qsize, F[i, T0] + tau, DEPOSIT, i, -1, I[i, VER], 0, F[i, T0], tau)


@njit(**FLAT)
def schedule_crossing(i, now, F, I, h, hk, qsize, pf):
    t, axis, direction = next_crossing(i, now, F, I, pf)
    if t < F[i, TLAND]:
        push(h, hk, qsize, t, CROSSING, i, 2 * axis + (1 if direction > 0 else 0), I[i, CVER], 0, t, 0.0)


@njit(**FLAT)
def test_candidates(c, n_cand, now, F, I, cand, h, hk, qsize, cnt, pf):
    """Schedule c's next contact with each candidate if it comes before both landings (and not before
    ``now``: a root found late, at a crossing, that lies in the past was scheduled when it was found
    first). A pair still anchored at its own mutual contact is never re-tested (phantom repeat)."""
    g = pf[G_]
    for k in range(n_cand):
        p = cand[k]
        if I[c, PARTNER] == p and I[p, PARTNER] == c:
            continue
        cnt[PAIR_TESTS] += 1
        t_ref = max(F[c, T0], F[p, T0])
        xc, yc, zc, vzc = F[c, PX], F[c, PY], F[c, PZ], F[c, VZ]
        if F[c, T0] < t_ref:  # the later-anchored one is at its anchor (advancing by 0 is the identity)
            xc, yc, zc, vzc = advance(xc, yc, zc, F[c, VX], F[c, VY], vzc, t_ref - F[c, T0], g)
        xp, yp, zp, vzp = F[p, PX], F[p, PY], F[p, PZ], F[p, VZ]
        if F[p, T0] < t_ref:
            xp, yp, zp, vzp = advance(xp, yp, zp, F[p, VX], F[p, VY], vzp, t_ref - F[p, T0], g)
        tau = contact_time(xc - xp, yc - yp, zc - zp, F[c, VX] - F[p, VX], F[c, VY] - F[p, VY], vzc - vzp,
                           F[c, RAD] + F[p, RAD])
        t_hit = t_ref + tau
        if t_hit < min(F[c, TLAND], F[p, TLAND]) and t_hit >= now:
            a, b = (c, p) if c < p else (p, c)
            push(h, hk, qsize, t_hit, COLLISION, a, b, I[a, VER], I[b, VER], t_ref, tau)


@njit(**FLAT)
def test_all(c, now, F, I, air, FA, h, hk, qsize, cnt, pf):
    """All-pairs broad phase: c (anchored at ``now``, the latest anchor of all) against every airborne
    particle. Same roots and pushes as ``test_candidates`` over the non-DONE airborne list, bit for bit,
    but in two passes: a branch-free loop over the column-wise mirror FA (contiguous, so LLVM
    vectorises it; vector lanes round exactly as scalar code, no fast-math) evaluates the conditions
    under which ``contact_time`` has a root (approaching, discriminant >= 0, not separated beyond the
    tolerance) without its square root and division, and marks the pairs that meet them; a scalar
    pass computes the root of those few with ``contact_time`` itself and pushes the hits."""
    g = pf[G_]
    n = cnt[N_AIR]
    t0c, xc, yc, zc = F[c, T0], F[c, PX], F[c, PY], F[c, PZ]
    vxc, vyc, vzc, rc, tlc = F[c, VX], F[c, VY], F[c, VZ], F[c, RAD], F[c, TLAND]
    for k in range(n):
        t0p = FA[T0, k]
        t_ref = max(t0c, t0p)  # = t0c
        xp, yp, zp, vzp = FA[PX, k], FA[PY, k], FA[PZ, k], FA[VZ, k]
        vxp, vyp = FA[VX, k], FA[VY, k]
        ax, ay, az, avz = advance(xp, yp, zp, vxp, vyp, vzp, t_ref - t0p, g)
        later = t0p < t_ref  # as test_candidates: advancing only a particle anchored before t_ref
        xp, yp, zp, vzp = (ax if later else xp), (ay if later else yp), (az if later else zp), (avz if later else vzp)
        FA[HIT_T, k] = 0.0 if contact_possible(xc - xp, yc - yp, zc - zp, vxc - vxp, vyc - vyp, vzc - vzp,
                                               rc + FA[RAD, k]) else math.inf
    cnt[PAIR_TESTS] += n
    for k in range(n):
        if FA[HIT_T, k] != 0.0:
            continue
        p = air[k]
        if I[p, DONE] or (I[c, PARTNER] == p and I[p, PARTNER] == c):
            continue
        t0p = FA[T0, k]
        t_ref = max(t0c, t0p)
        xp, yp, zp, vzp = FA[PX, k], FA[PY, k], FA[PZ, k], FA[VZ, k]
        if t0p < t_ref:
            xp, yp, zp, vzp = advance(xp, yp, zp, FA[VX, k], FA[VY, k], vzp, t_ref - t0p, g)
        tau = contact_time(xc - xp, yc - yp, zc - zp, vxc - FA[VX, k], vyc - FA[VY, k], vzc - vzp, rc + FA[RAD, k])
        t_hit = t_ref + tau
        if t_hit < min(tlc, FA[TLAND, k]) and t_hit >= now:
            a, b = (c, p) if c < p else (p, c)
            push(h, hk, qsize, t_hit, COLLISION, a, b, I[a, VER], I[b, VER], t_ref, tau)


@njit(**FLAT)
def gather_block(c, lo0, hi0, lo1, hi1, lo2, hi2, newer_only, I, head, cand, mask):
    """Particles booked in the block of cells [lo, hi] (inclusive), other than c and not DONE;
    ``newer_only``: only larger ids than c (each pair once when every particle gathers)."""
    n = 0
    for x in range(lo0, hi0 + 1):
        for y in range(lo1, hi1 + 1):
            for z in range(lo2, hi2 + 1):
                p = head[bucket(x, y, z, mask)]
                while p != EMPTY:
                    if (I[p, CX] == x and I[p, CX + 1] == y and I[p, CX + 2] == z and p != c and not I[p, DONE]
                            and (not newer_only or p > c)):
                        cand[n] = p
                        n += 1
                    p = I[p, NXT]
    return n


@njit(**FLAT)
def test_changed(c, now, newer_only, F, I, head, air, FA, cand, h, hk, qsize, cnt, pf, pi):
    """Contacts of c (just anchored, or after a rebuild) with its possible partners."""
    if pi[CELLS]:
        x, y, z = I[c, CX], I[c, CX + 1], I[c, CX + 2]
        n = gather_block(c, x - 1, x + 1, y - 1, y + 1, z - 1, z + 1, newer_only, I, head, cand, pi[MASK])
        test_candidates(c, n, now, F, I, cand, h, hk, qsize, cnt, pf)
    else:
        test_all(c, now, F, I, air, FA, h, hk, qsize, cnt, pf)


@njit(**FLAT)
def test_new_layer(c, axis, direction, now, F, I, head, cand, h, hk, qsize, cnt, pf, pi):
    """After c crossed into a new cell along ``axis``: the 9 cells that just became adjacent."""
    x, y, z = I[c, CX], I[c, CX + 1], I[c, CX + 2]
    lo0, hi0, lo1, hi1, lo2, hi2 = x - 1, x + 1, y - 1, y + 1, z - 1, z + 1
    if axis == 0:
        lo0 = hi0 = x + direction
    elif axis == 1:
        lo1 = hi1 = y + direction
    else:
        lo2 = hi2 = z + direction
    n = gather_block(c, lo0, hi0, lo1, hi1, lo2, hi2, False, I, head, cand, pi[MASK])
    test_candidates(c, n, now, F, I, cand, h, hk, qsize, cnt, pf)
