# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Liveness of the lockstep nodes: none outlives the runner that started it, and a node
that was not running for a while (SIGSTOP, a paused VM) blames nobody for it."""

import os
import signal
import subprocess
import sys
import time

from conftest import processes_in_domain, recorded_steps

NODE_MODULE = 'axis_drive_ros.nodes.'


def node_children(pid: int) -> dict[str, int]:
    """Node name -> pid of the node processes whose parent is ``pid``."""
    found = {}
    for entry in os.listdir('/proc'):
        try:
            with open(f'/proc/{entry}/stat', 'rb') as f:
                ppid = int(f.read().rsplit(b') ', 1)[1].split()[1])
            with open(f'/proc/{entry}/cmdline', 'rb') as f:
                argv = f.read().decode().split('\0')
        except (OSError, ValueError, IndexError):
            continue
        module = next((a for a in argv if a.startswith(NODE_MODULE)), None)
        if ppid == pid and module:
            found[module.removeprefix(NODE_MODULE)] = int(entry)
    return found


def alive(pid: int) -> bool:
    """Running: neither gone nor a zombie waiting for a reaper."""
    try:
        with open(f'/proc/{pid}/stat', 'rb') as f:
            return f.read().rsplit(b') ', 1)[1][:1] != b'Z'
    except OSError:
        return False


def start_run(out, duration: float) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, '-m', 'axis_drive_ros.cli', 'run', '--duration',
                             str(duration), '--out', str(out), '--quiet'],
                            stderr=subprocess.PIPE, text=True)


def wait_for_steps(tmp_path, p, steps: int, timeout: float = 90.0) -> None:
    deadline = time.monotonic() + timeout
    while recorded_steps(tmp_path) < steps:
        assert time.monotonic() < deadline and p.poll() is None, p.poll()
        time.sleep(0.05)


def end(p: subprocess.Popen) -> None:
    if p.poll() is None:
        p.send_signal(signal.SIGINT)   # the runner ends its nodes
        try:
            p.wait(timeout=30)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def test_no_node_outlives_a_sigkilled_runner(tmp_path, isolated_dds):
    p = start_run(tmp_path / 'run', 30)
    try:
        wait_for_steps(tmp_path, p, 300)
        nodes = node_children(p.pid)
        assert sorted(nodes) == ['controller', 'drive', 'load', 'lockstep_clock', 'recorder']
        p.kill()
        p.wait()
        killed = time.monotonic()
        while any(map(alive, nodes.values())) and time.monotonic() - killed < 2.0:
            time.sleep(0.02)
        left = {n: pid for n, pid in nodes.items() if alive(pid)}
    finally:
        for pid in processes_in_domain(isolated_dds):   # whatever the runner left behind
            os.kill(pid, signal.SIGKILL)
        end(p)
    assert not left, f'still running 2 s after the runner was killed: {left}'
    # The next run in the same domain is not disturbed by anything the first one left.
    again = subprocess.run([sys.executable, '-m', 'axis_drive_ros.cli', 'run', '--duration',
                            '0.3', '--out', str(tmp_path / 'again'), '--quiet'],
                           capture_output=True, text=True, timeout=120)
    assert again.returncode == 0, again.stderr


def test_a_clock_stopped_for_3_s_blames_nobody(tmp_path):
    p = start_run(tmp_path / 'run', 8)
    try:
        wait_for_steps(tmp_path, p, 400)
        clock = node_children(p.pid)['lockstep_clock']
        os.kill(clock, signal.SIGSTOP)
        time.sleep(3.0)
        os.kill(clock, signal.SIGCONT)
        _, err = p.communicate(timeout=120)
    finally:
        end(p)
    # The run completes; were it to fail, the clock is the one to name.
    assert p.returncode == 0, err
    assert (tmp_path / 'run' / 'bag').is_dir()
