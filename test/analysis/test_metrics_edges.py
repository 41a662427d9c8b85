# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Edges of the run metrics that test_metrics.py leaves open (mutmut survivors): the
wall-time figures, the exact 10 % threshold of the not-following warning, instants on the
sample grid, and the crossing and settling detectors at their boundaries, each against
values worked out by hand."""

import math

import numpy as np
import pytest

from axis_drive_ros.analysis.metrics import (
    NOT_FOLLOWING,
    FirstCrossing,
    RunMetrics,
    Settling,
    compute_metrics,
    first_step_at_or_after,
    following_warning,
    last_step_at_or_before,
)
from axis_drive_ros.model.demand import DemandParams
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.modules import LOAD_TERMS
from axis_drive_ros.model.scheduler import Trace, simulate


@pytest.fixture(scope='module')
def short_run():
    m = Machine.default().with_overrides(['run.duration=0.05'])
    return simulate(m), m['controller.demand']


def test_wall_time_gives_the_real_time_factor(short_run):
    trace, demand = short_run
    got = compute_metrics(trace, demand, wall_time=0.25)
    assert got['duration_s'] == pytest.approx(0.05, rel=1e-12)
    assert got['wall_time_s'] == 0.25
    assert got['real_time_factor'] == pytest.approx(0.2, rel=1e-12)     # 0.05 s in 0.25 s


def test_no_wall_time_no_wall_time_figures(short_run):
    got = compute_metrics(*short_run)
    assert 'wall_time_s' not in got and 'real_time_factor' not in got


def test_zero_wall_time_has_no_finite_factor(short_run):
    got = compute_metrics(*short_run, wall_time=0.0)
    assert got['wall_time_s'] == 0.0 and got['real_time_factor'] is None


def test_following_warning_at_exactly_ten_percent():
    # 0.05 m/s of 0.5 m/s is 10 % exactly (x 0.5 is exact in binary): not below it.
    assert NOT_FOLLOWING == 0.1
    at = {'peak_speed_m_per_s': 0.05, 'peak_demand_speed_m_per_s': 0.5}
    assert following_warning(at) is None
    below = {'peak_speed_m_per_s': 0.0499, 'peak_demand_speed_m_per_s': 0.5}
    assert following_warning(below) == (
        'the axis did not follow the demand: peak slide speed 0.0499 m/s is below 10 % of '
        'the demanded 0.5 m/s; rise, overshoot and settling are undefined (null)')
    assert following_warning({'peak_speed_m_per_s': 0.0, 'peak_demand_speed_m_per_s': 0.0}) is None


@pytest.mark.parametrize('time, first, last', [
    (0.3, 300, 300),                   # 0.3 / 1e-3 = 299.99999999999994: on the grid
    (0.3 + 1e-12, 300, 300),           # within a millionth of a step of sample 300
    (0.3004, 301, 300), (0.2996, 300, 299), (0.0, 0, 0),
])
def test_instants_to_steps_on_a_1_ms_grid(time, first, last):
    assert first_step_at_or_after(time, 1e-3) == first
    assert last_step_at_or_before(time, 1e-3) == last


def crossing(level, *chunks):
    """FirstCrossing fed ``chunks`` of (t, v) in order, each with the sample before it."""
    c, before = FirstCrossing(level), None
    for t, v in chunks:
        c.add(np.asarray(t, float), np.asarray(v, float), before)
        before = (t[-1], v[-1])
    return c.time


def test_crossing_on_the_last_sample_exactly():
    assert crossing(1.0, ([0.0, 1.0], [0.0, 1.0])) == 1.0


def test_crossing_interpolates_inside_a_chunk():
    assert crossing(1.0, ([0.0, 1.0, 2.0], [0.0, 2.0, 3.0])) == 0.5    # (0, 0)..(1, 2)


def test_crossing_at_the_start_of_a_chunk_uses_the_sample_before():
    # (1, 0.5) ends the first chunk, (2, 1.5) starts the second: 1.0 is reached at 1.5.
    assert crossing(1.0, ([0.0, 1.0], [0.0, 0.5]), ([2.0, 3.0], [1.5, 2.0])) == 1.5


def test_crossing_above_the_level_at_step_0():
    assert crossing(1.0, ([0.0, 1.0], [2.0, 3.0])) == 0.0


def settling(target, start, until, v, band=0.02):
    s = Settling(target, start, until, 1e-3, band)
    if len(v):
        s.add(np.arange(len(v)), np.asarray(v, float))
    return s.time()


def test_settled_throughout_is_zero():
    assert settling(1.0, 0.0, 0.01, np.ones(11)) == 0.0


def test_no_sample_no_settling_time():
    assert math.isnan(settling(1.0, 0.0, 0.01, []))


def test_a_window_of_one_sample():
    assert settling(1.0, 0.01, 0.01, np.ones(11)) == 0.0               # steps 10..10


def test_outside_at_the_first_step_of_the_window():
    v = np.ones(21)
    v[10] = 0.5                        # step 10 = start 0.01 s: settled at step 11
    assert settling(1.0, 0.01, 0.02, v) == pytest.approx(0.001, abs=1e-15)


def test_on_the_band_edge_is_inside():
    # |0.75 - 0.5| = 0.25 = 50 % of 0.5 exactly: inside the band, settled throughout.
    assert settling(0.5, 0.0, 0.01, np.full(11, 0.75), band=0.5) == 0.0


# RunMetrics on a hand-made run cut into chunks -------------------------------------------
# 1 ms steps, 1 m per rad; demand 0.1 m/s from 0 s, 1 m/s^2, cruise 0.02 s: the cruise
# ends (deceleration starts) at 0.12 s = step 120, the motion at 0.22 s = step 220.
DEMAND = DemandParams(profile='trapezoid', peak_velocity=0.1, acceleration=1.0,
                      deceleration=1.0, start_time=0.0, cruise_time=0.02)


def hand_run(rows=240):
    """Speed ramps 0 -> 0.1 m/s over steps 0..100 (10 % at step 10, 90 % at step 90);
    the following error is 1e-6 m except 7e-6 m at the cruise-end step 120."""
    k = np.arange(rows)
    v = np.minimum(k, 100) * 1e-3
    error = np.full(rows, 1e-6)
    error[120:121] = 7e-6
    x = np.cumsum(v) * 1e-3
    zeros = np.zeros(rows)
    return Trace(1e-3, {
        'controller': {'demand_position': x + error, 'demand_velocity': v},
        'drive': {'angle': x, 'speed': v, 'current': zeros, 'motor_torque': zeros,
                  'voltage': zeros},
        'load': {'motor_angle_per_metre': np.ones(rows),
                 **{'torque_' + term: zeros for term in LOAD_TERMS}},
    })


def in_chunks(trace, cuts):
    metrics = RunMetrics(DEMAND, trace.dt)
    for a, b in zip([0, *cuts], [*cuts, len(trace)]):
        metrics.add(Trace(trace.dt, {m: {n: x[a:b] for n, x in outs.items()}
                                     for m, outs in trace.outputs.items()}, first_step=a))
    return metrics.result()


@pytest.mark.parametrize('cuts', [[], [10], [11], [90], [120], [121], [10, 90, 120]])
def test_rise_and_cruise_error_wherever_the_chunks_are_cut(cuts):
    got = in_chunks(hand_run(), cuts)
    assert got['profile'] == 'trapezoid'
    assert got['rise_time_s'] == pytest.approx(0.080, abs=1e-12)      # 10 % at 10, 90 % at 90
    assert got['overshoot_pct'] == 0.0                                # never above 0.1 m/s
    assert got['cruise_following_error_m'] == pytest.approx(7e-6, rel=1e-9)


def test_a_chunk_out_of_order_is_refused():
    metrics = RunMetrics(DEMAND, 1e-3)
    run = hand_run(5)
    with pytest.raises(ValueError) as refused:
        metrics.add(Trace(run.dt, run.outputs, first_step=3))
    assert str(refused.value) == 'chunk starts at step 3, expected 0'


def test_no_rows_is_refused_and_one_row_is_a_run():
    with pytest.raises(ValueError) as refused:
        RunMetrics(DEMAND, 1e-3).result()
    assert str(refused.value) == 'no steps to compute metrics from'
    assert in_chunks(hand_run(1), [])['steps'] == 0


@pytest.mark.parametrize('rows, ended', [(220, False), (221, True)])
def test_steady_state_error_from_the_step_the_motion_ends(rows, ended):
    # The motion ends at 0.22 s, step 220: a run whose last step is 220 has ended.
    got = in_chunks(hand_run(rows), [])
    assert (got['steady_state_error_m'] == pytest.approx(1e-6, rel=1e-9)) is ended
    assert (got['steady_state_error_m'] is None) is not ended


def test_a_sine_has_the_same_keys_with_the_trapezoid_metrics_null():
    sine = DemandParams(profile='sine', peak_velocity=0.1, frequency=2.0)
    metrics = RunMetrics(sine, 1e-3)
    metrics.add(hand_run())
    got, trapezoid = metrics.result(), in_chunks(hand_run(), [])
    assert got.keys() == trapezoid.keys()
    assert got['profile'] == 'sine' and got['exchange_period_s'] == 1e-3
    for name in ('rise_time_s', 'overshoot_pct', 'settling_time_s', 'cruise_following_error_m',
                 'steady_state_error_m'):
        assert got[name] is None and trapezoid[name] is not None, name
