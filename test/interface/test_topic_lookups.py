# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The look-ups the nodes and the participant API make in the topic table, against the
system table's wiring written out by hand (model/system.py: MODULES, OPTIONAL, WIRING)."""

import pytest

from axis_drive_ros.interface import topics
from axis_drive_ros.interface.topics import (
    check_table,
    external_inputs,
    host_last_topic,
    host_readers,
    input_sources,
    input_topics,
    optional_sources,
    ports,
    signal_of,
    unfed_inputs,
)


@pytest.mark.parametrize('participant, topic', [
    ('controller', 'demand'), ('drive', 'velocity'), ('load', 'reaction_torque'),
    ('y_axis/drive', '/y_axis/velocity'), ('z/load', '/z/reaction_torque'),
    ('recorder', None), ('y_axis/watcher', None),
])
def test_host_last_topic_of_each_participant(participant, topic):
    assert host_last_topic(participant) == topic


@pytest.mark.parametrize('module, expected', [
    ('controller', ('velocity', 'reaction_torque')), ('drive', ('setpoint', 'reaction_torque')),
    ('load', ('velocity',)),
])
def test_input_topics_without_the_optional_modules(module, expected):
    assert input_topics(module) == expected


@pytest.mark.parametrize('module, present, expected', [
    ('controller', (), [('velocity', 4), ('velocity', 5), ('reaction_torque', 4)]),
    ('controller', ('interpolator',), [('velocity', 4), ('velocity', 5), ('reaction_torque', 4),
                                        ('interpolator/demand', 0), ('interpolator/demand', 1),
                                        ('interpolator/demand', 2)]),
    ('load', ('cutting_force',), [('velocity', 0), ('velocity', 1), ('velocity', 2),
                                  ('velocity', 15), ('velocity', 16), ('velocity', 17),
                                  ('cutting_force', 0)]),
])
def test_input_sources_take_the_optional_modules_in_the_run(module, present, expected):
    assert input_sources(module, present) == expected


@pytest.mark.parametrize('module, present, expected', [
    ('controller', (), ('demand_position', 'demand_velocity', 'demand_acceleration')),
    ('controller', ('interpolator',), ()), ('load', (), ('cutting_force',)),
    ('load', ('cutting_force',), ()), ('drive', (), ()),
])
def test_unfed_inputs_are_those_of_the_optional_modules_not_in_the_run(module, present,
                                                                       expected):
    assert unfed_inputs(module, present) == expected


def test_host_readers_with_and_without_the_optional_modules():
    core = {'velocity': {'controller', 'load'}, 'reaction_torque': {'controller', 'drive'},
            'setpoint': {'drive'}}
    assert host_readers() == core
    assert host_readers(('cutting_force', 'interpolator')) == {
        **core, 'cutting_force': {'load'}, 'interpolator/demand': {'controller'}}


@pytest.mark.parametrize('module, expected', [
    ('controller', ('interpolator',)), ('drive', ()), ('load', ('cutting_force',)),
])
def test_optional_sources_of_each_module(module, expected):
    assert optional_sources(module) == expected


@pytest.mark.parametrize('module, present, expected', [
    ('load', (), {'cutting_force': 'cutting_force'}), ('load', ('cutting_force',), {}),
    ('controller', (), {}), ('drive', (), {}),
])
def test_external_inputs_are_the_cutting_force_without_its_module(module, present, expected):
    assert external_inputs(module, present) == expected


@pytest.mark.parametrize('name, where', [
    ('velocity/speed', ('velocity', 1)), ('load/torques/reaction_torque', ('load/torques', 18)),
    ('interpolator/demand/velocity', ('interpolator/demand', 1)),
])
def test_signal_of_splits_at_the_last_slash(name, where):
    assert signal_of(name) == where


def test_signal_of_refusals_list_the_topics_and_the_signals():
    with pytest.raises(ValueError) as refused:
        signal_of('speed/speed')
    assert refused.value.args == ("'speed/speed': 'speed' is not an axis topic (one of "
                                  'setpoint, demand, velocity, reaction_torque, load/torques, '
                                  'cutting_force, interpolator/demand)',)
    with pytest.raises(ValueError) as refused:
        signal_of('demand/speed')
    assert refused.value.args == ("'demand/speed': no signal 'speed' on demand (its signals: "
                                  'demand_position, demand_velocity, demand_acceleration, '
                                  'following_error, command_gain, following_error_limit)',)


def test_ports_give_each_signal_its_unit():
    assert ports(['velocity/speed', 'load/torques/reaction_torque', 'setpoint/command',
                  'interpolator/demand/velocity']) == (
        ('speed', 'rad/s'), ('reaction_torque', 'N*m'), ('command', 'V'), ('velocity', 'm/s'))


def test_check_table_names_a_topic_whose_stamp_is_not_described(monkeypatch):
    monkeypatch.setattr(topics, 'STAMPS', {
        t: text for t, text in topics.STAMPS.items() if t != 'velocity'})
    with pytest.raises(AssertionError) as broken:
        check_table()
    assert str(broken.value) == 'velocity: what its stamp describes is not said'
