# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Ctrl-C, SIGTERM and SIGHUP of the runner stop every node it started and keep what was
recorded; a node stopped by a signal exits with 128 + its number."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from conftest import processes_in_domain, recorded_steps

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
    assert (out / 'INCOMPLETE').exists() and not (out / 'metrics.json').exists()
    bag = read_run(str(out))
    assert bag.steps > 0 and np.isfinite(bag.trace['drive.speed']).all()
    assert 'interrupted' in (bag.problem or '') or not bag.complete


@pytest.mark.parametrize('sig, code', [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_node_stopped_by_a_signal_exits_with_its_status(side_node, sig, code):
    # The drive alone: it publishes step 0 and waits for a clock that never comes.
    p = subprocess.Popen([sys.executable, '-m', 'axis_drive_ros.nodes.drive', '--ros-args',
                          '-r', '__ns:=/lonely'], stderr=subprocess.PIPE, text=True)
    try:
        with side_node('watcher') as (node, executor, _):
            deadline = time.monotonic() + 30
            while node.count_publishers('/lonely/velocity') == 0:
                assert time.monotonic() < deadline and p.poll() is None
                executor.spin_once(timeout_sec=0.05)
        p.send_signal(sig)   # in its spin (or still in its constructor: either must work)
        _, err = p.communicate(timeout=20)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    assert p.returncode == code and 'Traceback' not in err, err


@pytest.mark.parametrize('name, code', [('SIGINT', 130), ('SIGTERM', 143)])
def test_a_signal_during_construction(name, code, faulty_nodes):
    # The test hook sends the signal while the node publishes step 0, in its constructor.
    import faults
    p = subprocess.run([*faults.command('load'), '--ros-args',
                        '-r', '__ns:=/lonely', '-p', 'inject_signal_at_step:=0',
                        '-p', f'inject_signal:={name}'],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == code and 'Traceback' not in p.stderr, p.stderr
