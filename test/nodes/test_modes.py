# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""ROS modes against the pure scheduler: same bits, whatever the message arrival order."""

import pytest

from axis_drive_ros import runner
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate


@pytest.fixture(scope='module')
def default_pure():
    machine = Machine.default()
    return machine, simulate(machine)


def test_processes_and_in_process_match_pure_bit_for_bit(tmp_path, default_pure,
                                                         assert_bit_identical):
    machine, pure = default_pure
    procs = runner.run_processes(machine, str(tmp_path))
    assert_bit_identical(pure, procs)
    (tmp_path / 'ip').mkdir()
    inproc = runner.run_in_process(machine, str(tmp_path / 'ip'))
    assert_bit_identical(pure, inproc)
    assert procs.stepping_wall_time > 0


@pytest.mark.parametrize('window', [1, 3])
def test_delayed_and_reordered_deliveries_give_the_same_bits(tmp_path, window,
                                                             assert_bit_identical):
    machine = Machine.default().with_overrides(['run.duration=0.15',
                                                f'run.lockstep_window={window}'])
    pure = simulate(machine)
    extra = {'drive': {'inject_max_delay': 0.003}, 'load': {'inject_max_delay': 0.002}}
    trace = runner.run_processes(machine, str(tmp_path), extra_params=extra)
    assert_bit_identical(pure, trace)


def test_stalled_node_is_named_and_nothing_is_left_running(tmp_path):
    machine = Machine.default().with_overrides(['run.duration=0.2'])
    extra = {'load': {'inject_stall_at_step': 50},
             'lockstep_clock': {'participant_timeout': 1.0}}
    with pytest.raises(runner.RunFailed, match=r"participant 'load' did not complete step 50"):
        runner.run_processes(machine, str(tmp_path), extra_params=extra)
    # The isolated_dds fixture then checks that no process of this domain is left.
