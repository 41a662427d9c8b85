# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""axis-sim study (analysis/study.py, commands/study.py): designs, rows, refusals, output.

Independent truths: the type-1 position loop's following error at constant speed,
``v / Kv`` with ``Kv = G2 G3 A N / (2 pi K_tach)``, checked on every row of a grid over
the potentiometer setting ``A``; every row equal, bit for bit, to the ``metrics.json``
of a separate ``axis-sim run --mode pure`` of the same set; a Latin hypercube's
definition (one value per stratum); the error line ``--set`` gives for the same value.
"""

import csv
import json
import math
import os
import tracemalloc

import numpy as np
import pyarrow.parquet as pq
import pytest

from axis_drive_ros import cli
from axis_drive_ros.analysis import study
from axis_drive_ros.analysis.metrics import SIGNALS, BatchMetrics
from axis_drive_ros.model import kernel
from axis_drive_ros.model.machine import Machine

TIMING = ('wall_time_s', 'real_time_factor', 'total_wall_time_s', 'mode')
"""The keys of a run's metrics.json that say how fast it ran, not what the machine did."""
PNG = b'\x89PNG\r\n\x1a\n'


def read_csv(path):
    with open(path, encoding='utf-8', newline='') as f:
        return list(csv.DictReader(f))


def error_line(capsys, argv) -> str:
    """The one stderr line of a refused command (exit status 2)."""
    capsys.readouterr()
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'Traceback' not in err, err
    return err.strip()


def nothing_written(tmp_path) -> bool:
    return os.listdir(tmp_path) == [] or all(
        not n.startswith('out') for n in os.listdir(tmp_path))


def test_following_error_at_cruise_is_v_over_kv_on_every_row_of_a_gain_grid(tmp_path):
    out = tmp_path / 'kv'
    base = ['--set', 'drive.encoder.quantised=false', '--set',
            'controller.demand.cruise_time=0.6', '--duration', '0.8']
    assert cli.main(['study', '--vary', 'controller.position_controller.pot_setting=3:12:5',
                     *base, '--out', str(out), '--quiet']) == 0
    rows = read_csv(out / 'study.csv')
    machine = Machine.default()
    pc, v = machine['controller.position_controller'], machine['controller.demand'].peak_velocity
    n, k_tach = machine['drive.encoder'].counts_per_rev, machine['drive.tachometer'].gain
    settings = [float(r['controller.position_controller.pot_setting']) for r in rows]
    assert settings == list(np.linspace(3, 12, 5))
    for a, row in zip(settings, rows):
        kv = pc.dac_gain * pc.dac_scaling * a * n / (2 * math.pi * k_tach)
        assert float(row['cruise_following_error_m']) == pytest.approx(v / kv, rel=1e-3)
    assert [int(r['set']) for r in rows] == list(range(5))


def test_motor_torque_over_current_is_each_rows_torque_constant(tmp_path):
    # Eq. 4: T = Kt i at every step, so the peaks and the RMS values are in ratio Kt.
    out = tmp_path / 'kt'
    assert cli.main(['study', '--vary', 'drive.motor.torque_constant=0.3:1.2:4', '--duration',
                     '0.2', '--out', str(out), '--quiet']) == 0
    rows = pq.read_table(out / 'study.parquet').to_pylist()
    assert [r['drive.motor.torque_constant'] for r in rows] == list(np.linspace(0.3, 1.2, 4))
    for r in rows:
        kt = r['drive.motor.torque_constant']
        assert r['peak_torque_nm'] == pytest.approx(kt * r['peak_current_a'], rel=1e-12)
        assert r['rms_torque_nm'] == pytest.approx(kt * r['rms_current_a'], rel=1e-12)
    assert len({r['peak_current_a'] for r in rows}) == 4     # the rows are different runs


def pure_run_metrics(tmp_path, name, sets) -> dict:
    out = tmp_path / name
    argv = ['run', '--mode', 'pure', '--duration', '0.2', '--out', str(out), '--quiet']
    for s in sets:
        argv += ['--set', s]
    assert cli.main(argv) == 0
    metrics = json.loads((out / 'metrics.json').read_text())
    return {k: v for k, v in metrics.items() if k not in TIMING}


