"""When two integrated bombs first touch: the earliest root of |dr(t)|^2 - sigma^2 on their dense outputs.

Each flight's dense output is a quintic per step (``hermite.py``), so over a stretch where neither bomb
changes step, dr(t) is a quintic too and f(t) = |dr|^2 - sigma^2 a polynomial of degree 10. Both are
taken in Bernstein form on the stretch: dr's control points are the difference of the two restricted
Bezier polygons (de Casteljau), f's follow from the product rule of Bernstein polynomials. A
polynomial lies within the hull of its control points, so where all of f's coefficients are positive
there is certainly no contact: the search discards such stretches whole, and halves the others, the
earlier half first, until one is narrower than ROOT_WIDTH of its stretch. Nothing is sampled, so no
contact is missed however briefly the bombs touch; the answer is decided by the numerical
trajectories alone, the same way every time (a pair whose closest approach is within the tolerance of
sigma counts or not as those polynomials say, and swapping the bombs gives the same bits when both
flights share an anchor). The contact time is the first crossing of sigma by the numerical distance,
so it is off by about (position error) / (normal approach speed).

Contact is *entry*: f going from positive to zero. A pair that overlaps at the start (overlap policy, as
in vacuum: ``collide.CONTACT_TOLERANCE``) touches now if the overlap is rounding-shallow and they
approach; otherwise its contact is the first entry after the two have separated (drag can bring
bombs that overlapped at ejection together again, which straight-line relative motion never does).

Resting contacts (``depth`` > 0, the tolerance: the engines' searches). A pair at contact that does not
approach (beyond the rounding of a response: after a C_R = 0 collision its normal speed is ~0) may be
pushed together by drag (the one behind feels less) and never part. Its next contact is then its entry
into sigma - h, h = ``resting_depth`` (the tolerance, at most sigma / 2), unless it first parts to
sigma + h (then, as any pair, its entry into sigma after it has parted); the engines resolve a contact
at sigma - h elastically (``resting_bounce``), so the pair bounces off that inner shell and climbs back
to about sigma, and the search from the shell is the same: its next entry into sigma - h, or sigma once
it has parted by h. The overlap never exceeds h; partings shallower than h do not count (no Zeno run of
ever smaller hops at sigma); the bounces come every 2 sqrt(2 h / a) for a push a. Any pair found
between sigma - h and sigma counts as at contact (to within the tolerance): at rest, the same rule; sunk
in and approaching (a third bomb hit one of a resting pair), it touches now, resolved with the scene's
C_R. Only pairs deeper than h pass through until they have parted (the overlap policy: ejection).

Times: each flight's knots count from its own anchor. The search runs in bomb 1's time; bomb 2's time is
bomb 1's minus ``offset`` = anchor2 - anchor1 (exact for nearby anchors, so precision does not decay with
the absolute time of the eruption).
"""
from __future__ import annotations

import math

import numpy as np
from numba.extending import register_jitable

from .hermite import T, control_points, split as _split, step_at

CONTACT_TOLERANCE = 1e-9  # as collide.CONTACT_TOLERANCE: overlaps shallower than this fraction of sigma are rounding
DEPTH = 48  # halvings of a stretch: to 4e-15 of it
STACK_WIDTH = 20  # a pending stretch: s_lo, s_hi and 3 x 6 control points of dr
WORK_SHAPE = (DEPTH + 2, STACK_WIDTH)


def _product_weights() -> np.ndarray:
    """w[i, j] = C(5, i) C(5, j) / C(10, i + j): the degree-10 Bernstein coefficients of a product."""
    w = np.empty((6, 6))
    for i in range(6):
        for j in range(6):
            w[i, j] = math.comb(5, i) * math.comb(5, j) / math.comb(10, i + j)
    return w


W = _product_weights()


@register_jitable
def _restrict(knots, k, c, s0, s1):
    """Control points of position component ``c`` of step ``k`` restricted to step times [s0, s1]."""
    b0, b1, b2, b3, b4, b5 = control_points(knots, k, c)
    left, right = _split(b0, b1, b2, b3, b4, b5, s1)
    if s0 <= 0.0:
        return left
    l0, l1, l2, l3, l4, l5 = left
    left2, right2 = _split(l0, l1, l2, l3, l4, l5, s0 / s1)
    return right2


@register_jitable
def _coefficients(work, row, sign, sigma2):
    """min over the 11 Bernstein coefficients of sign (|dr|^2 - sigma^2) for the control points of dr in
    ``work[row, 2:20]``, and the first and last (the values at the stretch's ends)."""
    low = math.inf
    first = 0.0
    last = 0.0
    for k in range(11):
        acc = 0.0
        for c in range(3):
            base = 2 + 6 * c
            i0 = k - 5 if k > 5 else 0
            i1 = k if k < 5 else 5
            for i in range(i0, i1 + 1):
                acc += W[i, k - i] * (work[row, base + i] * work[row, base + k - i])
        f = sign * (acc - sigma2)
        if f < low:
            low = f
        if k == 0:
            first = f
        if k == 10:
            last = f
    return low, first, last


