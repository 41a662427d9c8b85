# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Ctrl-C, SIGTERM and SIGHUP of the runner stop every node it started and keep what was
recorded, the bag naming the signal; a node stopped by a signal exits 0 (the ROS 2 demos'
convention) with a line naming it, quietly even while it is still importing."""

import itertools
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from conftest import processes_in_domain, recorded_steps

from axis_drive_ros import runner
from axis_drive_ros.bag.reader import read_run


@pytest.mark.parametrize('sig, code', [(signal.SIGINT, 130), (signal.SIGTERM, 143),
                                       (signal.SIGHUP, 129)])
def test_runner_forwards_the_stop_and_exits_with_its_status(tmp_path, sig, code, isolated_dds):
    out = tmp_path / 'run'
    p = subprocess.Popen([sys.executable, '-m', 'axis_drive_ros.cli', 'run', '--duration', '60',
                          '--out', str(out)], stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        # Interrupt once the recorder has written a few hundred steps (its stats file).
        while recorded_steps(tmp_path) < 400:
            assert time.monotonic() < deadline and p.poll() is None
            time.sleep(0.05)
        nodes = [pid for pid in processes_in_domain(isolated_dds) if pid != p.pid]
        # Each node leads its own process group (a terminal's Ctrl-C reaches the runner
        # alone) but stays in the runner's session: under autogroup scheduling a session per
        # node would make each its own scheduling group.
        assert len(nodes) == 5
        assert all(os.getpgid(n) == n and os.getsid(n) == os.getsid(p.pid) for n in nodes)
        p.send_signal(sig)
        _, err = p.communicate(timeout=30)
    finally:
        if p.poll() is None:   # SIGINT first: the runner then ends its nodes
            p.send_signal(signal.SIGINT)
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
    assert p.returncode == code
    assert len(err.strip().splitlines()) == 1 and 'Traceback' not in err
    # The recorder closed a valid bag of the steps done; the run is marked incomplete.
    assert f'kept in {out}' in err
    assert sorted(os.listdir(tmp_path)) == ['run']
    assert not (out / 'metrics.json').exists()
    assert (out / 'INCOMPLETE').read_text() == f'run did not finish: interrupted by {sig.name}\n'
    bag = read_run(str(out))
    assert bag.steps > 0 and np.isfinite(bag.trace['drive.speed']).all()
    assert not bag.complete and f'interrupted by {sig.name}' in bag.problem
    # Each node got the runner's own signal, exited 0, and said so; the runner, which sent
    # it, still exits 128 + signal, the run marked INCOMPLETE.
    for name in runner.NODES:
        assert f'{name}: stopped by {sig.name}' in (out / f'{name}.log').read_text()


NODE_EXECUTABLES = ('controller', 'drive', 'load', 'lockstep_clock', 'recorder', 'replay')
STOPS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
EACH_ONCE = list(zip(NODE_EXECUTABLES, itertools.cycle(STOPS)))
"""Every node, and every signal more than once: the handlers are one tuple of signals
(entry.STOP_SIGNALS) for every node; each node under each signal in its spin is the
runner's test above (every node's log names the runner's signal)."""


def installed(name: str) -> str:
    """The console script ``ros2 run`` would execute (installed beside this python)."""
    path = os.path.join(os.path.dirname(sys.executable), name)
    assert os.access(path, os.X_OK), f'{path}: not installed (make venv)'
    return path


def node_args(name: str, tmp_path) -> list[str]:
    if name == 'replay':   # a bag it can open: nothing to replay until then
        return [str(tmp_path / 'none.mcap'), '--ros-args', '-r', '__ns:=/lonely']
    extra = ['-p', f'output:={tmp_path / "bag"}'] if name == 'recorder' else []
    return ['--ros-args', '-r', '__ns:=/lonely', *extra]


def wait_until_up(p, name: str, side_node) -> None:
    """Until node ``name`` (process ``p``, alone in /lonely) is in the ROS graph."""
    with side_node('watcher', clock=False) as (node, executor, _):
        deadline = time.monotonic() + 30
        while (name, '/lonely') not in node.get_node_names_and_namespaces():
            assert time.monotonic() < deadline and p.poll() is None
            executor.spin_once(timeout_sec=0.05)