def same_metrics(row: dict, expected: dict) -> bool:
    """Equal, the floats to 1e-12 relative: a batched row's friction carries numpy's SIMD
    exp and tanh, 1 ulp from the C library's the single run uses (test/model/test_batch.py)."""
    return row.keys() == expected.keys() and all(
        row[k] == pytest.approx(v, rel=1e-12, abs=0.0) if isinstance(v, float) else row[k] == v
        for k, v in expected.items())


def test_every_row_is_the_metrics_json_of_a_separate_pure_run_to_1e_12(tmp_path):
    out = tmp_path / 'grid'
    assert cli.main(['study', '--vary', 'load.slide.mass=200:500:2', '--vary',
                     'controller.demand.profile=trapezoid,sine', '--duration', '0.2',
                     '--out', str(out), '--quiet']) == 0
    table = pq.read_table(out / 'study.parquet').to_pylist()
    rows = read_csv(out / 'study.csv')
    assert len(table) == len(rows) == 4
    for i, (mass, profile) in enumerate([(200.0, 'trapezoid'), (200.0, 'sine'),
                                         (500.0, 'trapezoid'), (500.0, 'sine')]):
        expected = pure_run_metrics(tmp_path, f'run{i}', [f'load.slide.mass={mass!r}',
                                                         f'controller.demand.profile={profile}'])
        assert table[i]['load.slide.mass'] == mass
        assert table[i]['controller.demand.profile'] == profile
        assert same_metrics({k: table[i][k] for k in expected}, expected)
        assert set(table[i]) == {'set', 'load.slide.mass', 'controller.demand.profile',
                                 *expected}
        for key in expected:   # the CSV: repr, read back bit for bit
            value, text = table[i][key], rows[i][key]
            if value is None:
                assert text == ''
            elif isinstance(value, float):
                assert float(text) == value
            else:
                assert text == str(value)
    assert table[1]['rise_time_s'] is None     # a sine has no rise: null, as in metrics.json


def test_a_latin_hypercube_puts_one_value_in_each_stratum_of_every_parameter():
    machine = Machine.default()
    varied = [study.parse_vary(machine, 'load.slide.mass=200:500'),
              study.parse_vary(machine, 'load.coupling.ratio=1:2')]
    n = 25
    lhs = study.sample(varied, n, 'lhs', seed=7)
    for v in varied:
        values = np.array([s[v.key] for s in lhs])
        assert np.all((values >= v.lo) & (values < v.hi))
        strata = np.floor((values - v.lo) / (v.hi - v.lo) * n).astype(int)
        assert sorted(strata) == list(range(n)), v.key
    # Not by luck of the draw: independent uniform points leave strata empty.
    rand = np.array([s['load.slide.mass'] for s in study.sample(varied, n, 'random', seed=7)])
    assert len(set(np.floor((rand - 200) / 300 * n).astype(int))) < n
    assert study.sample(varied, n, 'lhs', seed=7) == lhs
    assert study.sample(varied, n, 'lhs', seed=8) != lhs


def test_the_sample_command_writes_its_sets_and_seed(tmp_path):
    out = tmp_path / 'lhs'
    assert cli.main(['study', '--sample', '6', '--seed', '3', '--vary',
                     'load.slide.mass=200:500', '--vary', 'load.slide.viscous_friction=0:100',
                     '--duration', '0.05', '--out', str(out), '--quiet']) == 0
    machine = Machine.default()
    expected = study.sample([study.parse_vary(machine, 'load.slide.mass=200:500'),
                             study.parse_vary(machine, 'load.slide.viscous_friction=0:100')],
                            6, 'lhs', seed=3)
    table = pq.read_table(out / 'study.parquet')
    assert table.column('load.slide.mass').to_pylist() == [s['load.slide.mass'] for s in expected]
    summary = json.loads((out / 'study.json').read_text())
    assert summary['design'] == 'lhs' and summary['seed'] == 3 and summary['sets'] == 6
    assert summary['engine'] == 'local'   # the step engine: bit for bit with a C compiler
    assert summary['step_engine'] == ('numpy' if kernel.compiler() is None else 'compiled')
    assert (out / 'tuning_map.png').read_bytes()[:8] == PNG
    assert (out / 'vs_load.slide.mass.png').read_bytes()[:8] == PNG
    marker = json.loads((out / '.axis-sim-output').read_text())
    assert marker['kind'] == 'study' and 'study.parquet' in marker['files']


