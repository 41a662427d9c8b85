# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Modular CNC feed-axis simulation (Pislaru, Ford, Freeman) on a lockstep clock."""

__version__ = '0.1.0'
