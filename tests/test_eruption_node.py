"""The `eruption` node, started as a separate process through the ament index (as `ros2 run` does),
observed from this test process over DDS and compared with the offline engine."""
from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
VENV = Path(sys.prefix)
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(40 + os.getpid() % 50))  # keep parallel runs apart

rclpy = pytest.importorskip("rclpy")
msgs = pytest.importorskip("ballistic_sim_msgs.msg")

from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import PointCloud2  # noqa: E402
from visualization_msgs.msg import Marker, MarkerArray  # noqa: E402

from ballistic_sim.physics.engine import Engine, EngineConfig  # noqa: E402
from ballistic_sim.physics.sampling import sample  # noqa: E402
from ballistic_sim.physics.scene import apply_overrides, default_scene, dump_scene  # noqa: E402
from ballistic_sim.physics.simulate import simulate  # noqa: E402
from ballistic_sim.physics.timeline import StateTick, Timeline  # noqa: E402
from ballistic_sim.ros.conversions import cloud_to_array, to_seconds  # noqa: E402

STATE_RATE = 20.0


def eruption_executable() -> Path:
    """Resolve the executable the way `ros2 run ballistic_sim eruption` does: package prefix from the
    ament index, then <prefix>/lib/<package>/<executable>."""
    from ament_index_python.packages import get_package_prefix

    os.environ.setdefault("AMENT_PREFIX_PATH", str(VENV))
    exe = Path(get_package_prefix("ballistic_sim")) / "lib" / "ballistic_sim" / "eruption"
    assert exe.is_file() and os.access(exe, os.X_OK), f"{exe} is not an executable"
    return exe


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory):
    scene = apply_overrides(default_scene(), ["name=node-test", "bursts.last_burst_time=1.0",
                                              "vent.offset_sigma=2.0", "seed=7"])
    path = tmp_path_factory.mktemp("scene") / "scene.yaml"
    dump_scene(scene, path)
    return scene, path


def run_node(args, timeout=20):
    return subprocess.run([str(eruption_executable()), "--ros-args", *args], capture_output=True, text=True,
                          stdin=subprocess.DEVNULL, timeout=timeout)


class Observer:
    def __init__(self, context):
        self.node = rclpy.create_node("observer", context=context)
        events = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
        stream = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.got = {k: [] for k in ("bursts", "collisions", "deposits", "status", "clock", "particles", "markers")}
        sub = self.node.create_subscription
        sub(msgs.Burst, "/eruption/bursts", self.got["bursts"].append, events)
        sub(msgs.Collision, "/eruption/collisions", self.got["collisions"].append, events)
        sub(msgs.Deposit, "/eruption/deposits", self.got["deposits"].append, events)
        sub(msgs.EruptionStatus, "/eruption/status", self.got["status"].append, latched)
        sub(Clock, "/clock", self.got["clock"].append, stream)
        sub(PointCloud2, "/eruption/particles", self.got["particles"].append, stream)
        sub(MarkerArray, "/eruption/markers", self.got["markers"].append, stream)

    @property
    def finished(self):
        return any(s.finished for s in self.got["status"])

    @property
    def complete(self):
        """The final status arrived and every event it counts has been received."""
        final = [s for s in self.got["status"] if s.finished]
        return bool(final) and (len(self.got["bursts"]), len(self.got["collisions"]), len(self.got["deposits"])) == (
            final[-1].bursts_done, final[-1].collisions, final[-1].deposited)


