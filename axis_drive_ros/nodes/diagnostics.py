# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""/diagnostics for a lockstep node: the module's condition monitoring plus step latency.

Statuses are gathered every step and published every ``period`` steps (sim time, so
the rate does not depend on how fast the machine runs); each published status is the
worst one seen in the period, so a short excursion (an ERROR for one step) is never
lost between two publications.
"""

from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

DIAGNOSTICS_TOPIC = '/diagnostics'
LEVELS = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR)
# Transient-local: a monitor that joins late still sees the last 50 reports (an alarm
# raised before it was discovered is not lost); volatile subscribers are compatible.
DIAGNOSTICS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)


class DiagnosticsReporter:
    """Watches a module's outputs every step; publishes their statuses every ``period``.

    ``levels(y)`` gives the levels of the statuses of the outputs ``y``; ``diagnose(y)``
    the statuses themselves, ``(name, level, message, values)``.  Only the levels are
    computed every step: the statuses are made, when publishing, from the first outputs
    of the period at which each status was at its worst.
    """

    def __init__(self, node, hardware_id: str, period: int, stamp_of, levels, diagnose):
        self.node = node
        self.pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, DIAGNOSTICS_QOS)
        self.prefix = node.get_fully_qualified_name().lstrip('/')
        self.hardware_id = hardware_id
        self.period = period
        self.stamp_of = stamp_of
        self.levels, self.diagnose = levels, diagnose
        self.worst: list[tuple] = []     # per status: (level, outputs), this period
        self.extra: dict[str, tuple] = {}
        self.last_wall = time.perf_counter()
        self.steps = 0
        self.max_latency = 0.0

    def observe(self, k: int, y) -> None:
        now = time.perf_counter()
        latency, self.last_wall = now - self.last_wall, now
        self.steps += 1
        if latency > self.max_latency:
            self.max_latency = latency
        levels = self.levels(y)
        worst = self.worst
        if not worst:
            worst.extend((level, y) for level in levels)
        else:
            for j, level in enumerate(levels):
                if level > worst[j][0]:
                    worst[j] = (level, y)
        if k % self.period == 0:
            self.publish(k)

    def publish_now(self, k: int, statuses) -> None:
        """Publish at once, with ``statuses`` added (for a fault that ends the run)."""
        for status in statuses:
            self.extra[status[0]] = status
        self.publish(k)

    def publish(self, k: int) -> None:
        msg = DiagnosticArray()
        msg.header.stamp.sec, msg.header.stamp.nanosec = self.stamp_of(k)
        statuses = []
        for j, (level, y) in enumerate(self.worst):   # the level as it was detected
            name, _, message, values = self.diagnose(y)[j]
            statuses.append((name, level, message, values))
        statuses += self.extra.values()
        statuses.append(('step latency', 0, f'max {self.max_latency * 1e3:.2f} ms per step',
                         {'max_step_latency_s': self.max_latency, 'steps': self.steps}))
        for name, level, message, values in statuses:
            st = DiagnosticStatus(level=LEVELS[level], name=f'{self.prefix}: {name}',
                                  message=message, hardware_id=self.hardware_id)
            st.values = [KeyValue(key=key, value=f'{v:.9g}' if isinstance(v, float) else str(v))
                         for key, v in values.items()]
            msg.status.append(st)
        self.pub.publish(msg)
        self.worst.clear()
        self.extra.clear()
        self.steps = 0
        self.max_latency = 0.0
