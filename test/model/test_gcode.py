# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The G-code subset parser: literal parses of small programs, every refusal with its line."""

import math

import pytest

from axis_drive_ros.model.gcode import ARC_TOLERANCE, GcodeError, Segment, parse

MM = 1e-3


def close(a, b, tol=1e-12):
    return all(abs(x - y) <= tol for x, y in zip(a, b, strict=True))


def test_a_small_program_parses_to_its_segments_literally():
    program = '\n'.join([
        '%',
        'N10 G21 G90 (metric, absolute)',
        '',
        'G0 X10 Y5   ; rapid',
        'g1 x20 f600',
        'Y15 Z-2',
        'G4 P0.25',
        'G91 G1 X-5 Y-5 F1200',
        '%',
    ])
    got = parse(program)
    assert got == [
        Segment('line', 4, (0.0, 0.0, 0.0), (10 * MM, 5 * MM, 0.0), rapid=True),
        Segment('line', 5, (10 * MM, 5 * MM, 0.0), (20 * MM, 5 * MM, 0.0), feed=0.01),
        Segment('line', 6, (20 * MM, 5 * MM, 0.0), (20 * MM, 15 * MM, -2 * MM), feed=0.01),
        Segment('dwell', 7, (20 * MM, 15 * MM, -2 * MM), (20 * MM, 15 * MM, -2 * MM),
                dwell=0.25),
        Segment('line', 8, (20 * MM, 15 * MM, -2 * MM),       # G91: here + increment
                (20 * MM + -5 * MM, 15 * MM + -5 * MM, -2 * MM), feed=0.02),
    ]


def test_inches_scale_coordinates_and_feed():
    (seg,) = parse('G20 G1 X1 Y2 F60')
    assert close(seg.end, (0.0254, 0.0508, 0.0))
    assert seg.feed == pytest.approx(0.0254)    # 60 inch/min = 1 inch/s


def test_the_start_position_is_where_the_program_begins():
    (seg,) = parse('G91 G1 X1 F60', start=(0.1, 0.2, 0.3))
    assert close(seg.start, (0.1, 0.2, 0.3)) and close(seg.end, (0.101, 0.2, 0.3))


@pytest.mark.parametrize('code, clockwise', [('G2', True), ('G3', False)])
@pytest.mark.parametrize('sign', [1, -1])
def test_r_arc_centre_is_the_closed_form_for_both_signs(code, clockwise, sign):
    # Quarter circle of radius 10 from (10, 0) to (0, 10): the centres on the chord's
    # bisector are (0, 0) and (10, 10).  G3 R10 (ccw, <= 180 deg) turns about (0, 0),
    # G2 R10 (cw, <= 180 deg) about (10, 10); a negative R takes the other centre.
    (arc,) = parse(f'G0 X10 Y0\n{code} X0 Y10 R{10 * sign} F100')[1:]
    minor = (0.0, 0.0) if code == 'G3' else (10 * MM, 10 * MM)
    major = (10 * MM, 10 * MM) if code == 'G3' else (0.0, 0.0)
    assert close(arc.centre, minor if sign > 0 else major)
    assert arc.clockwise is clockwise
    assert arc.radius == pytest.approx(10 * MM)
    assert abs(arc.sweep) == pytest.approx(math.pi / 2 if sign > 0 else 3 * math.pi / 2)
    assert math.copysign(1, arc.sweep) == (-1 if clockwise else 1)


def test_r_half_circle_centre_is_the_chords_middle():
    (arc,) = parse('G2 X20 R10 F100')
    assert close(arc.centre, (10 * MM, 0.0)) and arc.sweep == pytest.approx(-math.pi)


def test_ij_arc_and_full_circle():
    arc, full = parse('G3 X0 Y20 I-10 J10 F100\nG2 I0 J5')
    assert close(arc.centre, (-10 * MM, 10 * MM))
    assert arc.sweep == pytest.approx(math.pi / 2)      # -45 deg to +45 deg about it
    assert arc.radius == pytest.approx(math.sqrt(200) * MM)
    assert close(full.start, full.end) and close(full.centre, (0.0, 25 * MM))
    assert full.sweep == pytest.approx(-2 * math.pi)
    assert full.length == pytest.approx(2 * math.pi * 5 * MM)


def test_an_ij_end_within_tolerance_makes_a_true_circle_through_both_ends():
    # End 3 um off the circle of radius 10 about the programmed centre (-10, 0): accepted,
    # the centre moved onto the chord's bisector (equal radii at both ends).
    (arc,) = parse('G3 X-20.003 Y0 I-10 J0 F100')
    r_start = math.dist(arc.start[:2], arc.centre)
    r_end = math.dist(arc.end[:2], arc.centre)
    assert r_start == pytest.approx(r_end, abs=1e-15)
    assert math.dist(arc.centre, (-10 * MM, 0.0)) <= ARC_TOLERANCE


