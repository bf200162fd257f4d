"""The recorder and replay over DDS: `record` beside the `eruption` node writes the same messages with
the same stamps as the offline path and loses none at full speed; signals leave a valid file;
`ballistic-sim replay` republishes a recording with /clock."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

import pytest

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(40 + os.getpid() % 50))
rclpy = pytest.importorskip("rclpy")
pytest.importorskip("ballistic_sim_msgs.msg")

from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402

from ballistic_sim.physics.scene import apply_overrides, default_scene, dump_scene  # noqa: E402
from ballistic_sim.recording.offline import record_offline  # noqa: E402
from ballistic_sim.recording.reader import Recording  # noqa: E402
from ballistic_sim.ros import topics  # noqa: E402
from ballistic_sim.ros.conversions import to_seconds  # noqa: E402
from ballistic_sim.ros.stream import StreamConfig  # noqa: E402

VENV = Path(sys.prefix)
STATE_RATE = 50.0
# a quarter of the Table 2 eruption: ~500 bombs, enough traffic to lose messages if the recorder could
SCENE = apply_overrides(default_scene(), ["name=record-test", "bursts.last_burst_time=5.0", "seed=3"])


def executable(name: str) -> str:
    from ament_index_python.packages import get_package_prefix

    os.environ.setdefault("AMENT_PREFIX_PATH", str(VENV))
    return str(Path(get_package_prefix("ballistic_sim")) / "lib" / "ballistic_sim" / name)


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("scene") / "scene.yaml"
    dump_scene(SCENE, path)
    return path


@pytest.fixture(scope="module")
def offline(tmp_path_factory):
    path = tmp_path_factory.mktemp("offline") / "offline.mcap"
    record_offline(StreamConfig(scene=SCENE, seed=SCENE.seed, state_rate=STATE_RATE), path)
    return path


def payloads(path) -> dict:
    """topic -> [(log time, CDR bytes)] for the deterministic topics."""
    out = defaultdict(list)
    with Recording(path) as rec:
        assert rec.intact, rec.problem
        log_times = []
        for m in rec.messages():
            log_times.append(m.log_time)
            if topics.BY_NAME[m.topic].deterministic:
                out[m.topic].append((m.log_time, m.data))
    assert log_times == sorted(log_times), "log times never decrease"
    return out


def eruption(scene_file, rtf: float, wait: int = 1, params=()) -> subprocess.Popen:
    return subprocess.Popen(
        [executable("eruption"), "--ros-args", "-p", f"scene:={scene_file}", "-p", f"real_time_factor:={rtf}",
         "-p", f"state_rate:={STATE_RATE}", "-p", f"wait_for_subscribers:={wait}",
         *(arg for p in params for arg in ("-p", p))],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, stdin=subprocess.DEVNULL)


def recorder(args) -> subprocess.Popen:
    return subprocess.Popen([executable("record"), *args], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, stdin=subprocess.DEVNULL)


def record_live(scene_path, out, rtf: float, extra=(), params=()) -> str:
    """`record --stop-when-finished` beside the `eruption` node until both exit; the recorder's output."""
    rec = recorder(["-o", str(out), "--stop-when-finished", *extra])
    node = eruption(scene_path, rtf=rtf, params=params)
    try:
        node_out = node.communicate(timeout=120)[0]
        rec_out = rec.communicate(timeout=60)[0]
    finally:
        for p in (node, rec):
            if p.poll() is None:
                p.kill()
    assert node.returncode == 0, node_out
    assert rec.returncode == 0, rec_out
    return rec_out


@pytest.fixture(scope="module")
def recorded(scene_file, tmp_path_factory):
    out = tmp_path_factory.mktemp("recorded") / "recorded.mcap"
    # as fast as the node goes: the recorder must keep up
    rec_out = record_live(scene_file, out, rtf=0.0, extra=["--rrd", str(out.with_suffix(".rrd"))])
    return out, rec_out


