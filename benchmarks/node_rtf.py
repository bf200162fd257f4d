"""Highest real-time factor the `eruption` node sustains on a scene (default Table 2).

Runs the node as fast as it can (real_time_factor 0) and reads the achieved factor from its final
/eruption/status (or, when the node streamed and exited before that subscription matched, as Table 2
with nobody else subscribed does in under a second, from its final log line: sim time over streaming
wall time, the same quotient), once with a subscriber on every topic it publishes and once with only the status
subscribed. Both happen in this one invocation, so their ratio is meaningful on a noisy machine;
`--baseline DIR` also runs the node from another source tree (a checkout of an older revision)
in the same invocation, interleaved run by run, for before/after ratios.

The subscribers take the messages serialised (as `record` and any C++ node do; decoding 1e5-point
MarkerArrays into rclpy objects would measure rclpy, not the node) and count them; with every topic
subscribed the node runs with wait_for_subscribers:=1 and the run checks that every event the final
status counts arrived. Peak RSS of the node process comes from its rusage; the CPU it spent streaming
(all its threads, from the first item to the last) from its final log line: sim seconds per CPU second
is what it would sustain with a core of its own, a number a loaded machine disturbs far less.

    .venv/bin/python benchmarks/node_rtf.py [--scene config/stromboli_table2.yaml] [--set KEY=VALUE ...]
        [--repeat 3] [--baseline DIR] [--events each --events batched] [--json FILE]

`--set bursts.particles_per_burst.mean=200` gives the 2e4-bomb scene, `=2000` the 2e5-bomb one.
"""
from __future__ import annotations

import argparse
import json
import os
import re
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
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402

from child_process import spin_while_running  # noqa: E402
from ballistic_sim.physics.scene import dump_scene, load_scene  # noqa: E402
from ballistic_sim.ros import topics, wire  # noqa: E402
from ballistic_sim_msgs.msg import EruptionStatus  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DATA = [t for t in topics.ERUPTION_TOPICS if t not in (topics.SCENE, topics.STATUS)]
DEADLINE_S = 1800.0


def run_once(scene_path: str, subscribe_all: bool, tree: Path | None = None, events: str = "each",
             segment_events: int | None = None) -> dict:
    """One run of the node (from ``tree``'s sources if given, else this package's), with ``events``
    (the node's parameter; "each" is what a tree from before the parameter does) and ``segment_events``
    (None: the node's default)."""
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node("rtf_bench", context=context)
    counts, nbytes, first = {}, {}, []
    in_batches = {topics.COLLISIONS.name: 0, topics.DEPOSITS.name: 0}  # events received inside batches
    if subscribe_all:
        qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
        for t in DATA:
            counts[t.name] = nbytes[t.name] = 0

            def on_message(data, name=t.name):
                if not first:
                    first.append(time.monotonic())
                counts[name] += 1
                nbytes[name] += len(data)
                if name in topics.BATCHES:
                    in_batches[topics.BATCHES[name].name] += wire.batch_length(data)
            node.create_subscription(t.type, t.name, on_message, qos, raw=True)
    final = []
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(EruptionStatus, topics.STATUS.name, lambda m: m.finished and final.append(m), latched)
    executor = EventsExecutor(context=context)  # dispatches in C++: far cheaper per message
    executor.add_node(node)
    args = ["-p", f"scene:={scene_path}", "-p", "real_time_factor:=0.0"]
    if events != "each":
        args += ["-p", f"events:={events}"]
    if segment_events is not None:
        args += ["-p", f"segment_events:={segment_events}"]
    if subscribe_all:
        args += ["-p", "wait_for_subscribers:=1"]
    start = time.monotonic()
    tree = tree or ROOT  # `python -m` puts the working directory first on sys.path
    log = tempfile.TemporaryFile("w+")
    proc = subprocess.Popen([sys.executable, "-m", "ballistic_sim.ros.eruption_node", "--ros-args", *args],
                            stdout=log, stderr=subprocess.STDOUT, cwd=tree, env=dict(os.environ, PYTHONPATH=str(tree)))
    deadline = start + DEADLINE_S
    exited = spin_while_running(executor, proc, lambda: bool(final), deadline, grace=2.0)
    # topics are independent streams: the final status can overtake the last events, so keep reading
    # until every event it counts has arrived (the node waits for acknowledgements before exiting)
    wanted = {topics.BURSTS.name: "bursts_done", topics.COLLISIONS.name: "collisions",
              topics.DEPOSITS.name: "deposited"}
    got = lambda n: counts[n] + in_batches.get(n, 0)  # noqa: E731
    complete = lambda: all(got(n) >= getattr(final[-1], f) for n, f in wanted.items())  # noqa: E731
    while subscribe_all and final and not complete() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    status, usage = exited or os.wait4(proc.pid, 0)[1:]
    node.destroy_node()
    rclpy.shutdown(context=context)
    log.seek(0)
    text = log.read()
    streamed = re.search(r"streamed in ([\d.]+) s \(([\d.]+) s CPU\)", text)  # this tree's node says
    cpu = float(streamed.group(2)) if streamed else None
    if final:
        s = final[-1]
        rtf, sim, n_events, particles, collisions = (s.real_time_factor, s.sim_time, s.events, s.particles_total,
                                                   s.collisions)
    else:  # the node streamed and exited before the status subscription matched: its final log line says it
        done = re.search(r"eruption done: (\d+) bursts, (\d+) collisions, (\d+) deposits, sim time ([\d.]+) s, "
                         r"streamed in ([\d.]+) s", text)
        if done is None:
            raise RuntimeError(f"the node did not finish (exit status {status}): {text[-500:]}")
        _, collisions, particles, sim, wall = (float(x) for x in done.groups())
        rtf, n_events = sim / wall, None
        print(f"  (no final status received: real-time factor from the node's log line, {sim:g} s in {wall:g} s)")
    return {"real_time_factor": rtf, "sim_time_s": sim, "events": n_events, "status_received": bool(final),
            "streaming_cpu_s": cpu, "sim_s_per_streaming_cpu_s": sim / cpu if cpu else None,
            "particles": int(particles), "collisions": int(collisions), "process_wall_s": time.monotonic() - start,
            "node_peak_rss_mb": usage.ru_maxrss / 1024, "node_cpu_s": usage.ru_utime + usage.ru_stime,
            "first_message_s": first[0] - start if first else None,
            "messages_received": counts,
            "mb_received": round(sum(nbytes.values()) / 1e6, 1),
            "events_complete": complete() if subscribe_all and final else None}


