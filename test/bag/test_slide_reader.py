# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The slide's values (/joint_states, /tf) read from any form of an axis's load/torques."""

import random

import pytest
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from axis_drive_ros.bag.messages import SlideReader
from axis_drive_ros.interface.topics import codec_by_topic
from axis_drive_ros.interface.urdf import SLIDE_SIGNALS, SLIDE_TOPIC
from axis_drive_ros.interface.wire import JointStateWire

CODEC = codec_by_topic()[SLIDE_TOPIC]


def values_by_name(seed: int) -> dict[str, float]:
    rng = random.Random(seed)
    return {s: rng.uniform(-1e3, 1e3) for s in CODEC.signals}


def rclpy_message(values: dict[str, float], order) -> bytes:
    """rclpy's serialization (its padding as it leaves it), the signals in ``order``."""
    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 345_678
    msg.name = list(order)
    field = dict(zip(CODEC.signals, CODEC.fields))
    for f in ('position', 'velocity', 'effort'):
        setattr(msg, f, [values[s] if field[s] == f else float('nan') for s in order])
    return serialize_message(msg)


@pytest.mark.parametrize('form', ['hosts', 'rclpy'])
def test_the_slide_of_every_form(form):
    values = values_by_name(7)
    data = (JointStateWire(CODEC).encode(12, 345_678, [values[s] for s in CODEC.signals])
            if form == 'hosts' else rclpy_message(values, CODEC.signals))
    assert SlideReader(CODEC).read(data) == (12, 345_678, tuple(values[s] for s in SLIDE_SIGNALS))


def test_what_is_not_the_topics_message_is_refused():
    order = list(CODEC.signals)
    random.Random(1).shuffle(order)
    with pytest.raises(ValueError, match='unexpected names'):
        SlideReader(CODEC).read(rclpy_message(values_by_name(7), order))
    with pytest.raises(ValueError):
        SlideReader(CODEC).read(b'\x00\x01\x00\x00' + bytes(20))