def test_recorder_writes_what_the_offline_path_writes(recorded, offline):
    """Message for message the same payloads, byte for byte: the node publishes the offline path's
    CDR bytes (padding zero-filled by one encoder) and DDS delivers them unchanged."""
    path, _ = recorded
    got, want = payloads(path), payloads(offline)
    assert set(got) == set(want)
    for topic in want:
        assert len(got[topic]) == len(want[topic]), f"{topic}: {len(want[topic]) - len(got[topic])} lost"
        assert [t for t, _ in got[topic]] == [t for t, _ in want[topic]], f"{topic}: log times differ"
        assert [m for _, m in got[topic]] == [m for _, m in want[topic]], f"{topic}: payloads differ"


def test_recorder_file_has_scene_status_and_qos(recorded):
    path, output = recorded
    with Recording(path) as rec:
        meta = rec.metadata["ballistic_sim"]
        assert meta["source"] == "recorder" and meta["seed"] == str(SCENE.seed)
        assert "rosbag2" in rec.metadata
        assert rec.topics[topics.STATUS.name].count >= 1
        qos = rec.topics[topics.DEPOSITS.name].metadata["offered_qos_profiles"]
        assert "reliable" in qos  # the offer discovered from the eruption node
        assert rec.complete and "the eruption finished" in rec.completion["reason"]  # from /eruption/status
    assert "wrote" in output
    assert not [p for p in path.parent.iterdir() if p.name.startswith(".")], "no temporary left beside it"


def test_recorder_also_writes_the_rerun_file(recorded):
    import rerun.chunk as rrc

    path, _ = recorded
    entities = {str(c.entity_path) for c in rrc.RrdReader(path.with_suffix(".rrd")).store().stream()}
    assert {"/world/bombs", "/world/deposits", "/stats/airborne"} <= entities


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_leaves_a_valid_indexed_file(scene_file, offline, tmp_path, sig):
    out = tmp_path / "stopped.mcap"
    context = Context()
    rclpy.init(context=context)
    watcher = rclpy.create_node("signal_watcher", context=context)
    status = []  # progress from the node's periodic status (not counted by wait_for_subscribers)
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    watcher.create_subscription(topics.STATUS.type, topics.STATUS.name, status.append, latched)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(watcher)
    rec = recorder(["-o", str(out)])
    node = eruption(scene_file, rtf=1.0)  # starts once the recorder matched every data topic
    try:
        deadline = time.monotonic() + 60
        while not (status and status[-1].deposited >= 20) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)  # well into the eruption, not at its end
        assert status and status[-1].deposited >= 20, "the eruption never got going"
        rec.send_signal(sig)
        rec_out = rec.communicate(timeout=30)[0]
        node.send_signal(sig)  # mid-eruption too: it stops at once, without waiting for acknowledgements
        node_out = node.communicate(timeout=10)[0]
    finally:
        for p in (node, rec):
            if p.poll() is None:
                p.kill()
                p.wait()
        watcher.destroy_node()
        rclpy.shutdown(context=context)
    assert rec.returncode == 0 and "Traceback" not in rec_out, rec_out
    assert node.returncode == 0 and "Traceback" not in node_out, node_out
    with Recording(out) as rec:  # intact, but it says the eruption did not finish, and how far it got
        assert rec.complete is False, rec.completion
        assert f"stopped by {sig.name} before the eruption finished (sim time" in rec.completion["reason"]
    got, want = payloads(out), payloads(offline)  # payloads() asserts the file is intact
    recorded = got[topics.DEPOSITS.name]
    assert 0 < len(got[topics.PARTICLES.name]) < len(want[topics.PARTICLES.name])
    assert 0 < len(recorded) < len(want[topics.DEPOSITS.name])
    assert recorded == want[topics.DEPOSITS.name][:len(recorded)], "what was received is there, in order"


