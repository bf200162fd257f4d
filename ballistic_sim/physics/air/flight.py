"""One bomb's flight in air, integrated with error control from its anchor state to the ground.

Method: the Dormand-Prince RK5(4)7M pair (Dormand & Prince 1980; the 5th-order solution is propagated,
FSAL) with a quintic Hermite dense output (``hermite.py``) through the knots. Measured against the
alternatives in ``benchmarks/air_flight.py``.

Global error. The bomb may carry at most ``tol`` of position error at any time and at landing. A local
error (dx, dv) made by a step ending at t_i moves the position at a later time t by about
|dx| + (t - t_i) |dv| (drag damps velocity differences, so the linearised flow does not amplify them
beyond that, up to the small couplings of the density gradient and wind shear). With a horizon T_h (an
estimate of the flight time), each step must satisfy *error per unit step*

    |dx| + (T_h - t_i) |dv|  <=  THETA_ACC tol_p h / T_h

so the errors of all steps add up to at most THETA_ACC tol_p over [0, T_h], however many steps there
are. Between knots the dense output adds its interpolation error, estimated per step as the largest gap
between the quintic and the quartic that ignores the end acceleration (an embedded estimate one order
lower, like the RK pair's), kept below THETA_INT tol_p. The landing point moves by the position error
times (1 + cot of the impact angle) (a vertical error shifts the crossing of the ground sideways), so
tol_p = tol / (1 + cot), estimated from the vacuum impact. After landing the bound is recomputed from
the steps' estimates at the true landing time and impact angle; if it exceeds THETA tol (the flight
outlasted T_h, or hit the ground more obliquely than estimated) the flight is flown again with the
measured values (``fly``). THETA = THETA_ACC + THETA_INT = 3/4 leaves a quarter of the tolerance for
the error estimates' own inexactness. tests/test_air_flight.py checks the bound against an independent
integration at rtol 1e-12 over the whole range of bombs.

Step caps. The estimates hold only for steps short against the scale on which the right-hand side
varies. Drag |u| u (u = v - w) is analytic but at |u| = 0, and along a flight u(t) ~ u0 + a t puts that
(complex) singularity |u| / |a| away in time: near the apex of a steep throw, where |u| is the small
horizontal speed, a step spanning the apex misjudged its error 20-90x (a 2 m pumice at 1 cm tolerance:
2.3 cm off). So a step spans at most C_U (|u| + u_floor) / |a| from its start, u_floor the speed below
which drag is too slow to matter (``_drag_scale_step``). On Table 2 this takes 4 % more steps at the
default tolerance (and 3 % fewer evaluations: fewer rejected steps), 11 % more at 1 cm (as many
evaluations), and the worst true error of 100 flights from 3.8 to 0.36 tolerances at 1 mm, 2.4 to 0.55
at 1 cm (``benchmarks/results/air_step_control.md``). A step also spans at most LAND_SPAN vacuum times
to the ground, so no trial stage strays far below it.

Pieces. The right-hand side switches formula at layer, profile, zone and drag-curve bounds
(``dynamics.py``). A step holds the regime of its start for all its stages; if a stage lands outside
it, the crossing is located on the step's dense output (exact for the held formulas up to the crossing)
and the step is taken again to end exactly there, after which the next regime applies. So no step
integrates across a corner or a jump of the right-hand side, and the error estimates keep their meaning.

Landing: the ground is the plane z = ground_z; the landing time is the root of z(t) - ground_z on the
dense output (height is unimodal in flight: it only falls once falling), found by bisection to the last
bit of the step time. A bomb at or below the ground that is not rising lands at once.

One source, two executions: plain Python functions that numba compiles into ``fly_compiled`` and
``fly_many``; scalar arithmetic in one written order (no einsum/dot), so both give the same bits.
The compiled hot path allocates nothing: the caller passes the knot buffer and a work array.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit
from numba.extending import register_jitable

from . import hermite
from .dynamics import acceleration, ballistic_factor, regime_of
from .hermite import A_IN, A_OUT, T, V, WIDTH, X
from .model import CONSTANT, SPHERE
from .wind import wind_at

# Dormand-Prince RK5(4)7M: nodes, coefficients, 5th-order weights (= the last row) and their
# difference from the 4th-order ones (the local error estimate).
C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0])
A = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [1 / 5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3 / 40, 9 / 40, 0.0, 0.0, 0.0, 0.0, 0.0],
    [44 / 45, -56 / 15, 32 / 9, 0.0, 0.0, 0.0, 0.0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0, 0.0, 0.0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656, 0.0, 0.0],
    [35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0.0],
])
E = np.array([71 / 57600, 0.0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40])

THETA_ACC = 0.5  # share of the tolerance for the errors the steps accumulate
THETA_INT = 0.25  # share for the interpolation between knots
THETA = THETA_ACC + THETA_INT
COT_MAX = 1e3  # impact angles below 0.06 deg are treated as 0.06 deg
ATTEMPTS = 4
ROOT_ITERATIONS = 100  # of _root (Illinois converges in ~10; halving alone would need 50)
ROOT_WIDTH = 1e-15  # step time: crossings located to the last bits of [0, 1]
SWITCH_RETRIES = 3  # regime changes at one instant before the step ignores further switches
H_MIN = 1e-12  # s, relative to max(1, time): below it the flight cannot be integrated
GROW, SHRINK, SAFETY = 3.0, 0.2, 0.9
C_U = 2.0  # a step spans at most this many of the drag law's time scale |u| / |a| (see _drag_scale_step)
Q_U = 10.0  # scales u_floor; both calibrated on Table 2's flights (benchmarks/air_step_control.py)
LAND_SPAN = 2.0  # a step spans at most this many vacuum times to the ground (see _step_cap)

OK, BUFFER_FULL, STEP_UNDERFLOW, NO_BOUND = 0, 1, 2, 3
STATUS = ("ok", "knot buffer full", "step size underflow", "error bound above the tolerance")
WORK_SHAPE = (8, 6)  # 7 stage derivatives and one stage state


@register_jitable
def _norm3(a, b, c):
    return math.sqrt((a * a + b * b) + c * c)


@register_jitable
def vacuum_time_to_ground(z, vz, ground_z, g):
    """When z + vz t - g t^2/2 first reaches ``ground_z`` (g > 0): ``parabola.time_to_ground``'s
    cancellation-free form, scalar, for the kernels."""
    h = z - ground_z
    if h < 0.0:
        h = 0.0
    s = math.sqrt(vz * vz + 2.0 * g * h)
    if vz > 0.0:
        return (vz + s) / g
    return 2.0 * h / (s - vz) if s - vz > 0.0 else 0.0


@register_jitable
def horizon(m, kb, z, vz, ground_z):
    """An estimate of the flight time (not a bound): the vertical flight with a constant reference drag
    coefficient at the ground's density, rise (v_t/g) atan(vz/v_t) to the apex
    H = (v_t^2/2g) ln(1 + vz^2/v_t^2), fall (v_t/g) acosh(exp(g H'/v_t^2)) over the apex's height H' above the
    ground; the vacuum flight in the limit of no drag."""
    g = m.gravity
    cd = 0.5 if m.drag == SPHERE else (m.cd if m.drag == CONSTANT else m.table_cd[0])
    rho = m.rho_const
    if m.standard == 1:
        rho = m.p0 / (m.gas * m.t0)  # an estimate: sea-level density
    k = kb * rho * cd
    up = vz if vz > 0.0 else 0.0
    depth = z - ground_z if z > ground_z else 0.0
    if k <= 0.0:
        return vacuum_time_to_ground(z, vz, ground_z, g)
    vt = math.sqrt(g / k)
    rise = (vt / g) * math.atan(up / vt)
    apex = depth + (vt * vt / (2.0 * g)) * math.log1p((up / vt) * (up / vt))
    x = g * apex / (vt * vt)  # acosh(e^x) = x + ln(1 + sqrt(1 - e^-2x)), without overflow
    fall = (vt / g) * (x + math.log1p(math.sqrt(-math.expm1(-2.0 * x))))
    return rise + fall


@register_jitable
def _write_knot(knots, n, tau, work, ax, ay, az):
    """Knot ``n`` at ``tau``: the state in ``work[7]``, acceleration (ax, ay, az) on both sides."""
    knots[n, T] = tau
    for c in range(6):
        knots[n, X + c] = work[7, c]
    knots[n, A_OUT] = ax
    knots[n, A_OUT + 1] = ay
    knots[n, A_OUT + 2] = az
    knots[n, A_IN] = ax
    knots[n, A_IN + 1] = ay
    knots[n, A_IN + 2] = az


MARGIN, HEIGHT = 0, 1  # what _root follows along a step


@register_jitable
def _along(kind, m, kb, diameter, regime, knots, k, s, ground_z):
    """On step ``k`` at step time ``s``: the margin of ``regime`` (MARGIN) or the height above the ground
    (HEIGHT); positive before the crossing that ``_root`` looks for."""
    if kind == HEIGHT:
        return hermite.position(knots, k, 2, s) - ground_z
    x, y, z, vx, vy, vz = hermite.state(knots, k, s)
    ax, ay, az, margin = acceleration(m, kb, diameter, regime, x, y, z, vx, vy, vz)
    return margin


@register_jitable
def _root(kind, m, kb, diameter, regime, knots, k, ground_z, lo, f_lo, hi, f_hi):
    """(lo, hi) narrowed around the crossing of ``_along`` from f(lo) >= 0 to f(hi) < 0 by the Illinois
    method (regula falsi that halves the value kept at an end twice in a row: superlinear, never
    leaving the bracket), down to ROOT_WIDTH of step time."""
    side = 0
    for _ in range(ROOT_ITERATIONS):
        if hi - lo <= ROOT_WIDTH:
            break
        s = illinois_point(lo, f_lo, hi, f_hi)
        f = _along(kind, m, kb, diameter, regime, knots, k, s, ground_z)
        # A zero margin is inside at a segment's lower bound and outside at its upper one: it stays on the
        # lo side, so that hi is strictly outside (its regime differs) and lo the last point not beyond.
        lo, f_lo, hi, f_hi, side = illinois_keep(lo, f_lo, hi, f_hi, side, s, f, f >= 0.0)
    return lo, hi


@register_jitable
def illinois_point(lo, f_lo, hi, f_hi):
    """The Illinois method's next trial in [lo, hi]: the secant's root, or the midpoint if it falls outside."""
    s = 0.5 * (lo + hi)
    if f_lo != f_hi:
        t = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
        if lo < t and t < hi:
            s = t
    return s


@register_jitable
def illinois_keep(lo, f_lo, hi, f_hi, side, s, f, to_lo):
    """The bracket after the trial ``(s, f)``: s replaces lo if ``to_lo``, else hi; the value kept at the
    other end is halved when the same end moves twice in a row (``side``: the end that moved last)."""
    if to_lo:
        lo = s
        f_lo = f
        if side == -1:
            f_hi *= 0.5
        side = -1
    else:
        hi = s
        f_hi = f
        if side == 1:
            f_lo *= 0.5
        side = 1
    return lo, f_lo, hi, f_hi, side


@register_jitable
def _crossing(m, kb, diameter, regime, knots, k, s_out):
    """(lo, hi): step times bracketing where step ``k``'s dense output leaves ``regime``, its margin >= 0
    at lo and < 0 at hi; (-1, -1) if the dense output is inside at ``s_out`` and at the end (only a stage
    state strayed), (0, 0) if the step starts outside."""
    f_hi = _along(MARGIN, m, kb, diameter, regime, knots, k, s_out, 0.0)
    hi = s_out
    if f_hi >= 0.0:
        hi = 1.0
        f_hi = _along(MARGIN, m, kb, diameter, regime, knots, k, hi, 0.0)
        if f_hi >= 0.0:
            return -1.0, -1.0
    f_lo = _along(MARGIN, m, kb, diameter, regime, knots, k, 0.0, 0.0)
    if not f_lo >= 0.0:
        return 0.0, 0.0
    return _root(MARGIN, m, kb, diameter, regime, knots, k, 0.0, 0.0, f_lo, hi, f_hi)


@register_jitable
def _interpolation_gap(knots, n, h, ax1, ay1, az1, work):
    """Largest gap between the quintic and the quartic without the end acceleration on the trial step
    from knot n-1 to the state in ``work[7]``: 0.01728 |A1 - A0 + 12 D1 - 6 D2| in step-time units, with
    D1 = X1 - X0 - V0 - A0/2, D2 = V1 - V0 - A0 (X = x, V = h v, A = h^2 a; the quartic matches x0, v0,
    a0, x1, v1, and the two differ by a multiple of s^3 (1 - s)^2, largest at s = 3/5)."""
    total = 0.0
    a1 = (ax1, ay1, az1)
    for c in range(3):
        x0 = knots[n - 1, X + c]
        hv0 = h * knots[n - 1, V + c]
        hha0 = (h * h) * knots[n - 1, A_OUT + c]
        d1 = ((work[7, c] - x0) - hv0) - 0.5 * hha0
        d2 = (h * work[7, 3 + c] - hv0) - hha0
        q = (((h * h) * a1[c] - hha0) + 12.0 * d1) - 6.0 * d2
        total += q * q
    return 0.01728 * math.sqrt(total)


@register_jitable
def _drag_scale_step(m, regime, knots, k, tol_p, t_h):
    """The longest step from knot ``k`` that resolves the drag law: C_U (|u| + u_floor) / |a|.

    The drag |u| u of the relative velocity u = v - w is analytic but for |u| = 0: along a flight
    u(t) ~ u0 + a t, so |u| / |a| is the distance in time to that (complex) singularity. A step longer
    than that distance is not in the asymptotic regime of the Dormand-Prince estimate, which then
    misjudges its error by factors of 10-100 (near the apex of a steep throw, where |u| is smallest).
    u_floor: below it the drag is too small to matter, k u_floor^3 t_h / g = Q_U THETA_ACC tol_p (the
    velocity drag can change over the time u/g around the slowest point, times the lever t_h, a scale
    that Q_U calibrates), k the drag factor |a + g e_z| / |u|^2 here; without drag, no limit."""
    wx, wy = wind_at(m, regime[1], knots[k, X + 2] + m.vent_altitude)
    ux = knots[k, V] - wx
    uy = knots[k, V + 1] - wy
    uz = knots[k, V + 2]
    ax = knots[k, A_OUT]
    ay = knots[k, A_OUT + 1]
    az = knots[k, A_OUT + 2]
    u2 = (ux * ux + uy * uy) + uz * uz
    drag = _norm3(ax, ay, az + m.gravity)
    a = _norm3(ax, ay, az)
    if not (drag > 0.0 and u2 > 0.0 and a > 0.0):
        return math.inf
    k_drag = drag / u2
    u_floor = ((Q_U * THETA_ACC) * tol_p * m.gravity / (k_drag * t_h)) ** (1.0 / 3.0)
    return C_U * (math.sqrt(u2) + u_floor) / a


@register_jitable
def _step_cap(m, regime, knots, k, ground_z, tol_p, t_h):
    """The longest step from knot ``k``: the drag law's scale, and LAND_SPAN vacuum times to the ground
    (plus a thousandth of the horizon, so a knot just above the ground still steps): a step far beyond the
    landing would evaluate the held formulas far outside their regime, where the zone's (r/R)^2 grows
    without bound and the ISA's temperature turns negative (a NaN the compiled step rejects, an exception
    in Python)."""
    h = _drag_scale_step(m, regime, knots, k, tol_p, t_h)
    t_vac = vacuum_time_to_ground(knots[k, X + 2], knots[k, V + 2], ground_z, m.gravity)
    h_land = LAND_SPAN * t_vac + 1e-3 * t_h
    return h_land if h_land < h else h


@register_jitable
def _integrate(m, kb, diameter, x, y, z, vx, vy, vz, ground_z, tol_p, t_h, knots, work):
    """One attempt at the flight with position tolerance ``tol_p`` over horizon ``t_h``.
    Returns (status, knots used, landing time, accumulated error bound at landing, interpolation
    estimate of the landing step, horizontal and vertical landing speed, right-hand-side evaluations)."""
    cap = knots.shape[0]
    work[7, 0] = x
    work[7, 1] = y
    work[7, 2] = z
    work[7, 3] = vx
    work[7, 4] = vy
    work[7, 5] = vz
    regime = regime_of(m, diameter, x, y, z, vx, vy, vz)
    ax, ay, az, margin = acceleration(m, kb, diameter, regime, x, y, z, vx, vy, vz)
    evals = 1
    _write_knot(knots, 0, 0.0, work, ax, ay, az)
    n = 1
    if z < ground_z or (z == ground_z and vz <= 0.0):
        return OK, n, 0.0, 0.0, 0.0, math.sqrt(vx * vx + vy * vy), vz, evals
    for c in range(3):  # rows 0..6 of work: the stage derivatives (velocity, acceleration)
        work[0, c] = knots[0, V + c]
        work[0, 3 + c] = knots[0, A_OUT + c]
    tau = 0.0
    h = 0.1 * t_h
    sx = 0.0
    sv = 0.0
    stv = 0.0
    check = True
    redo = False  # this attempt ends at a located crossing; then the regime becomes next_regime
    next_regime = regime
    h_resume = h
    retries = 0
    h_cap = _step_cap(m, regime, knots, 0, ground_z, tol_p, t_h)
    while True:
        if h > h_cap:
            h = h_cap
        if n >= cap:
            return BUFFER_FULL, n, tau, 0.0, 0.0, 0.0, 0.0, evals
        if not h >= H_MIN * (tau if tau > 1.0 else 1.0):
            return STEP_UNDERFLOW, n, tau, 0.0, 0.0, 0.0, 0.0, evals
        t_end = tau + h
        h = t_end - tau  # the step the stored times really span
        first_out = 2.0
        for s in range(1, 7):  # stage s's state in work[7]; at s = 6 it is the 5th-order solution
            for c in range(6):
                acc = 0.0
                for j in range(s):
                    acc += A[s, j] * work[j, c]
                work[7, c] = knots[n - 1, X + c] + h * acc
            ax, ay, az, margin = acceleration(m, kb, diameter, regime, work[7, 0], work[7, 1], work[7, 2],
                                              work[7, 3], work[7, 4], work[7, 5])
            work[s, 0] = work[7, 3]
            work[s, 1] = work[7, 4]
            work[s, 2] = work[7, 5]
            work[s, 3] = ax
            work[s, 4] = ay
            work[s, 5] = az
            if not margin >= 0.0 and C[s] < first_out:  # NaN counts as outside
                first_out = C[s]
        evals += 6
        dx2 = 0.0
        dv2 = 0.0
        for c in range(6):
            acc = 0.0
            for j in range(7):
                acc += E[j] * work[j, c]
            d = h * acc
            if c < 3:
                dx2 += d * d
            else:
                dv2 += d * d
        dx = math.sqrt(dx2)
        dv = math.sqrt(dv2)
        weight = t_h - t_end
        if weight < 0.0:
            weight = 0.0
        gap = _interpolation_gap(knots, n, h, ax, ay, az, work)
        ratio = (dx + weight * dv) / (THETA_ACC * tol_p * h / t_h)
        r_gap = gap / (THETA_INT * tol_p)
        if r_gap > ratio:
            ratio = r_gap
        if not ratio <= 1.0:  # rejected (NaN too)
            f = SHRINK
            if ratio < math.inf and ratio == ratio:
                f = SAFETY * ratio ** -0.25
                if f < SHRINK:
                    f = SHRINK
            h = h * f
            redo = False
            check = True
            continue
        grow = GROW
        if ratio > (SAFETY / GROW) ** 4:
            grow = SAFETY * ratio ** -0.25
        _write_knot(knots, n, t_end, work, ax, ay, az)  # the trial knot
        s_land_max = 1.0
        if check and first_out <= 1.0:
            lo, hi = _crossing(m, kb, diameter, regime, knots, n - 1, first_out)
            if lo >= 0.0:
                if hermite.position(knots, n - 1, 2, lo) >= ground_z:  # the crossing comes before any landing
                    lo_x, lo_y, lo_z, lo_vx, lo_vy, lo_vz = hermite.state(knots, n - 1, hi)
                    after = regime_of(m, diameter, lo_x, lo_y, lo_z, lo_vx, lo_vy, lo_vz)
                    if lo * h > H_MIN * (tau if tau > 1.0 else 1.0):
                        h_resume = h
                        h = lo * h
                        next_regime = after
                        redo = True
                        check = False
                        continue
                    # the state leaves the regime at once: hold the new one from the start
                    retries += 1
                    if retries > SWITCH_RETRIES:
                        check = False
                    regime = after
                    ax, ay, az, margin = acceleration(m, kb, diameter, regime, knots[n - 1, X], knots[n - 1, X + 1],
                                                      knots[n - 1, X + 2], knots[n - 1, V], knots[n - 1, V + 1],
                                                      knots[n - 1, V + 2])
                    evals += 1
                    knots[n - 1, A_OUT] = ax
                    knots[n - 1, A_OUT + 1] = ay
                    knots[n - 1, A_OUT + 2] = az
                    work[0, 3] = ax
                    work[0, 4] = ay
                    work[0, 5] = az
                    h_cap = _step_cap(m, regime, knots, n - 1, ground_z, tol_p, t_h)
                    continue
                s_land_max = lo
        if work[7, 2] < ground_z or s_land_max < 1.0:
            f_end = hermite.position(knots, n - 1, 2, s_land_max) - ground_z
            lo_l, s_land = _root(HEIGHT, m, kb, diameter, regime, knots, n - 1, ground_z, 0.0,
                                 knots[n - 1, X + 2] - ground_z, s_land_max, f_end)
            tau_land = tau + s_land * h
            lvx = hermite.velocity(knots, n - 1, 0, s_land)
            lvy = hermite.velocity(knots, n - 1, 1, s_land)
            lvz = hermite.velocity(knots, n - 1, 2, s_land)
            bound = (sx + dx) + (tau_land * sv - stv)
            return OK, n + 1, tau_land, bound, gap, math.sqrt(lvx * lvx + lvy * lvy), lvz, evals
        sx += dx
        sv += dv
        stv += t_end * dv
        n += 1
        tau = t_end
        retries = 0
        check = True
        if redo:
            regime = next_regime
            ax, ay, az, margin = acceleration(m, kb, diameter, regime, work[7, 0], work[7, 1], work[7, 2],
                                              work[7, 3], work[7, 4], work[7, 5])
            evals += 1
            knots[n - 1, A_OUT] = ax
            knots[n - 1, A_OUT + 1] = ay
            knots[n - 1, A_OUT + 2] = az
            redo = False
            grow = h_resume / h
        for c in range(3):
            work[0, c] = knots[n - 1, V + c]
            work[0, 3 + c] = knots[n - 1, A_OUT + c]
        h = h * grow
        h_cap = _step_cap(m, regime, knots, n - 1, ground_z, tol_p, t_h)


@register_jitable
def fly(m, diameter, density, x, y, z, vx, vy, vz, ground_z, tolerance, knots, work):
    """The flight from the anchor state (x, y, z, vx, vy, vz) to the ground plane ``ground_z``, every
    position within ``tolerance`` of the exact solution, landing point included.

    Writes the knots into ``knots`` (shape (capacity, hermite.WIDTH)); ``work`` has shape WORK_SHAPE.
    Returns (status, knots used, landing time after the anchor, error bound on the landing point,
    right-hand-side evaluations). The landing state is the dense output at the landing time
    (``hermite.state_at``), its height ``ground_z`` to rounding."""
    kb = ballistic_factor(density, diameter)
    t_h = 1.2 * horizon(m, kb, z, vz, ground_z) + 1e-3
    t_vac = vacuum_time_to_ground(z, vz, ground_z, m.gravity)
    vz_imp = vz - m.gravity * t_vac
    cot = 0.0
    if vz_imp < 0.0:
        cot = math.sqrt(vx * vx + vy * vy) / -vz_imp
    evals = 0
    status = OK
    n = 0
    tau_land = 0.0
    bound = math.inf
    for attempt in range(ATTEMPTS):
        cot_used = cot if cot < COT_MAX else COT_MAX
        tol_p = tolerance / (1.0 + cot_used)
        status, n, tau_land, acc, gap, vh, vzl, ev = _integrate(m, kb, diameter, x, y, z, vx, vy, vz, ground_z,
                                                               tol_p, t_h, knots, work)
        evals += ev
        if status != OK:
            return status, n, tau_land, math.inf, evals
        cot_land = COT_MAX
        if vzl < 0.0 and vh < COT_MAX * -vzl:
            cot_land = vh / -vzl
        bound = (acc + gap) * (1.0 + cot_land)
        if bound <= THETA * tolerance:
            return OK, n, tau_land, bound, evals
        if tau_land > t_h:
            t_h = 1.25 * tau_land
        if cot_land > cot:
            cot = 1.1 * cot_land
    return (OK if bound <= tolerance else NO_BOUND), n, tau_land, bound, evals


# Without numba's reference counting: the model's arrays would otherwise be counted in and out at every
# call of every helper (the helpers are not inlined), which costs more than the arithmetic.
fly_compiled = njit(cache=True, error_model="numpy", _nrt=False)(fly)


@njit(cache=True, error_model="numpy")
def fly_many(m, diameter, density, p, v, ground_z, tolerance, capacity):
    """``fly`` for every row of ``p``, ``v`` (shape (n, 3)), one knot buffer reused: arrays of status,
    landing time, landing point (n, 3), landing velocity (n, 3), error bound, steps, evaluations."""
    count = p.shape[0]
    knots = np.empty((capacity, WIDTH))
    work = np.empty(WORK_SHAPE)
    status = np.empty(count, np.int64)
    tau = np.empty(count)
    land_p = np.empty((count, 3))
    land_v = np.empty((count, 3))
    bound = np.empty(count)
    steps = np.empty(count, np.int64)
    evals = np.empty(count, np.int64)
    for i in range(count):
        st, n, t, b, ev = fly_compiled(m, diameter[i], density[i], p[i, 0], p[i, 1], p[i, 2], v[i, 0], v[i, 1],
                                       v[i, 2], ground_z, tolerance, knots, work)
        status[i] = st
        tau[i] = t
        bound[i] = b
        steps[i] = n - 1
        evals[i] = ev
        s = hermite.state_at(knots, n, t)
        for c in range(3):
            land_p[i, c] = s[c]
            land_v[i, c] = s[3 + c]
    return status, tau, land_p, land_v, bound, steps, evals
