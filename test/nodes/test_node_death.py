# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Any node SIGKILLed while the five run on their own (as started by hand or by
``ros2 launch``, no runner to stop them): every other node exits within its timeout with a
line naming the dead node, and the bag keeps every step completed, bit for bit."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from axis_drive_ros import runner
from axis_drive_ros.bag.reader import read_run
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate

EXIT_WITHIN = 12.0
"""The longest documented way to end: peer_timeout (10 s) plus a check or two."""


def recorded(stats) -> int:
    try:
        return json.loads(stats.read_text())['steps']
    except (OSError, ValueError):
        return 0


def start_five(tmp_path, machine):
    """The five nodes, each on its own (no runner), with their log files: (procs, logs)."""
    extra = {'recorder': {'output': str(tmp_path / 'bag'),
                          'stats_file': str(tmp_path / 'stats.json'), 'chunk_steps': 50}}
    args = runner.ros_args(runner.write_params(machine, str(tmp_path / 'params.yaml'), extra),
                           '/x_axis')
    procs, logs = {}, {}
    for name in runner.NODES:
        logs[name] = tmp_path / f'{name}.log'
        with open(logs[name], 'w', encoding='utf-8') as log:
            procs[name] = subprocess.Popen(
                [sys.executable, '-m', f'axis_drive_ros.nodes.{name}', *args],
                stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT)
    return procs, logs


def wait_until_recorded(tmp_path, procs, steps: int) -> None:
    deadline = time.monotonic() + 90
    while recorded(tmp_path / 'stats.json') < steps:
        assert time.monotonic() < deadline, 'the run did not get going'
        assert all(p.poll() is None for p in procs.values())
        time.sleep(0.05)


def exit_times(procs, since: float, skip=()) -> dict[str, float]:
    """Node -> seconds from ``since`` to its exit, watched for EXIT_WITHIN + 10 s."""
    ended = {}
    while len(ended) < len(procs) - len(skip) and time.monotonic() - since < EXIT_WITHIN + 10:
        for name, p in procs.items():
            if name not in ended and name not in skip and p.poll() is not None:
                ended[name] = time.monotonic() - since
        time.sleep(0.05)
    return ended


def end_all(procs) -> None:
    for p in procs.values():
        if p.poll() is None:
            p.kill()
        p.wait()


def assert_bag_keeps_every_step_done(tmp_path, machine) -> None:
    bag = read_run(str(tmp_path))
    assert not bag.complete and 0 < bag.steps < machine.run.steps
    pure = simulate(machine)
    for module, signals in bag.trace.outputs.items():
        for name, values in signals.items():
            expected = pure[f'{module}.{name}'][:bag.steps + 1]
            assert np.array_equal(values.view(np.uint64), expected.view(np.uint64)), name


def error_lines(name, log) -> list[str]:
    return [ln for ln in log.read_text().splitlines() if f'{name}: error:' in ln]


@pytest.mark.parametrize('victim', runner.NODES)
def test_every_other_node_ends_naming_a_sigkilled_one(tmp_path, victim):
    machine = Machine.default().with_overrides(['run.duration=60'])
    procs, logs = start_five(tmp_path, machine)
    try:
        wait_until_recorded(tmp_path, procs, 300)
        os.kill(procs[victim].pid, signal.SIGKILL)
        ended = exit_times(procs, time.monotonic(), skip=(victim,))
    finally:
        end_all(procs)
    survivors = [n for n in runner.NODES if n != victim]
    late = {n: ended.get(n) for n in survivors if ended.get(n, 99.0) > EXIT_WITHIN}
    assert not late, f'exit times after the SIGKILL of {victim}: {late}'
    for name in survivors:
        errors = error_lines(name, logs[name])
        assert procs[name].returncode == 1 and errors, logs[name].read_text()
        assert victim in errors[-1], errors[-1]
    assert_bag_keeps_every_step_done(tmp_path, machine)


def test_a_rejected_message_ends_every_node(tmp_path, side_node):
    # A NaN on reaction_torque, sent as the axis sends (reliable, transient-local): the
    # controller and the drive reject it and stop; the clock names the one it waited for,
    # and the load and the recorder end with it.
    from sensor_msgs.msg import JointState

    from axis_drive_ros.interface.topics import CLOCK_STOPPED, codec_by_topic
    from axis_drive_ros.nodes.lockstep import LOCKSTEP_QOS
    machine = Machine.default().with_overrides(['run.duration=60'])
    procs, logs = start_five(tmp_path, machine)
    try:
        wait_until_recorded(tmp_path, procs, 300)
        with side_node('intruder', clock=False) as (node, executor, _):
            pub = node.create_publisher(JointState, '/x_axis/reaction_torque', LOCKSTEP_QOS)
            signals = codec_by_topic()['reaction_torque'].signals
            pub.publish(JointState(name=list(signals), effort=[float('nan')] * len(signals),
                                   position=[0.0] * len(signals),
                                   velocity=[0.0] * len(signals)))
            sent = time.monotonic()
            ended = exit_times(procs, sent)
    finally:
        end_all(procs)
    late = {n: ended.get(n) for n in runner.NODES if ended.get(n, 99.0) > EXIT_WITHIN}
    assert not late, f'exit times after the bad message: {late}'
    rejected = [n for n in ('controller', 'drive')
                if any('rejected input: reaction_torque' in ln
                       for ln in error_lines(n, logs[n]))]
    assert rejected and all(procs[n].returncode == 1 for n in runner.NODES)
    clock = error_lines('lockstep_clock', logs['lockstep_clock'])[-1]
    assert any(repr(n) in clock for n in rejected), clock
    for name in ('load', 'recorder'):
        assert CLOCK_STOPPED in error_lines(name, logs[name])[-1]
    assert_bag_keeps_every_step_done(tmp_path, machine)
