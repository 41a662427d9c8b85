# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""exit_guard ends a process with the given status even while a C call holds the GIL.

That is how Fast DDS 2.14 hangs when a participant is destroyed while a peer leaves: the
main thread spins inside rcl_node_fini holding the GIL, so no Python thread can run.
ctypes.PyDLL calls keep the GIL held, which stands in for it here.
"""

import signal
import subprocess
import sys
import time

import pytest

HOLD_GIL = 'import ctypes; ctypes.PyDLL(None).sleep(60)'


def run(code: str, timeout: float = 30.0) -> tuple[int, float]:
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                       timeout=timeout)
    assert not r.stderr, r.stderr
    return r.returncode, time.monotonic() - t0


@pytest.mark.parametrize('status', [0, 1, 130])
def test_guard_exits_with_its_status_while_the_gil_is_held(status):
    code, seconds = run('from axis_drive_ros.nodes.lockstep import exit_guard; '
                        f'exit_guard({status}, 0.3); {HOLD_GIL}')
    assert code == status
    assert seconds < 20   # the held call lasts 60 s


def test_a_normal_exit_comes_first():
    code, seconds = run('from axis_drive_ros.nodes.lockstep import exit_guard; '
                        'exit_guard(7, 5.0); raise SystemExit(3)')
    assert code == 3 and seconds < 5


STOPPED_THEN_STUCK = f'''
import time
from axis_drive_ros.nodes.lockstep import ros_session
with ros_session([]):
    try:
        print('ready', flush=True)
        while True:
            time.sleep(0.01)
    except KeyboardInterrupt:
        {HOLD_GIL}   # a teardown stuck with the GIL held
'''


@pytest.mark.parametrize('sig, status', [(signal.SIGINT, 0), (signal.SIGTERM, 0),
                                         (signal.SIGHUP, 0)])
def test_a_stop_signal_arms_the_guard(sig, status):
    p = subprocess.Popen([sys.executable, '-c', STOPPED_THEN_STUCK], stdout=subprocess.PIPE,
                         text=True)
    try:
        assert p.stdout.readline() == 'ready\n'
        t0 = time.monotonic()
        p.send_signal(sig)
        assert p.wait(timeout=20) == status
        assert time.monotonic() - t0 < 10   # the guard's second, not the 60 s call
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
