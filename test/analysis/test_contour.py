# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Contouring and circular-test metrics on synthetic trajectories with known answers."""

import math

import numpy as np
import pytest

from axis_drive_ros.analysis.contour import (
    circular_deviation,
    corner_overshoot,
    first_order_circle,
    fit_ellipse,
    following_error,
    least_squares_circle,
    path_distance,
    reversal_spikes,
)
from axis_drive_ros.model.gcode import parse

MM = 1e-3
R = 50 * MM


def circle_points(radius_of_angle, n=20000, centre=(0.0, 0.0)):
    theta = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    r = radius_of_angle(theta)
    return np.column_stack([centre[0] + r * np.cos(theta), centre[1] + r * np.sin(theta)])


def dense_path(segments, n=20001):
    """The programmed path as many points, from each segment's own geometry."""
    pieces = []
    for seg in segments:
        if seg.kind == 'arc':
            angle0 = math.atan2(seg.start[1] - seg.centre[1], seg.start[0] - seg.centre[0])
            theta = angle0 + np.linspace(0.0, seg.sweep, n)
            pieces.append(np.column_stack([seg.centre[0] + seg.radius * np.cos(theta),
                                           seg.centre[1] + seg.radius * np.sin(theta)]))
        else:
            pieces.append(np.linspace(seg.start[:2], seg.end[:2], n))
    return np.concatenate(pieces)


def test_the_normal_distance_matches_brute_force_on_a_path_of_lines_and_arcs():
    segments = parse('G1 X20 F600\nG3 X30 Y10 R10\nG1 Y25\nG2 X40 Y25 I5 J0\nG1 X10 Y0')
    rng = np.random.default_rng(14)
    points = rng.uniform([-5 * MM, -8 * MM], [45 * MM, 35 * MM], size=(400, 2))
    got, _ = path_distance(points, segments)
    path = dense_path(segments)
    truth = np.array([np.linalg.norm(path - p, axis=1).min() for p in points])
    # The dense path is a chord polygon 1 um or finer: within 1e-8 m of the true distance.
    assert np.abs(got - truth).max() <= 1e-8
    assert got.max() > 5 * MM                       # points far from the path too


def test_the_normal_distance_of_an_offset_path_is_the_offset():
    segments = parse('G1 X20 F600\nG3 X30 Y10 R10')
    along = np.column_stack([np.linspace(1, 19, 50) * MM, np.full(50, 0.3 * MM)])
    theta = np.linspace(-math.pi / 2 + 0.1, -0.1, 50)
    around = np.column_stack([20 * MM + 9.7 * MM * np.cos(theta),
                              10 * MM + 9.7 * MM * np.sin(theta)])
    distance, nearest = path_distance(np.concatenate([along, around]), segments)
    assert distance == pytest.approx(np.full(100, 0.3 * MM), abs=1e-15)
    assert list(nearest) == [0] * 50 + [1] * 50


def test_the_normal_distance_is_three_dimensional_for_xyz_points():
    # A plunge to Z -2, a line climbing in XZ to (3, 0, 4), then an arc in the XY plane at
    # Z 4 mm about (3, 2), from -90 to 0 deg.  Distances by hand (mm):
    segments = parse('G1 Z-2 F600\nG1 X3 Z4\nG3 X5 Y2 R2')
    points = np.array([[-0.5, 0.0, -1.0],    # 0.5 beside the plunge
                       [0.0, 0.0, 4.0],      # the climb: t = 36/45, foot (2.4, 0, 2.8)
                       [5.0, 0.0, 4.3],      # at -45 deg, 2 sqrt 2 from the centre, 0.3 up
                       [3.0 + 2 * math.cos(-0.5), 2 + 2 * math.sin(-0.5), 5.0]]) * MM
    expected = np.array([0.5, math.hypot(2.4, 1.2), math.hypot(2 * math.sqrt(2) - 2, 0.3),
                         1.0]) * MM
    distance, _ = path_distance(points, segments)
    assert distance == pytest.approx(expected, abs=1e-12)
    # XY points measure against the path's XY projection: the climb and the height above
    # the arc do not count there.
    flat, _ = path_distance(points[:, :2], segments)
    assert flat[1] == pytest.approx(0.0, abs=1e-15) and flat[3] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize('overshoot', [0.0, 0.02 * MM, 0.1 * MM])
