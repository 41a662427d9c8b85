# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The hand-packed messages against rclpy's serializer and an independent CDR reader."""

import math
import random
import struct

import numpy as np
import pytest
from rclpy.serialization import serialize_message
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from axis_drive_ros.interface.cdr import HEADER, JOINT_STATE, canonical
from axis_drive_ros.interface.topics import FIELDS, codec_by_topic
from axis_drive_ros.interface.wire import (
    HeaderWire,
    JointStateWire,
    clock_bytes,
    clock_stamp,
    header_fields,
)

TOPICS = sorted(codec_by_topic())
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def bits(values):
    return [struct.pack('<d', v) for v in values]


def sample_values(n, seed):
    rng = random.Random(seed)
    special = [0.0, -0.0, math.inf, -math.inf, 5e-324, 1.7976931348623157e308]
    return [rng.choice(special) if rng.random() < 0.3 else rng.uniform(-1e6, 1e6)
            for _ in range(n)]


def rclpy_message(codec, sec, nanosec, values):
    msg = JointState()
    codec.fill(msg, values)
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    return msg


@pytest.mark.parametrize('topic', TOPICS)
def test_encode_gives_rclpys_serialization_with_zeroed_padding(topic):
    codec = codec_by_topic()[topic]
    for seed in range(20):
        values = sample_values(len(codec.signals), seed)
        sec, nanosec = seed * 7, seed * 1_000_000
        expected = canonical(JOINT_STATE, serialize_message(
            rclpy_message(codec, sec, nanosec, values)))
        assert JointStateWire(codec).encode(sec, nanosec, values) == expected


@pytest.mark.parametrize('topic', TOPICS)
def test_an_independent_cdr_reader_reads_back_names_arrays_and_stamp(topic):
    codec = codec_by_topic()[topic]
    values = sample_values(len(codec.signals), 1)
    msg = TYPESTORE.deserialize_cdr(JointStateWire(codec).encode(12, 345, values), JOINT_STATE)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 345)
    assert list(msg.name) == list(codec.signals)
    for i, (field, value) in enumerate(zip(codec.fields, values)):
        for other in FIELDS:
            got = getattr(msg, other)[i]
            assert bits([got]) == bits([value]) if other == field else math.isnan(got)


@pytest.mark.parametrize('topic', TOPICS)
def test_decode_reads_both_its_own_bytes_and_rclpys(topic):
    codec = codec_by_topic()[topic]
    wire = JointStateWire(codec)
    values = sample_values(len(codec.signals), 2)
    for data in (wire.encode(3, 4, values),
                 serialize_message(rclpy_message(codec, 3, 4, values))):
        sec, nanosec, got = wire.decode(data)
        assert (sec, nanosec, bits(got)) == (3, 4, bits(values))


def test_decode_refuses_another_topics_message_and_garbage():
    wires = {t: JointStateWire(c) for t, c in codec_by_topic().items()}
    codecs = codec_by_topic()
    demand = wires['demand'].encode(0, 0, [0.0] * len(codecs['demand'].signals))
    # The error says what is wrong with the message; the host reading it names the topic,
    # once ('setpoint: unexpected names ...', never 'setpoint: setpoint: ...').
    with pytest.raises(ValueError, match=r"^unexpected names \['demand_position'.*\] "
                                         r"\(expected \['command'\]\)$"):
        wires['setpoint'].decode(demand)
    with pytest.raises(ValueError, match='not a serialized JointState'):
        wires['setpoint'].decode(demand[:40])
    short = JointState(name=list(codecs['setpoint'].signals))
    with pytest.raises(ValueError, match='arrays shorter'):
        wires['setpoint'].decode(serialize_message(short))


def test_clock_bytes_are_rclpys_and_read_back():
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = 17, 999_999_999
    assert clock_bytes(17, 999_999_999) == serialize_message(msg)
    assert clock_stamp(serialize_message(msg)) == (17, 999_999_999)
    with pytest.raises(ValueError, match='not a serialized Clock'):
        clock_stamp(b'\x00\x01')


@pytest.mark.parametrize('frame_id', ['recorder', 'rec', 'ab', 'observer_2'])
def test_done_report_header_both_ways(frame_id):
    msg = Header()
    msg.frame_id = frame_id
    msg.stamp.sec, msg.stamp.nanosec = 5, 77
    wire = HeaderWire(frame_id)
    assert wire.encode(5, 77) == canonical(HEADER, serialize_message(msg))
    assert header_fields(wire.encode(5, 77), (wire,)) == (frame_id, 5, 77)
    assert header_fields(serialize_message(msg)) == (frame_id, 5, 77)
    other = HeaderWire('someone_else')
    assert header_fields(other.encode(1, 2), (wire,)) == ('someone_else', 1, 2)


