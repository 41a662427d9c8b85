# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Liveness of the lockstep nodes: none outlives the runner that started it, and a node
that was not running for a while (SIGSTOP, a paused VM) blames nobody for it."""

import os
import signal
import subprocess
import sys
import time

import pytest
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
        i = next((i for i, a in enumerate(argv) if a.startswith(NODE_MODULE)), None)
        if ppid == pid and i is not None:   # '-m axis_drive_ros.nodes.entry NAME' or NAME's
            module = argv[i].removeprefix(NODE_MODULE)
            found[argv[i + 1] if module == 'entry' else module] = int(entry)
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
                             str(duration), '--out', str(out), '--quiet', '--no-plots'],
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


@pytest.mark.wall_clock   # every node gone within 2 s of the runner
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
                            '0.3', '--out', str(tmp_path / 'again'), '--quiet', '--no-plots'],
                           capture_output=True, text=True, timeout=120)
    assert again.returncode == 0, again.stderr


def test_a_clock_stopped_for_5_s_blames_nobody(tmp_path):
    # 5 s: past participant_timeout (2 s: a clock without the late-tick rule blames a
    # host) and past Fast DDS's 3 s heartbeat (a message missed while stopped is resent
    # only then: without RESUME_GRACE 'drive' was named; 3 s stops passed).  Lockstep, the
    # run stalls until that resend, so 2 s of run left after the resume is enough to see it.
    p = start_run(tmp_path / 'run', 2.4)
    try:
        wait_for_steps(tmp_path, p, 400)
        clock = node_children(p.pid)['lockstep_clock']
        os.kill(clock, signal.SIGSTOP)
        time.sleep(5.0)
        os.kill(clock, signal.SIGCONT)
        _, err = p.communicate(timeout=120)
    finally:
        end(p)
    # The run completes; were it to fail, the clock is the one to name.
    assert p.returncode == 0, err
    assert (tmp_path / 'run' / 'bag').is_dir()


class FakeTime:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


def test_a_late_watchdog_tick_restarts_the_allowance(monkeypatch):
    from axis_drive_ros.nodes import lockstep
    clock = FakeTime()
    monkeypatch.setattr(lockstep.time, 'monotonic', clock)
    watch = lockstep.ProgressWatch(0.25)   # ticks of 0.25 s: exact in binary
    for _ in range(6):    # 1.5 s of timely ticks without progress: within 2 s
        clock.now += 0.25
        assert not watch.expired(2.0)
    clock.now += 5.0      # the process did not run for 5 s (SIGSTOP)
    assert not watch.expired(2.0)
    for _ in range(8 + int(lockstep.RESUME_GRACE / 0.25)):   # it starts again from there
        clock.now += 0.25
        assert not watch.expired(2.0)
    clock.now += 0.25
    assert not watch.expired(2.0)   # 2.25 s passed: suspected, not yet confirmed
    clock.now += 0.25
    assert watch.expired(2.0)       # still nothing on the next tick: confirmed


def test_steps_done_from_the_queue_after_a_resume_keep_the_grace(monkeypatch):
    from axis_drive_ros.nodes import lockstep
    clock = FakeTime()
    monkeypatch.setattr(lockstep.time, 'monotonic', clock)
    watch = lockstep.ProgressWatch(0.25)
    clock.now += 5.0
    assert not watch.expired(2.0)   # late: resumed
    watch.progress()                # the steps that were queued complete at once
    for _ in range(int((2.0 + lockstep.RESUME_GRACE) / 0.25)):
        clock.now += 0.25
        assert not watch.expired(2.0)
    clock.now += 0.25
    assert not watch.expired(2.0)
    clock.now += 0.25
    assert watch.expired(2.0)


def test_progress_between_suspicion_and_confirmation_clears_it(monkeypatch):
    from axis_drive_ros.nodes import lockstep
    clock = FakeTime()
    monkeypatch.setattr(lockstep.time, 'monotonic', clock)
    watch = lockstep.ProgressWatch(0.5)
    for _ in range(5):
        clock.now += 0.5
        watch.expired(2.0)
    assert watch.suspect               # 2.5 s without progress, on timely ticks
    watch.progress()                   # what had arrived is processed
    clock.now += 0.5
    assert not watch.expired(2.0) and not watch.suspect


def test_a_recorder_that_joins_a_run_late_says_so_and_ends(tmp_path, side_node):
    from axis_drive_ros import runner
    from axis_drive_ros.bag.reader import read_run
    from axis_drive_ros.model.machine import Machine
    machine = Machine.default().with_overrides(['run.duration=60'])
    params = runner.write_params(machine, str(tmp_path / 'params.yaml'),
                                 {'lockstep_clock': {'observers': ['']}})   # no recorder
    args = runner.ros_args(params, '/x_axis')
    procs = [subprocess.Popen([sys.executable, '-m', f'axis_drive_ros.nodes.{name}', *args],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
             for name in ('controller', 'drive', 'load', 'lockstep_clock')]
    try:
        with side_node('watcher') as (_, executor, clock_step):
            deadline = time.monotonic() + 90
            while clock_step() < 200:   # [ms]: well past the publishers' history
                assert time.monotonic() < deadline and all(p.poll() is None for p in procs), \
                    [p.poll() for p in procs]
                executor.spin_once(timeout_sec=0.05)
        late = subprocess.run([sys.executable, '-m', 'axis_drive_ros.nodes.recorder', *args,
                               '-p', f'output:={tmp_path / "bag"}'],
                              capture_output=True, text=True, timeout=60)
    finally:
        for p in procs:
            p.kill()
            p.wait()
    assert late.returncode == 1, late.stderr
    error = late.stderr.strip().splitlines()[-1]
    assert error.startswith('recorder: error: step 0 of ') and 'is lost' in error, error
    assert "lockstep_clock's observers" in error
    assert not read_run(str(tmp_path)).complete
