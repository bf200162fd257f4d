"""One eruption as the sequence of ROS messages it publishes: (sim time, topic, CDR bytes).

The eruption node paces this sequence against the wall clock and publishes the bytes; the offline
recorder writes them straight into MCAP. Both therefore emit the same bytes with the same stamps. The
messages are encoded from numpy arrays by ``wire`` (no ROS message objects); a compiled run is replayed
as arrays, a chunk of ticks at a time (``batched``), the reference engine event by event.
"""
from __future__ import annotations

import functools
import weakref
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from typing import Iterator

import numpy as np

from ..physics.engine import BurstEvent, CollisionEvent, DepositEvent, Engine, EngineConfig
from ..physics.memory import require_memory
from ..physics.sampling import sample
from ..physics.scene import Scene, as_run, scene_yaml
from ..physics.replay import SEGMENT_EVENTS, NotReplayable
from ..physics.timeline import StateTick, Timeline
from . import topics, wire
from .batched import BatchedItems
from .markers import MarkerBook


ENGINES = ("compiled", "python")


@dataclass(frozen=True)
class StreamConfig:
    scene: Scene
    seed: int
    collisions: bool = True
    state_rate: float = 50.0
    marker_rate: float = 10.0
    frame_id: str = "vent"
    publish_clock: bool = True
    engine: str = "compiled"  # or "python" (the reference engine): the same messages either way
    render_threads: int = 0  # thermal frames render on this many threads (0: one per CPU); the same frames
    batched: bool = True  # compiled: replay the run as arrays (ros/batched.py); the same bytes
    events: str = "each"  # or "batched": collisions and deposits in one message per state tick (topics.EVENTS)
    segment_events: int = SEGMENT_EVENTS  # compiled, batched: the run computed ~this many events at a time as
    # it streams (memory: a window of events); 0: the whole run before the first message

    def __post_init__(self):
        if self.engine not in ENGINES:
            raise ValueError(f"engine must be one of {ENGINES}, got {self.engine!r}")
        if not (isinstance(self.segment_events, int) and self.segment_events >= 0):
            raise ValueError(f"segment_events must be an integer >= 0, got {self.segment_events!r}")
        topics.unused_event_topics(self.events)  # raises for an unknown setting

    def make_engine(self, initial):
        """The engine that runs the eruption, stepped event by event."""
        config = EngineConfig.from_scene(self.scene, self.collisions)
        if self.engine == "python":
            return Engine(initial, config)
        from ..physics.compiled import SteppedRun

        return SteppedRun(initial, config)

    def resolved_scene(self) -> Scene:
        """The scene exactly as run (seed and collision switch applied): what a recording stores."""
        return as_run(self.scene, self.seed, self.collisions)


class _ThermalCamera:
    """Frames of the scene's camera on the sim-time grid origin + k / frame_rate, rendered from the
    engine's exact state (the same frames as observation.frames.SimulatedObservation), on a pool of
    threads: ``frame`` takes the state and the noise now, in order, and returns the frame to come."""

    def __init__(self, scene: Scene, initial, seed: int, origin: float, threads: int):
        from ..observation.frames import bomb_temperatures
        from ..observation.thermal import ThermalRenderer, render_threads

        self.camera = scene.camera
        self.initial = initial
        self.renderer = ThermalRenderer.from_scene(scene.camera)
        self.temperatures = bomb_temperatures
        self.rng = np.random.default_rng(seed)
        self.origin = origin
        self.k = 0
        self.threads = threads = threads or render_threads()
        self._pool = ThreadPoolExecutor(threads, thread_name_prefix="render") if threads > 1 else None
        if self._pool is not None:
            weakref.finalize(self, self._pool.shutdown, wait=False, cancel_futures=True)

    @property
    def next_time(self) -> float:
        return self.origin + self.k / self.camera.frame_rate

    def frame(self, engine) -> list:
        """The messages of the next frame; the image's bytes are a Future while it renders."""
        t = self.next_time
        self.k += 1
        ids, p, _ = engine.airborne_state(t)
        temps = self.temperatures(self.camera, self.initial, ids, t)
        render = self.renderer.render_job(p, self.initial.diameter[ids], temps, self.rng)
        encoding = self.camera.sensor.encoding

        def image() -> bytes:
            return wire.image(t, render(), encoding, wire.THERMAL_FRAME_ID)
        return [(t, topics.THERMAL_IMAGE, self._pool.submit(image) if self._pool else image()),
                (t, topics.THERMAL_INFO, wire.camera_info(t, self.camera.camera_info, wire.THERMAL_FRAME_ID))]