def test_corner_overshoot_is_the_excursion_beyond_the_corner(overshoot):
    # Along X to (10, 0), then up Y; the actual path bulges out past x = 10 by `overshoot`
    # (a bump peaking at y = 0.5 mm), and cuts the corner by 0.05 mm on the way in.
    segments = parse('G1 X10 F600\nY10')
    x_in = np.linspace(0, 9.95, 400) * MM
    y_up = np.linspace(0, 5, 401) * MM      # a sample at the bump's peak
    bump = overshoot * np.exp(-((y_up - 0.5 * MM) / (0.2 * MM)) ** 2)
    points = np.concatenate([np.column_stack([x_in, np.zeros(400)]),
                             np.column_stack([10 * MM + bump, y_up])])
    (corner,) = corner_overshoot(points, segments)
    assert corner['line'] == 2 and corner['corner'] == pytest.approx((10 * MM, 0.0))
    assert corner['overshoot'] == pytest.approx(overshoot, rel=1e-6, abs=1e-15)


def test_corner_overshoot_of_an_acute_corner_along_the_incoming_direction():
    # In along +X to (10, 0), out back at 135 deg; the actual path carries on along +X by
    # 0.07 mm first: beyond the outgoing line by 0.07 sin(135 deg).
    segments = parse('G1 X10 F600\nX5 Y5')
    out = np.array([-1.0, 1.0]) / math.sqrt(2)
    points = np.concatenate([
        np.column_stack([np.linspace(0, 10.07, 300) * MM, np.zeros(300)]),
        np.array([10.07 * MM, 0.0]) + np.linspace(0, 3 * MM, 300)[:, None] * out])
    (corner,) = corner_overshoot(points, segments)
    assert corner['overshoot'] == pytest.approx(0.07 * MM * math.sin(math.radians(135)))


def test_tangent_junctions_are_not_corners():
    assert corner_overshoot(np.zeros((3, 2)), parse('G1 X10 F600\nG3 X20 Y10 R10')) == []


def test_following_error_per_axis():
    demand = np.column_stack([np.linspace(0, 1, 5), np.zeros(5)])
    actual = demand - [[0.0, 0.0], [0.1, 0.0], [0.2, -0.1], [0.1, 0.0], [0.0, 0.0]]
    error = following_error(demand, actual)
    assert error['max_abs'] == pytest.approx([0.2, 0.1])
    assert error['rms'] == pytest.approx([math.sqrt(0.06 / 5), math.sqrt(0.01 / 5)])


def test_a_smaller_circle_is_a_radial_deviation_not_a_circular_one():
    d_r = 7e-6
    got = circular_deviation(circle_points(lambda t: np.full_like(t, R - d_r)), (0, 0), R)
    assert got['circular_deviation'] == pytest.approx(0.0, abs=1e-15)
    assert got['radial_deviation_max'] == pytest.approx(-d_r, abs=1e-15)
    assert got['radial_deviation_min'] == pytest.approx(-d_r, abs=1e-15)
    assert got['mean_radial_deviation'] == pytest.approx(-d_r, abs=1e-15)


def test_a_four_lobed_path_has_its_band_as_circular_deviation():
    # r = R - dR (1 + cos 4 theta) / 2: between R - dR and R, centred (no cos/sin theta
    # term), so G = dR, F_max = 0, F_min = -dR.
    d_r = 5e-6
    points = circle_points(lambda t: R - d_r * (1 + np.cos(4 * t)) / 2)
    got = circular_deviation(points, (0.0, 0.0), R)
    assert got['circular_deviation'] == pytest.approx(d_r, rel=1e-6)
    assert got['radial_deviation_max'] == pytest.approx(0.0, abs=1e-15)
    assert got['radial_deviation_min'] == pytest.approx(-d_r, rel=1e-9)


def test_an_off_centre_circle_has_radial_but_no_circular_deviation():
    e = 3e-6
    points = circle_points(lambda t: np.full_like(t, R), centre=(e, 0.0))
    got = circular_deviation(points, (0.0, 0.0), R)
    assert (got['lsc_x'], got['lsc_y'], got['lsc_radius']) == pytest.approx((e, 0.0, R),
                                                                           abs=1e-15)
    assert got['circular_deviation'] == pytest.approx(0.0, abs=1e-14)
    assert got['radial_deviation_max'] == pytest.approx(e, rel=1e-6)
    assert got['radial_deviation_min'] == pytest.approx(-e, rel=1e-6)


