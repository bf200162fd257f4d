"""Every topic the package publishes: name, message type and QoS, in one table.

The eruption node creates its publishers from it, the recorder subscribes from it, and the offline
recorder writes the same QoS into the MCAP channel metadata, so all three agree by construction.
"""
from __future__ import annotations

from dataclasses import dataclass

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, PointCloud2
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from ballistic_sim_msgs.msg import Burst, Collision, Collisions, Deposit, Deposits, EruptionStatus

from ..recording import EVENTS

# Events must all arrive (a missing deposit is a wrong hazard map): keep every sample until acknowledged.
EVENT_QOS = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
# Late joiners (RViz, the recorder) get the last value.
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
# High-rate state: reliable, with a history deep enough that a recorder beside a node running at full
# speed loses nothing (it only fills while a subscriber lags behind).
STREAM_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
# Thermal frames are ~600 kB: a shorter history bounds what a lagging subscriber can hold (~120 MB).
FRAME_QOS = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)


@dataclass(frozen=True)
class Topic:
    name: str
    type: type
    qos: QoSProfile
    deterministic: bool = True  # same scene and seed -> same messages (status depends on the wall clock)

    @property
    def type_name(self) -> str:
        """The ROS 2 type name, e.g. 'sensor_msgs/msg/PointCloud2' (the MCAP schema name)."""
        module = self.type.__module__.split(".")[0]
        return f"{module}/msg/{self.type.__name__}"


CLOCK = Topic("/clock", Clock, STREAM_QOS)
SCENE = Topic("/eruption/scene", String, LATCHED_QOS)
PARTICLES = Topic("/eruption/particles", PointCloud2, STREAM_QOS)
MARKERS = Topic("/eruption/markers", MarkerArray, STREAM_QOS)
BURSTS = Topic("/eruption/bursts", Burst, EVENT_QOS)
COLLISIONS = Topic("/eruption/collisions", Collision, EVENT_QOS)
DEPOSITS = Topic("/eruption/deposits", Deposit, EVENT_QOS)
# events:=batched: the same collisions and deposits, one message per state tick holding those since the
# tick before (a stream of 2e5 bombs has 3 million of them; each message costs the DDS ~0.1 ms)
COLLISION_BATCHES = Topic("/eruption/collision_batches", Collisions, EVENT_QOS)
DEPOSIT_BATCHES = Topic("/eruption/deposit_batches", Deposits, EVENT_QOS)
STATUS = Topic("/eruption/status", EruptionStatus, LATCHED_QOS, deterministic=False)
# only when the scene has a camera section: its frames at the camera's rate, in sim time
THERMAL_IMAGE = Topic("/thermal/image_raw", Image, FRAME_QOS)
THERMAL_INFO = Topic("/thermal/camera_info", CameraInfo, STREAM_QOS)

ERUPTION_TOPICS = (CLOCK, SCENE, PARTICLES, MARKERS, BURSTS, COLLISIONS, DEPOSITS, COLLISION_BATCHES,
                   DEPOSIT_BATCHES, STATUS, THERMAL_IMAGE, THERMAL_INFO)
BY_NAME = {t.name: t for t in ERUPTION_TOPICS}

BATCHES = {COLLISION_BATCHES.name: COLLISIONS, DEPOSIT_BATCHES.name: DEPOSITS}  # batch topic -> its elements' topic


def data_topics(camera: bool, publish_clock: bool, events: str) -> list[Topic]:
    """What a stream publishes beside the latched scene (and the node's status): the /clock unless
    switched off, the thermal camera's topics if the scene has a camera, the event topics of ``events``."""
    return [t for t in ERUPTION_TOPICS if t not in (SCENE, STATUS) and (publish_clock or t is not CLOCK)
            and (camera or t not in (THERMAL_IMAGE, THERMAL_INFO)) and t not in unused_event_topics(events)]


def unused_event_topics(events: str) -> tuple[Topic, Topic]:
    """The event topics a stream with this ``events`` setting does not publish."""
    if events not in EVENTS:
        raise ValueError(f"events must be one of {EVENTS}, got {events!r}")
    return (COLLISION_BATCHES, DEPOSIT_BATCHES) if events == "each" else (COLLISIONS, DEPOSITS)


def message_class(type_name: str) -> type:
    """'sensor_msgs/msg/Image' -> the Python message class (its package must be installed)."""
    import importlib

    parts = type_name.split("/")
    if len(parts) != 3 or parts[1] != "msg":
        raise ValueError(f"not a ROS 2 message type name: {type_name!r}")
    try:
        return getattr(importlib.import_module(f"{parts[0]}.msg"), parts[2])
    except (ImportError, AttributeError):
        raise ValueError(f"message type {type_name} is not installed here") from None
