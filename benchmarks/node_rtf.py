"""Highest real-time factor the `eruption` node sustains on a scene (default Table 2).

Runs the node as fast as it can (real_time_factor 0) and reads the achieved factor from its final
/eruption/status, once with a subscriber on every topic and once with only the status subscribed.
Both runs happen in this one invocation, so their ratio is meaningful on a noisy machine.

    .venv/bin/python benchmarks/node_rtf.py [--scene config/stromboli_table2.yaml] [--repeat 3]
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

import rclpy  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import PointCloud2  # noqa: E402
from visualization_msgs.msg import MarkerArray  # noqa: E402

from ballistic_sim_msgs.msg import Burst, Collision, Deposit, EruptionStatus  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
TOPICS = [(Burst, "/eruption/bursts"), (Collision, "/eruption/collisions"), (Deposit, "/eruption/deposits"),
          (Clock, "/clock"), (PointCloud2, "/eruption/particles"), (MarkerArray, "/eruption/markers")]


def run_once(scene: str, subscribe_all: bool) -> dict:
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node("rtf_bench", context=context)
    counts = {}
    if subscribe_all:
        qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
        for kind, topic in TOPICS:
            counts[topic] = 0
            node.create_subscription(kind, topic, lambda _m, t=topic: counts.__setitem__(t, counts[t] + 1), qos)
    final = []
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(EruptionStatus, "/eruption/status", lambda m: m.finished and final.append(m), latched)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    args = ["-p", f"scene:={scene}", "-p", "real_time_factor:=0.0"]
    if subscribe_all:
        args += ["-p", "wait_for_subscribers:=1"]
    proc = subprocess.Popen([sys.executable, "-m", "ballistic_sim.ros.eruption_node", "--ros-args", *args],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 600
    while not final and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    # topics are independent streams: the final status can overtake the last events, so keep reading
    # until every event it counts has arrived (the node waits for acknowledgements before exiting)
    wanted = lambda: final[-1].deposited <= counts.get("/eruption/deposits", 0)  # noqa: E731
    while subscribe_all and not wanted() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    proc.wait(timeout=60)
    node.destroy_node()
    rclpy.shutdown(context=context)
    if not final:
        raise RuntimeError("the node did not finish")
    status = final[-1]
    return {"real_time_factor": status.real_time_factor, "sim_time_s": status.sim_time,
            "events": status.events, "messages_received": counts}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default=str(ROOT / "config" / "stromboli_table2.yaml"))
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--json", type=Path, help="also write the results here")
    args = parser.parse_args()
    results = {}
    for label, subscribe in (("all topics subscribed", True), ("no data subscribers", False)):
        runs = [run_once(args.scene, subscribe) for _ in range(args.repeat)]
        rtfs = [r["real_time_factor"] for r in runs]
        results[label] = {"median_real_time_factor": statistics.median(rtfs), "runs": runs}
        print(f"{label:>24}: median real-time factor {statistics.median(rtfs):6.1f}  "
              f"(runs: {', '.join(f'{x:.1f}' for x in rtfs)})")
    if args.json:
        args.json.write_text(json.dumps(results, indent=2, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
