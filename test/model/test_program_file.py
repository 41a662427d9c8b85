# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The interpolator's program file: read_program's and program_segments' refusals word for
word, the size bound at its edge, UTF-8 whatever the locale, the machine's axes, and
check_program's refusal (mutation pass on interpolator.py's functions added after its run)."""

import io

import pytest
from conftest import python_under_c_locale

from axis_drive_ros.model import interpolator
from axis_drive_ros.model.interpolator import ProgramParams, program_segments, read_program
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.params import ParameterError

SUBSET = ('(the subset: G0 G1 G2 G3 G4 G17 G20 G21 G90 G91 with X Y Z I J R F P, '
          'N line numbers)')


def refusal(call, *args) -> tuple:
    """The refusal's parameter, value and reason (its text shortens a long value)."""
    with pytest.raises(ParameterError) as caught:
        call(*args)
    return caught.value.key, caught.value.value, caught.value.allowed


def test_an_unreadable_or_binary_program_is_refused_naming_the_file(tmp_path):
    missing = tmp_path / 'missing.nc'
    assert refusal(read_program, str(missing)) == (
        'file', str(missing), 'cannot read: No such file or directory')
    binary = tmp_path / 'binary.nc'
    binary.write_bytes(b'G1 X1\xff\n')
    assert refusal(read_program, str(binary)) == (
        'file', str(binary), 'not a text file (byte 5: not UTF-8); expected a G-code program')


def test_a_program_of_the_size_bound_is_read_one_character_more_is_refused(
        tmp_path, monkeypatch):
    monkeypatch.setattr(interpolator, 'MAX_PROGRAM_CHARS', 10)
    path = tmp_path / 'part.nc'
    path.write_text('G1 X1 F100', encoding='utf-8')            # 10 characters
    assert read_program(str(path)) == 'G1 X1 F100'
    path.write_text('G1 X1 F1000', encoding='utf-8')
    assert refusal(read_program, str(path)) == (
        'file', str(path), 'more than 10 characters: too large')


class Endless(io.StringIO):
    """/dev/zero as a text file: any bounded read is answered in full, an unbounded one
    would never end (and fill the memory)."""

    def read(self, size=-1):
        assert size is not None and size >= 0, 'an unbounded read of an endless file'
        return '\0' * size


def test_an_endless_program_file_is_refused_reading_one_character_past_the_bound(
        monkeypatch):
    monkeypatch.setattr(interpolator, 'MAX_PROGRAM_CHARS', 10)
    monkeypatch.setattr(interpolator, 'open', lambda *args, **kwargs: Endless(),
                        raising=False)
    assert refusal(read_program, '/dev/zero') == (
        'file', '/dev/zero', 'more than 10 characters: too large')


def test_a_bad_line_is_refused_naming_the_file_and_the_line(tmp_path):
    path = tmp_path / 'bad.nc'
    path.write_text('G1 X5 F100\nM3\n', encoding='utf-8')
    expected = ('file', str(path), f"line 2: unknown word 'M3' {SUBSET}")
    assert refusal(program_segments, str(path)) == expected
    assert refusal(ProgramParams, str(path)) == expected      # the file is checked at once


def test_a_program_is_read_as_utf_8_whatever_the_locale(tmp_path):
    path = tmp_path / 'part.nc'
    path.write_text('(to 5 mm, within 1 \u00b5m)\nG21 G1 X5 F100\n', encoding='utf-8')
    assert python_under_c_locale(
        'import sys; from axis_drive_ros.model.interpolator import program_segments; '
        'print(len(program_segments(sys.argv[1])))', str(path)) == (0, '1\n', '')


def test_the_machines_axes_in_any_order_with_this_axis_are_accepted(tmp_path):
    assert refusal(ProgramParams, '', 0.01, 'x', 'xq') == (
        'machine_axes', 'xq', "must list x, y, z each at most once, with this axis's 'x'")
    assert ProgramParams(machine_axes='zyx', axis='y').machine_axes == 'zyx'
    path = tmp_path / 'xy.nc'
    path.write_text('G21\nG1 X1 F100\nG1 Y2\n', encoding='utf-8')
    machine = Machine.default().with_overrides([f'interpolator.program.file={path}',
                                                'interpolator.program.machine_axes=xy'])
    assert machine.optional_modules() == ('interpolator',)
    assert refusal(Machine.default().with_overrides, [f'interpolator.program.file={path}']) == (
        'interpolator.program.file', str(path), 'line 3: moves Y: the machine has no Y axis '
        '(axes: x)')


def test_a_program_run_starts_at_rest_with_no_command_and_no_error(tmp_path):
    from axis_drive_ros.model.scheduler import simulate
    path = tmp_path / 'part.nc'
    path.write_text('G21 G1 X5 F600\n', encoding='utf-8')
    trace = simulate(Machine.default().with_overrides([f'interpolator.program.file={path}']),
                     steps=3)
    assert trace['controller.command'][0] == 0.0
    assert trace['controller.following_error'][0] == 0.0
    assert trace['controller.demand_position'][0] == 0.0


def test_past_the_first_chunk_the_demand_is_the_plans_and_a_rapid_moves_at_its_speed(tmp_path):
    # 1.3 s at 1 ms: the interpolator's and controller's 1024-step tables are refilled.
    # G0 at program.rapid = 10 mm/s (far below the axis's limits): it cruises at 10 mm/s.
    from axis_drive_ros.model.gcode import parse
    from axis_drive_ros.model.interpolator import AxisLimits, Interpolator
    from axis_drive_ros.model.scheduler import simulate
    path = tmp_path / 'part.nc'
    text = 'G21 G90\nG0 X20\n'
    path.write_text(text, encoding='utf-8')
    machine = Machine.default().with_overrides([
        f'interpolator.program.file={path}', 'interpolator.program.rapid=0.01',
        'run.duration=1.3'])
    trace = simulate(machine)
    steps = trace.steps
    assert steps[-1] > 1024
    velocity = trace['interpolator.velocity']
    assert max(velocity) == pytest.approx(0.01, rel=1e-12)
    assert trace['controller.demand_velocity'][1100] == pytest.approx(0.01, rel=1e-12)
    # the following error, in metres: the velocity lag v / K_v (0.35 mm at 10 mm/s), the
    # demand less the slide's position to within the screw's and encoder's 1 um
    lag = trace['controller.demand_position'][1100] - trace['load.slide_position'][1100]
    assert 3e-4 < trace['controller.following_error'][1100] < 4e-4
    assert trace['controller.following_error'][1100] == pytest.approx(lag, abs=1e-6)
    plan = Interpolator(parse(text), {'x': AxisLimits()}, 1e-3, 0.01)
    demand = plan.sample(steps + 1)
    for name in ('position', 'velocity', 'acceleration'):
        assert list(trace[f'interpolator.{name}']) == list(getattr(demand, name)[:, 0]), name
