"""Bombs in air landing on a DEM: a drag flight flown down to a floor, and its first contact with the ground.

A drag flight (``physics/air/flight.py``) ends on a plane, the integrator's ``ground_z``; over a DEM
that plane is a *floor* no ground under the flight lies below, and the landing is the earliest time at
which the flight's dense output (a quintic Hermite spline per step, ``physics/air/hermite.py``) is at or
below the ground ``H(x, y)``: the bilinear surface of ``landing.py``, the fallback plane ``fall_z`` off
the DEM and in nodata cells (so that a bomb coming from there below a cell's edge hits the edge's
vertical face, a wall). The floor (``fly_onto``) is the lowest ground around the anchor and the vacuum
parabola's landing on the DEM, which drag only shortens; a flight that reaches it still above the ground
(wind, a valley beyond) is flown again to the lowest ground around its end too, and at last to the DEM's
own floor (``floor``: its lowest node or the fallback plane), under every ground. A floor close under the
bomb matters: a small bomb falls at its terminal speed (Table 2 draws some of 0.08 mm: 0.13 m/s) with the
integrator's steps bound by stability, so the sea 716 m under the vent cost one 165,000 steps, 50 times more.

Search (``contact``), step by step up to the floor: a step's Bernstein control points bound its curve
(the convex-hull property), so where the lowest z control point lies above the highest ground under the
control points' horizontal box (``top_over``: the tiles' highest nodes for a large box, the patches'
corners for a small one; a bilinear patch takes its extremes over a rectangle at its corners), that
stretch holds no contact. Each step is swept from its start in intervals, halving one that is not
excluded and doubling after one that is, down to intervals whose box is at most ``resolution`` across
(``RESOLUTION`` times the tolerance); in such an interval the height above the ground ``f = z - H`` is
evaluated at both ends and a sign change is narrowed by the Illinois method to the last bits of the step
time. So no contact is missed that goes deeper than about ``resolution`` (times 1 + the slope) into the
ground, whatever the step length: a ridge between two knots is found.

Tolerance. The integrator bounds the flight's position error by dx with dx (1 + cot) <= THETA tol at
the floor, cot of the impact angle there (``flight.fly``), and a position error dx moves a crossing of a
surface by at most dx (1 + cot_s), cot_s of the angle between the velocity and the surface's tangent
plane at the contact. Where the DEM is met more obliquely than the floor would have been, the flight
is flown again with the tolerance scaled by (1 + cot) / (1 + cot_s) (REFITS times at most), so that the
landing point, too, is within THETA tol of the exact solution's.

Anchor: a bomb at or below the ground at its anchor (rounding after a collision, or ejected onto the
surface) lands at once unless it moves up from the ground there, as ``landing.patch_contact`` decides.

One source, two executions (register_jitable, scalar arithmetic in one written order), like
``landing.py``: the Python model calls ``fly_onto_compiled``, the compiled engine inlines ``fly_onto``.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit
from numba.extending import register_jitable

from ..physics.air import hermite
from ..physics.air.flight import (BUFFER_FULL, COT_MAX, ROOT_ITERATIONS, ROOT_WIDTH, STEP_UNDERFLOW, fly,
                                  illinois_keep, illinois_point)
from ..physics.air.hermite import T, V, X
from .landing import IN_HOLE, OFF_DEM, ON_DEM, TILE, WALL_X, WALL_Y, land, patch_height, patch_terms

__all__ = ["RESOLUTION", "floor", "ground_at", "top_over", "contact", "incidence_cot", "region_floor", "fly_onto",
           "fly_onto_compiled"]

RESOLUTION = 1e-3  # of the tolerance: the size of the intervals in which the sweep looks for a sign change
EXCLUDE_MARGIN = 1e-9  # m: the hull test's allowance for the rounding of control points and heights
EXACT_CELLS = 16  # a box over more cells than this is bounded by its tiles' highest nodes
MIN_WIDTH = 1e-15  # step time: the sweep never halves below it
REFITS = 3  # flights flown again at most for an oblique contact
REFIT_MARGIN = 1.1  # the tolerance of a refit is this much below the one the contact asked for
REGION_MARGIN = 0.5  # of the vacuum landing's distance: how far around it a first floor looks
REGION_CELLS = 1 << 16  # a larger box takes the DEM's floor (no scan of its nodes)
LOWERINGS = 4  # floors lowered around the flight's end before the DEM's floor


def floor(ground) -> float:
    """The plane no ground of this DEM lies below: its lowest node or its fallback plane."""
    h = ground.heights
    low = float(np.nanmin(h)) if np.isfinite(h).any() else ground.fall_z
    return min(low, float(ground.fall_z))


@register_jitable
def ground_at(heights, x0, y0, dx, dy, fall_z, x, y):
    """(height, i, j, kind) of the ground under (x, y): the patch of cell (i, j) (ON_DEM), the fallback
    plane in a nodata cell (IN_HOLE) or beyond the DEM (OFF_DEM, i = j = -1)."""
    ncx = heights.shape[1] - 1
    ncy = heights.shape[0] - 1
    if not (x0 <= x and x <= x0 + ncx * dx and y0 <= y and y <= y0 + ncy * dy):
        return fall_z, -1, -1, OFF_DEM
    i = int(math.floor(min((x - x0) / dx, ncx - 1.0)))
    j = int(math.floor(min((y - y0) / dy, ncy - 1.0)))
    h00 = float(heights[j, i])
    h10 = float(heights[j, i + 1])
    h01 = float(heights[j + 1, i])
    h11 = float(heights[j + 1, i + 1])
    if h00 != h00 or h10 != h10 or h01 != h01 or h11 != h11:
        return fall_z, i, j, IN_HOLE
    b, c, d = patch_terms(h00, h10, h01, h11)
    return patch_height(h00, b, c, d, (x - (x0 + i * dx)) / dx, (y - (y0 + j * dy)) / dy), i, j, ON_DEM


@register_jitable
def _slope(heights, x0, y0, dx, dy, x, y, i, j, kind):
    """(dH/dx, dH/dy) of the ground at (x, y) in cell (i, j): 0 on the fallback plane."""
    if kind != ON_DEM:
        return 0.0, 0.0
    h00 = float(heights[j, i])
    b, c, d = patch_terms(h00, float(heights[j, i + 1]), float(heights[j + 1, i]), float(heights[j + 1, i + 1]))
    u = (x - (x0 + i * dx)) / dx
    w = (y - (y0 + j * dy)) / dy
    return (b + d * w) / dx, (c + d * u) / dy


@register_jitable
def top_over(heights, tile_top, x0, y0, dx, dy, fall_z, x_lo, x_hi, y_lo, y_hi):
    """>= the ground's height everywhere in the box [x_lo, x_hi] x [y_lo, y_hi]."""
    ncx = heights.shape[1] - 1
    ncy = heights.shape[0] - 1
    x_end = x0 + ncx * dx
    y_end = y0 + ncy * dy
    top = -math.inf
    if x_lo < x0 or x_hi > x_end or y_lo < y0 or y_hi > y_end:
        top = fall_z
    if x_hi < x0 or x_lo > x_end or y_hi < y0 or y_lo > y_end:
        return top
    # the cells ground_at can pick for a point of the box (its index arithmetic is monotone in x, y)
    i0 = int(math.floor(min(max((x_lo - x0) / dx, 0.0), ncx - 1.0)))
    i1 = int(math.floor(min(max((x_hi - x0) / dx, 0.0), ncx - 1.0)))
    j0 = int(math.floor(min(max((y_lo - y0) / dy, 0.0), ncy - 1.0)))
    j1 = int(math.floor(min(max((y_hi - y0) / dy, 0.0), ncy - 1.0)))
    if (i1 - i0 + 1) * (j1 - j0 + 1) > EXACT_CELLS:
        for tj in range(j0 // TILE, j1 // TILE + 1):
            for ti in range(i0 // TILE, i1 // TILE + 1):
                t = float(tile_top[tj, ti])
                top = t if t > top else top
        return top
    for j in range(j0, j1 + 1):
        for i in range(i0, i1 + 1):
            h00 = float(heights[j, i])
            h10 = float(heights[j, i + 1])
            h01 = float(heights[j + 1, i])
            h11 = float(heights[j + 1, i + 1])
            if h00 != h00 or h10 != h10 or h01 != h01 or h11 != h11:
                top = fall_z if fall_z > top else top
                continue
            b, c, d = patch_terms(h00, h10, h01, h11)
            xi = x0 + i * dx
            yj = y0 + j * dy
            u_lo = max((x_lo - xi) / dx, 0.0)
            u_hi = min((x_hi - xi) / dx, 1.0)
            w_lo = max((y_lo - yj) / dy, 0.0)
            w_hi = min((y_hi - yj) / dy, 1.0)
            for u in (u_lo, u_hi):
                for w in (w_lo, w_hi):
                    t = patch_height(h00, b, c, d, u, w)
                    top = t if t > top else top
    return top


@register_jitable
def _segment(b0, b1, b2, b3, b4, b5, a, b):
    """The control points of the stretch [a, b] (0 <= a < b <= 1) of a degree-5 Bernstein polynomial."""
    left, right = hermite.split(b0, b1, b2, b3, b4, b5, b)
    if a <= 0.0:
        return left
    left2, right2 = hermite.split(left[0], left[1], left[2], left[3], left[4], left[5], a / b)
    return right2


@register_jitable
def _range(p):
    lo = p[0]
    hi = p[0]
    for k in range(1, 6):
        lo = p[k] if p[k] < lo else lo
        hi = p[k] if p[k] > hi else hi
    return lo, hi


@register_jitable
def _above(heights, x0, y0, dx, dy, fall_z, cx, cy, cz, s):
    """f = z - H at step time ``s`` of the step with control points cx, cy, cz, and what lies under it."""
    x = hermite.casteljau5(cx[0], cx[1], cx[2], cx[3], cx[4], cx[5], s)
    y = hermite.casteljau5(cy[0], cy[1], cy[2], cy[3], cy[4], cy[5], s)
    z = hermite.casteljau5(cz[0], cz[1], cz[2], cz[3], cz[4], cz[5], s)
    h, i, j, kind = ground_at(heights, x0, y0, dx, dy, fall_z, x, y)
    return z - h, i, j, kind, x, y


@register_jitable
def _narrow(heights, x0, y0, dx, dy, fall_z, cx, cy, cz, lo, f_lo, hi, f_hi):
    """(lo, hi) around the crossing of f from > 0 at lo to <= 0 at hi (Illinois, as flight._root)."""
    side = 0
    for _ in range(ROOT_ITERATIONS):
        if hi - lo <= ROOT_WIDTH:
            break
        s = illinois_point(lo, f_lo, hi, f_hi)
        f = _above(heights, x0, y0, dx, dy, fall_z, cx, cy, cz, s)[0]
        lo, f_lo, hi, f_hi, side = illinois_keep(lo, f_lo, hi, f_hi, side, s, f, f > 0.0)
    return lo, hi


@register_jitable
def _takes_off(heights, x0, y0, dx, dy, knots, i, j, kind):
    """Whether a bomb at (or a hair below) the ground at its anchor moves up from it."""
    x = knots[0, X]
    y = knots[0, X + 1]
    hx, hy = _slope(heights, x0, y0, dx, dy, x, y, i, j, kind)
    return knots[0, V + 2] - (hx * knots[0, V] + hy * knots[0, V + 1]) > 0.0


@register_jitable
def _wall(x0, y0, dx, dy, ncx, ncy, x_lo, y_lo, i_lo, kind_lo, i):
    """WALL_X or WALL_Y: the face entered from the open point (x_lo, y_lo) into a DEM cell of column i."""
    if kind_lo == OFF_DEM:
        return WALL_X if (x_lo < x0 or x_lo > x0 + ncx * dx) else WALL_Y
    return WALL_X if i_lo != i else WALL_Y


@register_jitable
def contact(heights, tile_top, x0, y0, dx, dy, fall_z, knots, n, tau_end, resolution):
    """First contact of the flight's dense output (``n`` knots, flown down to a floor at ``tau_end``)
    with the ground: (found, tau, i, j, kind, k, s): whether it meets the ground before the floor, the
    time after the anchor, the cell and what was hit, as ``landing.land`` reports them, and the step and
    step time of the contact."""
    ncx = heights.shape[1] - 1
    ncy = heights.shape[0] - 1
    if n < 2:
        h, i, j, kind = ground_at(heights, x0, y0, dx, dy, fall_z, knots[0, X], knots[0, X + 1])
        return True, knots[0, T], i, j, kind, 0, 0.0
    for k in range(n - 1):
        if k > 0 and knots[k, T] >= tau_end:
            break
        cx = hermite.control_points(knots, k, 0)
        cy = hermite.control_points(knots, k, 1)
        cz = hermite.control_points(knots, k, 2)
        h_k = knots[k + 1, T] - knots[k, T]
        s_end = (tau_end - knots[k, T]) / h_k  # the flight ends on the floor within its last step
        s_end = 1.0 if s_end > 1.0 else s_end
        a = 0.0
        w = s_end
        while a < s_end:
            b = a + w
            if b > s_end:
                b = s_end
            sx = _segment(cx[0], cx[1], cx[2], cx[3], cx[4], cx[5], a, b)
            sy = _segment(cy[0], cy[1], cy[2], cy[3], cy[4], cy[5], a, b)
            sz = _segment(cz[0], cz[1], cz[2], cz[3], cz[4], cz[5], a, b)
            x_lo, x_hi = _range(sx)
            y_lo, y_hi = _range(sy)
            z_lo, z_hi = _range(sz)
            top = top_over(heights, tile_top, x0, y0, dx, dy, fall_z, x_lo, x_hi, y_lo, y_hi)
            if z_lo > top + EXCLUDE_MARGIN * (1.0 + abs(top)):  # no contact in [a, b]
                a = b
                w = w * 2.0
                continue
            size = max(x_hi - x_lo, y_hi - y_lo, z_hi - z_lo)
            if size > resolution and b - a > MIN_WIDTH:
                w = 0.5 * (b - a)
                continue
            f_a, i_a, j_a, kind_a, xa, ya = _above(heights, x0, y0, dx, dy, fall_z, cx, cy, cz, a)
            if not f_a > 0.0:
                if k > 0 or a > 0.0 or not _takes_off(heights, x0, y0, dx, dy, knots, i_a, j_a, kind_a):
                    return True, knots[k, T] + a * h_k, i_a, j_a, kind_a, k, a
                f_a = 0.0  # leaving the ground: above it from here on until it comes back
            f_b = _above(heights, x0, y0, dx, dy, fall_z, cx, cy, cz, b)[0]
            if not f_b > 0.0:
                lo, hi = _narrow(heights, x0, y0, dx, dy, fall_z, cx, cy, cz, a, f_a, b, f_b)
                f, i, j, kind, x, y = _above(heights, x0, y0, dx, dy, fall_z, cx, cy, cz, hi)
                if kind == ON_DEM:
                    f_lo, i_lo, j_lo, kind_lo, x_lo2, y_lo2 = _above(heights, x0, y0, dx, dy, fall_z, cx, cy, cz, lo)
                    if kind_lo == OFF_DEM or kind_lo == IN_HOLE:  # from the open into the DEM below its edge
                        kind = _wall(x0, y0, dx, dy, ncx, ncy, x_lo2, y_lo2, i_lo, kind_lo, i)
                return True, knots[k, T] + hi * h_k, i, j, kind, k, hi
            a = b
    # at the floor and still above the ground (a valley deeper than the floor: False), or on it to rounding
    k, s = hermite.step_at(knots, n, tau_end)
    h, i, j, kind = ground_at(heights, x0, y0, dx, dy, fall_z, hermite.position(knots, k, 0, s),
                              hermite.position(knots, k, 1, s))
    z = hermite.position(knots, k, 2, s)
    return not z > h + EXCLUDE_MARGIN * (1.0 + abs(h)), tau_end, i, j, kind, k, s


@register_jitable
def _cot(vx, vy, vz, nx, ny, nz):
    """cot of the angle between the velocity and the plane of normal n (capped at COT_MAX)."""
    vv = (vx * vx + vy * vy) + vz * vz
    nn = (nx * nx + ny * ny) + nz * nz
    vn = abs((vx * nx + vy * ny) + vz * nz)
    across = vv * nn - vn * vn
    across = across if across > 0.0 else 0.0
    if not vn * COT_MAX > math.sqrt(across):
        return COT_MAX
    return math.sqrt(across) / vn


@register_jitable
def incidence_cot(heights, x0, y0, dx, dy, knots, k, s, i, j, kind):
    """cot of the angle between the dense output's velocity at (step k, time s) and what it hit."""
    vx = hermite.velocity(knots, k, 0, s)
    vy = hermite.velocity(knots, k, 1, s)
    vz = hermite.velocity(knots, k, 2, s)
    if kind == WALL_X:
        return _cot(vx, vy, vz, 1.0, 0.0, 0.0)
    if kind == WALL_Y:
        return _cot(vx, vy, vz, 0.0, 1.0, 0.0)
    if kind != ON_DEM:
        return _cot(vx, vy, vz, 0.0, 0.0, 1.0)
    hx, hy = _slope(heights, x0, y0, dx, dy, hermite.position(knots, k, 0, s), hermite.position(knots, k, 1, s),
                    i, j, kind)
    return _cot(vx, vy, vz, -hx, -hy, 1.0)


@register_jitable
def region_floor(heights, x0, y0, dx, dy, fall_z, floor_z, x_lo, x_hi, y_lo, y_hi):
    """<= the ground's height everywhere in the box: its lowest node (the fallback plane's height where it
    reaches beyond the DEM or over nodata), ``floor_z`` for a box over more than REGION_CELLS cells."""
    ncx = heights.shape[1] - 1
    ncy = heights.shape[0] - 1
    low = math.inf
    if x_lo < x0 or x_hi > x0 + ncx * dx or y_lo < y0 or y_hi > y0 + ncy * dy:
        low = fall_z
    i0 = int(math.floor(min(max((x_lo - x0) / dx, 0.0), ncx - 1.0)))
    i1 = int(math.floor(min(max((x_hi - x0) / dx, 0.0), ncx - 1.0))) + 1
    j0 = int(math.floor(min(max((y_lo - y0) / dy, 0.0), ncy - 1.0)))
    j1 = int(math.floor(min(max((y_hi - y0) / dy, 0.0), ncy - 1.0))) + 1
    if (i1 - i0 + 1) * (j1 - j0 + 1) > REGION_CELLS:
        return floor_z
    for j in range(j0, j1 + 1):
        for i in range(i0, i1 + 1):
            h = float(heights[j, i])
            h = fall_z if h != h else h
            low = h if h < low else low
    return low if low > floor_z else floor_z


@register_jitable
def _box_floor(heights, x0, y0, dx, dy, fall_z, floor_z, xa, ya, xb, yb, margin):
    """region_floor over the box holding (xa, ya) and (xb, yb), widened by ``margin`` on every side."""
    return region_floor(heights, x0, y0, dx, dy, fall_z, floor_z, min(xa, xb) - margin, max(xa, xb) + margin,
                        min(ya, yb) - margin, max(ya, yb) + margin)


@register_jitable
def _oblique(heights, x0, y0, dx, dy, knots, n, tau_end, k, s, i, j, kind):
    """(1 + cot) at the contact over (1 + cot) at the floor: the factor by which the contact's error exceeds
    the integrator's bound at the floor."""
    kf, sf = hermite.step_at(knots, n, tau_end)
    cot_floor = _cot(hermite.velocity(knots, kf, 0, sf), hermite.velocity(knots, kf, 1, sf),
                     hermite.velocity(knots, kf, 2, sf), 0.0, 0.0, 1.0)
    return (1.0 + incidence_cot(heights, x0, y0, dx, dy, knots, k, s, i, j, kind)) / (1.0 + cot_floor)


@register_jitable
def fly_onto(m, diameter, density, x, y, z, vx, vy, vz, floor_z, tolerance, heights, tile_top, x0, y0, dx, dy,
             fall_z, knots, work):
    """The drag flight from the anchor (x, ..., vz) onto the DEM (module doc), into ``knots``.

    The floor of a first try is the lowest ground around the anchor and the vacuum parabola's landing on
    the DEM (``landing.land``), REGION_MARGIN of their distance (and two cells) beyond them: drag lands a
    bomb short of the vacuum point, so it meets the ground before that floor; where it does not (wind, a
    valley), the floor is lowered to the lowest ground around the flight's end too, with twice the margin,
    at last to ``floor_z``, under every ground. A flight that meets the ground more obliquely than the
    floor (``_oblique``) is flown again with its tolerance scaled down, REFITS times at most.

    Returns (status, n, tau_end, tau, i, j, kind, bound, evals): the integrator's status (OK, BUFFER_FULL,
    STEP_UNDERFLOW), the knots used and the time the flight reaches its floor, the landing, the
    integrator's error bound at the floor and its right-hand-side evaluations, all tries included."""
    g = m.gravity
    tv, iv, jv, kv = land(heights, tile_top, x0, y0, dx, dy, fall_z, x, y, z, vx, vy, vz, g)
    xv = x + vx * tv
    yv = y + vy * tv
    margin = REGION_MARGIN * math.sqrt((xv - x) * (xv - x) + (yv - y) * (yv - y)) + 2.0 * max(dx, dy)
    floor_try = _box_floor(heights, x0, y0, dx, dy, fall_z, floor_z, x, y, xv, yv, margin)
    resolution = RESOLUTION * tolerance
    tol_used = tolerance
    refits = 0
    lowered = 0
    evals = 0
    while True:
        status, n, tau_end, bound, ev = fly(m, diameter, density, x, y, z, vx, vy, vz, floor_try, tol_used, knots,
                                            work)
        evals += ev
        if status == BUFFER_FULL or status == STEP_UNDERFLOW:
            return status, n, tau_end, 0.0, -1, -1, OFF_DEM, bound, evals
        found, tau, i, j, kind, k, s = contact(heights, tile_top, x0, y0, dx, dy, fall_z, knots, n, tau_end,
                                               resolution)
        if not found:  # above the ground where it reached the floor: a lower floor, or the lowest
            lowered += 1
            margin = 2.0 * margin
            xe = hermite.position(knots, k, 0, s)
            ye = hermite.position(knots, k, 1, s)
            low = _box_floor(heights, x0, y0, dx, dy, fall_z, floor_z, min(x, xv), min(y, yv), max(x, xv),
                             max(y, yv), margin)
            low2 = _box_floor(heights, x0, y0, dx, dy, fall_z, floor_z, x, y, xe, ye, margin)
            low = low2 if low2 < low else low
            floor_try = low if (low < floor_try and lowered < LOWERINGS) else floor_z
            continue
        if n < 2 or refits >= REFITS:
            return status, n, tau_end, tau, i, j, kind, bound, evals
        factor = _oblique(heights, x0, y0, dx, dy, knots, n, tau_end, k, s, i, j, kind)
        if tol_used * factor <= tolerance:
            return status, n, tau_end, tau, i, j, kind, bound, evals
        tol_next = tolerance / (factor * REFIT_MARGIN)
        tol_used = tol_next if tol_next < tol_used else tol_used / REFIT_MARGIN
        refits += 1


fly_onto_compiled = njit(cache=True, error_model="numpy", _nrt=False)(fly_onto)
