# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Fault injection for the tests only: the axis nodes with hooks the installed ones lack.

``python -m faults NODE --ros-args ...`` (with test/ on ``PYTHONPATH``) runs node ``NODE``
with these extra parameters:

- ``inject_signal_at_step`` / ``inject_signal``: the node sends itself the signal (SIGKILL
  by default) at that step (hosts and clock before publishing it, recorder once written);
- ``inject_max_delay`` (hosts): a random delay [s] before each step's publication (so the
  hosts' messages arrive in another order at every step), a host's topics before its last
  (which also says its step is done) published in a random order: the stock hosts have at
  most one such topic;
- ``inject_stall_at_step`` (hosts): the node stops answering at that step.

The ``faulty_nodes`` fixture (conftest) makes the runner start these in every mode.
"""

import os
import random
import signal
import sys
import time

from axis_drive_ros.model.params import ParameterError
from axis_drive_ros.nodes import host, lockstep_clock, recorder

PARTICIPANT, CLOCK, RECORDER = (host.Participant, lockstep_clock.LockstepClock,
                                recorder.Recorder)


class Faults:
    """The injection parameters of ``node``, declared on the node when first needed."""

    def __init__(self, node):
        self.node = node
        get = {name: node.declare_parameter(name, default).value for name, default in (
            ('inject_signal_at_step', -1), ('inject_signal', 'SIGKILL'),
            ('inject_max_delay', 0.0), ('inject_stall_at_step', -1))}
        self.signal_step = int(get['inject_signal_at_step'])
        if get['inject_signal'] not in signal.Signals.__members__:
            raise ParameterError('inject_signal', get['inject_signal'],
                                 'a signal name such as SIGKILL')
        self.signal = signal.Signals[get['inject_signal']]
        self.max_delay = float(get['inject_max_delay'])
        self.stall_at = int(get['inject_stall_at_step'])
        self.rng = random.Random(node.get_name())

    def signal_at(self, k: int) -> None:
        if k == self.signal_step:
            print(f'test hook: {self.signal.name} at step {k} (wall {time.time():.6f})',
                  flush=True)
            os.kill(os.getpid(), self.signal)


def faults(node) -> Faults:
    # Declared lazily: the base constructors publish step 0 before they return.
    if '_faults' not in node.__dict__:
        node._faults = Faults(node)
    return node._faults


class FaultyParticipant(PARTICIPANT):
    """A module host's lockstep participant with the hooks."""

    def publish_outputs(self) -> None:
        f = faults(self.node)
        f.signal_at(self.k)
        if self.k == f.stall_at:
            self.node.get_logger().warning(f'test hook: not answering from step {self.k} on')
            self.window = self.limit = -10 ** 9  # never advance again (limit: this grant's)
            return
        if f.max_delay:
            time.sleep(f.rng.uniform(0.0, f.max_delay))
            *others, last = self.sends
            self.sends = f.rng.sample(others, len(others)) + [last]
        super().publish_outputs()


class FaultyClock(CLOCK):
    def publish_step(self) -> None:
        faults(self).signal_at(self.k)
        super().publish_step()


class FaultyRecorder(RECORDER):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        f, write_step = faults(self), self.bag.write_step

        def write_and_signal(k, box):
            write_step(k, box)
            f.signal_at(k)
        self.bag.write_step = write_and_signal


FAULTY = {(host, 'Participant'): FaultyParticipant,
          (lockstep_clock, 'LockstepClock'): FaultyClock, (recorder, 'Recorder'): FaultyRecorder}
"""Where each node class is looked up when a node is made -> its faulty form."""


def install() -> None:
    """Make this process build the faulty nodes (the nodes' mains look their class up)."""
    for (module, name), klass in FAULTY.items():
        setattr(module, name, klass)


def command(name: str) -> list[str]:
    """The command that runs the faulty node ``name`` (in place of runner.node_command)."""
    return [sys.executable, '-m', 'faults', name]


def main(name: str, args: list[str]) -> int:
    install()
    from axis_drive_ros.nodes import controller, drive, load
    mains = {'controller': controller.main, 'drive': drive.main, 'load': load.main,
             'lockstep_clock': lockstep_clock.main, 'recorder': recorder.main}
    return mains[name](args)


if __name__ == '__main__':
    sys.exit(main(sys.argv[1], [sys.argv[0], *sys.argv[2:]]))
