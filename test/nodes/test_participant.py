# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The public participant API: a user's node in place of the stock controller.

examples/p_controller.py, written against ``nodes/participant.py`` only, runs in processes
mode with the stock drive, load, clock and recorder (``axis-sim run --participant``); its
bag, read with rosbags, equals the pure scheduler running the same law, bit for bit.
"""

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from axis_drive_ros.interface.topics import publisher_of
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import LockstepScheduler, simulate

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / 'examples' / 'p_controller.py'
sys.path.insert(0, str(ROOT / 'test' / 'data'))
from signals_of import signals  # noqa: E402


def example():
    spec = importlib.util.spec_from_file_location('p_controller', EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def axis_sim(*args, timeout=180):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        p for p in (str(ROOT), os.environ.get('PYTHONPATH')) if p))
    # Without response.png: no test here looks at it (a second of a run's CPU).
    return subprocess.run([sys.executable, '-m', 'axis_drive_ros.cli', 'run', '--no-plots',
                           *args],
                          capture_output=True, text=True, timeout=timeout, env=env, cwd=ROOT)


def pure_with(law, machine):
    """The pure scheduler's run with ``law`` in place of the stock controller."""
    _, drive, load = machine.build_modules()
    return LockstepScheduler([law, drive, load], machine.run.exchange_period).run(
        machine.run.steps)


def test_the_example_controller_in_processes_mode_equals_the_pure_scheduler(tmp_path):
    out = tmp_path / 'p'
    done = axis_sim('--participant', f'controller={sys.executable} {EXAMPLE}',
                    '--out', str(out), '--quiet')
    assert done.returncode == 0, done.stderr
    machine = Machine.default()
    law = example().PController(machine)
    pure = pure_with(law, machine)
    steps = machine.run.steps
    dt_ns = round(machine.run.exchange_period * 1e9)
    recorded = signals(out / 'bag')
    assert len(recorded) == sum(len(m) for m in pure.outputs.values())
    for key, (stamps, values) in recorded.items():
        topic, signal = key.split(':')
        expected = pure[f'{publisher_of(topic.removeprefix("/x_axis/"))}.{signal}']
        assert np.array_equal(stamps, np.arange(steps + 1) * dt_ns), key
        assert np.array_equal(values.view(np.uint64), expected.view(np.uint64)), key
    # The stock controller did not run: its command is not the example's.
    stock = simulate(machine)['controller.command']
    assert not np.array_equal(recorded['/x_axis/setpoint:command'][1], stock)
    metrics = json.loads((out / 'metrics.json').read_text())
    assert metrics['participants'] == {'controller': f'{sys.executable} {EXAMPLE}'}


def test_a_participant_that_fails_fails_the_run_naming_it(tmp_path):
    done = axis_sim('--participant', f'controller={sys.executable} -c "raise SystemExit(3)"',
                    '--out', str(tmp_path / 'run'), '--quiet')
    assert done.returncode == 1
    assert done.stderr.startswith("axis-sim: error: node 'controller' failed (exit status 3)")
    # The isolated_dds fixture then checks that every process of the run has ended.


@pytest.mark.parametrize('args, problem', [
    (['--mode', 'pure', '--participant', 'controller=true'],
     "--participant controller=true: needs --mode processes (the participant is a process "
     "of its own), not --mode pure"),
    (['--participant', 'recorder=true'],
     '--participant recorder=true: recorder is not a lockstep participant'),
    (['--participant', 'controller'],
     '--participant controller: expected NAME=COMMAND, NAME a node name (letters, digits, _)'),
    (['--participant', 'controller=no-such-program-here --fast'],
     "--participant controller=no-such-program-here --fast: no program "
     "'no-such-program-here'"),
    (['--participant', 'controller=true', '--participant', 'controller=true'],
     '--participant controller=true: controller is given twice'),
])
def test_a_bad_participant_option_is_one_line_and_nothing_is_written(tmp_path, args, problem):
    done = axis_sim(*args, '--out', str(tmp_path / 'run'), timeout=60)
    assert (done.returncode, done.stderr) == (2, f'axis-sim: error: {problem}\n')
    assert list(tmp_path.iterdir()) == []


