# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A foreign node on an axis topic: NaN, conflicting and repeated messages."""

import threading

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from axis_drive_ros import runner
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate
from axis_drive_ros.nodes.lockstep import LOCKSTEP_QOS


def intruder(action, done, acted, after_step=150):
    """Own rclpy context: wait for /clock to pass ``after_step``, then act on the axis."""
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = Node('intruder', context=ctx)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        seen = {'step': -1, 'setpoints': []}
        node.create_subscription(Clock, '/clock', lambda m: seen.__setitem__(
            'step', (m.clock.sec * 10 ** 9 + m.clock.nanosec) // 1_000_000), 10)
        node.create_subscription(JointState, '/x_axis/setpoint',
                                 lambda m: seen['setpoints'].append(m), LOCKSTEP_QOS)
        pub = node.create_publisher(JointState, '/x_axis/setpoint', LOCKSTEP_QOS)
        while (seen['step'] < after_step or len(seen['setpoints']) < 3) and not done.is_set():
            executor.spin_once(timeout_sec=0.05)
        if not done.is_set():
            action(pub, seen)
            acted.set()
            while not done.is_set():
                executor.spin_once(timeout_sec=0.05)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def run_with(tmp_path, action, duration=5.0):
    """Run the axis with an intruder; the intruder must have acted before the run ended."""
    machine = Machine.default().with_overrides([f'run.duration={duration}'])
    done, acted = threading.Event(), threading.Event()
    thread = threading.Thread(target=intruder, args=(action, done, acted))
    thread.start()
    try:
        return machine, runner.run_processes(machine, str(tmp_path))
    finally:
        done.set()
        thread.join(timeout=30)
        assert acted.is_set(), 'the run ended before the intruder acted'


def nan_setpoint(pub, seen):
    msg = seen['setpoints'][-1]
    msg.effort = [float('nan')]
    pub.publish(msg)


def altered_repeat(pub, seen):
    msg = seen['setpoints'][-3]  # a step the drive has applied already, with another value
    msg.effort = [msg.effort[0] + 0.5]
    pub.publish(msg)


def exact_repeat(pub, seen):
    for msg in seen['setpoints'][-3:]:
        pub.publish(msg)


@pytest.mark.parametrize('action, expected', [(nan_setpoint, 'non-finite command'),
                                              (altered_repeat, 'setpoint')])
def test_bad_input_stops_the_run_with_a_clear_error(tmp_path, action, expected):
    with pytest.raises(runner.RunFailed, match="node 'drive'") as info:
        run_with(tmp_path, action)
    assert 'rejected input' in str(info.value) and expected in str(info.value)


def test_a_valid_repeat_of_an_applied_step_is_ignored(tmp_path, assert_bit_identical):
    machine, trace = run_with(tmp_path, exact_repeat)
    assert_bit_identical(simulate(machine), trace)