def first_message(run: dict) -> str:
    t = run["first_message_s"]
    return "" if t is None else f", first message {t:.1f} s after the node's start"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default=str(ROOT / "config" / "stromboli_table2.yaml"))
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="scene override")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--baseline", type=Path, metavar="DIR",
                        help="also run the node from this source tree (e.g. `git worktree add DIR main`), interleaved")
    parser.add_argument("--json", type=Path, help="also write the results here")
    parser.add_argument("--events", action="append", choices=("each", "batched"),
                        help="the node's events parameter for this tree (repeat to compare both; default each)")
    parser.add_argument("--segment-events", action="append", type=int, metavar="N",
                        help="the node's segment_events parameter for this tree (repeat to compare; default: the "
                             "node's own; 0: the whole run before the first message)")
    parser.add_argument("--only", choices=("all", "none"), help="only the runs with every topic subscribed (all) "
                        "or with no data subscriber (none)")
    args = parser.parse_args()
    scene = load_scene(args.scene, args.set)
    scene_path = Path(tempfile.mkdtemp()) / "scene.yaml"
    dump_scene(scene, scene_path)
    modes = args.events or ["each"]
    segments = args.segment_events or [None]
    trees = {f"this tree{'' if modes == ['each'] else f', events {m}'}"
             f"{'' if n is None else f', segment_events {n}'}": (None, m, n) for m in modes for n in segments}
    trees |= {f"baseline {args.baseline}": (args.baseline.resolve(), "each", None)} if args.baseline else {}
    results = {"scene": args.scene, "set": args.set, "load_average_at_start": os.getloadavg()}
    kinds = (("all topics subscribed", True), ("no data subscribers", False))
    for label, subscribe in kinds if args.only is None else kinds[args.only == "none":][:1]:
        runs = {name: [] for name in trees}
        for _ in range(args.repeat):
            for name, (tree, events, n) in trees.items():
                runs[name].append(run_once(str(scene_path), subscribe, tree, events, n))
        for name, rs in runs.items():
            rtfs = [r["real_time_factor"] for r in rs]
            per_cpu = [r["sim_s_per_streaming_cpu_s"] for r in rs if r["sim_s_per_streaming_cpu_s"]]
            cpu = statistics.median(per_cpu) if per_cpu else None
            results[f"{label}, {name}"] = {"median_real_time_factor": statistics.median(rtfs),
                                           "median_sim_s_per_streaming_cpu_s": cpu, "runs": rs}
            print(f"{label + ', ' + name:>40}: median real-time factor {statistics.median(rtfs):7.2f}  "
                  f"(runs: {', '.join(f'{x:.2f}' for x in rtfs)}; sim s per streaming CPU s "
                  f"{f'{cpu:.1f}' if cpu else 'n/a'}; {rs[0]['particles']} bombs, {rs[0]['sim_time_s']:.1f} s of sim, "
                  f"node peak RSS {rs[0]['node_peak_rss_mb']:.0f} MB{first_message(rs[0])})", flush=True)
    if args.json:
        args.json.write_text(json.dumps(results, indent=2, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