@pytest.mark.parametrize('name, sig', EACH_ONCE, ids=lambda x: getattr(x, 'name', x))
def test_a_stop_while_the_node_is_importing_is_quiet(tmp_path, name, sig):
    # -X importtime reports each import as it completes, on stderr: the signal goes once
    # rclpy's first modules are in, while hundreds more are still to come.
    p = subprocess.Popen([installed(name), *node_args(name, tmp_path)],
                         env={**os.environ, 'PYTHONPROFILEIMPORTTIME': '1'},
                         stderr=subprocess.PIPE, text=True)
    try:
        lines = []
        while not any('rclpy' in ln for ln in lines):
            line = p.stderr.readline()
            assert line, ''.join(lines)
            lines.append(line)
        p.send_signal(sig)
        err = ''.join(lines) + p.stderr.read()
        assert p.wait(timeout=20) == 0, err
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    assert 'Traceback' not in err, err
    # It landed during the imports: the node's own module never finished importing.
    assert f'| axis_drive_ros.nodes.{name}\n' not in err
    assert not (tmp_path / 'bag').exists() and not (tmp_path / 'bag.partial').exists()


@pytest.mark.parametrize('name, sig', EACH_ONCE[:-1], ids=lambda x: getattr(x, 'name', x))
def test_a_running_node_stopped_by_a_signal_exits_0_and_says_so(tmp_path, side_node, name,
                                                               sig):
    # Alone, each node waits for peers that never come; stopped, it exits as the ROS 2
    # demos do (0: launch logs "finished cleanly") with a line naming the signal.
    p = subprocess.Popen([installed(name), *node_args(name, tmp_path)],
                         stderr=subprocess.PIPE, text=True)
    try:
        wait_until_up(p, name, side_node)
        p.send_signal(sig)   # in its spin (or still in its constructor: either must work)
        _, err = p.communicate(timeout=20)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    assert p.returncode == 0 and 'Traceback' not in err, err
    assert err.splitlines()[-1] == f'{name}: stopped by {sig.name}', err


@pytest.mark.parametrize('name', ['SIGINT', 'SIGTERM'])
def test_a_signal_during_construction(name, faulty_nodes):
    # The test hook sends the signal while the node publishes step 0, in its constructor.
    import faults
    p = subprocess.run([*faults.command('load'), '--ros-args',
                        '-r', '__ns:=/lonely', '-p', 'inject_signal_at_step:=0',
                        '-p', f'inject_signal:={name}'],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and 'Traceback' not in p.stderr, p.stderr
    assert f'load: stopped by {name}' in p.stderr


@pytest.mark.parametrize('name', ['drive', 'lockstep_clock'])
def test_a_second_sigint_while_the_node_stops_is_quiet(tmp_path, side_node, name):
    # Ctrl-C under ros2 launch: the terminal's SIGINT reaches every node, then launch sends
    # each one its own.  The second lands while the node tears down; raised there as a
    # KeyboardInterrupt it surfaced inside rclpy's C++ (terminate, abort: exit -6) or as a
    # traceback (exit 1).  Sent as soon as the node says it stopped, a few times over.
    for attempt in range(3):
        p = subprocess.Popen([installed(name), *node_args(name, tmp_path)],
                             stderr=subprocess.PIPE, text=True)
        try:
            wait_until_up(p, name, side_node)
            p.send_signal(signal.SIGINT)
            lines = []
            while not lines or lines[-1] != f'{name}: stopped by SIGINT\n':
                line = p.stderr.readline()
                assert line, ''.join(lines)
                lines.append(line)
            p.send_signal(signal.SIGINT)
            err = ''.join(lines) + p.communicate(timeout=20)[1]
        finally:
            if p.poll() is None:
                p.kill()
                p.wait()
        assert p.returncode == 0 and 'Traceback' not in err and 'terminate' not in err, err
