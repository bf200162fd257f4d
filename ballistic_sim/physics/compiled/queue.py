"""The event queue: a 4-ary min-heap of keys over event rows stored apart, compiled.

A row is ``(t, kind, a, b, va, vb, t_ref, tau)``, ordered as the reference engine's heapq tuples:
lexicographically over all eight fields (the column order). Ids, kinds and versions are stored as floats
(exact below 2**53). Rows stay in their slot of ``h`` (64 bytes, a cache line) from push to pop; the heap
itself moves only 16-byte keys ``(t, slot)`` in ``hk``, so that the four children of a node share one
cache line and sifting touches few lines. Times almost always differ, so only equal times read the rows.

``size`` is an int64 array: ``[count, overflow flag, free count, free slots...]``. The heap never grows
here: these functions run without NRT (no reference counting, no allocation). The loop pauses when the
heap is 3/4 full and the engine grows it (``grow_heap``) before going on; a push into a full heap
anyway (one event pushing more than a quarter of the capacity) sets the overflow flag instead, the loop
stops, and the engine runs again with a larger heap (the run is deterministic: same events).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .kernels import FLAT

WIDTH = 8
HEADER = 3  # count, overflow flag, free count


def new_heap(capacity: int, rows: np.ndarray):
    """A heap of ``capacity`` slots holding ``rows`` (already in heap order: sorted)."""
    capacity = max(int(capacity), 16, len(rows))
    h, hk = np.zeros((capacity, WIDTH)), np.zeros((capacity, 2))
    size = np.empty(HEADER + capacity, dtype=np.int64)
    n = len(rows)
    h[:n] = rows
    hk[:n, 0], hk[:n, 1] = rows[:, 0], np.arange(n)
    size[0], size[1], size[2] = n, 0, capacity - n
    size[HEADER:HEADER + capacity - n] = np.arange(capacity - 1, n - 1, -1)  # low slots are taken first
    return h, hk, size


def grow_heap(h, hk, size):
    """The same heap with twice the slots (rows keep their slots; the new slots are free)."""
    cap, n, free = hk.shape[0], int(size[0]), int(size[2])
    h2, hk2 = np.zeros((2 * cap, WIDTH)), np.zeros((2 * cap, 2))
    h2[:cap], hk2[:n] = h, hk[:n]
    size2 = np.empty(HEADER + 2 * cap, dtype=np.int64)
    size2[:HEADER + free] = size[:HEADER + free]
    size2[HEADER + free:HEADER + free + cap] = np.arange(2 * cap - 1, cap - 1, -1)
    size2[2] = free + cap
    return h2, hk2, size2


def nearly_full(hk, size) -> bool:
    return 4 * int(size[0]) > 3 * hk.shape[0]


@njit(**FLAT)
def _before(h, t1, s1, t2, s2):
    """Row (t1, slot s1) sorts strictly before row (t2, slot s2)."""
    if t1 != t2:
        return t1 < t2
    for c in range(1, WIDTH):
        if h[s1, c] != h[s2, c]:
            return h[s1, c] < h[s2, c]
    return False


@njit(**FLAT)
def push(h, hk, size, t, kind, a, b, va, vb, t_ref, tau):
    n = size[0]
    if n == hk.shape[0]:
        size[1] = 1
        return
    free = size[2] - 1
    s = size[HEADER + free]
    size[2] = free
    h[s, 0], h[s, 1], h[s, 2], h[s, 3] = t, kind, a, b
    h[s, 4], h[s, 5], h[s, 6], h[s, 7] = va, vb, t_ref, tau
    k = n
    while k > 0:  # move the hole up while the new row sorts before the parent
        parent = (k - 1) >> 2
        if not _before(h, t, s, hk[parent, 0], np.int64(hk[parent, 1])):
            break
        hk[k, 0], hk[k, 1] = hk[parent, 0], hk[parent, 1]
        k = parent
    hk[k, 0], hk[k, 1] = t, s
    size[0] = n + 1


@njit(**FLAT)
def pop(h, hk, size):
    """Remove the smallest row; return ``(t, kind, a, b, va, vb, t_ref, tau)`` (ints as ints)."""
    s0 = np.int64(hk[0, 1])
    top = (h[s0, 0], int(h[s0, 1]), int(h[s0, 2]), int(h[s0, 3]), int(h[s0, 4]), int(h[s0, 5]), h[s0, 6], h[s0, 7])
    size[HEADER + size[2]] = s0
    size[2] += 1
    n = size[0] - 1
    size[0] = n
    if n > 0:  # move the hole down from the root while a child sorts before the last key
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
    return top


@njit(**FLAT)
def heapify(h, hk, size):
    """Restore heap order over the keys ``hk[:size[0]]`` (Floyd: sift every inner node down)."""
    n = size[0]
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

