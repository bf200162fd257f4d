"""QoS profiles <-> the `offered_qos_profiles` YAML of rosbag2 metadata version 9 (Jazzy).

Jazzy writes policies as words (keep_last, reliable, transient_local, automatic) and durations as
{sec, nsec}; older bags used integers. Replay reads both.
"""
from __future__ import annotations

import yaml
from rclpy.duration import Duration
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                       ReliabilityPolicy)

_NAMES = {
    "history": (HistoryPolicy, {HistoryPolicy.KEEP_LAST: "keep_last", HistoryPolicy.KEEP_ALL: "keep_all",
                                HistoryPolicy.SYSTEM_DEFAULT: "system_default", HistoryPolicy.UNKNOWN: "unknown"}),
    "reliability": (ReliabilityPolicy, {ReliabilityPolicy.RELIABLE: "reliable",
                                        ReliabilityPolicy.BEST_EFFORT: "best_effort",
                                        ReliabilityPolicy.SYSTEM_DEFAULT: "system_default",
                                        ReliabilityPolicy.UNKNOWN: "unknown"}),
    "durability": (DurabilityPolicy, {DurabilityPolicy.VOLATILE: "volatile",
                                      DurabilityPolicy.TRANSIENT_LOCAL: "transient_local",
                                      DurabilityPolicy.SYSTEM_DEFAULT: "system_default",
                                      DurabilityPolicy.UNKNOWN: "unknown"}),
    "liveliness": (LivelinessPolicy, {LivelinessPolicy.AUTOMATIC: "automatic",
                                      LivelinessPolicy.MANUAL_BY_TOPIC: "manual_by_topic",
                                      LivelinessPolicy.SYSTEM_DEFAULT: "system_default",
                                      LivelinessPolicy.UNKNOWN: "unknown"}),
}
_DURATIONS = ("deadline", "lifespan", "liveliness_lease_duration")


def _duration(d: Duration) -> dict:
    ns = d.nanoseconds
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def profile_dict(p: QoSProfile) -> dict:
    return {
        "history": _NAMES["history"][1][p.history], "depth": int(p.depth),
        "reliability": _NAMES["reliability"][1][p.reliability],
        "durability": _NAMES["durability"][1][p.durability],
        "deadline": _duration(p.deadline), "lifespan": _duration(p.lifespan),
        "liveliness": _NAMES["liveliness"][1][p.liveliness],
        "liveliness_lease_duration": _duration(p.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": bool(p.avoid_ros_namespace_conventions),
    }


def offered_qos_yaml(profiles: list[QoSProfile]) -> str:
    return yaml.safe_dump([profile_dict(p) for p in profiles], sort_keys=False)


def _policy(kind: str, value):
    enum, names = _NAMES[kind]
    if isinstance(value, int):
        return enum(value)
    for member, name in names.items():
        if name == value:
            return member
    raise ValueError(f"unknown {kind} policy {value!r}")


def parse_offered_qos(text: str) -> list[QoSProfile]:
    """The profiles in a channel's offered_qos_profiles (words or integers); [] when empty."""
    out = []
    for d in yaml.safe_load(text or "[]") or []:
        history = _policy("history", d.get("history", "keep_last"))
        if history not in (HistoryPolicy.KEEP_LAST, HistoryPolicy.KEEP_ALL):
            history = HistoryPolicy.KEEP_LAST
        out.append(QoSProfile(
            history=history, depth=max(1, int(d.get("depth", 10) or 10)),
            reliability=_policy("reliability", d.get("reliability", "reliable")),
            durability=_policy("durability", d.get("durability", "volatile"))))
    return out
