"""SteppedRun: a compiled run handed out event by event, as the reference engine steps.

Streaming sinks (the eruption node, the MCAP recorder, the thermal camera) drive an engine with
``next_event_time()``, ``step()`` and ``airborne_state(t)``. ``SteppedRun`` runs the whole eruption
compiled first (``CompiledEngine.run()``: the same events, bit for bit) and then replays its log; it
keeps the anchors (time, position, velocity of each bomb's last event) as the reference engine does, so
``airborne_state`` gives the reference's numbers exactly at any instant. The first call waits for the
whole run (Table 2: ~15 ms; the reference engine would need ~1.3 s for the same events).
"""
from __future__ import annotations

import numpy as np

from ..engine import AIRBORNE, DEPOSITED, PENDING, BurstEvent, CollisionEvent, Engine, EngineConfig, Event
from ..sampling import InitialState
from .engine import CompiledEngine


class SteppedRun:
    """The reference engine's streaming interface (``Engine``) over one compiled run."""

    def __init__(self, initial: InitialState, config: EngineConfig, broadphase: str = "auto"):
        self.compiled = CompiledEngine(initial, config, broadphase)
        self.log = self.compiled.run()
        self.initial, self.config = initial, config
        self.origin = self.compiled.origin
        self.now, self.now_local = self.origin, 0.0
        self.processed = 0
        n = len(initial)
        # the reference engine's names: its airborne_state reads exactly these (borrowed below)
        self._g = config.gravity
        self._t0 = np.zeros(n)
        self._p0 = initial.position.copy()
        self._v0 = initial.velocity.copy()
        self._status = np.full(n, PENDING, dtype=np.int8)
        self.n_collisions = np.zeros(n, dtype=np.int64)  # so far, as the replay goes
        self._replay = self.compiled.events()
        self._next = 0  # log index of the next event

    airborne_state = Engine.airborne_state
    done = Engine.done
    events = Engine.events

    def next_event_time(self) -> float:
        log = self.log
        if self._next == len(log.log_kind):
            return np.inf
        return self.compiled._times(int(log.log_kind[self._next]), int(log.log_ref[self._next]))[1]

    def step(self) -> Event | None:
        """The next event, with the anchors moved on as the reference engine moves them (None at the end)."""
        event = next(self._replay, None)
        if event is None:
            return None
        self._next += 1
        self.processed += 1
        self.now, self.now_local = self.compiled.now, self.compiled.now_local
        if isinstance(event, BurstEvent):
            self._t0[event.ids] = self.now_local
            self._status[event.ids] = AIRBORNE
        elif isinstance(event, CollisionEvent):
            pair = [event.i, event.j]
            self._t0[pair] = self.now_local
            self._p0[pair] = event.position_i, event.position_j
            self._v0[pair] = event.velocity_i, event.velocity_j
            self.n_collisions[pair] += 1
        else:
            self._status[event.id] = DEPOSITED
        return event
