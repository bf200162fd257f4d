"""Open an MCAP recording, say whether it can be trusted, and read it.

*Intact* means: the summary is there, every CRC the file carries matches (each chunk's, the data
section's and the summary's), every record parses, and each channel holds as many messages as the
summary's statistics say. `Recording` checks that when it opens a file, in one pass that decompresses
every chunk (0.27 s for the 17 MB Table 2 recording; about as long as reading its messages once): the
file is read in order on the calling thread (the data section's CRC, every record outside the chunks),
and each chunk is decompressed, CRC-checked and broken into its records on a thread pool (zstandard, lz4
and zlib release the GIL), a few chunks in flight, their verdicts taken in file order, so the first damage
reported is the one a reader in file order meets first.
*Complete* means: the writer's ``completion`` record says everything was written (an eruption recorded
to its end, a whole import); files from other writers have no such record and are taken as they are.

Commands refuse a damaged or incomplete recording (``require``, one line, exit 2) unless the user asks
for what can be recovered (``--allow-damaged``): then the messages are those of the records before the
first damaged one, each topic's count says how many of how many were recovered, and a warning says so.
"""
from __future__ import annotations

import os
import struct
import zlib
from collections import Counter, deque
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

from mcap.exceptions import EndOfFile
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from . import COMPLETION_METADATA, RecordingError

MAGIC = b"\x89MCAP0\r\n"
_FOOTER = struct.Struct("<BQQQI")  # opcode, record length, summary_start, summary_offset_start, summary_crc
CHECK_THREADS = max(1, min(4, os.cpu_count() or 1))  # chunks decompressed and checked at once (_check_records)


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
    count: int  # messages readable (for a damaged file: recovered)
    expected: int | None = None  # what the summary's statistics promise, when there is a summary


def message_type_name(cls) -> str:
    """``sensor_msgs/msg/Image`` for rclpy's ``sensor_msgs.msg.Image`` class."""
    return f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"


