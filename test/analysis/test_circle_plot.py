# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""circle.png: the magnified radial deviation drawn, and the magnification chosen."""

import math

import numpy as np
import pytest

from axis_drive_ros.analysis.circle_plot import default_magnification, plot_circle, polar_trace

R = 0.05


def test_the_drawn_radius_is_the_magnified_deviation():
    theta = np.array([0.0, 1.0, 2.5, -2.0])
    deviation = np.array([2e-6, -3e-6, 0.0, 1e-6])
    centre = (0.01, -0.02)
    points = np.column_stack([centre[0] + (R + deviation) * np.cos(theta),
                              centre[1] + (R + deviation) * np.sin(theta)])
    angle, shown = polar_trace(points, centre, R, 1000.0)
    assert angle == pytest.approx(theta, abs=1e-12)
    assert shown == pytest.approx(R + 1000.0 * deviation, abs=1e-12)


@pytest.mark.parametrize('largest, expected', [(5e-6, 2000.0), (1e-6, 10000.0),
                                               (2.6e-5, 200.0), (0.0, 1.0)])
def test_the_magnification_is_a_1_2_5_step_drawing_the_largest_within_a_quarter(largest,
                                                                               expected):
    # 0.25 R / largest: 2500 -> 2000, 12500 -> 10000, 480.8 -> 200
    assert default_magnification(largest, R) == expected


def test_the_plot_is_written_for_both_directions(tmp_path):
    theta = np.linspace(0, 2 * math.pi, 2000, endpoint=False)
    paths = {f'{way}': np.column_stack([(R - d) * np.cos(theta), (R - d) * np.sin(theta)])
             for way, d in (('ccw', 3e-6), ('cw', 5e-6))}
    out = tmp_path / 'circle.png'
    assert plot_circle(paths, (0.0, 0.0), R, str(out)) == 2000.0
    assert out.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n' and out.stat().st_size > 10000
