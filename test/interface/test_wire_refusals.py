# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""What the hand-packed readers refuse or read by the general path: messages that look like
their fast form but are not it, and the wires' other entry points."""

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from rclpy.serialization import deserialize_message
from rosbags.typesys import Stores, get_typestore

from axis_drive_ros.interface.cdr import CLOCK, JOINT_STATE, deserialize
from axis_drive_ros.interface.topics import TopicCodec, codec_by_topic, every_codec
from axis_drive_ros.interface.wire import (
    JointStatesWire,
    JointStateWire,
    TransformsWire,
    WrenchWire,
    clock_bytes,
    clock_stamp,
)

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def test_a_big_endian_clock_of_the_little_endian_size_is_read_by_its_byte_order():
    ros = TYPESTORE.types
    clock = ros[CLOCK](clock=ros['builtin_interfaces/msg/Time'](sec=3, nanosec=4))
    data = bytes(TYPESTORE.serialize_cdr(clock, CLOCK, little_endian=False))
    assert len(data) == len(clock_bytes(3, 4))
    assert clock_stamp(data) == (3, 4)


def test_a_truncated_little_endian_clock_is_refused_as_not_a_clock():
    with pytest.raises(ValueError, match=r'^not a serialized Clock \(8 bytes\)$'):
        clock_stamp(clock_bytes(3, 4)[:8])


def test_stamp_refuses_a_message_of_the_same_size_with_another_name():
    wire = JointStateWire(codec_by_topic()['setpoint'])
    other = wire.encode(1, 2, [0.5]).replace(b'command', b'commane')
    with pytest.raises(ValueError, match=r"^unexpected names \['commane'\]"):
        wire.stamp(other)


def test_stamp_refuses_this_topics_bytes_under_an_encapsulation_that_is_not_cdr():
    wire = JointStateWire(codec_by_topic()['setpoint'])
    data = b'\x01\x01\x00\x00' + wire.encode(1, 2, [0.5])[4:]
    with pytest.raises(ValueError, match=r'^not a serialized JointState \(84 bytes\)$'):
        wire.stamp(data)


@pytest.mark.parametrize('header, little_endian', [(b'\x01\x01\x00\x00', True),
                                                   (b'\x00\x02\x00\x00', False)],
                         ids=['byte-0-set', 'parameter-list-big-endian'])
def test_the_cdr_reader_refuses_a_representation_other_than_plain_cdr(header, little_endian):
    ros = TYPESTORE.types
    msg = ros[JOINT_STATE](header=ros['std_msgs/msg/Header'](
        stamp=ros['builtin_interfaces/msg/Time'](sec=1, nanosec=2), frame_id=''),
        name=['a'], position=np.array([1.5]), velocity=np.array([2.5]),
        effort=np.array([3.5]))
    data = bytes(TYPESTORE.serialize_cdr(msg, JOINT_STATE, little_endian=little_endian))
    assert deserialize(JOINT_STATE, data) == [(1, 2), '', ['a'], [1.5], [2.5], [3.5]]
    with pytest.raises(ValueError, match=r'^not a serialized JointState \(\d+ bytes\)$'):
        deserialize(JOINT_STATE, header + data[4:])


def test_the_wrench_encoder_sends_the_picked_value_and_stamp_reads_the_stamp_alone():
    wire = WrenchWire(every_codec()['cutting_force'])
    data = wire.encoder([2])(7, 5, [1.0, 2.0, 312.5])
    msg = deserialize_message(data, WrenchStamped)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (7, 5)
    assert msg.wrench.force.x == 312.5
    assert wire.stamp(data) == (7, 5)
    assert wire.codec.signals == ('cutting_force',)


def test_a_wrench_of_two_signals_is_refused_naming_the_topic():
    with pytest.raises(ValueError) as refused:
        WrenchWire(TopicCodec('cutting_force', ('a', 'b'), ('force.x', 'force.x')))
    assert refused.value.args == ('cutting_force: a WrenchStamped carries one signal',)


def test_a_joint_state_of_no_joints_is_refused():
    with pytest.raises(ValueError) as refused:
        JointStatesWire([])
    assert refused.value.args == ('a JointState of no joints',)


def test_joint_states_are_rosbags_serialization_of_the_named_joints():
    ros = TYPESTORE.types
    msg = ros[JOINT_STATE](header=ros['std_msgs/msg/Header'](
        stamp=ros['builtin_interfaces/msg/Time'](sec=3, nanosec=4), frame_id=''),
        name=['x_slide', 'y_slide'], position=np.array([1.0, 2.0]),
        velocity=np.array([3.0, 4.0]), effort=np.array([5.0, 6.0]))
    wire = JointStatesWire(['x_slide', 'y_slide'])
    assert wire.encode(3, 4, [1.0, 2.0], [3.0, 4.0], [5.0, 6.0]) == bytes(
        TYPESTORE.serialize_cdr(msg, JOINT_STATE))


@pytest.mark.parametrize('translations', [[(1.0, 0.0, 0.0)], [(1.0, 0.0, 0.0)] * 3])
def test_transforms_need_one_translation_per_frame(translations):
    wire = TransformsWire([('world', 'x_slide'), ('x_slide', 'y_slide')])
    with pytest.raises(ValueError, match='zip'):
        wire.encode(0, 0, translations)
