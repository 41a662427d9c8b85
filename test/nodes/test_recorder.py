# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The recorder node: same bag bytes in every mode, and a bag that survives its recorder."""

import random
import subprocess
import sys
import time

import numpy as np
import pytest
import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosbags.rosbag2 import Reader
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from axis_drive_ros import runner
from axis_drive_ros.bag.definitions import offered_qos
from axis_drive_ros.bag.messages import TraceMessages, write_trace
from axis_drive_ros.bag.reader import read_run
from axis_drive_ros.interface import qos
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate
from axis_drive_ros.nodes.lockstep import CLOCK_QOS, LOCKSTEP_QOS
from axis_drive_ros.nodes.recorder import Recorder


def short(duration):
    machine = Machine.default().with_overrides([f'run.duration={duration}'])
    return machine, simulate(machine)


def assert_prefix(trace, pure, rows):
    for module, signals in pure.outputs.items():
        assert list(trace.outputs[module]) == list(signals)
        for name, x in signals.items():
            y = trace.outputs[module][name]
            assert y.shape == (rows,), f'{module}.{name}'
            assert (y.view(np.uint64) == x[:rows].view(np.uint64)).all(), f'{module}.{name}'


def files(bag):
    return {name: (bag / name).read_bytes() for name in ('bag_0.mcap', 'metadata.yaml')}


def test_processes_in_process_and_pure_bags_are_byte_identical(tmp_path):
    # The default machine's whole run: every signal of both ROS modes the pure scheduler's,
    # bit for bit, and the three bags the same bytes.
    machine = Machine.default()
    pure = simulate(machine)
    seen = []
    (tmp_path / 'p').mkdir()
    procs = runner.run_processes(machine, str(tmp_path / 'p'), progress=seen.append)
    assert_prefix(procs, pure, len(pure.time))
    assert procs.stepping_wall_time > 0 and seen[-1] == machine.run.steps
    (tmp_path / 'i').mkdir()
    inproc = runner.run_in_process(machine, str(tmp_path / 'i'))
    assert_prefix(inproc, pure, len(pure.time))
    write_trace(pure, str(tmp_path / 'pure' / 'bag'))
    bags = [files(tmp_path / d / 'bag') for d in ('p', 'i', 'pure')]
    assert bags[0] == bags[1] == bags[2]
    assert not (tmp_path / 'p' / 'bag.partial').exists()


def test_steps_written_in_order_whatever_the_arrival_order(tmp_path):
    """Shuffled deliveries, repeats, /clock messages superseded: still the pure bag's bytes."""
    machine, pure = short(0.1)
    messages = TraceMessages(pure)
    rng = random.Random(4)
    events, dropped = [], 0
    for k in range(messages.steps):
        for i, data in enumerate(messages.step(k)):
            if i == 0 and k % 10 == 5:
                dropped += 1      # replaced on /clock (depth 1) by step k + 1's
                continue
            # /clock arrives in order (one publisher); the axis topics any time in 8 steps.
            t = k + (rng.uniform(0, 8) if i else 0)
            events.append((t, i, data))
            if i and rng.random() < 0.1:  # a later repeat (another publisher's): not recorded
                events.append((t + rng.uniform(0, 2), i, data[:-1] + b'\x01'))
    events.sort()
    rclpy.init()
    try:
        node = Recorder(namespace='/x_axis', parameter_overrides=[
            Parameter('output', value=str(tmp_path / 'bag')),
            Parameter('run.duration', value=machine.run.duration)])
        for _, i, data in events:
            node.on_message(i, data)
        assert node.finished.done() and node.clocks_filled == dropped == 10
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
    write_trace(pure, str(tmp_path / 'pure'))
    assert files(tmp_path / 'bag') == files(tmp_path / 'pure')