def test_the_least_squares_circle_of_a_noisy_arc():
    rng = np.random.default_rng(230)
    theta = rng.uniform(0.2, 2.0, 3000)       # a part of the circle only: Kasa is biased
    r = 0.02 + rng.normal(0.0, 2e-4, theta.size)
    points = np.column_stack([0.1 + r * np.cos(theta), -0.2 + r * np.sin(theta)])
    centre, radius = least_squares_circle(points)
    # The geometric fit's optimality: the residual's gradient vanishes.
    rel = points - centre
    dist = np.linalg.norm(rel, axis=1)
    gradient = np.column_stack([-rel / dist[:, None], -np.ones(theta.size)]).T @ (dist - radius)
    assert np.abs(gradient).max() <= 1e-12
    assert math.dist(centre, (0.1, -0.2)) < 1e-4 and abs(radius - 0.02) < 1e-4


def test_reversal_spikes_at_the_quadrants_with_their_sign():
    heights = {0.0: 4e-6, 90.0: 2.5e-6, 180.0: -3e-6, 270.0: 1e-6}
    width = math.radians(1.0)

    def radius(theta):
        r = np.full_like(theta, R - 2e-6)
        for quadrant, h in heights.items():
            off = (theta - math.radians(quadrant) + math.pi) % (2 * math.pi) - math.pi
            r += h * np.exp(-0.5 * (off / width) ** 2)
        return r
    spikes = reversal_spikes(circle_points(radius, n=36000), (0.0, 0.0), R)
    for quadrant, h in heights.items():
        assert spikes[quadrant] == pytest.approx(h, rel=1e-4)


def test_no_spike_where_the_path_has_no_points():
    theta = np.linspace(0.3, 1.2, 500)                # only between 17 and 69 deg
    points = np.column_stack([R * np.cos(theta), R * np.sin(theta)])
    assert all(math.isnan(v) for v in reversal_spikes(points, (0, 0), R).values())


@pytest.mark.parametrize('angle_deg', [45.0, 135.0, 10.0])
def test_the_best_fit_ellipse_of_a_rotated_ellipse(angle_deg):
    a, b = R + 4e-6, R - 3e-6
    t = np.linspace(0, 2 * math.pi, 5000, endpoint=False)
    c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    x, y = a * np.cos(t), b * np.sin(t)
    got = fit_ellipse(np.column_stack([c * x - s * y, s * x + c * y]), centre=(0, 0))
    assert got['major'] == pytest.approx(a, rel=1e-12)
    assert got['minor'] == pytest.approx(b, rel=1e-12)
    assert got['angle_deg'] == pytest.approx(angle_deg, abs=1e-6)


def first_order_loop(kv, radius, speed, t, phase_axis):
    """A position loop x' = Kv (x* - x) following one axis of the circle from rest at the
    circle's start, in closed form: steady state R g cos(w t - phi) plus the decaying
    transient, g = 1/sqrt(1 + (w/Kv)^2), phi = atan(w/Kv)."""
    w = speed / radius
    g, phi = 1 / math.sqrt(1 + (w / kv) ** 2), math.atan(w / kv)
    wave = np.cos if phase_axis == 'x' else np.sin
    steady = radius * g * wave(w * t - phi)
    start = radius if phase_axis == 'x' else 0.0
    return steady + (start - radius * g * wave(-phi)) * np.exp(-kv * t)


@pytest.mark.parametrize('kv, speed', [(30.0, 0.05), (16.7, 0.1), (50.0, 0.2)])
def test_the_radius_loss_of_a_first_order_loop_is_the_analytic_one(kv, speed):
    t = np.arange(40000) * 1e-4
    t = t[t > 20 / kv]                       # the transient gone (e^-20)
    points = np.column_stack([first_order_loop(kv, R, speed, t, 'x'),
                              first_order_loop(kv, R, speed, t, 'y')])
    got = circular_deviation(points, (0.0, 0.0), R)
    loss = R * (1 - 1 / math.sqrt(1 + (speed / (R * kv)) ** 2))
    assert -got['mean_radial_deviation'] == pytest.approx(loss, rel=0.02)
    assert got['radial_deviation_max'] == pytest.approx(-loss, rel=0.02)
    assert got['circular_deviation'] < 0.01 * loss


