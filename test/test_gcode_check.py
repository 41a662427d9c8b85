# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""``axis-sim gcode-check``: the segments of a program, or one line and exit status 2."""

import pytest

from axis_drive_ros.cli import main


def test_a_program_prints_its_segments(tmp_path, capsys):
    program = tmp_path / 'part.nc'
    program.write_text('G21 G90\nG0 X10 Y5\nG1 X40 F3000\nG2 X60 Y25 R20\nG4 P0.5\n')
    assert main(['gcode-check', str(program)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split()[:3] == ['line', '2', 'line'] and lines[0].endswith('rapid')
    assert '(10.0000, 5.0000, 0.0000) -> (40.0000, 5.0000, 0.0000)  F 3000 mm/min' in lines[1]
    assert 'centre (60.0000, 5.0000) r 20.0000 cw 90.000 deg' in lines[2]
    assert lines[3].endswith('for 0.5 s')
    # sqrt(10^2 + 5^2) + 30 + pi/2 * 20 = 11.18034 + 30 + 31.41593 = 72.59627 mm
    assert lines[4] == '4 segments, path length 72.5963 mm'


@pytest.mark.parametrize('content, expected', [
    ('G1 X10 F100\nG2 X20 Y0 I4\n', 'line 2: G2 end is not on its circle'),
    ('G21\n\nG1 X1\n', 'line 3: G1 without a feed'),
    ('G1 X1 F100 M3\n', "line 1: unknown word 'M3'"),
])
def test_a_program_outside_the_subset_is_one_line_exit_2(tmp_path, capsys, content, expected):
    program = tmp_path / 'bad.nc'
    program.write_text(content)
    assert main(['gcode-check', str(program)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ''
    assert captured.err.startswith(f'axis-sim: error: {program} {expected}')
    assert captured.err.count('\n') == 1


@pytest.mark.parametrize('make, expected', [
    (lambda p: None, 'cannot read'),
    (lambda p: p.mkdir(), 'cannot read'),
    (lambda p: p.write_bytes(b'G1 X1 F100\n\xff\xfe'), 'not a text file'),
])
def test_an_unreadable_file_is_one_line_exit_2(tmp_path, capsys, make, expected):
    path = tmp_path / 'prog.nc'
    make(path)
    assert main(['gcode-check', str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f'axis-sim: error: {path}: {expected}') and err.count('\n') == 1