class Recording:
    def __init__(self, path):
        self.path = Path(path)
        try:
            self._file = open(self.path, "rb")
        except OSError as e:
            raise RecordingError(f"cannot read {self.path}: {e.strerror}") from None
        try:
            self._open()
        except BaseException:
            self._file.close()
            raise

    def _open(self) -> None:
        if self.path.is_dir():
            raise RecordingError(f"{self.path} is a folder, not an MCAP file")
        if self._file.read(len(MAGIC)) != MAGIC:
            raise RecordingError(f"{self.path} is not an MCAP file (no MCAP magic at the start)")
        self._messages: list | None = None  # only for a damaged file: the recovered messages
        try:
            self._file.seek(0)
            summary = SeekingReader(self._file).get_summary()
        except Exception:  # noqa: BLE001 - any damage at the end means: no usable summary
            summary = None
        if summary is None:
            stopped_by = self._scan(None)
            self.problem = ("damaged: truncated (no summary at the end: its writer was killed, or the copy was cut "
                            "short)" + (f"; recovered the records before {stopped_by}" if stopped_by else ""))
            return
        self.problem = self._verify(summary)
        if self.problem is None:
            self._from_summary(summary)
        else:
            self._scan(summary)

    # -- checking ------------------------------------------------------------------------------------
    def _verify(self, summary) -> str | None:
        """None when the whole file checks out, else what is wrong with it."""
        problem = self._summary_crc()
        if problem:
            return problem
        problem, counts = self._check_records()
        if problem:
            return problem
        stats = summary.statistics
        if stats is not None:
            promised = {cid: n for cid, n in stats.channel_message_counts.items() if n}
            if dict(counts) != promised or sum(counts.values()) != stats.message_count:
                return (f"damaged: its chunks hold {sum(counts.values())} messages, its statistics say "
                        f"{stats.message_count}")
        return None

    def _check_records(self) -> tuple[str | None, Counter]:
        """Every record read in file order (the data section's CRC, the records' structure) and every chunk
        decompressed and CRC-checked on the pool, a few in flight, their verdicts taken in file order: the
        first damage a reader in file order meets (or None), and the messages per channel id."""
        counts: Counter = Counter()
        self._file.seek(0)
        with ThreadPoolExecutor(CHECK_THREADS, thread_name_prefix="mcap-check") as pool:
            chunks: deque = deque()  # the chunks being checked, in file order

            def settle(in_flight: int) -> str | None:
                """Count the oldest chunks' messages until ``in_flight`` remain; the first damage, if any."""
                while len(chunks) > in_flight:
                    try:
                        records = chunks.popleft().result()
                    except Exception as e:  # noqa: BLE001 - CRC, decompression, record errors: all mean damage
                        return f"damaged: {_why(e)}"
                    for record in records:
                        if isinstance(record, Message):
                            counts[record.channel_id] += 1
                return None

            problem = None
            try:
                for record in StreamReader(self._file, validate_crcs=True, emit_chunks=True).records:
                    if isinstance(record, Chunk):
                        chunks.append(pool.submit(breakup_chunk, record, True))
                        problem = settle(2 * CHECK_THREADS)
                    elif isinstance(record, Message):
                        counts[record.channel_id] += 1
                    if problem:
                        break
                else:
                    problem = settle(0)
            except Exception as e:  # noqa: BLE001 - as above
                problem = settle(0) or f"damaged: {_why(e)}"  # a damaged chunk before this point comes first
            for f in chunks:
                f.cancel()
        return problem, counts

    def _summary_crc(self) -> str | None:
        size = self._file.seek(0, 2)
        if size < len(MAGIC) + _FOOTER.size + len(MAGIC):
            return "damaged: too short for a footer"
        self._file.seek(size - len(MAGIC) - _FOOTER.size)
        _, _, summary_start, _, crc = _FOOTER.unpack(self._file.read(_FOOTER.size))
        if crc == 0 or summary_start == 0:
            return None  # written without a summary CRC
        if not len(MAGIC) <= summary_start < size:
            return "damaged: the footer points outside the file"
        self._file.seek(summary_start)
        covered = self._file.read(size - len(MAGIC) - 4 - summary_start)  # up to the CRC field itself
        return None if zlib.crc32(covered) == crc else "damaged: the summary's CRC does not match"

    # -- what is in the file -------------------------------------------------------------------------
    def _from_summary(self, s) -> None:
        counts = s.statistics.channel_message_counts if s.statistics else {}
        self.topics = {}
        for cid, ch in sorted(s.channels.items()):
            schema = s.schemas.get(ch.schema_id)
            n = counts.get(cid, 0)
            self.topics[ch.topic] = TopicInfo(ch.topic, schema.name if schema else "", ch.message_encoding,
                                              dict(ch.metadata), n, n)
        self.start_ns = s.statistics.message_start_time if s.statistics else 0
        self.end_ns = s.statistics.message_end_time if s.statistics else 0
        self._file.seek(0)
        self.metadata = {m.name: dict(m.metadata) for m in SeekingReader(self._file).iter_metadata()}

    def _scan(self, summary) -> str | None:
        """The records before the first damaged one; keeps their messages (the file is damaged).
        Returns what stopped the scan (None: the end of the file)."""
        schemas, channels, counts = {}, {}, Counter()
        self.metadata, self._messages, stopped_by = {}, [], None
        self._file.seek(0)
        try:
            for record in StreamReader(self._file, validate_crcs=True).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Metadata):
                    self.metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Message) and record.channel_id in channels:
                    counts[record.channel_id] += 1
                    self._messages.append(record)
        except Exception as e:  # noqa: BLE001 - the first damaged record ends the recovery
            stopped_by = _why(e)
        promised = summary.statistics.channel_message_counts if summary and summary.statistics else None
        self.topics = {}
        for cid, ch in sorted(channels.items()):
            schema = schemas.get(ch.schema_id)
            self.topics[ch.topic] = TopicInfo(ch.topic, schema.name if schema else "", ch.message_encoding,
                                              dict(ch.metadata), counts[cid],
                                              promised.get(cid, 0) if promised is not None else None)
        self._channels = {cid: ch.topic for cid, ch in channels.items()}
        self._messages.sort(key=lambda m: m.log_time)  # stable: file order among equal times
        times = [m.log_time for m in self._messages]
        self.start_ns, self.end_ns = (times[0], times[-1]) if times else (0, 0)
        return stopped_by

    @property
    def intact(self) -> bool:
        return self.problem is None

    @property
    def completion(self) -> dict | None:
        """The writer's ``completion`` record (``complete``, ``reason``, ``last_time_s``), if it wrote one."""
        return self.metadata.get(COMPLETION_METADATA)

    @property
    def complete(self) -> bool | None:
        """True/False as the writer recorded it; None for a file without a completion record."""
        c = self.completion
        return None if c is None else c.get("complete") == "true"

    @property
    def trouble(self) -> str | None:
        """Why the recording cannot be used as it is (damaged or incomplete), or None."""
        if self.problem is not None:
            return self.problem
        if self.complete is False:
            return f"incomplete: {self.completion.get('reason') or 'its writer marked it so'}"
        return None

    def require(self, allow_damaged: bool = False, warn=None) -> None:
        """Refuse a damaged or incomplete recording; with ``allow_damaged``, ``warn`` and go on."""
        trouble = self.trouble
        if trouble is None:
            return
        if not allow_damaged:
            raise RecordingError(f"{self.path} is {trouble}; --allow-damaged uses what it holds")
        if warn is not None:
            warn(f"warning: {self.path} is {trouble}; using the {self.missing_note()}")

    def missing_note(self) -> str:
        """``812 of 1603 messages recovered`` (or just the count when nothing says how many there were)."""
        n = self.message_count
        expected = [t.expected for t in self.topics.values()]
        if self.problem is not None and expected and None not in expected:
            return f"{n} of {sum(expected)} messages recovered"
        return f"{n} messages it holds"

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
        reader = SeekingReader(self._file, validate_crcs=True)
        try:
            for schema, channel, m in reader.iter_messages(topics=sorted(wanted), log_time_order=True):
                yield RecordedMessage(channel.topic, schema.name if schema else "", m.log_time, m.publish_time,
                                      m.data)
        except Exception as e:  # noqa: BLE001 - the file changed since it was checked
            raise RecordingError(f"{self.path}: damaged while being read ({_why(e)})") from None

    def decode(self, m: RecordedMessage, cls):
        """``m`` as a ``cls`` message; another type, another encoding or bytes that do not deserialise
        are one line naming the file, topic and time."""
        from rclpy.serialization import deserialize_message

        want = message_type_name(cls)
        self.expect_type(m, want)
        try:
            return deserialize_message(m.data, cls)
        except Exception as e:  # noqa: BLE001 - rclpy raises RMWError, TypeError, ... for garbage
            raise RecordingError(f"{self.path}: the {m.topic} message at {m.log_time * 1e-9:.3f} s cannot be "
                                 f"decoded as {want} ({_why(e)})") from None

    def expect_type(self, m: RecordedMessage, want: str) -> None:
        """``m`` is a CDR message of type ``want`` (``sensor_msgs/msg/Image``), or one line naming the
        file and topic (for readers of the raw bytes as for ``decode``)."""
        encoding = self.topics[m.topic].encoding
        if m.type_name != want or encoding != "cdr":
            raise RecordingError(f"{self.path}: {m.topic} holds {m.type_name or 'untyped'} ({encoding or 'no'} "
                                 f"encoding) messages; expected {want} (cdr)")

    def close(self) -> None:
        self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def open_recording(path, allow_damaged: bool = False, warn=None) -> Recording:
    """A recording that commands may use: intact and complete, or (``allow_damaged``) whatever can be
    recovered, with a warning."""
    rec = Recording(path)
    try:
        rec.require(allow_damaged, warn)
    except BaseException:
        rec.close()
        raise
    return rec


def _why(e: Exception) -> str:
    if isinstance(e, EndOfFile):
        return "the end of the file, cut short"
    text = " ".join(str(e).split()) or type(e).__name__
    return text if len(text) < 160 else text[:157] + "..."
