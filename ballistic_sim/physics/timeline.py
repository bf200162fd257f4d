"""An eruption as one time-ordered stream of events and regular state samples.

Streaming sinks (the ROS node, recorders) want both: every event at its exact time, and snapshots of
all airborne bombs on a fixed sim-time grid. Merging them here keeps the rule in one place: a
snapshot at time t shows the state after every event at or before t. Ticks fall on the grid
origin + k / rate; one last tick at the time of the final event closes the stream (nothing airborne),
so sinks that draw state see every bomb land. ``replay.ArrayReplay`` gives a compiled run's same items
as numpy chunks (what the stream uses).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Union

import numpy as np

from .engine import Engine, Event


@dataclass(frozen=True)
class StateTick:
    t: float
    index: int  # k: the tick is at origin + k / rate (the closing tick is off the grid)
    ids: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    final: bool = False  # the closing tick


Item = Union[Event, StateTick]


class Timeline:
    def __init__(self, engine: Engine, state_rate: float):
        if not state_rate > 0:
            raise ValueError(f"state_rate must be > 0 Hz, got {state_rate!r}")
        self.engine = engine
        self.rate = float(state_rate)
        self._k = 0
        self._closed = False
        self.last_time = engine.origin  # time of the last item handed out

    def _tick_time(self) -> float:
        return self.engine.origin + self._k / self.rate

    def peek_time(self) -> float:
        """Time of the next item; inf once the eruption is over (no ticks after the last event)."""
        t_event = self.engine.next_event_time()
        t_tick = self._tick_time()
        if t_event == np.inf and t_tick > self.engine.now:
            return np.inf if self._closed else self.engine.now
        return min(t_event, t_tick)

    @property
    def done(self) -> bool:
        return self.peek_time() == np.inf

    def next(self) -> Item | None:
        """The next item in time order (events before a tick at the same instant); None when done."""
        while not self.done:
            if self.engine.next_event_time() <= self._tick_time():
                event = self.engine.step()
                if event is None:  # a no-op contact: nothing to report
                    continue
                self.last_time = event.t
                return event
            t = self._tick_time()
            if t > self.engine.now and self.engine.next_event_time() == np.inf:
                t, self._closed = self.engine.now, True
            elif t == self.engine.now and self.engine.next_event_time() == np.inf:
                self._closed = True  # the grid tick falls on the final event itself
            ids, p, v = self.engine.airborne_state(t)
            tick = StateTick(t=t, index=self._k, ids=ids, position=p, velocity=v, final=self._closed)
            self._k += 1
            self.last_time = t
            return tick
        return None
