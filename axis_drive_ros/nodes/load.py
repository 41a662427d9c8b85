# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The load node: hosts the core's load module on the lockstep clock."""

import sys

from .host import main_for


def main(args=None) -> int:
    return main_for('load', args)


if __name__ == '__main__':
    sys.exit(main())