def test_a_declaration_that_does_not_fit_the_topic_table_is_refused():
    from axis_drive_ros.interface.topics import signal_of
    from axis_drive_ros.nodes.participant import output_plan
    with pytest.raises(ValueError, match="'velocity/speeed': no signal 'speeed' on velocity"):
        signal_of('velocity/speeed')
    with pytest.raises(ValueError, match="'speed/speed': 'speed' is not an axis topic"):
        signal_of('speed/speed')
    with pytest.raises(ValueError, match='demand: published whole; missing demand_velocity'):
        output_plan('controller', ['setpoint/command', 'demand/demand_position'])
    with pytest.raises(ValueError, match="participant 'controller' must publish demand"):
        output_plan('controller', ['setpoint/command'])
    with pytest.raises(ValueError, match="'setpoint/command': declared twice"):
        output_plan('watcher', ['setpoint/command', 'setpoint/command'])
    # A module host's last topic goes out last, whatever the order declared.
    plan = output_plan('controller', example().OUTPUTS[1:] + example().OUTPUTS[:1])
    assert [codec.topic for codec, _ in plan] == ['setpoint', 'demand']


def test_participants_of_new_names_are_waited_for_at_every_step(tmp_path):
    # test/data/watcher.py publishes no topic: the clock hears it on lockstep/done.  One
    # watcher reads the drive's speed; the other, without inputs, steps on the clock's
    # grants alone.  Both in one run (each was a run of its own: the same checks).
    out = tmp_path / 'w'
    watcher = ROOT / 'test' / 'data' / 'watcher.py'
    watched = {'watch': ['velocity/speed'], 'idle': []}
    seen = {name: tmp_path / f'{name}.npz' for name in watched}
    participants = [a for name, inputs in watched.items() for a in (
        '--participant', f'{name}={sys.executable} {watcher} {name} {seen[name]} '
        + ' '.join(inputs))]
    done = axis_sim(*participants, '--out', str(out), '--quiet')
    assert done.returncode == 0, done.stderr
    assert 'participants: [controller, drive, load, watch, idle]' in (
        out / 'params.yaml').read_text()
    machine = Machine.default()
    pure = simulate(machine)
    for name, inputs in watched.items():
        steps, values = np.load(seen[name])['k'], np.load(seen[name])['u']
        assert np.array_equal(steps, np.arange(machine.run.steps)), name  # every step, in order
        if inputs:   # the speed of each step it computed, bit for bit
            assert np.array_equal(values[:, 0].view(np.uint64),
                                  pure['drive.speed'][:-1].view(np.uint64))
    recorded = signals(out / 'bag')
    for key, (_, values) in recorded.items():
        topic, signal = key.split(':')
        expected = pure[f'{publisher_of(topic.removeprefix("/x_axis/"))}.{signal}']
        assert np.array_equal(values.view(np.uint64), expected.view(np.uint64)), key


def test_a_participant_stuck_at_the_start_is_named_by_the_clock(tmp_path):
    # The clock allows the start (steps 1 and 2) its startup_timeout (here 15 s); the hosts
    # and the recorder wait peer_timeout (8 s) + 30 s then, not giving up first blaming the
    # clock (they waited 8 s).
    watcher = ROOT / 'test' / 'data' / 'watcher.py'
    done = axis_sim('--participant', f'watch={sys.executable} {watcher} watch '
                    f'{tmp_path / "seen.npz"} --stall', '--out', str(tmp_path / 'run'),
                    '--ros-param', 'lockstep_clock.startup_timeout=15', '--quiet')
    assert done.returncode == 1
    assert done.stderr.startswith(
        "axis-sim: error: node 'lockstep_clock' failed (exit status 1): "), done.stderr
    assert "participant 'watch' did not complete step 1 within 15 s" in done.stderr


def test_a_law_with_the_wrong_number_of_outputs_is_one_line_exit_2(tmp_path):
    # The controller's law gives 7 values; declared as the drive's outputs they do not fit.
    script = tmp_path / 'wrong.py'
    script.write_text(
        'import sys\n'
        'from axis_drive_ros.model.machine import Machine\n'
        'from axis_drive_ros.nodes.participant import Participant, main\n'
        'from axis_drive_ros.interface.topics import codecs\n'
        'law = Machine.default().build_controller()\n'
        "outputs = [f'velocity/{s}' for s in codecs('drive')[0].signals]\n"
        "sys.exit(main('drive', lambda node: Participant(node, law, [], outputs)))\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    done = subprocess.run([sys.executable, str(script), '--ros-args', '-r', '__ns:=/wrong'],
                          capture_output=True, text=True, timeout=60, env=env)
    from axis_drive_ros.interface.topics import codecs
    declared = len(codecs('drive')[0].signals)
    assert declared != 7
    assert (done.returncode, done.stderr) == (
        2, f'drive: error: ControllerModule.output gives 7 values at step 0 for the {declared} '
           'outputs declared\n')
