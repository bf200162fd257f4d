"""Where the CPU time of an offline recording (`simulate --mcap`) goes, phase by phase, in one process.

Each phase runs on its own, so the differences are the costs: the compiled run (``SteppedRun``'s
whole-eruption run), replaying it as the timeline of events and state ticks, per event (``Timeline``
over ``SteppedRun``: the trajectory anchors, ``airborne_state`` per tick) and as arrays
(``physics.replay.ArrayReplay``, what the stream uses), encoding every message (``EruptionStream``:
wire's CDR bytes, the marker book; batched, and per event as before), the MCAP writer without compression
(the mcap library's ``Writer``: per-message records, CRCs; and ``recording.mcap_writer``, the same bytes
built in bulk), and each chunk compression (zstd at the level mcap's Writer uses, 3, and at others;
lz4) over the recording's own chunks. CPU seconds (``process_time``; the least disturbed measure on a
shared machine), the minimum of ``--repeat`` runs. Last, the recording with its chunks compressed on a
thread beside the stream (as ``simulate --mcap`` writes) and on the stream's own thread, alternating:
wall, CPU of all threads, and CPU of the producing thread (the critical path when a core is free for
the compression), medians.

    .venv/bin/python benchmarks/offline_costs.py [--scene config/stromboli_table2.yaml] [--set KEY=VALUE ...]
        [--repeat 3] [--out FILE]
"""
from __future__ import annotations

import argparse
import dataclasses
import io
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def cpu(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        start = time.process_time()
        fn()
        best = min(best, time.process_time() - start)
    return best


def threaded_vs_in_line(config, scratch: Path, repeat: int) -> dict:
    from ballistic_sim.recording import mcap_writer, offline

    default = mcap_writer.default_threads
    runs: dict = {f"compressed on {default()} thread(s)": [], "compressed in line": []}
    try:
        for _ in range(repeat):
            for name, threads in zip(runs, (default, lambda: 0)):
                mcap_writer.default_threads = threads
                wall, cpu_all, cpu_producer = time.perf_counter(), time.process_time(), time.thread_time()
                offline.record_offline(config, scratch)
                runs[name].append({"wall_s": time.perf_counter() - wall, "cpu_s": time.process_time() - cpu_all,
                                   "producer_thread_cpu_s": time.thread_time() - cpu_producer})
    finally:
        mcap_writer.default_threads = default
    out = {name: {k: statistics.median(r[k] for r in rs) for k in rs[0]} | {"runs": rs} for name, rs in runs.items()}
    for name, r in out.items():
        print(f"{name:26s} wall {r['wall_s']:.3f} s, CPU {r['cpu_s']:.3f} s, of it the producer's thread "
              f"{r['producer_thread_cpu_s']:.3f} s (medians of {repeat})")
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--scene", default=str(ROOT / "config" / "stromboli_table2.yaml"))
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="scene override")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "offline_costs.json"))
    args = p.parse_args()
    import lz4.frame
    import zstandard
    from mcap.writer import CompressionType, Writer

    from ballistic_sim.physics.sampling import sample
    from ballistic_sim.physics.scene import apply_overrides, load_scene
    from ballistic_sim.physics.compiled.engine import CompiledEngine
    from ballistic_sim.physics.engine import EngineConfig
    from ballistic_sim.physics.replay import ArrayReplay
    from ballistic_sim.physics.timeline import Timeline
    from ballistic_sim.recording.mcap_writer import McapWriter
    from ballistic_sim.recording.offline import record_offline
    from ballistic_sim.ros.conversions import to_ns
    from ballistic_sim.ros.stream import EruptionStream, StreamConfig

    scene = load_scene(args.scene, args.set)
    warm = apply_overrides(scene, ["bursts.last_burst_time=0.2"])
    scratch = Path(tempfile.mkdtemp()) / "offline.mcap"
    record_offline(StreamConfig(scene=warm, seed=warm.seed), scratch)  # numba cache, imports
    config = StreamConfig(scene=scene, seed=scene.seed)
    initial = sample(scene, scene.seed)

    def replay():
        timeline = Timeline(config.make_engine(initial), config.state_rate)
        while timeline.next() is not None:
            pass

    def array_replay():
        engine_config = EngineConfig.from_scene(scene)
        engine = CompiledEngine(initial, engine_config, "auto")
        for _ in ArrayReplay(engine, engine_config.flight_for(initial), config.state_rate).chunks():
            pass

    per_event = dataclasses.replace(config, batched=False)
    messages = list(EruptionStream(config).messages())
    assert messages == list(EruptionStream(per_event).messages()), "the two paths' messages differ"
    channels = dict.fromkeys(topic.name for _, topic, _ in messages)

    def write(compression, ours: bool = False) -> io.BytesIO:
        out = io.BytesIO()
        w = (McapWriter(out, compression="" if compression is CompressionType.NONE else "zstd", threads=0) if ours
             else Writer(out, compression=compression, enable_data_crcs=True))
        w.start(profile="ros2", library="bench")
        ids = {name: w.register_channel(name, "cdr", 0) for name in channels}
        for seq, (t, topic, data) in enumerate(messages):
            w.add_message(ids[topic.name], to_ns(t), data, to_ns(t), seq)
        w.finish()
        return out

    raw = write(CompressionType.NONE).getvalue()
    assert raw == write(CompressionType.NONE, ours=True).getvalue(), "mcap_writer's file is not the library's"
    chunks = [raw[i:i + (1 << 20)] for i in range(0, len(raw), 1 << 20)]  # the Writer's 1 MiB chunks, near enough
    results = {"scene": args.scene, "set": args.set, "bombs": len(initial), "messages": len(messages),
               "payload_mb": sum(len(d) for *_, d in messages) / 1e6, "repeat": args.repeat,
               "load_average_at_start": os.getloadavg(), "cpu_s": {}, "compressed_mb": {}}
    r = results["cpu_s"]
    r["compiled run"] = cpu(lambda: config.make_engine(initial), args.repeat)
    r["compiled run + timeline replay, per event"] = cpu(replay, args.repeat)
    r["compiled run + array replay"] = cpu(array_replay, args.repeat)
    r["stream (replay + encoding)"] = cpu(lambda: [None for _ in EruptionStream(config).messages()], args.repeat)
    r["stream, per event"] = cpu(lambda: [None for _ in EruptionStream(per_event).messages()], args.repeat)
    r["mcap writer, no compression"] = cpu(lambda: write(CompressionType.NONE), args.repeat)
    r["mcap_writer (bulk records), no compression"] = cpu(lambda: write(CompressionType.NONE, True), args.repeat)
    compressors = {f"zstd level {k}": zstandard.ZstdCompressor(level=k).compress for k in (-1, 1, 3)}
    compressors["lz4"] = lz4.frame.compress
    for name, compress in compressors.items():
        r[f"compression, {name}"] = cpu(lambda: [compress(c) for c in chunks], args.repeat)
        results["compressed_mb"][name] = sum(len(compress(c)) for c in chunks) / 1e6
    r["offline recording, zstd (record_offline)"] = cpu(lambda: record_offline(config, scratch), args.repeat)
    results["compression threaded vs in line"] = threaded_vs_in_line(config, scratch, args.repeat)
    scratch.unlink()
    for name, s in r.items():
        print(f"{name:45s} {s:7.3f} s CPU")
    for name, mb in results["compressed_mb"].items():
        print(f"{name:45s} {mb:7.1f} MB of {len(raw) / 1e6:.1f}")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    sys.exit(main())