@pytest.mark.parametrize('frame_id', ['recorder', 'rec', 'ab', 'observer_2'])
def test_done_report_padded_between_processes_is_the_known_form(frame_id):
    # Fast DDS delivers the 25-byte 'recorder' report to another process as 28 bytes.
    wire = HeaderWire(frame_id)
    sent = wire.encode(5, 77)
    padded = sent + bytes(-len(sent) % 4)
    assert wire.matches(sent) and wire.matches(padded)
    assert header_fields(padded) == (frame_id, 5, 77)   # rclpy reads the same
    assert header_fields(padded, (wire,)) == (frame_id, 5, 77)
    assert not wire.matches(padded + bytes(4))
    if padded != sent:
        assert not wire.matches(padded[:-1] + b'\x01')
    assert not HeaderWire(frame_id + 'x').matches(padded)


@pytest.mark.parametrize('topic', TOPICS)
def test_stamp_alone_from_either_form(topic):
    codec = codec_by_topic()[topic]
    wire = JointStateWire(codec)
    values = sample_values(len(codec.signals), 3)
    assert wire.stamp(wire.encode(8, 9, values)) == (8, 9)
    assert wire.stamp(serialize_message(rclpy_message(codec, 8, 9, values))) == (8, 9)
    with pytest.raises(ValueError):
        wire.stamp(b'\x00\x01\x00\x00' + bytes(8))


SHAPES = [([], (0, 0, 0), ''), (['a'], (1, 1, 1), ''), (['ab', 'c'], (2, 0, 1), 'xyz'),
          (['abcde'] * 3, (3, 3, 0), 'fr'), (['q', 'rs'] * 3, (0, 6, 5), 'frame')]


@pytest.mark.parametrize('names, sizes, frame_id', SHAPES)
@pytest.mark.parametrize('little_endian', [True, False])
def test_the_cdr_reader_reads_rosbags_serialization_in_either_byte_order(names, sizes,
                                                                         frame_id,
                                                                         little_endian):
    # The reader that replaced rclpy's deserialize_message for messages in another form.
    from axis_drive_ros.interface.cdr import CLOCK, deserialize, serialize
    ros = TYPESTORE.types
    arrays = [np.array(sample_values(n, n), dtype=np.float64) for n in sizes]
    msg = ros[JOINT_STATE](header=ros[HEADER](stamp=ros['builtin_interfaces/msg/Time'](
        sec=-7, nanosec=999), frame_id=frame_id), name=names, position=arrays[0],
        velocity=arrays[1], effort=arrays[2])
    data = bytes(TYPESTORE.serialize_cdr(msg, JOINT_STATE, little_endian=little_endian))
    (sec, nanosec), frame, got_names, *got = deserialize(JOINT_STATE, data)
    assert ((sec, nanosec), frame, got_names) == ((-7, 999), frame_id, names)
    assert [bits(g) for g in got] == [bits(a) for a in arrays]
    if little_endian and all(sizes):   # what serialize writes is rosbags' bytes, padding 0
        assert serialize(JOINT_STATE, [(-7, 999), frame_id, names, *arrays]) == data
    clock = ros[CLOCK](clock=ros['builtin_interfaces/msg/Time'](sec=3, nanosec=4))
    assert deserialize(CLOCK, bytes(TYPESTORE.serialize_cdr(
        clock, CLOCK, little_endian=little_endian))) == [(3, 4)]
    with pytest.raises(ValueError, match=r'^not a serialized JointState \(\d+ bytes\)$'):
        deserialize(JOINT_STATE, data[:-1] if any(sizes) else data[:13])


@pytest.mark.parametrize('force, frame_id', [(312.5, 'slide'), (-0.0, ''), (-1e6, 'a_frame')])
def test_the_cutting_force_wrench_both_ways(force, frame_id):
    # The cutting_force node's WrenchStamped against rclpy's serializer and rosbags' reader;
    # any publisher's message (another frame, other components) is read by its force.x.
    from geometry_msgs.msg import WrenchStamped
    from rclpy.serialization import deserialize_message

    from axis_drive_ros.interface.cdr import WRENCH_STAMPED
    from axis_drive_ros.interface.topics import CUTTING_TOPIC, every_codec
    from axis_drive_ros.interface.wire import WrenchWire, wire_for
    wire = wire_for(every_codec()[CUTTING_TOPIC])
    assert isinstance(wire, WrenchWire)
    data = wire.encode(7, 125_000_000, (force,))
    msg = deserialize_message(data, WrenchStamped)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (7, 125_000_000)
    assert msg.header.frame_id == 'slide'
    assert bits([msg.wrench.force.x]) == bits([force])
    assert [msg.wrench.force.y, msg.wrench.force.z, msg.wrench.torque.x, msg.wrench.torque.y,
            msg.wrench.torque.z] == [0.0] * 5
    ours = TYPESTORE.deserialize_cdr(data, WRENCH_STAMPED)
    assert bits([ours.wrench.force.x]) == bits([force]) and ours.header.frame_id == 'slide'
    theirs = WrenchStamped()
    theirs.header.frame_id = frame_id
    theirs.header.stamp.sec, theirs.header.stamp.nanosec = 3, 5
    theirs.wrench.force.x, theirs.wrench.torque.z = force, 9.0
    sec, nanosec, (value,) = wire.decode(serialize_message(theirs))
    assert (sec, nanosec) == (3, 5) and bits([value]) == bits([force])
    with pytest.raises(ValueError, match='WrenchStamped'):
        wire.decode(b'\x00\x01\x00\x00' + bytes(10))