def test_a_sets_file_gives_the_rows_of_its_lines(tmp_path):
    sets = tmp_path / 'sets.csv'
    sets.write_text('load.slide.mass,drive.encoder.quantised\n250,false\n\n450.5,true\n')
    out = tmp_path / 'sets'
    assert cli.main(['study', '--sets', str(sets), '--duration', '0.05', '--out', str(out),
                     '--quiet']) == 0
    table = pq.read_table(out / 'study.parquet').to_pylist()
    assert [(r['load.slide.mass'], r['drive.encoder.quantised']) for r in table] == [
        (250.0, False), (450.5, True)]
    assert read_csv(out / 'study.csv')[0]['drive.encoder.quantised'] == 'false'


@pytest.mark.parametrize('text, where', [
    ('load.slide.mass\n-3\n', 'line 2, column 1: load.slide.mass = -3.0: out of range'),
    ('load.slide.mass,load.coupling.ratio\n300,1.5\n300\n', 'line 3: 1 values, the header has 2'),
    ('load.slide.mass,load.slide.mas\n300,1\n', "line 1, column 2: load.slide.mas: "
                                               "unknown parameter; did you mean 'mass'?"),
    ('load.slide.mass,load.coupling.ratio\n300,\n', 'line 2, column 2: no value for '
                                                    'load.coupling.ratio'),
    ('load.slide.mass,load.slide.mass\n1,2\n', "line 1, column 2: 'load.slide.mass' is "
                                               'given twice'),
    ('load.slide.mass\n', 'no parameter set below the header'),
    ('', 'line 1: expected a header of parameter keys'),
    ('load.coupling.kind\nbelt\nchain\n', "line 3, column 1: load.coupling.kind = 'chain': "
                                          'must be one of direct, belt, gear'),
])
def test_a_malformed_sets_file_is_refused_naming_line_and_column(tmp_path, capsys, text,
                                                                 where):
    sets = tmp_path / 'sets.csv'
    sets.write_text(text)
    line = error_line(capsys, ['study', '--sets', str(sets), '--out', str(tmp_path / 'out')])
    assert line.startswith(f'axis-sim: error: --sets {sets}: {where}'), line
    assert sorted(os.listdir(tmp_path)) == ['sets.csv']


def test_a_sets_file_that_is_not_text_or_not_there_is_one_line(tmp_path, capsys):
    binary = tmp_path / 'sets.csv'
    binary.write_bytes(b'load.slide.mass\n\xff\xfe\n')
    assert 'not a text file' in error_line(capsys, ['study', '--sets', str(binary), '--out',
                                                    str(tmp_path / 'out')])
    assert 'cannot read' in error_line(capsys, ['study', '--sets', str(tmp_path / 'no.csv'),
                                                '--out', str(tmp_path / 'out')])


def test_a_bad_range_or_key_is_refused_with_the_line_set_gives(tmp_path, capsys):
    out = ['--out', str(tmp_path / 'out')]
    for vary, same in (('load.slide.mass=-1:500:3', 'load.slide.mass=-1'),
                       ('load.slide.mass=200:2e5:3', 'load.slide.mass=2e5'),
                       ('load.slide.mas=200:500:3', 'load.slide.mas=200'),
                       ('load.slid.mass=200:500', 'load.slid.mass=200'),
                       ('lod.slide.mass=1,2', 'lod.slide.mass=1'),
                       ('load.coupling.kind=belt,chain', 'load.coupling.kind=chain')):
        refused = error_line(capsys, ['study', '--vary', vary, *out])
        assert refused == error_line(capsys, ['run', '--mode', 'pure', '--set', same, *out])
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize('argv, says', [
    (['--vary', 'load.slide.mass=500:200:3'], 'LO = 500.0 is above HI = 200.0'),
    (['--vary', 'load.slide.mass=200:500'], 'a grid needs the number of points'),
    (['--vary', 'load.slide.mass=200:500:x'], "N = 'x' is not a whole number"),
    (['--vary', 'load.slide.mass=200:500:0'], '--vary load.slide.mass points = 0'),
    (['--vary', 'load.slide.mass'], 'expected KEY=LO:HI:N'),
    (['--vary', 'load.coupling.kind=belt:gear'], 'not a range of numbers'),
    (['--sample', '4', '--vary', 'load.slide.mass=1,2'], 'a sample takes a range'),
    (['--sample', '0', '--vary', 'load.slide.mass=1:2'], '--sample = 0: out of range'),
    (['--sample', '2', '--seed', '-1', '--vary', 'load.slide.mass=1:2'],
     '--seed = -1: out of range'),
    (['--vary', 'load.slide.mass=1:2:2', '--vary', 'load.slide.mass=1:2:2'], 'given twice'),
    (['--vary', 'load.slide.mass=1:2:400', '--vary', 'load.coupling.ratio=1:2:400'],
     'the grid has 160000 parameter sets: at most 100000'),
    ([], 'nothing to vary'),
    (['--sets', 'x.csv', '--vary', 'load.slide.mass=1:2:2'], 'no --vary'),
    (['--workers', '0', '--vary', 'load.slide.mass=1:2:2'], '--workers = 0: out of range'),
    (['--cluster', 'host:8786', '--vary', 'load.slide.mass=1:2:2'], 'expected a scheduler'),
])
def test_a_bad_design_is_one_line_and_nothing_is_written(tmp_path, capsys, argv, says):
    line = error_line(capsys, ['study', *argv, '--out', str(tmp_path / 'out')])
    assert says in line, line
    assert os.listdir(tmp_path) == []


