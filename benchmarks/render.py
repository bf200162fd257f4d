"""Thermal camera: render speed, tracking precision / recall against truth, and the issue-7 round trip.

    .venv/bin/python benchmarks/render.py           # Table 2 scene (collisions off and on) + sparse scene, ~4 min
    .venv/bin/python benchmarks/render.py --quick   # sparse scene only

Scenes: config/stromboli_thermal.yaml (Table 2 seen by a FLIR-like 640x480, 30 Hz camera 450 m from
the vent) with collisions off and on, and a sparse scene (5 bombs every 0.7 s, speed N(35, 6) m/s).
Pipeline per frame: render (16UC1 with NETD noise) -> decode -> detect -> track; then fit every track
of >= 15 points. Timings are single-threaded wall times on this machine (the render speed: CPU time per frame,
beside the previous renderer's; and frames/s on a thread per CPU, as the stream renders). Writes
benchmarks/results/render.json and render.md.
"""
from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np
from scipy.stats import ks_2samp

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(1, str(ROOT / "tests"))  # thermal_reference: the previous renderer, timed beside this one

from ballistic_sim.observation.detect import detect  # noqa: E402
from ballistic_sim.observation.fit import fit_tracks, launch_tracks, speed_from_deposits  # noqa: E402
from ballistic_sim.observation.frames import SimulatedObservation  # noqa: E402
from ballistic_sim.observation.thermal import render_in_order, render_threads  # noqa: E402
from ballistic_sim.observation.track import Tracker, score_tracks  # noqa: E402
from ballistic_sim.physics.scene import apply_overrides, load_scene  # noqa: E402

THERMAL = ROOT / "config" / "stromboli_thermal.yaml"
SPARSE = ["seed=5", "bursts.interval.mean=0.7", "bursts.last_burst_time=6.0", "bursts.particles_per_burst.mean=5",
          "particles.speed.mean=35", "particles.speed.sigma=6", "particles.diameter.mean=0.8",
          "particles.diameter.sigma=0.2", "vent.offset_sigma=5"]


def run(name: str, scene) -> dict:
    obs = SimulatedObservation(scene)
    rng = np.random.default_rng(0)
    tracker, truth = Tracker(), []
    t_render = t_detect = t_track = 0.0
    airborne = []
    frames = 0
    for t in obs.frame_times():
        truth_all = obs.truth(float(t))
        a = time.perf_counter()
        image = obs.render_truth(truth_all, rng)
        b = time.perf_counter()
        det = detect(obs.renderer.to_temperature(image), scene.camera.background_temperature)
        c = time.perf_counter()
        tracker.step(float(t), det)
        d = time.perf_counter()
        t_render, t_detect, t_track = t_render + b - a, t_detect + c - b, t_track + d - c
        w, h = obs.camera.width, obs.camera.height
        uv = truth_all.uv
        inside = (truth_all.depth > 0) & (uv[:, 0] >= -0.5) & (uv[:, 0] < w - 0.5) & (uv[:, 1] >= -0.5) & (uv[:, 1] < h - 0.5)
        truth.append((float(t), truth_all.ids[inside], uv[inside]))
        airborne.append(len(truth_all.ids))
        frames += 1
    tracks = tracker.finish()
    score = score_tracks(tracks, truth)
    fits = fit_tracks(obs.camera, tracks, scene.gravity, min_points=15)
    sel = launch_tracks(fits)
    v_true = np.linalg.norm(obs.initial.velocity, axis=1)
    v_fit = fits["launch_speed"][sel]
    collided = obs.trajectories.n_collisions > 0
    return {
        "scene": name, "bombs": len(v_true), "frames": frames, "collisions": bool(scene.collisions.enabled),
        "airborne_mean": float(np.mean(airborne)), "airborne_max": int(np.max(airborne)),
        "render_fps": frames / t_render, "detect_fps": frames / t_detect, "track_fps": frames / t_track,
        "tracking": score,
        "fitted_tracks": int(len(fits["track_id"])), "launch_tracks": int(sel.sum()),
        "true_speed_mean": float(v_true.mean()), "true_speed_std": float(v_true.std()),
        "track_speed_mean": float(v_fit.mean()) if len(v_fit) else float("nan"),
        "track_speed_std": float(v_fit.std()) if len(v_fit) else float("nan"),
        "track_speed_ks": float(ks_2samp(v_fit, v_true).statistic) if len(v_fit) else float("nan"),
        "deposit_speed_mean": speed_from_deposits(scene, obs.deposits["distance"]),
        "fraction_collided": float(collided.mean()),
        "fraction_abrupt_tracks": float(fits["abrupt"].mean()) if len(fits["abrupt"]) else 0.0,
        "true_max_height_mean": float(np.mean(obs.initial.velocity[:, 2] ** 2 / (2 * scene.gravity))),
        "track_max_height_mean": float(np.mean(fits["max_height"][sel])) if sel.any() else float("nan"),
    }


