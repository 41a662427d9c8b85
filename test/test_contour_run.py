# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A part program on a machine of several axes (issue 14, items 2 and 4): the jerk-limited
corner within every axis's limits, as the bag holds the demand (read with rosbags), and
``analyze``'s contour metrics against distances to the programmed path by hand."""

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from axis_drive_ros.cli import main
from axis_drive_ros.model.interpolator import AxisLimits

sys.path.insert(0, str(Path(__file__).parent / 'data'))
from signals_of import signals  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
# A sharp 90 deg corner, then a half circle entered at a change of curvature.
PROGRAM = 'G21 G90\nG1 X6 F3000\nG1 Y4\nG3 X2 Y4 R2\n'
LIMITS = AxisLimits()          # every axis's: the defaults
DT = 1e-3


@pytest.fixture(scope='module')
def run(tmp_path_factory):
    root = tmp_path_factory.mktemp('contour')
    (root / 'corner.nc').write_text(PROGRAM, encoding='utf-8')
    out = root / 'run'
    assert main(['run', '--mode', 'pure', '--machine', str(ROOT / 'config' / 'xyz.yaml'),
                 '--program', str(root / 'corner.nc'), '--out', str(out), '--quiet',
                 '--no-plots']) == 0
    return out, signals(str(out / 'bag'))


@pytest.mark.parametrize('axis', ['x_axis', 'y_axis', 'z_axis'])
def test_no_axis_exceeds_its_limits_through_the_corner(run, axis):
    _, bag = run
    _, position = bag[f'/{axis}/demand:demand_position']
    _, velocity = bag[f'/{axis}/demand:demand_velocity']
    _, acceleration = bag[f'/{axis}/demand:demand_acceleration']
    margin = 1.0 + 1e-6   # float rounding only
    assert np.abs(velocity).max() <= LIMITS.velocity * margin
    assert np.abs(acceleration).max() <= LIMITS.acceleration * margin
    assert np.abs(np.diff(position, 2)).max() / DT ** 2 <= LIMITS.acceleration * margin
    assert np.abs(np.diff(position, 3)).max() / DT ** 3 <= LIMITS.jerk * margin
    assert np.abs(np.diff(acceleration)).max() / DT <= LIMITS.jerk * margin
    if axis != 'z_axis':      # X and Y moved, at their limits' scale
        assert np.abs(acceleration).max() > 0.5 * LIMITS.acceleration
    else:
        assert not np.any(position)


def by_hand_distance(x, y) -> np.ndarray:
    """Distance of each point to the program's path: two lines and a half circle (m)."""
    to_x_line = np.hypot(x - np.clip(x, 0.0, 6e-3), y)
    to_y_line = np.hypot(x - 6e-3, y - np.clip(y, 0.0, 4e-3))
    rel_x, rel_y = x - 4e-3, y - 4e-3
    on_arc = rel_y >= 0.0                       # the upper half, from (6, 4) to (2, 4) mm
    to_arc = np.where(on_arc, np.abs(np.hypot(rel_x, rel_y) - 2e-3),
                      np.minimum(np.hypot(x - 6e-3, rel_y), np.hypot(x - 2e-3, rel_y)))
    return np.minimum(np.minimum(to_x_line, to_y_line), to_arc)


def test_analyze_gives_the_contour_error_and_each_axis_following_error(run, capsys):
    out, bag = run
    assert main(['analyze', str(out), '--json']) == 0
    result = json.loads(capsys.readouterr().out)
    contour = result['contour']
    with open(out / 'metrics.json', encoding='utf-8') as f:
        at_run = json.load(f)
    # The program ran, not the trapezoid generator: no rise or settling of its profile.
    # (analyze reads the run's copy of the program, program.nc, what ran.)
    for metrics, name in ((result['axes'], 'program.nc'), (at_run['axes'], 'corner.nc')):
        for axis in ('x_axis', 'y_axis', 'z_axis'):
            assert (metrics[axis]['profile'], metrics[axis]['program']) == ('program', name)
            assert not {'rise_time_s', 'settling_time_s'} & set(metrics[axis])
    x = bag['/x_axis/load/torques:slide_position'][1]
    y = bag['/y_axis/load/torques:slide_position'][1]
    z = bag['/z_axis/load/torques:slide_position'][1]   # the weight's sag: Z is not 0
    assert np.abs(z).max() > 0.0
    distance = np.hypot(by_hand_distance(x, y), z)      # the path lies in Z = 0: 3-D
    assert contour['contour_error_max_m'] == pytest.approx(distance.max(), rel=1e-9)
    assert contour['contour_error_rms_m'] == pytest.approx(np.sqrt(np.mean(distance ** 2)),
                                                           rel=1e-9)
    assert distance.max() > 1e-6                # the arc's radius loss: not nothing
    for axis, letter in (('x_axis', 'x'), ('y_axis', 'y')):
        error = (bag[f'/{axis}/demand:demand_position'][1]
                 - bag[f'/{axis}/load/torques:slide_position'][1])
        assert contour['following_error'][letter]['max_abs_m'] == pytest.approx(
            np.abs(error).max(), rel=1e-12)
    assert [c['line'] for c in contour['corners']] == [3]    # the arc enters tangentially
    assert (out / 'path.png').stat().st_size > 10_000


