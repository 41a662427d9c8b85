# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The drive on a "second host": a network namespace joined to ours by a veth pair.

DDS runs over that link only.  In Jazzy's rmw_fastrtps, ``ROS_AUTOMATIC_DISCOVERY_RANGE``
LOCALHOST means no multicast, unicast discovery to 127.0.0.1 plus ``ROS_STATIC_PEERS``
(OFF would switch discovery off altogether, static peers included; SUBNET multicasts on
every interface).  So both sides keep LOCALHOST and name the other end of the veth pair as
their static peer; ``FASTDDS_BUILTIN_TRANSPORTS=UDPv4`` keeps shared memory out of it.
Traffic goes only to loopback, to our own addresses and across the pair.
"""

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from axis_drive_ros import runner
from axis_drive_ros.bag.reader import read_run
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate

NS = '/x_axis'


def ip(*args):
    return subprocess.run(['ip', *args], capture_output=True, text=True, timeout=10, check=True)


def free_subnet() -> int:
    """The base address d of a /30 10.231.7.d not on any of our interfaces."""
    used = ip('-4', '-o', 'addr').stdout
    for i in range(64):
        d = (os.getpid() + i) % 64 * 4
        if f'10.231.7.{d + 1}/' not in used and f'10.231.7.{d + 2}/' not in used:
            return d
    pytest.skip('no free /30 in 10.231.7.0/24')


@pytest.fixture
def second_host():
    """(namespace, our veth end, our address, its address); removed again afterwards."""
    if shutil.which('ip') is None:
        pytest.skip('ip (iproute2) not installed')
    pid = os.getpid()
    name, here, there = f'axis-h2-{pid}', f'axa{pid}', f'axb{pid}'
    try:
        try:
            d = free_subnet()
            ours, theirs = f'10.231.7.{d + 1}', f'10.231.7.{d + 2}'
            ip('netns', 'add', name)
            ip('link', 'add', here, 'type', 'veth', 'peer', 'name', there)
            ip('link', 'set', there, 'netns', name)
            ip('addr', 'add', f'{ours}/30', 'dev', here)
            ip('link', 'set', here, 'up')
            ip('-n', name, 'addr', 'add', f'{theirs}/30', 'dev', there)
            ip('-n', name, 'link', 'set', there, 'up')
            ip('-n', name, 'link', 'set', 'lo', 'up')
        except (OSError, subprocess.SubprocessError) as err:
            pytest.skip(f'ip netns unavailable: {str(getattr(err, "stderr", "") or err).strip()}')
        yield name, here, ours, theirs
    finally:   # deleting either end removes the pair; whatever was never made just fails
        for cmd in (['link', 'del', here], ['netns', 'del', name]):
            subprocess.run(['ip', *cmd], capture_output=True, timeout=10)


def netns_inode(path: str) -> int:
    return os.stat(path).st_ino


def wait_all(procs: dict, logs: dict, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        codes = {n: p.poll() for n, p in procs.items()}
        for n, code in codes.items():
            assert code in (None, 0), f'{n} exited {code}:\n{logs[n].read_text()[-2000:]}'
        if all(code == 0 for code in codes.values()):
            return
        time.sleep(0.1)
    pytest.fail(f'still running after {timeout} s: {[n for n, c in codes.items() if c is None]}')


def test_drive_on_a_second_host_gives_the_pure_bits(tmp_path, second_host, monkeypatch,
                                                    assert_bit_identical):
    name, here, ours, theirs = second_host
    machine = Machine.default().with_overrides(['run.duration=0.2'])
    bag = tmp_path / 'bag'
    params = runner.write_params(machine, str(tmp_path / 'params.yaml'),
                                 {'recorder': {'output': str(bag)}})
    monkeypatch.setenv('FASTDDS_BUILTIN_TRANSPORTS', 'UDPv4')
    env_here = {**os.environ, 'ROS_STATIC_PEERS': theirs}
    env_there = {**os.environ, 'ROS_STATIC_PEERS': ours}
    rx_packets = Path(f'/sys/class/net/{here}/statistics/rx_packets')
    rx_before = int(rx_packets.read_text())
    procs, logs = {}, {}
    try:
        for node in runner.NODES:
            cmd = [sys.executable, '-m', f'axis_drive_ros.nodes.{node}',
                   *runner.ros_args(params, NS)]
            if node == 'drive':
                cmd = ['ip', 'netns', 'exec', name, *cmd]
            logs[node] = tmp_path / f'{node}.log'
            with open(logs[node], 'w') as log:
                procs[node] = subprocess.Popen(
                    cmd, env=env_there if node == 'drive' else env_here, stdout=log,
                    stderr=subprocess.STDOUT, start_new_session=True)
        # The drive's process (ip netns exec execs python in place) is in that namespace.
        target, drive = netns_inode(f'/run/netns/{name}'), procs['drive'].pid
        deadline = time.monotonic() + 10
        while netns_inode(f'/proc/{drive}/ns/net') != target and time.monotonic() < deadline:
            time.sleep(0.01)
        assert netns_inode(f'/proc/{drive}/ns/net') == target != netns_inode('/proc/self/ns/net')
        wait_all(procs, logs, timeout=90)
    finally:
        runner.stop_processes(procs)   # SIGINT, then SIGKILL after a grace period
    # Every step's messages to and from the drive crossed the veth pair.
    assert int(rx_packets.read_text()) - rx_before > machine.run.steps
    run = read_run(str(bag))
    assert run.complete, run.problem
    assert_bit_identical(simulate(machine), run.trace)
