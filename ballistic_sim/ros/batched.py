"""The stream's items from a compiled run's array replay (``physics.replay``), encoded a chunk at a time.

What ``EruptionStream`` produces item by item from ``Timeline`` over ``SteppedRun`` (an event's message;
a tick's /clock, cloud and, every few ticks, markers), here for a chunk of ticks at once: the event
messages of the chunk packed as one array per kind (``wire.collisions``, ``wire.deposits``), the clouds'
rows of all its ticks gathered together, then cut into the same messages, byte for byte
(tests/test_replay.py). Memory: the replay's window of events (the run is computed in segments as the
stream goes, ``physics.replay``), one chunk's arrays and messages.
"""
from __future__ import annotations

from collections import deque

import numpy as np

from ..physics.compiled import layout as L
from ..physics.compiled.engine import CompiledEngine
from ..physics.engine import BurstEvent, EngineConfig
from ..physics.replay import ArrayReplay
from . import topics, wire


class BatchedItems:
    """The Timeline's items as messages, with the progress the node reports (``origin``, ``processed``,
    ``last_time``, ``airborne_state``) as ``SteppedRun`` and ``Timeline`` give it."""

    def __init__(self, initial, config, bombs: wire.BombTable, markers, marker_every: int,
                 max_rows: int = 1 << 16):
        engine_config = EngineConfig.from_scene(config.scene, config.collisions)
        self.compiled = CompiledEngine(initial, engine_config, "auto")
        self.replay = ArrayReplay(self.compiled, engine_config.flight_for(initial), config.state_rate,
                                  config.segment_events or None)
        self.config, self.bombs, self.markers, self.marker_every = config, bombs, markers, marker_every
        self.max_rows = max_rows
        self.origin = self.compiled.origin
        self.processed = 0  # events handed out
        self.last_time = self.origin
        self._items: deque[tuple[list, int]] = deque()  # (messages, events handed out after it)
        self._marked = 0  # log index up to which events went to the marker book

    # -- progress, as SteppedRun / Timeline ------------------------------------------------------------
    def airborne_state(self, t: float):
        """The state after the events handed out so far; events=batched, where collisions and deposits
        wait for their tick, after every event at or before ``t`` (the Timeline's rule, as a thermal
        frame between two ticks needs it)."""
        processed = self.processed
        if self.config.events != "each":
            processed = max(processed, self.replay.count_until(t))
        return self.replay.airborne_state(t, processed)

    @property
    def done(self) -> bool:
        return not self._items and self.replay.done

    def peek_time(self) -> float:
        if not self._items and not self.replay.done:
            self._fill()
        return self._items[0][0][0][0] if self._items else np.inf

    def next(self) -> list:
        """The messages of the next item ([] when done)."""
        if not self._items:
            if self.replay.done:
                return []
            self._fill()
        out, self.processed = self._items.popleft()
        self.last_time = out[0][0]
        return out

    # -- encoding a chunk --------------------------------------------------------------------------------
    def _fill(self) -> None:
        chunk = self.replay.chunk(self.max_rows)
        c, rep = self.config, self.replay
        each = c.events == "each"
        events = self._event_messages(chunk.e0, chunk.e1, each)
        batches = () if each else self._batches(chunk)
        rows = wire.cloud_rows_of(chunk.ids, chunk.position, chunk.velocity, self.bombs, chunk.n_collisions)
        clocks = wire.clocks(chunk.t) if c.publish_clock else None
        e = chunk.e0
        for j, k in enumerate(chunk.tick.tolist()):
            before = int(chunk.events_before[j])
            for n in range(e, before):
                if events[n - chunk.e0] is not None:  # batched: only the bursts
                    self._items.append(([events[n - chunk.e0]], n + 1))
            t = float(chunk.t[j])
            a, b = chunk.offsets[j], chunk.offsets[j + 1]
            out = [(t, topics.CLOCK, clocks[j])] if clocks is not None else []
            if not each:
                out += [(t, topic, messages[j]) for topic, counts, messages in batches if counts[j]]
            e = before
            out.append((t, topics.PARTICLES, wire.point_cloud(t, rows[a:b], c.frame_id)))
            if chunk.final[j] or k % self.marker_every == 0:
                self._mark(before)
                specs = self.markers.frame(chunk.ids[a:b], chunk.position[a:b], chunk.n_collisions[a:b],
                                           rep.landed_collisions)
                out.append((t, topics.MARKERS, wire.marker_array(t, c.frame_id, specs)))
            self._items.append((out, before))
        self._mark(chunk.e1)  # the book takes them in order either way; the next chunk may be in a new window

    def _mark(self, upto: int) -> None:
        """Hand the marker book the landings and collisions of the events before ``upto``."""
        rep = self.replay
        kind, ref, _ = rep.events(self._marked, upto)
        landed = ref[kind == L.DEPOSIT]
        if len(landed):
            self.markers.landed(rep.landing[landed, L.L_POS:L.L_POS + 3], landed)
        hits = ref[kind == L.COLLISION]
        if len(hits):
            pairs = rep.collision_pairs[hits]
            self.markers.collided(rep.collision_rows[hits, L.R_POINT:L.R_POINT + 3], pairs[:, 0], pairs[:, 1])
        self._marked = upto

    def _event_messages(self, e0: int, e1: int, each: bool) -> list:
        """(t, topic, bytes) of the log's events [e0, e1), in order; without ``each`` only the bursts'
        (None in the place of the rest)."""
        c, bombs = self.config, self.bombs
        kind, ref, t = self.replay.events(e0, e1)
        out = [None] * (e1 - e0)
        if each:
            hits = np.flatnonzero(kind == L.COLLISION)
            if len(hits):
                for n, data in zip(hits.tolist(), wire.collisions(t[hits], *self._collisions(ref[hits]), c.frame_id)):
                    out[n] = (float(t[n]), topics.COLLISIONS, data)
            landed = np.flatnonzero(kind == L.DEPOSIT)
            if len(landed):
                ids, position, velocity, n_col = self._landings(ref[landed])
                messages = wire.deposits(t[landed], ids, position, velocity, bombs, n_col, c.frame_id)
                for n, data in zip(landed.tolist(), messages):
                    out[n] = (float(t[n]), topics.DEPOSITS, data)
        engine = self.compiled
        for n in np.flatnonzero(kind == L.BURST).tolist():
            k = int(ref[n])
            event = BurstEvent(t=float(t[n]), burst=k, ids=engine._members[engine._mstart[k]:engine._mstart[k + 1]])
            out[n] = (event.t, topics.BURSTS, wire.burst(event, bombs, c.frame_id))
        return out

    def _batches(self, chunk) -> list:
        """events=batched: (topic, events per tick, a message per tick) for the collisions and for the
        deposits of the chunk's ticks, each tick's batch holding the events after the tick before."""
        c = self.config
        kind, ref, times = self.replay.events(chunk.e0, chunk.e1)
        out = []
        for code, topic in ((L.COLLISION, topics.COLLISION_BATCHES), (L.DEPOSIT, topics.DEPOSIT_BATCHES)):
            at = np.flatnonzero(kind == code)
            counts = np.bincount(np.searchsorted(chunk.events_before - chunk.e0, at, side="right"),
                                 minlength=len(chunk.t))
            if code == L.COLLISION:
                messages = wire.collision_batches(chunk.t, counts, times[at], *self._collisions(ref[at]), c.frame_id)
            else:
                ids, position, velocity, n_col = self._landings(ref[at])
                messages = wire.deposit_batches(chunk.t, counts, times[at], ids, position, velocity, self.bombs,
                                                n_col, c.frame_id)
            out.append((topic, counts, messages))
        return out

    def _collisions(self, rows: np.ndarray) -> tuple:
        """(pairs, rows, same_burst) of the run's collision rows ``rows``."""
        rep, burst = self.replay, self.bombs.burst
        pairs = rep.collision_pairs[rows]
        return pairs, rep.collision_rows[rows], burst.take(pairs[:, 0]) == burst.take(pairs[:, 1])

    def _landings(self, ids: np.ndarray) -> tuple:
        """(ids, position, velocity) of the landings of bombs ``ids``; then their collision counts."""
        rep = self.replay
        land = rep.landing[ids]
        return ids, land[:, L.L_POS:L.L_POS + 3], land[:, L.L_VEL:L.L_VEL + 3], rep.landed_collisions.take(ids)
