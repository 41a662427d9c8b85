# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The interpolator in a run (issue 14, item 2): a part program drives the axis.

The controller follows the program's demand sampled on the exchange grid at the stamps it
describes, within every limit of the axis as the bag holds it (read with rosbags); a bad
program is one line naming its line, and nothing runs; the ROS modes give the pure bits."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from axis_drive_ros import runner
from axis_drive_ros.bag.messages import write_trace
from axis_drive_ros.model.gcode import parse
from axis_drive_ros.model.interpolator import AxisLimits, Interpolator
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate

sys.path.insert(0, str(Path(__file__).parent / 'data'))
from signals_of import signals  # noqa: E402

# Out and back on X, a reversal (the tangent turns by 180 deg) and a dwell, at a feed the
# axis's velocity limit caps (6000 mm/min > 5000 mm/min).
PROGRAM = 'G21 G90 (out and back)\nG1 X6 F6000\nG1 X1.5\nG4 P0.02\nG0 X2.5\n'
LIMITS = AxisLimits(velocity=0.08, acceleration=1.5, jerk=150.0)


def machine_for(path, *extra) -> Machine:
    return Machine.default().with_overrides([
        f'interpolator.program.file={path}', 'run.duration=0.6',
        *(f'interpolator.x_limits.{n}={getattr(LIMITS, n)!r}'
          for n in ('velocity', 'acceleration', 'jerk')), *extra])


@pytest.fixture(scope='module')
def program(tmp_path_factory):
    path = tmp_path_factory.mktemp('program') / 'part.nc'
    path.write_text(PROGRAM, encoding='utf-8')
    return path


@pytest.fixture(scope='module')
def run(program):
    machine = machine_for(program)
    return machine, simulate(machine)


def test_the_controller_takes_the_programs_demand_at_the_steps_it_describes(run):
    machine, trace = run
    plan = Interpolator(parse(PROGRAM), {'x': LIMITS}, machine.run.exchange_period)
    steps = trace.steps
    assert plan.duration < steps[-1] * machine.run.exchange_period   # the end is in the run
    demand = plan.sample(steps)
    for name, column in (('position', 0), ('velocity', 1), ('acceleration', 2)):
        # Bit for bit: the controller's demand of step k is the plan's sample at t = k dt ...
        np.testing.assert_array_equal(trace[f'controller.demand_{name}'],
                                      getattr(demand, name)[:, 0])
        # ... which the interpolator published a step ahead.
        np.testing.assert_array_equal(trace[f'interpolator.{name}'],
                                      getattr(plan.sample(steps + 1), name)[:, 0])
    # The axis went there and back: the slide ends on the last point (2.5 mm).
    assert trace['load.slide_position'][-1] == pytest.approx(2.5e-3, abs=2e-6)


def test_the_demand_in_the_bag_keeps_the_axis_within_its_limits(run, tmp_path):
    machine, trace = run
    bag = signals(write_trace(trace, str(tmp_path / 'bag')))
    dt = machine.run.exchange_period
    _, position = bag['/x_axis/demand:demand_position']
    _, velocity = bag['/x_axis/demand:demand_velocity']
    _, acceleration = bag['/x_axis/demand:demand_acceleration']
    margin = 1.0 + 1e-6   # float rounding only
    assert np.abs(velocity).max() <= LIMITS.velocity * margin
    assert np.abs(acceleration).max() <= LIMITS.acceleration * margin
    # The sampled demand's finite differences, as a controller downstream would see them.
    assert np.abs(np.diff(position)).max() / dt <= LIMITS.velocity * margin
    assert np.abs(np.diff(position, 2)).max() / dt ** 2 <= LIMITS.acceleration * margin
    assert np.abs(np.diff(position, 3)).max() / dt ** 3 <= LIMITS.jerk * margin
    assert np.abs(np.diff(acceleration)).max() / dt <= LIMITS.jerk * margin
    # And they were reached: the limits bound the profile, not a slack one.
    assert np.abs(velocity).max() > 0.99 * LIMITS.velocity
    assert np.abs(acceleration).max() > 0.8 * LIMITS.acceleration
    # The interpolator's own topic is recorded too, a step ahead.
    stamps, ahead = bag['/x_axis/interpolator/demand:position']
    np.testing.assert_array_equal(ahead[:-1], position[1:])


