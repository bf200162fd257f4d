"""CompiledEngine: the reference engine's eruption, run by one compiled call.

``CompiledEngine(initial, config, broadphase)`` gives the events and records of
``physics.engine.Engine`` bit for bit (same collisions, same deposits, same counters ``processed`` and
``guarded``; ``stale`` too with ``broadphase="none"``), but ``run()`` processes the whole eruption
inside numba and returns flat arrays; ``events()`` replays them afterwards as the typed events of the
reference engine (for the Audit, recorders, or any consumer of ``Engine.events()``).

Broad phases:
- ``"none"``: the paper's all-pairs update, each changed particle against every airborne one;
- ``"cells"``: event-driven cell lists in the free-fall frame (cells.py); O(log N) + O(neighbours)
  per event, plus the crossing events (about ``|v| / cell_size`` per bomb and second);
- ``"auto"`` (the default): cells when the scene would have more than ``AUTO_CELLS_AIRBORNE`` bombs
  in the air at once without collisions (``peak_airborne``), else all pairs — all pairs costs about
  4-5 ns per airborne bomb and event, cells 25-70 us an event whatever the number airborne
  (``make bench``: all pairs 2.3x faster at a peak of 4,000 airborne, cells 1.25x faster at 16,000);
  always cells under drag (its pair test is a filter of ~1 us: 2.6x faster on Table 2).
  Both give the same records, so the choice changes only the speed.

Cell size (cells): ``cell_size`` fixes it (cubic); by default it starts at ``CELL_FACTOR`` times the
*reach*, the scene's largest diameter (under drag plus twice the skin, ``SKIN_FACTOR`` of it: how far a
bomb may stray from its cells' line before an envelope event relines it, cells.py), and adapts at each frame rebuild to the crossings and pair tests counted
since the last one (cells.adapt_cells: fewer crossings or fewer pair tests, whichever costs more; tall
cells where bombs cross z faces more often), within ``[1 + CELL_MARGIN, CELL_MAX_FACTOR]`` times the
reach (the margin keeps contacts clear of rounding in crossing times; with size classes, cells.py, the
lower bound is the largest small diameter, or half the reach if larger); a dense burst
triggers a rebuild early (cells.too_coarse). Frame reference time: rebuilt every ``reframe_interval``
s (default ``sqrt(3 cell_z / g)``, following cell_z, which balances the rebuild cost against the extra
crossings of an aging frame, see loop.py). The grid's velocity in that frame: ``grid_velocity`` fixes
it (m/s); by default each rebuild sets it to the airborne bombs' mean (cells.set_grid_velocity), so a
plume that rises as a whole crosses cells only by its spread.

Memory, per particle (about 0.7 kB; N = 2e6 needs ~1.5 GB plus the collision rows): state F 80 B
and I 64 B (layout.py), landing records 64 B, airborne list and candidate buffer 16 B, burst order 8 B,
bucket heads 16-32 B (int64, load 1/4 to 1/2, cells only) or the column-wise copy of the airborne
anchors 88 B (all pairs only), the event queue ~105 B a slot (64 B row, 16 B key, 16 B for its bucket's copy, 8 B free list, chunk links; queue.py) with at
least 4 slots per bomb (deposit, crossing, pending contacts, outdated rows not yet popped); when it is
3/4 full, the outdated rows are purged (loop.purge) and it doubles only if still over half full. The
event log is 9 B an event (~3 a bomb). Each collision adds a 248-byte row
(29 floats, 2 ids), in buffers grown in place by a quarter (no copy: realloc remaps pages); run in
segments (``advance``, what the stream does), the log and rows hold one segment's events. Drag adds
~0.2 kB per bomb (anchor, line, memo, bounds) and the knot pool, 120 B a knot flown (13 floats and two
bounds), 16 knots a bomb at first (Table 2 flies ~12).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterator

import numpy as np

from ..engine import BurstEvent, CollisionEvent, DepositEvent, EngineConfig, Event, EventStormError
from ..flight.parabola import Parabola
from ..landing import first_contact
from ..sampling import InitialState
from . import layout as L
from . import loop
from .cells import K_DRAG, K_PARABOLA
from .queue import grow_heap
from .state import State, new_state

BROADPHASES = ("auto", "cells", "none")
AUTO_CELLS_AIRBORNE = 12_000  # "auto": the cells' break-even peak of bombs in the air (see the docstring)
CELL_FACTOR = 2.0
CELL_MARGIN = 1e-3
CELL_MAX_FACTOR = 8.0  # adaptive cells (cells.adapt_cells) stay within [reach (1 + CELL_MARGIN), this x reach]
SPLIT = 0.75  # size classes: bombs over this fraction of the largest diameter use the large cells (cells.py)
SKIN_FACTOR = 0.25  # drag with cells: the skin, times d_max (cells and the envelope events, see cells.py)
HEAP_ROWS = 4  # initial heap slots per particle (it grows while running, see queue.py)


@dataclass(frozen=True)
class Segment:
    """The events one ``CompiledEngine.advance`` processed, in order; a collision's ``log_ref`` is its
    row in this segment's ``collision_rows``."""

    log_kind: np.ndarray
    log_ref: np.ndarray
    collision_rows: np.ndarray
    collision_pairs: np.ndarray
    done: bool  # the eruption is over


