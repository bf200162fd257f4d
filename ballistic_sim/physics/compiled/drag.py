"""Compiled kernels of flight in air (``physics/flight/drag.py``): the Python model's flights, compiled.

The compiled engine always advances a bomb from its current anchor (the state of its last event), so a
bomb needs one flight at a time: ``DragFlights`` keeps, per bomb, the dense output of the flight from
its current anchor (the knots, ``physics/air/hermite.py``), the anchor it was flown from and its landing
time. Knots live in one pool: each new flight is written at its top, whatever its length (a bomb at
terminal speed may need hundreds of steps, a Table 2 bomb ~8), and a bomb's old flights are left
behind (a run flies ~1.6 flights per bomb). Any kernel handed an anchor that is not the stored one flies it (``flown``): a bomb's first
question after a burst or a collision (its landing, ``handlers.schedule_deposit``) flies its new
trajectory, so nothing in the event loop knows about flights. Each anchor is flown exactly as the
Python model flies it (``needs_drag``, then ``air.flight.fly`` or the exact parabola as a one-step
flight), and advancing, landing and contacts read the same dense output with the same functions, so
the two engines give the same events bit for bit.

Contacts are ``air.contact.contact_time`` on the two dense outputs, from the elapsed times ``ei``, ``ej``
of the two states on their flights (the seam passes them: a state alone does not say where on its
flight it lies). The all-pairs filter ``contact_possible`` is a rigorous bound, not a sample: on each
step the dense output's second derivative is a cubic whose Bernstein control points bound it, so a
flight leaves the parabola through any of its states (same position and velocity, acceleration -g)
by at most ``acc * tau^2 / 2`` after ``tau``, ``acc`` being the largest |x'' + g e_z| over its control
points (``_deviation_rate``, 0 for a flight that is the exact parabola). Two bombs then stay
farther apart than ``sigma`` wherever their local parabolas' straight relative motion (in the frame
falling with gravity) keeps more than ``sigma + (acc_i + acc_j) tau^2 / 2`` between them; the test
checks that on four windows of the horizon.

The cells (``cells.py``) get the same bound as lines: each bomb's ``frame_line`` is the line of the
parabola through its *line state* (its anchor, or where it was last relined), which it stays within
``skin`` of until ``line_ends`` (acc d^2/2 = skin, acc its flight's largest bound from that state's step
to the landing); there the engine relines it (``reline``) from its true state.

Failures cannot raise inside the loop: a flight that needs more knots than the pool has left or whose
step size underflows is recorded in ``tally`` (and the bomb lands at once); the engine then runs again
with a pool 4x larger, or raises ``FlightError`` as the Python model.
"""
from __future__ import annotations

import math
import sys
from typing import Any, NamedTuple

import numpy as np
from numba import njit

from ..air import contact, hermite
from ..air.envelope import needs_drag
from ..air.flight import BUFFER_FULL, STEP_UNDERFLOW, WORK_SHAPE, fly
from ..air.hermite import A_IN, A_OUT, T, V, WIDTH, X
from ..ground import FlatGround
from . import models, parabola
from .kernels import FLAT, INLINE

# tally: flights each way, the first failure, its bomb and the pool's free rows then; the pool's top
DRAG, PARABOLA, STATUS, FAILED, FAILED_ROOM, TOP = 0, 1, 2, 3, 4, 5
# The knot pool at first: rows per bomb and more (Table 2 at 1e-3 m flies ~12 knots per bomb, collisions
# included, one micro-bomb at its terminal speed a few hundred); a run that fills it is run again with 4x.
POOL_PER_BOMB, POOL_BASE = 16, 1 << 16
WINDOWS = (0.125, 0.25, 0.5, 1.0)  # contact_possible: ends of its windows, as fractions of the horizon
ROUNDING = 1e-9  # contact_possible's relative margin for the rounding of states and distances


