# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A publisher whose QoS cannot reach an axis input (a plain ``ros2 topic pub`` is VOLATILE):
the node says so once, naming the topic and the QoS it needs.

(A bad message from a publisher with the axis QoS, RELIABLE + TRANSIENT_LOCAL, stops the
run naming the node: test_bad_messages.py.)
"""

import os
import signal
import subprocess
import sys
import time

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

NS = '/qos_axis'
VOLATILE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def reports(log) -> list[str]:
    return [ln for ln in log.read_text().splitlines() if 'incompatible QoS' in ln]


def test_an_incompatible_publisher_is_reported_once(side_node, tmp_path):
    log = tmp_path / 'drive.log'
    drive = os.path.join(os.path.dirname(sys.executable), 'drive')
    with open(log, 'w', encoding='utf-8') as out:
        p = subprocess.Popen([drive, '--ros-args', '--params-file',
                              os.path.abspath('config/axis.yaml'), '-r', f'__ns:={NS}'],
                             stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        with side_node('hand_publisher', clock=False) as (node, executor, _):
            publishers = []
            for _ in range(2):   # two publishers, one after the other: one report
                publishers.append(node.create_publisher(JointState, f'{NS}/reaction_torque',
                                                        VOLATILE))
                deadline = time.monotonic() + 30
                while not reports(log):
                    assert time.monotonic() < deadline and p.poll() is None, log.read_text()
                    executor.spin_once(timeout_sec=0.1)
            end = time.monotonic() + 3
            while time.monotonic() < end:
                executor.spin_once(timeout_sec=0.1)
        line, = reports(log)
        assert f'{NS}/reaction_torque' in line and 'DURABILITY' in line
        assert 'reliability reliable and durability transient_local' in line
        assert '--qos-durability transient_local' in line
        assert p.poll() is None   # a warning: the node goes on waiting for a real peer
    finally:
        p.send_signal(signal.SIGINT)
        try:
            p.wait(timeout=15)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
