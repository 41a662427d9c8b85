# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The batch scheduler (model/batch.py): every row against the same machine run alone.

Independent truth: the pure scheduler's single run (``scheduler.simulate``, itself checked
against the stiff-solver reference) of each set.  The sets vary the mass, gains, limits,
friction and demand, so that some rows saturate the amplifier (sub-steps, every halving
depth) and some stick in the slideway friction; the run of each row is checked to do so.
"""

import math
import types

import numpy as np
import pytest

from axis_drive_ros.model import batch, kernel
from axis_drive_ros.model.batch import BatchError, BatchScheduler, structure_key
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate

DURATION = 0.25
SATURATING = [  # a low current limit or bridge voltage, a high gain: the limits are reached
    ['drive.amplifier.current_limit=4.0'],
    ['drive.amplifier.current_limit=8.0', 'load.slide.mass=500.0'],
    ['drive.amplifier.bridge_voltage=30.0'],
    ['drive.amplifier.bridge_voltage=45.0', 'controller.demand.peak_velocity=0.3'],
    ['controller.position_controller.pot_setting=40.0', 'drive.amplifier.current_limit=6.0'],
    ['drive.preamplifier.gain=4e6', 'drive.amplifier.current_limit=10.0'],
]
STICKING = [  # a crawl below the Stribeck velocity, or friction the drive cannot break
    ['controller.demand.peak_velocity=0.001'],
    ['controller.demand.peak_velocity=0.0015', 'load.slide.friction_coefficient=0.08'],
    ['load.slide.friction_coefficient=0.9', 'load.slide.mass=2000.0',
     'drive.amplifier.current_limit=2.0'],
    ['controller.demand.peak_velocity=0.0005', 'load.slide.stribeck_velocity=0.004'],
]


def varied(count, seed=5):
    rng = np.random.default_rng(seed)
    sets = []
    for _ in range(count):
        sets.append([f'load.slide.mass={rng.uniform(150, 600)!r}',
                     f'controller.position_controller.pot_setting={rng.uniform(3, 9)!r}',
                     f'drive.motor.torque_constant={rng.uniform(0.4, 1.0)!r}',
                     f'load.slide.friction_coefficient={rng.uniform(0.002, 0.05)!r}',
                     f'load.ballscrew.preload_drag={rng.uniform(0.05, 0.4)!r}',
                     f'controller.demand.peak_velocity={rng.uniform(0.05, 0.25)!r}'])
    return sets


SETS = SATURATING + STICKING + varied(22)


def machines(sets, extra=()):
    base = Machine.default().with_overrides([f'run.duration={DURATION}', *extra])
    return [base.with_overrides(s) for s in sets]


def run_batch(ms, chunk=97, engine='compiled', record=None):
    """Every row's Trace of the whole run, from a batch run in (odd) chunks."""
    chunks = []
    BatchScheduler(ms, engine=engine).run(chunks.append, record=record, chunk=chunk)
    return [{name: np.concatenate([c.outputs[m][name][r] for c in chunks])
             for m in chunks[0].outputs for name in chunks[0].outputs[m]}
            for r in range(len(ms))], chunks


@pytest.fixture(scope='module')
def rows():
    ms = machines(SETS)
    singles = [simulate(m) for m in ms]
    batched, chunks = run_batch(ms)
    return ms, singles, batched, chunks


def signals(trace):
    return {name: values for m in trace.outputs.values() for name, values in m.items()}


def test_every_row_is_its_single_run_to_1e_12_on_every_signal(rows):
    ms, singles, batched, _ = rows
    for r, (single, row) in enumerate(zip(singles, batched)):
        expected = signals(single)
        assert set(row) == set(expected)
        for name, values in expected.items():
            scale = np.max(np.abs(values))
            np.testing.assert_allclose(row[name], values, rtol=1e-12, atol=1e-12 * scale,
                                       err_msg=f'set {r} ({SETS[r]}): {name}')


def test_the_rows_saturate_and_stick_where_they_are_meant_to(rows):
    ms, singles, _, _ = rows
    for r, (m, single) in enumerate(zip(ms, singles)):
        amp = m['drive.amplifier']
        limit = amp.current_sense_gain * amp.current_limit
        saturated = (np.max(np.abs(single['drive.current_demand'])) >= limit
                     or np.max(np.abs(single['drive.voltage'])) >= amp.bridge_voltage)
        if r < len(SATURATING):
            assert saturated, r
        elif r < len(SATURATING) + len(STICKING):
            speed = np.abs(single['load.slide_speed'])
            assert np.max(speed) < m['load.slide'].stribeck_velocity, r
        else:
            assert not saturated, r


