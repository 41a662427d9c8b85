# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""rclpy nodes hosting the core modules on the lockstep clock (no physics here)."""

import os

STARTED_BY = os.getppid()
"""The process that started this one, read before anything slow is imported: a node
that finds another parent later was orphaned before it could ask to end with it
(:func:`.lockstep.end_with_parent`)."""