class _HeldEvents:
    """events=batched, event by event: the Timeline's bursts and ticks as its items, the collisions and
    deposits between them taken as they come and ``held`` for the next tick's batches (never one after
    the next thermal frame's time, ``until()``: the frame is due first and sees the state after exactly
    the events at or before it, as without batching)."""

    def __init__(self, timeline: Timeline, engine, markers: MarkerBook, until):
        self.timeline, self.engine, self.markers, self.until = timeline, engine, markers, until
        self.held: tuple[list, list] = ([], [])  # collisions, (deposit, its bomb's collision count)
        self._next = None  # the next item, taken from the timeline
        self.last_time = timeline.last_time

    def _take_events(self) -> None:
        """Hold the collisions and deposits that come next, up to the next burst or tick (``_next``)."""
        while self._next is None and not self.timeline.done and self.timeline.peek_time() <= self.until():
            item = self.timeline.next()
            if isinstance(item, CollisionEvent):
                self.held[0].append(item)
            elif isinstance(item, DepositEvent):
                self.held[1].append((item, int(self.engine.n_collisions[item.id])))
            else:
                self._next = item
                continue
            self.markers.on_event(item)

    def peek_time(self) -> float:
        self._take_events()
        return self._next.t if self._next is not None else self.timeline.peek_time()

    @property
    def done(self) -> bool:
        return self._next is None and self.timeline.done

    def next(self):
        """The next burst or tick (None at the end); called when no frame is due before it."""
        self._take_events()
        item, self._next = self._next, None
        if item is not None:
            self.last_time = item.t
        return item


MAX_AHEAD = 10_000  # items produced ahead of the consumer while frames render


