# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The cutting_force node's parameters as a ROS user sets them (issue 13, item 6): from a
parameters file and ``-p`` (which wins), declared with their descriptors, refused in one
line out of range; with the shipped file (profile none) the node has nothing to play.

The installed executables are run with docs/ros.md's arguments, and the values read back
over the nodes' parameter services, as ``ros2 param get`` / ``describe`` read them.
"""

import os
import subprocess
import sys

import pytest
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import DescribeParameters, GetParameters

from axis_drive_ros.model.machine import Machine

sys.path.insert(0, os.path.dirname(__file__))
from test_overrides import CONFIG, call, installed, stop  # noqa: E402

NS = '/cutting_params'


def start(name: str, params_file: str, *args: str) -> subprocess.Popen:
    return subprocess.Popen([installed(name), '--ros-args', '--params-file', params_file,
                             *args, '-r', f'__ns:={NS}'],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)


def test_the_file_and_p_set_the_cut_for_the_cutting_force_node_and_the_load(side_node,
                                                                            tmp_path):
    # The parameters file sets the profile (read, never ignored: the node plays it, the
    # load takes it in lockstep); -p after it wins for the force.
    cut = tmp_path / 'cut.yaml'
    cut.write_text(Machine.default().with_overrides([
        'cutting_force.cutting.profile=pulses', 'cutting_force.cutting.force=123.0',
        'cutting_force.cutting.tooth_frequency=60.0']).to_yaml())
    args = (str(cut), '-p', 'cutting.force:=350.0')
    procs = [start('cutting_force', *args), start('load', *args)]
    names = ['cutting.profile', 'cutting.force', 'cutting.tooth_frequency',
             'cutting.start_time']
    try:
        with side_node('cut_probe', clock=False) as (node, executor, _):
            for name in ('cutting_force', 'load'):
                reply = call(node, executor, GetParameters, f'{NS}/{name}/get_parameters',
                             GetParameters.Request(names=names))
                values = [v.string_value if v.type == ParameterType.PARAMETER_STRING
                          else v.double_value for v in reply.values]
                assert values == ['pulses', 350.0, 60.0, 0.2], name
            reply = call(node, executor, DescribeParameters,
                         f'{NS}/cutting_force/describe_parameters',
                         DescribeParameters.Request(names=['cutting.force']))
            (d,) = reply.descriptors
            assert d.read_only and '[-1e+06, 1e+06] N' in d.description, d.description
            (r,) = d.floating_point_range
            assert (r.from_value, r.to_value) == (-1e6, 1e6)
        assert all(p.poll() is None for p in procs)   # both waiting for the run
    finally:
        stop(procs)


@pytest.mark.parametrize('param, value, allowed', [
    ('cutting.force', '2.0e6', 'Max: 1000000.0'),
    ('cutting.profile', 'saw', 'one of none, step, pulses, csv'),
    ('cutting.tooth_frequency', '700.0', 'below 500 Hz')])
def test_a_bad_cut_parameter_is_one_line_naming_it(param, value, allowed):
    p = subprocess.run([installed('cutting_force'), '--ros-args', '--params-file', CONFIG,
                        '-p', 'cutting.profile:=pulses', '-p', f'{param}:={value}'],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and 'Traceback' not in p.stderr, p.stderr
    line, = p.stderr.strip().splitlines()
    assert line.startswith('cutting_force: error:') and param.split('.')[1] in line \
        and allowed in line, line


def test_without_a_profile_the_node_has_nothing_to_play():
    p = subprocess.run([installed('cutting_force'), '--ros-args', '--params-file', CONFIG,
                        '-r', f'__ns:={NS}'], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0
    assert p.stderr.strip().splitlines() == [
        'cutting_force: not in this run (cutting_force.cutting.profile is none): nothing to do']