@dataclass(frozen=True)
class CompiledRun:
    """Flat outputs of one run (rows in processing order; times are absolute unless ``_local``)."""

    landing: np.ndarray  # (N, LAND_COLUMNS): layout's L_ columns (t_local, t, position, velocity at deposition)
    collision_rows: np.ndarray  # (M, ROW_COLUMNS): layout's R_ columns
    collision_pairs: np.ndarray  # (M, 2): i < j
    n_collisions: np.ndarray  # (N,) int64
    log_kind: np.ndarray  # (E,) kind of each processed event, in order
    log_ref: np.ndarray  # (E,) burst index, particle id or collision row
    counters: dict


class CompiledEngine:
    """One eruption. Call ``run()`` once (``events()`` runs it if needed and replays the events)."""

    def __init__(self, initial: InitialState, config: EngineConfig, broadphase: str = "cells",
                 cell_size: float | None = None, reframe_interval: float | None = None,
                 grid_velocity: tuple[float, float, float] | None = None):
        if broadphase not in BROADPHASES:
            raise ValueError(f"broadphase must be one of {BROADPHASES}, got {broadphase!r}")
        n = len(initial)
        self.initial = initial
        self.config = config
        self.model = config.flight_for(initial)  # the Python flight model (drag: per-bomb parameters)
        self.flight = self.model  # the compiled one, once run() has run
        self.pool_rows = 0  # drag: rows of the knot pool (0: drag.pool_rows; run() enlarges it when it fills)
        if broadphase == "auto":  # drag: cells at any size (a pair test costs ~100x the parabola's)
            crowded = config.air is not None or peak_airborne(initial, config) > AUTO_CELLS_AIRBORNE
            broadphase = "cells" if config.collisions and crowded else "none"
        self.broadphase = broadphase  # as resolved: "cells" or "none"
        self.origin = float(initial.burst_times[0]) if n else 0.0
        self.max_events = config.max_events or 1000 * n + 100_000
        d_max = float(initial.diameter.max()) if n else 1.0
        # drag: a bomb strays up to the skin from its cells' line, so contacts span D + 2 skin of lines
        self.skin = 0.0 if config.air is None else SKIN_FACTOR * d_max
        self.adapt_k = K_PARABOLA if config.air is None else K_DRAG  # the cells' cost ratio (cells.py)
        reach = d_max + 2.0 * self.skin
        # size classes (cells.py): small cells need only cover the small bombs' contacts, the large
        # cells (twice the size) every contact of a large bomb
        radius = 0.5 * initial.diameter  # as the engine's F[:, RAD]
        self.r_split = 0.5 * SPLIT * d_max
        small = radius[radius <= self.r_split]
        self.one_class = reach * (1.0 + CELL_MARGIN)  # cells of this size or more need no classes
        if len(small) == 0 or len(small) == n:
            self.r_split = math.inf  # one class: every bomb in the small cells, which cover every contact
            floor = self.one_class
        else:
            floor = max(2.0 * float(small.max()) + 2.0 * self.skin, 0.5 * reach) * (1.0 + CELL_MARGIN)
        self.adaptive = cell_size is None
        self.cell_bounds = (floor, CELL_MAX_FACTOR * reach)
        if cell_size is None:
            cell_size = CELL_FACTOR * reach
        if not cell_size >= floor:
            skin = " plus twice the drag skin" if self.skin else ""
            what = ("the largest diameter" if self.r_split == math.inf else
                    f"the largest diameter up to {SPLIT} of the largest, or half the largest,")
            raise ValueError(f"cell_size must be >= {what}{skin} times {1 + CELL_MARGIN} ({floor!r} m), "
                             f"got {cell_size!r}")
        self.cell_size = float(cell_size)
        if grid_velocity is not None:
            grid_velocity = tuple(float(u) for u in grid_velocity)
            if len(grid_velocity) != 3 or not all(math.isfinite(u) for u in grid_velocity):
                raise ValueError(f"grid_velocity must be three finite numbers (m/s), got {grid_velocity!r}")
        self.grid_velocity = grid_velocity
        g = config.gravity
        self.theta_k = 0.0  # THETA / sqrt(cell size) when THETA follows adaptive cells
        if reframe_interval is None:
            reframe_interval = math.sqrt(3.0 * self.cell_size / g) if g > 0 else math.inf
            self.theta_k = math.sqrt(3.0 / g) if g > 0 else math.inf
        self.reframe_interval = float(reframe_interval)
        self.now = self.origin
        self.now_local = 0.0
        self.processed = self.stale = self.guarded = 0
        self.counters: dict = {}
        self.result: CompiledRun | None = None
        self.done = False  # every event processed (advance, run)
        self._S: State | None = None  # the loop's state (None: not started, or to start again)
        self._capacity = HEAP_ROWS * n + len(initial.burst_times) + 16  # queue rows (doubled on OVERFLOW)
        self._horizon = -math.inf  # the last horizon handed out (advance)
        order = np.argsort(initial.burst, kind="stable")
        self._members = order
        self._mstart = np.concatenate(
            [[0], np.cumsum(np.bincount(initial.burst, minlength=len(initial.burst_times)))]).astype(np.int64)

    # -- running ---------------------------------------------------------------------------------------
    def run(self) -> CompiledRun:
        """The whole eruption in one compiled call (the outputs are the engine's own buffers, no copy)."""
        if self.result is None:
            if self._S is not None:
                raise RuntimeError("run() after advance(): the run is being handed out in segments")
            segment = self.advance(math.inf)
            self.result = CompiledRun(landing=self.landing, collision_rows=segment.collision_rows,
                                      collision_pairs=segment.collision_pairs, n_collisions=self.n_collisions.astype(np.int64),
                                      log_kind=segment.log_kind, log_ref=segment.log_ref, counters=self.counters)
        return self.result

    def advance(self, horizon: float) -> Segment:
        """Process the events at or before ``horizon`` (engine clock), from where the last call stopped,
        and return them: the same events, in the same order, as one ``run()`` (a row popped after the
        horizon is pushed back and pops again). Only the landing records (``landing``) and the collision
        counts (``n_collisions``, live) are kept for the whole run; a segment's log and rows are the
        caller's. A queue or knot pool that turns out too small is redone from the start, and the events
        up to the last horizon handed out are run again unseen (the same events, bit for bit)."""
        if self.done:
            raise RuntimeError("the eruption is over")
        while True:
            if self._S is None:  # a fresh start: catch up with what earlier segments handed out, unseen
                self._S = self._new_state(self._capacity)
                status, _ = self._loop(self._horizon, keep=False)
                if self._retry(status):
                    continue
            status, t_storm = self._loop(horizon, keep=True)
            if not self._retry(status):
                break
        S = self._S
        if status == loop.STORM:
            raise EventStormError(
                f"more than {self.max_events} events at t = {t_storm + self.origin:.9g} s: raise limits.max_events "
                "if this scene really needs them"
            )
        self._horizon = horizon
        self.done = status == loop.OK
        self._sync(S)
        cnt = S.cnt
        n_rows, n_log = int(cnt[L.N_ROWS]), int(cnt[L.N_LOG])
        if n_log:  # the clock after the segment's last event, as the reference engine leaves it
            self.now_local, self.now = self._event_times(int(S.log_kind[n_log - 1]), int(S.log_ref[n_log - 1]),
                                                         S.rows)
        parts = (S.log_kind[:n_log], S.log_ref[:n_log], S.rows[:n_rows], S.pairs[:n_rows])
        if not self.done:  # the buffers take the next segment's events: the caller gets copies
            parts = tuple(a.copy() for a in parts)
            cnt[L.N_ROWS] = cnt[L.N_LOG] = 0
        return Segment(*parts, done=self.done)

    def _retry(self, status: int) -> bool:
        """After OVERFLOW (a push found the queue full) or a filled knot pool (drag), start again with
        twice the queue or four times the pool; after RANGE (a bomb more than 2**30 cells from the
        origin: a scene of tiny bombs flung far), with all pairs, which gives the same events (advance
        then catches up); False for any other outcome."""
        if status == loop.OVERFLOW:
            self._capacity *= 2
        elif status == loop.RANGE:
            self.broadphase = "none"
        elif self._flights_failed(self._S.flight):
            self.pool_rows *= 4
        else:
            return False
        self._S = None
        return True

    def _loop(self, horizon: float, keep: bool) -> tuple[int, float]:
        """Run the loop to ``horizon``: (status, t_storm). ``keep``: grow the log and the rows when they
        fill, else (catching up) drop what they hold."""
        S = self._S
        S.pf[L.HORIZON] = horizon
        cnt = S.cnt
        run = loop.run if isinstance(S.flight, Parabola) else loop.run_air  # one cache index each
        while True:
            status, t_storm = run(S)
            if status == loop.GROW:  # the heap, still over half full after the loop purged it
                S = self._S = S._replace(**dict(zip(("h", "hk", "qsize"), grow_heap(S.h, S.hk, S.qsize))))
            elif status == loop.ROOM and keep:
                for name, used in (("rows", L.N_ROWS), ("pairs", L.N_ROWS), ("log_kind", L.N_LOG),
                                   ("log_ref", L.N_LOG)):
                    _grown(getattr(S, name), int(cnt[used]))
            elif status == loop.ROOM or (status == loop.PAUSE and not keep):
                cnt[L.N_ROWS] = cnt[L.N_LOG] = 0
                if status == loop.PAUSE:
                    return status, t_storm
            else:
                return status, t_storm

    def _new_state(self, capacity: int) -> State:
        """The state at the start of the eruption, with a queue of ``capacity`` rows."""
        cells = self.broadphase == "cells" and self.config.collisions
        return new_state(self.initial, self.config, self._compiled_flight(), capacity=capacity, origin=self.origin,
                         cells=cells, max_events=self.max_events, theta=self.reframe_interval,
                         cell_size=self.cell_size, cell_bounds=self.cell_bounds, theta_k=self.theta_k,
                         adaptive=self.adaptive, adapt_k=self.adapt_k, grid_velocity=self.grid_velocity,
                         r_split=self.r_split, one_class=self.one_class, members=self._members, mstart=self._mstart)

    def _sync(self, S: State) -> None:
        """The engine's counters and flight model as the loop left them."""
        cnt = S.cnt
        self.flight = S.flight
        self.processed, self.stale, self.guarded = int(cnt[L.PROCESSED]), int(cnt[L.STALE]), int(cnt[L.GUARDED])
        self.counters = {
            "processed": self.processed, "stale": self.stale, "guarded": self.guarded,
            "crossings": int(cnt[L.CROSSINGS]), "stale_crossings": int(cnt[L.STALE_CROSSINGS]),
            "rebuilds": int(cnt[L.REBUILDS]), "relines": int(cnt[L.RELINES]), "pair_tests": int(cnt[L.PAIR_TESTS]),
            "duplicates": int(cnt[L.DUPLICATES]), "heap_capacity": int(S.h.shape[0]), "purged": int(cnt[L.PURGED]),
            "cell_size_last": S.pf[L.CELL_X:L.CELL_Z + 1].tolist(),  # (x, y, z) in m, adaptive cells
            "axis_crossings": cnt[L.AXIS_CROSSINGS:L.AXIS_CROSSINGS + 3].tolist(),
            "size_classes": bool(S.pi[L.LARGE_ON]),  # on when the loop stopped (cells.set_classes)
        }

    @property
    def landing(self) -> np.ndarray:
        """(N, LAND_COLUMNS): each bomb's deposition (NaN while it flies)."""
        return self._S.land

    @property
    def n_collisions(self) -> np.ndarray:
        """(N,) each bomb's collisions so far: a view of the int32 column, live while the run goes on (callers
        that keep it copy it, as int64: ``astype``)."""
        return self._S.I[:, L.NCOLL] if self._S is not None else np.zeros(len(self.initial), np.int64)

    def _compiled_flight(self):
        """The flight model the loop is compiled for: the parabola itself, or fresh drag flights (the
        drag kernels imported only here, for a scene with air)."""
        if isinstance(self.model, Parabola):
            return self.model
        from . import drag

        self.pool_rows = self.pool_rows or drag.pool_rows(len(self.initial))
        return drag.DragFlights.of(self.model, self.pool_rows, self.skin)

    def _flights_failed(self, flight) -> bool:
        """True if the drag flights filled the knot pool (run again with a larger one); raises as the
        Python model for a flight that cannot be integrated (or needs more than MAX_CAPACITY knots)."""
        if isinstance(flight, Parabola):
            return False
        from ..air.flights import MAX_CAPACITY, FlightError
        from . import drag

        status, i = int(flight.tally[drag.STATUS]), int(flight.tally[drag.FAILED])
        if status == 0:
            return False
        full = status == drag.BUFFER_FULL
        if full and int(flight.tally[drag.FAILED_ROOM]) < MAX_CAPACITY:
            return True
        why = f"flight needs more than {MAX_CAPACITY} steps" if full else "step size underflow"
        raise FlightError(f"bomb {i}: {why}")

    def counts(self) -> dict:
        """The flight model's counters (``flight.counts()``): drag flights flown each way; {} in vacuum."""
        return {} if isinstance(self.flight, Parabola) else self.flight.counts()

    # -- replay ------------------------------------------------------------------------------------------
    def _times(self, kind: int, ref: int) -> tuple[float, float]:
        """(engine clock, absolute time) of a logged event of ``run()``."""
        return self._event_times(kind, ref, self.result.collision_rows)

    def _event_times(self, kind: int, ref: int, rows: np.ndarray) -> tuple[float, float]:
        """(engine clock, absolute time) of an event whose collision rows are ``rows``."""
        if kind == L.BURST:
            local = float(self.initial.burst_times[ref]) - self.origin
            return local, local + self.origin
        if kind == L.DEPOSIT:
            return float(self.landing[ref, L.L_T_LOCAL]), float(self.landing[ref, L.L_T])
        return float(rows[ref, L.R_T_LOCAL]), float(rows[ref, L.R_T])

    def events(self) -> Iterator[Event]:
        """Every processed event in order, as the reference engine yields them; ``now_local`` and
        ``now`` follow the replay (the Audit reads them)."""
        r = self.run()
        burst = self.initial.burst
        for kind, ref in zip(r.log_kind.tolist(), r.log_ref.tolist()):
            self.now_local, self.now = self._times(kind, ref)
            if kind == L.BURST:
                yield BurstEvent(t=self.now, burst=ref, ids=self._members[self._mstart[ref]:self._mstart[ref + 1]])
            elif kind == L.DEPOSIT:
                row = r.landing[ref]
                yield DepositEvent(t=self.now, id=ref, position=row[L.L_POS:L.L_POS + 3].copy(),
                                   velocity=row[L.L_VEL:L.L_VEL + 3].copy(), where=int(row[L.L_WHERE]))
            else:
                yield collision_event(r.collision_rows[ref], *r.collision_pairs[ref].tolist(), burst)