def test_a_machine_following_a_program_records_the_same_bag_in_process(run, tmp_path):
    # Each axis's interpolator gets its letter through the nodes' parameters file: 'y'
    # unquoted was a boolean to rcl, and y_axis's nodes refused it.
    out, _ = run
    program = out.parent / 'corner.nc'
    bags = []
    for mode in ('pure', 'in-process'):
        assert main(['run', '--mode', mode, '--machine', str(ROOT / 'config' / 'xyz.yaml'),
                     '--program', str(program), '--duration', '0.08', '--quiet', '--no-plots',
                     '--out', str(tmp_path / mode)]) == 0
        bags.append(next((tmp_path / mode / 'bag').glob('*.mcap')).read_bytes())
    assert bags[0] == bags[1]


def test_axes_planning_different_paths_are_refused(tmp_path, capsys):
    # Each axis plans from its own copy of the interpolator's limits: an axis section's
    # limit would give Y another plan than X's (a contour error on a straight line).
    machine = tmp_path / 'xy.yaml'
    machine.write_text("/x_axis/**:\n  ros__parameters: {}\n/y_axis/**:\n  ros__parameters:\n"
                       "    y_limits: {acceleration: 0.2}\n",
                       encoding='utf-8')
    (tmp_path / 'line.nc').write_text('G21 G90\nG1 X5 Y5 F3000\n', encoding='utf-8')
    out = tmp_path / 'run'
    assert main(['run', '--mode', 'pure', '--machine', str(machine), '--program',
                 str(tmp_path / 'line.nc'), '--out', str(out), '--quiet']) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1
    assert 'interpolator.y_limits.acceleration' in err and 'y_axis' in err
    assert not out.exists()


def xy_machine(tmp_path, shared: str = '', y_own: str = '') -> Path:
    """An X/Y machine file; ``shared``/``y_own``: lines under /** and /y_axis/**."""
    machine = tmp_path / 'xy.yaml'
    machine.write_text(f'/**:\n  ros__parameters:\n    run: {{exchange_period: 0.001}}\n{shared}'
                       f'/x_axis/**:\n  ros__parameters: {{}}\n'
                       f'/y_axis/**:\n  ros__parameters:\n    {y_own or "{}"}\n',
                       encoding='utf-8')
    return machine


def test_a_program_the_machine_file_names_runs_as_with_program(tmp_path):
    # Without --program the file's program ran with the defaults' letters: every axis
    # followed X, and a program moving Y was refused ('the machine has no Y axis').  Its
    # run lasts the program, as with --program (the file gives no run.duration).
    program = tmp_path / 'corner.nc'
    program.write_text(PROGRAM, encoding='utf-8')
    named = xy_machine(tmp_path, f'    program: {{file: {json.dumps(str(program))}}}\n')
    (tmp_path / 'plain').mkdir()
    plain = xy_machine(tmp_path / 'plain')
    assert main(['run', '--mode', 'pure', '--machine', str(named), '--quiet', '--no-plots',
                 '--out', str(tmp_path / 'named')]) == 0
    assert main(['run', '--mode', 'pure', '--machine', str(plain), '--program', str(program),
                 '--quiet', '--no-plots', '--out', str(tmp_path / 'given')]) == 0
    bags = [next((tmp_path / run / 'bag').glob('*.mcap')).read_bytes()
            for run in ('named', 'given')]
    assert bags[0] == bags[1]
    _, y_demand = signals(str(tmp_path / 'named' / 'bag'))['/y_axis/demand:demand_position']
    assert y_demand.max() > 0   # Y followed the program's Y


def test_a_program_given_with_set_on_a_machine_runs_as_with_program(tmp_path, capsys):
    # --set interpolator.program.file=... was validated with the defaults' letters ('x'):
    # a program moving Y was refused ('the machine has no Y axis').  As the file's program,
    # it runs as with --program; the written line names the copy.
    program = tmp_path / 'corner.nc'
    program.write_text(PROGRAM, encoding='utf-8')
    plain = xy_machine(tmp_path)
    given = ['--set', f'interpolator.program.file={json.dumps(str(program))}']
    for run, option in (('set', given), ('given', ['--program', str(program)])):
        assert main(['run', '--mode', 'pure', '--machine', str(plain), *option,
                     '--no-plots', '--out', str(tmp_path / run)]) == 0
        assert 'program.nc' in capsys.readouterr().out.splitlines()[-1]
    bags = [next((tmp_path / run / 'bag').glob('*.mcap')).read_bytes()
            for run in ('set', 'given')]
    assert bags[0] == bags[1]
    _, y_demand = signals(str(tmp_path / 'set' / 'bag'))['/y_axis/demand:demand_position']
    assert y_demand.max() > 0


@pytest.mark.parametrize('shared, y_own, text, named', [
    ('    program: {file: PROGRAM}\n', '', 'G21 G90\nG1 X5 F3000\nG1 X6 Q5\n', 'line 3'),
    ('', 'program: {file: PROGRAM}', 'G21 G90\nG1 X5 F3000\n',       # Y's alone
     'interpolator.program.file'),
    ('    program: {file: PROGRAM}\n', 'y_limits: {acceleration: 0.2}',  # Y plans another
     'G21 G90\nG1 X5 Y5 F3000\n', 'interpolator.y_limits.acceleration')])
def test_a_bad_program_the_machine_file_names_is_refused_before_the_run(
        tmp_path, capsys, shared, y_own, text, named):
    # As with --program: one line, nothing written.  The two plans' cases ran before.
    program = tmp_path / 'bad.nc'
    program.write_text(text, encoding='utf-8')
    quoted = json.dumps(str(program))
    machine = xy_machine(tmp_path, shared.replace('PROGRAM', quoted),
                         y_own.replace('PROGRAM', quoted))
    out = tmp_path / 'run'
    assert main(['run', '--mode', 'pure', '--machine', str(machine), '--out', str(out),
                 '--quiet']) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and named in err
    assert not out.exists()
