# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Condition monitoring: each module's per-step levels against its statuses and the limits,
and the reporter's worst-of-period publication."""

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus

from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate
from axis_drive_ros.nodes.diagnostics import DiagnosticsReporter

# A tight following-error limit and a low current limit: both alarms come and go.
STRESSED = ['position_controller.following_error_limit=0.001', 'amplifier.current_limit=8.0']


@pytest.fixture(scope='module')
def run():
    machine = Machine.default().with_overrides(
        [f'controller.{o}' if o.startswith('position') else f'drive.{o}' for o in STRESSED])
    modules = {'controller': machine.build_controller(), 'drive': machine.build_drive(),
               'load': machine.build_load()}
    return machine, modules, simulate(machine)


def outputs(trace, module, k):
    return tuple(float(trace[f'{module.NAME}.{n}'][k]) for n in module.output_names())


def test_statuses_say_what_the_levels_say(run):
    machine, modules, trace = run
    stribeck = machine['load.slide'].stribeck_velocity
    for k in range(len(trace.time)):
        (fe,) = statuses(modules['controller'], trace, k)
        assert fe[2].startswith('exceeded: ') == (fe[1] == 2), fe
        (sat,) = statuses(modules['drive'], trace, k)
        assert sat[2].endswith('limit active') == (sat[1] == 1), sat
        (slide,) = statuses(modules['load'], trace, k)
        stick = abs(trace['load.slide_speed'][k]) < stribeck
        assert slide[1] == 0 and slide[2].startswith('stick') == stick, slide


def statuses(module, trace, k):
    y = outputs(trace, module, k)
    found = module.diagnose(y)
    # diagnose() judges the levels on its own, from the values it reports.
    assert tuple(s[1] for s in found) == module.levels(y)
    return found


def test_levels_follow_the_limits(run):
    machine, modules, trace = run
    error = np.abs(trace['controller.following_error'])
    limit = machine['controller.position_controller'].following_error_limit
    amp = modules['drive'].amp
    saturated = ((np.abs(trace['drive.current_demand']) >= amp.demand_limit)
                 | (np.abs(trace['drive.voltage']) >= machine['drive.amplifier'].bridge_voltage))
    got = {name: np.array([modules[name].levels(outputs(trace, modules[name], k))[0]
                           for k in range(len(trace.time))]) for name in ('controller', 'drive')}
    np.testing.assert_array_equal(got['controller'], np.where(error > limit, 2, 0))
    np.testing.assert_array_equal(got['drive'], np.where(saturated, 1, 0))
    # Both alarms are raised and cleared within the run.
    assert {0, 2} <= set(got['controller']) and {0, 1} <= set(got['drive'])


class FakeNode:
    def __init__(self):
        self.sent = []

    def create_publisher(self, *args):
        return self

    def publish(self, msg):
        self.sent.append(msg)

    def get_fully_qualified_name(self):
        return '/x_axis/drive'


def test_the_worst_outputs_of_a_period_are_published():
    node = FakeNode()
    diagnose = lambda y: [('level', y[0], f'outputs {y}', {'value': y[1]})]  # noqa: E731
    reporter = DiagnosticsReporter(node, 'x_axis', 4, lambda k: (0, k),
                                   lambda y: (y[0],), diagnose)
    levels = [0, 0, 1, 2, 2, 0, 0, 0, 0]
    for k, level in enumerate(levels):
        reporter.observe(k, (level, float(k)))
    assert len(node.sent) == 3   # steps 0, 4 and 8
    first, second, third = ([s for s in m.status if s.name == 'x_axis/drive: level'][0]
                            for m in node.sent)
    assert first.level == DiagnosticStatus.OK
    # Steps 1-4: the first step at the worst level (3) is the one reported.
    assert second.level == DiagnosticStatus.ERROR and second.message == 'outputs (2, 3.0)'
    assert [(v.key, v.value) for v in second.values] == [('value', '3')]
    assert third.level == DiagnosticStatus.OK and third.message == 'outputs (0, 5.0)'
    # A fault reported at once comes on top of the module's statuses.
    reporter.observe(9, (1, 9.0))
    reporter.publish_now(9, [('input messages', 2, 'rejected', {})])
    assert [s.name for s in node.sent[-1].status] == [
        'x_axis/drive: level', 'x_axis/drive: input messages', 'x_axis/drive: step latency']
    assert [s.level for s in node.sent[-1].status] == [
        DiagnosticStatus.WARN, DiagnosticStatus.ERROR, DiagnosticStatus.OK]


def test_a_status_is_told_with_the_limit_in_force_at_its_step(run):
    # The following-error limit is tunable: a retune later in the period does not rewrite
    # the message of the step that raised the error.
    _, modules, _ = run
    controller = modules['controller']
    names = controller.output_names()

    def y(error, limit):
        values = dict.fromkeys(names, 0.0) | {'following_error': error,
                                               'following_error_limit': limit}
        return tuple(values[n] for n in names)
    node = FakeNode()
    reporter = DiagnosticsReporter(node, 'x_axis', 3, lambda k: (0, k), controller.levels,
                                   controller.diagnose)
    for k, outputs_k in enumerate([y(0.0, 0.001), y(0.002, 0.001), y(0.002, 0.01),
                                   y(0.0, 0.01)]):
        reporter.observe(k, outputs_k)
    (status,) = [s for s in node.sent[-1].status if s.name.endswith('following error')]
    assert status.level == DiagnosticStatus.ERROR
    assert status.message == 'exceeded: following error 2.000 mm (limit 1 mm)'
