# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The recorder's ``axes`` parameter: one string per axis, its name then its optional modules."""

from axis_drive_ros.bag.definitions import axes_parameter, parse_axes_parameter


def test_the_axes_parameter_is_one_space_separated_string_per_axis():
    assert axes_parameter({'x_axis': (), 'y_axis': ('cutting_force', 'interpolator')}) == [
        'x_axis', 'y_axis cutting_force interpolator']


def test_the_axes_parameter_reads_back_skipping_empty_entries():
    assert parse_axes_parameter(['x_axis', 'y_axis cutting_force interpolator', '']) == {
        'x_axis': (), 'y_axis': ('cutting_force', 'interpolator')}
