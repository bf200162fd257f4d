"""What trusting files costs, side by side in one invocation, on one recording (default: Table 2, zstd):

- open: `Recording(path)`, which checks the summary CRC, every chunk's and the data section's CRC and the
  message counts (one pass that decompresses every chunk) before a command uses the file;
- read: every message once through the indexed reader (what replay and rerun do after opening);
- read, unchecked: the same with the mcap library alone, without CRC validation (the floor);
- write: the recording's bytes written as an output (temporary beside the target, fsync, rename) against
  a plain `open(...).write` of the same bytes.

    .venv/bin/python benchmarks/io_costs.py [--scene config/stromboli_table2.yaml] [--repeat 5]

Writes benchmarks/results/io_costs.json (medians; the 2-core machine is shared: compare ratios).
`--mcap FILE` times only the open of an existing recording instead (a large one), and
`--baseline DIR` also opens it with the reader of another source tree (a worktree of an older revision),
each open a fresh process, interleaved with this tree's:

    .venv/bin/python benchmarks/io_costs.py --mcap big.mcap --baseline /tmp/base --repeat 3 --out FILE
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

from mcap.reader import make_reader

from ballistic_sim.io.outputs import Outputs
from ballistic_sim.physics.scene import load_scene
from ballistic_sim.recording.offline import record_offline
from ballistic_sim.recording.reader import Recording
from ballistic_sim.ros.stream import StreamConfig

ROOT = Path(__file__).resolve().parents[1]


def timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def open_checked(path):
    with Recording(path) as rec:
        assert rec.intact


OPEN_IN_TREE = """
import sys, time
from ballistic_sim.recording.reader import Recording
start, cpu = time.perf_counter(), time.process_time()
with Recording(sys.argv[1]) as rec:
    assert rec.intact
print(time.perf_counter() - start, time.process_time() - cpu)
"""


def open_in_tree(tree: Path, path: Path) -> tuple[float, float]:
    """(wall, CPU) seconds of ``Recording(path)`` with the reader of source tree ``tree``, in a new process."""
    out = subprocess.run([sys.executable, "-c", OPEN_IN_TREE, str(path)], cwd=tree, capture_output=True, text=True,
                         env=dict(os.environ, PYTHONPATH=str(tree)), check=True).stdout
    wall, cpu = map(float, out.split())
    return wall, cpu


def read_checked(path):
    with Recording(path) as rec:
        for _ in rec.messages():
            pass


def read_unchecked(path):
    with open(path, "rb") as f:
        for _ in make_reader(f).iter_messages(log_time_order=True):
            pass


def write_as_output(data: bytes, path: Path):
    with Outputs() as outs:
        outs.file(path).write_bytes(data)


def write_plain(data: bytes, path: Path):
    with open(path, "wb") as f:
        f.write(data)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--scene", default=str(ROOT / "config" / "stromboli_table2.yaml"))
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "io_costs.json"))
    p.add_argument("--mcap", type=Path, help="open this recording instead of recording the scene (no write cases)")
    p.add_argument("--baseline", type=Path, metavar="DIR", help="also open it with this source tree's reader")
    args = p.parse_args()
    tmp = Path(tempfile.mkdtemp())
    if args.mcap:
        mcap, name = args.mcap, args.mcap.name
        cases = {"open_checked_s": lambda: open_checked(mcap)}
    else:
        scene = load_scene(args.scene)
        mcap, name = tmp / "eruption.mcap", scene.name
        record_offline(StreamConfig(scene=scene, seed=scene.seed), mcap)
        data = mcap.read_bytes()
        cases = {"open_checked_s": lambda: open_checked(mcap), "open_and_read_s": lambda: read_checked(mcap),
                 "read_unchecked_s": lambda: read_unchecked(mcap),
                 "write_as_output_s": lambda: write_as_output(data, tmp / "copy.mcap"),
                 "write_plain_s": lambda: write_plain(data, tmp / "plain.mcap")}
    trees = {"this tree": ROOT, **({"baseline": args.baseline.resolve()} if args.baseline else {})}
    runs = {name: [] for name in cases}
    fresh = {tree: [] for tree in trees}  # (wall, CPU) of an open in a new process
    for _ in range(args.repeat):  # interleaved, so load drifts hit every case alike
        for case, fn in cases.items():
            runs[case].append(timed(fn))
        if args.baseline:
            for tree, src in trees.items():
                fresh[tree].append(open_in_tree(src, mcap))
    results = {"scene": name, "file_mb": mcap.stat().st_size / 1e6, "repeat": args.repeat,
               "load_average_at_start": os.getloadavg(), **{case: statistics.median(v) for case, v in runs.items()}}
    if not args.mcap:
        results["check_over_unchecked_read"] = results["open_checked_s"] / results["read_unchecked_s"]
        results["output_over_plain_write"] = results["write_as_output_s"] / results["write_plain_s"]
    if args.baseline:
        results["open_in_a_new_process"] = {
            tree: {"wall_s": statistics.median(w for w, _ in v), "cpu_s": statistics.median(c for _, c in v),
                   "runs": v} for tree, v in fresh.items()} | {"baseline_tree": str(args.baseline)}
    Path(args.out).write_text(json.dumps(results, indent=2) + "\n")
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