class DragFlights(NamedTuple):
    """Per-bomb current flights in air, for one compiled run (see the module doc)."""

    gravity: float
    air: Any  # air.model.AirModel
    tolerance: float
    ground_z: float
    skin: float  # m: how far a bomb may stray from its cells' line before it is relined (cells only)
    diameter: np.ndarray  # (N,)
    density: np.ndarray  # (N,)
    knots: np.ndarray  # (rows, hermite.WIDTH): the knot pool; bomb i's current flight is rows start[i] +
    start: np.ndarray  # (N,) [0, count[i]) (flights are appended at the top; the last row is a failed one's)
    count: np.ndarray  # (N,) knots used
    anchor: np.ndarray  # (N, 6): the anchor each flight was flown from (NaN: none yet)
    landing: np.ndarray  # (N,) landing time after the anchor
    acc: np.ndarray  # (N,) the flight's bound on |x'' + g e_z| (contact_possible)
    step_acc: np.ndarray  # (rows,): the same bound, step by step (the pool's rows)
    later_acc: np.ndarray  # (rows,): its largest from each step to the landing
    memo: np.ndarray  # (N, 7): the last state ``advance`` gave out and its time on the flight
    line: np.ndarray  # (N, 7): the time on the flight and the state its cells' line starts from
    work: np.ndarray  # the integrator's work array
    cwork: np.ndarray  # the contact search's
    tally: np.ndarray  # int64: DRAG, PARABOLA, STATUS, FAILED, FAILED_ROOM, TOP

    @classmethod
    def of(cls, drag, rows: int = 0, skin: float = 0.0) -> "DragFlights":
        """Storage for a run of the Python model ``drag`` (a ``flight.drag.Drag``: its air, tolerance,
        ground and bombs) with a pool of ``rows`` knots (0: ``pool_rows``) and the cells' ``skin``."""
        n = len(drag.diameter)
        rows = rows or pool_rows(n)
        return cls(drag.gravity, drag.air, drag.tolerance, drag.ground_z, float(skin), drag.diameter, drag.density,
                   np.zeros((rows, WIDTH)), np.zeros(n, np.int64), np.zeros(n, np.int64), np.full((n, 6), np.nan),
                   np.zeros(n), np.zeros(n), np.zeros(rows), np.zeros(rows), np.full((n, 7), np.nan),
                   np.full((n, 7), np.nan), np.empty(WORK_SHAPE), np.empty(contact.WORK_SHAPE),
                   np.array([0, 0, 0, -1, 0, 0], np.int64))

    def counts(self) -> dict:
        return {"flights_drag": int(self.tally[DRAG]), "flights_parabola": int(self.tally[PARABOLA])}


def pool_rows(n: int) -> int:
    """The knot pool a run of ``n`` bombs starts with."""
    return POOL_PER_BOMB * n + POOL_BASE


@njit(**INLINE)
def _room(f):
    """Where the next flight is written: the pool's free rows (its last row kept for a failed flight)."""
    return f.knots[f.tally[TOP]:f.knots.shape[0] - 1]


@njit(**INLINE)
def _knots(f, i):
    """Bomb i's current flight: its rows of the pool."""
    return f.knots[f.start[i]:f.start[i] + f.count[i]]


@njit(**FLAT)
def _vacuum_flight(f, i, s):
    """``flight.drag.vacuum_flight``: the exact parabola from ``s`` to the ground, one step, written at
    the pool's top: (status, knots, landing time)."""
    k = _room(f)
    tau = parabola.time_to_ground(s[2], s[5], f.ground_z, f.gravity)
    end = parabola.advance(f, i, s, tau)
    rows = 2 if tau > 0.0 else 1
    if k.shape[0] < rows:
        return BUFFER_FULL, 0, 0.0
    for r in range(rows):
        for c in range(WIDTH):
            k[r, c] = 0.0
        q = s if r == 0 else end
        k[r, T] = 0.0 if r == 0 else tau
        for c in range(3):
            k[r, X + c] = q[c]
            k[r, V + c] = q[3 + c]
        k[r, A_OUT + 2] = -f.gravity
        k[r, A_IN + 2] = -f.gravity
    return 0, rows, tau  # OK


