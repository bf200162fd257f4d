"""The event queue, compiled: a small near heap of keys, and the far rows in time buckets.

A row is ``(t, kind, a, b, va, vb, t_ref, tau)``, ordered as the reference engine's heapq tuples:
lexicographically over all eight fields (the column order). Ids, kinds and versions are stored as floats
(exact below 2**53). Rows stay in their slot of ``h`` (64 bytes, a cache line) from push to pop; the
queue itself moves only 16-byte keys ``(t, slot)``. Times almost always differ, so only equal times
read the rows.

Two levels (issue 18): a dense 2e5 run queues ~1.6 M rows, most of them seconds ahead (deposits,
contacts a later collision will outdate); one heap of them all missed the cache at each of its lower
levels (a pop cost ~2200 cycles at 2e5 against ~1250 at 2e4). So the time axis is cut into cells
``c = floor(t * 2**k)`` (``cell``) and:

- near: the rows of the cells before ``cur``, in a 4-ary min-heap of keys, ``hk[:near]`` (its four
  children share a cache line; a few thousand keys: it stays in L1/L2);
- far: the rows of cells ``>= cur``, each key appended in O(1) to the bucket ``c mod nb`` of a ring
  (``ring``: nb grows with the capacity, up to NB), a chain of CH-key chunks from a pool (``hk`` after
  the near area; links in ``size``).

When the near heap is empty, the bucket of cell ``cur`` moves in (only its keys of that cell; those of a
later lap of the ring stay) and ``cur`` advances; a whole lap of empty cells jumps ``cur`` to the
earliest far cell. ``cell`` is monotone in t and equal times share a cell, so every near row sorts
before every far row: ``pop`` returns the very row one heap over all of them would (the order is total
over distinct rows), and every result stays bit-identical.

The cell width ``2**-k`` adapts (``_adapt``: to the pop rate per second of event time) so that one cell
serves about ``AIM`` pops: fewer makes the ring's bookkeeping (a move per cell, later laps re-appended)
count, more makes the near heap deeper and larger than the caches. Widths are powers of two so that
``t * 2**k`` is exact; re-cutting the cells re-buckets every far row (``_rebucket``, O(far)), so it
happens only when the near heap is empty (or over NEAR_MAX keys) and at most once per ``far`` pops
(amortised O(1) a pop). A queue that fits the caches gains nothing from the ring (at 2e3 bombs it cost
~15 %), so under NEAR_MAX / 4 rows it is one heap (``cur`` past every cell: ``ONE``) until it outgrows
NEAR_MAX. Outdated rows are not dropped when a cell moves in: checking them would pay the row's and
the bomb's cache misses that their pop pays anyway.

``size`` is an int64 array: the header (``[count, overflow flag, free count, ...]``, below), the free
slots, then the ring (bucket heads and tails) and the pool's links. Nothing grows here: these functions
run without NRT (no reference counting, no allocation). The loop pauses when the queue is 3/4 full and
the engine grows it (``grow_heap``) before going on; a push into a full queue anyway (one event pushing
more than a quarter of the capacity) sets the overflow flag instead, the loop stops, and the engine runs
again with a larger queue (the run is deterministic: same events).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .kernels import FLAT, INLINE
from .prefetch import prefetch_row

WIDTH = 8
# header of ``size``: rows queued, overflow flag, free slots, near heap keys, the first far cell, k (cells
# of 2**-k s, hk[-1, 1] = 2**k), free chunks, and since the last re-cut (at time hk[-1, 0]): pops, far rows then
COUNT, OVER, FREE, NEAR, CUR, K, FREE_CHUNKS, POPS, FAR0, RING = range(10)
HEADER = 10
NB = 2048  # most buckets in the ring (their tail chunks' lines: 128 kB, in L2)
CH = 32  # keys a chunk (512 B: sequential reads when a bucket moves)
AIM = 2048  # pops a cell should serve (a near heap of ~1e3-1e4 keys)
NEAR_MAX = 16 * AIM  # a near heap this large (512 kB of keys) re-cuts the cells finer
K0, K_MIN, K_MAX = 4, -20, 40  # the first cell width (1/16 s) and the range of k
HUGE = 1 << 62  # the cell of a time beyond 2**62 cells (inf): the last one
ONE = HUGE + 1  # cur past every cell: all rows near, one heap (a small queue)


def ring(cap: int) -> int:
    """Buckets for ``cap`` slots: a power of two, cap / 128 within [16, NB], so that the chunks' slack
    (up to one chunk a bucket) stays under a quarter of the pool, and a lap of the ring re-reads at
    most ``cap`` keys per ``nb AIM`` pops (1/16 a pop)."""
    nb = 16
    while nb < NB and 128 * nb < cap:
        nb *= 2
    return nb


@njit(**INLINE)
def _chunks(cap, nb):
    """Chunks in the pool: enough for ``cap`` far keys in any split over the ring, and one being moved."""
    return cap // CH + nb + 2


@njit(**INLINE)
def _offsets(h, size):
    """(capacity, buckets, and where ``size`` keeps the bucket heads, tails, the chunks' next links,
    fill counts, free chunks)."""
    cap, nb = h.shape[0], size[RING]
    chunks = _chunks(cap, nb)
    heads = HEADER + cap
    return cap, nb, heads, heads + nb, heads + 2 * nb, heads + 2 * nb + chunks, heads + 2 * nb + 2 * chunks


def _layout(cap: int):
    """(buckets, chunks, length of ``size``) of a queue of ``cap`` slots."""
    nb = ring(cap)
    chunks = cap // CH + nb + 2
    return nb, chunks, HEADER + cap + 2 * nb + 3 * chunks


@njit(**INLINE)
def cell(t, scale):
    """The time cell of t: floor(t scale), scale = 2**k (exact, monotone in t; times past 2**62 cells
    share the last)."""
    x = t * scale
    if not x < HUGE:  # inf, NaN
        return HUGE
    if x < -HUGE:
        return -HUGE
    return np.int64(math.floor(x))


@njit(**FLAT)
def _before(h, t1, s1, t2, s2):
    """Row (t1, slot s1) sorts strictly before row (t2, slot s2)."""
    if t1 != t2:
        return t1 < t2
    for c in range(1, WIDTH):
        if h[s1, c] != h[s2, c]:
            return h[s1, c] < h[s2, c]
    return False


# -- the near heap: keys hk[:n] ------------------------------------------------------------------------
@njit(**INLINE)
def _sift_up(h, hk, n, t, s):
    """Insert key (t, s) into the heap hk[:n] (it becomes hk[:n + 1])."""
    k = n
    while k > 0:  # move the hole up while the new row sorts before the parent
        parent = (k - 1) >> 2
        if not _before(h, t, s, hk[parent, 0], np.int64(hk[parent, 1])):
            break
        hk[k, 0], hk[k, 1] = hk[parent, 0], hk[parent, 1]
        k = parent
    hk[k, 0], hk[k, 1] = t, s


@njit(**INLINE)
def _sift_down(h, hk, n):
    """Remove the root of the heap hk[:n + 1]: the last key moves down from the root (hk[:n] stays)."""
    lt, ls = hk[n, 0], np.int64(hk[n, 1])
    k = 0
    while True:
        child = 4 * k + 1
        if child >= n:
            break
        if child + 3 < n:  # four children: a tournament of selects, unless two times are equal
            t0, t1, t2, t3 = hk[child, 0], hk[child + 1, 0], hk[child + 2, 0], hk[child + 3, 0]
            i01 = child + 1 if t1 < t0 else child
            t01 = t1 if t1 < t0 else t0
            i23 = child + 3 if t3 < t2 else child + 2
            t23 = t3 if t3 < t2 else t2
            tie = (t0 == t1) | (t2 == t3) | (t01 == t23)
            child = i23 if t23 < t01 else i01
        else:
            tie = True
        if tie:  # the rows decide (or fewer than four children)
            child = 4 * k + 1
            ct, cs = hk[child, 0], np.int64(hk[child, 1])
            for j in range(child + 1, min(child + 4, n)):
                jt, js = hk[j, 0], np.int64(hk[j, 1])
                if _before(h, jt, js, ct, cs):
                    child, ct, cs = j, jt, js
        else:
            ct, cs = hk[child, 0], np.int64(hk[child, 1])
        if not _before(h, ct, cs, lt, ls):
            break
        hk[k, 0], hk[k, 1] = ct, cs
        k = child
    hk[k, 0], hk[k, 1] = lt, ls


@njit(**FLAT)
def heapify(h, hk, n):
    """Restore heap order over the keys ``hk[:n]`` (Floyd: sift every inner node down)."""
    for start in range((n - 2) // 4, -1, -1):
        kt, ks = hk[start, 0], np.int64(hk[start, 1])
        k = start
        while True:
            child = 4 * k + 1
            if child >= n:
                break
            ct, cs = hk[child, 0], np.int64(hk[child, 1])
            for j in range(child + 1, min(child + 4, n)):
                jt, js = hk[j, 0], np.int64(hk[j, 1])
                if _before(h, jt, js, ct, cs):
                    child, ct, cs = j, jt, js
            if not _before(h, ct, cs, kt, ks):
                break
            hk[k, 0], hk[k, 1] = ct, cs
            k = child
        hk[k, 0], hk[k, 1] = kt, ks


# -- the far rows: a ring of buckets, chains of chunks ---------------------------------------------------
@njit(**FLAT)
def _append_far(h, hk, size, c, t, s):
    """Key (t, s) of cell c (>= cur) at the end of its bucket's chain (a new chunk when its last is full)."""
    cap, nb, heads, tails, nxt, fill, free = _offsets(h, size)
    b = c & (nb - 1)
    q = size[tails + b]
    if q < 0 or size[fill + q] == CH:
        size[FREE_CHUNKS] -= 1
        p = size[free + size[FREE_CHUNKS]]
        size[nxt + p], size[fill + p] = -1, 0
        if q < 0:
            size[heads + b] = p
        else:
            size[nxt + q] = p
        size[tails + b] = q = p
    j = size[fill + q]
    r = cap + q * CH + j
    hk[r, 0], hk[r, 1] = t, s
    size[fill + q] = j + 1


