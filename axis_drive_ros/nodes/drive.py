# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The drive node: hosts the core's drive module on the lockstep clock."""

import sys

from .host import main_for


def main(args=None) -> int:
    return main_for('drive', args)


if __name__ == '__main__':
    sys.exit(main())
