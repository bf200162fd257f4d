"""Linking detections into tracks: motion-predicted, gated, globally optimal assignment per frame.

Each live track predicts its position at the new frame time from its last points: constant
acceleration (a least-squares quadratic in t through its last ``history`` points) once it has 3
points, constant velocity with 2, standing still with 1. Detections within ``gate`` px of a
prediction (``gate_new`` px for a one-point track, whose motion is unknown) are candidates; the
assignment minimising the summed distance is found by ``scipy.optimize.linear_sum_assignment``, run
separately on each connected group of candidates (the groups are small, so a frame of a thousand bombs
costs milliseconds). Unmatched detections start tracks; a track that misses more than ``max_missed``
frames in a row ends. Tracks shorter than ``min_length`` points are dropped.

The output is a table (dict of equal-length columns) with one row per (track, frame) point:
track_id, t, u, v, temperature, apparent_diameter.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from .detect import Detections

__all__ = ["Tracker", "link", "TRACK_COLUMNS", "score_tracks"]

TRACK_COLUMNS = ("track_id", "t", "u", "v", "temperature", "apparent_diameter")


@dataclass
class _Track:
    id: int
    t: list = field(default_factory=list)
    u: list = field(default_factory=list)
    v: list = field(default_factory=list)
    temperature: list = field(default_factory=list)
    diameter: list = field(default_factory=list)
    missed: int = 0


class Tracker:
    def __init__(self, gate: float = 2.0, gate_new: float = 8.0, max_missed: int = 2, min_length: int = 3,
                 history: int = 6):
        self.gate, self.gate_new = float(gate), float(gate_new)
        self.max_missed, self.min_length, self.history = int(max_missed), int(min_length), int(history)
        self._live: list[_Track] = []
        self._done: list[_Track] = []
        self._next_id = 0

    def _predict(self, t: float) -> np.ndarray:
        """Predicted (u, v) of every live track at ``t`` (vectorised least squares over the last points)."""
        live, h = self._live, self.history
        n = len(live)
        T = np.zeros((n, h))
        P = np.zeros((n, h, 2))
        w = np.zeros((n, h))
        k = np.array([min(len(tr.t), h) for tr in live])
        for i, tr in enumerate(live):
            m = k[i]
            T[i, :m] = tr.t[-m:]
            P[i, :m, 0] = tr.u[-m:]
            P[i, :m, 1] = tr.v[-m:]
            w[i, :m] = 1.0
        tau = (T - t) * w
        last = P[np.arange(n), k - 1]
        out = last.copy()
        two = k == 2
        if two.any():  # constant velocity through the two points
            dt = tau[two, 1] - tau[two, 0]
            vel = (P[two, 1] - P[two, 0]) / dt[:, None]
            out[two] = P[two, 1] - vel * tau[two, 1][:, None]
        many = k >= 3
        if many.any():  # constant acceleration: least-squares quadratic, evaluated at tau = 0
            A = np.stack([w[many], tau[many], tau[many] ** 2], axis=-1)  # (m, h, 3)
            M = np.einsum("nhi,nhj->nij", A, A)
            b = np.einsum("nhi,nhc->nic", A, P[many])
            out[many] = np.linalg.solve(M, b)[:, 0, :]
        return out

    def step(self, t: float, det: Detections) -> None:
        live = self._live
        n_t, n_d = len(live), len(det)
        assigned_t = np.full(n_t, -1)
        assigned_d = np.full(n_d, -1)
        if n_t and n_d:
            pred = self._predict(t)
            gates = np.array([self.gate_new if len(tr.t) == 1 else self.gate for tr in live])
            tree = cKDTree(np.column_stack([det.u, det.v]))
            cand = tree.query_ball_point(pred, gates)
            ti = np.repeat(np.arange(n_t), [len(c) for c in cand])
            di = np.concatenate([np.asarray(c, dtype=np.int64) for c in cand]) if len(ti) else np.zeros(0, np.int64)
            if len(ti):
                cost = np.hypot(pred[ti, 0] - det.u[di], pred[ti, 1] - det.v[di])
                graph = coo_matrix((np.ones(len(ti)), (ti, n_t + di)), shape=(n_t + n_d, n_t + n_d))
                _, comp = connected_components(graph, directed=False)
                edge_comp = comp[ti]
                order = np.argsort(edge_comp, kind="stable")
                splits = np.flatnonzero(np.diff(edge_comp[order])) + 1
                for group in np.split(order, splits):
                    if len(group) == 1:
                        e = group[0]
                        assigned_t[ti[e]], assigned_d[di[e]] = di[e], ti[e]
                        continue
                    rows, r_inv = np.unique(ti[group], return_inverse=True)
                    cols, c_inv = np.unique(di[group], return_inverse=True)
                    m = np.full((len(rows), len(cols)), 1e9)
                    m[r_inv, c_inv] = cost[group]
                    ra, ca = linear_sum_assignment(m)
                    ok = m[ra, ca] < 1e9
                    assigned_t[rows[ra[ok]]] = cols[ca[ok]]
                    assigned_d[cols[ca[ok]]] = rows[ra[ok]]
        still = []
        for k, tr in enumerate(live):
            d = assigned_t[k]
            if d >= 0:
                self._append(tr, t, det, d)
                tr.missed = 0
                still.append(tr)
            else:
                tr.missed += 1
                (still if tr.missed <= self.max_missed else self._done).append(tr)
        for d in np.flatnonzero(assigned_d < 0):
            tr = _Track(self._next_id)
            self._next_id += 1
            self._append(tr, t, det, d)
            still.append(tr)
        self._live = still

    @staticmethod
    def _append(tr: _Track, t: float, det: Detections, d: int) -> None:
        tr.t.append(float(t))
        tr.u.append(float(det.u[d]))
        tr.v.append(float(det.v[d]))
        tr.temperature.append(float(det.temperature[d]))
        tr.diameter.append(float(det.apparent_diameter[d]))

    def finish(self) -> dict[str, np.ndarray]:
        """All tracks (live ones end here) as a table, renumbered 0.. in order of their first point."""
        tracks = [tr for tr in self._done + self._live if len(tr.t) >= self.min_length]
        self._done, self._live = tracks, []
        tracks.sort(key=lambda tr: (tr.t[0], tr.id))
        cols = {name: [] for name in TRACK_COLUMNS}
        for new_id, tr in enumerate(tracks):
            cols["track_id"].append(np.full(len(tr.t), new_id, dtype=np.int64))
            cols["t"].append(tr.t)
            cols["u"].append(tr.u)
            cols["v"].append(tr.v)
            cols["temperature"].append(tr.temperature)
            cols["apparent_diameter"].append(tr.diameter)
        if not tracks:
            return {name: np.zeros(0, dtype=np.int64 if name == "track_id" else float) for name in TRACK_COLUMNS}
        return {name: np.concatenate([np.asarray(a, dtype=np.int64 if name == "track_id" else float)
                                      for a in cols[name]]) for name in TRACK_COLUMNS}


def link(detections, **kwargs) -> dict[str, np.ndarray]:
    """Tracks from an iterable of (t, Detections) in time order; kwargs go to ``Tracker``."""
    tracker = Tracker(**kwargs)
    for t, det in detections:
        tracker.step(t, det)
    return tracker.finish()


def score_tracks(tracks: dict, truth, match_px: float = 1.5) -> dict:
    """Precision and recall of tracks against known truth.

    ``truth``: iterable of (t, ids, uv) per frame (the bombs that are in the image). Each track point is
    matched to the nearest true bomb of its frame within ``match_px``; a track's identity is the bomb
    most of its points match. precision = track points matching their track's identity / all track
    points; recall = (bomb, frame) pairs covered by a point of a track with that identity / all
    (bomb, frame) pairs in the truth. Also: tracks per true bomb (fragmentation) and the share of
    bombs seen in >= ``min_frames`` frames that have a track with their identity.
    """
    by_t: dict[float, tuple] = {}
    n_truth = 0
    for t, ids, uv in truth:
        by_t[round(float(t), 9)] = (np.asarray(ids), np.asarray(uv))
        n_truth += len(ids)
    tid, tt, u, v = tracks["track_id"], tracks["t"], tracks["u"], tracks["v"]
    matched = np.full(len(tid), -1, dtype=np.int64)
    for key in np.unique(np.round(tt, 9)):
        rows = np.flatnonzero(np.round(tt, 9) == key)
        if key not in by_t or len(by_t[key][0]) == 0:
            continue
        ids, uv = by_t[key]
        dist, k = cKDTree(uv).query(np.column_stack([u[rows], v[rows]]), distance_upper_bound=match_px)
        ok = np.isfinite(dist)
        matched[rows[ok]] = ids[k[ok]]
    identity = {}
    for track in np.unique(tid):
        m = matched[tid == track]
        m = m[m >= 0]
        identity[int(track)] = int(np.bincount(m).argmax()) if len(m) else -1
    ident = np.array([identity[int(k)] for k in tid]) if len(tid) else np.zeros(0, np.int64)
    correct = (matched >= 0) & (matched == ident)
    covered = {(round(float(t), 9), int(i)) for t, i in zip(tt[correct], matched[correct])}
    n_ids = len({i for i in identity.values() if i >= 0})
    return {
        "track_points": int(len(tid)),
        "truth_points": int(n_truth),
        "tracks": int(len(identity)),
        "bombs_tracked": int(n_ids),
        "precision": float(correct.mean()) if len(tid) else 0.0,
        "recall": float(len(covered) / n_truth) if n_truth else 0.0,
        "tracks_per_bomb": float(len(identity) / n_ids) if n_ids else 0.0,
    }
