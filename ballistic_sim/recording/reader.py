"""Open an MCAP recording for info, replay and conversion, also when it is truncated or damaged.

An intact file is read through its summary (indexes, statistics) in log-time order. A file without
a readable summary (the recorder was killed, the copy was cut short) is scanned from the start up to
the first damaged record: everything before it is recovered, and ``problem`` says what stopped it.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

from mcap.reader import SeekingReader
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from . import RecordingError

MAGIC = b"\x89MCAP0\r\n"


@dataclass(frozen=True)
class RecordedMessage:
    topic: str
    type_name: str
    log_time: int  # ns
    publish_time: int
    data: bytes


@dataclass(frozen=True)
class TopicInfo:
    name: str
    type_name: str
    encoding: str
    metadata: dict
    count: int


class Recording:
    def __init__(self, path):
        self.path = Path(path)
        try:
            self._file = open(self.path, "rb")
        except OSError as e:
            raise RecordingError(f"cannot read {self.path}: {e.strerror}") from None
        if self._file.read(len(MAGIC)) != MAGIC:
            self._file.close()
            raise RecordingError(f"{self.path} is not an MCAP file (no MCAP magic at the start)")
        self.problem: str | None = None
        self._summary = None
        try:
            self._file.seek(0)
            self._summary = SeekingReader(self._file).get_summary()
        except Exception:  # noqa: BLE001 - any damage at the end means: scan instead
            pass
        if self._summary is None:
            self.problem = "no summary at the end of the file (it is truncated, or its recorder never closed it)"
            self._scan()
        else:
            self._from_summary()

    # -- what is in the file -------------------------------------------------------------------------
    def _from_summary(self) -> None:
        s = self._summary
        counts = s.statistics.channel_message_counts if s.statistics else {}
        self.topics = {}
        for cid, ch in sorted(s.channels.items()):
            schema = s.schemas.get(ch.schema_id)
            self.topics[ch.topic] = TopicInfo(ch.topic, schema.name if schema else "", ch.message_encoding,
                                              dict(ch.metadata), counts.get(cid, 0))
        self.start_ns = s.statistics.message_start_time if s.statistics else 0
        self.end_ns = s.statistics.message_end_time if s.statistics else 0
        self.metadata = {}
        reader = SeekingReader(self._file)
        try:
            for m in reader.iter_metadata():
                self.metadata[m.name] = dict(m.metadata)
        except Exception as e:  # noqa: BLE001
            self.problem = f"metadata unreadable ({_why(e)})"
        self._messages = None

    def _scan(self) -> None:
        """One pass over the records that can be read; keeps the messages (the file is damaged)."""
        schemas, channels, counts = {}, {}, {}
        self.metadata, self._messages = {}, []
        self._file.seek(0)
        try:
            for record in StreamReader(self._file, skip_magic=False).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Metadata):
                    self.metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Message) and record.channel_id in channels:
                    counts[record.channel_id] = counts.get(record.channel_id, 0) + 1
                    self._messages.append(record)
        except Exception as e:  # noqa: BLE001 - the first damaged record ends the recovery
            self.problem += f"; recovered everything before a damaged or missing record ({_why(e)})"
        self.topics = {}
        for cid, ch in sorted(channels.items()):
            schema = schemas.get(ch.schema_id)
            self.topics[ch.topic] = TopicInfo(ch.topic, schema.name if schema else "", ch.message_encoding,
                                              dict(ch.metadata), counts.get(cid, 0))
        self._channels = {cid: ch.topic for cid, ch in channels.items()}
        self._messages.sort(key=lambda m: m.log_time)  # stable: file order among equal times
        times = [m.log_time for m in self._messages]
        self.start_ns, self.end_ns = (times[0], times[-1]) if times else (0, 0)

    @property
    def intact(self) -> bool:
        return self.problem is None

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self.topics.values())

    # -- messages ------------------------------------------------------------------------------------
    def messages(self, topics: list[str] | None = None) -> Iterator[RecordedMessage]:
        """Messages in log-time order, optionally of some topics only."""
        wanted = set(self.topics) if topics is None else set(topics)
        if self._messages is not None:
            for m in self._messages:
                topic = self._channels[m.channel_id]
                if topic in wanted:
                    yield RecordedMessage(topic, self.topics[topic].type_name, m.log_time, m.publish_time, m.data)
            return
        self._file.seek(0)
        reader = SeekingReader(self._file)
        try:
            for schema, channel, m in reader.iter_messages(topics=sorted(wanted), log_time_order=True):
                yield RecordedMessage(channel.topic, schema.name if schema else "", m.log_time, m.publish_time,
                                      m.data)
        except Exception as e:  # noqa: BLE001 - CRC, decompression, record errors: all mean damage
            self.problem = f"stopped at a damaged chunk ({_why(e)})"
            raise RecordingError(f"{self.path}: {self.problem}") from None

    def close(self) -> None:
        self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def _why(e: Exception) -> str:
    text = str(e).strip() or type(e).__name__
    return text if len(text) < 160 else text[:157] + "..."
