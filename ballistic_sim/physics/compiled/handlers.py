"""What each event does to the compiled state: the reference engine's handlers (engine.py), line by line.

Every question about a trajectory (where a bomb is, when it lands, where it ends) goes to the flight
model and the ground (models.py); the broad phase decides which pairs get tested (broadphase.py).
"""
from __future__ import annotations

import math

from numba import njit

from .broadphase import air_add, air_remove, air_sync, test_changed, test_new_layer, test_pair
from .cells import cross, grid_enter, grid_leave, schedule_crossing
from .kernels import FLAT, HOT, dot3, respond
from .layout import (AIRBORNE, CELLS, COLLISIONS_ON, CX, DEPOSIT, DEPOSITED, DONE, ELASTIC_BELOW, GUARDED, L_POS, L_T,
                     L_T_LOCAL, L_VEL, L_WHERE, MASS, NCOLL, ORIGIN, PARTNER, PX, PY, PZ, R_CR, R_ENERGY, R_NORMAL, R_POINT,
                     R_POS_I, R_POS_J, R_SPEED, R_T, R_T_LOCAL, R_V_I, R_V_J, R_VBEFORE_I, R_VBEFORE_J, RAD,
                     RELINE, RELINES, RESTITUTION, STATUS, T0, TLAND, VER, VX, VY, VZ)
from .models import advance, landing_time, meets_again, reline, rest, resting_bounce
from .queue import push
from .state import anchor


@njit(**FLAT)
def put3(a, r, c, x, y, z):
    a[r, c], a[r, c + 1], a[r, c + 2] = x, y, z


@njit(**FLAT)
def schedule_deposit(S, i):
    """Landing of particle i, just (re-)anchored. The event carries where the bomb meets the ground
    (the ground's label, in the place of a second version), as the reference engine's does."""
    F = S.F
    tau, where = landing_time(S.flight, S.ground, i, anchor(F, i))
    F[i, TLAND] = F[i, T0] + tau
    push(S.h, S.hk, S.qsize, F[i, T0] + tau, DEPOSIT, i, -1, S.I[i, VER], where, F[i, T0], tau)


@njit(**FLAT)
def on_burst(S, b, t):
    F, I, members = S.F, S.I, S.members
    lo, hi = S.mstart[b], S.mstart[b + 1]
    for k in range(lo, hi):
        i = members[k]
        F[i, T0] = t
        I[i, STATUS] = AIRBORNE
        air_add(S, i)
    for k in range(lo, hi):
        schedule_deposit(S, members[k])
        air_sync(S, members[k])
    if S.pi[COLLISIONS_ON]:
        if S.pi[CELLS]:
            for k in range(lo, hi):
                grid_enter(S, members[k], t)
        for k in range(lo, hi):  # pairs within the burst once: mark as we go
            I[members[k], DONE] = 1
            test_changed(S, members[k], t, False)
        for k in range(lo, hi):
            I[members[k], DONE] = 0


@njit(**FLAT)
def on_deposit(S, i, where, t_ref, tau):
    x, y, z, vx, vy, vz = advance(S.flight, i, anchor(S.F, i), tau)
    land = S.land
    land[i, L_T_LOCAL] = t_ref + tau
    land[i, L_T] = (t_ref + tau) + S.pf[ORIGIN]
    put3(land, i, L_POS, x, y, rest(S.ground, where, x, y, z))  # the centre ends exactly on the surface
    put3(land, i, L_VEL, vx, vy, vz)
    land[i, L_WHERE] = where
    S.I[i, STATUS] = DEPOSITED
    S.I[i, VER] += 1
    air_remove(S, i)
    if S.pi[COLLISIONS_ON] and S.pi[CELLS]:
        grid_leave(S, i)


