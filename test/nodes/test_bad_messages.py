# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A foreign node on an axis topic: NaN, conflicting and repeated messages."""

import threading

import pytest
from conftest import join_start_barrier, waiting_for_side_node
from sensor_msgs.msg import JointState

from axis_drive_ros import runner
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate
from axis_drive_ros.nodes.lockstep import LOCKSTEP_QOS


def intruder(side_node, machine, action, done, acted, after_step=150):
    """Once /clock passes ``after_step``, act on the axis's setpoint topic.  The run starts
    once the intruder hears /clock and the controller, and the drive and the recorder hear
    it."""
    with side_node('intruder') as (node, executor, clock_step):
        setpoints = []
        sub = node.create_subscription(JointState, '/x_axis/setpoint', setpoints.append,
                                       LOCKSTEP_QOS)
        pub = node.create_publisher(JointState, '/x_axis/setpoint', LOCKSTEP_QOS)
        # Matched counts include this node's own reader and writer; discovery is slow once
        # the run is going, so the run waits for the controller, the drive and the recorder.
        join_start_barrier(node, executor, lambda: clock_step() >= 0
                           and sub.get_publisher_count() >= 2
                           and pub.get_subscription_count() >= 3, machine, done)
        while (clock_step() < after_step or len(setpoints) < 3) and not done.is_set():
            executor.spin_once(timeout_sec=0.05)
        if not done.is_set():
            action(pub, setpoints)
            acted.set()
            while not done.is_set():
                executor.spin_once(timeout_sec=0.05)


def run_with(tmp_path, side_node, action, duration=3.0):
    """Run the axis with an intruder; the intruder must have acted before the run ended.

    3 s of sim time, for the intruder (a Python thread on the default executor) to catch up
    with /clock past step 150.
    """
    machine = Machine.default().with_overrides([f'run.duration={duration}'])
    done, acted = threading.Event(), threading.Event()
    thread = threading.Thread(target=intruder, args=(side_node, machine, action, done, acted))
    thread.start()
    try:
        return machine, runner.run_processes(machine, str(tmp_path),
                                             extra_params=waiting_for_side_node())
    finally:
        done.set()
        thread.join(timeout=30)
        assert acted.is_set(), 'the run ended before the intruder acted'


def nan_setpoint(pub, setpoints):
    msg = setpoints[-1]
    msg.effort = [float('nan')]
    pub.publish(msg)


def altered_repeat(pub, setpoints):
    msg = setpoints[-3]  # a step the drive has applied already, with another value
    msg.effort = [msg.effort[0] + 0.5]
    pub.publish(msg)


def exact_repeat(pub, setpoints):
    for msg in setpoints[-3:]:
        pub.publish(msg)


@pytest.mark.parametrize('action, expected', [(nan_setpoint, 'non-finite command'),
                                              (altered_repeat, 'setpoint')])
def test_bad_input_stops_the_run_with_a_clear_error(tmp_path, side_node, action, expected):
    with pytest.raises(runner.RunFailed, match="node 'drive'") as info:
        run_with(tmp_path, side_node, action)
    assert 'rejected input' in str(info.value) and expected in str(info.value)


def test_a_valid_repeat_of_an_applied_step_is_ignored(tmp_path, side_node,
                                                      assert_bit_identical):
    machine, trace = run_with(tmp_path, side_node, exact_repeat)
    assert_bit_identical(simulate(machine), trace)
