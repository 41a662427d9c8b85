# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A compliant transmission in the ROS modes: the same bits as the pure scheduler."""

from axis_drive_ros import runner
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate


def test_an_axial_spring_runs_bit_identical_in_processes_and_pure(tmp_path,
                                                                  assert_bit_identical):
    machine = Machine.default().with_overrides(['load.compliance.kind=axial',
                                                'run.duration=0.15'])
    pure = simulate(machine)
    assert_bit_identical(pure, runner.run_processes(machine, str(tmp_path)))
    assert pure['load.stiffness'][0] > 0   # the spring was in the run
