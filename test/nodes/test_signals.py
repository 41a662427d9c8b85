"""Ctrl-C and SIGTERM of the runner stop every node it started and leave no output."""

import glob
import os
import signal
import subprocess
import sys
import time

import pytest


@pytest.mark.parametrize('sig, code', [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_runner_forwards_the_stop_and_exits_with_its_status(tmp_path, sig, code):
    out = tmp_path / 'run'
    p = subprocess.Popen([sys.executable, '-m', 'axis_drive_ros.cli', 'run', '--duration', '60',
                          '--out', str(out)], stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        # Interrupt once the node processes are up (their log files exist).
        while not glob.glob(str(tmp_path / 'run.partial-*' / 'lockstep_clock.log')):
            assert time.monotonic() < deadline and p.poll() is None
            time.sleep(0.05)
        time.sleep(1.0)
        p.send_signal(sig)
        _, err = p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    assert p.returncode == code
    assert len(err.strip().splitlines()) == 1 and 'Traceback' not in err
    assert not out.exists() and not os.listdir(tmp_path)
