# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Any node SIGKILLed while the five run on their own (as started by hand or by
``ros2 launch``, no runner to stop them): every other node exits within its timeout with a
line naming the dead node, and the bag keeps every step completed, bit for bit."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from axis_drive_ros import runner
from axis_drive_ros.bag.reader import read_run
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate

EXIT_WITHIN = 12.0
"""The longest documented way to end: peer_timeout (10 s) plus a check or two."""


def recorded(stats) -> int:
    try:
        return json.loads(stats.read_text())['steps']
    except (OSError, ValueError):
        return 0


@pytest.mark.parametrize('victim', runner.NODES)
def test_every_other_node_ends_naming_a_sigkilled_one(tmp_path, victim):
    machine = Machine.default().with_overrides(['run.duration=60'])
    stats = tmp_path / 'stats.json'
    extra = {'recorder': {'output': str(tmp_path / 'bag'), 'stats_file': str(stats),
                          'chunk_steps': 50}}
    args = runner.ros_args(runner.write_params(machine, str(tmp_path / 'params.yaml'), extra),
                           '/x_axis')
    procs, logs = {}, {}
    try:
        for name in runner.NODES:
            logs[name] = tmp_path / f'{name}.log'
            with open(logs[name], 'w', encoding='utf-8') as log:
                procs[name] = subprocess.Popen(
                    [sys.executable, '-m', f'axis_drive_ros.nodes.{name}', *args],
                    stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT)
        deadline = time.monotonic() + 90
        while recorded(stats) < 300:
            assert time.monotonic() < deadline, 'the run did not get going'
            assert all(p.poll() is None for p in procs.values())
            time.sleep(0.05)
        os.kill(procs[victim].pid, signal.SIGKILL)
        killed = time.monotonic()
        ended = {}
        while len(ended) < len(procs) and time.monotonic() - killed < EXIT_WITHIN + 10:
            for name, p in procs.items():
                if name not in ended and p.poll() is not None:
                    ended[name] = time.monotonic() - killed
            time.sleep(0.05)
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
            p.wait()
    survivors = [n for n in runner.NODES if n != victim]
    late = {n: ended.get(n) for n in survivors if ended.get(n, 99.0) > EXIT_WITHIN}
    assert not late, f'exit times after the SIGKILL of {victim}: {late}'
    for name in survivors:
        text = logs[name].read_text()
        errors = [ln for ln in text.splitlines() if f'{name}: error:' in ln]
        assert procs[name].returncode == 1 and errors, text
        assert victim in errors[-1], errors[-1]
    bag = read_run(str(tmp_path))
    assert not bag.complete and 0 < bag.steps < machine.run.steps
    pure = simulate(machine)
    for module, signals in bag.trace.outputs.items():
        for name, values in signals.items():
            expected = pure[f'{module}.{name}'][:bag.steps + 1]
            assert np.array_equal(values.view(np.uint64), expected.view(np.uint64)), name