def render_speed(scene, t0: float | None = 8.0, t1: float | None = 9.0, repeat: int = 5, every: int = 1) -> dict:
    """Frames/s of ``render`` (16UC1 with noise) on the busiest second of the Table 2 scene (or
    [t0, t1], None: the whole eruption): every ``every``-th frame rendered ``repeat`` times; the
    median per-frame time (CPU time of the thread, less disturbed by other jobs than wall time),
    beside the previous renderer's (tests/thermal_reference.py) on the same frames, interleaved, and
    whether the bytes are the same."""
    from thermal_reference import reference_render

    obs = SimulatedObservation(scene)
    truths = [obs.truth(float(t)) for t in obs.frame_times(t0, t1)[::every]]
    rng, rng_ref = np.random.default_rng(0), np.random.default_rng(0)
    args = [(tr.position, obs.initial.diameter[tr.ids], tr.temperature) for tr in truths]
    obs.renderer.render(*args[0], np.random.default_rng(1))  # warm up (numba cache)
    reference_render(obs.renderer, *args[0], np.random.default_rng(1))
    times, times_ref, same = [], [], True
    for a in args:
        for _ in range(repeat):
            start = time.thread_time()
            image = obs.renderer.render(*a, rng)
            middle = time.thread_time()
            reference = reference_render(obs.renderer, *a, rng_ref)
            times_ref.append(time.thread_time() - middle)
            times.append(middle - start)
            same = same and image.tobytes() == reference.tobytes()
    n = [len(tr.ids) for tr in truths]
    # the same frames rendered as the stream and SimulatedObservation.frames render them: on a thread per CPU
    threads = render_threads()
    jobs = [(k, obs.renderer.render_job(tr.position, obs.initial.diameter[tr.ids], tr.temperature, rng))
            for k in range(repeat) for tr in truths]
    a = time.perf_counter()
    for _ in render_in_order(jobs, threads):
        pass
    parallel_fps = len(jobs) / (time.perf_counter() - a)
    ms, ms_ref = 1e3 * float(np.median(times)), 1e3 * float(np.median(times_ref))
    return {"frames": len(truths), "airborne_mean": float(np.mean(n)), "airborne_max": int(np.max(n)),
            "ms_per_frame_median": ms, "fps": 1e3 / ms, "previous_renderer_ms_per_frame_median": ms_ref,
            "speedup_over_previous": ms_ref / ms, "same_bytes_as_previous": same,
            "threads": threads, "fps_on_threads": parallel_fps, "resolution": [obs.camera.width, obs.camera.height]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--speed-only", action="store_true", help="only the render speed on Table 2 states")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    args = ap.parse_args(argv)
    base = load_scene(THERMAL)
    speed = render_speed(base)
    print("render speed:", json.dumps(speed), flush=True)
    whole = render_speed(base, None, None, repeat=3, every=10)
    print("render speed, every 10th frame of the eruption:", json.dumps(whole), flush=True)
    if args.speed_only:
        return 0
    cases = [("sparse (collisions off)", apply_overrides(base, SPARSE + ["collisions.enabled=false"]))]
    if not args.quick:
        cases += [("Table 2 (collisions off)", apply_overrides(base, ["collisions.enabled=false"])),
                  ("Table 2 (collisions on)", base)]
    rows = []
    for name, scene in cases:
        print(f"{name} ...", flush=True)
        rows.append(run(name, scene))
        print(json.dumps(rows[-1], indent=1), flush=True)
    meta = {"machine": f"{platform.processor() or platform.machine()}, Python {platform.python_version()}",
            "command": "benchmarks/render.py" + (" --quick" if args.quick else "")}
    args.out.mkdir(parents=True, exist_ok=True)
    name = "render_quick" if args.quick else "render"
    (args.out / f"{name}.json").write_text(json.dumps({"meta": meta, "render_speed": speed,
                                                       "render_speed_whole_eruption": whole, "rows": rows},
                                                      indent=1))
    lines = ["| scene | bombs | airborne mean/max | render fps | detect fps | track fps | precision | recall "
             "| tracks/bomb | launch speed true / tracks / deposits (m/s) | KS tracks | abrupt tracks | collided |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        s = r["tracking"]
        lines.append(f"| {r['scene']} | {r['bombs']} | {r['airborne_mean']:.0f} / {r['airborne_max']} | "
                     f"{r['render_fps']:.0f} | {r['detect_fps']:.0f} | {r['track_fps']:.0f} | {s['precision']:.3f} | "
                     f"{s['recall']:.3f} | {s['tracks_per_bomb']:.2f} | {r['true_speed_mean']:.1f} / "
                     f"{r['track_speed_mean']:.1f} / {r['deposit_speed_mean']:.1f} | {r['track_speed_ks']:.3f} | "
                     f"{r['fraction_abrupt_tracks']:.3f} | {r['fraction_collided']:.3f} |")
    head = (f"Measured by `{meta['command']}` on {meta['machine']}.\n\nRender speed, 640x480 16UC1 with noise, "
            f"Table 2 states at 8-9 s ({speed['airborne_mean']:.0f} airborne on average, {speed['airborne_max']} "
            f"at most): {speed['fps']:.0f} frames/s ({speed['ms_per_frame_median']:.2f} ms of CPU per frame, median; "
            f"the previous renderer {speed['previous_renderer_ms_per_frame_median']:.2f} ms, the same bytes: "
            f"{speed['same_bytes_as_previous']}); "
            f"{speed['fps_on_threads']:.0f} frames/s on {speed['threads']} threads (render_in_order, as the stream "
            f"renders). Every 10th frame of the eruption ({whole['airborne_mean']:.0f} airborne on average): "
            f"{whole['ms_per_frame_median']:.2f} ms of CPU per frame, the previous renderer "
            f"{whole['previous_renderer_ms_per_frame_median']:.2f} ms, the same bytes: "
            f"{whole['same_bytes_as_previous']}.\n\n")
    (args.out / f"{name}.md").write_text(head + "\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
