# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A participant killed outright at a random step: the run stops at once, names it and the
step, and the bag holds every step completed before it, bit for bit."""

import random
import re
import time

import numpy as np
import pytest

from axis_drive_ros import runner
from axis_drive_ros.bag.reader import read_run
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate

STEP = random.Random(2026).randrange(60, 400)
pytestmark = pytest.mark.wall_clock   # the run stops within 2 s of the kill


@pytest.mark.parametrize('node', ['controller', 'drive', 'load', 'lockstep_clock'])
def test_sigkill_of_a_participant(tmp_path, node, faulty_nodes):
    machine = Machine.default().with_overrides(['run.duration=0.6'])
    extra = {node: {'inject_signal_at_step': STEP}}
    with pytest.raises(runner.RunFailed) as info:
        runner.run_processes(machine, str(tmp_path), extra_params=extra)
    failed_at = time.time()
    message = str(info.value)
    assert f"node '{node}'" in message and 'SIGKILL' in message
    killed = float(re.search(r'SIGKILL at step \d+ \(wall ([\d.]+)\)',
                             (tmp_path / f'{node}.log').read_text()).group(1))
    assert failed_at - killed < 2.0  # detected, others ended, bag closed and read
    recorded = int(re.search(r'steps 0\.\.(\d+) recorded', message).group(1))
    assert STEP - 3 <= recorded < STEP + 1
    bag = read_run(str(tmp_path))
    assert not bag.complete and bag.steps == recorded
    pure = simulate(machine)
    for module, signals in bag.trace.outputs.items():
        for name, values in signals.items():
            expected = pure[f'{module}.{name}'][:recorded + 1]
            assert np.array_equal(values.view(np.uint64), expected.view(np.uint64)), name
