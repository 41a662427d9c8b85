# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A participant the stock run does not have: it reads one signal, or none, and publishes
nothing.

``python watcher.py NAME OUT.npz [TOPIC/SIGNAL] [--stall] --ros-args ...`` joins the run as
``NAME`` (the clock waits for its ``lockstep/done`` at every step) and saves the steps it
computed (``k``) and the values it was given (``u``).  With ``--stall`` it stops answering
once it has computed step 1 (a participant stuck at the start).
"""

import sys

import numpy as np

from axis_drive_ros.nodes.participant import Participant, main


class Watcher:
    """A law without outputs: it keeps the step and the inputs of every update."""

    def __init__(self):
        self.steps, self.inputs = [], []

    def initial_state(self):
        return None

    def output(self, k, x):
        return ()

    def update(self, k, x, u):
        self.steps.append(k)
        self.inputs.append(list(u))
        return x


class Stalling(Participant):
    """Stuck after step 0: publishes nothing more, takes no step and never gives up."""

    def publish_outputs(self) -> None:
        if self.k == 0:
            return super().publish_outputs()
        self.window = -10 ** 9
        self.watchdog.cancel()


if __name__ == '__main__':
    own = sys.argv[1:sys.argv.index('--ros-args')] if '--ros-args' in sys.argv else sys.argv[1:]
    name, out, *signal = [a for a in own if a != '--stall']
    kind = Stalling if '--stall' in own else Participant
    law = Watcher()
    code = main(name, lambda node: kind(node, law, signal, []))
    np.savez(out, k=np.array(law.steps), u=np.array(law.inputs, dtype=np.float64))
    sys.exit(code)