@pytest.mark.skipif(kernel.compiler() is None, reason='no C compiler: the numpy engine runs')
def test_the_compiled_rows_are_the_single_runs_bit_for_bit(rows):
    # The compiled step (model/kernel.py) is the components' operations in their order,
    # on the C library's exp, tanh and pow: the scalar code's.
    ms, singles, batched, _ = rows
    for r, (single, row) in enumerate(zip(singles, batched)):
        for name, values in signals(single).items():
            np.testing.assert_array_equal(row[name], values, err_msg=f'set {r}: {name}')


def test_with_the_c_librarys_exp_tanh_and_pow_the_numpy_rows_are_the_single_runs_bit_for_bit(
        rows, monkeypatch):
    # The numpy engine's one difference: numpy's SIMD exp, tanh and power round some
    # arguments to the neighbouring double.  With the C library's (math's), none.
    functions = batch.backend_names('numpy')['math']
    for name, scalar in (('exp', math.exp), ('tanh', math.tanh), ('pow', math.pow)):
        monkeypatch.setattr(functions, name, np.vectorize(scalar, otypes=[float]))
    ms, singles, _, _ = rows
    batched, _ = run_batch(ms, chunk=1000, engine='numpy')
    for r, (single, row) in enumerate(zip(singles, batched)):
        for name, values in signals(single).items():
            np.testing.assert_array_equal(row[name], values, err_msg=f'set {r}: {name}')


def test_the_rows_linear_systems_at_once_are_each_rows_own_bit_for_bit(rows):
    ms = rows[0]
    drive = BatchScheduler(ms).drive
    own_drives = [m.build_drive() for m in ms]
    for mode in [(i, v) for i in (-1, 0, 1) for v in (-1, 0, 1)]:
        a, b = batch.rows_linear_system(drive.stacked, drive.inertia, mode)
        for r, (own, inertia) in enumerate(zip(own_drives, drive.inertia)):
            a_own, b_own = own.linear_system(float(inertia), mode)
            assert np.array_equal(a[r], a_own) and np.array_equal(b[r], b_own), (mode, r)
    some = np.array([3, 7, 20])   # a few rows of the batch: those rows' systems
    a, _ = batch.rows_linear_system(batch.restrict(drive.stacked, some, len(ms)),
                                    drive.inertia[some], (1, 0))
    assert all(np.array_equal(a[n], own_drives[r].linear_system(float(drive.inertia[r]),
                                                                (1, 0))[0])
               for n, r in enumerate(some))


def same_stacked(a, b, size, seen=None):
    """Whether two stacked objects hold the same values for every row, attribute by attribute."""
    seen = set() if seen is None else seen
    if (id(a), id(b)) in seen:
        return True
    seen.add((id(a), id(b)))
    if isinstance(a, types.MethodType):
        return a.__func__ is b.__func__ and same_stacked(a.__self__, b.__self__, size, seen)
    if isinstance(a, (np.ndarray, float, int)) and not isinstance(a, bool):
        return np.array_equal(np.broadcast_to(a, (size,)), np.broadcast_to(b, (size,)))
    if isinstance(a, (tuple, list)):
        return len(a) == len(b) and all(same_stacked(x, y, size, seen) for x, y in zip(a, b))
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(same_stacked(a[k], b[k], size, seen) for k in a)
    if hasattr(a, '__dict__') and type(a).__module__.startswith('axis_drive_ros'):
        return type(a) is type(b) and vars(a).keys() == vars(b).keys() and all(
            same_stacked(v, vars(b)[n], size, seen) for n, v in vars(a).items())
    return type(a) is type(b) and (callable(a) or a == b)


def test_the_modules_built_once_from_stacked_parameters_are_each_sets_build(rows):
    ms = rows[0]
    at_once = batch.build_stacked(ms)
    assert at_once is not None   # the fixture's batch ran on them
    each = [batch.stack([m.build_modules()[i] for m in ms]) for i in range(len(at_once))]
    assert all(same_stacked(a, b, len(ms)) for a, b in zip(at_once, each))
    mutant = [m.with_overrides(['load.slide.mass=321.0']) for m in ms[:1]] + list(ms[1:])
    each = [batch.stack([m.build_modules()[i] for m in mutant]) for i in range(len(at_once))]
    assert not all(same_stacked(a, b, len(ms)) for a, b in zip(at_once, each))


