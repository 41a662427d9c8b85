# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The cutting force's profiles against hand-worked values: what a CSV profile skips,
no force without a profile, and tooth pulses timed from the cut's start."""

import math

import numpy as np
import pytest

from axis_drive_ros.model.cutting import CuttingForce, CuttingForceParams, read_profile
from axis_drive_ros.model.params import ParameterError


def test_blank_lines_comments_and_a_header_are_skipped_wherever_they_are(tmp_path):
    path = tmp_path / 'cut.csv'
    path.write_text('# measured on the mill\n\ntime, force\n0.1, 10\n\n  , \n'
                    '   # a comment indented\n0.2, 20\n#\n0.4, -5\n\n')
    times, forces = read_profile(str(path))
    np.testing.assert_array_equal(times, [0.1, 0.2, 0.4])
    np.testing.assert_array_equal(forces, [10.0, 20.0, -5.0])


def test_a_header_is_skipped_only_before_the_first_row(tmp_path):
    path = tmp_path / 'cut.csv'
    path.write_text('0.1, 10\ntime, force\n0.2, 20\n')
    with pytest.raises(ParameterError) as err:
        read_profile(str(path))
    assert err.value.allowed == 'line 2 is not a "time, force" row of numbers'


@pytest.mark.parametrize('row', ['0.2, 20, 5', '0.2', '0.2, 20,'])
def test_a_row_that_is_not_two_numbers_is_refused_naming_its_line(tmp_path, row):
    # Three numbers were read as their first two: a mistyped row silently changed the cut.
    path = tmp_path / 'cut.csv'
    path.write_text(f'time, force\n0.1, 10\n{row}\n0.3, 30\n')
    with pytest.raises(ParameterError) as err:
        read_profile(str(path))
    assert err.value.allowed == 'line 3 is not a "time, force" row of numbers'


def test_a_file_that_is_not_utf8_text_is_named_so(tmp_path):
    path = tmp_path / 'cut.csv'
    path.write_bytes(b'0.1, 100\n\xff\xfe\n')
    with pytest.raises(ParameterError) as err:
        read_profile(str(path))
    assert (err.value.key, err.value.value) == ('csv_file', str(path))
    assert err.value.allowed == 'must be a UTF-8 text file of "time, force" rows'


def test_no_profile_is_no_force_at_any_time():
    none = CuttingForce(CuttingForceParams(profile='none', force=300.0, start_time=0.1))
    assert [none.force(t) for t in (0.0, 0.1, 0.1025, 0.5, 100.0)] == [0.0] * 5


def test_tooth_pulses_are_timed_from_the_start_of_the_cut():
    # A start 2.5 ms into a 10 ms tooth period: the first tooth's peak (a quarter of the
    # period, half its 50 % engagement) is at 5 ms past the start, not at a period's phase.
    start, period = 0.2025, 0.01
    pulses = CuttingForce(CuttingForceParams(profile='pulses', force=400.0, start_time=start,
                                             tooth_frequency=100.0, engagement=0.5))
    assert pulses.force(start + 0.25 * period) == pytest.approx(400.0)
    assert pulses.force(start + 0.125 * period) == pytest.approx(400.0 * math.sin(math.pi / 4))
    assert pulses.force(start + 0.75 * period) == 0.0
    assert pulses.force(start - 0.0001) == 0.0
