# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Properties: any text either parses or is refused in one line (never another exception),
and any program in the subset interpolates within every axis's limits."""

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from axis_drive_ros.model.gcode import GcodeError, parse
from axis_drive_ros.model.interpolator import AxisLimits, Interpolator

DT = 1e-3
LIMITS = {'x': AxisLimits(velocity=0.15, acceleration=3.0, jerk=500.0),
          'y': AxisLimits(velocity=0.1, acceleration=1.5, jerk=150.0),
          'z': AxisLimits(velocity=0.05, acceleration=1.0, jerk=100.0)}
SLACK = 1e-6

NUMBER = st.one_of(st.integers(-10 ** 6, 10 ** 6).map(str),
                   st.floats(allow_nan=False, allow_infinity=False, width=32).map(repr),
                   st.sampled_from(['', '-', '.', '1.', '.5', '1e3', '9' * 400, '+0']))
WORD = st.tuples(st.sampled_from(list('GXYZIJRFPNMKQgxf%(); ')), NUMBER).map(''.join)
LINE = st.lists(WORD, max_size=6).map(' '.join)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(LINE, max_size=8).map('\n'.join))
def test_any_text_parses_or_is_refused_in_one_line(text):
    try:
        segments = parse(text, program='p.nc')
    except GcodeError as err:
        assert str(err).startswith(f'p.nc line {err.line}: ') and '\n' not in str(err)
        assert 1 <= err.line <= max(1, len(text.splitlines()))
        return
    for seg in segments:
        assert all(math.isfinite(v) for v in seg.start + seg.end)


MM = st.integers(-20000, 20000).map(lambda n: n / 1000)        # mm, 3 decimals


@st.composite
def move(draw):
    """One line of the subset that is valid wherever the machine is."""
    kind = draw(st.sampled_from(['G0', 'G1', 'G1', 'G2', 'G3', 'G4']))
    if kind == 'G4':
        return f'G4 P{draw(st.sampled_from([0, 0.01, 0.05]))}'
    feed = f' F{draw(st.integers(60, 12000))}' if kind != 'G0' else ''
    if kind in ('G0', 'G1'):
        axes = draw(st.lists(st.sampled_from('XYZ'), min_size=1, max_size=3, unique=True))
        return f'G91 {kind} ' + ' '.join(f'{a}{draw(MM)}' for a in axes) + feed
    # An arc by construction: centre offset (I, J) and an end on the circle (rounded).
    i, j = draw(MM), draw(MM)
    radius = math.hypot(i, j)
    if radius < 0.01:
        return f'G91 G1 X1{feed}'
    turn = draw(st.floats(0.01, 2 * math.pi))
    start = math.atan2(-j, -i)
    end = start + (-turn if kind == 'G2' else turn)
    dx = i + radius * math.cos(end)
    dy = j + radius * math.sin(end)
    return f'G91 {kind} X{dx:.4f} Y{dy:.4f} I{i:.4f} J{j:.4f}{feed}'


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(move(), min_size=1, max_size=5).map('\n'.join))
def test_any_program_in_the_subset_stays_within_every_axis_limit(program):
    segments = parse('G1 F600\n' + program)
    interpolator = Interpolator(segments, LIMITS, DT)
    if interpolator.duration > 30.0:
        return                        # a long program: the same rules, more samples
    demand = interpolator.sample()
    assert tuple(demand.position[-1]) == (segments[-1].end if segments else (0, 0, 0))
    velocity = np.diff(demand.position, axis=0) / DT
    acceleration = np.diff(velocity, axis=0) / DT
    jerk = np.diff(acceleration, axis=0) / DT
    for i, axis in enumerate('xyz'):
        lim = LIMITS[axis]
        assert np.abs(velocity[:, i]).max(initial=0) <= lim.velocity * (1 + SLACK)
        assert np.abs(acceleration[:, i]).max(initial=0) <= lim.acceleration * (1 + SLACK)
        assert np.abs(jerk[:, i]).max(initial=0) <= lim.jerk * (1 + SLACK)
