# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A machine of several axes (config/xyz.yaml): the file, the per-axis wiring, one bag."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from axis_drive_ros.analysis.analyze import analyze, analyze_trace
from axis_drive_ros.model.axes import Axes, axis_trace, module_name, simulate_axes, trace_axes
from axis_drive_ros.model.machine import ConfigError
from axis_drive_ros.model.scheduler import simulate

sys.path.insert(0, str(Path(__file__).parent / 'data'))
from signals_of import signals  # noqa: E402

XYZ = str(Path(__file__).parents[1] / 'config' / 'xyz.yaml')
SHORT = ['run.duration=0.05']


@pytest.fixture(scope='module')
def xyz():
    axes = Axes.load(XYZ).with_overrides(SHORT)
    return axes, simulate_axes(axes)


def test_each_axis_runs_as_that_axis_alone_bit_for_bit(xyz):
    axes, trace = xyz
    assert trace_axes(trace) == axes.names == ('x_axis', 'y_axis', 'z_axis')
    for axis in axes.names:
        alone = simulate(axes[axis])
        mine = axis_trace(trace, axis)
        assert list(mine.outputs) == list(alone.outputs)
        for module, outputs in alone.outputs.items():
            for name, values in outputs.items():
                assert np.array_equal(mine.outputs[module][name], values, equal_nan=True), \
                    f'{axis}: {module}.{name}'
    # The axes differ (the file's masses): an axis wired to another's modules would show.
    x, y = (trace[module_name(a, 'load') + '.slide_force'] for a in ('x_axis', 'y_axis'))
    assert not np.array_equal(x, y)


def test_axis_sections_over_the_shared_default_and_set_over_both(tmp_path):
    path = tmp_path / 'm.yaml'
    path.write_text('/**:\n  ros__parameters:\n    slide: {mass: 250.0}\n    run: {duration: 0.1}\n'
                    '/a_axis/**:\n  ros__parameters: {}\n'
                    '/b_axis/**:\n  ros__parameters:\n    slide: {mass: 120.0}\n')
    axes = Axes.load(str(path))
    assert axes.names == ('a_axis', 'b_axis')
    assert [axes[a]['load.slide'].mass for a in axes.names] == [250.0, 120.0]
    assert axes['b_axis'].run.duration == 0.1
    one = axes.with_overrides(['b_axis.load.slide.mass=99', 'load.slide.mass=98'])
    assert [one[a]['load.slide'].mass for a in axes.names] == [98.0, 99.0]   # the axis's last
    every = axes.with_overrides(['load.slide.mass=77'])
    assert [every[a]['load.slide'].mass for a in axes.names] == [77.0, 77.0]


@pytest.mark.parametrize('text, message', [
    ('/**:\n  ros__parameters:\n    run: {duration: 0.1}\n', 'no axis section'),
    ('/x_axis/**:\n  ros__parameters:\n    run: {duration: 0.1}\n', 'run settings'),
    ('/x_axis/**:\n  ros__parameters:\n    slide: {mass: -3.0}\n',
     'x_axis.load.slide.mass = -3.0'),
    ('/x_axis/**:\n  ros__parameters:\n    slidee: {mass: 3.0}\n',
     "x_axis.slidee = '...': unknown component; did you mean 'slide'"),
    ('/X_axis/**:\n  ros__parameters: {}\n', r'/X_axis/\*\*: not an axis section'),
])
def test_a_bad_machine_file_is_one_line_naming_it(tmp_path, text, message):
    path = tmp_path / 'm.yaml'
    path.write_text(text)
    with pytest.raises(ConfigError, match=message) as err:
        Axes.load(str(path))
    assert str(path) in str(err.value) and '\n' not in str(err.value)


@pytest.mark.parametrize('assignment, message', [
    ('w_axis.load.slide.mass=3', "unknown axis or section 'w_axis'; did you mean 'z_axis'"),
    ('y_axis.load.slide.mass=-3', r'y_axis\.load\.slide\.mass = -3\.0: out of range'),
    ('load.slide.mass=-3', r'^load\.slide\.mass = -3\.0: out of range'),
    ('y_axis.run.duration=2', "the run settings are the machine's"),
])
def test_a_bad_set_is_one_line_naming_it(assignment, message):
    with pytest.raises(ValueError, match=message):
        Axes.load(XYZ).with_overrides([assignment])


