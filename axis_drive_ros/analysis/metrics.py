# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Run metrics from a recorded time series (paper Fig. 6 quantities and more).

The load's outputs at step ``k`` describe the drive motion it was sent at ``k - 1``
(one exchange of latency), so slide kinematics here are taken from the drive's own
angle and speed at ``t_k`` and the load's (constant) transmission ratio.
"""

from __future__ import annotations

import math

import numpy as np

from ..model.modules import LOAD_TERMS
from ..model.tuning import rise_time


def slide_motion(trace) -> tuple[np.ndarray, np.ndarray]:
    """Slide position (m) and speed (m/s) at the sample instants ``t_k``."""
    rad_per_m = trace['load.motor_angle_per_metre']
    return trace['drive.angle'] / rad_per_m, trace['drive.speed'] / rad_per_m


def settling_time(t, v, target, start, until, band=0.02) -> float:
    """Time from ``start`` until ``v`` last enters ``target * (1 +- band)`` before ``until``."""
    window = (t >= start) & (t <= until)
    outside = np.abs(v - target) > band * abs(target)
    idx = np.flatnonzero(window & outside)
    if not window.any():
        return math.nan
    if idx.size == 0:
        return 0.0
    last = idx[-1]
    if t[last] >= until or last + 1 >= len(t):
        return math.nan
    return float(t[last + 1] - start)


def motion_end(demand_params) -> float:
    """Time at which the demanded motion ends (s); infinite for a sine."""
    from ..model.demand import DemandGenerator
    return DemandGenerator(demand_params).motion_end_time()


def compute_metrics(trace, demand_params, wall_time: float | None = None) -> dict:
    """Every metric of ``metrics.json`` (SI units; ``*_um`` fields in micrometres)."""
    t = trace.time
    x, v = slide_motion(trace)
    x_star = trace['controller.demand_position']
    error = x_star - x
    peak = demand_params.peak_velocity
    current = trace['drive.current']
    torque = trace['drive.motor_torque']
    out = {
        'profile': demand_params.profile,
        'duration_s': float(t[-1]),
        'steps': int(len(t) - 1),
        'exchange_period_s': float(trace.dt),
        'max_following_error_m': float(np.max(np.abs(error))),
        # The final error is steady-state only once the motion has ended.
        'steady_state_error_m': (float(abs(error[-1])) if t[-1] >= motion_end(demand_params)
                                 else math.nan),
        'peak_speed_m_per_s': float(np.max(np.abs(v))),
        'peak_current_a': float(np.max(np.abs(current))),
        'rms_current_a': float(np.sqrt(np.mean(current ** 2))),
        'peak_torque_nm': float(np.max(np.abs(torque))),
        'rms_torque_nm': float(np.sqrt(np.mean(torque ** 2))),
        'peak_voltage_v': float(np.max(np.abs(trace['drive.voltage']))),
    }
    out['max_following_error_um'] = out['max_following_error_m'] * 1e6
    out['steady_state_error_um'] = out['steady_state_error_m'] * 1e6
    for term in LOAD_TERMS:
        tt = trace['load.torque_' + term]
        out[f'rms_torque_{term}_nm'] = float(np.sqrt(np.mean(tt ** 2)))
    rise = overshoot = settle = cruise_error = math.nan
    if demand_params.profile == 'trapezoid':
        p = demand_params
        rise = rise_time(t, v, peak)
        t_cruise = p.start_time + peak / p.acceleration
        t_decel = t_cruise + p.cruise_time
        overshoot = max(0.0, (float(np.max(v)) - peak) / peak * 100.0)
        settle = settling_time(t, v, peak, p.start_time, t_decel)
        i = int(round(t_decel / trace.dt))
        if i < len(t):
            cruise_error = float(abs(error[i]))
    out.update(rise_time_s=rise, overshoot_pct=overshoot, settling_time_s=settle,
               cruise_following_error_m=cruise_error)
    if wall_time is not None:
        out['wall_time_s'] = float(wall_time)
        out['real_time_factor'] = float(t[-1] / wall_time) if wall_time > 0 else math.inf
    return {k: (None if isinstance(val, float) and not math.isfinite(val) else val)
            for k, val in out.items()}
