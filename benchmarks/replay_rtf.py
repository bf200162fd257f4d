"""Highest real-time factor `ballistic-sim replay` sustains on a recording, with every topic subscribed.

For an eruption whose physics is slower than real time (the dense 2e5-bomb plume, issue 18) a ROS user
can still have it in real time: record it offline once (`simulate --mcap`), then replay the file. This
measures whether the replay keeps up: it makes the recording of a scene (or takes ``--mcap FILE``),
runs `ballistic-sim replay FILE --rate R --wait-for-subscribers 1` as its own process, with a raw
subscriber (reliable, keep-all, as `record` subscribes) on every topic the file holds, and reports:
how long after the start the first message arrived (the file's checks come first: a damaged file is
refused before anything goes out), the sim time the file spans over the wall time from the first message
to the last (at a ``--rate`` far above what it can do, the most it sustains), whether every recorded
message arrived, and the replay process's CPU and peak RSS.

    .venv/bin/python benchmarks/replay_rtf.py [--scene config/stromboli_table2.yaml] [--set KEY=VALUE ...]
        [--events each|batched] [--rate 1e6] [--repeat 3] [--mcap FILE] [--json FILE]

`--set bursts.particles_per_burst.mean=2000 --events batched` is the dense 2e5-bomb plume.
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

import rclpy  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.experimental import EventsExecutor  # noqa: E402
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402

from child_process import spin_while_running  # noqa: E402
from ballistic_sim.recording.reader import open_recording  # noqa: E402
from ballistic_sim.ros import topics  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DEADLINE_S = 3600.0


def make_recording(scene_path: str, overrides: list[str], events: str, target: Path) -> dict:
    """The scene's eruption recorded offline to ``target`` (what `simulate --mcap` writes)."""
    from ballistic_sim.physics.scene import load_scene
    from ballistic_sim.recording.offline import record_offline
    from ballistic_sim.ros.stream import StreamConfig

    scene = load_scene(scene_path, overrides)
    r = record_offline(StreamConfig(scene=scene, seed=scene.seed, events=events), target)
    return {"record_wall_s": r.wall_time_s, "messages": r.stats.messages, "payload_mb": r.stats.bytes / 1e6,
            "file_mb": target.stat().st_size / 1e6}


def run_once(path: Path, rate: float) -> dict:
    recording = open_recording(path)
    expected = {name: info.count for name, info in recording.topics.items()}
    span_s = (recording.end_ns - recording.start_ns) / 1e9
    types = {name: topics.message_class(info.type_name) for name, info in recording.topics.items()}
    recording.close()
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node("replay_bench", context=context)
    counts = dict.fromkeys(expected, 0)
    seen = {"first": None, "last": None}  # wall times of the first and of the latest message
    qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
    for name, cls in types.items():
        def on_message(data, name=name):
            seen["last"] = time.monotonic()
            if seen["first"] is None:
                seen["first"] = seen["last"]
            counts[name] += 1
        node.create_subscription(cls, name, on_message, qos, raw=True)
    executor = EventsExecutor(context=context)
    executor.add_node(node)
    start = time.monotonic()
    log = tempfile.TemporaryFile("w+")
    proc = subprocess.Popen([str(Path(sys.executable).with_name("ballistic-sim")), "replay", str(path),
                             "--rate", repr(rate), "--wait-for-subscribers", "1"],
                            stdout=log, stderr=subprocess.STDOUT, cwd=ROOT)
    exited = spin_while_running(executor, proc, lambda: counts == expected, start + DEADLINE_S, grace=5.0)
    status, usage = exited or os.wait4(proc.pid, 0)[1:]
    node.destroy_node()
    rclpy.shutdown(context=context)
    if os.waitstatus_to_exitcode(status) != 0:
        log.seek(0)
        raise RuntimeError(f"replay failed: {log.read()[-500:]}")
    first = seen["first"]
    wall = seen["last"] - first if first is not None else None
    return {"first_message_s": first - start if first is not None else None, "streaming_wall_s": wall,
            "sim_span_s": span_s, "real_time_factor": span_s / wall if wall else None,
            "complete": counts == expected, "lost": {n: expected[n] - counts[n] for n in expected if counts[n] != expected[n]},
            "replay_cpu_s": usage.ru_utime + usage.ru_stime, "replay_peak_rss_mb": usage.ru_maxrss / 1024,
            "messages": sum(expected.values())}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scene", default=str(ROOT / "config" / "stromboli_table2.yaml"))
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="scene override")
    p.add_argument("--events", choices=("each", "batched"), default="each", help="the recording's events mode")
    p.add_argument("--mcap", type=Path, help="replay this recording instead of making one")
    p.add_argument("--rate", type=float, default=1e6, help="replay's --rate (default: far above what it can do)")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--json", type=Path, help="also write the results here")
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        results = {"scene": args.scene, "set": args.set, "events": args.events, "rate": args.rate,
                   "load_average_at_start": os.getloadavg()}
        path = args.mcap
        if path is None:
            path = Path(tmp) / "eruption.mcap"
            results["recording"] = make_recording(args.scene, args.set, args.events, path)
            print(f"recorded {results['recording']}", flush=True)
        runs = [run_once(path, args.rate) for _ in range(args.repeat)]
        results["runs"] = runs
        rtfs = [r["real_time_factor"] for r in runs if r["real_time_factor"]]
        results["median_real_time_factor"] = statistics.median(rtfs) if rtfs else None
        for r in runs:
            print(f"  first message {r['first_message_s']:.1f} s, {r['sim_span_s']:.1f} s of sim in "
                  f"{r['streaming_wall_s']:.2f} s: {r['real_time_factor']:.2f}x real time, "
                  f"{'every message arrived' if r['complete'] else f'lost {r['lost']}'}; replay CPU "
                  f"{r['replay_cpu_s']:.1f} s, peak RSS {r['replay_peak_rss_mb']:.0f} MB", flush=True)
        print(f"median real-time factor {results['median_real_time_factor']:.2f} ({len(runs)} runs, "
              f"{runs[0]['messages']} messages)")
        if args.json:
            args.json.write_text(json.dumps(results, indent=2, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
