# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A compliant axis at the amplifier's limits against the stiff-solver reference
(analysis/reference.py, Radau on the monolithic model): the drive's saturated modes with
the spring and second inertia (mutation pass on modules.py: no test saturated a compliant
axis, so the compliant system's saturation modes could be dropped)."""

import numpy as np
import pytest

from axis_drive_ros.analysis.linear import linear_overrides
from axis_drive_ros.analysis.reference import simulate_reference
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate
from axis_drive_ros.model.tuning import tune

STEPS = 120


def saturating_machine(kind):
    """Test_reference's linear plant at J_L / J_m = 0.1 (gains re-tuned), the current and
    voltage limits of the default amplifier kept, a ``kind`` spring."""
    base = Machine.default()
    j_load = base.build_load().reflected_inertia
    base = base.with_overrides([f'drive.motor.rotor_inertia={j_load / 0.1!r}'])
    base = base.with_overrides(tune(base).overrides())
    amp, pc = base['drive.amplifier'], base['controller.position_controller']
    limits = [f'drive.amplifier.current_limit={amp.current_limit!r}',
              f'drive.amplifier.bridge_voltage={amp.bridge_voltage!r}',
              f'drive.amplifier.current_loop_scaling={amp.current_loop_scaling!r}',
              f'controller.position_controller.dac_limit={pc.dac_limit!r}']
    return base.with_overrides(linear_overrides(base) + limits
                               + [f'load.compliance.kind={kind}'])


@pytest.mark.parametrize('kind', ['axial', 'torsional'])
def test_a_compliant_axis_at_the_current_limit_follows_the_reference(kind):
    m = saturating_machine(kind)
    trace, ref = simulate(m, steps=STEPS), simulate_reference(m, steps=STEPS, rtol=1e-8)
    amp = m['drive.amplifier']
    assert np.max(np.abs(trace['drive.current_demand'])) == pytest.approx(
        amp.current_sense_gain * amp.current_limit)          # the limit is reached
    peak = m['controller.demand'].peak_velocity
    # measured 7.6e-10 (axial), 5.9e-10 (torsional) of the peak speed
    assert np.max(np.abs(trace['load.slide_speed'] - ref['load.slide_speed'])) < 1e-6 * peak
    for name, bound in (('drive.speed', 1e-5), ('drive.second_speed', 1e-5),
                        ('drive.current', 1e-4),          # measured 3e-8, 6e-8, 3e-7
                        # rad/s^2 of ~1400, N*m of 0.56: measured 3e-5, 7e-5, 3e-8
                        ('drive.acceleration', 1e-2), ('drive.second_acceleration', 1e-2),
                        ('drive.load_torque_applied', 1e-5)):
        assert np.max(np.abs(trace[name] - ref[name])) < bound, name