def test_a_row_does_not_depend_on_the_others_in_its_batch(rows):
    ms, _, batched, _ = rows
    alone, _ = run_batch([ms[3]])
    pair, _ = run_batch([ms[0], ms[3]])
    for name, values in batched[3].items():
        np.testing.assert_array_equal(alone[0][name], values, err_msg=name)
        np.testing.assert_array_equal(pair[1][name], values, err_msg=name)


def test_chunks_are_consecutive_and_a_row_is_a_trace(rows):
    ms, singles, _, chunks = rows
    assert [c.first_step for c in chunks] == list(range(0, ms[0].run.steps + 1, 97))
    assert sum(len(c) for c in chunks) == len(singles[0])
    first = chunks[1].row(2)
    np.testing.assert_array_equal(first.time, singles[2].time[97:194])


def test_other_switches_batch_as_a_group_of_their_own():
    extra = ['drive.encoder.quantised=false', 'load.bearings.enabled=false',
             'controller.demand.profile=sine']
    sets = varied(3, seed=9) + [['load.slide.variable_friction=false']]
    ms = machines(sets, extra)
    assert len({structure_key(m) for m in ms}) == 2
    with pytest.raises(BatchError, match='differ in structure'):
        BatchScheduler(ms)
    batched, _ = run_batch(ms[:3])
    for m, row in zip(ms[:3], batched):
        for name, values in signals(simulate(m)).items():
            scale = np.max(np.abs(values))
            np.testing.assert_allclose(row[name], values, rtol=1e-12, atol=1e-12 * scale,
                                       err_msg=name)


@pytest.mark.parametrize('setting, says', [
    ('load.compliance.kind=axial', "kind = 'axial'"),
    ('cutting_force.cutting.profile=step', 'cutting force profile'),
])
def test_what_it_does_not_batch_is_refused_in_one_line(setting, says):
    with pytest.raises(BatchError, match=says) as err:
        BatchScheduler(machines([[setting]]))
    assert '\n' not in str(err.value)


def test_a_vertical_axis_whose_weight_varies_batches_row_by_row():
    # The weight (mass - counterweight) g is a number per row: one row carries none.
    sets = [['load.slide.mass=200.0'], ['load.slide.mass=400.0'],
            ['load.slide.mass=300.0', 'load.slide.counterweight_mass=300.0'],
            ['load.slide.mass=250.0', 'load.slide.counterweight_mass=100.0']]
    ms = machines(sets, ['load.slide.gravity=negative', 'run.duration=0.1'])
    batched, _ = run_batch(ms)
    for m, row in zip(ms, batched):
        for name, values in signals(simulate(m)).items():
            scale = np.max(np.abs(values))
            np.testing.assert_allclose(row[name], values, rtol=1e-12, atol=1e-12 * scale,
                                       err_msg=name)
    assert np.ptp(batched[0]['torque_weight']) == 0 < batched[0]['torque_weight'][0]


@pytest.mark.skipif(kernel.compiler() is None, reason='no C compiler: the numpy engine runs')
def test_a_parameter_a_constructor_raises_to_a_power_gives_each_rows_own_bits():
    # numpy's power (and exp, log, tanh) on the sets' values is not C's pow: the bearings'
    # ``pitch_diameter ** 3`` on them gave some rows a neighbouring double (ed224be).
    rng = np.random.default_rng(11)
    sets = [[f'load.bearings.pitch_diameter={rng.uniform(20, 80)!r}',
             f'load.ballscrew.lead={rng.uniform(0.005, 0.02)!r}',
             f'drive.encoder.counts_per_rev={rng.integers(1000, 8000)}',
             f'controller.demand.peak_velocity={rng.uniform(0.05, 0.25)!r}'] for _ in range(16)]
    ms = machines(sets, ['run.duration=0.1'])
    modules = batch.build_stacked(ms)
    own = np.array([m.build('load').bearings.m0_coeff for m in ms])
    assert np.array_equal(modules[2].bearings.m0_coeff, own)
    kinds = set()
    batch.map_arrays(modules, lambda a: kinds.add(type(a)) or a)
    assert kinds == {np.ndarray}   # the guard does not stay in the modules run
    batched, _ = run_batch(ms)
    for r, m in enumerate(ms):
        for name, values in signals(simulate(m)).items():
            np.testing.assert_array_equal(batched[r][name], values, err_msg=f'set {r}: {name}')
