# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A ROS user's habit: ``-p NAME:=VALUE`` after the shipped ``--params-file`` wins, for a
physics parameter of every node; out of range it is refused naming the node and the range.

The installed executables are run with docs/ros.md's arguments (what ``ros2 run`` does), and
the values are read back over each node's ``get_parameters`` service, as ``ros2 param get``
reads them.
"""

import os
import signal
import subprocess
import sys
import time

import pytest
from rcl_interfaces.srv import GetParameters, ListParameters

NS = '/override_axis'
ALONE = {'lockstep_clock': '/override_clock'}
"""The clock in a namespace of its own: with the hosts it would run the axis to its end."""
CONFIG = os.path.abspath('config/axis.yaml')
# One physics parameter of each node, with a value other than the file's.
OVERRIDES = {'controller': ('position_controller.pot_setting', 7.5),
             'drive': ('motor.rotor_inertia', 0.004),
             'load': ('slide.mass', 450.0),
             'lockstep_clock': ('run.duration', 0.25)}
PROBE_NODES = ('controller', 'drive', 'load', 'lockstep_clock', 'recorder')


def installed(executable: str) -> str:
    path = os.path.join(os.path.dirname(sys.executable), executable)
    assert os.access(path, os.X_OK), f'{path}: not installed (make venv)'
    return path


def readme_args(name: str, *extra: str) -> list[str]:
    return ['--ros-args', '--params-file', CONFIG, '-r', f'__ns:={namespace(name)}', *extra]


def namespace(name: str) -> str:
    return ALONE.get(name, NS)


def start(name: str, *extra: str) -> subprocess.Popen:
    """The installed executable ``name`` with docs/ros.md's arguments and ``extra``."""
    return subprocess.Popen([installed(name), *readme_args(name, *extra)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)


def stop(procs) -> None:
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    for p in procs:
        try:
            p.wait(timeout=15)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def call(node, executor, srv_type, service: str, request, timeout: float = 30.0):
    client = node.create_client(srv_type, service)
    deadline = time.monotonic() + timeout
    while not client.service_is_ready():
        assert time.monotonic() < deadline, f'{service}: no service'
        executor.spin_once(timeout_sec=0.1)
    # A request sent once the client sees the service may still be lost: the server may
    # not have matched the client's reply reader yet (ROS 2 services, under load).  Ask
    # again, up to three times.
    for _ in range(3):
        future = client.call_async(request)
        executor.spin_until_future_complete(future, timeout_sec=timeout / 3)
        if future.done():
            return future.result()
    raise AssertionError(f'{service}: no answer')


def test_p_after_the_shipped_params_file_wins_for_every_node(side_node, tmp_path):
    procs = [start(name, '-p', f'{param}:={value!r}') for name, (param, value) in
             OVERRIDES.items()]
    try:
        with side_node('param_probe', clock=False) as (node, executor, _):
            for name, (param, value) in OVERRIDES.items():
                reply = call(node, executor, GetParameters,
                             f'{namespace(name)}/{name}/get_parameters',
                             GetParameters.Request(names=[param]))
                assert [v.double_value for v in reply.values] == [value], name
    finally:
        stop(procs)


def test_no_injection_parameter_in_the_installed_nodes(side_node, tmp_path):
    output = ['-p', f'output:={tmp_path / "bag"}']
    procs = [start(name, *(output if name == 'recorder' else [])) for name in PROBE_NODES]
    try:
        with side_node('param_probe', clock=False) as (node, executor, _):
            for name in PROBE_NODES:
                reply = call(node, executor, ListParameters,
                             f'{namespace(name)}/{name}/list_parameters',
                             ListParameters.Request())
                names = reply.result.names
                assert 'run.duration' in names, name   # the listing is the node's own
                assert not [n for n in names if 'inject' in n], (name, names)
    finally:
        stop(procs)


@pytest.mark.parametrize('name, param, value, allowed', [
    ('controller', 'position_controller.pot_setting', '-1.0', 'Min: 0.0, Max: 10000.0'),
    ('drive', 'motor.rotor_inertia', '20.0', 'Min: 0.0, Max: 10.0'),
    ('load', 'slide.mass', '0.0', '(0, 100000] kg'),
    ('lockstep_clock', 'run.duration', '-1.0', 'Min: 0.0, Max: 1000000.0')])
def test_out_of_range_p_is_refused_naming_the_node_and_the_range(name, param, value,
                                                                 allowed):
    p = subprocess.run([installed(name), *readme_args(name, '-p', f'{param}:={value}')],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and 'Traceback' not in p.stderr, p.stderr
    line, = p.stderr.strip().splitlines()
    assert line.startswith(f'{name}: error:') and param in line and allowed in line, line
