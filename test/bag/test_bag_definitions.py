# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Schema text, type hashes, QoS and CDR facts the bag is built on, checked independently."""

import struct

import numpy as np
import pytest
import yaml
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from axis_drive_ros.bag.definitions import (
    CLOCK,
    JOINT_STATE,
    bag_topics,
    message_definition,
    msg_text,
    type_hash,
)
from axis_drive_ros.interface import cdr
from axis_drive_ros.interface.topics import codec_by_topic

SEPARATOR = '\n' + '=' * 80 + '\n'


def joint_state(names, sec=123, nanosec=456_789):
    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    msg.name = list(names)
    msg.position = [float(i) for i in range(len(names))]
    msg.velocity = [float('nan')] * len(names)
    msg.effort = [-1.5] * len(names)
    return msg


def test_schema_is_the_msg_files_with_each_dependency_after_a_delimiter():
    parts = message_definition(JOINT_STATE).split(SEPARATOR)
    assert parts[0] == msg_text(JOINT_STATE)
    assert parts[1] == 'MSG: std_msgs/msg/Header\n' + msg_text('std_msgs/msg/Header')
    assert parts[2] == 'MSG: builtin_interfaces/msg/Time\n' + msg_text('builtin_interfaces/Time')
    assert len(parts) == 3
    assert message_definition(CLOCK).split(SEPARATOR) == [
        msg_text(CLOCK), 'MSG: builtin_interfaces/msg/Time\n' + msg_text('builtin_interfaces/Time')]


def test_type_hashes_agree_with_rosbags_own_rihs01():
    store = get_typestore(Stores.ROS2_JAZZY)
    for name in (JOINT_STATE, CLOCK, cdr.WRENCH_STAMPED):
        assert type_hash(name) == store.hash_rihs01(name)
        assert type_hash(name).startswith('RIHS01_')


def test_topics_in_a_fixed_order_with_one_qos_source():
    specs = bag_topics('/x_axis')
    assert [s.name for s in specs] == ['/clock'] + [f'/x_axis/{t}' for t in codec_by_topic()]
    assert [s.type for s in specs] == [CLOCK] + [JOINT_STATE] * len(codec_by_topic())
    for spec in specs:
        text = spec.channel_metadata()['offered_qos_profiles']
        listed = spec.topic_metadata()['offered_qos_profiles']
        assert yaml.safe_load(text) == listed
        assert parse_qos(text) == parse_qos(listed)   # what rosbags compares
        assert spec.channel_metadata()['topic_type_hash'] == spec.type_description_hash
    assert bag_topics('/')[1].name == '/setpoint'
    # A run with a cut records the cutting_force node's topic too, last.
    cut = bag_topics('/x_axis', ('cutting_force',))
    assert cut[:-1] == specs
    assert (cut[-1].name, cut[-1].type) == ('/x_axis/cutting_force', cdr.WRENCH_STAMPED)
    assert cut[-1].offered_qos_profiles == specs[1].offered_qos_profiles


def test_the_wrench_schema_is_the_msg_files_with_each_dependency_once():
    store = get_typestore(Stores.ROS2_JAZZY)
    parts = message_definition(cdr.WRENCH_STAMPED).split(SEPARATOR)
    assert parts[0] == msg_text(cdr.WRENCH_STAMPED)
    assert [p.splitlines()[0] for p in parts[1:]] == [
        'MSG: geometry_msgs/msg/Wrench', 'MSG: geometry_msgs/msg/Vector3',
        'MSG: std_msgs/msg/Header', 'MSG: builtin_interfaces/msg/Time']
    # rosbags reads a message from the schema alone, as a reader without ROS would.
    from rosbags.typesys import get_types_from_msg
    types = {}
    for i, part in enumerate(parts):
        name, text = (cdr.WRENCH_STAMPED, part) if i == 0 else part.split('\n', 1)
        types.update(get_types_from_msg(text, name.removeprefix('MSG: ')))
    assert cdr.WRENCH_STAMPED in types and store.hash_rihs01(cdr.WRENCH_STAMPED).startswith(
        'RIHS01_')


def test_the_stamp_is_bytes_4_to_12_after_the_encapsulation_header():
    data = serialize_message(joint_state(['a', 'bb']))
    assert data[:4] == b'\x00\x01\x00\x00'  # CDR little-endian
    assert struct.unpack_from('<iI', data, 4) == (123, 456_789)
    assert cdr.stamp_nanoseconds(data) == 123_000_456_789
    clock = Clock()
    clock.clock.sec, clock.clock.nanosec = 7, 999_999_999
    assert cdr.stamp_nanoseconds(serialize_message(clock)) == 7_999_999_999


