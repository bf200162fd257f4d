"""What a run leaves behind: one row per deposited particle, one per collision, and a summary.

A ground that knows more about where bombs land than their position (a DEM: the CRS point, the
surface's normal and slope, the impact angle, what was hit) adds its own deposit columns after
``DEPOSIT_COLUMNS`` (``ground.columns(where, position, velocity)``) and its landing counts to the
summary (``ground.counts(deposits)``); the flat ground adds none.
"""
from __future__ import annotations

import numpy as np

from .engine import CollisionEvent, DepositEvent, Engine, Event

DEPOSIT_COLUMNS = ("id", "burst", "t_eject", "x0", "y0", "z0", "vx0", "vy0", "vz0", "diameter", "density",
                   "mass", "t_land", "x", "y", "z", "vx", "vy", "vz", "impact_speed", "impact_energy",
                   "distance", "n_collisions")
COLLISION_COLUMNS = ("t", "i", "j", "x", "y", "z", "normal_speed", "energy_lost", "same_burst")


class Recorder:
    """Collects an engine's events into column arrays (feed it every event, in order)."""

    def __init__(self, engine: Engine):
        self.engine = engine
        n = len(engine.initial)
        self._t_land = np.full(n, np.nan)
        self._landing = np.full((n, 6), np.nan)  # x, y, z, vx, vy, vz
        self._where = np.zeros(n, dtype=np.int64)  # the ground's label of each landing
        self._collisions: list[tuple] = []

    def __call__(self, event: Event) -> None:
        if isinstance(event, DepositEvent):
            self._t_land[event.id] = event.t
            self._landing[event.id, :3] = event.position
            self._landing[event.id, 3:] = event.velocity
            self._where[event.id] = event.where
        elif isinstance(event, CollisionEvent):
            self._collisions.append((event.t, event.i, event.j, *event.point, event.normal_speed,
                                     event.energy_lost, event.same_burst))

    def deposits(self) -> dict[str, np.ndarray]:
        """Every particle, in id order (all of them are deposited once the engine has run)."""
        init = self.engine.initial
        mass = init.mass
        landing = self._landing
        speed = np.linalg.norm(landing[:, 3:], axis=1)
        columns = {
            "id": np.arange(len(init), dtype=np.int64),
            "burst": init.burst.astype(np.int64),
            "t_eject": init.t_eject,
            "x0": init.position[:, 0], "y0": init.position[:, 1], "z0": init.position[:, 2],
            "vx0": init.velocity[:, 0], "vy0": init.velocity[:, 1], "vz0": init.velocity[:, 2],
            "diameter": init.diameter, "density": init.density, "mass": mass,
            "t_land": self._t_land,
            "x": landing[:, 0], "y": landing[:, 1], "z": landing[:, 2],
            "vx": landing[:, 3], "vy": landing[:, 4], "vz": landing[:, 5],
            "impact_speed": speed,
            "impact_energy": 0.5 * mass * speed**2,
            "distance": np.hypot(landing[:, 0], landing[:, 1]),
            "n_collisions": self.engine.n_collisions.astype(np.int64),
        }
        columns = {k: columns[k] for k in DEPOSIT_COLUMNS}
        columns.update(self.engine.config.ground.columns(self._where, landing[:, :3], landing[:, 3:]))
        return {k: np.ascontiguousarray(v) for k, v in columns.items()}

    def collisions(self) -> dict[str, np.ndarray]:
        rows = self._collisions
        dtypes = (float, np.int64, np.int64, float, float, float, float, float, bool)
        return {
            name: np.array([r[k] for r in rows], dtype=dtype)
            for k, (name, dtype) in enumerate(zip(COLLISION_COLUMNS, dtypes))
        }


def summarize(deposits: dict, collisions: dict, engine: Engine, wall_time_s: float, seed: int) -> dict:
    """The run's headline numbers (the summary.json keys)."""
    n = len(deposits["id"])
    ncoll = deposits["n_collisions"]
    distance = deposits["distance"]
    same = collisions["same_burst"]

    def pct(q):
        return float(np.percentile(distance, q)) if n else 0.0

    return {
        "particles": n,
        "bursts": len(engine.initial.burst_times),
        "collisions": len(same),
        "intra_burst_collisions": int(same.sum()),
        "inter_burst_collisions": int((~same).sum()),
        "fraction_collided": float(np.mean(ncoll > 0)) if n else 0.0,
        "mean_collisions_per_particle": float(np.mean(ncoll)) if n else 0.0,
        "max_collisions": int(ncoll.max()) if n else 0,
        "distance_p50": pct(50), "distance_p75": pct(75), "distance_p90": pct(90),
        "distance_p99": pct(99), "distance_max": float(distance.max()) if n else 0.0,
        "events": engine.processed,
        "stale_events": engine.stale,
        "elastic_guard_collisions": engine.guarded,
        "wall_time_s": wall_time_s,
        "seed": seed,
        **engine.config.ground.counts(deposits),
    }