@pytest.fixture(scope="module")
def streamed(scene_file):
    scene, path = scene_file
    context = Context()
    rclpy.init(context=context)
    observer = Observer(context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(observer.node)
    proc = subprocess.Popen(
        [str(eruption_executable()), "--ros-args", "-p", f"scene:={path}", "-p", "real_time_factor:=0.0",
         "-p", f"state_rate:={STATE_RATE}", "-p", "wait_for_subscribers:=1"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, stdin=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and not (observer.complete and proc.poll() is not None):
            executor.spin_once(timeout_sec=0.05)
        # the node left once everything was acknowledged: take what is still queued on the other topics
        received = lambda: sum(map(len, observer.got.values()))  # noqa: E731
        last, idle_since = received(), time.monotonic()
        while time.monotonic() - idle_since < 0.5 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
            if received() != last:
                last, idle_since = received(), time.monotonic()
        output = proc.communicate(timeout=30)[0]
    finally:
        if proc.poll() is None:
            proc.kill()
        observer.node.destroy_node()
        rclpy.shutdown(context=context)
    assert observer.finished, f"the node never reported the end of the eruption:\n{output}"
    assert proc.returncode == 0, output
    return scene, observer.got, output


def test_event_messages_equal_the_offline_engine(streamed):
    scene, got, _ = streamed
    offline = simulate(scene)
    dep = offline.deposits
    assert len(got["deposits"]) == len(dep["id"])
    for m in got["deposits"]:
        i = m.id
        assert abs(to_seconds(m.header.stamp) - dep["t_land"][i]) <= 1e-9
        assert (m.position.x, m.position.y, m.position.z) == (dep["x"][i], dep["y"][i], dep["z"][i])
        assert (m.velocity.x, m.velocity.y, m.velocity.z) == (dep["vx"][i], dep["vy"][i], dep["vz"][i])
        assert m.n_collisions == dep["n_collisions"][i] and m.burst == dep["burst"][i]
        assert m.impact_energy == pytest.approx(dep["impact_energy"][i], rel=1e-15)
        assert m.header.frame_id == "vent"
    col = offline.collisions
    assert len(got["collisions"]) == len(col["t"]) > 0
    for k, m in enumerate(got["collisions"]):
        assert abs(to_seconds(m.header.stamp) - col["t"][k]) <= 1e-9
        assert (m.i, m.j) == (col["i"][k], col["j"][k])
        assert (m.point.x, m.point.y, m.point.z) == (col["x"][k], col["y"][k], col["z"][k])
        assert m.normal_speed == col["normal_speed"][k] and m.energy_lost == col["energy_lost"][k]
        assert m.same_burst == col["same_burst"][k]
    assert [m.burst for m in got["bursts"]] == list(range(offline.summary["bursts"]))
    assert sum(len(m.ids) for m in got["bursts"]) == offline.summary["particles"]


def test_point_clouds_match_the_analytic_trajectories(streamed):
    scene, got, _ = streamed
    assert got["particles"], "no PointCloud2 received"
    timeline = Timeline(Engine(sample(scene), EngineConfig.from_scene(scene)), STATE_RATE)
    ticks = {}
    while (item := timeline.next()) is not None:
        if isinstance(item, StateTick):
            ticks[round(item.t * 1e9)] = item
    for msg in got["particles"]:
        tick = ticks[round(to_seconds(msg.header.stamp) * 1e9)]
        cloud = cloud_to_array(msg)
        assert np.array_equal(cloud["id"], tick.ids)
        xyz = np.stack([cloud["x"], cloud["y"], cloud["z"]], axis=1)
        np.testing.assert_allclose(xyz, tick.position.astype(np.float32), rtol=0, atol=0)
        assert {f.name for f in msg.fields} >= {"x", "y", "z", "vx", "vy", "vz", "radius", "mass", "id",
                                                 "burst", "collisions"}


def test_clock_is_monotonic_and_ends_at_the_last_event(streamed):
    scene, got, _ = streamed
    times = [to_seconds(c.clock) for c in got["clock"]]
    assert times and all(b >= a for a, b in zip(times, times[1:]))
    last_event = simulate(scene).deposits["t_land"].max()
    assert times[-1] == pytest.approx(last_event, abs=1e-9)
    final = [s for s in got["status"] if s.finished][-1]
    assert final.deposited == final.particles_total == len(sample(scene))
    assert final.airborne == 0 and final.sim_time == pytest.approx(last_event, abs=1e-9)


def test_markers_are_well_formed_and_nothing_leaks(streamed):
    scene, got, _ = streamed
    live_bombs, deposit_batches, deposit_points, flashes = {}, set(), 0, 0
    for array in got["markers"]:
        for m in array.markers:
            assert m.header.frame_id == "vent"
            if m.ns == "bombs" and m.action == Marker.ADD:
                assert m.type == Marker.SPHERE_LIST and m.scale.x > 0
                assert len(m.points) == len(m.colors) > 0 and all(c.a > 0 for c in m.colors)
                live_bombs[m.id] = len(m.points)
            elif m.ns == "bombs":  # (a keep-last stream may drop an ADD under load, never the final state)
                assert m.action == Marker.DELETE
                live_bombs.pop(m.id, None)
            elif m.ns == "deposits":
                assert m.type == Marker.SPHERE_LIST and m.id not in deposit_batches, "each batch is sent once"
                assert m.lifetime.sec == m.lifetime.nanosec == 0, "deposits stay"
                deposit_batches.add(m.id)
                deposit_points += len(m.points)
            else:
                assert m.ns == "collisions" and m.type == Marker.SPHERE
                assert m.lifetime.sec > 0 or m.lifetime.nanosec > 0, "collision flashes must expire"
                flashes += 1
    # the closing tick deletes the last bombs: no airborne marker is left behind
    assert not live_bombs
    assert deposit_points == len(sample(scene))
    assert flashes == len(got["collisions"]) > 0


@pytest.mark.parametrize("args, message", [
    (["-p", "real_time_factor:=-1.0"], "real_time_factor"),
    (["-p", "state_rate:=0.0"], "state_rate"),
    (["-p", "marker_rate:=100.0"], "marker_rate"),
    (["-p", "scene:=/nonexistent/scene.yaml"], "no such file"),
    (["-p", "seed:=abc"], "seed"),
    (["-p", "engine:=fortran"], "engine"),
    (["-p", "wait_for_topics:=[/eruption/deposits, /nope]"], "wait_for_topics': /nope not streamed"),
    (["-p", "wait_for_topics:=[/thermal/image_raw]"], "wait_for_topics"),  # no camera in this scene
    (["-p", "events:=grouped"], "parameter 'events'"),
    (["-p", "segment_events:=-5"], "parameter 'segment_events'"),
    (["-p", "events:=batched", "-p", "wait_for_topics:=[/eruption/deposits]"], "/eruption/deposits not streamed"),
])
def test_bad_parameters_are_refused(args, message):
    result = run_node(args)
    assert result.returncode != 0
    assert message in result.stderr + result.stdout
    assert "Traceback" not in result.stderr


def test_pause_and_reset_services(scene_file):
    from std_srvs.srv import SetBool, Trigger

    _, path = scene_file
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node("service_client", context=context)
    statuses = []
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(msgs.EruptionStatus, "/eruption/status", statuses.append, latched)
    pause, reset = node.create_client(SetBool, "/eruption/pause"), node.create_client(Trigger, "/eruption/reset")
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    proc = subprocess.Popen([str(eruption_executable()), "--ros-args", "-p", f"scene:={path}",
                             "-p", "real_time_factor:=1.0"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, stdin=subprocess.DEVNULL)

    def call(client, request):
        assert client.wait_for_service(timeout_sec=30), f"{client.srv_name} not offered"
        future = client.call_async(request)
        executor.spin_until_future_complete(future, timeout_sec=10)
        assert future.done(), f"{client.srv_name} did not answer"
        return future.result()

    def spin_for(seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)

    try:
        assert call(pause, SetBool.Request(data=True)).message == "paused"
        spin_for(0.3)
        frozen = statuses[-1].sim_time
        spin_for(1.2)
        assert statuses[-1].paused and statuses[-1].sim_time == frozen, "sim time moved while paused"
        assert call(pause, SetBool.Request(data=False)).message == "running"
        spin_for(1.5)
        assert not statuses[-1].paused and statuses[-1].sim_time > frozen
        before = statuses[-1].sim_time
        result = call(reset, Trigger.Request())
        assert result.success and "seed 7" in result.message
        spin_for(0.7)
        assert statuses[-1].sim_time < before and not statuses[-1].finished
    finally:
        proc.terminate()
        proc.wait(timeout=15)
        node.destroy_node()
        rclpy.shutdown(context=context)
    assert "Traceback" not in proc.stderr.read()


def deposits_listener(context):
    """A node subscribed to /eruption/deposits only (what `ros2 topic echo /eruption/deposits` is)."""
    node = rclpy.create_node("deposits_only", context=context)
    got = []
    node.create_subscription(msgs.Deposit, "/eruption/deposits", got.append,
                             QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE))
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    return node, executor, got


def test_waiting_for_subscribers_names_the_topics_without_them(scene_file):
    """wait_for_subscribers with a subscriber on one topic only: the node keeps saying what it waits for."""
    _, path = scene_file
    context = Context()
    rclpy.init(context=context)
    node, executor, got = deposits_listener(context)
    proc = subprocess.Popen([str(eruption_executable()), "--ros-args", "-p", f"scene:={path}",
                             "-p", "wait_for_subscribers:=1"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, stdin=subprocess.DEVNULL)
    lines = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stdout), daemon=True)
    reader.start()
    waiting = lambda: [line for line in lines if "waiting for subscribers on" in line]  # noqa: E731
    try:
        end = time.monotonic() + 60
        while time.monotonic() < end and len(waiting()) < 2:  # every few seconds, not once
            executor.spin_once(timeout_sec=0.05)
    finally:
        proc.terminate()
        proc.wait(timeout=15)
        reader.join(timeout=5)
        node.destroy_node()
        rclpy.shutdown(context=context)
    assert len(waiting()) >= 2, "".join(lines)
    waiting = waiting()
    assert "/eruption/particles (0 of 1)" in waiting[-1] and "/clock (0 of 1)" in waiting[-1]
    assert "/eruption/deposits" not in waiting[-1], "that one has its subscriber"
    assert not got, "nothing is streamed while it waits"


def test_wait_for_topics_names_the_topics_to_wait_for(scene_file):
    scene, path = scene_file
    context = Context()
    rclpy.init(context=context)
    node, executor, got = deposits_listener(context)
    proc = subprocess.Popen([str(eruption_executable()), "--ros-args", "-p", f"scene:={path}", "-p",
                             "real_time_factor:=0.0", "-p", "wait_for_subscribers:=1", "-p",
                             "wait_for_topics:=[/eruption/deposits]"], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, stdin=subprocess.DEVNULL)
    try:
        end = time.monotonic() + 60
        while time.monotonic() < end and not (proc.poll() is not None and len(got) == len(sample(scene))):
            executor.spin_once(timeout_sec=0.05)
        output = proc.communicate(timeout=30)[0]
    finally:
        if proc.poll() is None:
            proc.kill()
        node.destroy_node()
        rclpy.shutdown(context=context)
    assert proc.returncode == 0, output
    assert len(got) == len(sample(scene)), "every deposit, from the first: it waited for this subscriber"

