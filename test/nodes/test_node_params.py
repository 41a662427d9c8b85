# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A node parameter out of its declared range stops the run in one line naming the node and
the parameter, in every ROS mode, and leaves no output behind."""

import subprocess
import sys

import pytest

BAD = [('in-process', 'drive.peer_timeout=0.0', 'drive', 'peer_timeout'),
       ('in-process', 'recorder.chunk_steps=0', 'recorder', 'chunk_steps'),
       ('in-process', 'lockstep_clock.participant_timeout=0.0', 'lockstep_clock',
        'participant_timeout'),
       ('processes', 'drive.peer_timeout=0.0', 'drive', 'peer_timeout'),
       ('processes', 'lockstep_clock.participant_timeout=0.0', 'lockstep_clock',
        'participant_timeout')]
"""Every node's declared range refuses (the nodes' own code, the same in both modes).  In
processes mode the runner ranks a failure by who failed (``runner.failure_rank``): a node
of its own (the recorder's rank is the drive's) or the clock, so one case of each."""


@pytest.mark.parametrize('mode, assignment, node, name', BAD)
def test_bad_node_parameter(tmp_path, mode, assignment, node, name):
    out = tmp_path / 'run'
    p = subprocess.run([sys.executable, '-m', 'axis_drive_ros.cli', 'run', '--mode', mode,
                        '--duration', '0.01', '--ros-param', assignment, '--out', str(out)],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 1
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and 'Traceback' not in p.stderr, p.stderr
    assert f"node '{node}' failed" in lines[0] and name in lines[0]
    assert not out.exists() and list(tmp_path.iterdir()) == []   # no step, nothing kept
