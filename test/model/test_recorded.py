# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A recorded module at the ends of its recording: past the last step, a recording of no
step, a chunk lacking an output (test_replay_as plays whole recordings back)."""

import numpy as np
import pytest

from axis_drive_ros.model.modules import DriveModule, LoadModule
from axis_drive_ros.model.recorded import recorded_module


def recording(module, steps):
    """One chunk: output number i holds 1000 i + k at step k."""
    return {name: 1000.0 * i + np.arange(steps) for i, name in enumerate(module.output_names())}


def test_past_the_last_step_the_outputs_of_the_inputs_come_one_step_late_then_nothing():
    played = recorded_module(LoadModule, [recording(LoadModule, 3)])
    late = [n in LoadModule.FROM_INPUTS for n in LoadModule.output_names()]
    assert any(late) and not all(late)
    for k in range(3):          # at step k: step k's value, step k - 1's for a late one
        expected = [1000.0 * i + max(k - 1, 0) if is_late else 1000.0 * i + k
                    for i, is_late in enumerate(late)]
        assert played.output(k, ()) == tuple(expected)
    assert played.output(3, ()) == tuple(1000.0 * i + 2 for i in range(len(late)))
    with pytest.raises(IndexError) as caught:
        played.output(4, ())
    assert str(caught.value) == 'load: no recorded step 4'


def test_a_recording_of_no_step_has_no_step_0():
    with pytest.raises(IndexError) as caught:
        recorded_module(DriveModule, []).output(0, ())
    assert str(caught.value) == 'drive: no recorded step 0'


@pytest.mark.parametrize('left_out, named', [(DriveModule.output_names(), 'angle'),
                                             (('speed', 'current'), 'speed')])
def test_a_chunk_lacking_outputs_is_refused_naming_the_first_it_lacks(left_out, named):
    chunk = {n: v for n, v in recording(DriveModule, 2).items() if n not in left_out}
    with pytest.raises(ValueError) as caught:
        recorded_module(DriveModule, [chunk]).output(0, ())
    assert str(caught.value) == f'drive.{named}: not recorded'
