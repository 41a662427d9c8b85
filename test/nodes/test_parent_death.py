# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A node ends with the process that started it, even stuck in a C call while it starts.

Seen in a loaded test session: nodes stuck for ever inside rclpy's node creation (Fast DDS
spinning on a shared-memory port whose creator had been killed half-way) outlived their
SIGKILLed runner: the kernel's SIGTERM reached them, but Python runs a handler only once the
C call returns.  So the parent's death is SIGKILL while a node starts and SIGTERM once it
serves (its handlers then stop it cleanly: the recorder closes its bag).
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from axis_drive_ros import cli

CHILD = '''
import ctypes, os, signal, sys, time
signal.signal(signal.SIGTERM, lambda *_: os._exit(0))   # a node's stop handler
from axis_drive_ros.nodes import end_with_parent, stop_with_parent
end_with_parent('child')
if sys.argv[1] == 'serving':
    def stopped(*_):
        with open(sys.argv[2], 'w') as f:
            f.write('SIGTERM')
        os._exit(0)
    signal.signal(signal.SIGTERM, stopped)
    stop_with_parent()
    print('ready', flush=True)
    time.sleep(60)
else:   # a C call no signal ends, as Fast DDS's spin: join a thread that never ends
    libc = ctypes.CDLL(None)
    thread = ctypes.c_ulong()
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM})   # the thread's, inherited
    assert libc.pthread_create(ctypes.byref(thread), None, libc.pause, None) == 0
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGTERM})
    print('ready', flush=True)
    libc.pthread_join(thread, None)
'''
PARENT = '''
import subprocess, sys, time
child = subprocess.Popen([sys.executable, '-c', sys.argv[1], *sys.argv[2:]],
                         stdout=subprocess.PIPE, text=True)
print(child.pid, flush=True)
print(child.stdout.readline().strip(), flush=True)
time.sleep(120)
'''


def ended(pid: int) -> bool:
    """Gone, or a zombie left to whoever reaps orphans here."""
    try:
        with open(f'/proc/{pid}/stat') as stat:
            return stat.read().rpartition(')')[2].split()[0] in ('Z', 'X')
    except FileNotFoundError:
        return True


def outlives(parent: subprocess.Popen, child: int) -> bool:
    """Kill ``parent``: whether its ``child`` is still there 2 s later."""
    parent.kill()
    parent.wait(timeout=10)
    deadline = time.monotonic() + 2.0
    while not ended(child) and time.monotonic() < deadline:
        time.sleep(0.02)
    return not ended(child)


def end_both(parent: subprocess.Popen, child: int | None) -> None:
    parent.kill()
    parent.wait(timeout=10)
    if child is not None and not ended(child):
        os.kill(child, signal.SIGKILL)


@pytest.mark.skipif(not sys.platform.startswith('linux'), reason='prctl(PR_SET_PDEATHSIG)')
@pytest.mark.parametrize('phase', ['starting', 'serving'])
def test_a_node_ends_within_2_s_of_its_parents_sigkill(tmp_path, phase):
    flag = tmp_path / 'stopped'
    parent = subprocess.Popen([sys.executable, '-c', PARENT, CHILD, phase, str(flag)],
                              stdout=subprocess.PIPE, text=True)
    child = None
    try:
        child = int(parent.stdout.readline())
        assert parent.stdout.readline().strip() == 'ready'
        assert not outlives(parent, child), f'{phase}: pid {child} outlived its parent by 2 s'
        # Serving, it was stopped by SIGTERM (its handler ran), not killed.
        assert flag.exists() == (phase == 'serving')
    finally:
        end_both(parent, child)


REPLAY_PARENT = '''
import subprocess, sys, time
log = open(sys.argv[1], 'w')
child = subprocess.Popen([sys.executable, '-m', 'axis_drive_ros.nodes.entry', 'replay',
                          *sys.argv[2:]], stdout=log, stderr=subprocess.STDOUT)
print(child.pid, flush=True)
time.sleep(120)
'''


@pytest.mark.skipif(not sys.platform.startswith('linux'), reason='prctl(PR_SET_PDEATHSIG)')
def test_the_replay_node_playing_is_stopped_by_sigterm_when_its_parent_dies(tmp_path):
    # Not killed: a node that serves stops as on any stop signal (and says so).
    root = Path(__file__).resolve().parents[2]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        p for p in (str(root), os.environ.get('PYTHONPATH')) if p))
    run = tmp_path / 'run'
    assert cli.main(['run', '--mode', 'pure', '--duration', '0.2', '--out', str(run),
                     '--quiet', '--no-plots']) == 0
    log = tmp_path / 'replay.log'
    # Waiting for subscribers that never come, then playing at 1 % of real time: the
    # warning that it replays anyway comes once it serves.
    parent = subprocess.Popen([sys.executable, '-c', REPLAY_PARENT, str(log), str(run),
                               '--rate', '0.01', '--wait-subscribers', '0.5'],
                              stdout=subprocess.PIPE, text=True, env=env, cwd=root)
    child = None
    try:
        child = int(parent.stdout.readline())
        deadline = time.monotonic() + 60
        while 'replaying anyway' not in log.read_text() and time.monotonic() < deadline:
            assert not ended(child), log.read_text()
            time.sleep(0.1)
        assert 'replaying anyway' in log.read_text()
        assert not outlives(parent, child), f'pid {child} outlived its parent by 2 s'
        assert log.read_text().splitlines()[-1] == 'replay: stopped by SIGTERM'
    finally:
        end_both(parent, child)
