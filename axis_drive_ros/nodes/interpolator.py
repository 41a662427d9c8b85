# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The interpolator node: plays the part program's demand on the lockstep clock.

Started only in a run with a program (``interpolator.program.file`` not empty); it
publishes sensor_msgs/JointState on ``interpolator/demand`` stamped t_k: each axis's
demand (position, velocity, acceleration) of step k + 1, which the controller's update of
step k takes (``model.modules.InterpolatorModule``).
"""

import sys

from .host import main_for


def main(args=None) -> int:
    return main_for('interpolator', args)


if __name__ == '__main__':
    sys.exit(main())
