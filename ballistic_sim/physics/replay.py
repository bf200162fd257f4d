"""A compiled run replayed as arrays: the Timeline's items (events and state ticks) in numpy batches.

``Timeline`` over ``SteppedRun`` hands out the same items one Python object at a time, moving the
trajectory anchors on event by event and gathering the airborne bombs per tick. Here the run's log is
turned into *pieces* (a bomb's flight from one of its events, burst or collision, to the next,
collision or deposition: its anchor, and the log positions where it starts and ends), and a chunk of
consecutive ticks is answered at once: which pieces are open at each tick, and where their bombs are.

The items and numbers are the Timeline's, bit for bit (tests/test_replay.py): a tick at ``t`` follows
every event at or before ``t`` (the ticks on the grid origin + k / rate, then one closing tick at the
last event); it holds the bombs airborne then in increasing id, each advanced by the run's flight model
from its anchor with ``t_local - t0`` exactly as ``TrajectoryStore.state_local`` (the engine clock of the
last event when ``t`` is that event's time, else ``t - origin``). The flight model is called on all
rows of a chunk together: its ``advance`` is elementwise (the parabola's arithmetic; drag's per-bomb
dense output), so the values do not depend on how rows are batched.

The run is computed in *segments* as the replay goes (``CompiledEngine.advance``: the loop pauses at a
horizon and resumes, the same events), so memory is a window of events, not the whole run's: the
window holds the events after the last tick handed out and the segment's new ones, and the pieces
still open where it starts are carried into it (at most one a bomb: O(bombs airborne)). A segment
reaches a tick a little past its horizon's, so that every event at or before the tick is in; a tick is
handed out once an event after it is known or the run is over (only then can it be the closing tick).
Segments aim at ``segment_events`` events (their length in ticks adapts); ``None`` runs the whole
eruption as one (the outputs then are the engine's own buffers, no copy). The next segment is computed
on a thread while the window's ticks are handed out (the compiled loop releases the GIL), so a stream
costs about the larger of the physics and the encoding, not their sum; the replay reads the engine only
between segments (its own copies of the depositions serve the messages).
"""
from __future__ import annotations

import weakref
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Iterator, NamedTuple

import numpy as np

from .compiled import layout as L
from .compiled.engine import Segment

SEGMENT_EVENTS = 1 << 16  # events a compiled segment aims at: ~45 MB of window and pieces at most
_OPEN = np.iinfo(np.int64).max  # a piece's end while its bomb's next event is not computed yet
_MARGIN = 1e-9  # a segment's horizon past its last tick (relative): every event at or before the tick is in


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


class Events(NamedTuple):
    """The log's events ``[e0, e1)``: kind, reference (burst index, bomb id, or the collision's row in
    ``ArrayReplay.collision_rows``) and absolute time."""

    kind: np.ndarray
    ref: np.ndarray
    t: np.ndarray


class NotReplayable(Exception):
    """Raised for runs this replay does not take (the stream then steps the run event by event)."""