def test_offered_qos_is_what_the_middleware_reports_for_the_publishers():
    rclpy.init()
    try:
        node = Node('qos_probe')
        node.create_publisher(JointState, 'probe_state', LOCKSTEP_QOS)
        node.create_publisher(Clock, 'probe_clock', CLOCK_QOS)
        # The profiles the nodes use, built from the interface's plain data, as the bag says.
        for topic, profile in (('/probe_state', qos.LOCKSTEP), ('/probe_clock', qos.CLOCK)):
            (info,) = node.get_publishers_info_by_topic(topic)
            q = info.qos_profile

            def t(d):
                return {'sec': d.nanoseconds // 10 ** 9, 'nsec': d.nanoseconds % 10 ** 9}

            reported = {'history': q.history.name.lower(), 'depth': q.depth,
                        'reliability': q.reliability.name.lower(),
                        'durability': q.durability.name.lower(), 'deadline': t(q.deadline),
                        'lifespan': t(q.lifespan), 'liveliness': q.liveliness.name.lower(),
                        'liveliness_lease_duration': t(q.liveliness_lease_duration),
                        'avoid_ros_namespace_conventions': q.avoid_ros_namespace_conventions}
            assert reported == offered_qos(profile)
        node.destroy_node()
    finally:
        rclpy.try_shutdown()


def test_recorder_killed_mid_run_is_named_and_its_bag_gives_the_steps_before(tmp_path,
                                                                              faulty_nodes):
    machine, pure = short(0.5)
    extra = {'recorder': {'inject_signal_at_step': 250, 'inject_signal': 'SIGKILL',
                          'chunk_steps': 100}}
    with pytest.raises(runner.RunFailed, match=r"node 'recorder' failed .*killed by SIGKILL"):
        runner.run_processes(machine, str(tmp_path), extra_params=extra)
    assert (tmp_path / 'bag.partial').is_dir() and not (tmp_path / 'bag').exists()
    run = read_run(str(tmp_path))
    assert not run.complete
    assert 'temporary name' in run.problem and 'cut short' in run.problem
    assert 'recovered steps 0..199 of 0..500' in run.problem
    assert_prefix(run.trace, pure, 200)


def test_recorder_stopped_by_sigterm_closes_a_valid_bag(tmp_path, faulty_nodes):
    machine, pure = short(0.5)
    extra = {'recorder': {'inject_signal_at_step': 150, 'inject_signal': 'SIGTERM'}}
    with pytest.raises(runner.RunFailed,
                       match=r"node 'recorder' failed \(exit status 0\): recorder: stopped by "
                             r"SIGTERM, not by the runner"):
        runner.run_processes(machine, str(tmp_path), extra_params=extra)
    assert (tmp_path / 'bag').is_dir() and not (tmp_path / 'bag.partial').exists()
    run = read_run(str(tmp_path))
    assert not run.complete and 'interrupted by SIGTERM' in run.problem
    assert 'cut short' not in run.problem
    assert 150 <= run.steps < 500
    assert_prefix(run.trace, pure, run.steps + 1)
    with Reader(tmp_path / 'bag') as reader:   # metadata.yaml matches what the MCAP holds
        assert [c.msgcount for c in reader.connections] == [run.steps + 1] * 8 + [1]
        assert sum(1 for _ in reader.messages()) == 8 * (run.steps + 1) + 1


@pytest.mark.parametrize('mode', ['processes', 'in-process'])
def test_a_failed_run_leaves_a_closed_bag_of_every_step_recorded(tmp_path, mode,
                                                                  faulty_nodes):
    machine, pure = short(0.2)
    extra = {'load': {'inject_stall_at_step': 50},
             'lockstep_clock': {'participant_timeout': 1.0}}
    run_mode = runner.run_processes if mode == 'processes' else runner.run_in_process
    with pytest.raises(runner.RunFailed, match=r"participant 'load' did not complete step 50"):
        run_mode(machine, str(tmp_path), extra_params=extra)
    run = read_run(str(tmp_path / 'bag'))
    # On its own, told by the clock which node failed, or stopped by the runner first.
    ended = (["recorder gave up: the clock stopped the run: participant 'load'",
              'interrupted by SIGINT'] if mode == 'processes' else ['run failed'])
    assert not run.complete and 'cut short' not in run.problem
    assert any(e in run.problem for e in ended), run.problem
    assert 50 - 9 <= run.steps <= 49   # the recorder trails the clock by at most 8 steps
    assert_prefix(run.trace, pure, run.steps + 1)


def test_recorder_refuses_an_existing_output(tmp_path):
    (tmp_path / 'bag').mkdir()
    start = time.monotonic()
    out = subprocess.run([sys.executable, '-m', 'axis_drive_ros.nodes.recorder', '--ros-args',
                          '-p', f'output:={tmp_path / "bag"}'],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2, out.stderr
    assert out.stderr.strip().splitlines()[-1] == f'recorder: error: {tmp_path / "bag"}: ' \
                                                  'already exists'
    assert time.monotonic() - start < 60
