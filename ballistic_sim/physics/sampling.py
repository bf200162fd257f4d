"""Initial state of an eruption: burst times and ejection states drawn from Table 1's distributions.

Draws are vectorised over all particles, in a fixed order from one ``numpy.random.Generator`` (PCG64),
so the same scene and seed give the same eruption bit for bit, with collisions on or off.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import bounds
from .schema import Range
from .scene import Normal, Scene


@dataclass(frozen=True)
class InitialState:
    """Every particle of the eruption, in id order (flat arrays, one row per particle)."""

    burst_times: np.ndarray  # (B,) ejection time of each burst, increasing
    burst: np.ndarray  # (N,) burst index of each particle
    position: np.ndarray  # (N, 3) ejection position
    velocity: np.ndarray  # (N, 3) ejection velocity
    diameter: np.ndarray  # (N,)
    density: np.ndarray  # (N,)

    @property
    def t_eject(self) -> np.ndarray:
        return self.burst_times[self.burst]

    @property
    def mass(self) -> np.ndarray:
        return density_to_mass(self.density, self.diameter)

    def __len__(self) -> int:
        return len(self.burst)


def density_to_mass(density, diameter):
    # d * d * d, not d**3: numpy's power is CPU-dispatched (its AVX-512 kernel rounds differently from
    # libm's pow), and one ulp of one mass changes a dense plume; products round the same on any CPU.
    return density * (np.pi / 6.0) * (diameter * diameter * diameter)


def truncated_normal(rng: np.random.Generator, dist: Normal, n: int, allowed: Range) -> np.ndarray:
    """``n`` draws of N(mean, sigma); draws outside ``allowed`` are re-drawn (Table 1: "when a value out
    of range is generated, it is re-drawn"; the range is the quantity's physical one, ``bounds``)."""
    out = rng.normal(dist.mean, dist.sigma, n)
    bad = ~_inside(out, allowed)
    while bad.any():  # the scene keeps the mean inside and sigma <= the width: each round keeps >= 1/3
        out[bad] = rng.normal(dist.mean, dist.sigma, int(bad.sum()))
        bad = ~_inside(out, allowed)
    return out


def _inside(x: np.ndarray, allowed: Range) -> np.ndarray:
    above = x > allowed.low if allowed.low_open else x >= allowed.low
    return above & (x <= allowed.high)


def burst_schedule(scene: Scene, rng: np.random.Generator) -> np.ndarray:
    """Bursts at t = 0 and every interval while t < T_l.

    A fixed interval uses ``k * interval`` (no running sum, so Table 2 gives exactly 100 bursts), and the
    comparison allows a rounding margin of 1e-9 interval so that T_l = k * interval is excluded.
    """
    interval, t_last = scene.bursts.interval, scene.bursts.last_burst_time
    margin = 1e-9 * interval.mean
    if interval.sigma == 0.0:
        count = int(np.ceil((t_last - margin) / interval.mean)) if t_last > margin else 0
        times = np.arange(count + 1) * interval.mean
        keep = times < t_last - margin
        keep[0] = True
        return times[keep]
    times = [0.0]
    while True:
        step = truncated_normal(rng, interval, 1, bounds.INTERVAL)[0]
        t = times[-1] + step
        if not t < t_last - margin:
            return np.asarray(times)
        times.append(t)


def particles_per_burst(scene: Scene, rng: np.random.Generator, bursts: int) -> np.ndarray:
    """N_p draws rounded to the nearest integer, re-drawn outside [1, bounds.PARTICLES_PER_BURST.high]."""
    dist, allowed = scene.bursts.particles_per_burst, bounds.PARTICLES_PER_BURST
    counts = np.floor(rng.normal(dist.mean, dist.sigma, bursts) + 0.5)
    bad = ~_inside(counts, allowed)
    while bad.any():
        counts[bad] = np.floor(rng.normal(dist.mean, dist.sigma, int(bad.sum())) + 0.5)
        bad = ~_inside(counts, allowed)
    return counts.astype(np.int64)


def ejection_velocity(speed, inclination, azimuth, rotation) -> np.ndarray:
    """Eq. 1: the direction (theta from vertical, phi azimuth) rotated by gamma about the y axis."""
    local = np.stack(
        [speed * np.sin(inclination) * np.cos(azimuth),
         speed * np.sin(inclination) * np.sin(azimuth),
         speed * np.cos(inclination)],
        axis=-1,
    )
    cg, sg = np.cos(rotation), np.sin(rotation)
    rot = np.array([[cg, 0.0, sg], [0.0, 1.0, 0.0], [-sg, 0.0, cg]])
    return local @ rot.T


def sample(scene: Scene, seed: int | None = None) -> InitialState:
    """The eruption's initial state; ``seed`` overrides the scene's seed."""
    if scene.is_explicit:
        return explicit_state(scene)
    rng = np.random.default_rng(scene.seed if seed is None else seed)
    times = burst_schedule(scene, rng)
    counts = particles_per_burst(scene, rng, len(times))
    n = int(counts.sum())
    p = scene.particles
    density = truncated_normal(rng, p.density, n, bounds.DENSITY)
    diameter = truncated_normal(rng, p.diameter, n, bounds.DIAMETER)
    speed = truncated_normal(rng, p.speed, n, bounds.SPEED)
    inclination = rng.normal(0.0, np.radians(p.inclination_sigma_deg), n)
    azimuth = rng.uniform(0.0, 2.0 * np.pi, n)
    offsets = rng.normal(0.0, scene.vent.offset_sigma, (n, 2))
    position = np.zeros((n, 3))
    position[:, :2] = offsets
    if scene.ground.terrain is not None:  # on a DEM: on the terrain where it rises above the vent level
        position[:, 2] = np.maximum(scene.ground.model.height(offsets[:, 0], offsets[:, 1]), 0.0)
    velocity = ejection_velocity(speed, inclination, azimuth, np.radians(scene.vent.rotation_deg))
    return InitialState(
        burst_times=times,
        burst=np.repeat(np.arange(len(times)), counts),
        position=position,
        velocity=velocity,
        diameter=diameter,
        density=density,
    )


def explicit_state(scene: Scene) -> InitialState:
    """A hand-made list: particles keep their list order as ids; equal ejection times form one burst."""
    rows = scene.particles.explicit
    t = np.array([r.t for r in rows], dtype=float)
    times, burst = np.unique(t, return_inverse=True)
    return InitialState(
        burst_times=times,
        burst=burst.astype(np.int64),
        position=np.array([r.position for r in rows], dtype=float).reshape(-1, 3),
        velocity=np.array([r.velocity for r in rows], dtype=float).reshape(-1, 3),
        diameter=np.array([r.diameter for r in rows], dtype=float),
        density=np.array([r.density for r in rows], dtype=float),
    )
