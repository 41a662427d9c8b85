# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""An MCAP writer for lockstep runs: one message per channel per step, added a step at a time.

A channel may skip a step (its payload None): ``/robot_description``, written at step 0
only.

It writes exactly the bytes ``mcap.writer.Writer`` writes for the same calls (chunked,
every index, statistics and summary offsets, CRCs; test_steps.py compares the two), with
one difference: a chunk ends only at :meth:`StepWriter.flush`, never because it grew past
a size.  Every record but the messages is built by mcap's own record classes; a step's
messages are packed here, one struct call each.  The generic writer's per-message Python
(a record object, its fields written one by one, the statistics kept per message) was
the recorder's largest cost per step.
"""

from __future__ import annotations

import struct
import zlib

import lz4.frame
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    MessageIndex,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from mcap.writer import MCAP0_MAGIC

MESSAGE = struct.Struct('<BQHIQQ')
"""A Message record up to its data: opcode, length, channel id, sequence, log and publish time."""
MESSAGE_FIELDS = MESSAGE.size - 9   # of the record's length: all but the opcode and length
COMPRESS = {'': lambda data: data, 'lz4': lz4.frame.compress, 'zstd': zstandard.compress}


class StepWriter:
    """Writes an MCAP file to ``stream``: schemas and channels first, then whole steps."""

    def __init__(self, stream, compression: str = 'zstd'):
        if compression not in COMPRESS:
            raise ValueError(f'compression {compression!r}: expected one of '
                             f'{", ".join(c or "none" for c in COMPRESS)}')
        self.stream = stream
        self.compression = compression
        self.records = RecordBuilder()   # records written outside chunks
        self.schemas: list[Schema] = []
        self.channels: list[Channel] = []
        self.chunk = bytearray()         # the chunk being built, uncompressed
        self.chunk_times: list[int] = []  # log time of each step in it
        self.chunk_index: dict[int, list[tuple[int, int]]] = {}   # channel -> (time, offset)
        # Every chunk's index, serialized (the summary repeats them): ~100 bytes a chunk
        # where the record objects would take ~1 kB each.
        self.chunk_index_records = bytearray()
        self.chunk_count = 0
        self.metadata_indexes: list[MetadataIndex] = []
        self.steps = 0
        self.counts: list[int] = []   # messages written per channel
        self.start_time = self.end_time = 0
        self.metadata_count = 0

    def start(self, profile: str, library: str) -> None:
        self.stream.write(MCAP0_MAGIC)
        Header(profile, library).write(self.records)
        self._flush_records()

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        self._before_steps('schema')
        schema = Schema(id=len(self.schemas) + 1, data=data, encoding=encoding, name=name)
        self.schemas.append(schema)
        self._to_chunk(schema)
        return schema.id

    def register_channel(self, topic: str, message_encoding: str, schema_id: int,
                         metadata: dict[str, str]) -> int:
        self._before_steps('channel')
        channel = Channel(id=len(self.channels) + 1, topic=topic,
                          message_encoding=message_encoding, schema_id=schema_id,
                          metadata=metadata)
        self.channels.append(channel)
        self.counts.append(0)
        self._to_chunk(channel)
        return channel.id

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        offset = self.stream.tell()
        self.metadata_count += 1
        Metadata(name=name, metadata=data).write(self.records)
        self.metadata_indexes.append(MetadataIndex(offset=offset, length=self.records.count,
                                                   name=name))
        self._flush_records()

    def add_step(self, log_time: int, payloads) -> None:
        """One message per channel (in channel order), all at ``log_time`` (publish time too).

        A payload of None: no message on that channel at this step.
        """
        if len(payloads) != len(self.channels):
            raise ValueError(f'{len(payloads)} messages for a step of {len(self.channels)} '
                             'channels')
        step = bytearray()   # all or nothing: the chunk only takes a whole step
        offsets = []
        start = len(self.chunk)
        for channel, data in enumerate(payloads, start=1):
            if data is None:
                continue
            offsets.append((channel, start + len(step)))
            step += MESSAGE.pack(Opcode.MESSAGE, MESSAGE_FIELDS + len(data), channel, 0,
                                 log_time, log_time)
            step += data
        self.chunk += step
        for channel, offset in offsets:
            self.chunk_index.setdefault(channel, []).append((log_time, offset))
            self.counts[channel - 1] += 1
        self.chunk_times.append(log_time)
        if self.steps == 0:
            self.start_time = log_time
        self.start_time = min(self.start_time, log_time)
        self.end_time = max(self.end_time, log_time)
        self.steps += 1

    def flush(self) -> None:
        """End the chunk (if it holds a message) and flush everything to the stream."""
        self._end_chunk()
        self.stream.flush()

    def finish(self) -> None:
        """End the last chunk and write the summary and the footer (the stream stays open)."""
        self._end_chunk()
        DataEnd(0).write(self.records)
        self._flush_records()
        summary_start = self.stream.tell()
        summary = RecordBuilder()
        offsets = []
        groups = ((Opcode.SCHEMA, self.schemas), (Opcode.CHANNEL, self.channels),
                  (Opcode.STATISTICS, [self.statistics()]),
                  (Opcode.CHUNK_INDEX, self.chunk_index_records),
                  (Opcode.ATTACHMENT_INDEX, []), (Opcode.METADATA_INDEX, self.metadata_indexes))
        for opcode, records in groups:
            start = summary.count
            if isinstance(records, bytearray):
                summary.write(records)
            else:
                for record in records:
                    record.write(summary)
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + start,
                                         group_length=summary.count - start))
        offsets_start = summary_start + summary.count
        for offset in offsets:
            offset.write(summary)
        data = summary.end()
        crc = zlib.crc32(struct.pack('<BQQQ', Opcode.FOOTER, 8 + 8 + 4, summary_start,
                                     offsets_start), zlib.crc32(data))
        self.stream.write(data)
        Footer(summary_start=summary_start, summary_offset_start=offsets_start,
               summary_crc=crc).write(self.records)
        self._flush_records()
        self.stream.write(MCAP0_MAGIC)

    def statistics(self) -> Statistics:
        return Statistics(
            message_count=sum(self.counts), schema_count=len(self.schemas),
            channel_count=len(self.channels), attachment_count=0,
            metadata_count=self.metadata_count, chunk_count=self.chunk_count,
            message_start_time=self.start_time, message_end_time=self.end_time,
            channel_message_counts={c.id: n for c, n in zip(self.channels, self.counts)}
            if self.steps else {})

    def _before_steps(self, what: str) -> None:
        if self.steps:   # the chunk of step 0 holds the schemas and channels
            raise ValueError(f'a {what} registered after the first step')

    def _to_chunk(self, record) -> None:
        builder = RecordBuilder()
        record.write(builder)
        self.chunk += builder.end()

    def _flush_records(self) -> None:
        self.stream.write(self.records.end())

    def _end_chunk(self) -> None:
        if not self.chunk_times:
            return   # schemas and channels wait for the first chunk with a message
        data = self.chunk
        chunk = Chunk(compression=self.compression, data=COMPRESS[self.compression](data),
                      message_start_time=min(self.chunk_times),
                      message_end_time=max(self.chunk_times),
                      uncompressed_crc=zlib.crc32(data), uncompressed_size=len(data))
        chunk_start = self.stream.tell()
        chunk.write(self.records)
        chunk_length = self.records.count
        self._flush_records()
        index_start = self.stream.tell()
        offsets = {}
        for channel, records in self.chunk_index.items():
            offsets[channel] = index_start + self.records.count
            MessageIndex(channel_id=channel, records=records).write(self.records)
        index = RecordBuilder()
        ChunkIndex(
            message_start_time=chunk.message_start_time,
            message_end_time=chunk.message_end_time, chunk_start_offset=chunk_start,
            chunk_length=chunk_length, message_index_offsets=offsets,
            message_index_length=self.records.count, compression=chunk.compression,
            compressed_size=len(chunk.data), uncompressed_size=chunk.uncompressed_size,
        ).write(index)
        self.chunk_index_records += index.end()
        self.chunk_count += 1
        self._flush_records()
        self.chunk = bytearray()
        self.chunk_times = []
        self.chunk_index = {}
