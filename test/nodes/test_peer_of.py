# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The node a silent topic's message is waited from, named for any topic a node waits on.

The recorder of a machine waits on its axes' topics (``/x_axis/velocity``) and on
``/joint_states``-like ones no host publishes: its report of a silent peer raised
StopIteration there (a RuntimeError out of its generator), failing the run with that line
instead of naming the peer.
"""

import pytest

from axis_drive_ros.nodes.lockstep import peer_of, silent_peer


class Matched:
    def __init__(self, count: int):
        self.count = count

    def get_publisher_count(self) -> int:
        return self.count


@pytest.mark.parametrize('topic, node', [
    ('velocity', 'drive'), ('load/torques', 'load'), ('/clock', 'lockstep_clock'),
    ('/x_axis/velocity', 'x_axis/drive'), ('/y_axis/load/torques', 'y_axis/load'),
    ('x_axis/setpoint', 'x_axis/controller'), ('/tf', 'the publisher of /tf')])
def test_every_topic_names_its_publisher(topic, node):
    assert peer_of(topic) == node


def test_a_silent_machine_topic_is_named_with_its_axis():
    assert silent_peer('/z_axis/velocity', Matched(0), 'velocity of step 3') == (
        'z_axis/drive (velocity of step 3): not running (no publisher matched)')
    assert silent_peer('/tf', Matched(1), 'tf of step 3') == (
        'the publisher of /tf (tf of step 3): stopped answering')
