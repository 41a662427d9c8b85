# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The five nodes started by hand as docs/ros.md's "The nodes by hand" section shows
(read from docs/ros.md at test time), in any order, record the bag ``axis-sim run`` does;
with a cut, the six of "A cut" too.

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


def documented_commands(heading: str = 'The nodes by hand') -> dict[str, list[str]]:
    """Executable -> its arguments, for every ``ros2 run axis_drive_ros`` line of
    docs/ros.md's section ``heading``."""
    section = ROS_DOC.read_text(encoding='utf-8').split(f'\n## {heading}\n')[1]
    section = section.split('\n## ')[0]
    commands = {}
    for line in section.splitlines():
        argv = shlex.split(line, comments=True) if line.startswith('ros2 run ') else []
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


@pytest.fixture(scope='module')
def runners_bag(tmp_path_factory):
    """The messages of ``axis-sim run``'s bag: the pure mode's, byte for byte the ROS
    modes' (test_recorder), without a ROS run."""
    out = tmp_path_factory.mktemp('pure') / 'run'
    subprocess.run([sys.executable, '-m', 'axis_drive_ros.cli', 'run', '--mode', 'pure',
                    '--out', str(out), '--quiet', '--no-plots'], check=True, timeout=180)
    return messages(out / 'bag')


def test_the_ros_doc_starts_every_node_by_hand():
    commands = documented_commands()
    assert sorted(commands) == NODES
    assert bag_output(commands['recorder'])


def start_by_hand(ws: Path, order, commands, extra=()) -> dict:
    """Each node of ``order`` with its documented arguments and ``extra``, a few seconds
    apart; waits for all to exit 0 (kills what is left on the way out)."""
    bin_dir = Path(sys.executable).parent
    stagger = random.Random(' '.join(order))
    procs = {}
    try:
        for name in order:
            if procs:
                time.sleep(stagger.uniform(1.0, 3.0))
            procs[name] = subprocess.Popen([str(bin_dir / name), *commands[name], *extra],
                                           cwd=ws, stdout=subprocess.DEVNULL,
                                           stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 120
        for name, p in procs.items():
            _, err = p.communicate(timeout=max(1.0, deadline - time.monotonic()))
            assert p.returncode == 0, f'{name}: {err}'
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
                p.wait()
    return procs


@pytest.mark.parametrize('order', [
    ['recorder', 'lockstep_clock', 'controller', 'drive', 'load'],
    ['load', 'lockstep_clock', 'drive', 'controller', 'recorder']])
def test_nodes_started_by_hand_record_the_runners_bag(tmp_path, order, runners_bag):
    ws = workspace(tmp_path / 'ws')
    commands = documented_commands()
    start_by_hand(ws, order, commands)
    assert messages(ws / bag_output(commands['recorder'])) == runners_bag


def test_a_cut_by_hand_is_played_as_axis_sim_plays_it(tmp_path):
    # docs/ros.md's "A cut": the cutting_force line beside the five, a profile given with
    # -p on every line (read by the node, the load and the clock: never ignored); the bag
    # is axis-sim's with the same profile, message for message.
    profile = {'profile': 'step', 'force': 250.0, 'start_time': 0.1}
    commands = {**documented_commands(), **documented_commands('A cut')}
    assert sorted(commands) == sorted(NODES + ['cutting_force'])
    ws = workspace(tmp_path / 'ws')
    extra = [a for name, value in profile.items() for a in ('-p', f'cutting.{name}:={value}')]
    start_by_hand(ws, ['recorder', 'cutting_force', 'lockstep_clock', 'controller', 'drive',
                       'load'], commands, extra)
    out = tmp_path / 'run'
    subprocess.run([sys.executable, '-m', 'axis_drive_ros.cli', 'run', '--mode', 'pure',
                    '--out', str(out), '--quiet', '--no-plots',
                    *[a for name, value in profile.items()
                      for a in ('--set', f'cutting_force.cutting.{name}={value}')]],
                   check=True, timeout=180)
    # (a by-hand run that ignored the profile would record no cut: another bag)
    assert messages(ws / bag_output(commands['recorder'])) == messages(out / 'bag')