class ArrayReplay:
    """The Timeline of one compiled run at ``state_rate``, chunk by chunk, computing the run segment by
    segment (or taking ``engine.run()``'s whole result if it was run already)."""

    def __init__(self, engine, flight, state_rate: float, segment_events: int | None = SEGMENT_EVENTS):
        if not state_rate > 0:
            raise ValueError(f"state_rate must be > 0 Hz, got {state_rate!r}")
        if segment_events is not None and not segment_events >= 1:
            raise ValueError(f"segment_events must be >= 1 or None, got {segment_events!r}")
        self.engine, self.flight, self.origin, self.rate = engine, flight, engine.origin, float(state_rate)
        self.segment_events = segment_events
        self._span = 1  # ticks a segment reaches (adapted to segment_events)
        self._next_tick = 0  # the next tick to hand out
        self._cut = 0  # the events before it
        self.n_ticks = 0  # ticks known so far; every tick once the run is over
        self.over = False  # the run is over (its last segment is in the window)
        self.n_events = 0  # events computed so far
        # the window: events [w0, n_events), their collision rows, and the clock of event w0 - 1
        self.w0 = 0
        self.kind = self.ref = np.zeros(0, np.int64)
        self.t_events = self.t_local_events = np.zeros(0)
        self.collision_rows, self.collision_pairs = np.zeros((0, L.ROW_COLUMNS)), np.zeros((0, 2), np.int64)
        self._before = (self.origin, 0.0)
        self._all = _no_pieces()  # every piece open in the window (airborne_state, carrying)
        n = len(engine.initial)
        self.landing = np.full((n, L.LAND_COLUMNS), np.nan)  # the depositions so far (layout's L_ columns)
        self.landed_collisions = np.zeros(n, np.int64)  # a landed bomb's collisions (its final count)
        self._pending: tuple[Future, int] | None = None  # the next segment, computing, and the tick it reaches
        self._pool = None
        if segment_events is not None and engine.result is None:
            self._pool = ThreadPoolExecutor(1, thread_name_prefix="segments")
            weakref.finalize(self, self._pool.shutdown, wait=False, cancel_futures=True)
        self._extend()
        if self.over and self.n_events == 0:
            raise NotReplayable("no events")

    # -- segments --------------------------------------------------------------------------------------
    def _extend(self) -> None:
        """Take segments until the window holds a tick to hand out (or the run is over); then start
        computing the next one."""
        while not (self._next_tick < self.n_ticks or self.over):
            segment, reach = self._segment()
            self._window(segment)
            self._ticks(reach)
            self._pieces()
        if self._pool is not None and self._pending is None and not self.over:
            self._ask()

    def _segment(self):
        """The engine's next segment, and the last tick it makes known (None: all, the run being over)."""
        engine = self.engine
        if engine.result is not None:  # run() already ran: its whole log is one segment
            r = engine.result
            return Segment(r.log_kind, r.log_ref, r.collision_rows, r.collision_pairs, done=True), None
        if self.segment_events is None:
            return engine.advance(np.inf), None
        if self._pending is None:
            self._ask()
        (future, reach), self._pending = self._pending, None
        segment = future.result()
        n = len(segment.log_kind)
        self._span = int(min(4 * self._span, max(1, self._span * self.segment_events // n))) if n else 4 * self._span
        return segment, reach

    def _ask(self) -> None:
        """Start computing the segment that reaches ``_span`` ticks past the known ones."""
        reach = self.n_ticks + self._span - 1
        horizon = reach / self.rate
        self._pending = self._pool.submit(self.engine.advance, horizon + _MARGIN * (1.0 + abs(self.origin) + horizon)), reach

    def _window(self, segment) -> None:
        """The window: the events after the last tick handed out, then the segment's."""
        kind, ref = segment.log_kind.astype(np.int64), segment.log_ref.astype(np.int64)
        initial, origin, landing = self.engine.initial, self.origin, self.landing
        t_local, t = np.empty(len(kind)), np.empty(len(kind))
        b, d, c = kind == L.BURST, kind == L.DEPOSIT, kind == L.COLLISION
        landed = ref[d]  # copied while the engine waits: the next segment may start it again (engine.advance)
        landing[landed] = self.engine.landing[landed]
        self.landed_collisions[landed] = self.engine.n_collisions[landed]
        t_local[b] = np.asarray(initial.burst_times, float)[ref[b]] - origin
        t[b] = t_local[b] + origin
        t_local[d], t[d] = landing[ref[d], L.L_T_LOCAL], landing[ref[d], L.L_T]
        rows = segment.collision_rows
        t_local[c], t[c] = rows[ref[c], L.R_T_LOCAL], rows[ref[c], L.R_T]
        cut = self._cut  # the first event after the last tick handed out: the new window starts there
        self._before = ((self.t_events[cut - 1 - self.w0], self.t_local_events[cut - 1 - self.w0])
                        if cut > self.w0 else self._before)
        keep = slice(cut - self.w0, None)
        tail = self.kind[keep]
        if len(tail):  # the new segment's rows come after the kept ones
            held = np.flatnonzero(tail == L.COLLISION)
            kept_rows = self.ref[keep][held]
            ref[c] += len(kept_rows)
            tail_ref = self.ref[keep].copy()
            tail_ref[held] = np.arange(len(kept_rows))
            rows = np.concatenate([self.collision_rows[kept_rows], rows])
            pairs = np.concatenate([self.collision_pairs[kept_rows], segment.collision_pairs])
            kind, ref = np.concatenate([tail, kind]), np.concatenate([tail_ref, ref])
            t, t_local = np.concatenate([self.t_events[keep], t]), np.concatenate([self.t_local_events[keep], t_local])
        else:
            pairs = segment.collision_pairs
        if np.any(np.diff(t) < 0) or (len(t) and t[0] < self._before[0]):  # the tick rule needs a time-ordered log
            raise NotReplayable("event times are not in order")
        self._carry = self._open_at(cut)
        self.w0, self.n_events, self.over = cut, cut + len(kind), segment.done
        self.kind, self.ref, self.t_events, self.t_local_events = kind, ref, t, t_local
        self.collision_rows, self.collision_pairs = rows, pairs.astype(np.int64, copy=False)

    def _ticks(self, reach: int | None) -> None:
        """The window's ticks (``Timeline.next``'s rule): the grid ticks up to ``reach`` that an event
        is known to follow, or, the run being over, every one up to the closing tick at the last event."""
        k0, origin, t = self._next_tick, self.origin, self.t_events
        # each event's clock, after that of event w0 - 1 (index: events before a tick - w0)
        clock_t, clock_local = np.r_[self._before[0], t], np.r_[self._before[1], self.t_local_events]
        if self.over:
            now = clock_t[-1]
            n = max(2, int(np.ceil((now - origin) * self.rate)) + 2 - k0)
            while True:  # enough grid ticks to pass the last event
                grid = origin + np.arange(k0, k0 + n) / self.rate
                if grid[-1] >= now:
                    break
                n *= 2
        else:
            grid = origin + np.arange(k0, reach + 1) / self.rate
        before = self.w0 + np.searchsorted(t, grid, side="right")  # the events at or before each tick
        if self.over:
            count = int(np.argmax(before == self.n_events)) + 1  # the first tick after every event closes
        else:
            count = int(np.searchsorted(before, self.n_events, side="left"))  # ticks an event follows
        tick_t, before = grid[:count].copy(), before[:count]
        last = before - self.w0  # the last event before each tick: the clock it leaves
        on_event = tick_t == clock_t[last]
        tick_local = np.where(on_event, clock_local[last], tick_t - origin)
        if self.over:  # the closing tick, at the last event
            tick_t[-1], tick_local[-1] = clock_t[-1], clock_local[-1]
        self._k0, self._tick_t, self._tick_local, self._eb = k0, tick_t, tick_local, before
        self.n_ticks = k0 + count

    def _pieces(self) -> None:
        """The window's pieces: those carried in (open where it starts), then one per member of each
        burst and two per collision (i and j, from their states after the contact), each ending at its
        bomb's next piece, else its deposition, else open past the window."""
        engine, initial = self.engine, self.engine.initial
        kind, ref, w0 = self.kind, self.ref, self.w0
        bursts = np.flatnonzero(kind == L.BURST)
        sizes = engine._mstart[ref[bursts] + 1] - engine._mstart[ref[bursts]]
        members = np.concatenate([engine._members[engine._mstart[k]:engine._mstart[k + 1]] for k in ref[bursts]]
                                 ) if len(bursts) else np.zeros(0, np.int64)
        b_start = np.repeat(bursts, sizes)
        hits = np.flatnonzero(kind == L.COLLISION)
        rows = self.collision_rows[ref[hits]]
        pairs = self.collision_pairs[ref[hits]]
        c = self._carry
        bomb = np.concatenate([c["bomb"], members, pairs[:, 0], pairs[:, 1]])
        start = np.concatenate([np.full(len(c["bomb"]), -1, np.int64), w0 + b_start, w0 + hits, w0 + hits])
        first_ncoll = np.concatenate([c["ncoll"], np.zeros(len(members) + 2 * len(hits), np.int64)])
        t0 = np.concatenate([c["t0"], self.t_local_events[b_start], rows[:, L.R_T_LOCAL], rows[:, L.R_T_LOCAL]])
        p0 = np.concatenate([c["p0"], initial.position[members], rows[:, L.R_POS_I:L.R_POS_I + 3],
                             rows[:, L.R_POS_J:L.R_POS_J + 3]])
        v0 = np.concatenate([c["v0"], initial.velocity[members], rows[:, L.R_V_I:L.R_V_I + 3],
                             rows[:, L.R_V_J:L.R_V_J + 3]])
        order = np.lexsort((start, bomb))  # by bomb, then in log order
        bomb, start, t0, p0, v0, first_ncoll = (a[order] for a in (bomb, start, t0, p0, v0, first_ncoll))
        first = np.r_[True, bomb[1:] != bomb[:-1]]
        end = np.full(len(bomb), _OPEN, np.int64)  # a piece ends at its bomb's deposition in the window ...
        landed = np.flatnonzero(kind == L.DEPOSIT)
        if len(landed):
            by_bomb = np.argsort(ref[landed])
            landed_bombs = ref[landed][by_bomb]
            at = np.minimum(np.searchsorted(landed_bombs, bomb), len(landed_bombs) - 1)
            end = np.where(landed_bombs[at] == bomb, w0 + landed[by_bomb][at], _OPEN)
        end[:-1] = np.where(first[1:], end[:-1], start[1:])  # ... or at its next piece
        group = np.maximum.accumulate(np.where(first, np.arange(len(bomb)), 0))
        ncoll = first_ncoll[group] + np.arange(len(bomb)) - group  # a bomb's collisions before each piece
        # the ticks each piece is open at: start processed, end not (events_before in (start, end])
        eb, k0 = self._eb, self._k0
        ka = k0 + np.searchsorted(eb, start, side="right")
        kb = k0 + np.searchsorted(eb, end, side="right")
        self._all = dict(bomb=bomb, start=start, end=end, t0=t0, p0=p0, v0=v0, ncoll=ncoll)
        keep = ka < kb  # a piece that opens and closes between two ticks is never seen
        by_tick = np.argsort(ka[keep], kind="stable")
        self._p = {name: a[keep][by_tick] for name, a in
                   dict(bomb=bomb, t0=t0, p0=p0, v0=v0, ncoll=ncoll, ka=ka, kb=kb).items()}
        # rows before each tick (pieces open at it: +1 at ka, -1 at kb), to size the chunks
        n = len(eb)
        opened = np.bincount(np.minimum(self._p["ka"] - k0, n), minlength=n + 1)
        opened -= np.bincount(np.minimum(self._p["kb"] - k0, n), minlength=n + 1)
        self._rows_before = np.r_[0, np.cumsum(np.cumsum(opened[:n]))]
        self._open = np.zeros(0, np.int64)  # pieces open at the last chunk, by bomb
        self._added = 0  # pieces (by first tick) taken into the open set so far

    def _open_at(self, processed: int) -> dict:
        """The pieces open once the first ``processed`` events are done (one per bomb in the air)."""
        q = self._all
        open_ = (q["start"] < processed) & (processed <= q["end"])
        return {name: a[open_] for name, a in q.items()}

    # -- ticks -----------------------------------------------------------------------------------------
    @property
    def done(self) -> bool:
        return self.over and self._next_tick == self.n_ticks

    def chunks(self, max_rows: int = 1 << 16) -> Iterator[Chunk]:
        while not self.done:
            yield self.chunk(max_rows)

    def chunk(self, max_rows: int = 1 << 16) -> Chunk:
        """The next ticks (as many as keep the rows near ``max_rows``, at least one, within a window)
        and the events before each of them."""
        self._extend()
        k0, base = self._next_tick, self._k0
        p = self._p
        ka, kb = p["ka"], p["kb"]
        rows = self._rows_before
        j0 = k0 - base
        j1 = int(np.searchsorted(rows, rows[j0] + max_rows, side="right")) - 1
        k1 = base + min(len(self._eb), max(j0 + 1, j1))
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
        dt = self._tick_local.take(row_tick + j0) - p["t0"].take(piece)
        position, velocity = self.flight.advance(p["p0"].take(piece, axis=0), p["v0"].take(piece, axis=0), dt, ids)
        offsets = rows[j0:k1 - base + 1] - rows[j0]
        self._open = opened
        self._next_tick = k1
        eb = self._eb[j0:k1 - base]
        self._cut = int(eb[-1])
        e0 = int(self._eb[j0 - 1]) if j0 else self.w0
        return Chunk(e0=e0, e1=int(eb[-1]), tick=ticks, t=self._tick_t[j0:k1 - base], events_before=eb,
                     final=ticks == self.n_ticks - 1 if self.over else np.zeros(len(ticks), bool), offsets=offsets,
                     ids=ids, position=np.asarray(position, float).reshape(-1, 3),
                     velocity=np.asarray(velocity, float).reshape(-1, 3), n_collisions=p["ncoll"].take(piece))

    # -- events and state, within the window -------------------------------------------------------------
    def events(self, e0: int, e1: int) -> Events:
        """The log's events ``[e0, e1)`` (within the window: after the last tick handed out)."""
        a, b = e0 - self.w0, e1 - self.w0
        if a < 0 or b > len(self.kind):
            raise IndexError(f"events [{e0}, {e1}) are not in the window [{self.w0}, {self.n_events})")
        return Events(self.kind[a:b], self.ref[a:b], self.t_events[a:b])

    def count_until(self, t: float) -> int:
        """How many events are at or before ``t`` (t within the window's span)."""
        return self.w0 + int(np.searchsorted(self.t_events, t, side="right"))

    def airborne_state(self, t: float, processed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``SteppedRun.airborne_state(t)`` once the first ``processed`` events have been stepped
        (``processed`` within the window)."""
        if not self.w0 <= processed <= self.n_events:
            raise IndexError(f"event {processed} is not in the window [{self.w0}, {self.n_events}]")
        j = processed - 1 - self.w0
        now, now_local = (self.t_events[j], self.t_local_events[j]) if j >= 0 else self._before  # (origin, 0) at 0
        t_local = now_local if t == now else t - self.origin
        q = self._open_at(processed)
        ids = q["bomb"]
        p, v = self.flight.advance(q["p0"], q["v0"], t_local - q["t0"], ids)
        return ids, np.asarray(p, float).reshape(-1, 3), np.asarray(v, float).reshape(-1, 3)


def _no_pieces() -> dict:
    z = np.zeros(0, np.int64)
    return dict(bomb=z, start=z, end=z, t0=np.zeros(0), p0=np.zeros((0, 3)), v0=np.zeros((0, 3)), ncoll=z)