@njit(**FLAT)
def resolve(S, i, j, t_ref, tau, r):
    """The contact's outcome into ``rows[r]`` (layout's R_ columns); False for a no-op (nothing written
    that counts)."""
    F, pf, rows = S.F, S.pf, S.rows
    xi, yi, zi, vxi, vyi, vzi = advance(S.flight, i, anchor(F, i), (t_ref - F[i, T0]) + tau)
    xj, yj, zj, vxj, vyj, vzj = advance(S.flight, j, anchor(F, j), (t_ref - F[j, T0]) + tau)
    dx, dy, dz = xj - xi, yj - yi, zj - zi
    norm = math.sqrt(dot3(dx, dy, dz, dx, dy, dz))
    nx, ny, nz = dx / norm, dy / norm, dz / norm
    cr = pf[RESTITUTION]
    if resting_bounce(S.flight, norm, F[i, RAD] + F[j, RAD]):
        cr = 1.0  # a resting pair's re-contact bounces, as engine.py's
    u, cr, energy, k1, k2 = respond(vxi - vxj, vyi - vyj, vzi - vzj, F[i, MASS], F[j, MASS], nx, ny, nz,
                                    cr, pf[ELASTIC_BELOW])
    if not u > 0.0:
        return False
    t = t_ref + tau
    ri = F[i, RAD]
    rows[r, R_T_LOCAL], rows[r, R_T] = t, t + pf[ORIGIN]
    put3(rows, r, R_POINT, xi + ri * nx, yi + ri * ny, zi + ri * nz)
    put3(rows, r, R_NORMAL, nx, ny, nz)
    rows[r, R_SPEED], rows[r, R_ENERGY], rows[r, R_CR] = u, energy, cr
    put3(rows, r, R_POS_I, xi, yi, zi)
    put3(rows, r, R_POS_J, xj, yj, zj)
    put3(rows, r, R_VBEFORE_I, vxi, vyi, vzi)
    put3(rows, r, R_VBEFORE_J, vxj, vyj, vzj)
    put3(rows, r, R_V_I, vxi - k1 * nx, vyi - k1 * ny, vzi - k1 * nz)
    put3(rows, r, R_V_J, vxj + k2 * nx, vyj + k2 * ny, vzj + k2 * nz)
    return True


@njit(**FLAT)
def on_collision(S, i, j, r):
    """Re-anchor the pair at the contact resolved into ``rows[r]`` and schedule what follows."""
    F, I, rows = S.F, S.I, S.rows
    t = rows[r, R_T_LOCAL]
    for c, pos, vel in ((i, R_POS_I, R_V_I), (j, R_POS_J, R_V_J)):
        F[c, T0] = t
        F[c, PX], F[c, PY], F[c, PZ] = rows[r, pos], rows[r, pos + 1], rows[r, pos + 2]
        F[c, VX], F[c, VY], F[c, VZ] = rows[r, vel], rows[r, vel + 1], rows[r, vel + 2]
        I[c, VER] += 1
        I[c, NCOLL] += 1
    I[i, PARTNER], I[j, PARTNER] = j, i
    if rows[r, R_CR] != S.pf[RESTITUTION]:
        S.cnt[GUARDED] += 1
    schedule_deposit(S, i)
    schedule_deposit(S, j)
    air_sync(S, i)
    air_sync(S, j)
    if S.pi[CELLS]:
        grid_leave(S, i)
        grid_leave(S, j)
        grid_enter(S, i, t)
        grid_enter(S, j, t)
    I[i, DONE] = I[j, DONE] = 1  # each other pair once; the pair itself only if it can meet again
    test_changed(S, i, t, False)
    test_changed(S, j, t, False)
    I[i, DONE] = I[j, DONE] = 0
    if meets_again(S.flight):
        test_pair(S, i, j, t)


@njit(**FLAT)
def on_reline(S, i, t):
    """i's line ends (cells.schedule_reline): start it again from i's state now, book i where that puts
    it, and test its new neighbours if it moved to another cell (in the same cell every neighbour was
    tested when it became one)."""
    F, I = S.F, S.I
    reline(S.flight, i, anchor(F, i), t - F[i, T0])
    x, y, z = I[i, CX], I[i, CX + 1], I[i, CX + 2]
    grid_leave(S, i)
    grid_enter(S, i, t)
    S.cnt[RELINES] += 1
    if I[i, CX] != x or I[i, CX + 1] != y or I[i, CX + 2] != z:
        test_changed(S, i, t, False)


@njit(**HOT)
def on_crossing(S, i, code, t):
    if code == RELINE:
        on_reline(S, i, t)
        return
    axis, direction = code >> 1, 1 if code & 1 else -1
    cross(S, i, axis, direction)
    test_new_layer(S, i, axis, direction, t)
    schedule_crossing(S, i, t)