@njit(**FLAT)
def _move(h, hk, size, b, lo, hi):
    """Take bucket b's chain apart: its keys of cells in [lo, hi) go to the near area (appended after the
    near keys, not sifted), the others back into their buckets. Returns how many went near."""
    cap, nb, heads, tails, nxt, fill, free = _offsets(h, size)
    q = size[heads + b]
    size[heads + b] = size[tails + b] = -1
    scale, n = hk[-1, 1], size[NEAR]
    n0 = n
    while q >= 0:
        base = cap + q * CH
        for j in range(size[fill + q]):
            t, s = hk[base + j, 0], hk[base + j, 1]
            c = cell(t, scale)
            if lo <= c < hi:
                hk[n, 0], hk[n, 1] = t, s
                n += 1
            else:
                _append_far(h, hk, size, c, t, s)
        p = size[nxt + q]
        size[free + size[FREE_CHUNKS]] = q  # walked: free (an append above never takes it)
        size[FREE_CHUNKS] += 1
        q = p
    size[NEAR] = n
    return n - n0


@njit(**FLAT)
def gather(h, hk, size):
    """Every far key into the near area after the near keys (``hk[:count]`` then holds all keys, in no
    order; the ring is empty). ``spread`` puts them back."""
    for b in range(size[RING]):
        _move(h, hk, size, b, -HUGE - 1, HUGE + 1)
    return size[NEAR]


