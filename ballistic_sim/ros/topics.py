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

from ballistic_sim_msgs.msg import Burst, Collision, Deposit, EruptionStatus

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
STATUS = Topic("/eruption/status", EruptionStatus, LATCHED_QOS, deterministic=False)
# only when the scene has a camera section: its frames at the camera's rate, in sim time
THERMAL_IMAGE = Topic("/thermal/image_raw", Image, FRAME_QOS)
THERMAL_INFO = Topic("/thermal/camera_info", CameraInfo, STREAM_QOS)

ERUPTION_TOPICS = (CLOCK, SCENE, PARTICLES, MARKERS, BURSTS, COLLISIONS, DEPOSITS, STATUS, THERMAL_IMAGE,
                   THERMAL_INFO)
BY_NAME = {t.name: t for t in ERUPTION_TOPICS}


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
