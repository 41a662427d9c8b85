# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The modules' condition reports word for word at their limits, and the refusal to retune a
component that is not tunable (mutation pass on modules.py: test_diagnose checks levels
along a run, not the texts, the values or the edges)."""

import pytest

from axis_drive_ros.model.machine import Machine


@pytest.fixture(scope='module')
def modules():
    m = Machine.default()
    return m.build_controller(), m.build_drive(), m.build_load()


def outputs(module, **values):
    y = [0.0] * len(module.OUTPUTS)
    for name, value in values.items():
        y[module.output_index(name)] = value
    return y


def test_a_following_error_at_its_limit_is_ok_beyond_it_an_error(modules):
    controller = modules[0]
    at = outputs(controller, following_error=-0.005, following_error_limit=0.005)
    assert controller.levels(at) == (0,)
    assert controller.diagnose(at) == [('following error', 0, 'following error 5.000 mm '
                                        '(limit 5 mm)', {'following_error_m': 0.005,
                                                         'limit_m': 0.005})]
    beyond = outputs(controller, following_error=-0.0051, following_error_limit=0.005)
    assert controller.levels(beyond) == (2,)
    assert controller.diagnose(beyond) == [
        ('following error', 2, 'exceeded: following error 5.100 mm (limit 5 mm)',
         {'following_error_m': 0.0051, 'limit_m': 0.005})]


@pytest.mark.parametrize('values, level, text', [
    # the default amplifier: demand limit 15 V (K_cs i_max), bridge voltage 150 V
    ({'current_demand': 15.0, 'voltage': 3.0}, 1, 'current limit active'),
    ({'current_demand': -15.0, 'voltage': -150.0}, 1, 'current and voltage limit active'),
    ({'current_demand': 0.1, 'voltage': -150.0}, 1, 'voltage limit active'),
    ({'current_demand': 14.9, 'voltage': 149.9}, 0, 'linear')])
def test_the_amplifier_reports_each_limit_it_is_at(modules, values, level, text):
    drive = modules[1]
    y = outputs(drive, current=12.5, **values)
    assert drive.levels(y) == (level,)
    assert drive.diagnose(y) == [('amplifier saturation', level, text,
                                  {'current_a': 12.5, 'voltage_v': values['voltage']})]


def test_the_slideway_reports_stick_below_the_stribeck_velocity_and_slip_above(modules):
    load = modules[2]
    v_s = load.slide.p.stribeck_velocity
    stuck = outputs(load, slide_speed=-0.5 * v_s, force_slideway_friction=-40.0)
    assert load.levels(stuck) == (0,)
    assert load.diagnose(stuck) == [('slideway friction', 0,
                                     'stick (below the Stribeck velocity)',
                                     {'slide_speed_m_per_s': 0.5 * v_s,
                                      'friction_force_n': -40.0})]
    slipping = outputs(load, slide_speed=v_s, force_slideway_friction=30.0)
    assert load.diagnose(slipping) == [('slideway friction', 0, 'slip',
                                        {'slide_speed_m_per_s': v_s,
                                         'friction_force_n': 30.0})]


@pytest.mark.parametrize('which, component', [(0, 'demand'), (1, 'motor'), (2, 'slide')])
def test_a_component_that_is_not_tunable_cannot_change_during_a_run(modules, which,
                                                                     component):
    module = modules[which]
    with pytest.raises(ValueError) as caught:
        module.retune(component, None)
    assert str(caught.value) == f'{module.NAME}.{component} cannot change during a run'


def test_the_drives_preamplifier_retunes_and_its_outputs_report_the_new_gains():
    from axis_drive_ros.model.preamplifier import PreamplifierParams
    drive = Machine.default().build_drive()
    new = PreamplifierParams(gain=2.0, t1=3e-3, t2=40.0, t3=500.0)
    drive.retune('preamplifier', new)
    y = drive.output(0, drive.initial_state())
    assert [y[drive.output_index(n)] for n in ('preamp_gain', 'preamp_t1', 'preamp_t2',
                                               'preamp_t3')] == [2.0, 3e-3, 40.0, 500.0]
    # and its dynamics are those of a drive built with them
    built = Machine.default().with_overrides([
        'drive.preamplifier.gain=2.0', 'drive.preamplifier.t1=3e-3',
        'drive.preamplifier.t2=40.0', 'drive.preamplifier.t3=500.0']).build_drive()
    for got, expected in zip(drive.linear_system(1e-3), built.linear_system(1e-3)):
        assert got.tolist() == expected.tolist()
