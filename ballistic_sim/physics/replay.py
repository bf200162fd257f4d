"""A compiled run replayed as arrays: the Timeline's items (events and state ticks) in numpy batches.

``Timeline`` over ``SteppedRun`` hands out the same items one Python object at a time, moving the
trajectory anchors on event by event and gathering the airborne bombs per tick. Here the run's log is
turned once into *pieces* (a bomb's flight from one of its events, burst or collision, to the next,
collision or deposition: its anchor, and the log positions where it starts and ends), and a chunk of
consecutive ticks is answered at once: which pieces are open at each tick, and where their bombs are.

The items and numbers are the Timeline's, bit for bit (tests/test_replay.py): a tick at ``t`` follows
every event at or before ``t`` (the ticks on the grid origin + k / rate, then one closing tick at the
last event); it holds the bombs airborne then in increasing id, each advanced by the run's flight model
from its anchor with ``t_local - t0`` exactly as ``TrajectoryStore.state_local`` (the engine clock of the
last event when ``t`` is that event's time, else ``t - origin``). The flight model is called on all
rows of a chunk together: its ``advance`` is elementwise (the parabola's arithmetic; drag's per-bomb
dense output), so the values do not depend on how rows are batched.

Memory: the pieces are O(events) (as the run's own log); a chunk is O(its ticks x bombs airborne).
"""
from __future__ import annotations

from typing import Iterator, NamedTuple

import numpy as np

from .compiled import layout as L


class Chunk(NamedTuple):
    """Consecutive items: the log's events ``[e0, e1)`` and the ticks ``tick`` (their numbers k), in
    the order event..., tick, event..., tick; tick ``k`` comes after the events before ``events_before[k]``.
    A tick's rows are ``rows[offsets[k]:offsets[k + 1]]`` (ids increasing)."""

    e0: int
    e1: int
    tick: np.ndarray  # (K,) int64
    t: np.ndarray  # (K,) tick times (absolute)
    events_before: np.ndarray  # (K,) log index of the first event after each tick
    final: np.ndarray  # (K,) bool: the closing tick
    offsets: np.ndarray  # (K + 1,)
    ids: np.ndarray  # (R,) int64
    position: np.ndarray  # (R, 3)
    velocity: np.ndarray  # (R, 3)
    n_collisions: np.ndarray  # (R,) int64: each bomb's collisions before the tick


class NotReplayable(Exception):
    """Raised for runs this replay does not take (the stream then steps the run event by event)."""


