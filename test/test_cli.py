# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The axis-sim command line: outputs, one-line errors, nothing written on bad input."""

import json
import re
import subprocess
import sys

import pytest

from axis_drive_ros.cli import SUMMARY, main
from axis_drive_ros.model.machine import Machine


def run_cli(*args):
    return subprocess.run([sys.executable, '-m', 'axis_drive_ros.cli', *args],
                          capture_output=True, text=True, timeout=120)


def test_run_pure_writes_metrics_and_plot(tmp_path, capsys):
    out = tmp_path / 'run'
    assert main(['run', '--mode', 'pure', '--out', str(out), '--duration', '0.5']) == 0
    metrics = json.loads((out / 'metrics.json').read_text())
    for key in SUMMARY:
        assert key in metrics
    assert metrics['rise_time_s'] < 0.1 and metrics['real_time_factor'] > 0
    assert (out / 'response.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert Machine.load(str(out / 'config.yaml')).run.duration == 0.5
    assert 'rise_time_s' in capsys.readouterr().out
    assert not [p for p in tmp_path.iterdir() if 'partial' in p.name]


def untimed(metrics):
    """The metrics but the wall times and real-time factors, at every depth."""
    if not isinstance(metrics, dict):
        return metrics
    return {k: untimed(v) for k, v in metrics.items() if 'wall' not in k and 'real_time' not in k}


def test_no_plots_writes_the_same_run_without_its_png(tmp_path):
    # The same bag bytes and metrics (but the wall times), no response*.png, and
    # matplotlib not even imported (the second the plot costs a short run).
    import os
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    machine = os.path.join(root, 'config', 'xyz.yaml')
    for args, png in ((['--duration', '0.05'], 'response.png'),
                      (['--duration', '0.01', '--machine', machine], 'response_x_axis.png')):
        outs = {plots: tmp_path / f'{png}{plots}' for plots in ('', '--no-plots')}
        for plots, out in outs.items():
            assert main(['run', '--mode', 'pure', '--quiet', '--out', str(out), *args,
                         *filter(None, [plots])]) == 0
        assert (outs[''] / png).is_file() and not list(outs['--no-plots'].glob('*.png'))
        assert sorted(os.listdir(outs[''])) == sorted(os.listdir(outs['--no-plots']) + [
            p.name for p in outs[''].glob('response*.png')])
        bags = [(out / 'bag' / 'bag_0.mcap').read_bytes() for out in outs.values()]
        assert bags[0] == bags[1]
        metrics = [untimed(json.loads((out / 'metrics.json').read_text()))
                   for out in outs.values()]
        assert metrics[0] == metrics[1]
    ask = ('import sys; from axis_drive_ros.cli import main; '
           f'main(["run", "--mode", "pure", "--quiet", "--no-plots", "--duration", "0.01", '
           f'"--out", {str(tmp_path / "imports")!r}]); print("matplotlib" in sys.modules)')
    done = subprocess.run([sys.executable, '-c', ask], capture_output=True, text=True,
                          timeout=120, cwd=root)
    assert done.stdout.strip() == 'False', done.stderr


def test_written_line_lists_what_was_written(tmp_path, capsys):
    # "written: DIR/{...}" names the run's files as they are on disk: no plot with
    # --no-plots (one axis and a machine).
    import os
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    machine = os.path.join(root, 'config', 'xyz.yaml')
    for name, args in (('one', []), ('machine', ['--machine', machine])):
        out = tmp_path / name
        assert main(['run', '--mode', 'pure', '--no-plots', '--duration', '0.01',
                     '--out', str(out), *args]) == 0
        line = capsys.readouterr().out.strip().splitlines()[-1]
        assert line.startswith(f'written: {out}/{{') and line.endswith('}')
        listed = line[len(f'written: {out}/{{'):-1].split(',')
        assert sorted(listed) == sorted(p.name + '/' * p.is_dir() for p in out.iterdir()
                                        if not p.name.startswith('.'))


def test_existing_output_refused_without_force(tmp_path):
    out = tmp_path / 'run'
    out.mkdir()
    (out / 'keep').write_text('x')
    r = run_cli('run', '--out', str(out), '--duration', '0.05')
    assert r.returncode == 2 and '--force' in r.stderr
    assert (out / 'keep').exists()


@pytest.mark.parametrize('setting, expected', [
    ('load.slide.mass=-5', ['load.slide.mass', '-5', '(0, 100000] kg']),
    ('load.ballscrew.efficiency=1.2', ['load.ballscrew.efficiency', '1.2', '(0, 1]']),
    ('load.ballscrew.lead=0', ['load.ballscrew.lead', '0', '(0, 1] m/rev']),
    ('drive.motor.rotor_inertia=nan', ['drive.motor.rotor_inertia', 'nan', 'finite']),
    ('load.slide.mas=300', ['load.slide.mas', "did you mean 'mass'"]),
    ('drive.motr.resistance=1', ['drive.motr', "did you mean 'motor'"]),
    ('run.internal_step=0.0003', ['run.exchange_period', 'multiple of internal_step']),
])
def test_bad_parameter_is_one_line_exit_2_nothing_written(tmp_path, setting, expected):
    out = tmp_path / 'run'
    r = run_cli('run', '--out', str(out), '--set', setting)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and 'Traceback' not in r.stderr
    for text in expected:
        assert text in lines[0]
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_bad_config_file_names_the_file(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/**/load:\n  ros__parameters:\n    slide: {mass: [1, 2}\n')
    r = run_cli('run', '--config', str(bad), '--out', str(tmp_path / 'o'))
    assert r.returncode == 2 and str(bad) in r.stderr and 'malformed YAML' in r.stderr
    r = run_cli('run', '--config', str(tmp_path / 'missing.yaml'), '--out', str(tmp_path / 'o'))
    assert r.returncode == 2 and 'missing.yaml' in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / 'o').exists()


def test_params_lists_every_parameter(capsys):
    assert main(['params']) == 0
    text = capsys.readouterr().out
    machine = Machine.default()
    n = sum(len(p.specs()) for comps in machine.values.values() for p in comps.values())
    header, *lines = text.strip().splitlines()
    assert len(lines) == n
    assert header.split() == ['node', 'parameter', 'unit', 'value', 'range', 'meaning',
                              '[source]']
    assert re.search(r'^load +slide\.mass +kg ', text, re.M) and 'MODEL.md 200-500 kg' in text
    assert lines[0].index('run.exchange_period') == header.index('parameter')


def test_tune_prints_the_default_gains(capsys):
    assert main(['tune']) == 0
    text = capsys.readouterr().out
    assert 'symmetric optimum' in text and 'controller.position_controller.pot_setting=5.62' in text


def test_disk_full_is_one_line_and_leaves_no_partial_output(tmp_path, monkeypatch, capsys):
    import errno

    import axis_drive_ros.analysis.plots as plots

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, 'No space left on device', str(tmp_path / 'run'))
    monkeypatch.setattr(plots, 'plot_response', full)
    monkeypatch.setattr('axis_drive_ros.cli.plot_response', full, raising=False)
    out = tmp_path / 'run'
    assert main(['run', '--mode', 'pure', '--duration', '0.05', '--out', str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'No space left on device' in err[0]
    assert list(tmp_path.iterdir()) == []


def test_unwritable_output_is_refused(tmp_path):
    r = run_cli('run', '--mode', 'pure', '--out', '/proc/axis-run')
    assert r.returncode == 2 and 'cannot write' in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
