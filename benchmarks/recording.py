"""Recording throughput and sizes on one scene (default Table 2), side by side in one invocation:

- offline: `simulate --mcap` (the node's messages written straight to MCAP), per compression: wall
  time, the CPU time of all the process's threads (what a loaded machine disturbs least) and of its main
  thread (the stream's: the critical path where a core is free for the compression), and with
  `--baseline` whether both trees wrote the same messages (topic, log time, payload bytes) and the
  same file, byte for byte;
- recorder: the `eruption` node at full speed (real_time_factor 0, wait_for_subscribers 1) with
  `record --stop-when-finished` beside it over DDS; the recording is compared with the offline file
  message for message (payload bytes, per topic: "lost" counts what the offline file has and it lacks);
- Rerun: our MCAP -> .rrd conversion, and Rerun's own `rerun mcap convert` of the same file (--rerun).

Every run happens in a fresh process started from a source tree: this one, and with `--baseline DIR`
another checkout (an older revision), interleaved run by run, so that before/after ratios come from
one invocation on a noisy machine. Offline runs warm the numba cache on a tiny scene first.

    .venv/bin/python benchmarks/recording.py [--scene config/stromboli_table2.yaml] [--set KEY=VALUE ...]
        [--repeat 3] [--baseline DIR] [--compressions zstd,lz4,none] [--no-recorder] [--rerun] [--out FILE]
        [--events each|batched]

Writes benchmarks/results/recording.json by default (medians; 2-core machine: compare ratios).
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
from collections import Counter
from pathlib import Path

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)

ROOT = Path(__file__).resolve().parents[1]

OFFLINE = """
import json, sys, time
from ballistic_sim.physics.scene import load_scene, apply_overrides
from ballistic_sim.recording.offline import record_offline
from ballistic_sim.ros.stream import StreamConfig
scene_path, out, compression, events = sys.argv[1:5]
scene = load_scene(scene_path)
warm = apply_overrides(scene, ["bursts.last_burst_time=0.2"])
record_offline(StreamConfig(scene=warm, seed=warm.seed), out, compression)  # numba cache, imports
cpu, main = time.process_time(), time.thread_time()
r = record_offline(StreamConfig(scene=scene, seed=scene.seed, **({} if events == "each" else {"events": events})),
                   out, compression)
print(json.dumps({"wall_s": r.wall_time_s, "cpu_s": time.process_time() - cpu,
                  "main_thread_cpu_s": time.thread_time() - main, "messages": r.stats.messages, "payload_mb": r.stats.bytes / 1e6,
                  "sim_s": (r.stats.end_ns - r.stats.start_ns) / 1e9}))
"""


def in_tree(tree: Path, args: list[str], **kw) -> subprocess.Popen:
    """A Python process that imports ballistic_sim from ``tree`` (`-m`/`-c` put the cwd first on sys.path)."""
    return subprocess.Popen([sys.executable, *args], cwd=tree, env=dict(os.environ, PYTHONPATH=str(tree)), **kw)


def offline(tree: Path, scene_path: Path, out: Path, compression: str, events: str = "each") -> dict:
    proc = in_tree(tree, ["-c", OFFLINE, str(scene_path), str(out), compression, events], stdout=subprocess.PIPE,
                   text=True)
    result = json.loads(proc.communicate()[0])
    result["file_mb"] = out.stat().st_size / 1e6
    result["real_time_factor"] = result["sim_s"] / result["wall_s"]
    return result


def offline_file(tmp: Path, tree_name: str, compression: str) -> Path:
    """Where a tree's offline file goes: one name in a folder per tree (the rosbag2 record names the file)."""
    folder = tmp / tree_name.replace(" ", "_")
    folder.mkdir(exist_ok=True)
    return folder / f"offline_{compression}.mcap"


def payloads(path: Path) -> dict[str, Counter]:
    """topic -> multiset of (log time, payload) over the deterministic topics (status is wall-clock)."""
    from ballistic_sim.recording.reader import Recording

    out: dict[str, Counter] = {}
    with Recording(path) as rec:
        for m in rec.messages():
            if m.topic != "/eruption/status":
                out.setdefault(m.topic, Counter())[(m.log_time, bytes(m.data))] += 1
    return out


def final_status(path: Path):
    """The node's last /eruption/status in a recording (its achieved real-time factor, at the end)."""
    from rclpy.serialization import deserialize_message

    from ballistic_sim.recording.reader import Recording
    from ballistic_sim_msgs.msg import EruptionStatus

    with Recording(path) as rec:
        *_, last = rec.messages(["/eruption/status"])
    return deserialize_message(last.data, EruptionStatus)


def compare(got: dict[str, Counter], want: dict[str, Counter]) -> tuple[dict, list]:
    """Messages of ``want`` missing from ``got`` per topic (by log time), and the topics whose payloads
    are not byte for byte those of ``want``."""
    def times(c: Counter) -> Counter:
        return Counter(t for t, _ in c.elements())
    lost = {t: sum((times(want[t]) - times(got.get(t, Counter()))).values()) for t in want}
    return {t: n for t, n in lost.items() if n}, sorted(t for t in want if got.get(t) != want[t])