@njit(**FLAT)
def spread(h, hk, size):
    """Put the keys ``hk[:count]`` (any order, the ring empty) back: those before cell ``cur`` in the
    near heap, the others in the ring."""
    n, scale, cur, m = size[COUNT], hk[-1, 1], size[CUR], 0
    for i in range(n):
        t, s = hk[i, 0], hk[i, 1]
        c = cell(t, scale)
        if c < cur:
            hk[m, 0], hk[m, 1] = t, s
            m += 1
        else:
            _append_far(h, hk, size, c, t, s)
    size[NEAR] = m
    heapify(h, hk, m)


@njit(**FLAT)
def _rebucket(h, hk, size, k, one):
    """Cells of 2**-k s, ``cur`` the earliest row's cell (the near heap empty: pop refills it); or, if
    ``one``, no far rows at all (``cur`` past every cell: one heap, as long as the queue is small)."""
    n = gather(h, hk, size)
    first, scale = HUGE, math.ldexp(1.0, k)
    for i in range(n):
        first = min(first, cell(hk[i, 0], scale))
    size[K], size[CUR], hk[-1, 1] = k, ONE if one else first, scale
    spread(h, hk, size)
    size[POPS], size[FAR0] = 0, n


@njit(**FLAT)
def _adapt(h, hk, size):
    """Re-cut the cells to 2**-k ~ AIM / (the pop rate since the last re-cut, per second of event time),
    when that moves k by 2 or more, or by 1 when the near heap outgrew NEAR_MAX (cells far too wide: it
    would never run dry). A queue of under NEAR_MAX / 4 rows is one heap (it fits the caches: the ring
    would only add its moves), and becomes two levels when it outgrows NEAR_MAX. Judged when the near
    heap is empty or over NEAR_MAX, over at least max(far rows then, AIM) pops, which pays for the re-cut."""
    pops, near, k = size[POPS], size[NEAR], size[K]
    if pops < max(size[FAR0], AIM):
        return
    t = hk[0, 0] if near > 0 else math.ldexp(float(size[CUR]), -k)  # about now
    span = t - hk[-1, 0]
    want = K_MAX if not span > 0.0 else round(math.log2(max(pops / span, 1e-300) / AIM))
    want = min(max(want, K_MIN), K_MAX)
    hk[-1, 0] = t
    if size[CUR] == ONE:
        if near > NEAR_MAX:
            _rebucket(h, hk, size, want, False)
            return
    elif size[COUNT] < NEAR_MAX // 4:
        _rebucket(h, hk, size, want, True)
        return
    elif abs(want - k) >= 2 or (near > NEAR_MAX and want > k):
        _rebucket(h, hk, size, want, False)
        return
    size[POPS], size[FAR0] = 0, size[COUNT]