@register_jitable
def _first_crossing(work, sign, sigma2):
    """The earliest s in [0, 1] of the stretch held in ``work[0]`` where sign f(s) <= 0, given sign f(0)
    > 0; -1 if none. Depth-first over halves, the earlier first."""
    top = 0  # work[0 .. top] are pending stretches, the earliest on top
    while top >= 0:
        low, first, last = _coefficients(work, top, sign, sigma2)
        s_lo = work[top, 0]
        s_hi = work[top, 1]
        if low > 0.0:
            top -= 1
            continue
        if not first > 0.0:
            return s_lo
        if s_hi - s_lo <= 2.0 ** -DEPTH or top >= DEPTH:
            if last <= 0.0:  # a sign change within: the chord's root
                return s_lo + (s_hi - s_lo) * (first / (first - last))
            return 0.5 * (s_lo + s_hi)  # a graze within the width: counts
        mid = 0.5 * (s_lo + s_hi)
        for c in range(3):  # the later half goes to top + 1's slot after the earlier one is copied up
            base = 2 + 6 * c
            left, right = _split(work[top, base], work[top, base + 1], work[top, base + 2], work[top, base + 3],
                                 work[top, base + 4], work[top, base + 5], 0.5)
            for i in range(6):
                work[top, base + i] = right[i]
                work[top + 1, base + i] = left[i]
        work[top + 1, 0] = s_lo
        work[top + 1, 1] = mid
        work[top, 0] = mid
        top += 1
    return -1.0


@register_jitable
def _stretch(knots1, k1, knots2, k2, offset, a, b, work):
    """Load dr's control points on [a, b] (bomb 1's time) into work[0]."""
    h1 = knots1[k1 + 1, T] - knots1[k1, T]
    h2 = knots2[k2 + 1, T] - knots2[k2, T]
    s10 = (a - knots1[k1, T]) / h1
    s11 = (b - knots1[k1, T]) / h1
    s20 = (a - offset - knots2[k2, T]) / h2
    s21 = (b - offset - knots2[k2, T]) / h2
    for c in range(3):
        p = _restrict(knots1, k1, c, s10, s11)
        q = _restrict(knots2, k2, c, s20, s21)
        for i in range(6):
            work[0, 2 + 6 * c + i] = p[i] - q[i]
    work[0, 0] = 0.0
    work[0, 1] = 1.0


@register_jitable
def _search(knots1, n1, knots2, n2, offset, tau_from, tau_to, sigma2, sign, work):
    """Earliest tau in [tau_from, tau_to] (bomb 1's time) where sign f <= 0, given sign f(tau_from) > 0;
    inf if none."""
    a = tau_from
    while a < tau_to:
        k1, s1 = step_at(knots1, n1, a)
        k2, s2 = step_at(knots2, n2, a - offset)
        while k1 + 2 < n1 and knots1[k1 + 1, T] <= a:  # a stretch ends where either flight changes step
            k1 += 1
        while k2 + 2 < n2 and knots2[k2 + 1, T] + offset <= a:  # (in bomb 1's time, rounded as b is)
            k2 += 1
        b = knots1[k1 + 1, T]
        e2 = knots2[k2 + 1, T] + offset
        if e2 < b:
            b = e2
        if tau_to < b:
            b = tau_to
        if not b > a:  # past the end of either flight
            return math.inf
        _stretch(knots1, k1, knots2, k2, offset, a, b, work)
        s = _first_crossing(work, sign, sigma2)
        if s >= 0.0:
            return a + s * (b - a)
        a = b
    return math.inf


@register_jitable
def _separation(knots1, n1, knots2, n2, offset, tau):
    """(|dr|^2, dr . dv, |v1| + |v2|) at bomb 1's time ``tau``."""
    k1, s1 = step_at(knots1, n1, tau)
    k2, s2 = step_at(knots2, n2, tau - offset)
    d2 = 0.0
    dot = 0.0
    w1 = 0.0
    w2 = 0.0
    for c in range(3):
        p = control_points(knots1, k1, c)
        q = control_points(knots2, k2, c)
        dr = _bezier(p, s1) - _bezier(q, s2)
        h1 = knots1[k1 + 1, T] - knots1[k1, T]
        h2 = knots2[k2 + 1, T] - knots2[k2, T]
        v1 = _bezier_slope(p, s1) / h1
        v2 = _bezier_slope(q, s2) / h2
        dv = v1 - v2
        d2 += dr * dr
        dot += dr * dv
        w1 += v1 * v1
        w2 += v2 * v2
    return d2, dot, math.sqrt(w1) + math.sqrt(w2)


@register_jitable
def _bezier(b, s):
    left, right = _split(b[0], b[1], b[2], b[3], b[4], b[5], s)
    return right[0]


