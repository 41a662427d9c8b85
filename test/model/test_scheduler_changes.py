# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A parameter change at the run's first and last steps: at step 0 the run is the one of a
machine that had the new value from the start (but for y[0], published before it); at the
last step there is no update left for it to affect."""

import numpy as np
import pytest

from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate

KEY, VALUE = 'controller.position_controller.pot_setting', 6.0


def machine():
    return Machine.default().with_overrides(['run.duration=0.3'])


def test_a_change_at_step_0_is_the_machine_with_the_new_value_from_step_1_on():
    changed = simulate(machine(), changes=((0, KEY, VALUE),))
    retuned = simulate(machine().with_overrides([f'{KEY}={VALUE}']))
    plain = simulate(machine())
    assert len(changed) == len(retuned) == len(plain)
    for name in ('controller.command', 'load.slide_position'):
        np.testing.assert_array_equal(changed[name][1:], retuned[name][1:], err_msg=name)
    assert not np.array_equal(changed['load.slide_position'], plain['load.slide_position'])


def test_a_change_at_the_last_step_changes_nothing_recorded():
    plain = simulate(machine())
    last = len(plain) - 1
    changed = simulate(machine(), changes=((last, KEY, VALUE),))
    assert len(changed) == len(plain)
    for module, outputs in plain.outputs.items():
        for name, values in outputs.items():
            np.testing.assert_array_equal(changed.outputs[module][name], values,
                                          err_msg=f'{module}.{name}')



SCALING = 'controller.position_controller.dac_scaling'


def test_two_changes_of_one_component_at_step_0_both_hold():
    changed = simulate(machine(), changes=((0, KEY, VALUE), (0, SCALING, 2.0)))
    retuned = simulate(machine().with_overrides([f'{KEY}={VALUE}', f'{SCALING}=2.0']))
    np.testing.assert_array_equal(changed['load.slide_position'][1:],
                                  retuned['load.slide_position'][1:])


def test_changes_apply_in_step_order_whatever_order_they_are_given_in():
    in_order = simulate(machine(), changes=((100, KEY, VALUE), (200, SCALING, 2.0)))
    reversed_ = simulate(machine(), changes=((200, SCALING, 2.0), (100, KEY, VALUE)))
    np.testing.assert_array_equal(in_order['load.slide_position'],
                                  reversed_['load.slide_position'])
    only_gain = simulate(machine(), changes=((100, KEY, VALUE),))
    np.testing.assert_array_equal(in_order['load.slide_position'][:202],
                                  only_gain['load.slide_position'][:202])


def test_the_steps_asked_for_and_progress_told_the_step_reached():
    seen = []
    trace = simulate(machine(), steps=25, progress=seen.append)
    assert len(trace) == 26 and trace.steps[-1] == 25
    assert seen[-1] == 25 and all(isinstance(k, int) for k in seen)


@pytest.mark.parametrize('kind', ['rigid', 'axial'])
def test_a_run_is_the_first_rows_of_a_longer_one(kind):
    # The last row's outputs of its inputs (the load's forces) come from its own update:
    # a run of n steps is, row for row and bit for bit, the first n + 1 rows of n + 1 steps.
    m = machine().with_overrides([f'load.compliance.kind={kind}'])
    for n in (15, 150):
        short, longer = simulate(m, steps=n), simulate(m, steps=n + 1)
        assert len(short) == n + 1 and len(longer) == n + 2
        for module, outputs in short.outputs.items():
            for name, values in outputs.items():
                assert values.tobytes() == longer.outputs[module][name][:n + 1].tobytes(), (
                    f'{module}.{name}', n)
    assert np.diff(longer['load.slide_force'][10:20]).any()   # the forces change there