def test_canonical_form_zeroes_the_padding_and_nothing_else():
    names = ['command', 'demand_velocity', 'x', 'encoder_counts_per_rad']
    seen = set()
    for _ in range(20):  # the serializer leaves padding uninitialised: it may differ
        data = serialize_message(joint_state(names))
        pads = cdr.padding(JOINT_STATE, data)
        assert pads, 'layout not recognised'
        out = cdr.canonical(JOINT_STATE, data)
        in_pad = {i for a, b in pads for i in range(a, b)}
        assert all(out[i] == 0 for i in in_pad)
        assert all(out[i] == data[i] for i in range(len(data)) if i not in in_pad)
        assert cdr.canonical(JOINT_STATE, out) == out
        back = deserialize_message(out, JointState)
        assert list(back.name) == names and back.header.stamp.nanosec == 456_789
        seen.add(out)
    assert len(seen) == 1
    # 4-byte alignment after the strings, 8 before the doubles: padding where expected.
    assert (17, 20) in cdr.padding(JOINT_STATE, serialize_message(joint_state(['a'])))


def test_padding_is_zeroed_even_once_the_canonical_form_is_known():
    names = ['command', 'x']
    out = cdr.canonical(JOINT_STATE, serialize_message(joint_state(names)))
    assert cdr.canonical(JOINT_STATE, out) == out   # the form is known now
    dirty = bytearray(out)
    for a, b in cdr.padding(JOINT_STATE, out):
        dirty[a:b] = b'\xaa' * (b - a)
    assert bytes(dirty) != out and cdr.canonical(JOINT_STATE, bytes(dirty)) == out


def test_unknown_layout_is_left_untouched():
    data = serialize_message(joint_state(['a']))
    assert cdr.canonical(JOINT_STATE, data[:-3]) == data[:-3]


STORE = get_typestore(Stores.ROS2_JAZZY)


def rosbags_joint_state(names, sizes, frame_id, little_endian=True):
    """A JointState serialized by rosbags, which writes its padding as zeros."""
    t = STORE.types
    stamp = t['builtin_interfaces/msg/Time'](sec=3, nanosec=7)
    position, velocity, effort = (np.arange(n, dtype=np.float64) + 0.5 for n in sizes)
    msg = t[JOINT_STATE](header=t[cdr.HEADER](stamp=stamp, frame_id=frame_id),
                         name=list(names), position=position, velocity=velocity, effort=effort)
    return bytes(STORE.serialize_cdr(msg, JOINT_STATE, little_endian=little_endian))


def ignored_bytes(data, type_name):
    """The positions whose value rosbags' deserializer ignores (the padding), by trial."""
    found = []
    for i in range(4, len(data)):
        changed = bytearray(data)
        changed[i] ^= 0xa5
        try:
            again = STORE.serialize_cdr(STORE.deserialize_cdr(bytes(changed), type_name),
                                        type_name, little_endian=data[1] == 1)
        except Exception:  # noqa: BLE001 - a length or count byte: not padding
            continue
        if bytes(again) == data:
            found.append(i)
    return found


SHAPES = [([], (0, 0, 0), ''), (['a'], (1, 1, 1), ''), (['ab', 'c'], (2, 0, 1), 'xyz'),
          (['abcde'] * 3, (3, 3, 0), 'fr'), (['q'] * 5, (0, 5, 5), 'frame')]


@pytest.mark.parametrize('names, sizes, frame_id', SHAPES)
@pytest.mark.parametrize('little_endian', [True, False])
def test_padding_and_canonical_form_agree_with_rosbags(names, sizes, frame_id, little_endian,
                                                       monkeypatch):
    forget_layouts(monkeypatch)
    clean = rosbags_joint_state(names, sizes, frame_id, little_endian)
    pads = ignored_bytes(clean, JOINT_STATE)
    assert [i for a, b in cdr.padding(JOINT_STATE, clean) for i in range(a, b)] == pads
    dirty = bytearray(clean)
    for i in pads:
        dirty[i] = 0xee
    other = bytearray(dirty)
    other[4:12] = bytes(range(8))   # another stamp: the structure is what is cached
    # First sight (layout parsed), then the layout known, then the clean form known.
    assert cdr.canonical(JOINT_STATE, bytes(dirty)) == clean
    assert cdr.canonical(JOINT_STATE, dirty) == clean
    assert cdr.canonical(JOINT_STATE, clean) == clean
    assert cdr.canonical(JOINT_STATE, bytes(other)) == clean[:4] + bytes(range(8)) + clean[12:]
    assert cdr.stamp_nanoseconds(clean) == 3_000_000_007


def forget_layouts(monkeypatch):
    """Forget the layouts other tests taught canonical(), so a test's are parsed there."""
    monkeypatch.setattr(cdr, '_LAYOUTS', {})
    monkeypatch.setattr(cdr, '_CANONICAL_FORMS', {})


