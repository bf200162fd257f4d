"""Write the small synthetic observation set in recordings/synthetic_observation/ (SYNTHETIC data).

    .venv/bin/python scripts/make_synthetic_observation.py [--out DIR]

A scene whose parameters are not the defaults (below) is simulated with collisions, rendered by our
own camera model (the FLIR-like camera of config/stromboli_thermal.yaml, cropped to a 320 x 240
region of interest over the lower jet, so the calibration's principal point moves with the crop),
with NETD noise, as 16-bit PNG frames (counts = T / 0.04 K). The frames are run through our detector
and tracker to give tracks.csv; truth.csv has the true pixel position of every bomb in every frame.
Deterministic: the same command writes the same files.
"""
from __future__ import annotations

import argparse
import csv
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
from PIL import Image

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ballistic_sim.observation.camera_info import dump_camera_info  # noqa: E402
from ballistic_sim.observation.detect import detect  # noqa: E402
from ballistic_sim.observation.frames import SimulatedObservation  # noqa: E402
from ballistic_sim.observation.track import TRACK_COLUMNS, Tracker  # noqa: E402
from ballistic_sim.physics.scene import apply_overrides, dump_scene, load_scene  # noqa: E402

OVERRIDES = [
    "name=synthetic-observation", "seed=2024",
    "bursts.interval.mean=0.25", "bursts.last_burst_time=2.0", "bursts.particles_per_burst.mean=12",
    "particles.speed.mean=32", "particles.speed.sigma=7", "particles.diameter.mean=0.7",
    "particles.diameter.sigma=0.25", "particles.inclination_sigma_deg=8", "vent.offset_sigma=6",
    "collisions.restitution=0.8", "camera.sensor.netd=0.08", "camera.background_temperature=285",
]
ROI = (160, 240, 320, 240)  # column, row of the top-left pixel; width, height
T_START, T_END = 1.0, 3.0  # s of eruption in the clip (60 frames at 30 Hz)


def roi_info(info, roi):
    c0, r0, w, h = roi
    K = list(info.K)
    K[2] -= c0
    K[5] -= r0
    P = list(info.P)
    P[2] -= c0
    P[6] -= r0
    return replace(info, width=w, height=h, camera_name=f"{info.camera_name}_roi", K=tuple(K), P=tuple(P))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "recordings" / "synthetic_observation")
    args = ap.parse_args(argv)
    scene = apply_overrides(load_scene(ROOT / "config" / "stromboli_thermal.yaml"), OVERRIDES)
    scene = replace(scene, camera=replace(scene.camera, camera_info=roi_info(scene.camera.camera_info, ROI)))
    out = args.out
    (out / "frames").mkdir(parents=True, exist_ok=True)
    for old in (out / "frames").glob("*.png"):
        old.unlink()
    obs = SimulatedObservation(scene)
    cam = scene.camera
    tracker = Tracker()
    stamps, truth_rows = [], []
    for frame in obs.frames(T_START, T_END):
        k = len(stamps)
        name = f"frames/frame_{k:04d}.png"
        image = Image.fromarray(np.ascontiguousarray(frame.image))  # uint16 -> mode "I;16"
        assert image.mode == "I;16", image.mode
        image.save(out / name, optimize=True)
        stamps.append((k, f"{frame.t:.6f}", name))
        T = obs.renderer.to_temperature(frame.image)
        tracker.step(frame.t, detect(T, cam.background_temperature))
        tr = frame.truth
        for i, (u, v), r, temp in zip(tr.ids, tr.uv, tr.radius, tr.temperature):
            truth_rows.append((int(i), f"{frame.t:.6f}", f"{u:.3f}", f"{v:.3f}", f"{temp:.2f}", f"{2 * r:.3f}"))
    tracks = tracker.finish()
    with open(out / "timestamps.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["frame", "t", "file"])
        w.writerows(stamps)
    with open(out / "tracks.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(TRACK_COLUMNS)
        for row in zip(*(tracks[c] for c in TRACK_COLUMNS)):
            w.writerow([int(row[0]), f"{row[1]:.6f}", f"{row[2]:.3f}", f"{row[3]:.3f}", f"{row[4]:.2f}", f"{row[5]:.3f}"])
    with open(out / "truth.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["bomb_id", "t", "u", "v", "temperature", "apparent_diameter"])
        w.writerows(truth_rows)
    dump_camera_info(cam.camera_info, out / "camera_info.yaml")
    dump_scene(scene, out / "scene.yaml")
    n_tracks = len(np.unique(tracks["track_id"]))
    s = scene
    (out / "README.md").write_text(f"""# SYNTHETIC thermal observation (not real data)

Made by `scripts/make_synthetic_observation.py` with our own camera model (`ballistic_sim.observation`),
from a simulated eruption, to exercise `import-observation`, `track` and `compare` without real data.
Nothing here was observed at a volcano.

- Scene (non-default parameters; full resolved scene in `scene.yaml`): seed {s.seed}; bursts every
  {s.bursts.interval.mean} s until {s.bursts.last_burst_time} s, {s.bursts.particles_per_burst.mean:g} bombs each;
  speed N({s.particles.speed.mean:g}, {s.particles.speed.sigma:g}) m/s; diameter N({s.particles.diameter.mean:g},
  {s.particles.diameter.sigma:g}) m; inclination sigma {s.particles.inclination_sigma_deg:g} deg; vent offset sigma
  {s.vent.offset_sigma:g} m; collisions on, C_R = {s.collisions.restitution:g}.
- Camera: the FLIR-like camera of `config/stromboli_thermal.yaml` ({cam.position} m from the vent, looking at
  {cam.look_at}), cropped to a {ROI[2]} x {ROI[3]} region of interest at column {ROI[0]}, row {ROI[1]}
  (`camera_info.yaml` is the cropped calibration), {cam.frame_rate:g} Hz.
- Sensor: LWIR 7.5-14 um in-band radiance mixing, NETD {cam.sensor.netd:g} K, background {cam.background_temperature:g} K,
  bombs {cam.bomb_temperature.initial:g} K at ejection cooling with time constant {cam.bomb_temperature.time_constant:g} s x D / 1 m,
  emissivity {cam.bomb_temperature.emissivity:g}.
- `frames/frame_NNNN.png`: {len(stamps)} frames, 16-bit greyscale PNG, counts = T / {cam.sensor.kelvin_per_count:g} K (offset 0 K),
  t = {T_START:g}-{T_END:g} s of the eruption.
- `timestamps.csv`: frame, t (s of sim time), file.
- `tracks.csv`: our tracker's output on these frames ({n_tracks} tracks): track_id, t, u, v (px), temperature
  (peak brightness temperature, K), apparent_diameter (px).
- `truth.csv`: the true disc centre of every bomb in the image in every frame: bomb_id, t, u, v, temperature, apparent_diameter.
""")
    total = sum(p.stat().st_size for p in out.rglob("*") if p.is_file())
    print(f"{out}: {len(stamps)} frames, {n_tracks} tracks, {total / 1e6:.2f} MB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
