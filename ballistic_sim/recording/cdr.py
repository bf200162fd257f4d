"""The sim-time stamp of a serialised message, read from its CDR bytes without deserialising.

The recorder files every message under its own stamp (not its arrival time) so that a recording made
through DDS carries the same log times as the offline one. Deserialising a MarkerArray just to read
a stamp would cost milliseconds; the stamp sits at a fixed offset for the types published here.
"""
from __future__ import annotations

import struct

_TIME = struct.Struct("<iI")  # builtin_interfaces/Time: int32 sec, uint32 nanosec (little-endian CDR)
_COUNT = struct.Struct("<I")
ENCAPSULATION = 4  # CDR header: representation id (2 bytes) + options (2 bytes)

# type -> byte offset of the first builtin_interfaces/Time, counted from the start of the payload
STAMP_FIRST = {"rosgraph_msgs/msg/Clock", "sensor_msgs/msg/PointCloud2", "sensor_msgs/msg/Image",
               "sensor_msgs/msg/CameraInfo", "ballistic_sim_msgs/msg/Burst", "ballistic_sim_msgs/msg/Collision",
               "ballistic_sim_msgs/msg/Deposit", "ballistic_sim_msgs/msg/Collisions",
               "ballistic_sim_msgs/msg/Deposits", "ballistic_sim_msgs/msg/EruptionStatus",
               "ballistic_sim_msgs/msg/Tracks"}


def stamp_ns(type_name: str, data: bytes) -> int | None:
    """Stamp in ns, or None for a type without one (or an empty MarkerArray)."""
    if data[1:2] != b"\x01":  # only little-endian plain CDR is published by the rmw here
        return None
    if type_name in STAMP_FIRST:
        offset = ENCAPSULATION
    elif type_name == "visualization_msgs/msg/MarkerArray":  # uint32 length, then markers[0].header
        if len(data) < 16 or _COUNT.unpack_from(data, ENCAPSULATION)[0] == 0:
            return None
        offset = ENCAPSULATION + 4
    else:
        return None
    sec, nanosec = _TIME.unpack_from(data, offset)
    return sec * 1_000_000_000 + nanosec
