# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The interpolator's demand against independent truth.

The limits are checked on the sampled positions' finite differences (not on the
interpolator's own velocity and acceleration outputs), the straight line's duration
against the closed-form S-curve, arcs against their circle, dwells and end points
against the program.
"""

import math

import numpy as np
import pytest

from axis_drive_ros.model.gcode import GcodeError, parse
from axis_drive_ros.model.interpolator import CORNER_SHARE, AxisLimits, Interpolator

DT = 1e-3            # the default exchange period
MM = 1e-3
EQUAL = {axis: AxisLimits(velocity=0.2, acceleration=2.0, jerk=200.0) for axis in 'xyz'}
UNEQUAL = {'x': AxisLimits(velocity=0.15, acceleration=3.0, jerk=500.0),
           'y': AxisLimits(velocity=0.05, acceleration=0.8, jerk=60.0),
           'z': AxisLimits(velocity=0.1, acceleration=1.0, jerk=100.0)}
SOFT_JERK = {axis: AxisLimits(velocity=0.2, acceleration=10.0, jerk=50.0) for axis in 'xyz'}
SLACK = 1e-6
"""Relative slack of the finite-difference checks: the bound holds exactly in real
arithmetic (docs/gcode.md), so only float rounding (below 1e-9 here) is left."""

PROGRAMS = {
    'sharp corners': 'G1 X40 F3000\nY30\nX0 Y0',
    'tangent line and arcs': ('G1 X20 F2400\nG3 X30 Y10 R10\nG1 Y30\n'
                              'G2 X50 Y30 R-10\nG1 Y0\nG3 X60 Y-10 I10 J0'),
    'rapids, dwell, feed': ('G0 X10 Y5\nG1 X40 F6000\nG4 P0.1\nG2 I-5 J0\n'
                            'G0 X0 Y0 Z5\nG91 G1 Z-10 F1200'),
    'full circle': 'G1 X25 F3000\nG3 I-25 J0',
    'short polyline': '\n'.join(f'G1 X{0.2 * i:.1f} Y{0.1 * (i % 2):.1f} F1200'
                                for i in range(1, 40)),
    'small fast circles': 'G1 X5 F12000' + '\nG3 I-5 J0' * 8,
    'braking ahead of a corner': 'G1 X100 F12000\nX101\nY10',
    'inch program': 'G20 G1 X1 Y0.5 F120\nG2 X1.5 Y0 R0.5',
}


def finite_differences(position, dt):
    velocity = np.diff(position, axis=0) / dt
    acceleration = np.diff(velocity, axis=0) / dt
    return velocity, acceleration, np.diff(acceleration, axis=0) / dt


@pytest.mark.parametrize('limits', [EQUAL, UNEQUAL, SOFT_JERK],
                         ids=['equal', 'unequal', 'soft jerk'])
@pytest.mark.parametrize('name', PROGRAMS)
def test_no_axis_exceeds_its_limits_on_the_sampled_demand(name, limits):
    demand = Interpolator(parse(PROGRAMS[name]), limits, DT).sample()
    velocity, acceleration, jerk = finite_differences(demand.position, DT)
    for i, axis in enumerate('xyz'):
        lim = limits[axis]
        assert np.abs(velocity[:, i]).max() <= lim.velocity * (1 + SLACK), axis
        assert np.abs(acceleration[:, i]).max() <= lim.acceleration * (1 + SLACK), axis
        assert np.abs(jerk[:, i]).max() <= lim.jerk * (1 + SLACK), axis


@pytest.mark.parametrize('name', PROGRAMS)
def test_the_path_ends_exactly_at_the_end_point_and_passes_every_programmed_point(name):
    segments = parse(PROGRAMS[name])
    interpolator = Interpolator(segments, EQUAL, DT)
    demand = interpolator.sample()
    assert tuple(demand.position[0]) == segments[0].start
    assert tuple(demand.position[-1]) == segments[-1].end
    assert demand.steps[-1] * DT >= interpolator.duration > (demand.steps[-1] - 1) * DT
    # A sample within dt/2 of each junction: at most (v_junction + j dt^2) dt away from it.
    for seg, v_junction in zip(segments, interpolator.junction_speeds[1:]):
        gap = np.linalg.norm(demand.position - seg.end, axis=1).min()
        assert gap <= (v_junction + EQUAL['x'].jerk * DT ** 2) * DT + 1e-12


def s_curve_time(length, feed, accel, jerk):
    """Rest to rest over ``length``: the closed-form jerk-limited profile's duration."""
    if feed >= accel ** 2 / jerk and length >= feed * (feed / accel + accel / jerk):
        return length / feed + feed / accel + accel / jerk       # cruise at the feed
    ramp = accel / jerk
    peak = (-ramp + math.sqrt(ramp ** 2 + 4 * length / accel)) / (2 / accel)
    if peak >= accel ** 2 / jerk:                                # constant-acceleration part
        return 2 * (peak / accel + ramp)
    peak = (length ** 2 * jerk / 4) ** (1 / 3)                   # jerk phases only
    return 4 * math.sqrt(peak / jerk)


