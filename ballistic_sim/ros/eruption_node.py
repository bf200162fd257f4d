"""`ros2 run ballistic_sim eruption`: the DES streamed as ROS 2 topics in simulated time.

A thin shell: parameters in, messages out. `EruptionStream` turns the engine's events and state ticks
into messages (the offline recorder uses the same stream); this node only paces them against the wall
clock and publishes them.
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from std_srvs.srv import SetBool, Trigger

from ballistic_sim_msgs.msg import EruptionStatus

from ..config_files import DEFAULT_SCENE, resolve_scene_path
from ..errors import UserError
from ..physics.replay import SEGMENT_EVENTS
from ..physics.scene import Scene, SceneError, apply_overrides, load_scene
from . import conversions as conv
from . import topics
from .flow import AckWindow
from .lifecycle import StopRequest, drain, init_ros, node_session, ros_errors
from .stream import ENGINES, EruptionStream, StreamConfig

CALLBACK_BUDGET_S = 0.02  # wall time per timer callback before yielding to services
MATCH_GRACE_S = 0.5  # with wait_for_subscribers: start this long after the subscribers matched
WAITING_LOG_S = 3.0  # while waiting for subscribers, say which topics lack them this often


class ParameterError(UserError, ValueError):
    """A parameter value the node refuses; it does not start."""


@dataclass(frozen=True)
class Settings:
    scene: Scene
    scene_path: str
    seed: int
    real_time_factor: float
    state_rate: float
    marker_rate: float
    publish_clock: bool
    frame_id: str
    collisions: bool
    loop: bool
    wait_for_subscribers: int
    engine: str
    wait_for_topics: tuple[str, ...]  # the topics wait_for_subscribers counts on
    events: str = "each"
    segment_events: int = SEGMENT_EVENTS


PARAMETERS = {  # name: (default, type)
    "scene": (str(DEFAULT_SCENE), str),
    "seed": (-1, int),  # -1: the scene's own seed
    "real_time_factor": (1.0, float),
    "state_rate": (50.0, float),
    "marker_rate": (10.0, float),  # Hz of sim time for markers (a subset of the state ticks)
    "publish_clock": (True, bool),
    "frame_id": ("vent", str),
    "collisions": (True, bool),
    "loop": (False, bool),
    "wait_for_subscribers": (0, int),
    "engine": ("compiled", str),  # or "python", the reference engine (same messages, ~100x slower)
    "wait_for_topics": (None, list),  # unset or []: every data topic
    "events": ("each", str),  # or "batched": collisions and deposits one message per state tick (topics.py)
    "segment_events": (SEGMENT_EVENTS, int),  # the run computed ~this many events at a time; 0: all before streaming
}


def data_topics(scene: Scene, publish_clock: bool, events: str = "each") -> list[topics.Topic]:
    """What the node streams for this scene: every topic but the latched scene and status."""
    return topics.data_topics(scene.camera is not None, publish_clock, events)


KIND_NAMES = {str: "a string", int: "an integer", float: "a number", bool: "true or false",
              list: "a list of topic names such as [/eruption/deposits]"}


def parse_settings(values: dict) -> Settings:
    """Validate every parameter at once; raise ParameterError naming the parameter."""
    if values["wait_for_topics"] is None:  # not set (an empty array arrives as an empty list of some type)
        values["wait_for_topics"] = []
    for name, (_, kind) in PARAMETERS.items():
        v = values[name]
        ok = isinstance(v, kind) and not (kind is int and isinstance(v, bool))
        if kind is list:  # rclpy gives string arrays as lists, numeric arrays as array.array
            ok = ok and all(isinstance(x, str) for x in v)
        if kind is float and isinstance(v, int) and not isinstance(v, bool):
            values[name] = v = float(v)
            ok = True
        if not ok:
            raise ParameterError(f"parameter '{name}': expected {KIND_NAMES[kind]}, got {v!r}")
    if not values["real_time_factor"] >= 0.0 or values["real_time_factor"] == float("inf"):
        raise ParameterError(f"parameter 'real_time_factor': expected a finite value >= 0 (0 = as fast as "
                             f"possible), got {values['real_time_factor']!r}")
    if not 0.0 < values["state_rate"] <= 10_000.0:
        raise ParameterError(f"parameter 'state_rate': expected 0 < Hz <= 10000, got {values['state_rate']!r}")
    if not 0.0 < values["marker_rate"] <= values["state_rate"]:
        raise ParameterError(f"parameter 'marker_rate': expected 0 < Hz <= state_rate ({values['state_rate']}), "
                             f"got {values['marker_rate']!r}")
    if values["seed"] < -1:
        raise ParameterError(f"parameter 'seed': expected >= 0 (or -1 for the scene's seed), got {values['seed']}")
    if values["wait_for_subscribers"] < 0:
        raise ParameterError(f"parameter 'wait_for_subscribers': expected >= 0, got {values['wait_for_subscribers']}")
    if values["engine"] not in ENGINES:
        raise ParameterError(f"parameter 'engine': expected one of {', '.join(ENGINES)}, got {values['engine']!r}")
    if values["segment_events"] < 0:
        raise ParameterError(f"parameter 'segment_events': expected >= 0 (0: the whole eruption before the first "
                             f"message), got {values['segment_events']}")
    if values["events"] not in topics.EVENTS:
        raise ParameterError(f"parameter 'events': expected one of {', '.join(topics.EVENTS)}, got {values['events']!r}")
    if not values["frame_id"].strip():
        raise ParameterError("parameter 'frame_id': expected a non-empty frame name")
    path = resolve_scene_path(values["scene"])
    try:
        scene = load_scene(path)
        if values["seed"] >= 0:
            scene = apply_overrides(scene, [f"seed={values['seed']}"], str(path))
    except SceneError as e:
        raise ParameterError(f"parameter 'scene': {e}") from None
    streamed = [t.name for t in data_topics(scene, values["publish_clock"], values["events"])]
    unknown = [name for name in values["wait_for_topics"] if name not in streamed]
    if unknown:
        raise ParameterError(f"parameter 'wait_for_topics': {', '.join(unknown)} not streamed by this node "
                             f"(expected names from {', '.join(streamed)})")
    return Settings(scene=scene, scene_path=str(path), seed=scene.seed,
                    real_time_factor=values["real_time_factor"], state_rate=values["state_rate"],
                    marker_rate=values["marker_rate"],
                    publish_clock=values["publish_clock"], frame_id=values["frame_id"],
                    collisions=values["collisions"], loop=values["loop"],
                    wait_for_subscribers=values["wait_for_subscribers"], engine=values["engine"],
                    wait_for_topics=tuple(values["wait_for_topics"] or streamed), events=values["events"],
                    segment_events=values["segment_events"])


class EruptionNode(Node):
    def __init__(self, **kwargs):
        super().__init__("eruption", **kwargs)
        # dynamically typed, so that parse_settings checks the types (and takes `-p state_rate:=50`,
        # an integer, for a float, as ROS users write it) and names the parameter when it refuses one
        for name, (default, _) in PARAMETERS.items():
            self.declare_parameter(name, default, ParameterDescriptor(dynamic_typing=True))
        self.settings = parse_settings({name: self.get_parameter(name).value for name in PARAMETERS})
        s = self.settings
        published = (topics.SCENE, topics.STATUS, *data_topics(s.scene, s.publish_clock, s.events))
        self.pubs = {t.name: self.create_publisher(t.type, t.name, t.qos) for t in published}
        self.flow = AckWindow(self.pubs)  # never outrun reliable subscribers: lossless, bounded memory
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_service(SetBool, "~/pause", self._on_pause)
        self.finished = False
        self.paused = False
        self.get_logger().info(
            f"scene {s.scene.name} ({s.scene_path}), seed {s.seed}, real_time_factor {s.real_time_factor}, "
            f"state_rate {s.state_rate} Hz, collisions {'on' if s.collisions else 'off'}, events {s.events}")
        self._start(s.seed)
        self._timer = self.create_timer(0.005, self._on_timer)
        self._status_timer = self.create_timer(0.5, self._publish_status)

    # -- eruption lifecycle -----------------------------------------------------------------------------
    def _start(self, seed: int) -> None:
        s = self.settings
        self.seed = seed
        began = time.monotonic()
        self.stream = EruptionStream(StreamConfig(
            scene=s.scene, seed=seed, collisions=s.collisions, state_rate=s.state_rate,
            marker_rate=s.marker_rate, frame_id=s.frame_id, publish_clock=s.publish_clock, engine=s.engine,
            events=s.events, segment_events=s.segment_events))
        if self.stream.batched is not None:  # the run is computed in segments as it streams
            replay = self.stream.engine.replay
            what = "computed" if replay.over else "first segment computed"
            self.get_logger().info(f"eruption of {len(self.stream.initial)} bombs: {what} ({replay.n_events} events) "
                                   f"in {time.monotonic() - began:.1f} s")
        self.engine = self.stream.engine
        self.initial = self.stream.initial
        self.timeline = self.stream.timeline
        self.counts = self.stream.counts
        self._wall_start = None  # set when the stream starts (after waiting for subscribers)
        self._ready_since = None
        self._waiting_since, self._waiting_logs = None, 0
        self._sim_start = self.engine.origin
        self._paused_wall = 0.0
        self._pause_began = None
        self.finished = False
        _, topic, msg = self.stream.scene_message()
        self.pubs[topic.name].publish(msg)

    def _subscribers_ready(self, wall_now: float) -> bool:
        """`wait_for_subscribers` matched on every topic of `wait_for_topics` (by default every data
        topic: volatile topics deliver nothing to a subscriber that matches late, so a recorder must be
        matched everywhere before the first item). While waiting, say every few seconds on which."""
        need = self.settings.wait_for_subscribers
        if need == 0:
            return True
        counts = {name: self.pubs[name].get_subscription_count() for name in self.settings.wait_for_topics}
        lacking = [f"{name} ({n} of {need})" for name, n in counts.items() if n < need]
        if not lacking:
            return True
        self._waiting_since = self._waiting_since or wall_now
        if wall_now - self._waiting_since >= WAITING_LOG_S * (self._waiting_logs + 1):
            self._waiting_logs += 1
            self.get_logger().info(f"waiting for subscribers on {', '.join(lacking)} (wait_for_subscribers "
                                   f"{need}; wait_for_topics says which topics count)")
        return False

    def _sim_target(self, wall_now: float) -> float:
        rtf = self.settings.real_time_factor
        if rtf == 0.0:
            return float("inf")
        return self._sim_start + rtf * (wall_now - self._wall_start - self._paused_wall)

    def _on_timer(self) -> None:
        if self.finished or self.paused:
            return
        wall_now = time.monotonic()
        if self._wall_start is None:
            if not self._subscribers_ready(wall_now):
                self._ready_since = None
                return
            # the count is the publisher's view; give the subscribers' side a moment to match as well,
            # or a volatile reader can miss the first samples
            self._ready_since = self._ready_since or wall_now
            if self.settings.wait_for_subscribers and wall_now - self._ready_since < MATCH_GRACE_S:
                return
            self._wall_start, self._cpu_start = wall_now, time.process_time()
            self._paused_wall = 0.0  # a pause before the start does not hold the sim clock back
        target = self._sim_target(wall_now)
        deadline = wall_now + CALLBACK_BUDGET_S
        while time.monotonic() < deadline and (target == float("inf") or self.stream.peek_time() <= target):
            if not self.flow.open(deadline):
                break  # the subscribers are catching up
            messages = self.stream.next()
            if not messages:
                break
            for _, topic, data in messages:
                self.pubs[topic.name].publish(data)
                self.flow.sent(topic.name, len(data))
        if self.stream.done:
            self._finish()

    def _finish(self) -> None:
        self.finished = True
        self._publish_status()
        self.get_logger().info(
            f"eruption done: {self.counts['bursts']} bursts, {self.counts['collisions']} collisions, "
            f"{self.counts['deposits']} deposits, sim time {self.timeline.last_time:.3f} s, streamed in "
            f"{time.monotonic() - self._wall_start:.2f} s ({time.process_time() - self._cpu_start:.2f} s CPU)")
        if self.settings.loop:
            self.pubs[topics.MARKERS.name].publish(conv.delete_all(self.timeline.last_time, self.settings.frame_id))
            self._start(self.seed + 1)

    # -- status and services ----------------------------------------------------------------------------
    def _achieved_rtf(self) -> float:
        if self._wall_start is None:
            return 0.0
        paused = self._paused_wall + (time.monotonic() - self._pause_began if self._pause_began else 0.0)
        wall = time.monotonic() - self._wall_start - paused
        return (self.timeline.last_time - self._sim_start) / wall if wall > 0 else 0.0

    def _publish_status(self) -> None:
        s = self.settings
        airborne = len(self.engine.airborne_state(self.timeline.last_time)[0])
        self.pubs[topics.STATUS.name].publish(EruptionStatus(
            header=conv.header(self.timeline.last_time, s.frame_id), scene=s.scene.name, seed=self.seed,
            particles_total=len(self.initial), airborne=int(airborne), deposited=self.counts["deposits"],
            collisions=self.counts["collisions"], bursts_done=self.counts["bursts"],
            bursts_total=len(self.initial.burst_times), events=self.engine.processed,
            sim_time=self.timeline.last_time, real_time_factor=self._achieved_rtf(),
            finished=self.finished, paused=self.paused))

    def _on_reset(self, request, response):
        self.pubs[topics.MARKERS.name].publish(conv.delete_all(self.timeline.last_time, self.settings.frame_id))
        self._start(self.seed)
        response.success, response.message = True, f"restarted with seed {self.seed}"
        return response

    def _on_pause(self, request, response):
        if request.data and not self.paused:
            self._pause_began = time.monotonic()
        elif not request.data and self.paused:
            self._paused_wall += time.monotonic() - self._pause_began
            self._pause_began = None
        self.paused = bool(request.data)
        self._publish_status()
        response.success, response.message = True, "paused" if self.paused else "running"
        return response


def main(argv: list[str], stop: StopRequest) -> int:
    """The node's process (started by ``lifecycle.eruption``, which installed ``stop``)."""
    init_ros(argv)
    if stop:  # stopped while starting up: nothing was published yet
        rclpy.try_shutdown()
        return 0
    try:
        with ros_errors():
            node = EruptionNode()
    except UserError:  # reported by lifecycle.run_process
        rclpy.try_shutdown()
        raise
    with node_session(node):
        while rclpy.ok() and not stop and not (node.finished and not node.settings.loop):
            rclpy.spin_once(node, timeout_sec=0.1)
        drain(node.publishers, stop, timeout_s=30.0)  # reliable subscribers get the tail before we go
    return 0


if __name__ == "__main__":
    from .lifecycle import eruption

    sys.exit(eruption())