def test_run_machine_pure_records_every_axis_in_one_bag(tmp_path, xyz):
    axes, trace = xyz
    out = tmp_path / 'run'
    done = subprocess.run([sys.executable, '-m', 'axis_drive_ros.cli', 'run', '--machine', XYZ,
                           '--mode', 'pure', '--out', str(out), '--quiet', '--set', *SHORT],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    recorded = signals(out / 'bag')      # rosbags, a third-party reader
    for axis in axes.names:
        mine = axis_trace(trace, axis)
        for module, outputs in mine.outputs.items():
            for name, values in outputs.items():
                topic = next(t for t in recorded if t.startswith(f'/{axis}/')
                             and t.endswith(f':{name}') and _published_by(t, module))
                stamps, got = recorded[topic]
                assert np.array_equal(stamps, np.arange(len(values)) * 1_000_000)
                assert np.array_equal(got, values, equal_nan=True), topic
    metrics = json.loads((out / 'metrics.json').read_text())
    assert list(metrics['axes']) == list(axes.names)
    assert Axes.load(str(out / 'config.yaml')).machines == axes.machines
    # analyze reads the machine's bag back axis by axis: each axis's metrics are those of
    # its part of the run, as a single axis's are computed.
    analysis = analyze(str(out), str(tmp_path / 'plots'))
    for axis in axes.names:
        alone = analyze_trace(axis_trace(trace, axis), axes[axis])
        mine = analysis.metrics['axes'][axis]
        assert {k: v for k, v in mine.items() if 'wall' not in k and 'real_time' not in k} == {
            k: v for k, v in alone.items() if 'wall' not in k and 'real_time' not in k}
        assert (tmp_path / 'plots' / f'response_{axis}.png').is_file()


def _published_by(key: str, module: str) -> bool:
    from axis_drive_ros.interface.topics import publisher_of
    topic = key.split(':')[0].split('/', 2)[2]
    return publisher_of(topic) == module


def test_an_axis_with_a_cut_has_its_cut_in_its_namespace(tmp_path, assert_bit_identical):
    from axis_drive_ros.bag.messages import write_trace
    from axis_drive_ros.bag.reader import read_run
    cut = ['y_axis.cutting_force.cutting.profile=step', 'y_axis.cutting_force.cutting.force=200',
           'y_axis.cutting_force.cutting.start_time=0.01']
    axes = Axes.load(XYZ).with_overrides([*SHORT, *cut])
    trace = simulate_axes(axes)
    assert 'y_axis/cutting_force' in trace.outputs and 'x_axis/cutting_force' not in trace.outputs
    assert np.count_nonzero(trace['y_axis/load.force_cutting']) > 30
    assert not np.any(trace['x_axis/load.force_cutting'])
    run = read_run(write_trace(trace, str(tmp_path / 'bag')))
    assert run.complete and '/y_axis/cutting_force' in run.topics
    assert_bit_identical(trace, run.trace)


def test_each_axis_nodes_get_their_axis_in_one_wildcard_section(tmp_path):
    # rcl applies a /x_axis/** section after /** and after every -p, so the nodes must not
    # be handed the machine file: each axis's hosts get a file of one /** section (where
    # -p wins, test/nodes/test_overrides.py), the clock every axis's hosts as participants.
    import yaml

    from axis_drive_ros import runner
    from axis_drive_ros.model.machine import Machine
    axes = Axes.load(XYZ)
    params, per_axis = runner.write_axes_params(axes, str(tmp_path), {})
    for axis, path in per_axis.items():
        assert list(yaml.safe_load(Path(path).read_text())) == ['/**']
        assert Machine.load(path) == axes[axis]
    clock = yaml.safe_load(Path(params).read_text())['/**/lockstep_clock']['ros__parameters']
    assert clock['participants'] == [module_name(a, m) for a in axes.names
                                     for m in ('controller', 'drive', 'load')]


def test_one_axis_commands_refuse_a_machine_file_or_bag_in_one_line(tmp_path, capsys):
    from axis_drive_ros.cli import main
    bag = str(tmp_path / 'run')
    assert main(['run', '--machine', XYZ, '--mode', 'pure', '--out', bag, '--quiet', '--no-plots',
                 '--set', *SHORT]) == 0
    csv = tmp_path / 'measured.csv'
    csv.write_text('time_s,position_m\n' + ''.join(f'{k / 1000},0.0\n' for k in range(20)))
    capsys.readouterr()
    for argv, says in (
            (['compare', bag, str(csv), '--out', str(tmp_path / 'c')], 'several axes'),
            (['identify', bag], 'a machine of several axes'),
            (['replay', bag, '--as', 'drive', '--out', str(tmp_path / 'r')], 'several axes'),
            (['run', '--config', XYZ, '--out', str(tmp_path / 'o')], '--machine'),
            (['study', '--config', XYZ, '--vary', 'load.slide.mass=200:400:2',
              '--out', str(tmp_path / 's')], '--machine')):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert says in err and err.count('\n') == 1, (argv, err)


def test_an_axis_not_in_the_run_is_refused_naming_the_run_s_axes(xyz):
    _, trace = xyz
    with pytest.raises(KeyError, match=r"no axis 'w_axis' in the run "
                                       r"\(its axes: x_axis, y_axis, z_axis\)"):
        axis_trace(trace, 'w_axis')


def test_a_section_not_naming_an_axis_says_how_an_axis_is_named(tmp_path):
    path = tmp_path / 'm.yaml'
    path.write_text('/X_axis/**:\n  ros__parameters: {}\n')
    with pytest.raises(ConfigError) as err:
        Axes.load(str(path))
    assert str(err.value).endswith(': /X_axis/**: not an axis section: an axis is named by '
                                   'lower-case letters, digits and _, starting with a letter '
                                   '(/x_axis/**)')
