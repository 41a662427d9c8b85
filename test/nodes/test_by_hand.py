# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The five nodes started by hand as docs/ros.md's "The nodes by hand" section shows
(read from docs/ros.md at test time), in any order, record the bag ``axis-sim run`` does.

``ros2 run`` only executes the installed console script with its arguments, so the
installed executables are run directly, from a directory laid out as a colcon workspace
(docs/ros.md's ``install/...`` path leads to the installed package's share directory).
"""

import random
import shlex
import subprocess
import sys
import time
from pathlib import Path

import pytest
from rosbags.rosbag2 import Reader

ROS_DOC = Path(__file__).resolve().parents[2] / 'docs' / 'ros.md'
WORKSPACE_SHARE = Path('install/axis_drive_ros/share/axis_drive_ros')
NODES = ['controller', 'drive', 'load', 'lockstep_clock', 'recorder']


def documented_commands() -> dict[str, list[str]]:
    """Executable -> its arguments, for every ``ros2 run axis_drive_ros`` line of
    docs/ros.md's "The nodes by hand" section."""
    section = ROS_DOC.read_text(encoding='utf-8').split('\n## The nodes by hand\n')[1]
    section = section.split('\n## ')[0]
    commands = {}
    for line in section.splitlines():
        argv = shlex.split(line, comments=True)
        if argv[:3] == ['ros2', 'run', 'axis_drive_ros']:
            commands[argv[3]] = argv[4:]
    return commands


def bag_output(args: list[str]) -> str:
    """The recorder's ``output`` parameter among ``args`` (``-p output:=DIR``)."""
    return next(a.partition(':=')[2] for a in args if a.startswith('output:='))


def workspace(root: Path) -> Path:
    """A directory where docs/ros.md's ``install/...`` path leads to the installed package."""
    share = Path(sys.prefix) / 'share' / 'axis_drive_ros'
    assert (share / 'config' / 'axis.yaml').is_file(), 'package not installed: make venv'
    (root / WORKSPACE_SHARE).parent.mkdir(parents=True)
    (root / WORKSPACE_SHARE).symlink_to(share)
    return root


def messages(bag: Path) -> list[tuple[str, int, bytes]]:
    with Reader(bag) as reader:
        return [(c.topic, t, bytes(raw)) for c, t, raw in reader.messages()]


_reference: list = []


@pytest.fixture
def processes_run(tmp_path_factory):
    """The messages of ``axis-sim run --mode processes`` (once, in a test's own domain)."""
    if not _reference:
        out = tmp_path_factory.mktemp('processes') / 'run'
        subprocess.run([sys.executable, '-m', 'axis_drive_ros.cli', 'run', '--mode',
                        'processes', '--out', str(out), '--quiet'], check=True, timeout=180)
        _reference.append(messages(out / 'bag'))
    return _reference[0]


def test_the_ros_doc_starts_every_node_by_hand():
    commands = documented_commands()
    assert sorted(commands) == NODES
    assert bag_output(commands['recorder'])


@pytest.mark.parametrize('order', [
    ['recorder', 'lockstep_clock', 'controller', 'drive', 'load'],
    ['load', 'lockstep_clock', 'drive', 'controller', 'recorder']])
def test_nodes_started_by_hand_record_the_runners_bag(tmp_path, order, processes_run):
    ws = workspace(tmp_path / 'ws')
    commands = documented_commands()
    bin_dir = Path(sys.executable).parent
    stagger = random.Random(' '.join(order))
    procs = {}
    try:
        for name in order:
            if procs:
                time.sleep(stagger.uniform(1.0, 3.0))
            procs[name] = subprocess.Popen([str(bin_dir / name), *commands[name]], cwd=ws,
                                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                           text=True)
        deadline = time.monotonic() + 120
        for name, p in procs.items():
            _, err = p.communicate(timeout=max(1.0, deadline - time.monotonic()))
            assert p.returncode == 0, f'{name}: {err}'
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
                p.wait()
    assert messages(ws / bag_output(commands['recorder'])) == processes_run
