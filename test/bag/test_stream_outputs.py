# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""``stream_outputs`` (what the recorded module's node plays back) of one axis of a machine's
bag, against the bag read with rosbags."""

import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import pure_machine_run

from axis_drive_ros.bag.reader import BagError, stream_outputs

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / 'test' / 'data'))
from signals_of import signals  # noqa: E402

MACHINE = """\
/**:
  ros__parameters:
    run: {duration: 0.05}
/x_axis/**:
  ros__parameters: {}
/y_axis/**:
  ros__parameters:
    slide: {mass: 200.0}
"""


@pytest.fixture(scope='module')
def machine_run(tmp_path_factory):
    return pure_machine_run(tmp_path_factory.mktemp('stream_outputs'), MACHINE)


@pytest.mark.parametrize('axis', ['x_axis', 'y_axis'])
def test_an_axis_outputs_stream_as_rosbags_reads_them(machine_run, axis):
    dt, final_step, chunks = stream_outputs(str(machine_run), 'drive', axis)
    assert (dt, final_step) == (0.001, 50)
    chunks = list(chunks)
    recorded = signals(str(machine_run / 'bag'))
    for name in ('speed', 'current', 'encoder_count'):
        got = np.concatenate([chunk[name] for chunk in chunks])
        np.testing.assert_array_equal(got, recorded[f'/{axis}/velocity:{name}'][1])


def test_a_machine_bag_streams_only_with_an_axis(machine_run):
    with pytest.raises(BagError, match=r'several axes \(x_axis, y_axis\); choose one'):
        stream_outputs(str(machine_run), 'drive')


@pytest.mark.parametrize('module, topic, signal', [('drive', 'velocity', 'current'),
                                                   ('load', 'load/torques', 'slide_speed')])
def test_the_chosen_axis_missing_a_signal_is_refused_though_another_axis_has_it(
        machine_run, tmp_path, module, topic, signal):
    from test_replay_as import rewritten, without_signal
    partial = rewritten(machine_run / 'bag', tmp_path / 'partial',
                        without_signal(f'/y_axis/{topic}', signal))
    assert f'/x_axis/{topic}:{signal}' in signals(str(partial))
    with pytest.raises(BagError, match=rf'no signal {module}\.{signal} on \.\.\./{topic} '):
        stream_outputs(str(partial), module, 'y_axis')
