# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""/diagnostics: every node reports; the following-error limit raises an ERROR."""


from conftest import join_start_barrier, run_beside
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

from axis_drive_ros.model.machine import Machine
from axis_drive_ros.nodes.diagnostics import DIAGNOSTICS_QOS


def listen(side_node, machine, statuses, stop):
    with side_node('diagnostics_listener', clock=False) as (node, executor, _):
        sub = node.create_subscription(DiagnosticArray, '/diagnostics',
                                       lambda m: statuses.extend(m.status), DIAGNOSTICS_QOS)
        # The run starts once this listener is matched with the three hosts.
        join_start_barrier(node, executor, lambda: sub.get_publisher_count() >= 3, machine,
                           stop)
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.05)
        for _ in range(20):
            executor.spin_once(timeout_sec=0.05)


def test_following_error_over_its_limit_is_an_error(tmp_path, side_node):
    machine = Machine.default().with_overrides(
        ['run.duration=1.5', 'controller.demand.start_time=0.5',
         'controller.position_controller.following_error_limit=0.001'])
    statuses = []
    run_beside(machine, str(tmp_path), listen, side_node, machine, statuses)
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
