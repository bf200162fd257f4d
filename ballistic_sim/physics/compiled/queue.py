"""The event queue: a binary min-heap of event rows in one float array, compiled.

A row is ``(t, kind, a, b, va, vb, t_ref, tau)``, ordered as the reference engine's heapq tuples:
lexicographically over all eight fields, which is the column order, so one loop compares two rows.
Ids, kinds and versions are stored as floats (exact below 2**53). One row is 64 bytes, a cache line.

The comparisons and row moves are written out inside ``push`` and ``pop`` instead of helper calls:
each numba call with an array argument costs reference counting, which dominated the heap's time.
``push`` returns the array, since a full heap is reallocated at twice its size; ``size`` is a
one-element int64 array, so that it changes in place.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .kernels import JIT

WIDTH = 8
SCRATCH = 1  # rows kept spare at the end: the new row waits there while the hole moves


def new_heap(capacity: int):
    return np.empty((max(int(capacity), 16) + SCRATCH, WIDTH)), np.zeros(1, dtype=np.int64)


@njit(**JIT)
def _grow(h):
    out = np.empty((2 * h.shape[0], WIDTH))
    out[: h.shape[0]] = h
    return out


@njit(**JIT)
def push(h, size, t, kind, a, b, va, vb, t_ref, tau):
    n = size[0]
    if n + SCRATCH >= h.shape[0]:
        h = _grow(h)
    s = h.shape[0] - 1
    h[s, 0], h[s, 1], h[s, 2], h[s, 3] = t, kind, a, b
    h[s, 4], h[s, 5], h[s, 6], h[s, 7] = va, vb, t_ref, tau
    k = n
    while k > 0:  # move the hole up while the new row sorts before the parent
        parent = (k - 1) >> 1
        less = False
        for c in range(WIDTH):
            if h[s, c] != h[parent, c]:
                less = h[s, c] < h[parent, c]
                break
        if not less:
            break
        for c in range(WIDTH):
            h[k, c] = h[parent, c]
        k = parent
    for c in range(WIDTH):
        h[k, c] = h[s, c]
    size[0] = n + 1
    return h


@njit(**JIT)
def pop(h, size):
    """Remove the smallest row; return ``(t, kind, a, b, va, vb, t_ref, tau)`` (ints as ints)."""
    top = (h[0, 0], int(h[0, 1]), int(h[0, 2]), int(h[0, 3]), int(h[0, 4]), int(h[0, 5]), h[0, 6], h[0, 7])
    n = size[0] - 1
    size[0] = n
    if n > 0:  # move the hole down from the root while a child sorts before the last row
        k = 0
        while True:
            child = 2 * k + 1
            if child >= n:
                break
            if child + 1 < n:
                for c in range(WIDTH):
                    if h[child + 1, c] != h[child, c]:
                        if h[child + 1, c] < h[child, c]:
                            child += 1
                        break
            less = False
            for c in range(WIDTH):
                if h[child, c] != h[n, c]:
                    less = h[child, c] < h[n, c]
                    break
            if not less:
                break
            for c in range(WIDTH):
                h[k, c] = h[child, c]
            k = child
        for c in range(WIDTH):
            h[k, c] = h[n, c]
    return top
