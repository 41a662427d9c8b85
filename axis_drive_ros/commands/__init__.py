# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The ``axis-sim`` commands beside ``run`` (cli.py): what they share, analyze and sweep."""