@pytest.mark.parametrize('length_mm, feed_mm_min', [
    (100, 3000),     # reaches the feed and cruises
    (2, 6000),       # reaches the acceleration limit, not the feed
    (0.05, 6000),    # reaches neither
    (300, 9000),     # the feed above the axis's speed: cruises at the axis's limit
])
def test_a_straight_line_takes_the_closed_form_s_curve_time(length_mm, feed_mm_min):
    limits = {'x': AxisLimits(velocity=0.12, acceleration=2.0, jerk=200.0)}
    interpolator = Interpolator(parse(f'G1 X{length_mm} F{feed_mm_min}'), limits, DT)
    keep = 1 - CORNER_SHARE
    feed = min(feed_mm_min * MM / 60, 0.12)
    expected = s_curve_time(length_mm * MM, feed, keep * 2.0, keep * 200.0)
    assert interpolator.duration == pytest.approx(expected, rel=1e-9)


def test_a_collinear_junction_is_passed_at_full_feed():
    interpolator = Interpolator(parse('G1 X50 F3000\nX100'), EQUAL, DT)
    assert interpolator.junction_speeds[1] == pytest.approx(0.05)


def test_a_sharp_corner_is_passed_at_what_the_corner_allows():
    # 90 deg: X's velocity steps by the whole path speed v; the sampled demand's jerk is
    # up to v/dt^2, its acceleration v/dt; CORNER_SHARE of the limits allow that.
    interpolator = Interpolator(parse('G1 X40 F3000\nY30'), EQUAL, DT)
    lim = EQUAL['x']
    allowed = CORNER_SHARE * min(lim.jerk * DT ** 2, lim.acceleration * DT)
    assert interpolator.junction_speeds[1] == pytest.approx(allowed)


@pytest.mark.parametrize('program', ['G2 X20 Y0 R10 F3000', 'G2 X20 Y0 R-10 F3000',
                                     'G3 X0 Y20 I0 J10 F1500', 'G3 I0 J10 F3000'])
def test_an_arcs_samples_lie_on_its_circle(program):
    (arc,) = parse(program)
    demand = Interpolator([arc], EQUAL, DT).sample()
    radius = np.linalg.norm(demand.position[:, :2] - arc.centre, axis=1)
    assert np.abs(radius - arc.radius).max() <= 1e-15
    turned = np.unwrap(np.arctan2(*(demand.position[:, 1::-1] - arc.centre[::-1]).T))
    assert turned[-1] - turned[0] == pytest.approx(arc.sweep, rel=1e-9)
    step = np.diff(turned)
    assert (step <= 0).all() if arc.clockwise else (step >= 0).all()


