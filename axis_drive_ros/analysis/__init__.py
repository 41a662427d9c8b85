# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
