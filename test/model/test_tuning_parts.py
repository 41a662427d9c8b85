# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The tuning's parts on their own: the 10-90 % rise time of hand-made samples, and the
linear loop's slide speed against test_tuning's loop built by hand from eqs. 2-4."""

import math
import re

import numpy as np
import pytest
from test_tuning import _kv_from_pot, _slide_speed

from axis_drive_ros.model.demand import DemandParams
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.tuning import (
    TuningTargets,
    linear_slide_speed,
    position_gain,
    rise_horizon,
    rise_time,
    tune,
)


@pytest.mark.parametrize('t, v, peak, rise', [
    ([0, 1, 2, 3, 4], [0, 2, 4, 6, 8], 8.0, 3.6 - 0.4),        # interpolated crossings
    (list(range(10)), list(range(10)), 10.0, 8.0),               # 90 % reached at the end
    ([0, 1, 2], [5, 6, 10], 10.0, 1.75),                         # 10 % from the start
    ([0, 1, 2], [0, 5, 8], 10.0, math.inf),                      # 90 % never reached
])
def test_rise_time_of_hand_made_samples(t, v, peak, rise):
    assert rise_time(np.array(t, float), np.array(v, float), peak) == pytest.approx(rise)


def test_the_linear_slide_speed_is_the_hand_built_loops():
    m = Machine.default()
    pre = m['drive.preamplifier']
    kv = _kv_from_pot(m, m['controller.position_controller'].pot_setting)
    t, expected = _slide_speed(m, pre.gain, pre.t1, pre.t2, kv)
    controller, drive, load = m.build_modules()
    dt = m.run.exchange_period
    speed = linear_slide_speed(drive, load, dt, kv, controller.demand, len(t) - 1)
    np.testing.assert_allclose(speed, expected, rtol=1e-6,
                               atol=1e-9 * np.abs(expected).max())


@pytest.mark.parametrize('velocity, acceleration', [(0.05, 0.5), (0.05, 0.01), (0.2, 4.0)])
def test_the_rise_is_looked_for_past_the_acceleration_and_the_target(velocity, acceleration):
    demand = DemandParams(start_time=0.1, peak_velocity=velocity, acceleration=acceleration)
    dt, target = 1e-3, 0.07
    # The whole acceleration, then ten targets: a gain that meets the target has risen.
    assert rise_horizon(demand, target, dt) * dt >= 0.1 + velocity / acceleration + 10 * target


def test_a_rise_target_no_gain_meets_is_refused_naming_both_rises():
    with pytest.raises(ValueError) as err:
        tune(Machine.default(), TuningTargets(target_rise_time=0.001))
    found = re.fullmatch(r'no position gain up to Kv = 1000 1/s rises 10-90 % within 0\.001 s '
                         r'\(Kv = 1000 1/s: ([0-9.e+-]+) s\)', str(err.value))
    assert found and float(found[1]) > 0.001


@pytest.mark.parametrize('a', [1.1, 1.3])
def test_a_loop_whose_dominant_pole_is_a_pair_is_refused(a):
    # a = 1.1 and 1.3: phase margins of 5 and 15 degrees, a ringing velocity loop.
    with pytest.raises(ValueError) as err:
        tune(Machine.default(), TuningTargets(symmetric_optimum_a=a))
    found = re.fullmatch(r'tuned position loop is under-damped \(dominant pole '
                         r'(\S+) 1/s with a = ([0-9.]+)\)', str(err.value))
    assert found and float(found[2]) == a
    assert complex(found[1]).imag > 100.0


def test_the_potentiometer_setting_gives_the_tuned_gain_with_any_dac_scaling():
    # Kv = dac_gain dac_scaling pot counts / (2 pi K_tach) (test_tuning's formula).
    m = Machine.default().with_overrides(['controller.position_controller.dac_scaling=4.0'])
    r = tune(m)
    np.testing.assert_allclose(_kv_from_pot(m, r.pot_setting), r.position_gain, rtol=1e-12)


def test_the_position_gain_of_an_axis_is_eq_1_of_its_parameters():
    # circle's loop gains: Kv of the set pot setting, not of a tuning, with every factor moved.
    m = Machine.default().with_overrides([
        'controller.position_controller.pot_setting=0.3',
        'controller.position_controller.dac_scaling=2.5',
        'drive.encoder.counts_per_rev=1000',
        'drive.tachometer.gain=0.05'])
    np.testing.assert_allclose(position_gain(m), _kv_from_pot(m, 0.3), rtol=1e-12)


def test_a_compliant_transmission_is_refused_naming_it_word_for_word():
    # In-process (test_tuning's CLI test runs the installed copy).
    with pytest.raises(ValueError) as err:
        tune(Machine.default().with_overrides(['load.compliance.kind=axial']))
    assert str(err.value) == (
        "the tuning model is the paper's rigid axis, without load.compliance.kind = 'axial' "
        '(a spring between the motor and the slide): tune without it, then check it with '
        'axis-sim sweep')