class EruptionStream:
    """Messages of one eruption, item by item. ``counts`` and ``engine`` describe the progress so far.

    With a camera, items are produced ahead of the consumer while up to ``render_threads`` frames
    render (at most MAX_AHEAD items), and handed out in time order once their frame is done; ``counts``
    counts what was handed out."""

    def __init__(self, config: StreamConfig):
        self.config = config
        require_memory(config.scene, "stream")
        self.initial = sample(config.scene, config.seed)
        self.bombs = wire.BombTable(self.initial)
        self.markers = MarkerBook(self.initial)
        self._marker_every = max(1, round(config.state_rate / config.marker_rate))
        self.batched = self._batched()
        if self.batched is not None:  # it reports progress as the engine and timeline would
            self.engine = self.timeline = self.batched
        else:
            self.engine = config.make_engine(self.initial)
            self.timeline = Timeline(self.engine, config.state_rate)
            if config.events == "batched":
                self.timeline = _HeldEvents(self.timeline, self.engine, self.markers, self._next_frame_time)
        self.counts = {"bursts": 0, "collisions": 0, "deposits": 0}
        self.thermal = (_ThermalCamera(config.scene, self.initial, config.seed, self.engine.origin,
                                       config.render_threads)
                        if config.scene.camera is not None else None)
        self._ahead: deque[list] = deque()  # produced, not yet handed out
        self._rendering = 0  # frames among them still rendering

    def _batched(self) -> BatchedItems | None:
        """The array replay where it applies: the compiled engine, and a run it takes (else, and for
        ``batched=False``, event by event). A camera's frames take the state from it as from the engine:
        after the events handed out so far."""
        c = self.config
        if not (c.batched and c.engine == "compiled"):
            return None
        try:
            return BatchedItems(self.initial, c, self.bombs, self.markers, self._marker_every)
        except NotReplayable:
            return None

    def _next_frame_time(self) -> float:
        return np.inf if self.thermal is None else self.thermal.next_time

    def _frame_due(self) -> bool:
        """A frame at t is due once every item at or before t is out; the last one at the last event."""
        if self.thermal is None:
            return False
        t, t_item = self.thermal.next_time, self.timeline.peek_time()
        return t < t_item if t_item != np.inf else t <= self.timeline.last_time

    @property
    def done(self) -> bool:
        return not self._ahead and self.timeline.done and not self._frame_due()

    def peek_time(self) -> float:
        if self._ahead:
            return self._ahead[0][0][0]
        return self.thermal.next_time if self._frame_due() else self.timeline.peek_time()

    @functools.cached_property
    def scene_yaml(self) -> str:
        """The resolved scene as YAML (what the scene topic carries and a recording's metadata holds)."""
        return scene_yaml(self.config.resolved_scene())

    def scene_message(self) -> tuple[float, topics.Topic, bytes]:
        """The resolved scene (std_msgs/String), latched at the start of the eruption."""
        return self.engine.origin, topics.SCENE, wire.string(self.scene_yaml)

    def next(self) -> list[tuple[float, topics.Topic, bytes]]:
        """The messages of the next timeline item ([] when the eruption is over)."""
        if not self._ahead:
            out = self._produce()
            if not self._rendering:  # nothing renders: hand it out at once (always, without a camera)
                return self._hand_out(out)
            self._ahead.append(out)
        while self._rendering and self._rendering < self.thermal.threads and len(self._ahead) < MAX_AHEAD:
            produced = self._produce()
            if not produced:
                break
            self._ahead.append(produced)
        out = []
        for t, topic, data in self._ahead.popleft():
            if isinstance(data, Future):
                data = data.result()
                self._rendering -= 1
            out.append((t, topic, data))
        return self._hand_out(out)

    def _hand_out(self, out: list) -> list:
        for _, topic, data in out:
            if name := _COUNTED.get(topic.name):
                self.counts[name] += wire.batch_length(data) if topic.name in topics.BATCHES else 1
        return out

    def _produce(self) -> list:
        """The messages of the next item in time order, frames still rendering ([] at the end)."""
        c = self.config
        if self._frame_due():
            frame = self.thermal.frame(self.engine)
            self._rendering += isinstance(frame[0][2], Future)
            t = frame[0][0]
            return ([(t, topics.CLOCK, wire.clock(t))] if c.publish_clock else []) + frame
        if self.batched is not None:
            return self.batched.next()
        item = self.timeline.next()
        if item is None:
            return []
        if isinstance(item, StateTick):  # /clock on the sim-time grid: per event it would be 8e4 Hz at 2e5 bombs
            out = [(item.t, topics.CLOCK, wire.clock(item.t))] if c.publish_clock else []
            out += self._batches(item.t)
            n_col = self.engine.n_collisions
            rows = wire.cloud_rows(item, self.bombs, n_col)
            out.append((item.t, topics.PARTICLES, wire.point_cloud(item.t, rows, c.frame_id)))
            if item.final or item.index % self._marker_every == 0:
                markers = self.markers.tick(item, n_col)
                out.append((item.t, topics.MARKERS, wire.marker_array(item.t, c.frame_id, markers)))
            return out
        self.markers.on_event(item)
        if isinstance(item, BurstEvent):
            return [(item.t, topics.BURSTS, wire.burst(item, self.bombs, c.frame_id))]
        if isinstance(item, CollisionEvent):
            return [(item.t, topics.COLLISIONS, wire.collision(item, c.frame_id))]
        n = int(self.engine.n_collisions[item.id])
        return [(item.t, topics.DEPOSITS, wire.deposit(item, self.bombs, n, c.frame_id))]

    def _batches(self, t: float) -> list:
        """events=batched: the held collisions and deposits as one message each (none if there are none)."""
        if self.config.events == "each":
            return []
        hits, landed = self.timeline.held
        out = []
        if hits:
            times, pairs, rows, same = wire.collision_rows(hits)
            out.append((t, topics.COLLISION_BATCHES, wire.collision_batch(t, times, pairs, rows, same,
                                                                          self.config.frame_id)))
        if landed:
            ids = np.array([e.id for e, _ in landed], dtype=np.int64)
            out.append((t, topics.DEPOSIT_BATCHES, wire.deposit_batch(
                t, np.array([e.t for e, _ in landed]), ids, np.array([e.position for e, _ in landed]),
                np.array([e.velocity for e, _ in landed]), self.bombs, np.array([n for _, n in landed]),
                self.config.frame_id)))
        self.timeline.held = ([], [])
        return out

    def messages(self) -> Iterator[tuple[float, topics.Topic, bytes]]:
        """Everything, in publication order: the scene, then every item's messages."""
        yield self.scene_message()
        while out := self.next():
            yield from out


_COUNTED = {topics.BURSTS.name: "bursts", topics.COLLISIONS.name: "collisions", topics.DEPOSITS.name: "deposits",
            topics.COLLISION_BATCHES.name: "collisions", topics.DEPOSIT_BATCHES.name: "deposits"}
