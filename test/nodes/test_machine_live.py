# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A ROS-mode run publishes the machine live: /joint_states at every step, the URDF latched.

What robot_state_publisher (or Foxglove) needs to show the machine moving: the live
messages are the bag's, byte for byte (the bag's own are the pure run's:
test/nodes/test_recorder.py).
"""


from conftest import join_start_barrier, run_beside
from mcap.reader import make_reader
from rclpy.qos import HistoryPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from axis_drive_ros import runner
from axis_drive_ros.interface import qos
from axis_drive_ros.interface.cdr import stamp_nanoseconds
from axis_drive_ros.interface.urdf import machine_urdf
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.nodes.lockstep import qos_profile


def bag_messages(run_dir, topic):
    with open(run_dir / runner.BAG / 'bag_0.mcap', 'rb') as f:
        return [bytes(m.data) for _, c, m in make_reader(f).iter_messages() if c.topic == topic]


def listen(side_node, machine, joint_states, descriptions, stop):
    """A listener the run's start barrier waits for, until the recorder has matched it.

    The run does not wait for a listener that is no participant, and on a loaded machine
    the recorder matched it up to seconds after the run started (a writer's match with a
    reader that was there before it: 0.01-1.8 s measured; the run steps 1000-2000 steps a
    second): most steps or all of a 1.5 s or 3 s run were published before it, unheard.
    Seeing the recorder's /joint_states publisher is not enough either: the recorder's
    side of the match comes later (steps 1-13 were still lost).  The latched
    /robot_description, its other reader, arriving here is: the recorder matched both
    readers by then, in the order they were made (one reliable discovery channel).  Its
    history holds every step: the QoS the recorder offers (reliable, volatile) with a
    depth of its own, as a reader may choose.
    """
    with side_node('machine_listener', clock=False) as (node, executor, _):
        every_step = qos_profile(qos.MACHINE_STATE)
        every_step.history, every_step.depth = HistoryPolicy.KEEP_LAST, machine.run.steps + 1
        node.create_subscription(JointState, '/joint_states', joint_states.append,
                                 every_step, raw=True)
        # Latched (transient local), as robot_state_publisher offers it: heard even when
        # the listener matches the recorder after step 0, when it is published.
        node.create_subscription(String, '/robot_description', descriptions.append,
                                 qos_profile(qos.ROBOT_DESCRIPTION), raw=True)
        join_start_barrier(node, executor, lambda: len(descriptions) > 0, machine, stop)
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.05)
        for _ in range(20):
            executor.spin_once(timeout_sec=0.05)


def test_a_processes_run_publishes_its_joint_states_and_urdf_live(tmp_path, side_node):
    machine = Machine.default().with_overrides(['run.duration=0.6'])
    joint_states, descriptions = [], []
    run_beside(machine, str(tmp_path), listen, side_node, machine, joint_states, descriptions)
    recorded = bag_messages(tmp_path, '/joint_states')
    assert len(recorded) == machine.run.steps + 1
    # Step 1 comes after the match (step 0 may come before it: volatile, not resent), and
    # from then on every step, in order, each the bag's message of its step.
    steps = [stamp_nanoseconds(live) // 1_000_000 for live in joint_states]
    assert steps in (list(range(machine.run.steps + 1)), list(range(1, machine.run.steps + 1)))
    assert all(same_message(live, recorded[k]) for live, k in zip(joint_states, steps))
    (description,) = bag_messages(tmp_path, '/robot_description')
    assert len(descriptions) == 1 and same_message(descriptions[0], description)
    assert machine_urdf([('/x_axis', machine)]).encode() in description


def same_message(live: bytes, recorded: bytes) -> bool:
    """The same bytes, but for the zeros Fast DDS may pad a payload with to 4 bytes."""
    pad = live[len(recorded):]
    return live[:len(recorded)] == recorded and len(pad) < 4 and not any(pad)
