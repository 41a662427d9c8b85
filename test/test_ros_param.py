# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""``axis-sim run --ros-param``: one way to set a parameter whatever the mode, recorded in the
run's config.yaml; an unknown name or a wrong type is one line, exit 2, nothing written."""

import subprocess
import sys

import pytest
import yaml

from axis_drive_ros.model.machine import Machine

# The --help example (an integer for a double), a machine parameter, a recorder setting.
ROS_PARAMS = ['lockstep_clock.participant_timeout=5', 'drive.motor.rotor_inertia=0.004',
              'recorder.chunk_steps=10']


def axis_sim(*args, timeout=180):
    return subprocess.run([sys.executable, '-m', 'axis_drive_ros.cli', *args],
                          capture_output=True, text=True, timeout=timeout)


def run(tmp_path, name, mode, *extra):
    out = tmp_path / name
    p = axis_sim('run', '--mode', mode, '--duration', '0.05', '--quiet', '--no-plots',
                 '--out', str(out), *extra)
    assert p.returncode == 0, p.stderr
    return out


def bag_bytes(out):
    return {f: (out / 'bag' / f).read_bytes() for f in ('bag_0.mcap', 'metadata.yaml')}


def test_ros_param_is_in_config_yaml_and_the_same_in_every_mode(tmp_path):
    flags = [a for p in ROS_PARAMS for a in ('--ros-param', p)]
    pure = run(tmp_path, 'pure', 'pure', *flags)
    procs = run(tmp_path, 'procs', 'processes', *flags)
    config = (pure / 'config.yaml').read_text()
    assert (procs / 'config.yaml').read_text() == config
    doc = yaml.safe_load(config)
    assert doc['/**/lockstep_clock'] == {'ros__parameters': {'participant_timeout': 5.0}}
    assert doc['/**/recorder'] == {'ros__parameters': {'chunk_steps': 10}}
    machine = Machine.load(str(pure / 'config.yaml'))
    assert machine['drive.motor'].rotor_inertia == 0.004
    # The machine parameter is exactly --set's, in every mode.
    with_set = run(tmp_path, 'set', 'pure', '--set', 'drive.motor.rotor_inertia=0.004',
                   '--ros-param', 'recorder.chunk_steps=10')
    assert bag_bytes(pure) == bag_bytes(procs) == bag_bytes(with_set)
    assert bag_bytes(pure) != bag_bytes(run(tmp_path, 'default', 'pure',
                                            '--ros-param', 'recorder.chunk_steps=10'))
    # The run's config.yaml is a valid --config, and gives the same run, node parameters
    # included (chunk_steps shows in the bag).
    again = run(tmp_path, 'again', 'pure', '--config', str(pure / 'config.yaml'))
    assert bag_bytes(again) == bag_bytes(pure)
    assert (again / 'config.yaml').read_text() == config


@pytest.mark.parametrize('mode', ['processes', 'pure'])
@pytest.mark.parametrize('assignment, words', [
    ('foo.bar=1', ['foo', 'unknown node']),
    ('drive.peer_timout=5', ['peer_timout', "did you mean 'peer_timeout'"]),
    ('lockstep_clock.participant_timeout=soon', ['participant_timeout', 'floating-point']),
    ('recorder.chunk_steps=2.5', ['chunk_steps', 'integer']),
    ('drive.slide.mass=400', ['slide.mass', "node 'load'"]),
    ('load.run.duration=1', ['--set run.duration=1'])])
def test_unknown_name_or_wrong_type_is_refused_before_anything_starts(tmp_path, mode,
                                                                      assignment, words):
    p = axis_sim('run', '--mode', mode, '--out', str(tmp_path / 'run'),
                 '--ros-param', assignment, timeout=60)
    line, = p.stderr.strip().splitlines()
    assert p.returncode == 2 and 'Traceback' not in p.stderr
    assert line.startswith(f'axis-sim: error: --ros-param {assignment}: ')
    assert all(w in line for w in words), line
    assert list(tmp_path.iterdir()) == []
