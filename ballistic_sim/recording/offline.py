"""An eruption written straight to MCAP, without DDS: the eruption node's messages, the same bytes.

Log and publish times are the messages' sim-time stamps (what the recorder writes for the same run),
so the file replays on /clock time exactly like a recording made through ROS. The stream's thread
builds the MCAP records (``mcap_writer``: a few microseconds a message); chunk compression, most of
the writing, runs on threads beside it, overlapping with encoding the next messages.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

from ..io.outputs import output_file
from ..ros import topics
from ..ros.conversions import to_ns
from ..ros.stream import EruptionStream, StreamConfig
from . import RUN_METADATA, run_metadata
from .bag import BagStats, BagWriter


@dataclass
class OfflineResult:
    stats: BagStats
    wall_time_s: float
    counts: dict


def record_offline(config: StreamConfig, target, compression: str = "zstd") -> OfflineResult:
    """The eruption to ``target`` (a path, or an OutputFile its command commits); a run that fails or is
    interrupted writes nothing (the temporary is removed), so the file always holds a whole eruption."""
    start = time.perf_counter()
    stream = EruptionStream(config)
    with output_file(target, "recording") as out, BagWriter(out, compression) as bag:
        last_t = ns = None
        for t, topic, data in stream.messages():
            if not bag.has_topic(topic.name):  # channels as the recorder makes them: at the first message
                bag.add_topic(topic.name, topic.type_name, [topic.qos])
            if topic is topics.SCENE:
                bag.add_metadata(RUN_METADATA, run_metadata(stream.scene_yaml, "offline"))
            if t != last_t:  # a tick's messages share their stamp
                last_t, ns = t, to_ns(t)
            bag.write(topic.name, ns, data)
        bag.close(complete=True, reason="the eruption finished")
    return OfflineResult(stats=bag.stats, wall_time_s=time.perf_counter() - start, counts=dict(stream.counts))