@njit(**FLAT)
def _deviation_rates(knots, n, g, out, later):
    """Per step, max |x'' + g e_z| over the Bernstein control points of the spline's second derivative
    (into ``out``), and its largest from each step on (into ``later``); returns the largest."""
    top = 0.0
    for k in range(n - 1):
        h = knots[k + 1, T] - knots[k, T]
        scale = 20.0 / (h * h)
        bx = hermite.control_points(knots, k, 0)
        by = hermite.control_points(knots, k, 1)
        bz = hermite.control_points(knots, k, 2)
        step = 0.0
        for m in range(4):
            ax = scale * ((bx[m + 2] - 2.0 * bx[m + 1]) + bx[m])
            ay = scale * ((by[m + 2] - 2.0 * by[m + 1]) + by[m])
            az = scale * ((bz[m + 2] - 2.0 * bz[m + 1]) + bz[m]) + g
            a = math.sqrt(ax * ax + ay * ay + az * az)
            step = a if a > step else step
        out[k] = step
        top = step if step > top else top
    rest = 0.0
    for k in range(n - 2, -1, -1):
        rest = out[k] if out[k] > rest else rest
        later[k] = rest
    return top


@njit(**INLINE)
def _is_anchor(a, i, s):
    return (a[i, 0] == s[0] and a[i, 1] == s[1] and a[i, 2] == s[2] and a[i, 3] == s[3] and a[i, 4] == s[4]
            and a[i, 5] == s[5])


@njit(**INLINE)
def flown(f, i, s):
    """Make bomb i's stored flight the one from anchor ``s`` (flying it unless it is already): the check
    inline, the flying a call (the hot path asks about stored flights, millions of times a run)."""
    if not _is_anchor(f.anchor, i, s):
        _fly(f, i, s)


@njit(**FLAT)
def _fly(f, i, s):
    x, y, z, vx, vy, vz = s
    d, rho = f.diameter[i], f.density[i]
    if needs_drag(f.air, d, rho, x, y, z, vx, vy, vz, f.ground_z, f.tolerance):
        status, n, tau, bound, evals = fly(f.air, d, rho, x, y, z, vx, vy, vz, f.ground_z, f.tolerance,
                                           _room(f), f.work)
        f.tally[DRAG] += 1
    else:
        status, n, tau = _vacuum_flight(f, i, s)
        f.tally[PARABOLA] += 1
    return _keep(f, i, s, status, n, tau)


@njit(**FLAT)
def _keep(f, i, s, status, n, tau):
    """Bomb i's flight from anchor ``s`` is the ``n`` knots just written at the pool's top, landing ``tau``
    after it; a flight the integrator could not complete (``status``) is recorded instead, and lands at
    once from the pool's last row (the run ends soon and is run again with a larger pool, or refused).
    Returns False for such a flight."""
    at = f.tally[TOP]
    ok = not (status == BUFFER_FULL or status == STEP_UNDERFLOW)
    if ok:
        f.tally[TOP] = at + n
    else:
        if f.tally[STATUS] == 0:
            f.tally[STATUS], f.tally[FAILED], f.tally[FAILED_ROOM] = status, i, f.knots.shape[0] - 1 - at
        at, n, tau = f.knots.shape[0] - 1, 1, 0.0
        for c in range(WIDTH):
            f.knots[at, c] = 0.0
        for c in range(3):
            f.knots[at, X + c] = s[c]
            f.knots[at, V + c] = s[3 + c]
    f.start[i], f.count[i], f.landing[i] = at, n, tau
    f.acc[i] = _deviation_rates(f.knots[at:at + n], n, f.gravity, f.step_acc[at:at + n], f.later_acc[at:at + n])
    f.memo[i, 6] = math.nan
    f.line[i, 0] = 0.0
    for c in range(6):
        f.anchor[i, c] = s[c]
        f.line[i, 1 + c] = s[c]
    return ok


# -- the flight-model interface (models.py) -------------------------------------------------------
@njit(**INLINE)
def advance(flight, i, s, dt):
    flown(flight, i, s)
    m = flight.memo
    if m[i, 6] != dt:  # every partner is advanced to the same instant for each bomb of a burst
        x = hermite.state_at(_knots(flight, i), flight.count[i], dt)
        for c in range(6):
            m[i, c] = x[c]
        m[i, 6] = dt
    return m[i, 0], m[i, 1], m[i, 2], m[i, 3], m[i, 4], m[i, 5]