def test_a_set_whose_machine_is_refused_stops_the_study_before_it_starts(tmp_path, capsys,
                                                                         monkeypatch):
    ran = []
    monkeypatch.setattr(study, 'run_set', lambda *a: ran.append(a))
    out = ['--out', str(tmp_path / 'out')]
    # Each frequency is within its range (0, 1000] Hz; 600 Hz is above the exchange's Nyquist.
    line = error_line(capsys, ['study', '--set', 'controller.demand.profile=sine', '--vary',
                               'controller.demand.frequency=100:600:3', *out])
    assert line == ('axis-sim: error: set 2 (controller.demand.frequency=600.0): '
                    'controller.demand.frequency = 600.0: must be below 500 Hz, the Nyquist '
                    'frequency of run.exchange_period = 0.001 s (sine profile)')
    # A direct coupling needs ratio 1: the machine refuses the pair, not either value.
    sets = tmp_path / 'sets.csv'
    sets.write_text('load.coupling.kind,load.coupling.ratio\nbelt,1.5\ndirect,1\ndirect,1.5\n')
    line = error_line(capsys, ['study', '--sets', str(sets), *out])
    assert line.startswith(f'axis-sim: error: --sets {sets}: line 4 (load.coupling.kind=direct, '
                           'load.coupling.ratio=1.5): load.coupling'), line
    assert ran == [] and sorted(os.listdir(tmp_path)) == ['sets.csv']


def test_an_interrupted_study_leaves_nothing(tmp_path, capsys, monkeypatch):
    real = study.run_together
    calls = []

    def interrupted(machines, built):
        calls.append(machines)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(machines, built)
    monkeypatch.setattr(study, 'run_together', interrupted)
    monkeypatch.setattr(study, 'BATCH_SETS', 2)
    assert cli.main(['study', '--vary', 'load.slide.mass=200:500:4', '--duration', '0.05',
                     '--out', str(tmp_path / 'out')]) == 130
    assert len(calls) == 2 and os.listdir(tmp_path) == []


def test_an_earlier_study_is_replaced_only_with_force(tmp_path, capsys):
    out = str(tmp_path / 'out')
    argv = ['study', '--vary', 'load.slide.mass=200:500:2', '--duration', '0.05', '--out', out,
            '--quiet']
    assert cli.main(argv) == 0
    assert 'already exists' in error_line(capsys, argv)
    assert cli.main([*argv, '--force']) == 0
    (tmp_path / 'out' / 'mine.txt').write_text('not axis-sim')
    assert 'mine.txt' in error_line(capsys, [*argv, '--force'])
    assert (tmp_path / 'out' / 'mine.txt').exists()


def test_the_progress_bar_counts_sets(tmp_path, capsys):
    assert cli.main(['study', '--vary', 'load.slide.mass=200:500:3', '--duration', '0.05',
                     '--out', str(tmp_path / 'out'), '--progress']) == 0
    captured = capsys.readouterr()
    assert '3/3' in captured.err and 'set' in captured.err
    assert captured.out.startswith('3 sets (grid, local) in ')


