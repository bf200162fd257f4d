"""The compiled event queue (physics/compiled/queue.py) pops the sequence heapq pops over the same tuples.

Random push / pop sequences with ties on every field, pushes at the time just popped, bursts of far
pushes, times past the ring and inf, growth, purges (gather / drop / spread, as loop.purge) and re-cut
cells (the adaptation's ``_rebucket``) at random moments.
"""
from __future__ import annotations

import heapq
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from ballistic_sim.physics.compiled import queue as Q

small = st.integers(0, 2)
times = st.one_of(st.integers(0, 40).map(lambda i: i / 8.0), st.floats(0.0, 1e4), st.just(math.inf))
row = st.tuples(times, small, small, small, small, small, st.integers(0, 1).map(float), st.integers(0, 1).map(float))
op = st.one_of(
    st.tuples(st.just("push"), row),
    st.tuples(st.just("pop"), st.none()),
    st.tuples(st.just("now"), row),  # a push at the time just popped
    st.tuples(st.just("burst"), st.tuples(st.floats(1.0, 1e3), st.integers(1, 200))),
    st.tuples(st.just("purge"), st.integers(0, 2)),
    st.tuples(st.just("recut"), st.integers(-6, 30)),
)


class Mirror:
    """The queue and heapq side by side."""

    def __init__(self, capacity):
        self.h, self.hk, self.size = Q.new_heap(capacity, np.zeros((0, Q.WIDTH)))
        self.ref, self.now = [], 0.0

    def push(self, r):
        if Q.count(self.size) == self.h.shape[0]:
            self.h, self.hk, self.size = Q.grow_heap(self.h, self.hk, self.size)
        Q.push(self.h, self.hk, self.size, *r)
        assert self.size[Q.OVER] == 0
        heapq.heappush(self.ref, tuple(float(x) for x in r))

    def pop(self):
        if not self.ref:
            assert Q.count(self.size) == 0
            return
        got = tuple(float(x) for x in Q.pop(self.h, self.hk, self.size))
        want = heapq.heappop(self.ref)
        assert got == want
        self.now = want[0]

    def purge(self, a):
        """Drop the rows of bomb a (as loop.purge drops outdated ones)."""
        h, hk, size = self.h, self.hk, self.size
        n, m = Q.gather(h, hk, size), 0
        for k in range(n):
            s = int(hk[k, 1])
            if h[s, 2] == a:
                size[Q.HEADER + size[Q.FREE]] = s
                size[Q.FREE] += 1
            else:
                hk[m] = hk[k]
                m += 1
        size[Q.COUNT] = m
        Q.spread(h, hk, size)
        self.ref = [r for r in self.ref if r[2] != a]
        heapq.heapify(self.ref)


def play(m, ops):
    for name, arg in ops:
        if name == "push":
            m.push(arg)
        elif name == "now":
            m.push((m.now,) + arg[1:])
        elif name == "burst":
            t, k = arg
            for i in range(k):
                m.push((m.now + t + i * 1e-3, i % 3, 0, 1, 0, 0, 0.0, 0.0))
        elif name == "purge":
            m.purge(arg)
        elif name == "recut" and m.size[Q.NEAR] == 0:
            Q._rebucket(m.h, m.hk, m.size, arg, False)
        else:
            m.pop()
        assert Q.count(m.size) == len(m.ref)
    while m.ref:
        m.pop()
    assert Q.count(m.size) == 0


@settings(max_examples=300, deadline=None)
@given(st.lists(op, max_size=120))
def test_pops_as_heapq(ops):
    play(Mirror(16), ops)


def test_long_run_adapts_the_cells():
    """Event rates changing by 1e4 and queues of 3e3 to 4e4 rows: a large queue goes two levels, its
    cells re-cut both ways, a small one is one heap again; the order stays heapq's."""
    rng = np.random.default_rng(7)
    m = Mirror(64)
    modes = []
    for rate, rows in ((1e5, 40_000), (10.0, 40_000), (1e3, 3000)):
        for _ in range(3 * rows + 40_000):
            if not m.ref or (len(m.ref) < rows and rng.random() < 0.9):
                dt = rng.exponential(rows / rate) if rng.random() < 0.9 else rng.uniform(0, 30)
                m.push((m.now + dt, int(rng.integers(3)), int(rng.integers(5)), 0, 0, 0, 0.0, 0.0))
            else:
                m.pop()
        modes.append(None if m.size[Q.CUR] == Q.ONE else int(m.size[Q.K]))
    while m.ref:
        m.pop()
    assert modes[0] > Q.K0 > modes[1] and modes[2] is None, modes