def dirtied(clean, type_name):
    dirty = bytearray(clean)
    for i in ignored_bytes(clean, type_name):
        dirty[i] = 0xee
    return bytes(dirty)


def test_two_layouts_of_one_size_and_values_are_told_apart(monkeypatch):
    forget_layouts(monkeypatch)
    first = rosbags_joint_state(['abc'], (1, 1, 1), 'a')
    second = rosbags_joint_state(['a'], (1, 1, 1), 'abc')
    assert len(first) == len(second) and first != second
    assert cdr.canonical(JOINT_STATE, dirtied(first, JOINT_STATE)) == first
    assert cdr.canonical(JOINT_STATE, dirtied(second, JOINT_STATE)) == second
    assert cdr.canonical(JOINT_STATE, dirtied(first, JOINT_STATE)) == first


def test_a_header_padded_to_its_end_and_a_clock_with_no_padding():
    t = STORE.types
    stamp = t['builtin_interfaces/msg/Time'](sec=-2, nanosec=999_999_999)
    header = bytes(STORE.serialize_cdr(t[cdr.HEADER](stamp=stamp, frame_id='a'), cdr.HEADER))
    assert len(header) == 18 and ignored_bytes(header, cdr.HEADER) == []
    # The body (14 bytes) padded to its 4-byte alignment, as rclpy sends it.
    padded = header + b'\x01\x02'
    assert cdr.padding(cdr.HEADER, padded) == [(18, 20)]
    assert cdr.canonical(cdr.HEADER, padded) == header + bytes(2)
    assert cdr.padding(cdr.HEADER, header + bytes(7)) == [(18, 25)]   # to an 8-byte end
    assert cdr.padding(cdr.HEADER, header + bytes(8)) is None   # more than padding
    clock = bytes(STORE.serialize_cdr(t[CLOCK](clock=stamp), CLOCK))
    assert cdr.padding(CLOCK, clock) == []
    assert cdr.stamp_nanoseconds(clock) == -1_000_000_001
    big_endian = bytes(STORE.serialize_cdr(t[CLOCK](clock=stamp), CLOCK, little_endian=False))
    assert big_endian[:4] == bytes(4) and big_endian != clock
    assert cdr.stamp_nanoseconds(big_endian) == -1_000_000_001


def test_the_copied_definitions_are_the_installed_ros_packages_files():
    # The bag's schemas and hashes come from interface/share, so that a pure run writes
    # the same bag without ROS installed; they must be ROS's own files, byte for byte.
    import sys
    from pathlib import Path

    from axis_drive_ros.interface.cdr import SHARE
    copies = sorted(p for p in Path(SHARE).glob('*/msg/*') if p.parent.parent.name != 'tf2_msgs')
    assert {p.stem for p in copies} == {'JointState', 'Header', 'Time', 'Clock',
                                        'WrenchStamped', 'Wrench', 'Vector3', 'String',
                                        'TransformStamped', 'Transform', 'Quaternion'}
    assert len(copies) == 22
    for copy in copies:
        package = copy.parent.parent.name
        installed = Path(sys.prefix, 'share', package, 'msg', copy.name)   # the ROS wheels
        assert copy.read_bytes() == installed.read_bytes(), copy


def test_the_tf_message_definition_is_rosbags_own_and_refers_to_the_installed_types():
    # tf2_msgs has no wheel: its .msg is geometry2's (one line), its .json written here
    # from TransformStamped's installed description; rosbags' RIHS01 of its own built-in
    # TFMessage is the hash that ROS computes (RIHS01_e369d0f0...).
    import json
    import sys
    from pathlib import Path

    from axis_drive_ros.interface.cdr import SHARE
    store = get_typestore(Stores.ROS2_JAZZY)
    assert msg_text(cdr.TF_MESSAGE) == 'geometry_msgs/TransformStamped[] transforms\n'
    assert type_hash(cdr.TF_MESSAGE) == store.hash_rihs01(cdr.TF_MESSAGE)
    assert type_hash(cdr.TF_MESSAGE).startswith('RIHS01_e369d0f05a23ae')
    ours = json.loads(Path(SHARE, 'tf2_msgs/msg/TFMessage.json').read_text())
    stamped = json.loads(Path(sys.prefix, 'share/geometry_msgs/msg/TransformStamped.json')
                         .read_text())['type_description_msg']
    refs = ours['type_description_msg']['referenced_type_descriptions']
    assert refs == sorted([stamped['type_description'], *stamped['referenced_type_descriptions']],
                          key=lambda t: t['type_name'])
    assert [h['type_name'] for h in ours['type_hashes']] == [
        cdr.TF_MESSAGE, *(r['type_name'] for r in refs)]
    assert all(h['hash_string'] == store.hash_rihs01(h['type_name'])
               for h in ours['type_hashes'])
