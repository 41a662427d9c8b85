# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A written bag read back by three independent readers gives the pure run's bits.

The bag is written from the pure scheduler's Trace (the ROS modes are compared with it,
byte for byte, in test/nodes/test_recorder.py).
"""

import hashlib
import math
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from rclpy.serialization import deserialize_message
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from axis_drive_ros.bag.definitions import bag_topics, message_definition
from axis_drive_ros.bag.messages import write_trace
from axis_drive_ros.bag.reader import read_run
from axis_drive_ros.bag.writer import LIBRARY
from axis_drive_ros.interface.topics import MODULES, codecs
from axis_drive_ros.interface.urdf import SLIDE_SIGNALS
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate

CHUNK_STEPS = 50
SHIPPED_URDF = Path(__file__).resolve().parents[2] / 'urdf' / 'machine.urdf'
DT_NS = 1_000_000


@pytest.fixture(scope='module')
def pure(tmp_path_factory):
    machine = Machine.default().with_overrides(['run.duration=0.2'])
    trace = simulate(machine)
    bag = write_trace(trace, str(tmp_path_factory.mktemp('pure') / 'bag'),
                      chunk_steps=CHUNK_STEPS)
    return trace, bag


def expected(trace):
    """topic -> per step, the signal values the pure run published."""
    out = {}
    for module in MODULES:
        for codec in codecs(module):
            cols = [trace.outputs[module][s] for s in codec.signals]
            out[f'/x_axis/{codec.topic}'] = (codec, np.stack(cols, axis=1))
    return out


def same_bits(a, b):
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    return a.shape == b.shape and (a.view(np.uint64) == b.view(np.uint64)).all()


class Checker:
    """Every message of every step seen exactly once, each with the pure run's values."""

    def __init__(self, trace):
        self.want = expected(trace)
        self.steps = len(trace.time)
        self.seen = set()
        self.slide = np.stack([trace[f'load.{s}'] for s in SLIDE_SIGNALS], axis=1)

    def check(self, topic, log_time, msg):
        k, rest = divmod(log_time, DT_NS)
        assert rest == 0 and (topic, k) not in self.seen
        self.seen.add((topic, k))
        stamp = (k // 1000, k % 1000 * DT_NS)    # 1 ms steps, 1000 a second
        if topic == '/clock':
            assert (msg.clock.sec, msg.clock.nanosec) == stamp
            return
        if topic == '/robot_description':
            assert k == 0 and msg.data == SHIPPED_URDF.read_text()
            return
        if topic == '/tf':
            (tf,) = msg.transforms   # the one joint's
            assert (tf.header.stamp.sec, tf.header.stamp.nanosec) == stamp
            assert (tf.header.frame_id, tf.child_frame_id) == ('base_link', 'x_slide')
            moved = tf.transform.translation
            assert same_bits([moved.x, moved.y, moved.z], [self.slide[k, 0], 0.0, 0.23])
            rotation = tf.transform.rotation
            assert (rotation.x, rotation.y, rotation.z, rotation.w) == (0, 0, 0, 1)
            return
        assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == stamp
        if topic == '/joint_states':
            # The slide of load/torques stamped t_k: the joint's position, velocity, effort.
            assert list(msg.name) == ['x_axis']
            assert same_bits([msg.position[0], msg.velocity[0], msg.effort[0]], self.slide[k])
            return
        codec, rows = self.want[topic]
        arrays = {f: getattr(msg, f) for f in ('position', 'velocity', 'effort')}
        assert same_bits(codec.values(msg.name, arrays), rows[k]), f'{topic} step {k}'
        # Every array has one entry per name, NaN where the signal is not that field.
        for i, field in enumerate(codec.fields):
            for other in ('position', 'velocity', 'effort'):
                if other != field:
                    assert math.isnan(getattr(msg, other)[i])

    def done(self, unread=()):
        """Every message seen but those of the topics ``unread``."""
        per_step = len(self.want) + len({'/clock', '/joint_states', '/tf'} - set(unread))
        assert len(self.seen) == per_step * self.steps + ('/robot_description' not in unread)


def test_rosbags_reads_the_bag_directory_with_the_pure_values(pure):
    trace, bag = pure
    store = get_typestore(Stores.ROS2_JAZZY)
    checker = Checker(trace)
    with Reader(bag) as reader:
        assert [c.topic for c in reader.connections] == [s.name for s in bag_topics('/x_axis')] + [
            '/joint_states', '/tf', '/robot_description']
        assert [c.msgcount for c in reader.connections] == [len(trace.time)] * 8 + [1]
        assert reader.message_count == 8 * len(trace.time) + 1
        for conn, t, raw in reader.messages():
            checker.check(conn.topic, t, store.deserialize_cdr(raw, conn.msgtype))
    checker.done()


def test_mcap_ros2_decodes_the_schemas_and_gets_the_pure_values(pure):
    with warnings.catch_warnings():  # the module's docstring is a deprecation warning
        warnings.simplefilter('ignore', DeprecationWarning)
        from mcap_ros2.reader import read_ros2_messages
    trace, bag = pure
    checker = Checker(trace)
    for m in read_ros2_messages(f'{bag}/bag_0.mcap'):
        assert m.log_time_ns == m.publish_time_ns
        checker.check(m.channel.topic, m.log_time_ns, m.ros_msg)
    checker.done()


def test_rclpy_deserializes_the_payloads_to_the_pure_values(pure):
    trace, bag = pure
    checker = Checker(trace)
    with open(f'{bag}/bag_0.mcap', 'rb') as f:
        for _, channel, message in make_reader(f).iter_messages(log_time_order=False):
            if channel.topic == '/tf':
                continue   # no tf2_msgs wheel
            kind = {'/clock': Clock, '/robot_description': String}.get(channel.topic, JointState)
            checker.check(channel.topic, message.log_time,
                          deserialize_message(message.data, kind))
    checker.done(unread=('/tf',))


def test_read_run_gives_the_pure_trace_bit_for_bit(pure):
    trace, bag = pure
    for where in (bag, bag + '/..', bag + '/bag_0.mcap'):
        run = read_run(where)
        assert run.complete and run.problem is None
        assert run.steps == run.final_step == len(trace.time) - 1 and run.dt == 1e-3
        assert run.trace.outputs.keys() == trace.outputs.keys()
        for module, signals in trace.outputs.items():
            assert list(run.trace.outputs[module]) == list(signals)
            for name, x in signals.items():
                assert same_bits(run.trace.outputs[module][name], x), f'{module}.{name}'


def test_metadata_yaml_matches_the_mcap(pure):
    trace, bag = pure
    with open(f'{bag}/metadata.yaml', encoding='utf-8') as f:
        info = yaml.safe_load(f)['rosbag2_bagfile_information']
    with open(f'{bag}/bag_0.mcap', 'rb') as f:
        reader = make_reader(f)
        header, summary = reader.get_header(), reader.get_summary()
        records = {m.name: m.metadata for m in reader.iter_metadata()}
    stats = summary.statistics
    assert header.profile == 'ros2' and header.library == LIBRARY
    assert (info['version'], info['storage_identifier'], info['ros_distro']) == (9, 'mcap',
                                                                               'jazzy')
    assert info['relative_file_paths'] == ['bag_0.mcap']
    assert info['message_count'] == stats.message_count == 8 * len(trace.time) + 1
    assert info['starting_time']['nanoseconds_since_epoch'] == stats.message_start_time == 0
    assert info['duration']['nanoseconds'] == stats.message_end_time - stats.message_start_time
    assert info['files'] == [{'path': 'bag_0.mcap',
                              'starting_time': info['starting_time'],
                              'duration': info['duration'],
                              'message_count': info['message_count']}]
    assert (info['compression_format'], info['compression_mode']) == ('', '')
    channels = {c.topic: c for c in summary.channels.values()}
    assert [t['topic_metadata']['name'] for t in info['topics_with_message_count']] == list(
        channels)
    for entry in info['topics_with_message_count']:
        topic = entry['topic_metadata']
        channel = channels[topic['name']]
        schema = summary.schemas[channel.schema_id]
        assert topic['type'] == schema.name
        assert schema.encoding == 'ros2msg'
        assert schema.data.decode() == message_definition(schema.name)
        assert topic['serialization_format'] == channel.message_encoding == 'cdr'
        assert yaml.safe_load(channel.metadata['offered_qos_profiles']) == topic[
            'offered_qos_profiles']
        assert channel.metadata['topic_type_hash'] == topic['type_description_hash']
        assert entry['message_count'] == stats.channel_message_counts[channel.id]
    # rosbag2's copy of the metadata inside the MCAP, and the run's time grid.
    assert yaml.safe_load(records['rosbag2']['serialized_metadata']) == info
    assert records['axis_drive_ros']['exchange_period_ns'] == str(DT_NS)
    assert info['custom_data']['axis_drive_ros.end'] == 'complete'


def test_chunked_indexed_and_compressed(pure, tmp_path):
    trace, bag = pure
    payloads = {}
    for compression, tag in (('zstd', 'zstd'), ('lz4', 'lz4'), ('none', '')):
        path = bag if compression == 'zstd' else write_trace(
            trace, str(tmp_path / compression), compression=compression,
            chunk_steps=CHUNK_STEPS)
        with open(f'{path}/bag_0.mcap', 'rb') as f:
            reader = make_reader(f)
            chunks = reader.get_summary().chunk_indexes
            assert len(chunks) == math.ceil(len(trace.time) / CHUNK_STEPS)
            assert all(c.compression == tag and c.message_index_offsets for c in chunks)
            payloads[compression] = [m.data for _, _, m in reader.iter_messages()]
        with Reader(path) as r:
            assert sum(1 for _ in r.messages()) == 8 * len(trace.time) + 1
        assert read_run(path).complete
    assert payloads['zstd'] == payloads['lz4'] == payloads['none']
    # Log time and publish time are the step's sim time; the schema/channel records
    # come before the first message, the run's grid record before the first chunk.
    with open(f'{bag}/bag_0.mcap', 'rb') as f:
        kinds = [type(r).__name__ for r in StreamReader(f).records][:6]
    assert kinds[:2] == ['Header', 'Metadata'] and 'Message' not in kinds[:4]


def test_two_writes_of_one_run_are_byte_identical(pure, tmp_path):
    trace, bag = pure
    again = write_trace(trace, str(tmp_path / 'again'), chunk_steps=CHUNK_STEPS)
    for name in ('bag_0.mcap', 'metadata.yaml'):
        with open(f'{bag}/{name}', 'rb') as a, open(f'{again}/{name}', 'rb') as b:
            assert hashlib.sha256(a.read()).digest() == hashlib.sha256(b.read()).digest()
