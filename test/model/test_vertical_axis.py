# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A vertical axis: the slide's weight as a load at the motor, with or without a counterweight.

The truth is the statics of the screw and the coupling: holding a weight ``W`` still takes
``W lead / (2 pi eta i)`` at the motor, with ``eta`` the screw's and the coupling's
efficiencies together and ``i`` the coupling ratio (their parameters' definitions).
"""

import math

import pytest

from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.params import ParameterError
from axis_drive_ros.model.scheduler import simulate

STANDARD_GRAVITY = 9.80665   # m/s^2
HELD = ['controller.demand.start_time=100', 'run.duration=1.0']
"""No motion demanded within the run: the axis settles holding its weight."""


def holding_torque(machine) -> float:
    """(m - m_c) g lead / (2 pi eta i), signed as a reaction (against positive motion)."""
    slide, screw, coupling = (machine[f'load.{c}'] for c in ('slide', 'ballscrew', 'coupling'))
    sign = {'negative': 1.0, 'positive': -1.0}[slide.gravity]
    weight = sign * (slide.mass - slide.counterweight_mass) * STANDARD_GRAVITY
    eta = screw.efficiency * coupling.efficiency
    return weight * screw.lead / (2 * math.pi * eta * coupling.ratio)


@pytest.mark.parametrize('gravity, counterweight', [('negative', 0.0), ('positive', 60.0)])
def test_the_steady_holding_torque_is_the_weight_through_screw_and_coupling(gravity,
                                                                            counterweight):
    machine = Machine.default().with_overrides(
        [*HELD, 'load.slide.mass=150', f'load.slide.gravity={gravity}',
         f'load.slide.counterweight_mass={counterweight}'])
    trace = simulate(machine)
    expected = holding_torque(machine)
    assert abs(expected) > 1.0     # N*m: a load the loop must hold, not a rounding
    held = trace['drive.motor_torque'][-100:]
    assert held == pytest.approx(expected, rel=0.01)
    assert trace['load.torque_weight'][-1] == pytest.approx(expected, rel=1e-12)
    # The slide has sagged and come back: the position loop holds it where it was.
    assert abs(trace['load.slide_position'][-1]) < 1e-6


def test_a_counterweight_moves_with_the_slide():
    def reflected(counterweight):
        return Machine.default().with_overrides(
            ['load.slide.gravity=negative', f'load.slide.counterweight_mass={counterweight}']
        ).build('load').reflected_inertia
    machine = Machine.default()
    screw, coupling = machine['load.ballscrew'], machine['load.coupling']
    per_kg = (screw.lead / (2 * math.pi)) ** 2 / (
        screw.efficiency * coupling.efficiency * coupling.ratio ** 2)
    assert reflected(80.0) - reflected(0.0) == pytest.approx(80.0 * per_kg, rel=1e-9)


def test_a_counterweight_needs_a_vertical_axis():
    with pytest.raises(ParameterError, match=r'load\.slide\.counterweight_mass = 50.0: needs '
                                             r'a vertical axis'):
        Machine.default().with_overrides(['load.slide.counterweight_mass=50'])