def through_recorder(tree: Path, scene_path: Path, out: Path, reference: Path, deadline_s: float,
                     events: str = "each") -> dict:
    start = time.perf_counter()
    rec = in_tree(tree, ["-m", "ballistic_sim.ros.record_node", "-o", str(out), "--stop-when-finished"],
                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    node = in_tree(tree, ["-m", "ballistic_sim.ros.eruption_node", "--ros-args", "-p", f"scene:={scene_path}",
                          "-p", "real_time_factor:=0.0", "-p", "wait_for_subscribers:=1",
                          *(["-p", f"events:={events}"] if events != "each" else [])],
                   stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    log = node.communicate(timeout=deadline_s)[0]
    rec.wait(timeout=deadline_s)
    wall = time.perf_counter() - start
    got = payloads(out)
    lost, other_bytes = compare(got, payloads(reference))
    return {"wall_s": wall, "node_real_time_factor": final_status(out).real_time_factor,
            "messages": sum(sum(c.values()) for c in got.values()), "file_mb": out.stat().st_size / 1e6,
            "lost_per_topic": lost, "topics_not_byte_identical": other_bytes,
            "node_said": log.strip().splitlines()[-1:]}


def rrd(mcap: Path, out: Path) -> dict:
    from ballistic_sim.recording.rerun_export import export_rrd

    start = time.perf_counter()
    export_rrd(mcap, out)
    ours = time.perf_counter() - start
    start = time.perf_counter()
    subprocess.run([str(Path(sys.prefix) / "bin" / "rerun"), "mcap", "convert", str(mcap), "-o", str(out) + ".native"],
                   check=True, capture_output=True)
    native = time.perf_counter() - start
    return {"ours_s": ours, "ours_mb": out.stat().st_size / 1e6, "rerun_mcap_convert_s": native,
            "rerun_mcap_convert_mb": Path(str(out) + ".native").stat().st_size / 1e6}


def median_of(runs: list[dict]) -> dict:
    out = {k: statistics.median(r[k] for r in runs) for k in runs[0] if isinstance(runs[0][k], (int, float))}
    out.update({k: runs[-1][k] for k in runs[0] if k not in out})
    out["runs"] = [{k: v for k, v in r.items() if isinstance(v, (int, float))} for r in runs]
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--scene", default=str(ROOT / "config" / "stromboli_table2.yaml"))
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="scene override")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--baseline", type=Path, metavar="DIR", help="also run from this source tree, interleaved")
    p.add_argument("--compressions", default="zstd,lz4,none")
    p.add_argument("--no-recorder", action="store_true", help="offline only")
    p.add_argument("--rerun", action="store_true", help="also time the Rerun conversions")
    p.add_argument("--deadline", type=float, default=3600.0, help="seconds one node + recorder run may take")
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "recording.json"))
    p.add_argument("--events", choices=("each", "batched"), default="each",
                   help="the stream's events setting (batched: this tree only, so not with --baseline)")
    args = p.parse_args()
    if args.events != "each" and args.baseline:
        p.error("--events batched is this tree's alone: leave out --baseline")
    from ballistic_sim.physics.scene import dump_scene, load_scene

    scene = load_scene(args.scene, args.set)
    tmp = Path(tempfile.mkdtemp())
    scene_path = tmp / "scene.yaml"
    dump_scene(scene, scene_path)
    trees = {"this tree": ROOT} | ({"baseline": args.baseline.resolve()} if args.baseline else {})
    results = {"scene": args.scene, "set": args.set, "events": args.events, "bombs": None, "repeat": args.repeat,
               "baseline": str(args.baseline) if args.baseline else None,
               "load_average_at_start": os.getloadavg(), "offline": {}, "recorder": {}, "rerun": None}
    for compression in args.compressions.split(","):
        runs = {name: [] for name in trees}
        for k in range(args.repeat):
            for name, tree in trees.items():
                runs[name].append(offline(tree, scene_path, offline_file(tmp, name, compression), compression,
                                          args.events))
        for name, rs in runs.items():
            r = results["offline"][f"{compression}, {name}"] = median_of(rs)
            r["messages_per_s"] = r["messages"] / r["wall_s"]
            print(f"offline {compression:>4}, {name}: {r['wall_s']:.2f} s ({r['real_time_factor']:.1f}x real time; "
                  f"{r['cpu_s']:.2f} s CPU, {r['main_thread_cpu_s']:.2f} s of it the stream's thread), "
                  f"{r['messages']:.0f} messages, {r['payload_mb']:.1f} MB payload, {r['file_mb']:.1f} MB file",
                  flush=True)
        if args.baseline:
            this, base = offline_file(tmp, "this tree", compression), offline_file(tmp, "baseline", compression)
            same = payloads(this) == payloads(base)
            results["offline"][f"{compression}, same messages as the baseline"] = same
            same_bytes = this.read_bytes() == base.read_bytes()
            results["offline"][f"{compression}, same file bytes as the baseline"] = same_bytes
            print(f"offline {compression:>4}: the same messages as the baseline's: {same}; the same bytes: "
                  f"{same_bytes}", flush=True)
    if not args.no_recorder:
        first = args.compressions.split(",")[0]
        runs = {name: [] for name in trees}
        for k in range(args.repeat):
            for name, tree in trees.items():
                runs[name].append(through_recorder(tree, scene_path, tmp / f"rec_{name[:4]}{k}.mcap",
                                                   offline_file(tmp, name, first), args.deadline, args.events))
        for name, rs in runs.items():
            r = results["recorder"][name] = median_of(rs)
            r["lost_per_run"] = [run["lost_per_topic"] for run in rs]
            r["messages_per_s"] = r["messages"] / r["wall_s"]
            print(f"node + recorder, {name}: {r['wall_s']:.2f} s for both processes, the node at "
                  f"{r['node_real_time_factor']:.1f}x real time, {r['messages']:.0f} messages, lost per run "
                  f"{r['lost_per_run']}, not byte for byte the offline payloads: {r['topics_not_byte_identical']}",
                  flush=True)
    if args.rerun:
        mcap = offline_file(tmp, "this tree", args.compressions.split(",")[0])
        results["rerun"] = median_of([rrd(mcap, tmp / f"t{k}.rrd") for k in range(args.repeat)])
    from ballistic_sim.physics.sampling import sample

    results["bombs"] = len(sample(scene, scene.seed))
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