REFUSALS = [
    ('G21\nG1 X10', 2, 'G1 without a feed'),
    ('G1 F100 X1\nG2 X5 F100', 2, 'without I/J or R'),
    ('G0 X1\nG2 X2 Y0 R5 F100\nM3', 3, "unknown word 'M3'"),
    ('G1 X1 F100\n\nG1 X1 Q2', 3, "unknown word 'Q2'"),
    ('(header)\nG7 X1', 2, "unknown word 'G7'"),
    ('G1 X1 F100\nG2 X10 Y0 I4 J0', 2, 'end is not on its circle'),
    ('G1 F100\nG3 X30 Y0 R5', 2, 'end is not on its circle'),
    ('G3 X-20.006 Y0 I-10 J0 F100', 1, 'end is not on its circle'),   # 6 um > 5 um
    ('G3 X10.011 Y0 R5 F100', 1, 'end is not on its circle'),         # half chord 5.0055
    ('G2 X10 Y0 R5 I5 F100', 1, 'both R and I/J'),
    ('G18\nG2 X10 I5 F100', 1, 'arcs only in G17'),
    ('G19', 1, 'arcs only in G17'),
    ('G17\nG2 X10 Z1 I5 F100', 2, 'helical'),
    ('G1 X1 X2 F100', 1, "'X' twice"),
    ('G0 G1 X1 F100', 1, 'one of them only'),
    ('G20 G21', 1, 'one of them only'),
    ('G4 G1 X1 P1 F100', 1, 'one of them only'),
    ('G1 X1 F0', 1, 'feed must be > 0'),
    ('G4', 1, 'G4 without P'),
    ('G4 X2', 1, 'G4 takes only P'),
    ('G4 P-1', 1, 'dwell must be >= 0'),
    ('X10', 1, 'without a motion mode'),
    ('G1 X10 F100 P1', 1, 'P only with G4'),
    ('G1 X10 F100\nP5', 2, 'P only with G4'),        # not ignored on a line without a move
    ('G1 F100 P2', 1, 'P only with G4'),
    ('G1 X10 R5 F100', 1, 'only with G2/G3'),
    ('G2 X10 R0 F100', 1, 'R0'),
    ('G2 R5 F100', 1, 'ends where it starts'),
    ('G2 X0 I0 J0 F100', 1, 'radius 0'),
    ('G1 X10 F100 (open', 1, 'not closed'),
    ('G1 X10 (a (b) ) F100', 1, 'do not nest'),
    ('G1 X10 ) F100', 1, "')' without '('"),
    ('G1 X10 N5 F100', 1, 'first word'),
    ('G1 X1.2.3 F100', 1, "'.3' is not a word"),
    ('G1 X- F100', 1, "'X-' is not a word"),
    ('G1 X' + '9' * 400 + ' F100', 1, 'too large'),
]


@pytest.mark.parametrize('program, line, reason', REFUSALS)
def test_a_program_outside_the_subset_is_refused_with_its_line_number(program, line, reason):
    with pytest.raises(GcodeError) as caught:
        parse(program, program='part.nc')
    message = str(caught.value)
    assert caught.value.line == line
    assert message.startswith(f'part.nc line {line}: ')
    assert reason in message
    assert '\n' not in message


def test_the_refusal_without_a_program_name_starts_with_the_line():
    with pytest.raises(GcodeError, match=r'^line 1: '):
        parse('G1 X1')


def test_comments_blank_lines_and_line_numbers_move_nothing():
    assert parse('\n(only a comment)\n; another\nN5\n%\nN6 G90 G21 G17\n') == []


def test_a_move_to_where_it_is_makes_no_segment():
    assert parse('G1 X0 Y0 F100') == []


@pytest.mark.parametrize('clockwise', [False, True])
def test_the_circle_test_program_measures_one_full_circle_between_overruns(clockwise):
    from axis_drive_ros.model.gcode import circle_test_program
    text, measured = circle_test_program(0.05, 0.05, clockwise, centre=(0.01, 0.02))
    segments = parse(text)
    assert [s.kind for s in segments] == ['line', 'arc', 'arc', 'arc']
    lead_in, circle, lead_out = segments[1:]
    assert circle.line == measured
    assert close(circle.start, (0.06, 0.02, 0.0)) and close(circle.end, circle.start)
    assert close(circle.centre, (0.01, 0.02)) and circle.radius == pytest.approx(0.05)
    assert abs(circle.sweep) == pytest.approx(2 * math.pi) and circle.feed == 0.05
    for arc in (lead_in, lead_out):
        assert arc.clockwise is clockwise and abs(arc.sweep) == pytest.approx(math.pi / 2)
        assert close(arc.centre, (0.01, 0.02), 1e-9)
