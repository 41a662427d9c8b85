# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A participant the stock run does not have: it reads the motor speed and publishes nothing.

``python speed_watch.py OUT.npy --ros-args ...`` joins the run as ``speed_watch`` (the clock
waits for its ``lockstep/done`` at every step) and saves the speeds it was given.
"""

import sys

import numpy as np

from axis_drive_ros.nodes.participant import Participant, main


class SpeedWatch:
    """A law without outputs: it keeps the speed of every step it is given."""

    def __init__(self):
        self.seen = []

    def initial_state(self):
        return None

    def output(self, k, x):
        return ()

    def update(self, k, x, u):
        self.seen.append(u[0])
        return x


if __name__ == '__main__':
    law = SpeedWatch()
    code = main('speed_watch', lambda node: Participant(node, law, ['velocity/speed'], []))
    np.save(sys.argv[1], np.array(law.seen, dtype=np.float64))
    sys.exit(code)
