# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The topic table's look-ups (interface/topics.py) against the table written out by hand.

No ROS here: topics.py imports only the model.
"""

import pytest

from axis_drive_ros.interface import topics
from axis_drive_ros.interface.topics import check_table, publisher_of, topic_of


@pytest.mark.parametrize('topic, node', [
    ('/clock', 'lockstep_clock'), ('lockstep/clock', 'lockstep_clock'),
    ('lockstep/done', 'recorder'), ('setpoint', 'controller'), ('demand', 'controller'),
    ('velocity', 'drive'), ('reaction_torque', 'load'), ('load/torques', 'load'),
])
def test_publisher_of_each_topic(topic, node):
    assert publisher_of(topic) == node


@pytest.mark.parametrize('module, signal, where', [
    ('controller', 'command', ('setpoint', 0)), ('controller', 'following_error', ('demand', 3)),
    ('drive', 'angle', ('velocity', 0)), ('drive', 'current', ('velocity', 7)),
    ('load', 'reaction_torque', ('load/torques', 18)),   # with its terms, of their stamp
    ('load', 'slide_speed', ('load/torques', 15)),   # after 7 torques, 7 forces, position
])
def test_topic_of_literal(module, signal, where):
    assert topic_of(module, signal) == where


def test_topic_of_an_unknown_signal_names_it():
    with pytest.raises(KeyError) as missing:
        topic_of('drive', 'no_such_signal')
    assert missing.value.args == ('drive.no_such_signal is on no topic',)


def test_check_table_names_the_module_whose_outputs_are_not_covered(monkeypatch):
    table = dict(topics.TOPICS)
    table['drive'] = {'velocity': topics.TOPICS['drive']['velocity'][1:]}   # angle dropped
    monkeypatch.setattr(topics, 'TOPICS', table)
    with pytest.raises(AssertionError) as broken:
        check_table()
    assert str(broken.value) == 'drive: topics do not cover its outputs exactly once'


def test_check_table_refuses_a_topic_mixing_the_stamps_of_two_steps(monkeypatch):
    # load_torque (applied over the next step) beside slide_speed (of the motion sent).
    load = topics.TOPICS['load']
    table = dict(topics.TOPICS, load={
        'reaction_torque': load['reaction_torque'][1:],
        'load/torques': load['load/torques'] + load['reaction_torque'][:1]})
    monkeypatch.setattr(topics, 'TOPICS', table)
    with pytest.raises(AssertionError) as broken:
        check_table()
    assert str(broken.value) == 'load/torques: mixes the stamps of two steps'


def test_the_table_says_what_every_stamp_describes():
    check_table()
    assert set(topics.STAMPS) == set(topics.codec_by_topic())
