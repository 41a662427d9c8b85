# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""ROS parameters as ROS users expect: descriptors, overrides refused with their range,
mid-run gain changes applied at a step boundary, bit-identical with the pure scheduler."""

import re
import subprocess
import sys

import numpy as np
from conftest import join_start_barrier, run_beside
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters

from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate


def run_node(*ros_args):
    return subprocess.run([sys.executable, '-m', 'axis_drive_ros.nodes.drive', '--ros-args',
                           *ros_args], capture_output=True, text=True, timeout=60)


def test_out_of_range_override_is_refused_with_the_range():
    r = run_node('-p', 'motor.rotor_inertia:=-1.0')
    assert r.returncode == 2 and 'Traceback' not in r.stderr
    line, = r.stderr.strip().splitlines()
    assert 'motor.rotor_inertia' in line and 'Min: 0.0, Max: 10.0' in line
    # An open bound rclpy cannot express is refused by the dataclass, range named.
    r = run_node('-p', 'motor.rotor_inertia:=0.0')
    assert r.returncode == 2 and '(0, 10] kg*m^2' in r.stderr


def set_gain_during_run(side_node, machine, results, after_step, name, value, stop):
    """Once /clock passes ``after_step``, set one parameter of /x_axis/drive through its
    set_parameters service (unless ``stop`` is set first: the run is over).  The run
    starts once the service is ready and /clock is heard."""
    with side_node('tuner') as (node, executor, clock_step):
        client = node.create_client(SetParameters, '/x_axis/drive/set_parameters')
        join_start_barrier(node, executor, lambda: client.service_is_ready()
                           and clock_step() >= 0, machine, stop)
        while clock_step() < after_step:
            if stop.is_set():
                return
            executor.spin_once(timeout_sec=0.05)
        request = SetParameters.Request(parameters=[Parameter(name=name, value=ParameterValue(
            type=ParameterType.PARAMETER_DOUBLE, double_value=value))])
        future = client.call_async(request)
        executor.spin_until_future_complete(future, timeout_sec=10)
        results['result'] = future.result().results[0]
        ro = SetParameters.Request(parameters=[Parameter(name='motor.rotor_inertia', value=(
            ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=0.004)))])
        future = client.call_async(ro)
        executor.spin_until_future_complete(future, timeout_sec=10)
        results['read_only'] = future.result().results[0]


def test_gain_change_mid_run_matches_pure_run_with_the_change_at_that_step(
        tmp_path, side_node, assert_bit_identical):
    machine = Machine.default().with_overrides(['run.duration=2.0'])
    gain = machine['drive.preamplifier'].gain * 0.7
    results = {}
    trace = run_beside(machine, str(tmp_path), set_gain_during_run, side_node, machine,
                       results, 300, 'preamplifier.gain', gain, join_timeout=60)
    assert 'result' in results, 'the run ended before the tuner could set the gain'
    assert results['result'].successful
    assert not results['read_only'].successful and 'read-only' in results['read_only'].reason
    log = (tmp_path / 'drive.log').read_text()
    step = int(re.search(r'preamplifier retuned before the update of step (\d+)', log).group(1))
    assert 300 <= step < machine.run.steps
    pure = simulate(machine, changes=[(step, 'drive.preamplifier.gain', gain)])
    assert_bit_identical(pure, trace)
    unchanged = simulate(machine)
    differs = np.flatnonzero(unchanged['drive.current'] != trace['drive.current'])
    assert differs[0] == step + 1   # the change shows from the next step on
