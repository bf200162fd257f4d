"""The compiled run's whole state, one bundle: what ``loop.run`` and every handler receive.

A ``typing.NamedTuple`` of arrays and the two model objects; numba types it by its fields, so the loop
is compiled once per flight model and ground (their classes are part of the type) and the field order
here is the only calling convention. ``layout.py`` names the columns of the arrays. The loop can pause
(the log, the collision rows or the heap need room: ``loop.ROOM``) and resume from the same bundle,
with any grown array put back in (``NamedTuple._replace``).
"""
from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numba import njit

from . import layout as L
from .kernels import INLINE
from .queue import new_heap


class State(NamedTuple):
    flight: Any  # the flight model (physics/flight): picks the trajectory kernels (models.py)
    ground: Any  # the ground (physics/ground)
    F: np.ndarray  # (N, F_COLUMNS) particle floats
    I: np.ndarray  # (N, I_COLUMNS) particle ints
    pf: np.ndarray  # float parameters
    pi: np.ndarray  # int parameters
    cnt: np.ndarray  # counters
    h: np.ndarray  # event heap: rows, keys, size and free slots (queue.py)
    hk: np.ndarray
    qsize: np.ndarray
    members: np.ndarray  # particle ids in burst order, and where each burst starts in it
    mstart: np.ndarray
    head: np.ndarray  # cells: first particle of each hash bucket, small cells' table then large cells' (cells.py)
    air: np.ndarray  # the airborne particles (each one's place: I[:, AIRPOS])
    FA: np.ndarray  # all pairs: the airborne anchors, column-wise (layout.FA_ROWS)
    cand: np.ndarray  # cells: candidate buffer
    land: np.ndarray  # (N, LAND_COLUMNS) landing records
    rows: np.ndarray  # (M, ROW_COLUMNS) collision records, and their pairs (i < j)
    pairs: np.ndarray
    log_kind: np.ndarray  # every processed event in order: kind, and burst / particle / collision row
    log_ref: np.ndarray
    dup: np.ndarray  # the last no-op contact (t, a, b, va, vb, t_ref, tau): an identical row next is its copy


