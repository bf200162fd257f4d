"""Parameter sweeps: one scene value varied, an ensemble per value, the statistics of the paper's Figs 5-9.

Every value runs the same root seed, so the values differ only by the parameter (common random
numbers), and each run pairs collisions on and off from one initial draw. Two keys are derived:

* ``N`` (total bombs, Fig. 5): sets ``bursts.last_burst_time = N / mean(N_p) * mean(dt_b)``, i.e. the
  number of bursts changes and N_p does not, as in the paper.
* ``bursts.interval.mean`` (Fig. 6) holds the number of bursts (hence N) at the base scene's by scaling
  ``bursts.last_burst_time`` with the interval, unless ``hold_bursts=False``: otherwise a 10 s interval
  with T_l = 10 s would leave 1 burst and say nothing about inter-burst collisions.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..physics.scene import Scene, SceneError, apply_overrides
from .hazard import CASES, HazardAccumulator, HazardSpec

__all__ = ["ALIASES", "SweepParam", "parse_param", "scene_for", "sweep_row", "PERCENTILES", "SweepResult"]

ALIASES = {
    "interval": "bursts.interval.mean", "dt_b": "bursts.interval.mean",
    "diameter": "particles.diameter.mean", "restitution": "collisions.restitution",
    "C_R": "collisions.restitution", "c_r": "collisions.restitution", "n": "N",
}
PERCENTILES = (50, 75, 90, 99)
LABELS = {
    "N": "total number of bombs N", "bursts.interval.mean": "burst interval $\\Delta t_b$ (s)",
    "particles.diameter.mean": "bomb diameter D (m)", "collisions.restitution": "restitution coefficient $C_R$",
}


@dataclass(frozen=True)
class SweepParam:
    key: str  # a dotted scene key, or "N"
    values: tuple[float, ...]

    @property
    def label(self) -> str:
        return LABELS.get(self.key, self.key)

    @property
    def slug(self) -> str:
        return {"N": "total_particles", "bursts.interval.mean": "burst_interval",
                "particles.diameter.mean": "diameter", "collisions.restitution": "restitution"}.get(
            self.key, self.key.replace(".", "_"))


def parse_param(text: str) -> SweepParam:
    """"KEY=V1,V2,..." -> SweepParam; raises ValueError with a one-line reason."""
    key, sep, rest = text.partition("=")
    key = key.strip()
    if not sep or not key or not rest.strip():
        raise ValueError(f"--param {text!r}: expected KEY=V1,V2,... (e.g. bursts.interval.mean=0.1,1,10)")
    values = []
    for item in rest.split(","):
        try:
            v = float(item)
        except ValueError:
            raise ValueError(f"--param {text!r}: {item.strip()!r} is not a number") from None
        if not math.isfinite(v):
            raise ValueError(f"--param {text!r}: {item.strip()!r} is not a finite number")
        values.append(v)
    if len(set(values)) != len(values):
        raise ValueError(f"--param {text!r}: repeated values")
    return SweepParam(ALIASES.get(key, key), tuple(values))


def _fmt(v: float) -> str:
    return str(int(v)) if float(v).is_integer() and abs(v) < 1e15 else repr(float(v))


def scene_for(base: Scene, key: str, value: float, hold_bursts: bool = True) -> Scene:
    """``base`` with the swept value applied (and validated: SceneError names the key)."""
    b = base.bursts
    if key == "N":
        if value <= 0:
            raise SceneError(f"N: expected a positive number of bombs, found {_fmt(value)}")
        t_l = float(f"{value / b.particles_per_burst.mean * b.interval.mean:.12g}")
        return apply_overrides(base, [f"bursts.last_burst_time={t_l!r}"], "sweep N")
    overrides = [f"{key}={_fmt(value)}"]
    if key == "bursts.interval.mean" and hold_bursts and value > 0:
        t_l = float(f"{b.last_burst_time / b.interval.mean * value:.12g}")  # 12 digits: 100 x 0.1 is 10
        overrides.append(f"bursts.last_burst_time={t_l!r}")
    return apply_overrides(base, overrides, f"sweep {key}")


def sweep_row(key: str, value: float, acc: HazardAccumulator) -> dict:
    """One value's statistics: distance percentiles on/off, collisions per eruption by kind."""
    n_e = acc.n_eruptions
    row = {"key": key, "value": value, "runs": n_e, "particles_per_eruption": float(acc.particles[0] / n_e)}
    for c, case in enumerate(CASES):
        for q in PERCENTILES:
            row[f"{case}_p{q}"] = acc.distance_percentile(c, q)
        row[f"{case}_max"] = _max_distance(acc, c)
    row["collisions_per_eruption"] = float(acc.collisions[0] / n_e)
    row["intra_burst_per_eruption"] = float(acc.intra[0] / n_e)
    row["inter_burst_per_eruption"] = float(acc.inter[0] / n_e)
    row["fraction_collided"] = float(acc.collided[0] / max(acc.particles[0], 1))
    row["collisions_per_bomb"] = float(2 * acc.collisions[0] / max(acc.particles[0], 1))
    return row


def _max_distance(acc: HazardAccumulator, case: int) -> float:
    nz = np.flatnonzero(acc.max_distance_hist[case])
    return float((nz[-1] + 1) * acc.spec.distance_step) if len(nz) else float("nan")


@dataclass
class SweepResult:
    param: SweepParam
    rows: list[dict] = field(default_factory=list)
    scatter: dict = field(default_factory=dict)  # value -> {run index: (distance, n_collisions, mass)}


def sweep_spec(scatter_runs: int = 10) -> HazardSpec:
    """A coarse grid (the sweep needs only distances and counts) and 1 m distance bins up to 20 km."""
    return HazardSpec(half_width=2000.0, cell=200.0, distance_max=20_000.0, scatter_runs=scatter_runs)
