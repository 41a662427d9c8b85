# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Two runs at once in one ROS domain and namespace: each says what probably happened.

Two namespaces of one domain are no clash: test_isolation runs two such at once."""

import signal
import time

from test_liveness import end, start_run, wait_for_steps


def test_a_second_run_in_the_same_domain_and_namespace(tmp_path, isolated_dds):
    hint = (f'another run is publishing on /x_axis in ROS domain {isolated_dds}; '
            'give it another --namespace or ROS_DOMAIN_ID')
    first = start_run(tmp_path / 'run', 60)   # wait_for_steps watches 'run'
    second = None
    try:
        wait_for_steps(tmp_path, first, 300)
        second = start_run(tmp_path / 'second', 60)
        _, second_err = second.communicate(timeout=120)
        # The first run may go on undisturbed (the second one's messages so far repeat its
        # own exactly); if it fails, it says why.
        deadline = time.monotonic() + 10
        while first.poll() is None and time.monotonic() < deadline:
            time.sleep(0.1)
        first_failed = first.poll() is not None
        if not first_failed:
            first.send_signal(signal.SIGINT)
        _, first_err = first.communicate(timeout=60)
    finally:
        for p in (first, second):
            if p is not None:
                end(p)
    assert second.returncode == 1 and hint in second_err, second_err
    assert len(second_err.strip().splitlines()) == 1 and 'Traceback' not in second_err
    if first_failed:
        assert first.returncode == 1 and hint in first_err, first_err
    else:
        assert first.returncode == 130, first_err

