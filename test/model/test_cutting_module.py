# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The cutting force module plays its profile at t = k dt: a 250 N step at 0.05 s, at the
1 ms exchange, is 0 up to step 49 and 250 N from step 51 on (mutation pass on modules.py:
the time base ``k / dt`` passed test_outputs, which samples step 120 only, after the
start either way)."""

import pytest

from axis_drive_ros.model.machine import Machine


@pytest.mark.parametrize('k, force', [(0, 0.0), (1, 0.0), (49, 0.0), (51, 250.0),
                                      (4000, 250.0)])
def test_the_cut_is_the_profile_at_step_times(k, force):
    m = Machine.default().with_overrides([
        'cutting_force.cutting.profile=step', 'cutting_force.cutting.force=250.0',
        'cutting_force.cutting.start_time=0.05', 'run.exchange_period=0.001'])
    cut = m.build('cutting_force')
    assert cut.output(k, cut.initial_state()) == (force,)
