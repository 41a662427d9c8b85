# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""An MCAP writer for lockstep runs: one message per channel per step, added a step at a time.

A channel may skip a step (its payload None): ``/robot_description``, written at step 0
only.

It writes exactly the bytes ``mcap.writer.Writer`` writes for the same calls (chunked,
every index, statistics and summary offsets, CRCs; test_steps.py compares the two), with
one difference: a chunk ends only at :meth:`StepWriter.flush`, never because it grew past
a size.  Every record but the messages and their indexes is built by mcap's own record
classes.  A step's messages are packed here with one struct call (:class:`StepForm`: a
run's steps have the same sizes, so the same form), and a chunk's message indexes are
made from its steps when it ends.  The generic writer's per-message Python (a record
object, its fields written one by one, the index and statistics kept per message) was
the recorder's largest cost per step.
"""

from __future__ import annotations

import itertools
import operator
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
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from mcap.writer import MCAP0_MAGIC

from ..interface.wire import picker as wire_picker

MESSAGE = struct.Struct('<BQHIQQ')
"""A Message record up to its data: opcode, length, channel id, sequence, log and publish time."""
MESSAGE_FIELDS = MESSAGE.size - 9   # of the record's length: all but the opcode and length
MESSAGE_START = struct.Struct('<BQHI')   # a Message record up to its times
INDEX_ENTRY = struct.Struct('<QQ')   # a MessageIndex's entry: log time, offset in the chunk
MESSAGE_INDEX = struct.Struct('<BQHI')   # opcode, length, channel id, length of the entries
COMPRESS = {'': lambda: lambda data: data, 'lz4': lambda: lz4.frame.compress,
            'zstd': lambda: zstandard.ZstdCompressor().compress}
"""Compression -> a compressing function's maker.  A writer keeps its zstd compressor (its
context, megabytes to set up, is reset between chunks); zstandard.compress, which mcap's
Writer calls, makes one a chunk: the same bytes."""
NO_MESSAGE = itertools.repeat(-1)
"""The size :func:`operator.length_hint` gives None: no message on that channel."""
MAX_FORMS = 64
"""Step forms kept for reuse; a step of another form gets its own, made for it alone.  A
run's topics keep their sizes: it has two (step 0, with /robot_description, and the rest)."""


class StepForm:
    """The Message records of a step whose messages have the given sizes (-1: no message).

    One struct packs them all, the constant headers included, from the log time and the
    payloads (:meth:`pack`); ``index`` says where each channel's record starts.
    """

    def __init__(self, sizes):
        present = [i for i, size in enumerate(sizes) if size >= 0]
        self.index: list[tuple[int, int]] = []   # (channel id, offset in the step's records)
        heads, fmt, offset = [], ['<'], 0
        for i in present:
            self.index.append((i + 1, offset))
            heads.append(MESSAGE_START.pack(Opcode.MESSAGE, MESSAGE_FIELDS + sizes[i], i + 1, 0))
            fmt.append(f'{MESSAGE_START.size}sQQ{sizes[i]}s')
            offset += MESSAGE.size + sizes[i]
        self.struct = struct.Struct(''.join(fmt))
        self.size = offset
        # pack() gathers the struct's arguments from [log_time, *payloads, *heads].
        n = len(sizes)
        self.gather = picker([x for j, i in enumerate(present) for x in (1 + n + j, 0, 0, 1 + i)])
        self.heads = heads

    def pack(self, log_time: int, payloads) -> bytes:
        return self.struct.pack(*self.gather([log_time, *payloads, *self.heads]))


def step_sizes(payloads) -> tuple[int, ...]:
    """Each payload's size, -1 for None: the key of the step's :class:`StepForm`."""
    return tuple(map(operator.length_hint, payloads, NO_MESSAGE))


def picker(indices):
    """:func:`~axis_drive_ros.interface.wire.picker`, of no index too (a step of no message)."""
    return wire_picker(indices) if indices else lambda seq: ()