@pytest.mark.parametrize('kv_x, kv_y, lagging', [(30.0, 25.0, 'y'), (25.0, 30.0, 'x')])
def test_mismatched_gains_make_the_analytic_ellipse(kv_x, kv_y, lagging):
    speed = 0.1
    w = speed / R
    t = np.arange(60000) * 1e-4
    t = t[t > 1.0]
    points = np.column_stack([first_order_loop(kv_x, R, speed, t, 'x'),
                              first_order_loop(kv_y, R, speed, t, 'y')])
    # x = A cos(theta), y = B sin(theta - delta): the unit circle's image under
    # T = [[A, 0], [-B sin d, B cos d]]; T T^T = [[A^2, -AB sin d], [-AB sin d, B^2]].
    gain_x, gain_y = (1 / math.sqrt(1 + (w / kv) ** 2) for kv in (kv_x, kv_y))
    a, b = R * gain_x, R * gain_y
    delta = math.atan(w / kv_y) - math.atan(w / kv_x)
    mean, half = (a * a + b * b) / 2, math.hypot((a * a - b * b) / 2, a * b * math.sin(delta))
    angle = math.degrees(0.5 * math.atan2(-2 * a * b * math.sin(delta), a * a - b * b)) % 180
    got = fit_ellipse(points)
    assert got['major'] == pytest.approx(math.sqrt(mean + half), rel=1e-9)
    assert got['minor'] == pytest.approx(math.sqrt(mean - half), rel=1e-9)
    assert got['angle_deg'] == pytest.approx(angle, abs=1e-3)
    # Near 135 deg when Y lags, 45 deg when X does; the gains' magnitudes differ too
    # (A != B), which turns it by a few degrees: tan 2 alpha = -2 A B sin d / (A^2 - B^2).
    assert got['angle_deg'] == pytest.approx(135.0 if lagging == 'y' else 45.0, abs=5.0)
    assert (got['centre_x'], got['centre_y']) == pytest.approx((0.0, 0.0), abs=1e-12)


@pytest.mark.parametrize('kv_x, kv_y', [(30.0, 25.0), (25.0, 30.0), (20.0, 20.0)])
def test_the_predicted_first_order_circle_is_the_fitted_one(kv_x, kv_y):
    speed = 0.1
    t = np.arange(60000) * 1e-4
    t = t[t > 1.0]
    points = np.column_stack([first_order_loop(kv_x, R, speed, t, 'x'),
                              first_order_loop(kv_y, R, speed, t, 'y')])
    got = fit_ellipse(points)
    predicted = first_order_circle(R, speed, kv_x, kv_y)
    assert predicted['major'] == pytest.approx(got['major'], rel=1e-9)
    assert predicted['minor'] == pytest.approx(got['minor'], rel=1e-9)
    # The radius loss is the metric's: R - the mean |p| over one period evenly in time.
    one_period = points[:31416]                 # 2 pi / (v/R) = pi s
    mean_loss = R - np.linalg.norm(one_period, axis=1).mean()
    assert mean_loss == pytest.approx(predicted['radius_loss'], rel=1e-3)
    if kv_x == kv_y:
        assert math.isnan(predicted['angle_deg'])
        loss = R * (1 - 1 / math.sqrt(1 + (speed / (R * kv_x)) ** 2))
        assert predicted['radius_loss'] == pytest.approx(loss, rel=1e-12)
    else:
        assert predicted['angle_deg'] == pytest.approx(got['angle_deg'], abs=1e-3)


def euler_position_loop(demand, kv, dt):
    """x_k+1 = x_k + Kv dt (x*_k - x_k) per axis: at a constant speed v the following
    error settles at exactly v/Kv."""
    actual = np.zeros_like(demand)
    actual[0] = demand[0]
    for k in range(len(demand) - 1):
        actual[k + 1] = actual[k] + np.asarray(kv) * dt * (demand[k] - actual[k])
    return actual


@pytest.mark.parametrize('kv_x, kv_y', [(30.0, 30.0), (30.0, 20.0)])
def test_a_lag_along_the_path_is_a_following_error_not_a_contour_error(kv_x, kv_y):
    from axis_drive_ros.model.interpolator import AxisLimits, Interpolator
    segments = parse('G1 X100 Y100 F3000')
    limits = {axis: AxisLimits(velocity=0.1, acceleration=2.0, jerk=200.0) for axis in 'xy'}
    demand = Interpolator(segments, limits, 1e-3).sample()
    actual = euler_position_loop(demand.position[:, :2], [kv_x, kv_y], 1e-3)
    cruise = np.isclose(np.linalg.norm(demand.velocity, axis=1), 0.05, rtol=1e-12, atol=0)
    cruise &= demand.time > demand.time[np.argmax(cruise)] + 1.0   # the loop settled too
    v_axis = 0.05 / math.sqrt(2)
    lag = following_error(demand.position[cruise, :2], actual[cruise])
    assert lag['max_abs'] == pytest.approx([v_axis / kv_x, v_axis / kv_y], rel=1e-6)
    contour, _ = path_distance(actual[cruise], segments)
    expected = abs(v_axis / kv_x - v_axis / kv_y) / math.sqrt(2)
    assert contour == pytest.approx(np.full(contour.size, expected), abs=1e-9)
