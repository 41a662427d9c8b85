# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""axis-sim compare (analysis/compare.py): a run against a measured CSV or another bag.

Independent truths: a "measured" CSV made from a pure run's bag with a known delay and
seeded Gaussian noise of known standard deviation (the RMS error after alignment is the
noise's own RMS); closed-form signals delayed by known fractions of a step; a bag
compared with itself.
"""

import json
import math

import numpy as np
import pytest

from axis_drive_ros import cli
from axis_drive_ros.analysis import compare as cmp

PNG = b'\x89PNG\r\n\x1a\n'
DELAY = 7.3e-3
NOISE = {'position_m': 1e-5, 'speed_m_per_s': 2e-4, 'motor_speed_rad_per_s': 0.2,
         'current_a': 0.05}


@pytest.fixture(scope='module')
def run_dir(tmp_path_factory):
    """A pure run of the default machine (trapezoid demand), as ``axis-sim run`` writes it."""
    out = tmp_path_factory.mktemp('compare') / 'run'
    assert cli.main(['run', '--mode', 'pure', '--out', str(out), '--quiet']) == 0
    return out


def write_csv(path, columns: dict) -> None:
    names = list(columns)
    with open(path, 'w', encoding='utf-8') as f:
        f.write(','.join(names) + '\n')
        for row in zip(*columns.values()):
            f.write(','.join(repr(float(v)) for v in row) + '\n')


def measured_from(run_dir, path, delay=DELAY, seed=1):
    """The run's signals sampled ``delay`` later by a "machine" with seeded noise.

    Returns the noise added to each signal (the truth of the RMS error after alignment).
    """
    sim = cmp.read_bag_series(str(run_dir))
    rng = np.random.default_rng(seed)
    noise = {n: rng.normal(0.0, s, len(sim.time)) for n, s in NOISE.items()}
    write_csv(path, {'time_s': sim.time + delay,
                     **{n: sim.signals[n] + noise[n] for n in NOISE}})
    return noise


def test_a_delayed_noisy_csv_gives_the_delay_and_the_noise_as_rms_error(run_dir, tmp_path,
                                                                        capsys):
    noise = measured_from(run_dir, tmp_path / 'machine.csv')
    out = tmp_path / 'out'
    assert cli.main(['compare', str(run_dir), str(tmp_path / 'machine.csv'),
                     '--out', str(out)]) == 0
    printed = capsys.readouterr().out
    result = json.loads((out / 'compare.json').read_text())
    assert result['delay_s'] == pytest.approx(DELAY, rel=0.05)
    assert abs(result['delay_s'] - DELAY) < 0.05e-3          # in fact well within a step
    for name, n in noise.items():
        truth = math.sqrt(float(np.mean(n * n)))
        assert result['signals'][name]['rms_error'] == pytest.approx(truth, rel=0.05), name
        assert result['signals'][name]['max_error'] >= truth
    assert (out / 'compare.png').read_bytes().startswith(PNG)
    assert f'delay {result["delay_s"] * 1e3:.4f} ms' in printed
    assert 'current_a' in printed and 'rms_error' in printed


def test_a_bag_compared_with_itself_has_no_delay_and_no_error(run_dir, tmp_path):
    out = tmp_path / 'self'
    assert cli.main(['compare', str(run_dir), str(run_dir / 'bag'), '--out', str(out),
                     '--json']) == 0
    result = json.loads((out / 'compare.json').read_text())
    assert abs(result['delay_s']) < 1e-12
    assert result['correlation'] == pytest.approx(1.0, abs=1e-12)
    assert set(result['signals']) == set(cmp.SIGNALS)
    for name, e in result['signals'].items():
        assert e['rms_error'] <= 1e-12 * e['rms_sim'] and e['max_error'] <= 1e-9, name


@pytest.mark.parametrize('fraction', [0.0, 0.13, 0.3, 0.5, 0.77])
@pytest.mark.parametrize('shape', ['pulse', 'trapezoid', 'sine'])
def test_the_sub_sample_delay_is_within_the_stated_resolution(shape, fraction):
    dt = 1e-3
    t = np.arange(2000) * dt

    def signal(tt):
        if shape == 'pulse':
            return np.exp(-((tt - 0.8) / 0.05) ** 2)
        if shape == 'sine':
            return np.sin(2 * np.pi * 1.7 * tt) + 0.3 * np.sin(2 * np.pi * 4.1 * tt)
        return np.clip(np.minimum(tt - 0.2, 1.2 - tt) * 20.0, 0.0, 1.0)
    delay = (12 + fraction) * dt
    sim = cmp.Series(t, {'speed_m_per_s': signal(t)}, 'sim')
    measured = cmp.Series(t, {'speed_m_per_s': signal(t - delay)}, 'measured')
    result = cmp.compare(sim, measured)
    assert abs(result.delay_s - delay) <= cmp.resolution(sim)


def test_the_time_axes_may_start_anywhere_and_the_columns_be_few(run_dir, tmp_path):
    """A machine's clock starting at 1000 s, the current alone: aligned on the current."""
    sim = cmp.read_bag_series(str(run_dir))
    write_csv(tmp_path / 'm.csv', {'current_a': sim.signals['current_a'],
                                   'time_s': sim.time + 1000.0 + DELAY})
    result = cmp.compare(sim, cmp.read_csv(str(tmp_path / 'm.csv')))
    assert result.aligned_on == 'current_a' and list(result.errors) == ['current_a']
    assert result.delay_s == pytest.approx(1000.0 + DELAY, abs=1e-6)


GOOD = 'time_s,speed_m_per_s,current_a\n0,0,0\n0.001,0.1,1\n0.002,0.2,2\n0.003,0.1,1\n'


@pytest.mark.parametrize('text, where', [
    ('', 'line 1: empty file'),
    ('time_s,speed_m_per_s,current_a\n', 'line 2: 0 data rows'),
    ('speed_m_per_s,current_a\n0.1,1\n0.2,2\n0.3,3\n', 'line 1: no column time_s'),
    ('time_s,speed,current_a\n0,0.1,1\n', "line 1, column 2: 'speed' is not a known column"),
    ('0,0.1,1\n0.001,0.2,2\n', "line 1, column 1: '0' is not a known column"),
    ('time_s,current_a,current_a\n0,1,1\n', "line 1, column 3: 'current_a' given twice"),
    ('time_s\n0\n0.001\n0.002\n', 'line 1: only time_s'),
    (GOOD.replace('0.1,1\n0.002', '0.1,abc\n0.002'), "line 3, column current_a: 'abc' is not "
                                                      'a number'),
    (GOOD.replace('0.002,0.2', '0.002,nan'), "line 4, column speed_m_per_s: 'nan' is not a "
                                             'finite number'),
    (GOOD.replace('0.003,', '0.0015,'), 'line 5, column time_s: 0.0015 is not after'),
    (GOOD.replace('0.002,', '0.001,'), 'line 4, column time_s: 0.001 is not after'),
    (GOOD.replace('0.002,0.2,2', '0.002,0.2'), 'line 4: 2 values, the header names 3 columns'),
])
def test_a_malformed_csv_is_refused_naming_the_line_and_column(run_dir, tmp_path, capsys,
                                                               text, where):
    bad = tmp_path / 'bad.csv'
    bad.write_text(text)
    out = tmp_path / 'out'
    assert cli.main(['compare', str(run_dir), str(bad), '--out', str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'Traceback' not in err
    assert err.startswith(f'axis-sim: error: {bad} {where}'), err
    assert not out.exists()


def test_a_csv_that_is_not_text_and_a_missing_bag_are_one_line(run_dir, tmp_path, capsys):
    binary = tmp_path / 'm.csv'
    binary.write_bytes(b'time_s,current_a\n\xff\xfe\x00')
    for args in ([str(run_dir), str(binary)], [str(tmp_path / 'none'), str(run_dir)],
                 [str(run_dir), str(tmp_path / 'none.mcap')], ['', str(run_dir)],
                 [str(run_dir), '']):
        assert cli.main(['compare', *args, '--out', str(tmp_path / 'o')]) == 2
        err = capsys.readouterr().err
        assert err.count('\n') == 1 and err.startswith('axis-sim: error: '), err
    assert not (tmp_path / 'o').exists()


def test_a_file_it_did_not_write_is_not_replaced(run_dir, tmp_path, capsys):
    measured_from(run_dir, tmp_path / 'm.csv')
    out = tmp_path / 'theirs'
    out.mkdir()
    (out / 'compare.json').write_text('mine')
    assert cli.main(['compare', str(run_dir), str(tmp_path / 'm.csv'),
                     '--out', str(out)]) == 2
    assert 'compare.json' in capsys.readouterr().err
    assert (out / 'compare.json').read_text() == 'mine'
    assert sorted(p.name for p in out.iterdir()) == ['compare.json']


def test_without_out_it_writes_into_the_run_directory_and_lists_the_files(run_dir, tmp_path):
    measured_from(run_dir, tmp_path / 'm.csv')
    assert cli.main(['compare', str(run_dir), str(tmp_path / 'm.csv')]) == 0
    marker = json.loads((run_dir / '.axis-sim-output').read_text())
    assert {'compare.json', 'compare.png'} <= set(marker['files'])
    assert not [p for p in run_dir.iterdir() if 'partial' in p.name]
