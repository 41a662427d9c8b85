# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The cutting_force node: plays the configured cutting force profile on the lockstep clock.

Started only in a run with a profile (``cutting_force.cutting.profile`` not ``none``); it
publishes geometry_msgs/WrenchStamped on ``cutting_force`` stamped t_k, the force of step
k in ``wrench.force.x`` (frame ``slide``), which the load applies in its update of step k.
"""

import sys

from .host import main_for


def main(args=None) -> int:
    return main_for('cutting_force', args)


if __name__ == '__main__':
    sys.exit(main())