class StepWriter:
    """Writes an MCAP file to ``stream``: schemas and channels first, then whole steps."""

    def __init__(self, stream, compression: str = 'zstd'):
        if compression not in COMPRESS:
            raise ValueError(f'compression {compression!r}: expected one of '
                             f'{", ".join(c or "none" for c in COMPRESS)}')
        self.stream = stream
        self.compression = compression
        self.compress = COMPRESS[compression]()
        self.records = RecordBuilder()   # records written outside chunks
        self.schemas: list[Schema] = []
        self.channels: list[Channel] = []
        self.chunk: list[bytes] = []     # the chunk being built, uncompressed, in pieces
        self.chunk_size = 0
        # The chunk's steps: (log time, offset of its records in the chunk, its form).
        self.chunk_steps: list[tuple[int, int, StepForm]] = []
        self.forms: dict[tuple[int, ...], StepForm] = {}
        # Every chunk's index, serialized (the summary repeats them): ~100 bytes a chunk
        # where the record objects would take ~1 kB each.
        self.chunk_index_records = bytearray()
        self.chunk_count = 0
        self.metadata_indexes: list[MetadataIndex] = []
        self.steps = 0
        self.written: list[int] = []   # messages per channel in the chunks ended
        self.seen: dict[int, None] = {}   # channels in the order of their first message
        self.start_time = self.end_time = 0
        self.metadata_count = 0

    @property
    def counts(self) -> list[int]:
        """Messages written per channel (in channel order), the chunk being built included."""
        counts = list(self.written)
        for _, _, form in self.chunk_steps:
            for channel, _ in form.index:
                counts[channel - 1] += 1
        return counts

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
        self.written.append(0)
        self._to_chunk(channel)
        return channel.id

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        offset = self.stream.tell()
        self.metadata_count += 1
        Metadata(name=name, metadata=data).write(self.records)
        self.metadata_indexes.append(MetadataIndex(offset=offset, length=self.records.count,
                                                   name=name))
        self._flush_records()

    def add_step(self, log_time: int, payloads, sizes: tuple[int, ...] | None = None) -> None:
        """One message per channel (in channel order), all at ``log_time`` (publish time too).

        A payload of None: no message on that channel at this step.  ``sizes``: the
        payloads' :func:`step_sizes`, if the caller has them.
        """
        if len(payloads) != len(self.channels):
            raise ValueError(f'{len(payloads)} messages for a step of {len(self.channels)} '
                             'channels')
        if sizes is None:
            sizes = step_sizes(payloads)
        form = self.forms.get(sizes)
        if form is None:
            form = StepForm(sizes)
            if len(self.forms) < MAX_FORMS:
                self.forms[sizes] = form
        records = form.pack(log_time, payloads)   # all or nothing: a whole step or none
        self.chunk.append(records)
        self.chunk_steps.append((log_time, self.chunk_size, form))
        self.chunk_size += form.size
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
            channel_message_counts={c: self.counts[c - 1] for c in self.seen})

    def _before_steps(self, what: str) -> None:
        if self.steps:   # the chunk of step 0 holds the schemas and channels
            raise ValueError(f'a {what} registered after the first step')

    def _to_chunk(self, record) -> None:
        builder = RecordBuilder()
        record.write(builder)
        data = builder.end()
        self.chunk.append(data)
        self.chunk_size += len(data)

    def _flush_records(self) -> None:
        self.stream.write(self.records.end())

    def _end_chunk(self) -> None:
        if not self.chunk_steps:
            return   # schemas and channels wait for the first chunk with a message
        data = b''.join(self.chunk)
        times = [log_time for log_time, _, _ in self.chunk_steps]
        chunk = Chunk(compression=self.compression, data=self.compress(data),
                      message_start_time=min(times), message_end_time=max(times),
                      uncompressed_crc=zlib.crc32(data), uncompressed_size=len(data))
        self.start_time = (chunk.message_start_time if not self.chunk_count
                           else min(self.start_time, chunk.message_start_time))
        self.end_time = max(self.end_time, chunk.message_end_time)
        chunk_start = self.stream.tell()
        chunk.write(self.records)
        chunk_length = self.records.count
        self._flush_records()
        index_start = at = self.stream.tell()
        offsets = {}
        indexes = []
        for channel, entries in self._message_indexes().items():
            self.seen.setdefault(channel)
            offsets[channel] = at
            indexes.append(MESSAGE_INDEX.pack(Opcode.MESSAGE_INDEX, 6 + len(entries), channel,
                                              len(entries)) + entries)
            at += len(indexes[-1])
        index = RecordBuilder()
        ChunkIndex(
            message_start_time=chunk.message_start_time,
            message_end_time=chunk.message_end_time, chunk_start_offset=chunk_start,
            chunk_length=chunk_length, message_index_offsets=offsets,
            message_index_length=at - index_start, compression=chunk.compression,
            compressed_size=len(chunk.data), uncompressed_size=chunk.uncompressed_size,
        ).write(index)
        self.chunk_index_records += index.end()
        self.chunk_count += 1
        self.stream.write(b''.join(indexes))
        self.written = self.counts
        self.chunk = []
        self.chunk_size = 0
        self.chunk_steps = []

    def _message_indexes(self) -> dict[int, bytes]:
        """Channel -> its MessageIndex entries in the chunk, serialized, in step order.

        Channels in the order of their first message in the chunk (as mcap's writer has
        them): step after step, each step's channels in channel order.
        """
        times: dict[int, list[int]] = {}
        offsets: dict[int, list[int]] = {}
        for form, steps in itertools.groupby(self.chunk_steps, key=operator.itemgetter(2)):
            steps = list(steps)
            step_times = [log_time for log_time, _, _ in steps]
            starts = [start for _, start, _ in steps]
            for channel, offset in form.index:
                times.setdefault(channel, []).extend(step_times)
                offsets.setdefault(channel, []).extend([start + offset for start in starts])
        return {channel: b''.join(map(INDEX_ENTRY.pack, times[channel], offsets[channel]))
                for channel in times}