def peak_airborne(initial: InitialState, config: EngineConfig) -> int:
    """Most bombs in the air at once if none collided (each flies from its burst to its landing)."""
    if len(initial) == 0:
        return 0
    start = np.asarray(initial.burst_times, dtype=float)[initial.burst]
    end = start + first_contact(config.flight, config.ground, initial.position, initial.velocity,
                                np.arange(len(initial)))[0]
    starts, ends = np.sort(start), np.sort(end)
    return int((np.searchsorted(starts, start, "right") - np.searchsorted(ends, start, "right")).max())


def _grown(a: np.ndarray, used: int) -> np.ndarray:
    """``a`` with room for a quarter more rows (the first ``used`` kept); room only where it is full.

    Grown in place (``ndarray.resize``: realloc, which moves large blocks by remapping pages), so the
    old and the new array never coexist: the collision rows, most of a dense run's memory, peak at
    1.25x what they hold rather than 3x. ``a`` must own its data and have no views (it is the
    engine's own buffer, passed only to the loop)."""
    if used < a.shape[0]:
        return a
    a.resize((a.shape[0] + max(16, a.shape[0] // 4),) + a.shape[1:], refcheck=False)
    return a


def collision_event(row: np.ndarray, i: int, j: int, burst: np.ndarray) -> CollisionEvent:
    v = row.copy()

    def vec(c):
        return v[c:c + 3]

    return CollisionEvent(
        t=float(v[L.R_T]), i=i, j=j, point=vec(L.R_POINT), normal=vec(L.R_NORMAL), normal_speed=float(v[L.R_SPEED]),
        energy_lost=float(v[L.R_ENERGY]), restitution=float(v[L.R_CR]), same_burst=bool(burst[i] == burst[j]),
        position_i=vec(L.R_POS_I), position_j=vec(L.R_POS_J), velocity_before_i=vec(L.R_VBEFORE_I),
        velocity_before_j=vec(L.R_VBEFORE_J), velocity_i=vec(L.R_V_I), velocity_j=vec(L.R_V_J),
    )
