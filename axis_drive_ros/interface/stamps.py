# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Time on the wire: a step k is stamped k * dt in whole nanoseconds, never float time."""

from __future__ import annotations

from ..model.params import ParameterError


def step_nanoseconds(exchange_period: float) -> int:
    """The exchange period as a whole number of nanoseconds (the wire's time unit)."""
    dt_ns = round(exchange_period * 1e9)
    if dt_ns < 1 or abs(dt_ns - exchange_period * 1e9) > 1e-6:
        raise ParameterError('exchange_period', exchange_period,
                             'must be a whole number of nanoseconds')
    return dt_ns


def step_of(sec: int, nanosec: int, dt_ns: int) -> int:
    """Step index of a stamp; raises ValueError when it is not on the step grid."""
    t = sec * 1_000_000_000 + nanosec
    k, rest = divmod(t, dt_ns)
    if rest:
        raise ValueError(f'stamp {t} ns is not a whole step of {dt_ns} ns')
    return k


def stamp_of(k: int, dt_ns: int) -> tuple[int, int]:
    """(sec, nanosec) of step ``k``: integer arithmetic, no float time."""
    return divmod(k * dt_ns, 1_000_000_000)
