# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""``axis-sim replay BAG --as drive`` in the ROS modes: the recording a lockstep participant.

The stock nodes (or a user's, through the participant API) run against the drive's
recorded signals; the new bag, read with rosbags, holds the input bag's every signal bit
for bit (the load's reaction torques among them), as the pure mode's re-run does
(test/test_replay_as.py).
"""

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from axis_drive_ros.bag.reader import read_outputs
from axis_drive_ros.interface.topics import publisher_of
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.recorded import recorded_module
from axis_drive_ros.model.scheduler import LockstepScheduler
from axis_drive_ros.model.system import SPECS

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / 'examples' / 'p_controller.py'
sys.path.insert(0, str(ROOT / 'test' / 'data'))
from signals_of import signals  # noqa: E402


def axis_sim(*args, timeout=240):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        p for p in (str(ROOT), os.environ.get('PYTHONPATH')) if p))
    return subprocess.run([sys.executable, '-m', 'axis_drive_ros.cli', *args],
                          capture_output=True, text=True, timeout=timeout, env=env, cwd=ROOT)


DEFAULT = ROOT / 'config' / 'axis.yaml'
OTHER_DRIVE = 'drive.motor.viscous_friction=0.003'
"""The recorded drive's, not the default machine's: a re-run given the default machine's
file (``--config``) reproduces the bag only if its drive is the recording."""


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    run = tmp_path_factory.mktemp('recorded') / 'run'
    done = axis_sim('run', '--mode', 'pure', '--set', OTHER_DRIVE, '--out', str(run), '--quiet',
                    '--no-plots')
    assert done.returncode == 0, done.stderr
    return run


def assert_bits(expected: dict, bag: Path) -> None:
    """Every signal of ``bag`` is ``expected``'s (name -> (stamps, values)), bit for bit."""
    got = signals(bag)
    assert sorted(got) == sorted(expected)
    for key, (stamps, values) in expected.items():
        assert np.array_equal(got[key][0], stamps), key
        assert np.array_equal(got[key][1].view(np.uint64), values.view(np.uint64)), key


def test_the_nodes_re_run_against_the_drive_s_recording_reproduce_the_bag(recorded, tmp_path):
    # In-process; processes mode runs the same re-run (--config too) with another slideway
    # friction below, and a user's controller against the recorded drive after that.
    out = tmp_path / 'again'
    done = axis_sim('replay', str(recorded), '--as', 'drive', '--mode', 'in-process',
                    '--config', str(DEFAULT), '--out', str(out), '--quiet', '--no-plots')
    assert done.returncode == 0, done.stderr
    assert_bits(signals(recorded / 'bag'), out / 'bag')
    metrics = json.loads((out / 'metrics.json').read_text())
    assert metrics['replayed'] == {'module': 'drive', 'bag': str(recorded / 'bag')}


def test_with_another_slideway_friction_the_nodes_give_the_pure_re_run_s_bits(recorded,
                                                                             tmp_path):
    runs = {}
    for mode in ('processes', 'pure'):
        out = runs[mode] = tmp_path / mode
        done = axis_sim('replay', str(recorded), '--as', 'drive', '--mode', mode,
                        '--config', str(DEFAULT), '--set', 'load.slide.friction_coefficient=0.03',
                        '--out', str(out), '--quiet', '--no-plots')
        assert done.returncode == 0, done.stderr
    assert_bits(signals(runs['pure'] / 'bag'), runs['processes'] / 'bag')
    torque = '/x_axis/load/torques:torque_slideway_friction'
    assert not np.array_equal(signals(runs['pure'] / 'bag')[torque][1],
                              signals(recorded / 'bag')[torque][1])


def test_a_user_s_controller_runs_against_the_recorded_drive(recorded, tmp_path):
    out = tmp_path / 'p'
    done = axis_sim('replay', str(recorded), '--as', 'drive', '--mode', 'processes',
                    '--participant', f'controller={sys.executable} {EXAMPLE}',
                    '--out', str(out), '--quiet', '--no-plots')
    assert done.returncode == 0, done.stderr
    spec = importlib.util.spec_from_file_location('p_controller', EXAMPLE)
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    machine = Machine.default()
    _, chunks = read_outputs(str(recorded), 'drive')
    modules = [example.PController(machine), recorded_module(SPECS['drive'].module, chunks),
               machine.build('load')]
    pure = LockstepScheduler(modules, machine.run.exchange_period).run(machine.run.steps)
    dt_ns = round(machine.run.exchange_period * 1e9)
    expected = {}
    for topic, names in ((t, n) for m in SPECS.values() for t, n in m.topics.items()):
        for name in names:
            values = pure[f'{publisher_of(topic)}.{name}']
            expected[f'/x_axis/{topic}:{name}'] = (np.arange(len(values)) * dt_ns, values)
    assert_bits(expected, out / 'bag')
    recorded_command = signals(recorded / 'bag')['/x_axis/setpoint:command'][1]
    assert not np.array_equal(expected['/x_axis/setpoint:command'][1], recorded_command)


@pytest.mark.parametrize('args, line', [
    (['--as', 'motor'], 'motor: error: --as motor: not a module (one of controller, drive, load)'),
    (['--as', 'drive', '--ros-args', '-p', 'run.duration:=0.3'],
     'drive: error: {bag}: steps 0..600 of 0.001 s, the run steps 0..300 of 0.001 s'),
])
def test_the_replay_executable_refuses_a_bad_re_run_in_one_line(recorded, args, line):
    done = subprocess.run([sys.executable, '-m', 'axis_drive_ros.nodes.entry', 'replay',
                           str(recorded), *args], capture_output=True, text=True,
                          timeout=60, cwd=ROOT)
    assert done.returncode == 2
    assert done.stderr == line.format(bag=recorded) + '\n'


def test_one_axis_of_a_machine_bag_re_runs_in_its_namespace_in_processes_mode(tmp_path):
    # The replay process plays Y's recorded drive (--axis y_axis on its command line) in
    # /y_axis; Y's other nodes, with Y's machine (a lighter slide), give its bits again.
    run = tmp_path / 'machine'
    done = axis_sim('run', '--mode', 'pure', '--machine', str(ROOT / 'config' / 'xyz.yaml'),
                    '--duration', '0.2', '--out', str(run), '--quiet', '--no-plots')
    assert done.returncode == 0, done.stderr
    out = tmp_path / 'y'
    done = axis_sim('replay', str(run), '--as', 'drive', '--axis', 'y_axis',
                    '--mode', 'processes', '--out', str(out), '--quiet', '--no-plots')
    assert done.returncode == 0, done.stderr
    assert_bits({k: v for k, v in signals(run / 'bag').items() if k.startswith('/y_axis/')},
                out / 'bag')
