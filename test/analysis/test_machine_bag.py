# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""``identify --axis`` and ``compare --axis`` on the bag of a machine of two axes.

One pure run of an X/Y machine whose axes differ (Y's slide lighter, its motor's viscous
friction other): identify's estimates for the chosen axis against that axis's own
parameters in closed form (``test_identify.truth``, the single-axis tests' tolerances),
and each axis's signals compared with themselves.
"""

import json
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import pure_machine_run
from test_identify import TOLERANCE, truth

from axis_drive_ros import cli
from axis_drive_ros.analysis import compare as cmp
from axis_drive_ros.model.axes import Axes

MACHINE = """\
/**:
  ros__parameters:
    run: {duration: 1.0}
    demand: {profile: sine, frequency: 2.0}
    bearings: {enabled: false}
/x_axis/**:
  ros__parameters: {}
/y_axis/**:
  ros__parameters:
    slide: {mass: 200.0}
    motor: {viscous_friction: 0.01}
"""
AXES = ('x_axis', 'y_axis')
ROOT = Path(__file__).resolve().parents[2]
ONE_AXIS = ROOT / 'config' / 'axis.yaml'
sys.path.insert(0, str(ROOT / 'test' / 'data'))
from signals_of import signals  # noqa: E402


@pytest.fixture(scope='module')
def machine_run(tmp_path_factory):
    root = tmp_path_factory.mktemp('machine_bag')
    run = pure_machine_run(root, MACHINE)
    return Axes.load(str(root / 'xy.yaml')), run


@pytest.mark.parametrize('axis', AXES)
def test_identify_gives_back_the_chosen_axis_parameters(machine_run, axis, tmp_path):
    axes, run = machine_run
    assert cli.main(['identify', str(run), '--axis', axis, '--out', str(tmp_path)]) == 0
    result = json.loads((tmp_path / f'identify_{axis}.json').read_text())
    assert result['axis'] == axis
    true = truth(axes[axis])
    for name, tol in TOLERANCE.items():
        p = result['parameters'][name]
        assert p['identifiable'], (name, p)
        assert p['value'] == pytest.approx(true[name], rel=tol), name
    assert {p.name for p in tmp_path.iterdir() if not p.name.startswith('.')} == {
        f'identify_{axis}.{ext}' for ext in ('json', 'png', 'yaml')}


@pytest.mark.parametrize('axis', AXES)
def test_an_axis_compared_with_itself_has_no_delay_and_no_error(machine_run, axis, tmp_path):
    _, run = machine_run
    assert cli.main(['compare', str(run), str(run / 'bag'), '--axis', axis,
                     '--out', str(tmp_path), '--json']) == 0
    result = json.loads((tmp_path / f'compare_{axis}.json').read_text())
    assert result['axis'] == axis
    assert abs(result['delay_s']) < 1e-12
    assert set(result['signals']) == set(cmp.SIGNALS)
    for name, e in result['signals'].items():      # test_compare's bounds for "none"
        assert e['rms_error'] <= 1e-12 * e['rms_sim'] and e['max_error'] <= 1e-9, name


def test_the_other_axis_is_not_compared_as_the_same(machine_run, tmp_path):
    # The axes differ: X's run against Y's bag (a one-axis view of it) shows the error.
    _, run = machine_run
    assert cli.main(['compare', str(run), str(run), '--axis', 'x_axis',
                     '--out', str(tmp_path), '--json']) == 0
    same = json.loads((tmp_path / 'compare_x_axis.json').read_text())
    x = cmp.read_bag_series(str(run), 'x_axis')
    y = cmp.read_bag_series(str(run), 'y_axis')
    other = cmp.compare(x, y)
    assert other.summary('x', 'y', 1e-5)['signals']['current_a']['rms_error'] > 1e3 * max(
        same['signals']['current_a']['rms_error'], 1e-15)


@pytest.fixture(scope='module')
def y_alone(machine_run, tmp_path_factory):
    """A one-axis run of the machine's Y (its config.yaml's Y machine, alone)."""
    axes, _ = machine_run
    root = tmp_path_factory.mktemp('y_alone')
    (root / 'y.yaml').write_text(axes['y_axis'].to_yaml(), encoding='utf-8')
    assert cli.main(['run', '--mode', 'pure', '--config', str(root / 'y.yaml'),
                     '--no-plots', '--out', str(root / 'run'), '--quiet']) == 0
    return root / 'run'


@pytest.mark.parametrize('order', ['one axis first', 'machine first'])
def test_one_axis_run_compared_with_its_axis_of_a_machine_bag(machine_run, y_alone, order,
                                                               tmp_path):
    # --axis applies to whichever is a machine's bag; the one axis's run is that axis's.
    # Y alone is Y of the machine (zero error); against X it is not.
    _, run = machine_run
    pair = [str(y_alone), str(run)] if order == 'one axis first' else [str(run), str(y_alone)]
    errors = {}
    for axis in AXES:
        out = tmp_path / axis
        assert cli.main(['compare', *pair, '--axis', axis, '--out', str(out), '--json']) == 0
        result = json.loads((out / f'compare_{axis}.json').read_text())
        assert result['axis'] == axis
        errors[axis] = result['signals']['current_a']
    assert errors['y_axis']['rms_error'] <= 1e-12 * errors['y_axis']['rms_sim']
    assert errors['x_axis']['rms_error'] > 1e-3 * errors['x_axis']['rms_sim']


@pytest.mark.parametrize('command', [['identify', 'BAD', '--axis', 'x_axis'],
                                     ['compare', 'BAD', 'RUN', '--axis', 'x_axis'],
                                     ['compare', 'RUN', 'BAD', '--axis', 'x_axis']])
@pytest.mark.parametrize('bad, says', [
    ('missing', ('no such bag or run directory', 'no bag here (no bag_0.mcap)')),
    ('garbage.mcap', ('not an MCAP file',))])
def test_an_unreadable_bag_with_axis_says_why_not_the_axis(machine_run, capsys, tmp_path,
                                                            command, bad, says):
    # It blamed --axis ("not an axis of BAD (its axes: )"); the reading's error is the one.
    _, run = machine_run
    path = tmp_path / bad
    if bad.endswith('.mcap'):
        path.write_bytes(b'not an mcap file')
    argv = [{'BAD': str(path), 'RUN': str(run)}.get(a, a) for a in command]
    assert cli.main(argv + ['--out', str(tmp_path / 'o')]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and any(s in err for s in says) and '--axis' not in err, err
    assert not (tmp_path / 'o').exists()


@pytest.mark.parametrize('command', [['identify', 'RUN'], ['compare', 'RUN', 'RUN']])
@pytest.mark.parametrize('axis, says', [(None, 'x_axis, y_axis'),
                                        ('z_axis', "--axis = 'z_axis'")])
def test_a_machine_bag_without_a_right_axis_is_one_line(machine_run, capsys, tmp_path,
                                                        command, axis, says):
    _, run = machine_run
    argv = [str(run) if a == 'RUN' else a for a in command] + ['--out', str(tmp_path / 'o')]
    assert cli.main(argv + (['--axis', axis] if axis else [])) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and says in err and 'x_axis, y_axis' in err, err
    assert axis or '--axis NAME' in err
    assert not (tmp_path / 'o').exists()


@pytest.mark.parametrize('where, axis, says', [
    ('bag alone', None, 'several axes (x_axis, y_axis); choose one: --axis NAME'),
    ('one axis config', None, 'several axes (x_axis, y_axis); choose one: --axis NAME'),
    ('run', 'z_axis', "no axis 'z_axis' in the bag (its axes: x_axis, y_axis)")])
def test_replay_as_a_module_of_a_machine_bag_needs_one_of_its_axes(machine_run, capsys,
                                                                    tmp_path, where, axis,
                                                                    says):
    # A bag without its config.yaml (or given one axis's) went to the run and ended in a
    # traceback (KeyError: 'drive'): the bag's outputs are named per axis.
    _, run = machine_run
    bag = run
    if where != 'run':
        bag = tmp_path / 'bag'
        shutil.copytree(run / 'bag', bag)
    config = ['--config', str(ONE_AXIS)] if where == 'one axis config' else []
    out = tmp_path / 'out'
    assert cli.main(['replay', str(bag), '--as', 'drive', '--mode', 'pure', *config,
                     *(['--axis', axis] if axis else []), '--out', str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and says in err, err
    assert not out.exists()


@pytest.mark.parametrize('module', ['drive', 'load'])
def test_one_axis_re_run_against_its_recording_gives_its_signals_bit_for_bit(
        machine_run, tmp_path, module):
    # Y alone, in its namespace, its machine the run's config.yaml's Y (its lighter slide):
    # every Y signal of the machine's bag, read with rosbags, bit for bit.
    _, run = machine_run
    out = tmp_path / 'again'
    assert cli.main(['replay', str(run), '--as', module, '--axis', 'y_axis', '--mode', 'pure',
                     '--out', str(out), '--quiet', '--no-plots']) == 0
    recorded = {k: v for k, v in signals(str(run / 'bag')).items()
                if k.startswith('/y_axis/')}
    again = signals(str(out / 'bag'))
    assert sorted(again) == sorted(recorded)
    for key, (stamps, values) in recorded.items():
        assert np.array_equal(again[key][0], stamps), key
        assert np.array_equal(again[key][1].view(np.uint64), values.view(np.uint64)), key
    replayed = json.loads((out / 'metrics.json').read_text())['replayed']
    assert replayed == {'module': module, 'bag': str(run / 'bag'), 'axis': 'y_axis'}