def test_a_dwell_holds_the_position_for_its_duration():
    segments = parse('G1 X10 F600\nG4 P0.5\nG1 X0')
    interpolator = Interpolator(segments, EQUAL, DT)
    demand = interpolator.sample()
    held = np.all(demand.position == (10 * MM, 0.0, 0.0), axis=1)
    assert np.all(np.diff(np.flatnonzero(held)) == 1)           # one unbroken hold
    assert 0.5 - DT <= held.sum() * DT <= 0.5 + 2 * DT
    inside = (demand.time >= interpolator.starts[1]) & (demand.time < interpolator.starts[2])
    assert held[inside].all() and inside.sum() in (500, 501)
    assert not demand.velocity[inside].any() and not demand.acceleration[inside].any()


def test_rapids_move_at_the_rapid_speed():
    demand = Interpolator(parse('G0 X100'), EQUAL, DT, rapid=0.1).sample()
    assert np.abs(np.diff(demand.position[:, 0])).max() / DT == pytest.approx(0.1, rel=1e-9)


def test_a_move_of_an_axis_the_machine_lacks_is_refused_with_its_line():
    xy = {axis: EQUAL[axis] for axis in 'xy'}
    with pytest.raises(GcodeError, match=r'^line 2: moves Z: the machine has no Z axis'):
        Interpolator(parse('G1 X1 F100\nG1 Z1'), xy, DT)


def test_time_is_the_integer_step_count_times_dt():
    demand = Interpolator(parse('G1 X10 F600'), EQUAL, DT).sample()
    assert demand.steps.dtype.kind == 'i'
    assert np.array_equal(demand.time, np.arange(len(demand.steps)) * DT)


def test_one_step_at_a_time_gives_the_same_bits_as_all_at_once():
    interpolator = Interpolator(parse(PROGRAMS['rapids, dwell, feed']), UNEQUAL, DT)
    whole = interpolator.sample()
    rng = np.random.default_rng(3)
    for k in [*rng.choice(whole.steps, 60, replace=False), 0, whole.steps[-1]]:
        one = interpolator.sample(np.array([k]))
        for name in ('position', 'velocity', 'acceleration'):
            assert np.array_equal(getattr(one, name)[0], getattr(whole, name)[k]), (k, name)
    shuffled = rng.permutation(whole.steps)
    assert np.array_equal(interpolator.sample(shuffled).position, whole.position[shuffled])
    before = interpolator.sample(np.array([-3, -1]))
    assert (before.position == interpolator.segments[0].start).all()


@pytest.mark.parametrize('clockwise', [False, True])
def test_the_circle_test_runs_the_measured_circle_at_the_feed(clockwise):
    from axis_drive_ros.model.gcode import circle_test_program
    text, measured = circle_test_program(0.05, 0.05, clockwise)
    segments = parse(text)
    interpolator = Interpolator(segments, EQUAL, DT)
    index = [s.line for s in segments].index(measured)
    demand = interpolator.sample()
    on_circle = ((demand.time >= interpolator.starts[index])
                 & (demand.time < interpolator.starts[index + 1]))
    speed = np.linalg.norm(demand.velocity[on_circle], axis=1)
    assert speed == pytest.approx(np.full(speed.size, 0.05), rel=1e-12)
    assert on_circle.sum() == pytest.approx(2 * math.pi * 0.05 / 0.05 / DT, abs=1)


@pytest.mark.parametrize('option, value, expected', [
    ('dt', 0.0, 'dt = 0.0: out of range (0, 1] s'),
    ('dt', float('nan'), 'dt = nan: must be finite'),
    ('rapid', -1.0, 'rapid = -1.0: out of range (0, 10] m/s'),
])
def test_a_bad_exchange_period_or_rapid_is_one_line(option, value, expected):
    from axis_drive_ros.model.params import ParameterError
    given = {'dt': DT, 'rapid': 0.1, option: value}
    with pytest.raises(ParameterError) as caught:
        Interpolator(parse('G1 X1 F100'), EQUAL, given['dt'], rapid=given['rapid'])
    assert str(caught.value).startswith(expected)
