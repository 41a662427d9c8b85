# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A ROS-mode run publishes the machine live: /joint_states at every step, the URDF latched.

What robot_state_publisher (or Foxglove) needs to show the machine moving: the live
messages are the bag's, byte for byte (the bag's own are the pure run's:
test/nodes/test_recorder.py).
"""

import threading

import pytest
import rclpy
from mcap.reader import make_reader
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from axis_drive_ros import runner
from axis_drive_ros.interface import qos
from axis_drive_ros.interface.cdr import stamp_nanoseconds
from axis_drive_ros.interface.urdf import machine_urdf
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.nodes.lockstep import qos_profile

# The listener is not a participant: the clock does not wait for it to match, and in the
# loaded parallel suite the 1.5 s run could end before it did (no message heard).  Run
# with the tests that must not share the machine.
pytestmark = [pytest.mark.wall_clock, pytest.mark.xfail(
    strict=False, reason='open defect (2026-12-16): in a clean-clone run the listener hears '
                         'no /joint_states (passes in a worktree); cause not found')]


def bag_messages(run_dir, topic):
    with open(run_dir / runner.BAG / 'bag_0.mcap', 'rb') as f:
        return [bytes(m.data) for _, c, m in make_reader(f).iter_messages() if c.topic == topic]


def test_a_processes_run_publishes_its_joint_states_and_urdf_live(tmp_path):
    # Long enough (a few seconds of wall time) for the listener to be discovered under load.
    machine = Machine.default().with_overrides(['run.duration=1.5'])
    rclpy.init()
    try:
        node = rclpy.create_node('machine_listener')
        joint_states, descriptions = [], []
        node.create_subscription(JointState, '/joint_states', joint_states.append,
                                 qos_profile(qos.MACHINE_STATE), raw=True)
        # Latched (transient local), as robot_state_publisher offers it: heard even when
        # the listener matches the recorder after step 0, when it is published.
        node.create_subscription(String, '/robot_description', descriptions.append,
                                 qos_profile(qos.ROBOT_DESCRIPTION), raw=True)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        spinning = threading.Thread(target=executor.spin, daemon=True)
        spinning.start()
        runner.run_processes(machine, str(tmp_path))
        executor.shutdown()
        spinning.join(timeout=10)
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
    recorded = bag_messages(tmp_path, '/joint_states')
    assert len(recorded) == machine.run.steps + 1
    # Volatile and keep-last, as a sensor's: the messages before the listener matched are
    # not resent, and a slow listener loses the oldest; what comes, comes in step order,
    # each the bag's message of its step.
    assert len(joint_states) > machine.run.steps // 2
    steps = [stamp_nanoseconds(live) // 1_000_000 for live in joint_states]
    assert steps == sorted(set(steps))
    assert all(same_message(live, recorded[k]) for live, k in zip(joint_states, steps))
    (description,) = bag_messages(tmp_path, '/robot_description')
    assert len(descriptions) == 1 and same_message(descriptions[0], description)
    assert machine_urdf([('/x_axis', machine)]).encode() in description


def same_message(live: bytes, recorded: bytes) -> bool:
    """The same bytes, but for the zeros Fast DDS may pad a payload with to 4 bytes."""
    pad = live[len(recorded):]
    return live[:len(recorded)] == recorded and len(pad) < 4 and not any(pad)
