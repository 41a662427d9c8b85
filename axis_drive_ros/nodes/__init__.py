# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""rclpy nodes hosting the core modules on the lockstep clock (no physics here)."""
