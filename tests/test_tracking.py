"""Detection, tracking, launch fits and the render -> track -> fit round trip of issue 7."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ballistic_sim.observation.camera import PinholeCamera
from ballistic_sim.observation.camera_info import CameraInfo
from ballistic_sim.observation.detect import Detections, detect
from ballistic_sim.observation.fit import (
    abrupt_change, fit_track, fit_tracks, launch_tracks, plane_coordinates, speed_from_deposits,
)
from ballistic_sim.observation.frames import SimulatedObservation
from ballistic_sim.observation.thermal import ThermalRenderer
from ballistic_sim.observation.track import Tracker, link, score_tracks
from ballistic_sim.physics.scene import apply_overrides, default_scene, load_scene
from ballistic_sim.physics.simulate import simulate

CONFIG = Path(__file__).resolve().parents[1] / "config"
G = 9.81


def test_detection_of_blobs_at_known_subpixel_centres():
    cam = PinholeCamera.from_look_at((0, -100, 0), (0, 0, 0), CameraInfo.ideal(160, 120, 25.0))
    r = ThermalRenderer(cam, netd=0.05, encoding="16UC1", kelvin_per_count=0.04)
    rng = np.random.default_rng(11)
    # a grid of discs, radius 0.6-3 px, at random sub-pixel centres
    uv_true = np.array([[20 + 30 * i + rng.uniform(-0.5, 0.5), 20 + 30 * j + rng.uniform(-0.5, 0.5)]
                        for i in range(5) for j in range(4)])
    radius_px = rng.uniform(0.6, 3.0, len(uv_true))
    points = cam.position + 100.0 * cam.rays(uv_true) * 1.0
    dist = np.linalg.norm(points - cam.position, axis=1)
    diameters = 2 * radius_px * dist / cam.focal
    image = r.render(points, diameters, np.full(len(points), 1100.0), rng)
    det = detect(r.to_temperature(image), background=290.0)
    assert len(det) == len(uv_true)
    order = np.lexsort((det.v.round(), det.u.round() // 10))
    truth = np.lexsort((uv_true[:, 1].round(), uv_true[:, 0].round() // 10))
    err = np.hypot(det.u[order] - uv_true[truth, 0], det.v[order] - uv_true[truth, 1])
    assert err.max() < 0.1, err
    big = radius_px[truth] > 1.5  # the peak pixel is fully covered: size and temperature are exact
    assert det.apparent_diameter[order][big] == pytest.approx(2 * radius_px[truth][big], rel=0.02)
    assert det.temperature[order][big] == pytest.approx(1100.0, abs=0.3)


def test_detection_of_nothing():
    assert len(detect(np.full((10, 10), 290.0))) == 0


def synthetic_parabolas(n=40, frames=120, rate=30.0, seed=3):
    """Pixel tracks of n parabolas starting at random times, many crossing; known identities."""
    rng = np.random.default_rng(seed)
    start = rng.integers(0, frames // 2, n)
    u0, v0 = rng.uniform(100, 540, n), rng.uniform(380, 460, n)
    du, dv = rng.normal(0, 40, n), -rng.uniform(100, 180, n)  # px/s
    acc = 31.0  # px/s^2 downwards (g at ~300 m for f = 1000 px)
    truth, dets = [], []
    for k in range(frames):
        t = k / rate
        s = t - start / rate
        live = np.flatnonzero((s >= 0) & (s < 3.0))
        u = u0[live] + du[live] * s[live]
        v = v0[live] + dv[live] * s[live] + 0.5 * acc * s[live] ** 2
        truth.append((t, live, np.column_stack([u, v])))
        noisy_u, noisy_v = u + rng.normal(0, 0.05, len(u)), v + rng.normal(0, 0.05, len(v))
        dets.append((t, Detections(noisy_u, noisy_v, np.full(len(u), 1000.0), np.full(len(u), 2.0),
                                   np.ones(len(u), np.int64))))
    return dets, truth


def test_tracker_on_synthetic_parabolas_precision_and_recall():
    dets, truth = synthetic_parabolas()
    tracks = link(dets)
    score = score_tracks(tracks, truth)
    print("synthetic parabolas:", score)
    assert score["precision"] > 0.98 and score["recall"] > 0.95
    assert score["tracks_per_bomb"] < 1.2


def test_tracker_bridges_a_missed_frame():
    dets, truth = synthetic_parabolas(n=1)
    dets = [(t, d if k != 60 else Detections.empty()) for k, (t, d) in enumerate(dets)]
    tracks = link(dets)
    assert len(np.unique(tracks["track_id"])) == 1


def plane_track(v0=(8.0, 30.0), t_end=5.0, rate=30.0, kink_at=None, kick=(10.0, 0.0)):
    """A bomb in the plane y = 0 launched from the vent, seen from 400 m south; optional kick."""
    cam = PinholeCamera.from_look_at((0, -400, 60), (0, 0, 60), CameraInfo.ideal(640, 480, 30.0))
    t = np.arange(0, t_end, 1 / rate)
    v = np.array([v0[0], 0.0, v0[1]])
    p0 = np.zeros(3)
    pts = []
    t_anchor = 0.0
    for tk in t:
        if kink_at is not None and tk >= kink_at and t_anchor == 0.0:
            s = kink_at
            p0 = p0 + v * s + np.array([0, 0, -0.5 * G * s * s])
            v = v + np.array([0, 0, -G * s]) + np.array([kick[0], 0.0, kick[1]])
            t_anchor = kink_at
        s = tk - t_anchor
        pts.append(p0 + v * s + np.array([0, 0, -0.5 * G * s * s]))
    uv, _ = cam.project(np.array(pts))
    return cam, t, uv


def test_launch_fit_is_exact_in_the_plane():
    cam, t, uv = plane_track()
    h, z = plane_coordinates(cam, uv[:, 0], uv[:, 1])
    assert h[0] == pytest.approx(0.0, abs=1e-9) and z[0] == pytest.approx(0.0, abs=1e-9)
    r = fit_track(cam, t[10:], uv[10:, 0], uv[10:, 1], G)  # the track starts 1/3 s after launch
    assert r["launch_speed"] == pytest.approx(math.hypot(8.0, 30.0), rel=1e-9)
    assert r["launch_angle_deg"] == pytest.approx(math.degrees(math.atan2(8.0, 30.0)), rel=1e-9)
    assert r["max_height"] == pytest.approx(30.0**2 / (2 * G), rel=1e-9)
    assert r["t_launch"] == pytest.approx(0.0, abs=1e-9) and not r["abrupt"]


def test_abrupt_change_detector_and_launch_from_the_part_before():
    cam, t, uv = plane_track(kink_at=2.0)
    h, z = plane_coordinates(cam, uv[:, 0], uv[:, 1])
    change = abrupt_change(t, h, z, G)
    assert change["abrupt"] and abs(t[change["split"]] - 2.0) < 0.05 and change["jump"] == pytest.approx(10, abs=0.5)
    r = fit_track(cam, t, uv[:, 0], uv[:, 1], G)
    assert r["abrupt"] and r["launch_speed"] == pytest.approx(math.hypot(8.0, 30.0), rel=1e-6)
    _, t2, uv2 = plane_track()
    h2, z2 = plane_coordinates(cam, uv2[:, 0], uv2[:, 1])
    noise = np.random.default_rng(0).normal(0, 0.05, (2, len(h2)))  # ~0.15 px at 400 m
    assert not abrupt_change(t2, h2 + noise[0], z2 + noise[1], G)["abrupt"]


# --- round trip ---------------------------------------------------------------------------------------

def sparse_scene(collisions: bool):
    """Few, well separated bombs seen by the shipped FLIR-like camera; speed N(35, 6) m/s (not Table 2)."""
    return apply_overrides(load_scene(CONFIG / "stromboli_thermal.yaml"), [
        f"collisions.enabled={str(collisions).lower()}", "seed=5", "bursts.interval.mean=0.7",
        "bursts.last_burst_time=6.0", "bursts.particles_per_burst.mean=5", "particles.speed.mean=35",
        "particles.speed.sigma=6", "particles.diameter.mean=0.8", "particles.diameter.sigma=0.2",
        "vent.offset_sigma=5",
    ])


def run_pipeline(scene):
    obs = SimulatedObservation(scene)
    tracker, truth = Tracker(), []
    for frame in obs.frames():
        tracker.step(frame.t, detect(obs.renderer.to_temperature(frame.image), scene.camera.background_temperature))
        truth.append((frame.t, frame.truth.ids, frame.truth.uv))
    tracks = tracker.finish()
    return obs, tracks, truth


def test_round_trip_launch_speeds_recovered_with_collisions_off():
    scene = sparse_scene(collisions=False)
    obs, tracks, truth = run_pipeline(scene)
    score = score_tracks(tracks, truth)
    fits = fit_tracks(obs.camera, tracks, scene.gravity, min_points=15)
    sel = launch_tracks(fits)
    v_true = np.linalg.norm(obs.initial.velocity, axis=1)
    v_fit = fits["launch_speed"][sel]
    print(f"round trip: {len(v_true)} bombs, tracker {score}, {sel.sum()} launch tracks, "
          f"mean speed true {v_true.mean():.2f} fitted {v_fit.mean():.2f} m/s, "
          f"std true {v_true.std():.2f} fitted {v_fit.std():.2f}")
    assert score["precision"] > 0.95 and score["recall"] > 0.8
    assert sel.sum() >= 0.8 * len(v_true)
    # Tolerance: mean within 3 %, spread within 15 % (single-camera plane assumption, +-5 m vent spread
    # at 450 m is +-1 % in scale; 40 bombs give a sampling error of the std of ~11 %).
    assert v_fit.mean() == pytest.approx(v_true.mean(), rel=0.03)
    assert v_fit.std() == pytest.approx(v_true.std(), rel=0.15)
    assert fits["abrupt"][sel].mean() < 0.05  # no collisions, (almost) no collision signatures


def test_deposit_inversion_is_biased_by_collisions():
    """The paper's warning: with collisions on, speeds inferred from deposits are biased high."""
    scene = default_scene()
    off = speed_from_deposits(scene, simulate(scene, collisions=False).deposits["distance"])
    on = speed_from_deposits(scene, simulate(scene, collisions=True).deposits["distance"])
    print(f"deposit inversion (true mean 40 m/s): collisions off {off:.1f}, on {on:.1f} m/s")
    assert off == pytest.approx(40.0, rel=0.03)
    assert on > 1.2 * 40.0