def aligned_zeros(shape: tuple[int, int], dtype: np.dtype, line: int = 64) -> np.ndarray:
    """Zeros whose rows start on cache lines (a row of ``line`` bytes is then one line)."""
    n = shape[0] * shape[1]
    buf = np.zeros(n + line // dtype.itemsize, dtype)
    skip = (-buf.ctypes.data % line) // dtype.itemsize
    return buf[skip:skip + n].reshape(shape)


def table_size(n: int) -> int:
    """Buckets of the cells' hash table: a power of two >= 2n (load <= 1/2)."""
    return 1 << max(10, int(2 * max(n, 1) - 1).bit_length())


def new_state(initial, config, flight, *, capacity: int, origin: float, cells: bool, max_events: int, theta: float,
              cell_size: float, cell_bounds: tuple[float, float], theta_k: float, adaptive: bool, adapt_k: float,
              members: np.ndarray, mstart: np.ndarray, grid_velocity: tuple[float, float, float] | None = None,
              r_split: float = np.inf, one_class: float = 0.0) -> State:
    """The state before the first burst, with a heap of ``capacity`` rows; ``flight``: the run's compiled
    flight model (models.FLIGHT); ``grid_velocity``: the cells' fixed velocity (None: they follow the
    plume, cells.set_grid_velocity); ``r_split``: bombs of a larger radius use the large cells while the
    cells are smaller than ``one_class`` (cells.set_classes)."""
    n, n_bursts = len(initial), len(initial.burst_times)
    F = np.empty((n, L.F_COLUMNS))
    F[:, L.T0] = 0.0
    F[:, L.PX:L.PZ + 1] = initial.position
    F[:, L.VX:L.VZ + 1] = initial.velocity
    F[:, L.RAD] = 0.5 * initial.diameter
    F[:, L.MASS] = initial.mass
    F[:, L.TLAND] = np.inf
    I = aligned_zeros((n, L.I_COLUMNS), np.dtype(L.I_TYPE))
    I[:, [L.PARTNER, L.NXT, L.PRV, L.SLOT]] = L.EMPTY
    n_large = int(np.count_nonzero(0.5 * initial.diameter > r_split)) if cells else 0  # as F[:, RAD] below
    buckets, buckets_large = (table_size(n - n_large), table_size(n_large) if n_large else 1) if cells else (1, 1)
    bursts = np.zeros((n_bursts, 8))  # rows (t, BURST, b, -1, 0, 0, 0, 0), as the reference engine's tuples
    bursts[:, 0] = [float(t) - origin for t in initial.burst_times]  # increasing: already a heap
    bursts[:, 1] = L.BURST
    bursts[:, 2] = np.arange(n_bursts)
    bursts[:, 3] = -1
    h, hk, qsize = new_heap(capacity, bursts)
    pf = np.zeros(L.PF_SIZE)
    pf[[L.RESTITUTION, L.ELASTIC_BELOW, L.ORIGIN, L.THETA]] = (config.restitution, config.elastic_below, origin, theta)
    pf[L.CELL_X:L.CELL_Z + 1] = cell_size
    pf[[L.CELL_MIN, L.CELL_MAX, L.THETA_K, L.ADAPT_K]] = (*cell_bounds, theta_k, adapt_k)
    pf[L.HORIZON] = np.inf
    pf[L.FRAME_U:L.FRAME_U + 3] = grid_velocity or 0.0
    on = n_large > 0 and cell_size < one_class
    pf[[L.R_SPLIT, L.SPLIT_AT, L.ONE_CLASS]] = (r_split if on else np.inf, r_split, one_class)
    pi = np.zeros(L.PI_SIZE, dtype=np.int64)
    pi[[L.COLLISIONS_ON, L.CELLS, L.MAX_EVENTS, L.MASK, L.ADAPT, L.FOLLOW, L.MASK_LARGE, L.LARGE_ON, L.LARGE_BASE]] = (
        int(config.collisions), int(cells), max_events, buckets - 1, int(adaptive), int(grid_velocity is None),
        buckets_large - 1, int(on), buckets)
    n_rows, n_log = max(16, n // 4), 3 * n + n_bursts + 16
    return State(
        flight=flight, ground=config.ground, F=F, I=I, pf=pf, pi=pi, cnt=np.zeros(L.N_COUNTERS, dtype=np.int64),
        h=h, hk=hk, qsize=qsize, members=members, mstart=mstart,
        head=np.full(buckets + buckets_large, L.EMPTY, dtype=np.int64), air=np.zeros(n, np.int64),
        FA=np.zeros((L.FA_ROWS, n if config.collisions and not cells else 0)), cand=np.zeros(n, np.int64),
        land=np.full((n, L.LAND_COLUMNS), np.nan),
        rows=np.empty((n_rows, L.ROW_COLUMNS)), pairs=np.empty((n_rows, 2), dtype=np.int64),
        log_kind=np.empty(n_log, dtype=np.int8), log_ref=np.empty(n_log, dtype=np.int64), dup=np.full(7, -1.0))


@njit(**INLINE)
def anchor(F, i):
    """Particle i's anchor state ``(x, y, z, vx, vy, vz)`` (its time is ``F[i, T0]``)."""
    return F[i, L.PX], F[i, L.PY], F[i, L.PZ], F[i, L.VX], F[i, L.VY], F[i, L.VZ]


@njit(**INLINE)
def mirrored_anchor(FA, k):
    """The anchor state at place k of the all-pairs mirror."""
    return FA[L.PX, k], FA[L.PY, k], FA[L.PZ, k], FA[L.VX, k], FA[L.VY, k], FA[L.VZ, k]
