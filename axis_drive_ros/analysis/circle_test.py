# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The ISO 230-4 circular test of a run: its measured circle, metrics and the prediction.

The test's program (:func:`~axis_drive_ros.model.gcode.circle_test_program`) runs a
lead-in arc, the measured full circle and a lead-out arc on one circle; the measured part
is the time the interpolator spends on the measured circle's segment, and the path there is
the slides' positions (X and Y) at those steps.  The metrics are :mod:`.contour`'s, beside
the steady state two first-order position loops of gains Kv_x, Kv_y predict
(:func:`~.contour.first_order_circle`; docs/gcode.md, "axis-sim circle").
"""

from __future__ import annotations

import numpy as np

from .contour import circular_deviation, first_order_circle, fit_ellipse, reversal_spikes


def measured_window(plan, line: int) -> tuple[float, float]:
    """Start and end (s) of the segment of program line ``line`` in ``plan``."""
    lines = [seg.line for seg in plan.segments]
    i = lines.index(line)
    return float(plan.starts[i]), float(plan.starts[i + 1])


def measured_points(time, x, y, window) -> np.ndarray:
    """The (n, 2) XY points of the samples at ``time`` within ``window`` = (start, end)."""
    start, end = window
    inside = (np.asarray(time) >= start) & (np.asarray(time) < end)
    return np.column_stack([np.asarray(x)[inside], np.asarray(y)[inside]])


def circle_metrics(points, centre, radius: float, speed: float, kv_x: float,
                   kv_y: float, clockwise: bool = False) -> dict:
    """One direction's metrics (m, deg) and the first-order prediction.

    ``circular_deviation`` (G), ``radial_deviation_max``/``_min`` (F_max, F_min),
    ``mean_radial_deviation`` (minus the radius loss), the least-squares circle,
    ``reversal_spikes`` (deg -> m at 0, 90, 180, 270), ``ellipse`` (the fitted one:
    ``major``, ``minor``, ``angle_deg``) and ``predicted`` (``radius_loss``, ``major``,
    ``minor``, ``angle_deg`` of :func:`~.contour.first_order_circle` for ``kv_x``,
    ``kv_y`` and the direction), with ``kv_x``, ``kv_y`` (1/s).
    """
    metrics = circular_deviation(points, centre, radius)
    metrics['radius_loss'] = -metrics['mean_radial_deviation']
    metrics['reversal_spikes'] = {f'{angle:g}': spike for angle, spike in
                                  reversal_spikes(points, centre, radius).items()}
    ellipse = fit_ellipse(points)
    metrics['ellipse'] = {key: ellipse[key] for key in ('major', 'minor', 'angle_deg')}
    metrics['predicted'] = first_order_circle(radius, speed, kv_x, kv_y, clockwise)
    metrics['kv_x'], metrics['kv_y'] = kv_x, kv_y
    return metrics