@njit(**INLINE)
def landing_on_plane(flight, ground, i, s):
    """The flight ends on the flat ground ``flight.ground_z`` (checked equal to ``ground.z`` when built)."""
    flown(flight, i, s)
    return flight.landing[i], 0


@njit(**INLINE)
def _shared_end(flight, i, ei, j, ej, horizon):
    return min(horizon, flight.landing[i] - ei, flight.landing[j] - ej)


@njit(**INLINE)
def contact_time(flight, i, si, ei, j, sj, ej, sigma, horizon):
    """``Drag.contact_times`` for one pair: the states lie ``ei``, ``ej`` after the anchors. The rigorous
    filter first (its False means inf), so that the cells' candidates skip the search as all pairs do;
    the search runs on the lower id's time axis, so that a pair's root does not depend on which of the
    two a broad phase tests against the other."""
    if not contact_possible(flight, i, si, ei, j, sj, ej, sigma, horizon):
        return math.inf
    if j < i:
        return _search(flight, j, ej, i, ei, sigma, horizon) - ej
    return _search(flight, i, ei, j, ej, sigma, horizon) - ei


@njit(**INLINE)
def _search(flight, i, ei, j, ej, sigma, horizon):
    end = ei + _shared_end(flight, i, ei, j, ej, horizon)
    return contact.contact_time(_knots(flight, i), flight.count[i], _knots(flight, j), flight.count[j], ei - ej, ei, end,
                                sigma, flight.cwork, flight.tolerance)


@njit(**INLINE)
def _apart(drx, dry, drz, dvx, dvy, dvz, sigma, off, ev, spread, h):
    """True if |dr + dv tau| > sigma + off + ev tau + spread tau^2 for every tau in [0, h]: checked on
    the windows of WINDOWS, each with the closest approach of the straight line in it and the radius at
    its end (so True is a proof; False may be a false alarm)."""
    vv = dvx * dvx + dvy * dvy + dvz * dvz
    rv = drx * dvx + dry * dvy + drz * dvz
    t_min = -rv / vv if vv > 0.0 else 0.0
    slack = ROUNDING * (sigma + math.sqrt(drx * drx + dry * dry + drz * drz) + math.sqrt(vv) * h)
    lo = 0.0
    for w in WINDOWS:
        hi = w * h
        tc = t_min if t_min < hi else hi
        tc = tc if tc > lo else lo
        ex, ey, ez = drx + dvx * tc, dry + dvy * tc, drz + dvz * tc
        reach = sigma + off + ev * hi + spread * hi * hi + slack
        if ex * ex + ey * ey + ez * ez <= reach * reach:
            return False
        lo = hi
    return True


@njit(**INLINE)
def _knot_parabola(knots, k, e, u, g):
    """Position at pair time ``u`` of the parabola through knot ``k`` (flight time ``e`` = pair time 0)."""
    d = u - (knots[k, T] - e)
    return (knots[k, X] + knots[k, V] * d, knots[k, X + 1] + knots[k, V + 1] * d,
            (knots[k, X + 2] + knots[k, V + 2] * d) - 0.5 * g * d * d), d


