# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A topic's QoS and names as rosbag2 (Jazzy) writes them in metadata.yaml, word for word
(what ``ros2 bag record`` stores for a matched publisher's endpoint), and the type names
a schema's dependencies are found under."""

from axis_drive_ros.bag.definitions import (
    JOINT_STATE,
    TopicSpec,
    dependencies,
    full_name,
    normalize,
    offered_qos,
    type_hash,
)
from axis_drive_ros.interface import qos

INFINITE = {'sec': 9223372036, 'nsec': 854775807}      # RMW_DURATION_INFINITE, 2**63 - 1 ns


def test_the_lockstep_profile_as_ros2_bag_record_stores_it():
    assert offered_qos(qos.LOCKSTEP) == {
        'history': 'unknown', 'depth': 0, 'reliability': 'reliable',
        'durability': 'transient_local', 'deadline': INFINITE, 'lifespan': INFINITE,
        'liveliness': 'automatic', 'liveliness_lease_duration': INFINITE,
        'avoid_ros_namespace_conventions': False}
    assert INFINITE['sec'] * 10 ** 9 + INFINITE['nsec'] == 2 ** 63 - 1


def test_set_durations_and_policies_are_stored_as_they_are():
    profile = qos.Qos(history='keep_all', depth=5, reliability='best_effort',
                      durability='volatile', deadline_ns=1_500_000_000, lifespan_ns=7,
                      liveliness='manual_by_topic',
                      liveliness_lease_duration_ns=3_000_000_001,
                      avoid_ros_namespace_conventions=True)
    assert offered_qos(profile) == {
        'history': 'unknown', 'depth': 0, 'reliability': 'best_effort',
        'durability': 'volatile', 'deadline': {'sec': 1, 'nsec': 500_000_000},
        'lifespan': {'sec': 0, 'nsec': 7}, 'liveliness': 'manual_by_topic',
        'liveliness_lease_duration': {'sec': 3, 'nsec': 1},
        'avoid_ros_namespace_conventions': True}


def test_the_topic_metadata_entry_of_metadata_yaml():
    spec = TopicSpec('/x_axis/setpoint', JOINT_STATE, (offered_qos(qos.LOCKSTEP),))
    assert spec.topic_metadata() == {
        'name': '/x_axis/setpoint', 'type': 'sensor_msgs/msg/JointState',
        'serialization_format': 'cdr',
        'offered_qos_profiles': [offered_qos(qos.LOCKSTEP)],
        'type_description_hash': type_hash('sensor_msgs/msg/JointState')}


def test_names_resolved_in_a_namespace():
    assert full_name('/x_axis', 'setpoint') == '/x_axis/setpoint'
    assert full_name('/x_axis/', 'setpoint') == '/x_axis/setpoint'
    assert full_name('/', 'setpoint') == '/setpoint'
    assert full_name('/x_axis', '/clock') == '/clock'
    assert full_name('/AXIS_X', 'setpoint') == '/AXIS_X/setpoint'


def test_type_names_normalised_to_pkg_msg_type():
    assert normalize('Header', 'std_msgs') == 'std_msgs/msg/Header'
    assert normalize('std_msgs/Header') == 'std_msgs/msg/Header'
    assert normalize('std_msgs/msg/Header') == 'std_msgs/msg/Header'


def test_a_field_type_without_a_package_is_in_the_types_own_package():
    # WrenchStamped.msg: "std_msgs/Header header", "Wrench wrench" (geometry_msgs' own).
    assert dependencies('geometry_msgs/msg/WrenchStamped') == [
        'geometry_msgs/msg/Wrench', 'std_msgs/msg/Header']
    assert dependencies('geometry_msgs/msg/Wrench') == ['geometry_msgs/msg/Vector3']
