# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Replay: a bag published back on its topics, recorded again, gives the same messages."""

import subprocess
import sys

import pytest
from mcap.reader import make_reader

from axis_drive_ros.nodes.replay import locate_mcap


def messages(path):
    with open(locate_mcap(path), 'rb') as f:
        return sorted((c.topic, m.log_time, bytes(m.data))
                      for _, c, m in make_reader(f).iter_messages())


@pytest.fixture(scope='module')
def run(tmp_path_factory):
    """A pure run's output directory (only read by the tests)."""
    run = tmp_path_factory.mktemp('pure') / 'run'
    subprocess.run([sys.executable, '-m', 'axis_drive_ros.cli', 'run', '--mode', 'pure',
                    '--duration', '0.3', '--quiet', '--no-plots', '--out', str(run)], check=True,
                   timeout=120)
    return run


@pytest.mark.parametrize('rate', ['2', '0'])   # 0: as fast as possible, ahead of the reader
def test_replayed_bag_recorded_again_is_the_same(tmp_path, run, rate):
    again = tmp_path / 'again'
    recorder = subprocess.Popen(
        [sys.executable, '-m', 'axis_drive_ros.nodes.recorder', '--ros-args', '--params-file',
         str(run / 'config.yaml'), '-r', '__ns:=/x_axis', '-p', f'output:={again}'],
        stderr=subprocess.PIPE, text=True)
    try:
        replay = subprocess.run([sys.executable, '-m', 'axis_drive_ros.cli', 'replay', str(run),
                                 '--rate', rate, '--wait-subscribers', '30'],
                                capture_output=True, text=True, timeout=120)
        assert replay.returncode == 0, replay.stderr
        assert recorder.wait(timeout=60) == 0, recorder.stderr.read()
        assert 'incompatible QoS' not in recorder.stderr.read()   # replay's /clock is heard
    finally:
        if recorder.poll() is None:
            recorder.kill()
            recorder.wait()
    original = messages(run)
    # The machine's topics, not replayed, are made again by the recorder from the axes'.
    assert len(original) == 301 * 8 + 1
    assert messages(again) == original
