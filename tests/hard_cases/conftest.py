"""Shared invariant checks for the hard cases: every scene here is run through :func:`run_checked`.

``run_checked`` drives the engine itself (the same Engine + Recorder pair that ``simulate`` uses) and
checks, independently of the engine's bookkeeping, at every event:

- no NaN or inf in any event time, position or velocity;
- every particle ejected exactly once and deposited exactly once, event times never going back;
- every collision: at contact (relative gap <= 1e-9), momentum conserved (relative 1e-12), kinetic
  energy lost exactly as the applied C_R implies, the applied C_R equal to the scene's unless the
  documented collapse guard (normal speed < collisions.elastic_below) made it 1 (counted, reported),
  and the pair separating afterwards;
- no phantom repeat: a pair never collides twice without an event of either particle in between
  (in vacuum their relative motion is linear in between, so a second contact is impossible; under
  drag, whose flight model ``meets_again``, only a repeat within 1e-6 s, a rounding-level root, is);
- no interpenetration deeper than 1e-9 of the contact distance among airborne particles: the two
  partners of every collision against everyone, and all pairs at every ``overlap_every``-th event
  (``engine.airborne_state``), pairs that overlapped at ejection being exempt until they separate
  (the engine's documented overlap policy);
- the number of processed events within the case's stated bound.

Under drag (a flight model with a ``tolerance``) the engines' resting-contact rule holds (``air/contact.py``,
docs/air.md "Resting contacts"): a pair may sink into each other by its resting depth h (the tolerance, at
most half the contact distance), a collision may lie anywhere from sigma - h to sigma, and one at sigma - h
(the flight model's ``resting_bounce``) is elastic.

``audit=True`` also feeds the engine's own :class:`Audit` (O(N^2) per event plus the brute-force
"no missed collision" pass over all trajectory pieces) for scenes small enough to afford it.

Measured numbers are kept per case and printed after the run when ``HARD_CASES_REPORT=1``.
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ballistic_sim.physics.air.contact import resting_depth
from ballistic_sim.physics.audit import Audit
from ballistic_sim.physics.engine import BurstEvent, CollisionEvent, DepositEvent, Engine, EngineConfig
from ballistic_sim.physics.records import Recorder
from ballistic_sim.physics.sampling import sample
from ballistic_sim.physics.scene import Scene, load_scene, scene_from_dict, scene_to_dict

CONFIG = Path(__file__).resolve().parents[2] / "config" / "hard_cases"
TOLERANCE = 1e-9  # interpenetration and contact gap, relative to the contact distance R_i + R_j
MOMENTUM_TOLERANCE = 1e-12
ENERGY_TOLERANCE = 1e-12  # |lost - implied| relative to the pair's kinetic energy before

REPORT: dict[str, dict] = {}  # case name -> measured numbers (printed by pytest_terminal_summary)


def hard_scene(name: str, overrides: dict | None = None) -> Scene:
    """A scene of config/hard_cases/, optionally with keys of top-level sections replaced."""
    scene = load_scene(CONFIG / f"{name}.yaml")
    if not overrides:
        return scene
    data = scene_to_dict(scene)
    for key, value in overrides.items():
        if isinstance(value, dict) and isinstance(data.get(key), dict):
            data[key] = {**data[key], **value}
        else:
            data[key] = value
    return scene_from_dict(data, f"{name}.yaml (modified)")


def explicit_scene(particles, *, name="hard-case", restitution=1.0, elastic_below=1e-3, gravity=9.81,
                   ground_z=0.0, max_events=0) -> Scene:
    """A scene from (t, position, velocity, diameter, density) tuples."""
    return scene_from_dict({
        "name": name, "gravity": gravity, "ground": {"z": ground_z},
        "collisions": {"enabled": True, "restitution": restitution, "elastic_below": elastic_below},
        "limits": {"max_events": max_events},
        "particles": {"explicit": [
            {"t": float(t), "position": [float(c) for c in p], "velocity": [float(c) for c in v],
             "diameter": float(d), "density": float(rho)}
            for t, p, v, d, rho in particles
        ]},
    })


@dataclass
class Run:
    """What one checked run produced and measured."""

    scene: Scene
    engine: Engine
    deposits: dict
    collisions: dict
    collision_events: list = field(default_factory=list)
    deposit_events: list = field(default_factory=list)
    audit: dict | None = None
    guarded: int = 0
    ghosts_at_ejection: int = 0
    overlap_samples: int = 0
    max_overlap: float = 0.0
    max_momentum_error: float = 0.0
    max_energy_error: float = 0.0
    wall_s: float = 0.0

    @property
    def events(self) -> int:
        return self.engine.processed

    def numbers(self) -> dict:
        return {
            "particles": len(self.engine.initial), "events": self.events,
            "collisions": len(self.collision_events), "guarded": self.guarded,
            "stale": self.engine.stale, "ghost_pairs": self.ghosts_at_ejection,
            "max_overlap": self.max_overlap, "max_dp": self.max_momentum_error,
            "max_dE": self.max_energy_error, "wall_s": round(self.wall_s, 3),
        }


class _Checker:
    def __init__(self, engine: Engine, overlap_every: int):
        self.e = engine
        init = engine.initial
        self.radius = 0.5 * init.diameter
        self.mass = init.mass
        self.resting_tolerance = getattr(engine.flight, "tolerance", None)  # drag: the resting-contact rule
        n = len(init)
        self.ejected = np.zeros(n, dtype=np.int64)
        self.deposited = np.zeros(n, dtype=np.int64)
        self.last_event = np.full(n, -1, dtype=np.int64)  # index of each particle's latest event
        self.last_pair_event: dict[tuple[int, int], tuple[int, float]] = {}  # (event index, time)
        self.ghost = np.zeros((n, n), dtype=bool)  # pairs overlapping since an ejection, not yet apart
        self.overlap_every = overlap_every
        self.errors: list[str] = []
        self.k = 0
        self.t_prev = -np.inf
        self.run: Run | None = None

    def resting_depth(self, sigma):
        """How deep (relative to sigma) a pair may sink in under the resting-contact rule; 0 in vacuum."""
        if self.resting_tolerance is None:
            return np.zeros_like(sigma, dtype=float)
        return resting_depth(sigma, self.resting_tolerance) / sigma

    def fail(self, msg: str) -> None:
        if len(self.errors) < 20:
            self.errors.append(msg)

    def __call__(self, ev) -> None:
        run, e = self.run, self.e
        self.k += 1
        t_local = e.now_local
        if not np.isfinite(ev.t) or not t_local >= self.t_prev:
            self.fail(f"event {self.k}: time {ev.t!r} not finite or going back")
        self.t_prev = t_local
        if isinstance(ev, BurstEvent):
            self.ejected[ev.ids] += 1
            self.last_event[ev.ids] = self.k
            self._ghosts_at_burst(ev.ids)
        elif isinstance(ev, DepositEvent):
            i = ev.id
            self.deposited[i] += 1
            self.last_event[i] = self.k
            if not (np.isfinite(ev.position).all() and np.isfinite(ev.velocity).all()):
                self.fail(f"deposit of {i}: not finite")
            run.deposit_events.append(ev)
        elif isinstance(ev, CollisionEvent):
            self._collision(ev)
            run.collision_events.append(ev)
        if self.overlap_every and self.k % self.overlap_every == 0:
            self._overlap(None)

    def _collision(self, ev: CollisionEvent) -> None:
        run, i, j = self.run, ev.i, ev.j
        vecs = (ev.point, ev.normal, ev.position_i, ev.position_j, ev.velocity_before_i,
                ev.velocity_before_j, ev.velocity_i, ev.velocity_j)
        if not all(np.isfinite(v).all() for v in vecs) or not np.isfinite([ev.normal_speed, ev.energy_lost]).all():
            self.fail(f"collision {i}-{j} at t={ev.t!r}: NaN or inf")
            return
        pair = (min(i, j), max(i, j))
        prev, t_prev = self.last_pair_event.get(pair, (None, -np.inf))
        if prev is not None and prev == self.last_event[i] == self.last_event[j] and \
                not (self.e.flight.meets_again and ev.t - t_prev > 1e-6):
            self.fail(f"phantom repeat: {i}-{j} collide again at t={ev.t!r} with no event in between")
        self.last_event[[i, j]] = self.k
        self.last_pair_event[pair] = (self.k, ev.t)
        mi, mj = self.mass[i], self.mass[j]
        # momentum, relative to the pair's total momentum magnitude (as the audit does)
        dp = mi * (ev.velocity_i - ev.velocity_before_i) + mj * (ev.velocity_j - ev.velocity_before_j)
        scale = mi * np.linalg.norm(ev.velocity_before_i) + mj * np.linalg.norm(ev.velocity_before_j)
        err = float(np.linalg.norm(dp) / scale) if scale > 0 else 0.0
        run.max_momentum_error = max(run.max_momentum_error, err)
        if not err <= MOMENTUM_TOLERANCE:
            self.fail(f"collision {i}-{j} at t={ev.t!r}: momentum error {err:.3g}")
        # the C_R applied: the scene's, or 1 where the collapse guard applies (and only there)
        cfg = self.e.config
        u = float((ev.velocity_before_i - ev.velocity_before_j) @ ev.normal)
        sigma = self.radius[i] + self.radius[j]
        dist = float(np.linalg.norm(ev.position_j - ev.position_i))
        bounce = self.resting_tolerance is not None and self.e.flight.resting_bounce(dist, sigma)
        expected_cr = cfg.restitution if u >= cfg.elastic_below and not bounce else 1.0
        if ev.restitution != expected_cr:
            self.fail(f"collision {i}-{j}: C_R {ev.restitution} applied, expected {expected_cr} (u={u:.3g})")
        run.guarded += ev.restitution != cfg.restitution
        # energy: each particle's change as m/2 (v'-v).(v'+v), cancellation-free per particle
        ke = 0.5 * mi * float(ev.velocity_before_i @ ev.velocity_before_i) + \
            0.5 * mj * float(ev.velocity_before_j @ ev.velocity_before_j)
        lost = -(0.5 * mi * float((ev.velocity_i - ev.velocity_before_i) @ (ev.velocity_i + ev.velocity_before_i))
                 + 0.5 * mj * float((ev.velocity_j - ev.velocity_before_j) @ (ev.velocity_j + ev.velocity_before_j)))
        implied = 0.5 * (mi * mj / (mi + mj)) * (1.0 - ev.restitution ** 2) * u * u
        de = abs(lost - implied) / ke if ke > 0 else 0.0
        run.max_energy_error = max(run.max_energy_error, de)
        if not de <= 1e-9 or not abs(ev.energy_lost - implied) <= ENERGY_TOLERANCE * max(implied, 1e-300):
            self.fail(f"collision {i}-{j} at t={ev.t!r}: energy lost {lost!r} (recorded {ev.energy_lost!r}), "
                      f"C_R={ev.restitution} implies {implied!r}")
        gap = dist / sigma - 1.0
        if not -self.resting_depth(sigma) - TOLERANCE <= gap <= TOLERANCE:
            self.fail(f"collision {i}-{j} at t={ev.t!r}: not at contact (relative gap {gap:.3g})")
        after = float((ev.velocity_i - ev.velocity_j) @ ev.normal)  # C_R = 0: zero up to velocity rounding
        speeds = sum(np.linalg.norm(v) for v in (ev.velocity_i, ev.velocity_j, ev.velocity_before_i, ev.velocity_before_j))
        if not after <= 1e-12 * u + 1e-14 * speeds:
            self.fail(f"collision {i}-{j} at t={ev.t!r}: still approaching after the collision ({after:.3g})")
        self._overlap(np.array([i, j]))

    def _ghosts_at_burst(self, new: np.ndarray) -> None:
        """Pairs deep at the ejection of one of them are exempt (pass-through policy) until separated."""
        ids, p, _ = self.e.airborne_state(self.e.now)
        ia, ib, deep = self._depths(ids, p, new)
        self.ghost[ia[deep], ib[deep]] = self.ghost[ib[deep], ia[deep]] = True
        self.run.ghosts_at_ejection += int(deep.sum()) - int(np.isin(ib[deep], new).sum()) // 2

    def _depths(self, ids, p, focus):
        """(i, j, deep) over airborne pairs: all of them, or those with a member in ``focus``."""
        if focus is None:
            a, b = np.triu_indices(len(ids), 1)
        else:
            where = np.searchsorted(ids, focus)  # ids are sorted; collision partners are airborne
            a = np.repeat(where, len(ids))
            b = np.tile(np.arange(len(ids)), len(where))
            keep = a != b
            a, b = a[keep], b[keep]
        ia, ib = ids[a], ids[b]
        sigma = self.radius[ia] + self.radius[ib]
        depth = 1.0 - np.linalg.norm(p[a] - p[b], axis=1) / sigma
        if not np.isfinite(depth).all():
            self.fail("NaN or inf in airborne positions")
        deep = depth > TOLERANCE + self.resting_depth(sigma)
        if (~deep).any():
            self.run.max_overlap = max(self.run.max_overlap, float(depth[~deep].max()))
        self.run.overlap_samples += 1
        return ia, ib, deep

    def _overlap(self, focus) -> None:
        ids, p, _ = self.e.airborne_state(self.e.now)
        if len(ids) < 2:
            return
        ia, ib, deep = self._depths(ids, p, focus)
        # a ghost (overlapping since ejection) found no longer deep has separated for good: linear
        # relative motion cannot bring it back before one of the two has another event, when it is
        # checked again (as a collision partner) or, if that is missed, by the brute-force audit
        out = ~deep
        self.ghost[ia[out], ib[out]] = self.ghost[ib[out], ia[out]] = False
        bad = deep & ~self.ghost[ia, ib]
        for i, j in list(zip(ia[bad].tolist(), ib[bad].tolist()))[:3]:
            self.fail(f"particles {i} and {j} interpenetrate at t={self.e.now!r} (event {self.k})")

    def finish(self) -> None:
        for name, counts in (("ejected", self.ejected), ("deposited", self.deposited)):
            bad = np.flatnonzero(counts != 1)
            if len(bad):
                self.fail(f"{len(bad)} particles not {name} exactly once (id {bad[0]}: {counts[bad[0]]})")


def run_checked(scene: Scene, *, case: str | None = None, audit: bool = False, overlap_every: int = 1,
                max_events: int | None = None, seed: int | None = None, overflow: str = "raise") -> Run:
    """Run ``scene`` checking every invariant (see module doc); raise AssertionError on any violation.

    ``max_events`` is the case's stated bound on processed events (asserted); ``case`` files the
    measured numbers under that name for the report. Any floating-point invalid operation, division
    by zero or overflow raises at once (``overflow="ignore"`` only for the foils that need it).
    """
    engine = Engine(sample(scene, seed), EngineConfig.from_scene(scene))
    recorder = Recorder(engine)
    auditor = Audit(engine) if audit else None
    checker = _Checker(engine, overlap_every)
    run = Run(scene=scene, engine=engine, deposits={}, collisions={})
    checker.run = run
    start = time.perf_counter()
    with np.errstate(invalid="raise", divide="raise", over=overflow):  # a NaN made anywhere fails at once
        for ev in engine.events():
            recorder(ev)
            checker(ev)
            if auditor is not None:
                auditor(ev)
    run.wall_s = time.perf_counter() - start
    checker.finish()
    run.deposits, run.collisions = recorder.deposits(), recorder.collisions()
    for name, col in {**run.deposits, **run.collisions}.items():
        if col.dtype.kind == "f" and not np.isfinite(col).all():
            checker.fail(f"column {name} has NaN or inf")
    if auditor is not None:
        run.audit = auditor.finish()  # raises AuditError on any violation
    assert not checker.errors, "\n".join(checker.errors)
    if max_events is not None:
        assert engine.processed <= max_events, f"{engine.processed} events, bound {max_events}"
    if case:
        REPORT[case] = {**run.numbers(), "bound": max_events}
    return run


def same_records(a: Run, b: Run) -> None:
    """Two runs gave bit-identical records (determinism)."""
    for table in ("deposits", "collisions"):
        ta, tb = getattr(a, table), getattr(b, table)
        assert ta.keys() == tb.keys()
        for k in ta:
            assert np.array_equal(ta[k], tb[k], equal_nan=True), f"{table}.{k} differs between runs"
    assert a.events == b.events


def pytest_terminal_summary(terminalreporter):
    if not REPORT or os.environ.get("HARD_CASES_REPORT") != "1":
        return
    tr = terminalreporter
    tr.section("hard cases: measured numbers")
    cols = ("particles", "events", "bound", "collisions", "guarded", "stale", "ghost_pairs", "max_overlap",
            "max_dp", "max_dE", "wall_s")
    tr.write_line("case".ljust(34) + "".join(c.rjust(12) for c in cols))
    for case in sorted(REPORT):
        row = REPORT[case]
        cells = []
        for c in cols:
            v = row.get(c)
            cells.append((f"{v:.2g}" if isinstance(v, float) and c != "wall_s" else str(v)).rjust(12))
        tr.write_line(case.ljust(34) + "".join(cells))