@njit(**FLAT)
def _stepwise_possible(ki_, ni, acc_i, later_i, ei, kj_, nj, acc_j, later_j, ej, sigma, h, g):
    """The windowed test (module doc): over each stretch of [0, h] (pair time) where neither flight
    changes step, both bombs lie within step_acc d^2 / 2 of the parabolas through their steps' first
    knots, whose difference moves in a straight line; False if every stretch keeps them apart, or
    once the pair is too far apart to meet in the time left (their relative acceleration is at most
    the sum of the flights' largest step_acc from their current steps on, ``later``: gravity cancels).
    (The two flights' arrays, not the model: a call passes every field of what it is given.)"""
    if ni < 2 or nj < 2:
        return True
    ki, _ = hermite.step_at(ki_, ni, ei)
    kj, _ = hermite.step_at(kj_, nj, ej)
    u0 = 0.0
    while True:
        end_i = ki_[ki + 1, T] - ei
        end_j = kj_[kj + 1, T] - ej
        u1 = min(end_i, end_j, h)
        pi0, di0 = _knot_parabola(ki_, ki, ei, u0, g)
        pj0, dj0 = _knot_parabola(kj_, kj, ej, u0, g)
        pi1, di = _knot_parabola(ki_, ki, ei, u1, g)
        pj1, dj = _knot_parabola(kj_, kj, ej, u1, g)
        ax, ay, az = pi0[0] - pj0[0], pi0[1] - pj0[1], pi0[2] - pj0[2]
        wx, wy, wz = (pi1[0] - pj1[0]) - ax, (pi1[1] - pj1[1]) - ay, (pi1[2] - pj1[2]) - az
        ww = wx * wx + wy * wy + wz * wz
        q = -(ax * wx + ay * wy + az * wz) / ww if ww > 0.0 else 0.0
        q = 0.0 if q < 0.0 else (1.0 if q > 1.0 else q)
        ex, ey, ez = ax + wx * q, ay + wy * q, az + wz * q
        slack = ROUNDING * (sigma + math.sqrt(ax * ax + ay * ay + az * az) + math.sqrt(ww))
        reach = sigma + 0.5 * (acc_i[ki] * di * di + acc_j[kj] * dj * dj) + slack
        if ex * ex + ey * ey + ez * ez <= reach * reach:
            return True
        # the time left: from u0 on, the two stay within off + ev tau + spread tau^2 of the parabolas
        # through their (parabolas') states at u0, which are within off and ev of the numeric ones
        vx = ki_[ki, V] - kj_[kj, V]
        vy = ki_[ki, V + 1] - kj_[kj, V + 1]
        vz = (ki_[ki, V + 2] - g * di0) - (kj_[kj, V + 2] - g * dj0)
        off = 0.5 * (acc_i[ki] * di0 * di0 + acc_j[kj] * dj0 * dj0)
        ev = acc_i[ki] * di0 + acc_j[kj] * dj0
        if _apart(ax, ay, az, vx, vy, vz, sigma, off, ev, 0.5 * (later_i[ki] + later_j[kj]), h - u0):
            return False
        if u1 >= h:
            return False
        if end_i <= u1 and ki + 2 < ni:
            ki += 1
        if end_j <= u1 and kj + 2 < nj:
            kj += 1
        if end_i > u1 and end_j > u1:
            return True  # no step ended before h: cannot happen; stay conservative
        u0 = u1


@njit(**INLINE)
def contact_possible(flight, i, si, ei, j, sj, ej, sigma, horizon):
    """False only where ``contact_time`` is inf (see the module doc for the bounds): the whole horizon
    against the flights' largest deviation first (cheap), then stretch by stretch."""
    h = _shared_end(flight, i, ei, j, ej, horizon)
    h = h if h > 0.0 else 0.0
    if _apart(si[0] - sj[0], si[1] - sj[1], si[2] - sj[2], si[3] - sj[3], si[4] - sj[4], si[5] - sj[5], sigma,
              0.0, 0.0, 0.5 * (flight.acc[i] + flight.acc[j]), h):
        return False
    si_, sj_ = flight.start[i], flight.start[j]
    ni, nj = flight.count[i], flight.count[j]
    return _stepwise_possible(flight.knots[si_:si_ + ni], ni, flight.step_acc[si_:si_ + ni],
                              flight.later_acc[si_:si_ + ni], ei, flight.knots[sj_:sj_ + nj], nj,
                              flight.step_acc[sj_:sj_ + nj], flight.later_acc[sj_:sj_ + nj], ej, sigma,
                              h, flight.gravity)


@njit(**INLINE)
def meets_again(flight):
    """``Drag.meets_again``: drag can bring a pair that just collided together again."""
    return True


