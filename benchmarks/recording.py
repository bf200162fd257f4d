"""Recording throughput and sizes on one scene (default Table 2), side by side in one invocation:

- offline: `simulate --mcap` (the node's messages serialised straight to MCAP), per compression;
- recorder: the `eruption` node at full speed (real_time_factor 0) with `record` beside it over DDS;
- Rerun: our MCAP -> .rrd conversion, and Rerun's own `rerun mcap convert` of the same file.

    .venv/bin/python benchmarks/recording.py [--scene config/stromboli_table2.yaml] [--repeat 3]

Writes benchmarks/results/recording.json (medians, 2-core machine: compare ratios, not absolutes).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)

from ballistic_sim.physics.scene import load_scene  # noqa: E402
from ballistic_sim.recording.offline import record_offline  # noqa: E402
from ballistic_sim.recording.reader import Recording  # noqa: E402
from ballistic_sim.recording.rerun_export import export_rrd  # noqa: E402
from ballistic_sim.ros.stream import StreamConfig  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
LIB = Path(sys.prefix) / "lib" / "ballistic_sim"


def offline(scene, path, compression):
    config = StreamConfig(scene=scene, seed=scene.seed)
    r = record_offline(config, path, compression)
    return {"wall_s": r.wall_time_s, "messages": r.stats.messages, "payload_mb": r.stats.bytes / 1e6,
            "file_mb": path.stat().st_size / 1e6}


def through_recorder(scene_path, path):
    start = time.perf_counter()
    rec = subprocess.Popen([str(LIB / "record"), "-o", str(path), "--stop-when-finished"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    node = subprocess.Popen([str(LIB / "eruption"), "--ros-args", "-p", f"scene:={scene_path}",
                             "-p", "real_time_factor:=0.0", "-p", "wait_for_subscribers:=1"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    node.wait(timeout=600)
    rec.wait(timeout=120)
    wall = time.perf_counter() - start
    with Recording(path) as r:
        n = r.message_count
    return {"wall_s": wall, "messages": n, "file_mb": path.stat().st_size / 1e6}


def rrd(mcap, out):
    start = time.perf_counter()
    export_rrd(mcap, out)
    ours = time.perf_counter() - start
    start = time.perf_counter()
    subprocess.run([str(Path(sys.prefix) / "bin" / "rerun"), "mcap", "convert", str(mcap), "-o", str(out) + ".native"],
                   check=True, capture_output=True)
    native = time.perf_counter() - start
    return {"ours_s": ours, "ours_mb": out.stat().st_size / 1e6, "rerun_mcap_convert_s": native,
            "rerun_mcap_convert_mb": Path(str(out) + ".native").stat().st_size / 1e6}


def median_of(runs):
    return {k: statistics.median(r[k] for r in runs) for k in runs[0]}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--scene", default=str(ROOT / "config" / "stromboli_table2.yaml"))
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "recording.json"))
    args = p.parse_args()
    scene = load_scene(args.scene)
    tmp = Path(tempfile.mkdtemp())
    results = {"scene": scene.name, "repeat": args.repeat, "offline": {}, "recorder": None, "rerun": None}
    for compression in ("zstd", "lz4", "none"):
        runs = [offline(scene, tmp / f"off_{compression}.mcap", compression) for _ in range(args.repeat)]
        results["offline"][compression] = median_of(runs)
    results["recorder"] = median_of([through_recorder(args.scene, tmp / f"rec{k}.mcap") for k in range(args.repeat)])
    results["rerun"] = median_of([rrd(tmp / "off_zstd.mcap", tmp / f"t{k}.rrd") for k in range(args.repeat)])
    for name, r in results["offline"].items():
        r["messages_per_s"] = r["messages"] / r["wall_s"]
        r["payload_mb_per_s"] = r["payload_mb"] / r["wall_s"]
    rec = results["recorder"]
    rec["messages_per_s"] = rec["messages"] / rec["wall_s"]
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(results, indent=2) + "\n")
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
