# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Edges of the run metrics that test_metrics.py leaves open (mutmut survivors): the
wall-time figures and the exact 10 % threshold of the not-following warning."""

import pytest

from axis_drive_ros.analysis.metrics import NOT_FOLLOWING, compute_metrics, following_warning
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate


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