@njit(**FLAT)
def _refill(h, hk, size):
    """The near heap is empty (and the queue is not), or too large: adapt the cells, and if the near heap
    is empty, move the next non-empty cell in."""
    _adapt(h, hk, size)
    if size[NEAR] > 0:
        return
    idle = 0
    while size[NEAR] == 0:
        cur = size[CUR]
        size[CUR] = cur + 1
        if _move(h, hk, size, cur & (size[RING] - 1), cur, cur + 1) == 0:
            idle += 1
            if idle == size[RING]:  # a whole lap empty: jump to the earliest far cell
                _rebucket(h, hk, size, size[K], False)
                idle = 0
    heapify(h, hk, size[NEAR])


# -- the queue --------------------------------------------------------------------------------------------
def new_heap(capacity: int, rows: np.ndarray):
    """A queue of ``capacity`` slots holding ``rows``."""
    capacity = max(int(capacity), 16, len(rows))
    nb, chunks, length = _layout(capacity)
    h, hk = np.zeros((capacity, WIDTH)), np.zeros((capacity + chunks * CH + 1, 2))  # last: hk[-1]
    size = np.empty(length, dtype=np.int64)
    n = len(rows)
    h[:n] = rows
    hk[:n, 0], hk[:n, 1] = rows[:, 0], np.arange(n)
    size[:HEADER] = 0
    size[COUNT], size[FREE], size[K], size[FAR0], size[CUR] = n, capacity - n, K0, n, ONE
    hk[-1] = rows[:, 0].min() if n else 0.0, 2.0 ** K0
    size[HEADER:HEADER + capacity - n] = np.arange(capacity - 1, n - 1, -1)  # low slots are taken first
    _empty_ring(size, capacity)
    spread(h, hk, size)
    return h, hk, size


