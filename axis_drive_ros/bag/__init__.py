# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""rosbag2 (MCAP) bags of a run: topic definitions, writer, reader."""
