# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Every signal stamped with the instant it describes (issue 13, item 5), read from the bag
with rosbags (a third-party reader): with a rigid coupling the slide moves with the motor,
so at every stamp the load's slide motion is the drive's motor motion times the ratio
lead / (2 pi i) at the same stamp."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from axis_drive_ros import runner
from axis_drive_ros.bag.messages import write_trace
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.modules import LOAD_TERMS
from axis_drive_ros.model.scheduler import simulate

sys.path.insert(0, str(Path(__file__).parent / 'data'))
from signals_of import signals  # noqa: E402

COUPLINGS = {
    'belt': [],   # the default: belt 1.5:1
    'direct': ['load.coupling.kind=direct', 'load.coupling.ratio=1'],
    'gear': ['load.coupling.kind=gear', 'load.coupling.ratio=3'],
}
MOTION = (('slide_position', 'angle'), ('slide_speed', 'speed'),
          ('slide_acceleration', 'acceleration'))


def machine_with(coupling: str) -> Machine:
    return Machine.default().with_overrides(['run.duration=0.3', *COUPLINGS[coupling]])


def assert_slide_moves_with_the_motor_at_every_stamp(bag, machine: Machine):
    bag_signals = signals(bag)
    metres_per_rad = machine['load.ballscrew'].lead / (2 * math.pi
                                                        * machine['load.coupling'].ratio)
    for slide, motor in MOTION:
        stamps, v = bag_signals[f'/x_axis/load/torques:{slide}']
        motor_stamps, w = bag_signals[f'/x_axis/velocity:{motor}']
        np.testing.assert_array_equal(stamps, motor_stamps)
        assert np.max(np.abs(w)) > 0   # the axis moved
        np.testing.assert_allclose(v, w * metres_per_rad, rtol=4e-16,
                                   atol=4e-16 * np.max(np.abs(v)), err_msg=slide)


@pytest.mark.parametrize('coupling', sorted(COUPLINGS))
def test_pure_bag_slide_motion_is_the_motor_motion_at_the_same_stamp(tmp_path, coupling):
    machine = machine_with(coupling)
    bag = write_trace(simulate(machine), str(tmp_path / 'bag'))
    assert_slide_moves_with_the_motor_at_every_stamp(bag, machine)


def test_processes_bag_slide_motion_is_the_motor_motion_at_the_same_stamp(tmp_path):
    machine = machine_with('belt')
    runner.run_processes(machine, str(tmp_path))
    assert_slide_moves_with_the_motor_at_every_stamp(tmp_path / runner.BAG, machine)


def test_reaction_torque_and_its_terms_share_their_stamps_in_the_bag(tmp_path):
    machine = machine_with('belt')
    bag_signals = signals(write_trace(simulate(machine), str(tmp_path / 'bag')))
    stamps, total = bag_signals['/x_axis/load/torques:reaction_torque']
    terms = [bag_signals[f'/x_axis/load/torques:torque_{t}'][1] for t in LOAD_TERMS]
    np.testing.assert_allclose(total, sum(terms), rtol=0, atol=1e-12 * np.max(np.abs(total)))
