"""Opt-in invariant audit of a run, independent of the engine's own bookkeeping.

It rebuilds every particle's piecewise trajectory from the event stream alone (a ``TrajectoryStore``,
evaluated by the run's flight model) and checks:
- every particle is ejected once and deposited once, and nothing is NaN or infinite;
- every deposit lies on the ground (``ground.misplaced``: a DEM checks the landing against its surface,
  fallback plane or wall) and its last piece was above the ground before it (sampled);
- every collision conserves momentum (relative 1e-12), loses exactly the kinetic energy its C_R
  implies, and happens at contact;
- at every event, no two airborne particles interpenetrate by more than ``TOLERANCE`` of their contact
  distance;
- after the run, brute force over all pairs of trajectory pieces: no pair ever came closer than contact
  without a collision (a missed collision shows up as an interpenetration somewhere in between).
Times are the engine's own clock (seconds since the first burst), which stays exact at late times.
Pairs that overlap at the instant one of them is ejected are exempt until they separate: that is the
engine's documented overlap policy (they pass through each other). Under drag a pair at rest in contact
sinks into itself by up to its resting depth (``air.contact.resting_depth``: the tolerance, at most half
the contact distance) before it bounces (docs/air.md, "Resting contacts"): such overlaps, and collisions
that deep, are the rule's and pass.

The brute-force pass minimises the distance of two pieces as straight-line relative motion, which is
exact for parabolas under one gravity (the only flight model so far); a model whose relative motion is
not linear needs its own closest approach here.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..errors import UserError
from .engine import AIRBORNE, BurstEvent, CollisionEvent, DepositEvent, Engine, Event
from .flight.parabola import Parabola
from .trajectories import TrajectoryStore

if TYPE_CHECKING:  # drag (and numba with it) is imported only by a run in air
    from .flight.drag import Drag

TOLERANCE = 1e-9
GROUND_SAMPLES = 64  # instants per landing piece at which the audit looks for the bomb under the ground
GROUND_TOLERANCE = 1e-9  # relative
MOMENTUM_TOLERANCE = 1e-12


class AuditError(UserError, AssertionError):
    """The run broke an invariant; the message lists every violation found (first 20)."""


class Audit:
    def __init__(self, engine: Engine):
        init = engine.initial
        self._engine = engine
        # its own flight model: the replay shares nothing with the engine's bookkeeping
        self._flight, self._ground = engine.config.flight_for(init), engine.config.ground
        self._collisions_on = engine.config.collisions
        self._mass = init.mass
        self._radius = 0.5 * init.diameter
        self._t_eject = init.t_eject - engine.origin
        n = len(init)
        self._ejected = np.zeros(n, dtype=np.int64)
        self._deposited = np.zeros(n, dtype=np.int64)
        self._trajectories = TrajectoryStore(init, self._flight, engine.origin)
        self._ghosts: set[tuple[int, int]] = set()
        self.violations: list[str] = []
        self.events = 0
        self.max_overlap = 0.0
        self.max_momentum_error = 0.0
        self.max_energy_error = 0.0
        self.max_resting_depth = 0.0  # m: the deepest overlap seen at an event, under drag

    def _resting(self, sigma: np.ndarray) -> np.ndarray:
        """The relative overlap allowed at an event to pairs of contact distance ``sigma``: rounding, and
        under drag the resting depth."""
        if isinstance(self._flight, Parabola):
            return np.full(np.shape(np.atleast_1d(sigma)), TOLERANCE)
        from .air.contact import resting_depth

        sigma = np.atleast_1d(sigma)
        return resting_depth(sigma, self._flight.tolerance) / sigma + TOLERANCE

    def _check_above_ground(self, i: int, t: float) -> None:
        """The piece that ends at this landing stays above the ground before it (sampled at
        ``GROUND_SAMPLES`` instants, an independent look at the first contact: a landing found too late
        shows up as a sample under the surface)."""
        store = self._trajectories
        span = t - store.t0[i]
        if not span > 0.0:
            return
        dt = span * np.arange(GROUND_SAMPLES) / GROUND_SAMPLES
        p, _ = self._flight.advance(np.repeat(store.p0[i][None], GROUND_SAMPLES, 0),
                                    np.repeat(store.v0[i][None], GROUND_SAMPLES, 0), dt, np.full(GROUND_SAMPLES, i))
        below = p[1:, 2] < self._ground.height(p[1:, 0], p[1:, 1]) - GROUND_TOLERANCE * (1.0 + np.abs(p[1:, 2]))
        if below.any():
            k = int(np.argmax(below)) + 1
            self._fail(f"particle {i} is under the ground at t={store.t0[i] + dt[k]!r} ({p[k].tolist()}), "
                       f"before its landing at t={t!r}")

    # -- per event ---------------------------------------------------------------------------------
    def __call__(self, event: Event) -> None:
        self.events += 1
        t = self._engine.now_local
        if not np.isfinite(event.t):
            self._fail(f"event time {event.t!r} is not finite")
        moved = []  # particles whose piece this event ends
        if isinstance(event, BurstEvent):
            np.add.at(self._ejected, event.ids, 1)
        elif isinstance(event, DepositEvent):
            i = event.id
            moved = [i]
            self._deposited[i] += 1
            if not (np.all(np.isfinite(event.position)) and np.all(np.isfinite(event.velocity))):
                self._fail(f"deposit of {i} at t={event.t!r} is not finite")
            problem = self._ground.misplaced(event.where, event.position)
            if problem:
                self._fail(f"deposit of {i} at {event.position.tolist()}: {problem}")
            self._check_above_ground(i, t)
        elif isinstance(event, CollisionEvent):
            moved = [event.i, event.j]
            self._check_collision(event)
        for i in moved:
            if self._trajectories.status[i] != AIRBORNE:
                self._fail(f"particle {i} has an event at t={t!r} while not airborne")
        self._trajectories.record(event, t)
        self._check_no_overlap(event, t)

    def _check_collision(self, e: CollisionEvent) -> None:
        mi, mj = self._mass[e.i], self._mass[e.j]
        before = mi * e.velocity_before_i + mj * e.velocity_before_j
        after = mi * e.velocity_i + mj * e.velocity_j
        scale = mi * np.linalg.norm(e.velocity_before_i) + mj * np.linalg.norm(e.velocity_before_j)
        err = float(np.linalg.norm(after - before) / scale) if scale > 0 else 0.0
        self.max_momentum_error = max(self.max_momentum_error, err)
        if not err <= MOMENTUM_TOLERANCE:
            self._fail(f"collision {e.i}-{e.j} at t={e.t!r}: momentum error {err:.3g}")
        ke = lambda m, v: 0.5 * m * float(v @ v)  # noqa: E731
        ke_before = ke(mi, e.velocity_before_i) + ke(mj, e.velocity_before_j)
        lost = ke_before - ke(mi, e.velocity_i) - ke(mj, e.velocity_j)
        # energy implied by C_R, from the approach speed along the line of centres
        u = float((e.velocity_before_i - e.velocity_before_j) @ e.normal)
        mu = mi * mj / (mi + mj)
        implied = 0.5 * mu * (1.0 - e.restitution**2) * u * u
        energy_err = abs(lost - implied) / ke_before if ke_before > 0 else 0.0
        self.max_energy_error = max(self.max_energy_error, energy_err)
        if not energy_err <= 1e-9 or not abs(e.energy_lost - implied) <= 1e-12 * ke_before + 1e-300:
            self._fail(f"collision {e.i}-{e.j} at t={e.t!r}: energy lost {lost!r}, C_R implies {implied!r}")
        sigma = self._radius[e.i] + self._radius[e.j]
        gap = np.linalg.norm(e.position_j - e.position_i) / sigma - 1.0
        if not (-self._resting(sigma)[0] <= gap <= TOLERANCE):
            self._fail(f"collision {e.i}-{e.j} at t={e.t!r} not at contact (relative gap {gap:.3g})")

    def _check_no_overlap(self, event: Event, t: float) -> None:
        if not self._collisions_on:
            return
        ids, p, _ = self._trajectories.state_local(t)
        if len(ids) < 2:
            return
        a, b = np.triu_indices(len(ids), 1)
        sigma = self._radius[ids[a]] + self._radius[ids[b]]
        depth = 1.0 - np.linalg.norm(p[a] - p[b], axis=1) / sigma
        deep = depth > self._resting(sigma)
        if not isinstance(self._flight, Parabola) and len(depth):
            self.max_resting_depth = max(self.max_resting_depth, float((depth * sigma)[~deep].max(initial=0.0)))
        pairs = set(zip(ids[a[deep]].tolist(), ids[b[deep]].tolist()))
        # ghosts: pairs that overlapped at an ejection and have not yet separated
        self._ghosts &= pairs
        if isinstance(event, BurstEvent):
            new = set(event.ids.tolist())
            self._ghosts |= {pq for pq in pairs if pq[0] in new or pq[1] in new}
        real = pairs - self._ghosts
        shallow = depth[~deep]
        if len(shallow):
            self.max_overlap = max(self.max_overlap, float(shallow.max()))
        for i, j in sorted(real)[:5]:
            self._fail(f"particles {i} and {j} interpenetrate at t={event.t!r}")

    # -- after the run -----------------------------------------------------------------------------
    def finish(self) -> dict:
        n = len(self._mass)
        for name, counts in (("ejected", self._ejected), ("deposited", self._deposited)):
            bad = np.flatnonzero(counts != 1)
            if len(bad):
                self._fail(f"{len(bad)} particles not {name} exactly once (e.g. id {bad[0]}: {counts[bad[0]]})")
        if self._collisions_on:
            self._brute_force_contacts()
        if self.violations:
            shown = self.violations[:20]
            more = len(self.violations) - len(shown)
            raise AuditError("\n".join(shown) + (f"\n... and {more} more" if more else ""))
        return {
            "events_checked": self.events,
            "particles": n,
            "pieces": len(self._closed_pieces()[0]),
            "max_contact_overlap": self.max_overlap,
            "max_momentum_error": self.max_momentum_error,
            "max_energy_error": self.max_energy_error,
            **({} if isinstance(self._flight, Parabola) else {"max_resting_depth_m": self.max_resting_depth}),
        }

    def _closed_pieces(self):
        """(id, t_start, t_end, p, v) of every piece that ended (engine clock)."""
        q = self._trajectories.pieces()
        done = np.isfinite(q.t1_local)
        return q.id[done], q.t0_local[done], q.t1_local[done], q.p[done], q.v[done]

    def _brute_force_contacts(self) -> None:
        """Closest approach of every pair of trajectory pieces over their common time span."""
        pid, t_start, t_end, p, v = self._closed_pieces()
        if not len(pid):
            return
        if not isinstance(self._flight, Parabola):  # relative motion not straight: sampled segments
            return self._sampled_contacts(pid, t_start, t_end, p, v)
        advance = self._flight.advance
        a, b = np.triu_indices(len(pid), 1)
        lo, hi = np.maximum(t_start[a], t_start[b]), np.minimum(t_end[a], t_end[b])
        keep = (pid[a] != pid[b]) & (lo <= hi)
        a, b, lo, hi = a[keep], b[keep], lo[keep], hi[keep]
        pa, va = advance(p[a], v[a], lo - t_start[a], pid[a])
        pb, vb = advance(p[b], v[b], lo - t_start[b], pid[b])
        dr, dv = pa - pb, va - vb
        dvv = np.einsum("ij,ij->i", dv, dv)
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.clip(np.where(dvv > 0, -np.einsum("ij,ij->i", dr, dv) / dvv, 0.0), 0.0, hi - lo)
        closest = np.linalg.norm(dr + dv * s[:, None], axis=1)
        sigma = self._radius[pid[a]] + self._radius[pid[b]]
        suspects = np.flatnonzero(closest < sigma * (1.0 - TOLERANCE))
        pairs = sorted({(min(pid[a[k]], pid[b[k]]), max(pid[a[k]], pid[b[k]])) for k in suspects.tolist()})
        pieces = list(zip(pid.tolist(), t_start.tolist(), t_end.tolist(), p, v))
        for i, j in pairs:
            self._check_pair_sequentially(i, j, pieces)

    def _sampled_contacts(self, pid, t_start, t_end, p, v) -> None:
        """Under drag relative motion is not straight: each common span is cut into segments short enough
        that a bomb leaves its tangent line by at most the tolerance over one (A dt^2 / 2 <= tol, A twice
        the largest drag acceleration at the flight's knots), and a contact is missed where a segment's
        straight closest approach comes within sigma - 2 tol (the audit's slack for the linearisation) less
        the pair's resting depth;
        pairs that overlap at their first common instant (ejection overlap) are exempt until they part."""
        flight, tol = self._flight, self._flight.tolerance
        step = np.array([self._segment(flight, i, q, w, tol) for i, q, w in zip(pid.tolist(), p, v)])
        spans: dict[tuple[int, int], list] = {}  # pair -> its common spans (lo, hi, piece of i, piece of j)
        for qa in range(len(pid)):
            for qb in range(qa + 1, len(pid)):
                i, j = int(pid[qa]), int(pid[qb])
                lo, hi = max(t_start[qa], t_start[qb]), min(t_end[qa], t_end[qb])
                if i != j and lo <= hi:
                    pieces = (qa, qb) if i < j else (qb, qa)
                    spans.setdefault((min(i, j), max(i, j)), []).append((lo, hi, *pieces))
        for (i, j), pair_spans in spans.items():
            # in time order, the ejection-overlap exemption carried over the spans until the pair parts
            # (a collision of either with a third bomb ends a span, not the overlap)
            sigma = self._radius[i] + self._radius[j]
            ghost = None  # unknown until the first common instant is seen
            for lo, hi, qa, qb in sorted(pair_spans, key=lambda sp: (sp[0], sp[1])):
                ts = np.append(np.arange(lo, hi, min(step[qa], step[qb])), hi)
                n = len(ts)
                pa, va = flight.advance(np.repeat(p[qa][None], n, 0), np.repeat(v[qa][None], n, 0), ts - t_start[qa],
                                        np.full(n, i))
                pb, vb = flight.advance(np.repeat(p[qb][None], n, 0), np.repeat(v[qb][None], n, 0), ts - t_start[qb],
                                        np.full(n, j))
                dr, dv = (pa - pb)[:-1], (va - vb)[:-1]
                dvv = np.sum(dv * dv, axis=1)
                with np.errstate(divide="ignore", invalid="ignore"):
                    s = np.clip(np.where(dvv > 0, -np.sum(dr * dv, axis=1) / dvv, 0.0), 0.0, np.diff(ts))
                closest = np.linalg.norm(dr + dv * s[:, None], axis=1)
                limit = sigma * (1.0 - self._resting(sigma)[0]) - 2.0 * tol  # resting depth, linearisation
                gap = np.linalg.norm(pa - pb, axis=1)
                if ghost is None:
                    ghost = lo == max(self._t_eject[i], self._t_eject[j]) and gap[0] < sigma  # overlap at ejection
                start = 0
                if ghost:
                    parted = np.flatnonzero(gap >= sigma)
                    start = int(parted[0]) if len(parted) else len(closest)
                    ghost = not len(parted)
                missed = np.flatnonzero(closest[start:] < limit)
                if len(missed):
                    k = start + int(missed[0])
                    self._fail(f"missed collision: {i} and {j} reach {closest[k] / sigma:.12g} of "
                               f"contact distance at t={ts[k] + s[k]!r} with no collision")
                    break

    @staticmethod
    def _segment(flight: Drag, i: int, p, v, tol: float) -> float:
        """The longest segment over which bomb ``i``'s piece from ``(p, v)`` stays within ``tol`` of its
        tangent line (inf for a piece flown as a parabola: relative motion of parabolas is straight)."""
        from .air import hermite

        knots = flight.flight(i, p, v).knots
        a = knots[:, hermite.A_OUT:hermite.A_OUT + 3].copy()
        a[:, 2] += flight.gravity
        bound = 2.0 * float(np.sqrt(np.sum(a * a, axis=1)).max())
        return np.sqrt(2.0 * tol / bound) if bound > 0.0 else np.inf

    def _check_pair_sequentially(self, i: int, j: int, pieces: list[tuple]) -> None:
        """Walk one pair's common spans in time order, applying the ejection-overlap exemption."""
        pieces_i = [q for q in pieces if q[0] == i]
        pieces_j = [q for q in pieces if q[0] == j]
        spans = []
        for qi in pieces_i:
            for qj in pieces_j:
                lo, hi = max(qi[1], qj[1]), min(qi[2], qj[2])
                if lo <= hi:
                    spans.append((lo, hi, qi, qj))
        spans.sort(key=lambda s: (s[0], s[1]))
        sigma = self._radius[i] + self._radius[j]
        limit = sigma * (1.0 - TOLERANCE)
        first_common = max(self._t_eject[i], self._t_eject[j])
        ghost = False
        for lo, hi, qi, qj in spans:
            pa, va = self._flight.advance(qi[3], qi[4], lo - qi[1], i)
            pb, vb = self._flight.advance(qj[3], qj[4], lo - qj[1], j)
            dr, dv = pa - pb, va - vb
            if lo == first_common and np.linalg.norm(dr) < limit:
                ghost = True
            dvv = float(dv @ dv)
            if ghost:
                # leaves the overlap at the larger root of |dr + dv s| = limit, if within the span
                b_, c_ = float(dr @ dv), float(dr @ dr) - limit * limit
                exit_s = (-b_ + np.sqrt(max(b_ * b_ - dvv * c_, 0.0))) / dvv if dvv > 0 else np.inf
                if exit_s <= hi - lo:
                    ghost = False
                continue  # once out, linear relative motion cannot bring it back within this span
            s = min(max(-float(dr @ dv) / dvv, 0.0), hi - lo) if dvv > 0 else 0.0
            closest = float(np.linalg.norm(dr + dv * s))
            if closest < limit:
                self._fail(f"missed collision: {i} and {j} reach {closest / sigma:.12g} of contact "
                           f"distance at t={lo + s!r} with no collision")
                return

    def _fail(self, message: str) -> None:
        self.violations.append(message)