@njit(**INLINE)
def resting_bounce(flight, dist, sigma):
    """``Drag.resting_bounce``: a contact at the resting depth bounces."""
    return contact.resting_bounce(dist, sigma, flight.tolerance)


@njit(**INLINE)
def frame_line(flight, i, t0, s, T):
    """The line of the parabola through the bomb's line state (``line``: its anchor, or where it was last
    relined) in the cells' frame: the centre of the envelope (module doc), written from ``t0``."""
    flown(flight, i, s)
    q = flight.line[i]
    e = q[0]
    a, w = parabola.frame_line(flight, i, t0 + e, (q[1], q[2], q[3], q[4], q[5], q[6]), T)
    return (a[0] - w[0] * e, a[1] - w[1] * e, a[2] - w[2] * e), w  # as a line from the anchor's time t0


@njit(**INLINE)
def line_ends(flight, i, s):
    """When the deviation bound from the line state, ``A d^2 / 2`` with A the flight's largest
    ``step_acc`` from that state's step to the landing, reaches the skin."""
    flown(flight, i, s)
    e = flight.line[i, 0]
    k, _ = hermite.step_at(_knots(flight, i), flight.count[i], e)
    a = flight.later_acc[flight.start[i] + k] if flight.count[i] > 1 else 0.0
    return e + math.sqrt(2.0 * flight.skin / a) if a > 0.0 else math.inf


@njit(**INLINE)
def reline(flight, i, s, e):
    x = advance(flight, i, s, e)
    q = flight.line[i]
    q[0] = e
    for c in range(6):
        q[1 + c] = x[c]


# -- landing on a DEM: each new anchor flown onto it (terrain/flight_landing.fly_onto) --------------------
from ...terrain import flight_landing  # noqa: E402  (this block's imports kept apart from the above)
from ...terrain.ground import DemGround, encode  # noqa: E402
from ...terrain.landing import land  # noqa: E402


@njit(**INLINE)
def landing_on_dem(flight, ground, i, s):
    """``flight.drag.landing_on_dem`` for one bomb: ``(tau, where)``. A new anchor is flown here, onto the
    DEM (its floors depend on the DEM, which ``_fly`` does not know), as the Python model flies it: the
    engines ask a bomb's landing first after each new anchor, before any other question about it."""
    return _land_on_dem(flight, ground, i, s)


@njit(**FLAT)
def _land_on_dem(f, g, i, s):
    x, y, z, vx, vy, vz = s
    d, rho = f.diameter[i], f.density[i]
    new = not _is_anchor(f.anchor, i, s)
    if not needs_drag(f.air, d, rho, x, y, z, vx, vy, vz, f.ground_z, f.tolerance):  # the exact parabola
        if new:
            status, n, tau_end = _vacuum_flight(f, i, s)
            f.tally[PARABOLA] += 1
            _keep(f, i, s, status, n, tau_end)
        tau, ci, cj, kind = land(g.heights, g.tile_top, g.x0, g.y0, g.dx, g.dy, g.fall_z, x, y, z, vx, vy, vz,
                                 f.gravity)
    elif new:
        status, n, tau_end, tau, ci, cj, kind, bound, evals = flight_landing.fly_onto(
            f.air, d, rho, x, y, z, vx, vy, vz, f.ground_z, f.tolerance, g.heights, g.tile_top, g.x0, g.y0, g.dx, g.dy,
            g.fall_z, _room(f), f.work)
        f.tally[DRAG] += 1
        if not _keep(f, i, s, status, n, tau_end):
            tau = 0.0
    else:  # asked again: the same search on the same flight
        found, tau, ci, cj, kind, k, sk = flight_landing.contact(
            g.heights, g.tile_top, g.x0, g.y0, g.dx, g.dy, g.fall_z, _knots(f, i), f.count[i], f.landing[i],
            flight_landing.RESOLUTION * f.tolerance)
    return tau, encode(ci, cj, kind, g.heights.shape[1] - 1)


models.FLIGHT[DragFlights] = sys.modules[__name__]
models.LANDING[(DragFlights, FlatGround)] = landing_on_plane
models.LANDING[(DragFlights, DemGround)] = landing_on_dem
