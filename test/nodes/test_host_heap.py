# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A host's memory of applied steps does not feed the garbage collector.

The participant remembers the last HISTORY applied steps (to tell an exact repeat from a
bad message).  Held as objects the cyclic collector tracks (a dict a step), they pile up
as survivors and set off full collections, tens of ms each, during a run; held as tuples
of numbers they are untracked by the collections they pass (an entry and the values in it
can take two).  The host is fed its inputs by hand: no
other node, nothing spun.
"""

import gc
import os

from axis_drive_ros import runner
from axis_drive_ros.interface.stamps import stamp_of
from axis_drive_ros.interface.topics import every_codec, publisher_of
from axis_drive_ros.interface.wire import clock_bytes, wire_for
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate
from axis_drive_ros.nodes.host import ModuleHost
from axis_drive_ros.nodes.lockstep import ros_session

STEPS = 50


def test_the_applied_steps_are_untracked_by_the_garbage_collector(tmp_path):
    machine = Machine.default().with_overrides([f'run.duration={STEPS / 1000}'])
    trace = simulate(machine)
    params = runner.write_params(machine, os.path.join(tmp_path, 'params.yaml'), {},
                                 runner.run_participants(machine))
    dt_ns = 1_000_000
    with ros_session(runner.ros_args(params, '/heap'), signal_handlers=False):
        host = ModuleHost('drive')
        try:
            lockstep = host.lockstep
            for pub in host.publishers:
                pub.publish = lambda data: None   # nobody listens; nothing is sent
            wires = {t: wire_for(every_codec()[t]) for t in lockstep.input_topics}
            for k in range(STEPS):
                lockstep.on_clock(clock_bytes(*stamp_of(k + 1, dt_ns)))   # the grant of k + 1
                for topic, wire in wires.items():
                    values = [float(trace.outputs[publisher_of(topic)][s][k])
                              for s in wire.codec.signals]
                    lockstep.on_input(topic, wire.encode(*stamp_of(k, dt_ns), values))
            assert lockstep.k == STEPS and lockstep.error is None
            applied = [entry for entry in lockstep.applied if entry is not None]
            assert len(applied) == STEPS
            for _ in range(3):   # dicts stay tracked whatever the number of collections
                gc.collect()
            assert not [entry for entry in applied if gc.is_tracked(entry)]
        finally:
            host.destroy_node()
