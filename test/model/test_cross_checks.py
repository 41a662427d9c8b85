# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The parameters' cross-checks name the parameter, its value and the rule, word for word
(mutmut survivors: the rule's text was never read back whole)."""

import pytest

from axis_drive_ros.model.coupling import CouplingParams
from axis_drive_ros.model.params import ParameterError
from axis_drive_ros.model.slide import SlideParams


@pytest.mark.parametrize('params, message', [
    (lambda: CouplingParams(kind='direct', ratio=2.0),
     'ratio = 2.0: must be 1 for a direct coupling'),
    (lambda: SlideParams(coulomb_velocity=0.5, stribeck_velocity=0.1),
     'coulomb_velocity = 0.5: must not exceed stribeck_velocity = 0.1'),
])
def test_cross_check_message(params, message):
    with pytest.raises(ParameterError) as refused:
        params().validate()
    assert str(refused.value) == message


def test_coulomb_velocity_equal_to_stribeck_velocity_is_allowed():
    SlideParams(coulomb_velocity=0.1, stribeck_velocity=0.1).validate()
