# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The interpolator's limits are reached, not only kept: closed forms and derivatives.

test_interpolator checks that no axis exceeds its limits; a slower profile passes that
too.  Here the path speed of lines and arcs, the corner rule's junction speeds and the
demand's velocity and acceleration are checked against what docs/gcode.md and the
docstrings derive: the duration of the closed-form S-curve with the limits each kind of
segment allows, a junction passed at the largest speed within CORNER_SHARE of every
axis, and the demanded velocity and acceleration as the derivatives of the demanded
position (central differences, bounded by the jerk).
"""

import math

import numpy as np
import pytest
from test_interpolator import s_curve_time

from axis_drive_ros.model.gcode import GcodeError, parse
from axis_drive_ros.model.interpolator import CORNER_SHARE, AxisLimits, Interpolator

MM = 1e-3
KEEP = 1 - CORNER_SHARE
EQUAL = {axis: AxisLimits(velocity=0.2, acceleration=2.0, jerk=200.0) for axis in 'xyz'}
SOFT_JERK = {axis: AxisLimits(velocity=0.2, acceleration=10.0, jerk=50.0) for axis in 'xyz'}
UNEQUAL = {'x': AxisLimits(velocity=0.15, acceleration=3.0, jerk=500.0),
           'y': AxisLimits(velocity=0.05, acceleration=0.8, jerk=60.0),
           'z': AxisLimits(velocity=0.1, acceleration=1.0, jerk=100.0)}


def test_a_slanted_line_moves_at_the_limits_of_its_slowest_axis_share():
    # Direction (0.6, 0.8): axis i at path speed v moves at 0.6 v or 0.8 v, so the path
    # may go as fast as limit_i / share_i for each of speed, acceleration and jerk.
    (line,) = parse('G1 X30 Y40 F6000')
    duration = Interpolator([line], UNEQUAL, 1e-3).duration
    x, y = UNEQUAL['x'], UNEQUAL['y']
    speed = min(0.1, x.velocity / 0.6, y.velocity / 0.8)
    accel = KEEP * min(x.acceleration / 0.6, y.acceleration / 0.8)
    jerk = KEEP * min(x.jerk / 0.6, y.jerk / 0.8)
    assert duration == pytest.approx(s_curve_time(50 * MM, speed, accel, jerk), rel=1e-9)


def test_a_line_at_exactly_one_metre_per_second_ramps_up_and_down():
    limits = {'x': AxisLimits(velocity=2.0, acceleration=2.0, jerk=200.0)}
    duration = Interpolator(parse('G1 X1000 F60000'), limits, 1e-3).duration
    assert duration == pytest.approx(s_curve_time(1.0, 1.0, KEEP * 2.0, KEEP * 200.0),
                                     rel=1e-9)


def arc_limits(radius, feed, limits):
    """Path speed, acceleration and jerk on a circle, from _arc_limits' docstring budget.

    An axis sees a_t + v^2/r (each half the acceleration) and j_t + v^3/r^2 + 3 v a_t/r
    (each a third of the jerk), of the smaller of X's and Y's limits less CORNER_SHARE.
    """
    v_lim = min(limits[a].velocity for a in 'xy')
    a_lim = KEEP * min(limits[a].acceleration for a in 'xy')
    j_lim = KEEP * min(limits[a].jerk for a in 'xy')
    speed = min(feed, v_lim, math.sqrt(a_lim / 2 * radius),
                (j_lim / 3 * radius ** 2) ** (1 / 3))
    accel = min(a_lim / 2, j_lim / 3 * radius / (3 * speed))
    return speed, accel, j_lim / 3


@pytest.mark.parametrize('radius_mm, feed_mm_min, limits, binding', [
    (100, 30000, EQUAL, 'axis speed'),
    (10, 30000, EQUAL, 'centripetal acceleration'),
    (10, 30000, SOFT_JERK, 'centripetal jerk and the tangential acceleration by jerk'),
    (10, 3000, EQUAL, 'feed'),
])
def test_a_full_circle_takes_the_s_curve_time_of_its_arc_limits(radius_mm, feed_mm_min,
                                                                 limits, binding):
    (circle,) = parse(f'G3 I{-radius_mm} J0 F{feed_mm_min}')
    duration = Interpolator([circle], limits, 1e-3).duration
    speed, accel, jerk = arc_limits(radius_mm * MM, feed_mm_min * MM / 60, limits)
    expected = s_curve_time(2 * math.pi * radius_mm * MM, speed, accel, jerk)
    assert duration == pytest.approx(expected, rel=1e-9), binding


def reserve_use(speed, du, dc, limits, dt):
    """The largest share of an axis's corner reserve that passing at ``speed`` uses.

    The corner rule: a step v |du| in velocity is a sampled jerk v |du| / dt^2 and
    acceleration v |du| / dt, a step v^2 |dc| in acceleration a jerk v^2 |dc| / dt.
    """
    use = 0.0
    for axis, step_u, step_c in zip('xyz', np.abs(du), np.abs(dc)):
        lim = limits[axis]
        jerk = speed * step_u / dt ** 2 + speed ** 2 * step_c / dt
        use = max(use, jerk / (CORNER_SHARE * lim.jerk),
                  speed * step_u / dt / (CORNER_SHARE * lim.acceleration))
    return use


R = 10 * MM
# Tangents and curvature vectors by hand: an arc of radius R about (20, 15) mm starts at
# (20, 5) going +X counter-clockwise; one about (20, -5) mm starts there going +X
# clockwise; the curvature points from the start to the centre, 1/R long.
CORNERS = {
    'line into a ccw arc, tangent': ('G0 Y5\nG1 X20 F6000\nG3 X30 Y15 R10',
                                     (0, 0, 0), (0, 1 / R, 0)),
    'line into a cw arc, tangent': ('G0 Y5\nG1 X20 F6000\nG2 X30 Y-5 R10',
                                    (0, 0, 0), (0, -1 / R, 0)),
    'ccw arc into a line, tangent': ('G0 X20 Y5\nG3 X30 Y15 I0 J10 F6000\nG1 Y40',
                                     (0, 0, 0), (1 / R, 0, 0)),
    'line into a ccw arc at a right angle': ('G0 X20 Y-15\nG1 Y5 F6000\nG3 X30 Y15 R10',
                                             (1, -1, 0), (0, 1 / R, 0)),
}


@pytest.mark.parametrize('name', CORNERS)
def test_a_junction_is_passed_at_the_largest_speed_within_every_axis_reserve(name):
    program, du, dc = CORNERS[name]
    segments = parse(program)
    interpolator = Interpolator(segments, EQUAL, 1e-3)
    speed = interpolator.junction_speeds[len(segments) - 1]
    assert reserve_use(speed, du, dc, EQUAL, 1e-3) == pytest.approx(1.0, rel=1e-9)


def test_a_corner_on_a_long_period_is_bounded_by_the_acceleration_reserve():
    # dt 10 ms, a / j = 1 ms < dt: a right angle's velocity step v / dt of acceleration
    # reaches CORNER_SHARE of the acceleration before v / dt^2 reaches that of the jerk.
    limits = {axis: AxisLimits(velocity=0.2, acceleration=0.5, jerk=500.0) for axis in 'xy'}
    interpolator = Interpolator(parse('G1 X40 F3000\nY30'), limits, 1e-2)
    assert interpolator.junction_speeds[1] == pytest.approx(CORNER_SHARE * 0.5 * 1e-2,
                                                            rel=1e-12)


@pytest.mark.parametrize('program', ['G1 X30 Y40 F6000', 'G3 I-10 J0 F3000',
                                     'G2 X20 Y0 R10 F3000'])
def test_the_demanded_velocity_and_acceleration_are_the_positions_derivatives(program):
    # Central differences of the sampled positions: off the velocity by at most
    # j dt^2 / 6, off the acceleration by at most j dt (a is Lipschitz with constant j).
    dt = 1e-4
    demand = Interpolator(parse(program), EQUAL, dt).sample()
    p = demand.position
    velocity = (p[2:] - p[:-2]) / (2 * dt)
    acceleration = (p[2:] - 2 * p[1:-1] + p[:-2]) / dt ** 2
    jerk = EQUAL['x'].jerk
    assert np.abs(demand.velocity[1:-1] - velocity).max() <= jerk * dt ** 2 / 6 + 1e-12
    assert np.abs(demand.acceleration[1:-1] - acceleration).max() <= jerk * dt + 1e-6
    assert np.abs(demand.acceleration).max() > 10 * jerk * dt     # not a vacuous bound


SLOW_ACCELERATION = {axis: AxisLimits(velocity=0.2, acceleration=0.02, jerk=200.0)
                     for axis in 'xy'}


@pytest.mark.parametrize('program, limits, junction', [
    ('G1 X500 F3000\nX1000\nY10 F600', SLOW_ACCELERATION, 1),   # a slower last segment
    ('G4 P0.1\nG1 X50 F3000\nX100', EQUAL, 2),                  # after a dwell
])
def test_a_collinear_junction_between_segments_that_reach_the_feed_is_at_the_feed(
        program, limits, junction):
    # The speed caps at a junction are the two segments' own: not another segment's,
    # not a path acceleration (0.018 m/s^2 here, below the feed's 0.05 m/s).
    segments = parse(program)
    speeds = Interpolator(segments, limits, 1e-3).junction_speeds
    assert len(speeds) == len(segments) + 1 and speeds[0] == speeds[-1] == 0.0
    assert speeds[junction] == pytest.approx(0.05, rel=1e-12)


def test_a_short_last_segment_is_braked_for_ahead_within_the_limits():
    # 0.2 mm: too short to stop in from the feed (0.94 mm at these limits).
    demand = Interpolator(parse('G1 X50 F3000\nX50.2'), EQUAL, 1e-3).sample()
    p = demand.position[:, 0]
    assert np.abs(np.diff(p, 2)).max() / 1e-3 ** 2 <= EQUAL['x'].acceleration * (1 + 1e-6)
    assert p[-1] == 50.2 * MM


@pytest.mark.parametrize('limits, message', [
    ({axis: EQUAL[axis] for axis in 'xy'},
     'line 2: moves Z: the machine has no Z axis (axes: x, y)'),
    ({}, 'line 1: moves X: the machine has no X axis (axes: none)'),
])
def test_a_move_of_a_missing_axis_is_refused_word_for_word(limits, message):
    with pytest.raises(GcodeError) as caught:
        Interpolator(parse('G1 X1 F100\nG1 Z1'), limits, 1e-3)
    assert str(caught.value) == message


def test_a_junction_before_a_short_segment_is_the_speed_that_brakes_in_its_length():
    # 1 mm ahead of a right angle: the junction speed v is the highest from which a
    # jerk-limited braking to the corner's speed w takes exactly 1 mm (past a^2/j:
    # (v + w) / 2 x ((v - w) / a + a / j)).
    speeds = Interpolator(parse('G1 X100 F12000\nX101\nY10'), EQUAL, 1e-3).junction_speeds
    v, w = speeds[1], speeds[2]
    accel, jerk = KEEP * EQUAL['x'].acceleration, KEEP * EQUAL['x'].jerk
    assert v - w >= accel ** 2 / jerk
    assert (v + w) / 2 * ((v - w) / accel + accel / jerk) == pytest.approx(1 * MM, rel=1e-9)
