# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A host's test of its input values: any non-finite value is refused, naming it; large
finite values are taken, even where their sum overflows.  The drive is fed by hand: no
other node, nothing spun."""

import os

import pytest

from axis_drive_ros import runner
from axis_drive_ros.interface.stamps import stamp_of
from axis_drive_ros.interface.topics import every_codec
from axis_drive_ros.interface.wire import clock_bytes, wire_for
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.nodes.host import ModuleHost
from axis_drive_ros.nodes.lockstep import ros_session

DT_NS = 1_000_000
INF, NAN = float('inf'), float('nan')


def fed_drive(tmp_path, torques):
    """The drive's participant after its inputs of step 0, ``reaction_torque`` from
    ``torques`` (signal -> value, 0 elsewhere): its step and its error."""
    machine = Machine.default().with_overrides(['run.duration=0.01'])
    params = runner.write_params(machine, os.path.join(tmp_path, 'params.yaml'), {},
                                 runner.run_participants(machine))
    with ros_session(runner.ros_args(params, '/inputs'), signal_handlers=False):
        host = ModuleHost('drive')
        try:
            lockstep = host.lockstep
            lockstep.on_clock(clock_bytes(*stamp_of(1, DT_NS)))
            for topic in lockstep.input_topics:
                wire = wire_for(every_codec()[topic])
                values = [torques.get(s, 0.0) if topic == 'reaction_torque' else 0.0
                          for s in wire.codec.signals]
                lockstep.on_input(topic, wire.encode(*stamp_of(0, DT_NS), values))
            return lockstep.k, lockstep.error
        finally:
            host.destroy_node()


@pytest.mark.parametrize('torques, name', [
    ({'load_torque': NAN}, 'load_torque'), ({'load_torque_slope': INF}, 'load_torque_slope'),
    ({'load_torque': 1.0, 'reference_speed': -INF}, 'reference_speed'),
    ({'load_torque': INF, 'reference_speed': -INF}, 'load_torque')])   # sum NaN, not inf
def test_a_non_finite_input_is_refused_naming_it(tmp_path, torques, name):
    k, error = fed_drive(tmp_path, torques)
    assert k == 0 and error.startswith(f'rejected input: reaction_torque step 0: non-finite '
                                       f'{name} = ')


def test_finite_inputs_whose_sum_overflows_are_taken(tmp_path):
    k, error = fed_drive(tmp_path, {'load_torque': 1e308, 'load_torque_slope': 1e308})
    assert (k, error) == (1, None)
