# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The G-code parser's details test_gcode leaves open: refusals word for word, an F on a
dwell's line, and the circular-test program for overruns other than 90 deg."""

import math

import pytest

from axis_drive_ros.model.gcode import GcodeError, circle_test_program, parse

MM = 1e-3


def refusal(program):
    with pytest.raises(GcodeError) as caught:
        parse(program)
    return str(caught.value)


@pytest.mark.parametrize('program, message', [
    ('G4 X2 Y3', 'line 1: G4 takes only P (seconds), not X, Y'),
    ('G4', 'line 1: G4 without P: the dwell in seconds (G4 P0.5)'),
    ('G2 X10 R0 F100', 'line 1: G2 R0: the radius must not be 0'),
    ('G2 R5 F100', 'line 1: G2 with R ends where it starts: the centre is undefined '
                   '(a full circle needs I/J)'),
    ('G3 X30 Y0 R5 F100', 'line 1: G3 end is not on its circle: R5 mm is shorter than half '
                          'the chord (15 mm; tolerance 0.005 mm)'),
    ('G1 X1 F100\nG2 X10 Y0 I4 J0', 'line 2: G2 end is not on its circle: radius 4 mm at '
                                    'the start, 5 mm at the end (tolerance 0.005 mm)'),
])
def test_a_refusal_reads_word_for_word(program, message):
    assert refusal(program) == message


def test_an_arc_with_only_j_is_centred_by_it():
    (arc,) = parse('G3 X0 Y10 J5 F100')
    assert arc.centre == pytest.approx((0.0, 5 * MM)) and arc.sweep == pytest.approx(math.pi)


def test_an_r_of_one_metre_is_a_radius_like_any_other():
    (arc,) = parse('G2 X10 R1000 F100')
    assert arc.radius == pytest.approx(1.0)


def test_an_f_on_a_dwells_line_sets_the_feed_of_the_moves_after_it():
    dwell, line = parse('G4 P0.5 F600\nG1 X10')
    assert dwell.kind == 'dwell' and dwell.dwell == 0.5
    assert line.feed == pytest.approx(600 * MM / 60)


def test_the_circle_test_program_by_default_turns_counter_clockwise():
    text, _ = circle_test_program(0.05, 0.05)
    assert all(arc.clockwise is False for arc in parse(text)[1:])


@pytest.mark.parametrize('clockwise', [False, True])
def test_the_circle_test_overruns_are_arcs_of_the_given_angle_on_the_circle(clockwise):
    # Overrun 45 deg: the lead-in starts 45 deg before angle 0 (in the direction of travel)
    # at (r cos 45, -/+ r sin 45) from the centre, the lead-out ends 45 deg after it.
    centre, r = (0.01, 0.02), 0.05
    text, _ = circle_test_program(r, 0.05, clockwise, centre=centre, overrun_deg=45.0)
    rapid, lead_in, _, lead_out = parse(text)
    before = -1 if not clockwise else 1
    expected_start = (centre[0] + r * math.cos(math.pi / 4),
                      centre[1] + before * r * math.sin(math.pi / 4))
    assert rapid.end[:2] == pytest.approx(expected_start, abs=1e-9)
    assert lead_out.end[:2] == pytest.approx((expected_start[0], 2 * centre[1]
                                              - expected_start[1]), abs=1e-9)
    for arc in (lead_in, lead_out):
        assert abs(arc.sweep) == pytest.approx(math.pi / 4, rel=1e-6)


@pytest.mark.parametrize('overrun', [0.5, 180.0])
def test_the_circle_test_accepts_overruns_up_to_half_a_turn(overrun):
    text, measured = circle_test_program(0.05, 0.05, overrun_deg=overrun)
    lead_in = parse(text)[1]
    assert abs(lead_in.sweep) == pytest.approx(math.radians(overrun), rel=1e-5)


@pytest.mark.parametrize('overrun', [0.0, 180.5])
def test_the_circle_test_refuses_an_overrun_outside_0_to_180_deg(overrun):
    with pytest.raises(ValueError) as caught:
        circle_test_program(0.05, 0.05, overrun_deg=overrun)
    assert str(caught.value) == f'overrun_deg = {overrun!r}: must be in (0, 180] deg'