def test_recorder_refuses_bad_arguments(tmp_path):
    r = subprocess.run([executable("record"), "-o", str(tmp_path / "no" / "x.mcap")], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 2 and "cannot write" in r.stderr and "Traceback" not in r.stderr
    r = subprocess.run([executable("record"), "--topics", "/nope"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "unknown topic" in r.stderr


def test_replay_republishes_with_clock(offline):
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node("replay_observer", context=context)
    got = defaultdict(list)
    keep_all = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
    node.create_subscription(topics.DEPOSITS.type, topics.DEPOSITS.name, got["deposits"].append, keep_all)
    node.create_subscription(topics.COLLISIONS.type, topics.COLLISIONS.name, got["collisions"].append, keep_all)
    node.create_subscription(Clock, "/clock", got["clock"].append, keep_all)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    with Recording(offline) as rec:
        want = {"deposits": rec.topics[topics.DEPOSITS.name].count,
                "collisions": rec.topics[topics.COLLISIONS.name].count}
        span = (rec.end_ns - rec.start_ns) * 1e-9
    rate = 10.0
    started = time.monotonic()
    proc = subprocess.Popen([str(VENV / "bin" / "ballistic-sim"), "replay", str(offline), "--rate", str(rate),
                             "--topics", topics.DEPOSITS.name, topics.COLLISIONS.name, "--wait-for-subscribers", "1"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, stdin=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
            if proc.poll() is not None and all(len(got[k]) >= n for k, n in want.items()):
                break  # the replay waits for acknowledgements before it exits: nothing is still on the way
        output = proc.communicate(timeout=30)[0]
    finally:
        if proc.poll() is None:
            proc.kill()
        node.destroy_node()
        rclpy.shutdown(context=context)
    elapsed = time.monotonic() - started
    assert proc.returncode == 0, output
    assert len(got["deposits"]) == want["deposits"] and len(got["collisions"]) == want["collisions"]
    clock = [to_seconds(c.clock) for c in got["clock"]]
    assert clock and clock == sorted(clock)
    stamps = [to_seconds(d.header.stamp) for d in got["deposits"]]
    assert stamps == sorted(stamps) and clock[-1] == pytest.approx(max(stamps + [to_seconds(c.header.stamp) for c in
                                                                                got["collisions"]]))
    assert elapsed > 0.8 * span / rate, "paced by the log times"


def test_batched_events_through_the_node(scene_file, tmp_path):
    """events:=batched: the node publishes the offline path's batches, the recorder records them all and
    counts the events inside them, so the file is complete. (The node computes the run ~40 events at a
    time as it streams, the offline file from one whole run: the same bytes.)"""
    offline_path = tmp_path / "offline.mcap"
    record_offline(StreamConfig(scene=SCENE, seed=SCENE.seed, state_rate=STATE_RATE, events="batched",
                                segment_events=0), offline_path)
    out = tmp_path / "recorded.mcap"
    record_live(scene_file, out, rtf=0.0, params=["events:=batched", "segment_events:=40"])
    got, want = payloads(out), payloads(offline_path)
    assert {topics.COLLISION_BATCHES.name, topics.DEPOSIT_BATCHES.name} <= set(want) == set(got)
    assert not {topics.COLLISIONS.name, topics.DEPOSITS.name} & set(want)
    for topic in want:
        assert got[topic] == want[topic], topic
    with Recording(out) as rec:
        assert rec.complete and "the eruption finished" in rec.completion["reason"]


def test_thermal_camera_topics_through_the_node(tmp_path):
    """The node publishes the camera's frames in sim time; recorded over DDS they equal the offline ones."""
    from ballistic_sim.config_files import resolve_scene_path
    from ballistic_sim.physics.scene import load_scene

    scene = load_scene(resolve_scene_path("stromboli_thermal"), ["bursts.last_burst_time=0.3"])
    scene_path = tmp_path / "thermal.yaml"
    dump_scene(scene, scene_path)
    offline_path = tmp_path / "offline.mcap"
    record_offline(StreamConfig(scene=scene, seed=scene.seed, state_rate=STATE_RATE), offline_path)
    out = tmp_path / "recorded.mcap"
    record_live(scene_path, out, rtf=0.0)  # full speed, 600 kB frames: nothing may be lost either
    got, want = payloads(out), payloads(offline_path)
    assert len(want[topics.THERMAL_IMAGE.name]) == len(want[topics.THERMAL_INFO.name]) > 0
    for topic in want:
        stamps = {t for t, _ in got[topic]}
        lost = [t * 1e-9 for t, _ in want[topic] if t not in stamps]
        assert not lost, f"{topic}: {len(lost)} of {len(want[topic])} lost, at {lost[:3]} ... {lost[-3:]} s"
        assert got[topic] == want[topic], topic
