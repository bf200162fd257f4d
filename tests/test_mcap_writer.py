"""recording/mcap_writer.py against the mcap library's own Writer: the same file, byte for byte, for
any sequence of records (hypothesis) and for whole recordings (Table 2, one bomb, a thermal camera, an
empty recorder file); and a write that fails or is killed leaves no file that is called intact."""
from __future__ import annotations

import io
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from ballistic_sim.recording import bag as bag_module
from ballistic_sim.recording import mcap_writer
from ballistic_sim.recording.mcap_writer import McapWriter
from ballistic_sim.recording.reader import Recording

LIBRARY_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "": CompressionType.NONE}


class LibraryWriter:
    """The mcap library's Writer behind McapWriter's constructor: the reference (what BagWriter used)."""

    def __init__(self, stream, chunk_size=1 << 20, compression="zstd", threads=None):
        self._writer = Writer(stream, chunk_size=chunk_size, compression=LIBRARY_COMPRESSION[compression],
                              enable_data_crcs=True)

    def __getattr__(self, name):
        return getattr(self._writer, name)

    def abort(self):
        pass


def payload(k: int, n: int) -> bytes:
    """``n`` bytes, half of them compressible."""
    rng = np.random.default_rng(k)
    return (rng.bytes(n // 2) + bytes([k % 251]) * n)[:n]


record = st.one_of(
    st.tuples(st.just("schema"), st.sampled_from(["a/msg/A", "b/msg/B"]), st.integers(0, 300)),
    st.tuples(st.just("channel"), st.sampled_from(["/x", "/y", "/z"]), st.integers(0, 2)),
    st.tuples(st.just("message"), st.integers(1, 4), st.integers(0, 10**12), st.integers(0, 5000)),
    st.tuples(st.just("metadata"), st.sampled_from(["ballistic_sim", "completion"]), st.integers(0, 200)),
)


def write(make, ops, chunk_size, compression, threads) -> bytes:
    """The file of ``ops``; messages on a channel registered before them, channels on a schema or none."""
    out = io.BytesIO()
    w = make(out, chunk_size, compression, threads)
    w.start(profile="ros2", library="test")
    schemas = channels = 0
    for k, op in enumerate(ops):
        if op[0] == "schema":
            schemas = w.register_schema(name=op[1], encoding="ros2msg", data=payload(k, op[2]))
        elif op[0] == "channel":
            channels = w.register_channel(topic=f"{op[1]}{k}", message_encoding="cdr", schema_id=op[2] % (schemas + 1),
                                          metadata={"k": str(k)})
        elif op[0] == "message" and channels:
            w.add_message(channel_id=1 + op[1] % channels, log_time=op[2], data=payload(k, op[3]),
                          publish_time=op[2] + 1, sequence=k)
        elif op[0] == "metadata":
            w.add_metadata(op[1], {"k": str(k), "v": "x" * op[2]})
    w.finish()
    return out.getvalue()


@settings(max_examples=150, deadline=None, derandomize=True, database=None)
@given(st.lists(record, max_size=60), st.sampled_from([1, 100, 3000, 1 << 20]), st.sampled_from(["zstd", "lz4", ""]),
       st.sampled_from([0, 1, 3]))
def test_the_same_bytes_as_the_mcap_library(ops, chunk_size, compression, threads):
    ours = write(McapWriter, ops, chunk_size, compression, threads)
    assert ours == write(LibraryWriter, ops, chunk_size, compression, threads)
    with tempfile.TemporaryDirectory() as folder:  # our reader: intact, every message
        path = Path(folder) / "x.mcap"
        path.write_bytes(ours)
        with Recording(path) as rec:
            assert rec.intact, rec.problem
            assert rec.message_count == len(list(make_reader(io.BytesIO(ours)).iter_messages()))


def test_chunks_wait_for_compression_in_file_order(monkeypatch):
    """A chunk that compresses slowly holds back the records after it, never reorders them."""
    slow = threading.Event()
    real = mcap_writer.compressor("zstd")

    def compress(data):
        if not slow.is_set():  # the first chunk: done last
            slow.set()
            time.sleep(0.2)
        return real(data)
    monkeypatch.setattr(mcap_writer, "compressor", lambda name: compress)
    ops = [("channel", "/x", 0)] + [("message", 1, k, 2000) for k in range(20)] + [("metadata", "completion", 3)]
    ours = write(McapWriter, ops, 3000, "zstd", 3)
    monkeypatch.undo()
    assert ours == write(LibraryWriter, ops, 3000, "zstd", 0)


# -- whole recordings ------------------------------------------------------------------------------------
pytest.importorskip("ballistic_sim_msgs.msg")

from ballistic_sim.config_files import resolve_scene_path  # noqa: E402
from ballistic_sim.io.outputs import Outputs  # noqa: E402
from ballistic_sim.physics.scene import load_scene  # noqa: E402
from ballistic_sim.recording.bag import BagWriter  # noqa: E402
from ballistic_sim.recording.offline import record_offline  # noqa: E402
from ballistic_sim.ros.stream import EruptionStream, StreamConfig  # noqa: E402

SCENES = {
    "table 2": ("stromboli_table2", []),
    "one bomb": ("stromboli_table2", ["bursts.last_burst_time=0.0", "bursts.particles_per_burst.mean=1"]),
    "thermal": ("stromboli_thermal", ["bursts.last_burst_time=2.0"]),
}


def recorded_both_ways(tmp_path, monkeypatch, config, compression="zstd", name="eruption.mcap"):
    """(ours, the mcap library's): the same eruption recorded with each writer, under the same file name."""
    paths = []
    for writer in (McapWriter, LibraryWriter):
        monkeypatch.setattr(bag_module, "McapWriter", writer)
        folder = tmp_path / writer.__name__
        folder.mkdir()
        record_offline(config, folder / name, compression)
        paths.append(folder / name)
    monkeypatch.undo()
    return paths


@pytest.mark.parametrize("name", list(SCENES))
def test_a_recording_is_the_file_the_mcap_library_writes(name, tmp_path, monkeypatch):
    path, extra = SCENES[name]
    scene = load_scene(resolve_scene_path(path), extra)
    config = StreamConfig(scene=scene, seed=scene.seed)
    ours, library = recorded_both_ways(tmp_path, monkeypatch, config)
    assert ours.read_bytes() == library.read_bytes()
    published = [(round(t * 1e9), topic.name, data) for t, topic, data in EruptionStream(config).messages()]
    with Recording(ours) as rec:
        assert rec.intact and rec.complete
        got = [(m.log_time, m.topic, m.data) for m in rec.messages()]
    deterministic = [m for m in published if m[1] != "/eruption/status"]  # status carries wall-clock progress
    assert [m for m in got if m[1] != "/eruption/status"] == deterministic
    assert len(got) == len(published)


@pytest.mark.parametrize("compression", ["lz4", "none"])
def test_every_compression_is_the_library_file(compression, tmp_path, monkeypatch):
    path, extra = SCENES["one bomb"]
    scene = load_scene(resolve_scene_path(path), extra)
    ours, library = recorded_both_ways(tmp_path, monkeypatch, StreamConfig(scene=scene, seed=scene.seed),
                                       compression)
    assert ours.read_bytes() == library.read_bytes()


def test_an_empty_recording_is_the_library_file(tmp_path, monkeypatch):
    """What the recorder writes when it is stopped before anything arrived."""
    files = []
    for writer in (McapWriter, LibraryWriter):
        monkeypatch.setattr(bag_module, "McapWriter", writer)
        (tmp_path / writer.__name__).mkdir()
        with Outputs() as outs, BagWriter(outs.file(tmp_path / writer.__name__ / "empty.mcap")) as bag:
            bag.close(complete=False, reason="stopped")
        files.append((tmp_path / writer.__name__ / "empty.mcap").read_bytes())
    assert files[0] == files[1]


# -- failures ------------------------------------------------------------------------------------------
def no_writer_threads() -> bool:
    return not any(t.name.startswith("mcap-chunks") for t in threading.enumerate())


def test_a_failed_compression_leaves_no_file(tmp_path, monkeypatch):
    real, calls = mcap_writer.compressor("zstd"), []

    def compress(data):
        calls.append(1)
        if len(calls) == 5:
            raise MemoryError("no memory for the chunk")
        return real(data)
    monkeypatch.setattr(mcap_writer, "compressor", lambda name: compress)
    scene = load_scene(resolve_scene_path("stromboli_table2"), ["bursts.last_burst_time=6.0"])
    with pytest.raises(MemoryError, match="no memory"):
        record_offline(StreamConfig(scene=scene, seed=scene.seed), tmp_path / "x.mcap")
    assert list(tmp_path.iterdir()) == [] and no_writer_threads()


def test_a_failed_stream_leaves_no_file(tmp_path, monkeypatch):
    scene = load_scene(resolve_scene_path("stromboli_table2"), ["bursts.last_burst_time=6.0"])
    real = EruptionStream.messages

    def messages(self):
        for k, m in enumerate(real(self)):
            if k == 1500:
                raise RuntimeError("the stream broke")
            yield m
    monkeypatch.setattr(EruptionStream, "messages", messages)
    with pytest.raises(RuntimeError, match="the stream broke"):
        record_offline(StreamConfig(scene=scene, seed=scene.seed), tmp_path / "x.mcap")
    assert list(tmp_path.iterdir()) == [] and no_writer_threads()


KILLED = """
import sys
from ballistic_sim.physics.scene import load_scene
from ballistic_sim.recording.offline import record_offline
from ballistic_sim.ros.stream import StreamConfig
scene = load_scene(sys.argv[1], ["bursts.particles_per_burst.mean=200"])
record_offline(StreamConfig(scene=scene, seed=scene.seed), sys.argv[2])
"""


@pytest.mark.parametrize("how", [signal.SIGKILL, signal.SIGINT])
def test_a_killed_write_leaves_no_file_called_intact(how, tmp_path):
    """Killed outright, the temporary stays beside the target and reads as damaged; interrupted, nothing
    is left; the target is never created."""
    target = tmp_path / "e.mcap"
    root = Path(__file__).resolve().parents[1]
    proc = subprocess.Popen([sys.executable, "-c", KILLED, str(root / "config" / "stromboli_table2.yaml"),
                             str(target)], cwd=root, env=dict(os.environ, PYTHONPATH=str(root)))
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and proc.poll() is None:
        temporaries = list(tmp_path.glob(".e.mcap.*.tmp"))
        if temporaries and temporaries[0].stat().st_size > 4 << 20:  # well into the eruption
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the recording ended before it was killed"
    proc.send_signal(how)
    proc.wait(timeout=120)
    assert not target.exists()
    left = list(tmp_path.iterdir())
    if how == signal.SIGKILL:
        assert len(left) == 1
        with Recording(left[0]) as rec:
            assert not rec.intact and "truncated" in rec.problem and rec.trouble
    else:
        assert proc.returncode != 0 and left == []
