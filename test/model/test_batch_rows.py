# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The batch scheduler's rows in short runs (model/batch.py, model/kernel.py).

Independent truth: each set's single run (``scheduler.simulate``).  Sixty steps, so that
the mutation pass can run these per mutant; test_batch.py runs longer and more sets.
The sets reach the current limit, the voltage limit and the slideway's sticking, and
two share their demand, so that the demand table has fewer demands than rows.
"""

import math
import os
import subprocess
import sys

import numpy as np
import pytest

from axis_drive_ros.model import batch, kernel
from axis_drive_ros.model.batch import BatchScheduler
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate

COMPILER = pytest.mark.skipif(kernel.compiler() is None,
                              reason='no C compiler: the numpy engine runs')
SETS = [['drive.amplifier.current_limit=4.0'],
        ['drive.amplifier.bridge_voltage=12.0'],
        ['controller.demand.peak_velocity=0.001'],
        ['load.slide.mass=300.0'],
        ['drive.preamplifier.gain=4e6', 'drive.amplifier.current_limit=10.0',
         'load.slide.mass=450.0']]


@pytest.fixture(scope='module')
def sets():
    base = Machine.default().with_overrides(['run.duration=0.06'])
    machines = [base.with_overrides(s) for s in SETS]
    return machines, [simulate(m) for m in machines]


def batch_rows(machines, chunk, engine='compiled', record=None):
    chunks = []
    BatchScheduler(machines, engine=engine).run(chunks.append, record=record, chunk=chunk)
    return chunks, [{(m, n): np.concatenate([c.outputs[m][n][r] for c in chunks])
                     for m in chunks[0].outputs for n in chunks[0].outputs[m]}
                    for r in range(len(machines))]


def every_signal(trace):
    return {(m, n): v for m, names in trace.outputs.items() for n, v in names.items()}


SHORT_SETS = [['drive.amplifier.current_limit=1.0', 'drive.preamplifier.gain=4e6'],
              ['drive.amplifier.bridge_voltage=3.0', 'drive.preamplifier.gain=4e6'],
              ['controller.demand.peak_velocity=0.001'],
              ['load.slide.mass=300.0']]


def c_library_functions(monkeypatch):
    """The numpy engine on math's exp, tanh and pow: the scalar code's bits."""
    functions = batch.backend_names('numpy')['math']
    for name, scalar in (('exp', math.exp), ('tanh', math.tanh), ('pow', math.pow)):
        monkeypatch.setattr(functions, name, np.vectorize(scalar, otypes=[float]))


def test_twenty_steps_at_both_limits_are_the_single_runs_bit_for_bit_on_both_engines(
        monkeypatch):
    base = Machine.default().with_overrides([
        'run.duration=0.02', 'controller.demand.start_time=0.0',
        'controller.demand.acceleration=20.0'])
    machines = [base.with_overrides(s) for s in SHORT_SETS]
    singles = [simulate(m) for m in machines]
    amp = [m['drive.amplifier'] for m in machines]
    assert np.sum(np.abs(singles[0]['drive.current_demand'])
                  >= amp[0].current_sense_gain * amp[0].current_limit) > 10
    assert np.sum(np.abs(singles[1]['drive.voltage']) >= amp[1].bridge_voltage) > 10
    for engine in ['numpy'] + ['compiled'] * (kernel.compiler() is not None):
        with monkeypatch.context() as patch:
            if engine == 'numpy':
                c_library_functions(patch)
            _, rows = batch_rows(machines, 3, engine=engine)
        for r, (single, row) in enumerate(zip(singles, rows)):
            assert row.keys() == every_signal(single).keys()
            for key, values in every_signal(single).items():
                assert np.array_equal(row[key], values), (engine, r, key)


def test_the_sets_reach_both_limits_and_stick(sets):
    machines, singles = sets
    amp = [m['drive.amplifier'] for m in machines]
    current = [np.max(np.abs(s['drive.current_demand'])) >= a.current_sense_gain * a.current_limit
               for a, s in zip(amp, singles)]
    voltage = [np.max(np.abs(s['drive.voltage'])) >= a.bridge_voltage
               for a, s in zip(amp, singles)]
    assert current[0] and current[4] and voltage[1]
    assert not current[3] and not voltage[3]
    assert np.max(np.abs(singles[2]['load.slide_speed'])) < machines[2][
        'load.slide'].stribeck_velocity


@COMPILER
def test_compiled_rows_in_chunks_of_seven_are_the_single_runs_bit_for_bit(sets):
    machines, singles = sets
    chunks, rows = batch_rows(machines, 7)
    assert [c.first_step for c in chunks] == list(range(0, 61, 7))
    assert [len(c) for c in chunks] == [7] * 8 + [5] and chunks[0].rows == len(machines)
    for r, (single, row) in enumerate(zip(singles, rows)):
        assert row.keys() == every_signal(single).keys()
        for key, values in every_signal(single).items():
            assert np.array_equal(row[key], values), (r, key)
    part = chunks[3].row(4)
    assert part.first_step == 21
    assert np.array_equal(part['drive.current'], singles[4]['drive.current'][21:28])
    assert np.array_equal(chunks[3]['load.slide_speed'][4], singles[4]['load.slide_speed'][21:28])


def test_simulate_batch_is_the_schedulers_run(sets):
    machines, singles = sets
    chunks = []
    batch.simulate_batch(machines, chunks.append, ['drive.current', 'load.slide_speed'], 11)
    assert [c.first_step for c in chunks] == list(range(0, 61, 11))
    assert [list(names) for names in chunks[0].outputs.values()] == [['current'],
                                                                     ['slide_speed']]
    for r, single in enumerate(singles):
        for name in ('drive.current', 'load.slide_speed'):
            np.testing.assert_allclose(np.concatenate([c[name][r] for c in chunks]),
                                       single[name], rtol=1e-12, atol=1e-15)


def test_the_cores_are_those_this_process_may_run_on():
    # nproc obeys OMP_NUM_THREADS and OMP_THREAD_LIMIT, cores() the affinity alone.
    env = {k: v for k, v in os.environ.items() if k not in ('OMP_NUM_THREADS',
                                                            'OMP_THREAD_LIMIT')}
    assert batch.cores() == int(subprocess.run(['nproc'], capture_output=True, text=True,
                                               check=True, env=env).stdout)
    pinned = subprocess.run(['taskset', '-c', '0', sys.executable, '-c',
                             'from axis_drive_ros.model.batch import cores; print(cores())'],
                            capture_output=True, text=True, check=True, env=env)
    assert pinned.stdout == '1\n'


@COMPILER
def test_compiled_rows_of_some_outputs_in_one_chunk_are_the_single_runs_bit_for_bit(sets):
    machines, singles = sets
    record = ['load.slide_position', 'drive.current', 'load.reaction_torque']
    chunks, rows = batch_rows(machines, 1000, record=record)
    assert len(chunks) == 1 and list(chunks[0].outputs['load']) == ['slide_position',
                                                                    'reaction_torque']
    for single, row in zip(singles, rows):
        for name in record:
            module, signal = name.split('.')
            assert np.array_equal(row[module, signal], single[name]), name


def test_numpy_rows_with_the_c_librarys_functions_are_the_single_runs_bit_for_bit(
        sets, monkeypatch):
    c_library_functions(monkeypatch)
    machines, singles = sets
    _, rows = batch_rows(machines, 13, engine='numpy')
    for r, (single, row) in enumerate(zip(singles, rows)):
        assert row.keys() == every_signal(single).keys()
        for key, values in every_signal(single).items():
            assert np.array_equal(row[key], values), (r, key)


def test_numpy_rows_are_the_single_runs_to_1e_12(sets):
    machines, singles = sets
    _, rows = batch_rows(machines, 1000, engine='numpy')
    for single, row in zip(singles, rows):
        for key, values in every_signal(single).items():
            np.testing.assert_allclose(row[key], values, rtol=1e-12,
                                       atol=1e-12 * np.max(np.abs(values)), err_msg=str(key))


def test_numpy_rows_past_the_first_1024_steps_of_demand_are_the_single_runs_bit_for_bit(
        monkeypatch):
    # The numpy engine reads each row's demand from tables of 1024 steps (_BatchDemand):
    # a sine, so that every step's demand differs; two of the sets share theirs.
    base = Machine.default().with_overrides(['run.duration=1.1',
                                             'controller.demand.profile=sine'])
    machines = [base.with_overrides(s) for s in (
        ['controller.demand.peak_velocity=0.1'],
        ['controller.demand.peak_velocity=0.1', 'load.slide.mass=300.0'],
        ['controller.demand.peak_velocity=0.05'])]
    singles = [simulate(m) for m in machines]
    c_library_functions(monkeypatch)
    for rows in (machines, machines[:2]):   # two distinct demands, then one
        _, batched = batch_rows(rows, 1000, engine='numpy')
        for r, (single, row) in enumerate(zip(singles, batched)):
            for name in ('controller.demand_position', 'drive.current', 'load.slide_position'):
                module, signal = name.split('.')
                assert np.array_equal(row[module, signal], single[name]), (len(rows), r, name)


def built_per_set(machines, monkeypatch):
    """build_stacked's modules and, per module, the sets' own builds it made of them."""
    calls = []
    build = Machine.build
    monkeypatch.setattr(Machine, 'build', lambda self, name, made=None: calls.append(
        (any(self is m for m in machines), name)) or build(self, name, made))
    modules = batch.build_stacked(machines)
    return modules, {name: sum(own and n == name for own, n in calls)
                     for name in ('controller', 'drive', 'load')}


def test_the_modules_are_built_once_from_the_stacked_parameters(monkeypatch):
    # The constructors' arithmetic on the sets' masses and gains is +, -, *, /: correctly
    # rounded, so each module is built once for all sets; the bearings' pitch_diameter ** 3
    # is numpy's power, not C's: the load is each set's build.
    base = Machine.default()
    plain = [base.with_overrides([f'load.slide.mass={m}',
                                  f'controller.position_controller.pot_setting={p}'])
             for m, p in ((200.0, 4.0), (300.0, 5.0), (450.0, 7.5))]
    modules, per_set = built_per_set(plain, monkeypatch)
    assert per_set == {'controller': 0, 'drive': 0, 'load': 0}
    assert np.array_equal(modules[2].reflected_inertia,
                          [m.build('load').reflected_inertia for m in plain])
    powered = [m.with_overrides([f'load.bearings.pitch_diameter={d}'])
               for m, d in zip(plain, (30.0, 40.0, 55.0))]
    _, per_set = built_per_set(powered, monkeypatch)
    assert per_set == {'controller': 0, 'drive': 0, 'load': 3}


def test_a_name_with_a_further_dot_is_an_unknown_output_as_in_the_single_run(sets):
    machines, singles = sets
    chunks = []
    batch.simulate_batch(machines, chunks.append, ['drive.current'])
    for trace in (singles[0], chunks[0]):
        with pytest.raises(KeyError):
            trace['drive.current.x']


@COMPILER
def test_compiled_rows_in_chunks_that_divide_the_steps_end_with_the_last_step_alone(sets):
    machines, singles = sets
    chunks, rows = batch_rows(machines, 20)
    assert [(c.first_step, len(c)) for c in chunks] == [(0, 20), (20, 20), (40, 20), (60, 1)]
    for r, (single, row) in enumerate(zip(singles, rows)):
        for key, values in every_signal(single).items():
            assert np.array_equal(row[key], values), (r, key)


def test_sets_of_other_run_settings_are_refused_saying_to_batch_them_separately():
    base = Machine.default()
    with pytest.raises(batch.BatchError) as err:
        BatchScheduler([base.with_overrides(['run.duration=0.06']),
                        base.with_overrides(['run.duration=0.07'])])
    assert str(err.value) == ('the sets differ in structure (the run settings): '
                              'batch them separately (structure_key)')
