# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""/diagnostics: every node reports; the following-error limit raises an ERROR."""

import threading

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from axis_drive_ros import runner
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.nodes.diagnostics import DIAGNOSTICS_QOS


def listen(statuses, stop):
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = Node('diagnostics_listener', context=ctx)
        node.create_subscription(DiagnosticArray, '/diagnostics',
                                 lambda m: statuses.extend(m.status), DIAGNOSTICS_QOS)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.05)
        for _ in range(20):
            executor.spin_once(timeout_sec=0.05)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


def test_following_error_over_its_limit_is_an_error(tmp_path):
    machine = Machine.default().with_overrides(
        ['run.duration=6.0', 'controller.demand.start_time=5.0',  # well after discovery
         'controller.position_controller.following_error_limit=0.001'])
    statuses, stop = [], threading.Event()
    thread = threading.Thread(target=listen, args=(statuses, stop))
    thread.start()
    try:
        runner.run_processes(machine, str(tmp_path))
    finally:
        stop.set()
        thread.join(timeout=30)
    by_name = {}
    for s in statuses:
        by_name.setdefault(s.name, set()).add(s.level)
    assert DiagnosticStatus.ERROR in by_name['x_axis/controller: following error']
    assert DiagnosticStatus.OK in by_name['x_axis/controller: following error']  # at rest
    for name in ('x_axis/drive: amplifier saturation', 'x_axis/load: slideway friction',
                 'x_axis/drive: step latency'):
        assert name in by_name
    errors = [s for s in statuses if s.level == DiagnosticStatus.ERROR]
    assert all('exceeded' in s.message and s.hardware_id == 'x_axis' for s in errors)
    values = {kv.key: float(kv.value) for kv in errors[0].values}
    assert values['following_error_m'] > values['limit_m'] == 0.001