def peak_memory_of_a_set(duration: float) -> int:
    base = Machine.default().with_overrides([f'run.duration={duration!r}'])
    tracemalloc.start()
    try:
        row = study.run_set(base, {'load.slide.mass': 300.0})
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
        assert row['steps'] == round(duration * 1000)


def test_a_set_keeps_no_trace_whatever_its_length():
    # A Trace of every output grows by 8 bytes an output a step (2.3 MB from 1 s to 6 s);
    # the metrics are accumulated a chunk at a time, so the peak is that of a chunk.
    study.run_set(Machine.default().with_overrides(['run.duration=0.05']), {})  # imports
    growth = peak_memory_of_a_set(6.0) - peak_memory_of_a_set(1.0)
    outputs = sum(len(m.OUTPUTS) for m in Machine.default().build_modules())
    assert growth < 0.1 * 5000 * outputs * 8, growth


def test_batched_rows_are_the_one_run_per_set_rows_and_a_compliant_set_runs_alone(
        tmp_path, capsys):
    # The batch path against the per-set path (each set alone on the pure scheduler),
    # saturating sets among them; the compliant sets, which the batch scheduler does not
    # run, are run alone and said so.
    out = tmp_path / 'mixed'
    capsys.readouterr()
    assert cli.main(['study', '--vary', 'load.compliance.kind=rigid,axial', '--vary',
                     'drive.amplifier.current_limit=4.0,12.0,30.0', '--duration', '0.15',
                     '--out', str(out)]) == 0
    said = capsys.readouterr().out
    assert ("3 of them one at a time on the pure scheduler: the batch scheduler runs the "
            "rigid axis without a cut, not load.compliance.kind = 'axial'") in said
    assert json.loads((out / 'study.json').read_text())['sets_run_alone'] == 3
    table = pq.read_table(out / 'study.parquet').to_pylist()
    base = Machine.default().with_overrides(['run.duration=0.15'])
    for row in table:
        values = {k: row[k] for k in ('load.compliance.kind', 'drive.amplifier.current_limit')}
        expected = study.run_set(base, values)
        got = {k: row[k] for k in expected}
        if values['load.compliance.kind'] == 'axial':
            assert got == expected            # the same path: bit for bit
        else:
            assert same_metrics(got, expected)
    assert table[0]['peak_current_a'] == pytest.approx(4.0, rel=0.05)   # at its limit


@pytest.mark.parametrize('values', [
    {'load.slide.mass': 250.0, 'controller.position_controller.pot_setting': 7.5},
    {'run.duration': 0.3, 'drive.encoder.counts_per_rev': 4096},
    {'drive.encoder.quantised': False, 'controller.demand.profile': 'sine'},
    {'load.compliance.kind': 'axial', 'load.slide.mass': 400.0},
])
def test_the_checked_sets_machine_is_the_one_set_gives(values):
    # run_batch builds the machines of checked sets directly (checked_machine); each
    # must be the machine --set gives (machine_for: the YAML text round trip).
    base = Machine.default().with_overrides(['load.coupling.ratio=2.0'])
    assert study.checked_machine(base, values) == study.machine_for(base, values)


def test_a_batch_holds_one_chunk_of_the_metrics_signals_at_a_time(monkeypatch):
    # What a batched study holds of its runs: the chunk its metrics take, of the metrics'
    # signals only and at most CHUNK_VALUES values whatever the runs' length.
    monkeypatch.setattr(study, 'CHUNK_VALUES', 4 * len(SIGNALS) * 150)
    seen = []
    real = BatchMetrics.add

    def add(self, chunk):
        seen.append({name: a.shape for m, names in chunk.outputs.items()
                     for name, a in ((f'{m}.{n}', a) for n, a in names.items())})
        real(self, chunk)
    monkeypatch.setattr(BatchMetrics, 'add', add)
    sets = [{'load.slide.mass': m} for m in (220.0, 310.0, 480.0, 390.0)]
    rows = study.run_batch(Machine.default().with_overrides(['run.duration=0.7']), sets)
    assert [r['steps'] for r in rows] == [700] * 4
    assert [set(shapes) for shapes in seen] == [set(SIGNALS)] * 5
    assert [{shape for shape in shapes.values()} for shapes in seen] == [
        {(4, 150)}] * 4 + [{(4, 101)}]