def _empty_ring(size, cap):
    nb, chunks, _ = _layout(cap)
    heads = HEADER + cap
    size[RING] = nb
    size[heads:heads + 2 * nb] = -1
    size[heads + 2 * nb + 2 * chunks:] = np.arange(chunks - 1, -1, -1)
    size[FREE_CHUNKS] = chunks


def grow_heap(h, hk, size):
    """The same queue with twice the slots (rows keep their slots; the new slots are free)."""
    cap, free = h.shape[0], int(size[FREE])
    n = int(gather(h, hk, size))
    h2 = np.zeros((2 * cap, WIDTH))
    h2[:cap] = h
    _, chunks, length = _layout(2 * cap)
    hk2 = np.zeros((2 * cap + chunks * CH + 1, 2))
    hk2[:n], hk2[-1] = hk[:n], hk[-1]
    size2 = np.empty(length, dtype=np.int64)
    size2[:HEADER + free] = size[:HEADER + free]
    size2[HEADER + free:HEADER + free + cap] = np.arange(2 * cap - 1, cap - 1, -1)
    size2[FREE] = free + cap
    _empty_ring(size2, 2 * cap)
    spread(h2, hk2, size2)
    return h2, hk2, size2


@njit(**INLINE)
def count(size):
    return size[COUNT]


@njit(**FLAT)
def push(h, hk, size, t, kind, a, b, va, vb, t_ref, tau):
    n = size[COUNT]
    if n == h.shape[0]:
        size[OVER] = 1
        return
    free = size[FREE] - 1
    s = size[HEADER + free]
    size[FREE] = free
    h[s, 0], h[s, 1], h[s, 2], h[s, 3] = t, kind, a, b
    h[s, 4], h[s, 5], h[s, 6], h[s, 7] = va, vb, t_ref, tau
    size[COUNT] = n + 1
    c = cell(t, hk[-1, 1])
    if c < size[CUR]:
        m = size[NEAR]
        _sift_up(h, hk, m, t, s)
        size[NEAR] = m + 1
    else:
        _append_far(h, hk, size, c, t, s)


@njit(**FLAT)
def pop(h, hk, size):
    """Remove the smallest row; return ``(t, kind, a, b, va, vb, t_ref, tau)`` (ints as ints)."""
    if size[NEAR] == 0 or size[NEAR] > NEAR_MAX:
        _refill(h, hk, size)
    s0 = np.int64(hk[0, 1])
    top = (h[s0, 0], int(h[s0, 1]), int(h[s0, 2]), int(h[s0, 3]), int(h[s0, 4]), int(h[s0, 5]), h[s0, 6], h[s0, 7])
    size[HEADER + size[FREE]] = s0
    size[FREE] += 1
    size[COUNT] -= 1
    size[POPS] += 1
    n = size[NEAR] - 1
    size[NEAR] = n
    if n > 0:
        _sift_down(h, hk, n)
        s1 = np.int64(hk[0, 1])  # the next pop's row (64 B, on one or two lines): in flight meanwhile
        prefetch_row(h, s1, 0)
        prefetch_row(h, s1, WIDTH - 1)
        if n > 1:  # and the one after it, most likely (the earliest child): the loop reads the next row's
            c, ct = 1, hk[1, 0]  # particles one pop ahead (loop.prefetch_next)
            for j in range(2, min(5, n)):
                if hk[j, 0] < ct:
                    c, ct = j, hk[j, 0]
            s2 = np.int64(hk[c, 1])
            prefetch_row(h, s2, 0)
            prefetch_row(h, s2, WIDTH - 1)
    return top
