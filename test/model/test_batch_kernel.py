# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The batch scheduler's compiled step (model/kernel.py): traced from the modules' code.

Independent truth: the numpy engine (the modules' code run on the stacked rows) and the
single runs (test_batch.py compares every row with its single run bit for bit).
"""

import numpy as np
import pytest
from test_batch import run_batch

from axis_drive_ros.model import kernel
from axis_drive_ros.model.batch import BatchScheduler, CompiledStep
from axis_drive_ros.model.friction import stribeck
from axis_drive_ros.model.machine import Machine

COMPILER = pytest.mark.skipif(kernel.compiler() is None,
                              reason='no C compiler: the numpy engine runs')
RECORD = ['drive.current', 'drive.current_demand', 'load.torque_slideway_friction']


@pytest.fixture(scope='module')
def machines():
    base = Machine.default().with_overrides(['run.duration=0.1'])
    return [base.with_overrides([f'load.slide.mass={m}', 'drive.amplifier.current_limit=3.0'])
            for m in (200.0, 350.0, 500.0)]


@COMPILER
def test_the_compiled_step_is_the_traced_operations_of_the_components(machines):
    scheduler = BatchScheduler(machines)
    step = scheduler.compiled_step(scheduler._recorded(RECORD))
    assert isinstance(step, CompiledStep)
    # The slideway's Stribeck curve, from friction.stribeck's source: its exp and tanh.
    assert 'exp(' in step.text and 'tanh(' in step.text
    # Only what the recorded outputs and the next state need: fewer operations.
    everything = scheduler.compiled_step(scheduler._recorded(None))
    assert step.text.count('const ') < everything.text.count('const ')


@COMPILER
def test_recording_some_outputs_gives_them_as_recording_all_does(machines):
    some, _ = run_batch(machines, record=RECORD)
    every, _ = run_batch(machines)
    numpy_rows, _ = run_batch(machines, record=RECORD, engine='numpy')
    for a, b, c in zip(some, every, numpy_rows):
        for name in ('current', 'torque_slideway_friction'):
            np.testing.assert_array_equal(a[name], b[name])
            np.testing.assert_allclose(a[name], c[name], rtol=1e-12,
                                       atol=1e-12 * np.max(np.abs(c[name])))
    # The rows saturate (the demand clamped at K_cs i_max = 1.5 V): the drive's sub-steps
    # (numpy) took over some of their steps.
    assert all(np.max(np.abs(r['current_demand'])) == 1.5 for r in some)


def test_a_branch_on_a_row_value_is_not_traced():
    graph = kernel.Graph(3)
    v = graph.input()
    with pytest.raises(kernel.TraceError, match='branches'):
        stribeck(v, 1.0, 1.0, 1.0, 1.0, 1.0) if v > 0 else None


def test_without_a_c_compiler_the_numpy_engine_runs_the_rows(machines, monkeypatch):
    monkeypatch.setenv('CC', 'no-such-compiler-axis-sim')
    scheduler = BatchScheduler(machines)
    assert scheduler.compiled_step(scheduler._recorded(RECORD)) is None
    assert kernel.engine() == 'numpy'   # study.json's step_engine
    rows, _ = run_batch(machines, record=RECORD)
    numpy_rows, _ = run_batch(machines, record=RECORD, engine='numpy')
    for a, b in zip(rows, numpy_rows):
        np.testing.assert_array_equal(a['current'], b['current'])


@pytest.fixture
def fresh_kernels():
    kernel.compiled.cache_clear()   # each $CC below compiles its own
    yield
    kernel.compiled.cache_clear()


@COMPILER
def test_cc_with_arguments_compiles_and_a_cc_that_writes_no_library_runs_numpy(
        machines, monkeypatch, fresh_kernels):
    cc = kernel.compiler()[0]
    for value, command in (('', [cc]), (f'{cc} -O0', [cc, '-O0']),
                           (f'"{cc}" -O1 -g0', [cc, '-O1', '-g0'])):
        monkeypatch.setenv('CC', value)
        assert kernel.compiler() == command
        kernel.compiled.cache_clear()
        scheduler = BatchScheduler(machines)
        assert scheduler.compiled_step(scheduler._recorded(RECORD)) is not None, value
    monkeypatch.setenv('CC', '/bin/true')   # exits 0, no step.so: ctypes cannot load it
    kernel.compiled.cache_clear()
    scheduler = BatchScheduler(machines)
    assert scheduler.compiled_step(scheduler._recorded(RECORD)) is None
    assert kernel.engine() == 'numpy'   # study.json's step_engine
    numpy_rows, _ = run_batch(machines, record=RECORD)
    monkeypatch.setenv('CC', "'unclosed")
    assert kernel.compiler() is None
    monkeypatch.delenv('CC')
    kernel.compiled.cache_clear()
    compiled_rows, _ = run_batch(machines, record=RECORD)
    assert kernel.engine() == 'compiled'
    for numpy_row, compiled_row in zip(numpy_rows, compiled_rows):
        assert numpy_row.keys() == compiled_row.keys()
        for name, values in compiled_row.items():
            np.testing.assert_allclose(numpy_row[name], values, rtol=1e-12, atol=1e-12)


def run_traced(x, expressions):
    """``expressions(v)`` of the rows ``x`` traced, written out as C, compiled and run."""
    graph = kernel.Graph(len(x))
    v = graph.input()
    outputs = [graph.operand(e) for e in expressions(v)]
    text, numbers = kernel.source(graph, [v.index], [], [], outputs)
    function = kernel.compiled(text)
    numbers = np.append(numbers, 0.0)
    arrays = np.array(graph.arrays, dtype=float) if graph.arrays else np.zeros((1, len(x)))
    a, b = np.array(x, dtype=float), np.zeros(len(x))
    recorded = np.zeros((len(outputs), len(x)))
    demand, which = np.zeros(3), np.zeros(len(x), dtype=np.int_)
    assert function(len(x), 0, 1, 0, 1, a.ctypes.data, b.ctypes.data, numbers.ctypes.data,
                    arrays.ctypes.data, recorded.ctypes.data, demand.ctypes.data,
                    which.ctypes.data, 1) == 1
    return recorded


@COMPILER
def test_pythons_operators_on_a_tracer_compile_to_numpys_values():
    # The traced code's abs(), -, ~, & and | and the reflected operators, against numpy
    # applying the same operators to the rows.
    x = np.array([-2.5, -0.0, 0.0, 0.75, 3.0])
    per_row = np.array([1.0, 2.0, -1.0, 0.5, 4.0])

    def expressions(v):
        return [abs(v), -v, +v, ~(v > 0.0), (v > -1.0) & (v < 1.0), (v < -1.0) | (v > 1.0),
                2.0 - v, 3.0 / (v + 4.0), 2.0 ** v, v ** 2.0, per_row * v, v >= 0.75,
                v <= 0.0, v == 0.0, v != 0.0]
    expected = [np.asarray(e, dtype=float) for e in expressions(x)]
    got = run_traced(x, expressions)
    for n, (g, e) in enumerate(zip(got, expected)):
        assert np.array_equal(g, e) and np.array_equal(np.signbit(g), np.signbit(e)), n


@COMPILER
def test_boolean_constants_and_a_where_of_truths_compile_to_numpys_values():
    x = np.array([-2.5, -0.0, 0.0, 0.75, 3.0])

    def expressions(v):
        return [(v > 0.0) & True, np.where(v > 0.0, True, False) & (v < 1.0),
                np.where(v < 0.0, v < -1.0, v > 1.0) | False]
    got = run_traced(x, expressions)
    assert got.tolist() == [[0, 0, 0, 1, 1], [0, 0, 0, 1, 0], [1, 0, 0, 0, 1]]


@COMPILER
def test_a_state_component_that_never_changes_is_a_number_of_the_step_not_its_input(machines):
    scheduler = BatchScheduler(machines)
    step = scheduler.compiled_step(scheduler._recorded(RECORD))
    load = scheduler.names.index('load')
    reflected_inertia = 0   # the rigid load's, each set's own, the same at every step
    assert (load, reflected_inertia) in step.constant
    assert (load, reflected_inertia) not in [(i, j) for i, j, _ in step.slots]
