# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""What travels between the modules, without ROS: topics, stamps, CDR, QoS as plain data.

Above the model, below the bag and the nodes (docs/architecture.md); never imports rclpy.
"""
