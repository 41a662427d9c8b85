# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""``/tf`` of a three-axis machine against its URDF read by ROS's URDF parser: each
transform is its joint's origin moved by the slide position along the joint's axis."""

import pytest
from rosbags.typesys import Stores, get_typestore
from urdf_parser_py.urdf import URDF

from axis_drive_ros.interface.urdf import MachineState, machine_urdf
from axis_drive_ros.model.machine import Machine

AXES = ['/x_axis', '/y_axis', '/z_axis']


def test_each_transform_is_its_joint_origin_moved_along_its_axis():
    machine = Machine.default()
    robot = URDF.from_xml_string(machine_urdf([(ns, machine) for ns in AXES]).encode())
    positions = [0.25, -0.5, 0.125]
    _, tf = MachineState(AXES).messages(1, 2, [(p, 0.0, 0.0) for p in positions])
    msg = get_typestore(Stores.ROS2_JAZZY).deserialize_cdr(tf, 'tf2_msgs/msg/TFMessage')
    assert len(msg.transforms) == len(robot.joints) == 3
    for joint, p, t in zip(robot.joints, positions, msg.transforms):
        assert (t.header.frame_id, t.child_frame_id) == (joint.parent, joint.child)
        moved = t.transform.translation
        assert [moved.x, moved.y, moved.z] == pytest.approx(
            [o + p * a for o, a in zip(joint.origin.xyz, joint.axis)], abs=1e-6)