@register_jitable
def _bezier_slope(b, s):
    """d/ds at s: 5 (f1 - f0), the last two points of de Casteljau's degree-4 level (the same bits as
    5 (b1 - b0) at s = 0 and 5 (b5 - b4) at s = 1)."""
    left, right = _split(b[0], b[1], b[2], b[3], b[4], b[5], s)
    return 5.0 * (right[1] - left[4])


@register_jitable
def resting_depth(sigma, tolerance):
    """How far a pair at rest in contact may sink into each other before it bounces (module doc): the
    tolerance, at most half the contact distance, and clear of the rounding of a contact. ``sigma`` may
    be an array (the audit's pairs) as well as a number (the searches)."""
    return np.maximum(np.minimum(tolerance, 0.5 * sigma), 16.0 * CONTACT_TOLERANCE * sigma)


@register_jitable
def resting_bounce(dist, sigma, tolerance):
    """Whether a contact found at centre distance ``dist`` is a resting pair's re-contact (at sigma - h,
    to rounding): the engines resolve it elastically. No other contact lies there."""
    return abs(dist - (sigma - resting_depth(sigma, tolerance))) <= 4.0 * CONTACT_TOLERANCE * sigma


@register_jitable
def _reentry(knots1, n1, knots2, n2, offset, tau_from, tau_to, sigma2, d2, work):
    """The first entry into sigma (squared: ``sigma2``) in [tau_from, tau_to], |dr|^2 being ``d2`` at
    tau_from: searched at once from outside, otherwise after the pair has parted (f >= 0 again)."""
    if d2 > sigma2:
        return _search(knots1, n1, knots2, n2, offset, tau_from, tau_to, sigma2, 1.0, work)
    apart = _search(knots1, n1, knots2, n2, offset, tau_from, tau_to, sigma2, -1.0, work)  # f >= 0 again
    while apart < tau_to:
        d2, dot, speed = _separation(knots1, n1, knots2, n2, offset, apart)
        if d2 > sigma2:
            t = _search(knots1, n1, knots2, n2, offset, apart, tau_to, sigma2, 1.0, work)
            if not t < tau_to:
                return math.inf
            d2, dot, speed = _separation(knots1, n1, knots2, n2, offset, t)
            if dot < 0.0:
                return t
            apart = t  # not approaching: the rounding of the exit (the hull touches sigma there), not an entry
        apart = apart + (2.0 ** -DEPTH) * (1.0 + abs(apart))  # at sigma exactly: step past it
    return math.inf


@register_jitable
def _resting(knots1, n1, knots2, n2, offset, tau_from, tau_to, sigma, h, d2, work):
    """A pair at contact (or at the inner shell sigma - h), not approaching: its entry into sigma - h
    (after leaving that shell, if it starts on it) before it has parted to sigma + h; inf if it parts
    first (or lands)."""
    outer = sigma + h
    far = _search(knots1, n1, knots2, n2, offset, tau_from, tau_to, outer * outer, -1.0, work)
    end = far if far < tau_to else tau_to
    inner = sigma - h
    return _reentry(knots1, n1, knots2, n2, offset, tau_from, end, inner * inner, d2, work)


@register_jitable
def contact_time(knots1, n1, knots2, n2, offset, tau_from, tau_to, sigma, work, depth=0.0):
    """The first time in [tau_from, tau_to] (bomb 1's time) at which the two bombs, their centres ``sigma``
    apart at contact, come into contact; inf if they do not (``tau_to``: the earlier landing).
    ``work`` has shape WORK_SHAPE. ``depth`` > 0 (the engines pass the tolerance): the resting-contact
    rule (module doc) for a pair that starts at contact; 0: entries into sigma only."""
    sigma2 = sigma * sigma
    d2, dot, speed = _separation(knots1, n1, knots2, n2, offset, tau_from)
    approaching = dot < 0.0
    if depth > 0.0:
        approaching = dot < -CONTACT_TOLERANCE * math.sqrt(d2) * speed  # beyond the rounding of a response
        h = resting_depth(sigma, depth)
        inner = sigma - h
        shell = 2.0 * CONTACT_TOLERANCE * sigma2
        if inner * inner - shell <= d2 <= sigma2 + shell:  # at contact, to within the resting depth
            if not approaching:  # at rest (or parting, or just bounced off the inner shell)
                t = _resting(knots1, n1, knots2, n2, offset, tau_from, tau_to, sigma, h, d2, work)
                if t < math.inf:
                    return t
            elif d2 < sigma2 * (1.0 - 2.0 * CONTACT_TOLERANCE):
                return tau_from  # sunk in, and approaching (a resting pair's bomb hit by a third): now
    if d2 <= sigma2 and d2 >= sigma2 * (1.0 - 2.0 * CONTACT_TOLERANCE) and approaching:
        return tau_from  # touching to rounding, and approaching: now
    return _reentry(knots1, n1, knots2, n2, offset, tau_from, tau_to, sigma2, d2, work)