@pytest.mark.parametrize('text, line, reason', [
    ('G21\nG1 X5\n', 2, 'without a feed'),
    ('G21 G90\nG1 X5 F100\nM3 S1000\n', 3, "unknown word 'M3'"),
    ('G1 F100 X1\nG2 X3 Y0 I0.5 J0\n', 2, 'end is not on its circle')])
def test_a_bad_program_is_one_line_naming_its_line_and_nothing_runs(tmp_path, text, line,
                                                                    reason):
    path = tmp_path / 'bad.nc'
    path.write_text(text, encoding='utf-8')
    out = tmp_path / 'out'
    done = subprocess.run([sys.executable, '-m', 'axis_drive_ros.cli', 'run', '--mode', 'pure',
                           '--program', str(path), '--out', str(out)],
                          capture_output=True, text=True)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        f'axis-sim: error: {path} line {line}: ' + done.stderr.split(f'line {line}: ')[1].strip()]
    assert reason in done.stderr
    assert not out.exists() and done.stdout == ''


def test_a_program_moving_an_axis_the_machine_lacks_is_refused_naming_its_line(tmp_path):
    path = tmp_path / 'xy.nc'
    path.write_text('G21\nG1 X1 F100\nG1 Y2\n', encoding='utf-8')
    with pytest.raises(ValueError, match=r'interpolator\.program\.file = .*line 3: moves Y: '
                                         r'the machine has no Y axis'):
        machine_for(path)


def test_a_run_with_a_program_is_bit_identical_in_every_mode(program, tmp_path,
                                                            assert_bit_identical):
    machine = machine_for(program, 'run.duration=0.12')
    pure = simulate(machine)
    assert np.abs(pure['controller.demand_velocity']).max() > 0.05   # moving
    for mode, run_in in (('processes', runner.run_processes),
                         ('in_process', runner.run_in_process)):
        (tmp_path / mode).mkdir()
        assert_bit_identical(pure, run_in(machine, str(tmp_path / mode)))


def test_analyze_reads_the_program_back_from_the_run_directory(program, tmp_path, capsys):
    from axis_drive_ros.cli import main
    out = tmp_path / 'run'
    assert main(['run', '--mode', 'pure', '--program', str(program), '--out', str(out),
                 '--quiet', '--set', 'interpolator.x_limits.jerk=150.0']) == 0
    assert (out / 'program.nc').read_text(encoding='utf-8') == PROGRAM
    program.rename(program.with_suffix('.moved'))   # the run's copy is what analyze reads
    try:
        assert main(['analyze', str(out), '--json']) == 0
    finally:
        program.with_suffix('.moved').rename(program)
    contour = json.loads(capsys.readouterr().out)['contour']
    bag = signals(str(out / 'bag'))
    error = bag['/x_axis/demand:demand_position'][1] - bag['/x_axis/load/torques:slide_position'][1]
    assert contour['following_error']['x']['max_abs_m'] == pytest.approx(
        np.abs(error).max(), rel=1e-12)
    assert contour['contour_error_max_m'] < 1e-12   # one axis: always on its line
    assert [c['line'] for c in contour['corners']] == [3, 5]   # the two reversals
    assert (out / 'path.png').stat().st_size > 10_000


@pytest.mark.parametrize('axes, axis', [('xq', 'x'), ('xx', 'x'), ('', 'x'), ('xz', 'y')])
def test_the_machines_axes_are_letters_each_once_with_the_axis_own(axes, axis):
    from axis_drive_ros.model.interpolator import ProgramParams
    from axis_drive_ros.model.params import ParameterError
    with pytest.raises(ParameterError, match=r"^machine_axes = .*: must list x, y, z each at "
                                             rf"most once, with this axis's '{axis}'$"):
        ProgramParams(machine_axes=axes, axis=axis)
