"""The file that the mcap library's ``Writer`` writes, byte for byte, with its chunks compressed on
threads beside the caller's and its message records built in bulk.

``mcap.writer.Writer`` builds every message record field by field in a ``BytesIO`` (a dataclass, five
``struct.pack`` calls and a seek back per message), copies each chunk out of it and into the next
buffer, and compresses on the caller's thread. Here a message record is one ``struct.pack`` of its
31-byte head, a chunk is one ``b"".join`` of heads and payloads (the payloads' one copy), and its
compression and CRC (zstandard, lz4 and zlib run without the GIL) go to a thread pool while the caller
builds the next chunk; chunks reach the file in order, each once it is compressed, at most
``2 * threads`` of them waiting (the memory of a few chunks, O(bombs airborne)). Message records,
message indexes and chunk record heads are packed here; every other record (header, schemas, channels,
metadata, data end, the summary with its indexes, statistics and offsets, the footer) by the mcap
library's own record classes; the order, the chunk boundaries, the compression calls and every CRC are
its ``Writer``'s (chunked, all indexes, statistics, summary offsets, chunk and data-section CRCs).
tests/test_mcap_writer.py holds the two to the same bytes.
"""
from __future__ import annotations

import os
import struct
import threading
import zlib
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor

import numpy as np
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (Channel, ChunkIndex, DataEnd, Footer, Header, Metadata, MetadataIndex, Schema, Statistics,
                          SummaryOffset)
from mcap.writer import MCAP0_MAGIC

_MESSAGE = struct.Struct("<BQHIQQ")  # opcode, record length, channel id, sequence, log time, publish time
_MESSAGE_HEAD = _MESSAGE.size - 9  # the record's fields before the payload
_CHUNK = struct.Struct("<BQQQQI")  # opcode, length, start time, end time, uncompressed size, uncompressed CRC
_INDEX = struct.Struct("<BQHI")  # opcode, record length, channel id, byte length of the (time, offset) pairs
_FOOTER = struct.Struct("<BQQQ")  # what the summary CRC covers of the footer


def compressor(compression: str):
    """``data -> bytes`` exactly as mcap's ``Writer`` compresses a chunk ("zstd", "lz4", "" for none)."""
    if compression == "zstd":
        import zstandard

        local = threading.local()

        def compress(data: bytes) -> bytes:
            # zstandard.compress at its level 3, with a context per thread kept (one per call costs ~10 %)
            c = getattr(local, "c", None)
            if c is None:
                c = local.c = zstandard.ZstdCompressor(level=3)
            return c.compress(data)
        return compress
    if compression == "lz4":
        import lz4.frame
        return lz4.frame.compress
    if compression == "":
        return None
    raise ValueError(f"unknown chunk compression {compression!r}")


def default_threads() -> int:
    """Compression threads: one per CPU, at most four (on 2 CPUs a thermal recording's zstd, half its
    CPU, is otherwise its critical path; the threads wait whenever the caller has nothing to compress)."""
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    return max(1, min(4, cpus))


def _pack_chunk(compress, data: bytes) -> tuple[int, bytes]:
    """(CRC of the chunk's records ``data``, the chunk's data as written: compressed, or ``data``)."""
    body = compress(data) if compress is not None else data
    return zlib.crc32(data), body


