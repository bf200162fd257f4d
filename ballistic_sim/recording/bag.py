"""Write MCAP files as rosbag2 (Jazzy) writes them.

Profile `ros2`; one `ros2msg` schema per message type holding the complete definition text; `cdr`
channels with `offered_qos_profiles` (rosbag2 metadata version 9) and `topic_type_hash`; chunked,
indexed, with Statistics, summary offsets and CRCs of every chunk, the data section and the summary;
zstd by default; the bytes are those of the mcap library's ``Writer`` (``mcap_writer``: the same records,
built in bulk, chunks compressed on threads beside the caller's). On close a `completion` record (did
the writer write everything: an eruption to its end), a `rosbag2` metadata record (what `ros2 bag info`
reads) and, from the writers, a `ballistic_sim` record (the resolved scene and seed) are written. The
file is an `OutputFile` (``io.outputs``): a temporary beside the target until its command commits it.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import yaml

from .. import __version__
from ..io.outputs import OutputError
from . import COMPLETION_METADATA, COMPRESSIONS, RecordingError
from .mcap_writer import McapWriter
from .msgdefs import DefinitionNotFound, full_text
from .qos import offered_qos_yaml, profile_dict

MCAP_COMPRESSION = dict(zip(COMPRESSIONS, ("zstd", "lz4", "")))  # as the Chunk records name them
ROSBAG2_METADATA_VERSION = 9


@dataclass
class _Channel:
    id: int
    topic: str
    type_name: str
    qos: list
    count: int = 0


@dataclass
class BagStats:
    messages: int = 0
    bytes: int = 0
    start_ns: int | None = None
    end_ns: int | None = None
    per_topic: dict = field(default_factory=dict)
    out_of_order: int = 0  # messages whose log time is earlier than one already written


class BagWriter:
    """``bag = BagWriter(out); bag.add_topic(...); bag.write(topic, t_ns, data); bag.close(complete, reason)``
    (or ``with BagWriter(out) as bag:``, closed as complete when the block ends without an error)."""

    def __init__(self, out, compression: str = "zstd", chunk_size: int = 1 << 20):
        if compression not in COMPRESSIONS:
            raise RecordingError(f"unknown compression {compression!r}: choose one of {', '.join(COMPRESSIONS)}")
        self.name = out.target.name
        self._file = out.open()
        self._writer = McapWriter(self._file, chunk_size, MCAP_COMPRESSION[compression])
        self.compression = compression
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, _Channel] = {}
        self.stats = BagStats()
        self._closed = False
        self._writer.start(profile="ros2", library=f"ballistic_sim {__version__}")

    def add_topic(self, topic: str, type_name: str, qos_profiles: list) -> None:
        if topic in self._channels:
            return
        if type_name not in self._schemas:
            try:
                text = full_text(type_name)
            except DefinitionNotFound as e:
                raise RecordingError(f"topic {topic}: {e}") from None
            self._schemas[type_name] = self._writer.register_schema(name=type_name, encoding="ros2msg",
                                                                    data=text.encode())
        metadata = {"offered_qos_profiles": offered_qos_yaml(qos_profiles), "topic_type_hash": ""}
        cid = self._writer.register_channel(topic=topic, message_encoding="cdr", schema_id=self._schemas[type_name],
                                            metadata=metadata)
        self._channels[topic] = _Channel(cid, topic, type_name, list(qos_profiles))

    def has_topic(self, topic: str) -> bool:
        return topic in self._channels

    def write(self, topic: str, log_time_ns: int, data: bytes, publish_time_ns: int | None = None) -> None:
        ch = self._channels[topic]
        s = self.stats
        if s.end_ns is None:
            s.start_ns = s.end_ns = log_time_ns
        elif log_time_ns >= s.end_ns:
            s.end_ns = log_time_ns
        else:
            s.out_of_order += 1
            s.start_ns = min(s.start_ns, log_time_ns)
        self._writer.add_message(ch.id, log_time_ns, data, log_time_ns if publish_time_ns is None else publish_time_ns,
                                 ch.count)
        ch.count += 1
        s.messages += 1
        s.bytes += len(data)

    def add_metadata(self, name: str, data: dict) -> None:
        """A named MCAP metadata record (string values), written now, behind the chunks still compressing:
        a truncated file still has it."""
        self._writer.add_metadata(name, {k: str(v) for k, v in data.items()})

    def _rosbag2_metadata(self) -> str:
        s = self.stats
        start = s.start_ns or 0
        topics = [{"topic_metadata": {"name": c.topic, "type": c.type_name, "serialization_format": "cdr",
                                      "offered_qos_profiles": [profile_dict(p) for p in c.qos],
                                      "type_description_hash": ""},
                   "message_count": c.count} for c in self._channels.values()]
        duration = (s.end_ns - start) if s.end_ns is not None else 0
        info = {
            "version": ROSBAG2_METADATA_VERSION, "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration}, "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": s.messages, "topics_with_message_count": topics,
            "compression_format": "", "compression_mode": "", "relative_file_paths": [self.name],
            "files": [{"path": self.name, "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": {"nanoseconds": duration}, "message_count": s.messages}],
            "custom_data": {}, "ros_distro": "jazzy",
        }
        return yaml.safe_dump(info, sort_keys=False)

    def close(self, complete: bool = True, reason: str = "written in full") -> BagStats:
        """Write the completion record (``complete``: did the writer write everything it meant to;
        ``reason`` says what, or why not), the summary (indexes, statistics, metadata) and close; safe to
        call twice."""
        if self._closed:
            return self.stats
        self._closed = True
        for c in self._channels.values():
            self.stats.per_topic[c.topic] = c.count
        end = self.stats.end_ns
        try:
            self.add_metadata(COMPLETION_METADATA, {"complete": "true" if complete else "false", "reason": reason,
                                                    "last_time_s": "" if end is None else repr(end * 1e-9)})
            self._writer.add_metadata("rosbag2", {"serialized_metadata": self._rosbag2_metadata()})
            self._writer.finish()
        except BaseException:
            self._writer.abort()
            raise
        self._file.close()
        return self.stats

    def abort(self) -> None:
        """Stop without finishing the file (its command discards it)."""
        self._closed = True
        self._writer.abort()
        try:
            self._file.close()
        except OutputError:  # the disk that failed the write fails the close too
            pass

    def __enter__(self):
        return self

    def __exit__(self, exc_type, *exc):
        if exc_type is None:
            self.close()
        else:
            self.abort()
        return False