class ArrayReplay:
    """The Timeline of one compiled run (``engine.run()`` done) at ``state_rate``, chunk by chunk."""

    def __init__(self, engine, flight, state_rate: float):
        if not state_rate > 0:
            raise ValueError(f"state_rate must be > 0 Hz, got {state_rate!r}")
        r = engine.run()
        initial, origin = engine.initial, engine.origin
        self.run, self.flight, self.origin, self.rate = r, flight, origin, float(state_rate)
        kind, ref = r.log_kind.astype(np.int64), r.log_ref.astype(np.int64)
        n_events = len(kind)
        if n_events == 0:
            raise NotReplayable("no events")
        # each event's time on the engine clock and absolute, as CompiledEngine._times gives them
        t_local, t = np.empty(n_events), np.empty(n_events)
        b, d, c = kind == L.BURST, kind == L.DEPOSIT, kind == L.COLLISION
        t_local[b] = np.asarray(initial.burst_times, float)[ref[b]] - origin
        t[b] = t_local[b] + origin
        t_local[d], t[d] = r.landing[ref[d], L.L_T_LOCAL], r.landing[ref[d], L.L_T]
        t_local[c], t[c] = r.collision_rows[ref[c], L.R_T_LOCAL], r.collision_rows[ref[c], L.R_T]
        if np.any(np.diff(t) < 0):  # the Timeline's order rule assumes a time-ordered log
            raise NotReplayable("event times are not in order")
        self.kind, self.ref, self.t_events, self.t_local_events = kind, ref, t, t_local
        self._ticks(t, t_local)
        self._pieces(engine, kind, ref, b, c, d, t_local)
        self._next_tick = 0
        self._open = np.zeros(0, np.int64)  # pieces open at the last chunk, by bomb
        self._added = 0  # pieces (by first tick) taken into the open set so far

    def _ticks(self, t, t_local) -> None:
        """Tick times, their engine clock and the events before each (``Timeline.next``'s rule)."""
        origin, now = self.origin, t[-1]
        n = int(np.ceil((now - origin) * self.rate)) + 2
        while True:  # enough grid ticks to pass the last event
            grid = origin + np.arange(n) / self.rate
            if grid[-1] >= now:
                break
            n *= 2
        before = np.searchsorted(t, grid, side="right")  # the events at or before each grid tick
        count = int(np.argmax(before == len(t))) + 1  # the first tick after every event closes
        tick_t, before = grid[:count].copy(), before[:count]
        last = before - 1  # the last event before each tick: the clock it leaves
        on_event = tick_t == t[last]
        tick_local = np.where(on_event, t_local[last], tick_t - origin)
        tick_t[-1], tick_local[-1] = now, t_local[-1]  # the closing tick, at the last event
        self.tick_t, self.tick_local, self.events_before = tick_t, tick_local, before
        self.n_ticks = count

    def _pieces(self, engine, kind, ref, b, c, d, t_local) -> None:
        r, initial = self.run, engine.initial
        # bursts: one piece per member, from the initial state
        bursts = np.flatnonzero(b)
        sizes = engine._mstart[ref[bursts] + 1] - engine._mstart[ref[bursts]]
        members = np.concatenate([engine._members[engine._mstart[k]:engine._mstart[k + 1]] for k in ref[bursts]]
                                 ) if len(bursts) else np.zeros(0, np.int64)
        b_start = np.repeat(bursts, sizes)
        # collisions: a piece for i and one for j, from their states after the contact
        hits = np.flatnonzero(c)
        rows = r.collision_rows[ref[hits]]
        pairs = r.collision_pairs[ref[hits]].astype(np.int64)
        bomb = np.concatenate([members, pairs[:, 0], pairs[:, 1]])
        start = np.concatenate([b_start, hits, hits])
        t0 = np.concatenate([t_local[b_start], rows[:, L.R_T_LOCAL], rows[:, L.R_T_LOCAL]])
        p0 = np.concatenate([initial.position[members], rows[:, L.R_POS_I:L.R_POS_I + 3],
                             rows[:, L.R_POS_J:L.R_POS_J + 3]])
        v0 = np.concatenate([initial.velocity[members], rows[:, L.R_V_I:L.R_V_I + 3], rows[:, L.R_V_J:L.R_V_J + 3]])
        order = np.lexsort((start, bomb))  # by bomb, then in log order
        bomb, start, t0, p0, v0 = bomb[order], start[order], t0[order], p0[order], v0[order]
        first = np.r_[True, bomb[1:] != bomb[:-1]]
        # a piece ends at its bomb's next piece, else at its deposition (never: the end of the log)
        deposit_at = np.full(len(initial), len(kind), np.int64)
        deposit_at[ref[d]] = np.flatnonzero(d)
        end = deposit_at[bomb]
        end[:-1] = np.where(first[1:], end[:-1], start[1:])
        ordinal = np.arange(len(bomb)) - np.maximum.accumulate(np.where(first, np.arange(len(bomb)), 0))
        # the ticks each piece is open at: start processed, end not (events_before in (start, end])
        ka = np.searchsorted(self.events_before, start, side="right")
        kb = np.searchsorted(self.events_before, end, side="right")
        self._all = dict(bomb=bomb, start=start, end=end, t0=t0, p0=p0, v0=v0)  # for airborne_state
        keep = ka < kb  # a piece that opens and closes between two ticks is never seen
        by_tick = np.argsort(ka[keep], kind="stable")
        self._p = {name: a[keep][by_tick] for name, a in
                   dict(bomb=bomb, t0=t0, p0=p0, v0=v0, ncoll=ordinal, ka=ka, kb=kb).items()}
        # rows before each tick (pieces open at it: +1 at ka, -1 at kb), to size the chunks
        opened = np.bincount(self._p["ka"], minlength=self.n_ticks + 1)
        opened -= np.bincount(self._p["kb"], minlength=self.n_ticks + 1)
        self._rows_before = np.r_[0, np.cumsum(np.cumsum(opened[:self.n_ticks]))]

    @property
    def done(self) -> bool:
        return self._next_tick == self.n_ticks

    def chunks(self, max_rows: int = 1 << 16) -> Iterator[Chunk]:
        while not self.done:
            yield self.chunk(max_rows)

    def chunk(self, max_rows: int = 1 << 16) -> Chunk:
        """The next ticks (as many as keep the rows near ``max_rows``, at least one) and the events
        before each of them."""
        k0 = self._next_tick
        p = self._p
        ka, kb = p["ka"], p["kb"]
        rows = self._rows_before
        k1 = int(np.searchsorted(rows, rows[k0] + max_rows, side="right")) - 1
        k1 = min(self.n_ticks, max(k0 + 1, k1))
        # the open set: still open at k0, plus those opening before k1, kept in bomb order
        add = int(np.searchsorted(ka, k1, side="left"))
        opened = np.concatenate([self._open[kb[self._open] > k0], np.arange(self._added, add)])
        self._added = add
        opened = opened[np.argsort(p["bomb"][opened], kind="stable")]
        ticks = np.arange(k0, k1)
        mask = (ka[opened][None, :] <= ticks[:, None]) & (ticks[:, None] < kb[opened][None, :])
        row_tick, col = np.nonzero(mask)  # tick-major, bombs increasing within a tick
        piece = opened.take(col)
        ids = p["bomb"].take(piece)
        dt = self.tick_local.take(row_tick + k0) - p["t0"].take(piece)
        position, velocity = self.flight.advance(p["p0"].take(piece, axis=0), p["v0"].take(piece, axis=0), dt, ids)
        offsets = rows[k0:k1 + 1] - rows[k0]
        self._open = opened
        self._next_tick = k1
        e0 = int(self.events_before[k0 - 1]) if k0 else 0
        return Chunk(e0=e0, e1=int(self.events_before[k1 - 1]), tick=ticks, t=self.tick_t[k0:k1],
                     events_before=self.events_before[k0:k1], final=ticks == self.n_ticks - 1, offsets=offsets,
                     ids=ids, position=np.asarray(position, float).reshape(-1, 3),
                     velocity=np.asarray(velocity, float).reshape(-1, 3), n_collisions=p["ncoll"].take(piece))

    def airborne_state(self, t: float, processed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``SteppedRun.airborne_state(t)`` once the first ``processed`` events have been stepped."""
        q = self._all
        now, now_local = ((self.t_events[processed - 1], self.t_local_events[processed - 1]) if processed
                          else (self.origin, 0.0))
        t_local = now_local if t == now else t - self.origin
        open_ = np.flatnonzero((q["start"] < processed) & (processed <= q["end"]))
        ids = q["bomb"][open_]
        p, v = self.flight.advance(q["p0"][open_], q["v0"][open_], t_local - q["t0"][open_], ids)
        return ids, np.asarray(p, float).reshape(-1, 3), np.asarray(v, float).reshape(-1, 3)
