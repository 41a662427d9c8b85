# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""StepWriter writes the very bytes mcap's own Writer writes for the same calls."""

import io
import struct

import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from axis_drive_ros.bag.steps import StepWriter

COMPRESSIONS = {'': CompressionType.NONE, 'lz4': CompressionType.LZ4,
                'zstd': CompressionType.ZSTD}
TOPICS = [('/clock', 'rosgraph_msgs/msg/Clock'), ('/x_axis/setpoint', 'sensor_msgs/msg/JointState'),
          ('/x_axis/velocity', 'sensor_msgs/msg/JointState')]


def payload(k: int, i: int) -> bytes:
    return bytes([0, 1, 0, 0]) + (k * 1_000_000).to_bytes(8, 'little') + bytes(range(i * 7 % 40))


def script(writer, steps: int, flush_every: int, add, once: bool = False) -> None:
    """The recorder's calls: start, schemas, channels, a metadata record, steps and chunk
    flushes, one more metadata record at the end, finish.  ``once``: the last channel has a
    message at step 0 alone (as /robot_description)."""
    writer.start('ros2', 'test')
    schemas = {}
    for _, t in TOPICS:
        if t not in schemas:
            schemas[t] = writer.register_schema(t, 'ros2msg', f'definition of {t}'.encode())
    for i, (name, t) in enumerate(TOPICS):
        writer.register_channel(name, 'cdr', schemas[t], {'offered_qos_profiles': f'q{i}'})
    writer.add_metadata('axis_drive_ros', {'format': '1'})
    for k in range(steps):
        add(writer, k * 1_000_000, [None if once and k and i == len(TOPICS) - 1
                                    else payload(k, i) for i in range(len(TOPICS))])
        if (k + 1) % flush_every == 0:
            writer.flush()
    writer.flush()
    writer.add_metadata('rosbag2', {'serialized_metadata': 'yaml'})
    writer.finish()


def mcap_add(writer, t, payloads):
    for channel, data in enumerate(payloads, start=1):
        if data is not None:
            writer.add_message(channel, log_time=t, data=data, publish_time=t)


@pytest.mark.parametrize('compression', COMPRESSIONS)
@pytest.mark.parametrize('steps, flush_every', [(0, 5), (1, 5), (12, 5), (10, 5), (30, 1000)])
def test_same_bytes_as_the_mcap_writer(compression, steps, flush_every):
    expected, got = io.BytesIO(), io.BytesIO()
    script(Writer(expected, chunk_size=2 ** 30, compression=COMPRESSIONS[compression]),
           steps, flush_every, mcap_add)
    script(StepWriter(got, compression), steps, flush_every, StepWriter.add_step)
    assert got.getvalue() == expected.getvalue()
    # And mcap's reader finds every message through the summary's indexes.
    got.seek(0)
    reader = make_reader(got)
    assert reader.get_summary().statistics.message_count == steps * len(TOPICS)
    assert [(c.topic, m.log_time, m.data) for _, c, m in reader.iter_messages()] == [
        (name, k * 1_000_000, payload(k, i)) for k in range(steps)
        for i, (name, _) in enumerate(TOPICS)]


def one_channel(stream, bad_steps=False) -> StepWriter:
    """A writer of one channel, with (``bad_steps``) the refused steps tried first."""
    writer = StepWriter(stream, '')
    writer.start('ros2', 'test')
    writer.register_schema('s', 'ros2msg', b'')
    writer.register_channel('/a', 'cdr', 1, {})
    if bad_steps:
        with pytest.raises(ValueError, match='2 messages for a step of 1 channels'):
            writer.add_step(0, [b'one', b'two'])
        with pytest.raises((TypeError, struct.error)):
            writer.add_step(0, ['not bytes'])
    return writer


def test_a_step_is_one_message_per_channel_written_whole():
    expected, got = io.BytesIO(), io.BytesIO()
    for stream, bad in ((expected, False), (got, True)):
        writer = one_channel(stream, bad)
        writer.add_step(0, [b'one'])
        writer.finish()
    assert got.getvalue() == expected.getvalue()   # nothing of the refused steps written
    writer = one_channel(io.BytesIO())
    writer.add_step(0, [b'one'])
    with pytest.raises(ValueError, match='a channel registered after the first step'):
        writer.register_channel('/b', 'cdr', 1, {})
    with pytest.raises(ValueError, match='a schema registered after the first step'):
        writer.register_schema('t', 'ros2msg', b'')


@pytest.mark.parametrize('steps, flush_every', [(1, 5), (12, 5)])
def test_a_channel_written_at_the_first_step_alone(steps, flush_every):
    expected, got = io.BytesIO(), io.BytesIO()
    script(Writer(expected, chunk_size=2 ** 30, compression=CompressionType.ZSTD),
           steps, flush_every, mcap_add, once=True)
    script(StepWriter(got), steps, flush_every, StepWriter.add_step, once=True)
    assert got.getvalue() == expected.getvalue()
    got.seek(0)
    statistics = make_reader(got).get_summary().statistics
    assert statistics.channel_message_counts == {1: steps, 2: steps, 3: 1}
    assert statistics.message_count == 2 * steps + 1


def test_steps_of_changing_channels_and_sizes():
    """Channels missing at some steps (channel 1's first message after 2's and 3's: the
    indexes list the channels as they first come), payloads of changing sizes."""
    def messages(k):
        return [(payload(k, i) + bytes(k % 4)) if (k + i) % 3 else None
                for i in range(len(TOPICS))]

    def add(writer, t, _):
        adder = mcap_add if isinstance(writer, Writer) else StepWriter.add_step
        adder(writer, t, messages(t // 1_000_000))
    expected, got = io.BytesIO(), io.BytesIO()
    script(Writer(expected, chunk_size=2 ** 30, compression=CompressionType.ZSTD), 14, 5, add)
    script(StepWriter(got), 14, 5, add)
    assert got.getvalue() == expected.getvalue()
    got.seek(0)
    reader = make_reader(got)
    assert [list(c.message_index_offsets) for c in reader.get_summary().chunk_indexes] == [
        [2, 3, 1], [1, 3, 2], [1, 2, 3]]
    assert [m.data for _, _, m in reader.iter_messages()] == [
        data for k in range(14) for data in messages(k) if data is not None]


def test_chunks_are_zstd_by_default():
    got = io.BytesIO()
    script(StepWriter(got), 3, 2, StepWriter.add_step)
    got.seek(0)
    summary = make_reader(got).get_summary()
    assert [c.compression for c in summary.chunk_indexes] == ['zstd', 'zstd']


def test_unknown_compression():
    with pytest.raises(ValueError, match="compression 'bz2': expected one of none, lz4, zstd"):
        StepWriter(io.BytesIO(), 'bz2')