class McapWriter:
    """``mcap.writer.Writer``'s interface (``start``, ``register_schema``, ``register_channel``,
    ``add_message``, ``add_metadata``, ``finish``) for a chunked file with every index, statistics,
    summary offsets and CRCs; ``compression`` is "zstd", "lz4" or "" (none); ``threads`` compress
    (0: on the caller's thread). ``abort`` stops without finishing the file."""

    def __init__(self, stream, chunk_size: int = 1 << 20, compression: str = "zstd", threads: int | None = None):
        self._stream = stream
        self._chunk_size = chunk_size
        self._compression = compression
        self._compress = compressor(compression)
        threads = default_threads() if threads is None else threads
        self._pool = ThreadPoolExecutor(threads, thread_name_prefix="mcap-chunks") if threads else None
        self._max_waiting = 2 * threads
        self._waiting: deque = deque()  # chunks being compressed, and the records after them, in file order
        self._offset = 0  # bytes written so far (the stream starts empty)
        self._data_crc = 0
        self._schemas: dict[int, Schema] = {}
        self._channels: dict[int, Channel] = {}
        self._chunk_indexes: list[ChunkIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._message_counts: dict[int, int] = {}  # per channel, in the order of their first message
        self._messages = 0
        self._start_time = self._end_time = 0
        self._metadata_count = 0
        self._new_chunk()

    # -- the records mcap's Writer writes as they come -------------------------------------------------
    def start(self, profile: str = "", library: str = "") -> None:
        self._write(MCAP0_MAGIC)
        self._write(_record(Header(profile, library)))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema = Schema(id=len(self._schemas) + 1, data=data, encoding=encoding, name=name)
        self._schemas[schema.id] = schema
        self._add_to_chunk(_record(schema))
        return schema.id

    def register_channel(self, topic: str, message_encoding: str, schema_id: int, metadata=None) -> int:
        channel = Channel(id=len(self._channels) + 1, topic=topic, message_encoding=message_encoding,
                          schema_id=schema_id, metadata=dict(metadata or {}))
        self._channels[channel.id] = channel
        self._add_to_chunk(_record(channel))
        return channel.id

    def add_metadata(self, name: str, data: dict) -> None:
        """Written now, before the chunk in progress (as mcap's Writer writes it)."""
        self._metadata_count += 1
        self._waiting.append((name, _record(Metadata(name=name, metadata=data))))
        self._drain()

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int, sequence: int = 0) -> None:
        if self._messages == 0 or log_time < self._start_time:
            self._start_time = log_time
        if log_time > self._end_time:
            self._end_time = log_time
        self._message_counts[channel_id] = self._message_counts.get(channel_id, 0) + 1
        self._messages += 1
        if self._in_chunk == 0 or log_time < self._chunk_start:
            self._chunk_start = log_time
        if log_time > self._chunk_end:
            self._chunk_end = log_time
        index = self._index.get(channel_id)
        if index is None:
            index = self._index[channel_id] = []
        index += (log_time, self._chunk_bytes)
        self._in_chunk += 1
        self._parts += (_MESSAGE.pack(Opcode.MESSAGE, _MESSAGE_HEAD + len(data), channel_id, sequence, log_time,
                                      publish_time), data)
        self._chunk_bytes += _MESSAGE.size + len(data)
        if self._chunk_bytes > self._chunk_size:
            self._end_chunk()

    # -- chunks ------------------------------------------------------------------------------------------
    def _new_chunk(self) -> None:
        self._parts: list = []
        self._chunk_bytes = 0
        self._in_chunk = 0
        self._chunk_start = self._chunk_end = 0
        self._index: dict[int, list] = {}  # channel -> [log time, offset in the chunk, ...]

    def _add_to_chunk(self, record: bytes) -> None:
        self._parts.append(record)
        self._chunk_bytes += len(record)
        if self._chunk_bytes > self._chunk_size:
            self._end_chunk()

    def _end_chunk(self) -> None:
        """Hand the chunk to compression (a chunk without messages stays open, as in mcap's Writer)."""
        if self._in_chunk == 0:
            return
        data = b"".join(self._parts)
        job = (self._pool.submit(_pack_chunk, self._compress, data) if self._pool is not None
               else _pack_chunk(self._compress, data))
        self._waiting.append((job, len(data), self._chunk_start, self._chunk_end, self._index))
        self._new_chunk()
        self._drain()

    def _drain(self, everything: bool = False) -> None:
        """Write what waits, in order: each chunk once compressed, waiting for the first when too many do."""
        waiting = self._waiting
        while waiting:
            job = waiting[0][0]
            if isinstance(job, Future) and not job.done() and not everything and len(waiting) <= self._max_waiting:
                return
            item = waiting.popleft()
            if isinstance(item[0], str):
                name, record = item
                self._metadata_indexes.append(MetadataIndex(offset=self._offset, length=len(record), name=name))
                self._write(record)
            else:
                self._write_chunk(*item)

    def _write_chunk(self, job, size: int, start: int, end: int, index: dict) -> None:
        crc, body = job.result() if isinstance(job, Future) else job
        compression = self._compression.encode()
        head = (_CHUNK.pack(Opcode.CHUNK, 8 + 8 + 8 + 4 + 4 + len(compression) + 8 + len(body), start, end, size, crc)
                + struct.pack("<I", len(compression)) + compression + struct.pack("<Q", len(body)))
        chunk_start = self._offset
        self._write(head)
        self._write(body)
        offsets = {}
        records = []
        at = self._offset
        for channel_id, pairs in index.items():
            offsets[channel_id] = at
            record = _INDEX.pack(Opcode.MESSAGE_INDEX, 6 + 8 * len(pairs), channel_id, 8 * len(pairs)) + \
                np.asarray(pairs, dtype="<u8").tobytes()
            records.append(record)
            at += len(record)
        indexes = b"".join(records)
        self._write(indexes)
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=start, message_end_time=end, chunk_start_offset=chunk_start,
            chunk_length=len(head) + len(body), message_index_offsets=offsets, message_index_length=len(indexes),
            compression=self._compression, compressed_size=len(body), uncompressed_size=size))

    def _write(self, data: bytes) -> None:
        self._data_crc = zlib.crc32(data, self._data_crc)
        self._stream.write(data)
        self._offset += len(data)

    # -- the end -----------------------------------------------------------------------------------------
    def finish(self) -> None:
        """The last chunk, the data end and the summary, as mcap's ``Writer.finish`` writes them."""
        self._end_chunk()
        self._drain(everything=True)
        self._close_pool()
        self._write(_record(DataEnd(self._data_crc)))
        summary_start = self._offset
        builder = RecordBuilder()
        offsets = []

        def group(opcode: int, records) -> None:
            start = builder.count
            for r in records:
                r.write(builder)
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + start,
                                         group_length=builder.count - start))
        group(Opcode.SCHEMA, self._schemas.values())
        group(Opcode.CHANNEL, self._channels.values())
        group(Opcode.STATISTICS, [Statistics(
            attachment_count=0, channel_count=len(self._channels), channel_message_counts=self._message_counts,
            chunk_count=len(self._chunk_indexes), message_count=self._messages,
            message_end_time=self._end_time, message_start_time=self._start_time if self._messages else 0,
            metadata_count=self._metadata_count, schema_count=len(self._schemas))])
        group(Opcode.CHUNK_INDEX, self._chunk_indexes)
        group(Opcode.ATTACHMENT_INDEX, [])
        group(Opcode.METADATA_INDEX, self._metadata_indexes)
        summary_offset_start = summary_start + builder.count
        for offset in offsets:
            offset.write(builder)
        summary = builder.end()
        summary_crc = zlib.crc32(_FOOTER.pack(Opcode.FOOTER, 8 + 8 + 4, summary_start, summary_offset_start),
                                 zlib.crc32(summary))
        self._stream.write(summary)
        self._stream.write(_record(Footer(summary_start=summary_start, summary_offset_start=summary_offset_start,
                                          summary_crc=summary_crc)))
        self._stream.write(MCAP0_MAGIC)

    def abort(self) -> None:
        """Stop the compression threads; what waits is dropped (the file is left unfinished)."""
        self._waiting.clear()
        self._close_pool(cancel=True)

    def _close_pool(self, cancel: bool = False) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=cancel)
            self._pool = None


def _record(record) -> bytes:
    builder = RecordBuilder()
    record.write(builder)
    return builder.end()
