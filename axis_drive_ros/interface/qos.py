# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The lockstep topics' QoS as plain data, no ROS needed to read it.

The nodes build their rclpy profiles from it (:func:`axis_drive_ros.nodes.lockstep.qos_profile`)
and the bag records it as ``offered_qos_profiles``: one source for both.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Qos:
    """A QoS profile by its policies' rclpy names, lower case; durations in ns, 0 unset."""

    history: str
    depth: int
    reliability: str
    durability: str
    deadline_ns: int = 0
    lifespan_ns: int = 0
    liveliness: str = 'system_default'
    liveliness_lease_duration_ns: int = 0
    avoid_ros_namespace_conventions: bool = False


# Reliable and transient-local: a subscriber matched after a message was sent still
# gets it, so the first messages after discovery cannot be lost.  The depth covers the
# steps one participant can be ahead of another (one) with a wide margin.
LOCKSTEP = Qos(history='keep_last', depth=20, reliability='reliable',
               durability='transient_local')
# The clock keeps as deep a history, so an observer trailing by a few steps (the
# recorder) still gets every /clock message.
CLOCK = LOCKSTEP

# The machine's state for ROS tools (robot_state_publisher, RViz, Foxglove): /joint_states
# and /tf as sensor and tf2 publishers offer them, /robot_description latched as
# robot_state_publisher offers it (a subscriber that comes late still gets the URDF).
MACHINE_STATE = Qos(history='keep_last', depth=10, reliability='reliable',
                    durability='volatile')
ROBOT_DESCRIPTION = Qos(history='keep_last', depth=1, reliability='reliable',
                        durability='transient_local')
