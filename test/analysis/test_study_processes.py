# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The local engine over two processes (analysis/study.py, model/batch.py in_processes).

Independent truth: the same study in one process; each set's row from the pure scheduler.
"""

import os

import pytest

from axis_drive_ros.analysis import study
from axis_drive_ros.model import kernel
from axis_drive_ros.model.batch import in_processes
from axis_drive_ros.model.machine import Machine


def test_two_processes_give_the_rows_of_one(monkeypatch):
    base = Machine.default().with_overrides(['run.duration=0.05'])
    sets = [{'load.slide.mass': 200.0 + 40.0 * i, 'drive.amplifier.current_limit': 4.0 + i}
            for i in range(6)]
    monkeypatch.setattr(study, 'PARALLEL_SETS', 4)
    forks = []
    fork = os.fork
    monkeypatch.setattr(os, 'fork', lambda: forks.append(1) or fork())
    two = list(study.LocalEngine(processes=2).rows(base, sets))
    assert len(forks) == 1   # the 6 sets: 3 here, 3 in the child
    one = list(study.LocalEngine(processes=1).rows(base, sets))
    assert two == one
    if kernel.compiler() is not None:   # the compiled rows: the single run's, bit for bit
        assert two[4] == study.run_set(base, sets[4])


def _fails_in_a_child(part):
    if part == 'child':
        raise ValueError(f'from pid {os.getpid()}')
    return os.getpid()


def test_a_child_process_s_failure_is_raised_and_the_child_ended():
    assert in_processes(_fails_in_a_child, ['here', 'there'])[0] == os.getpid()
    with pytest.raises(ValueError, match='from pid') as err:
        in_processes(_fails_in_a_child, ['here', 'child'])
    child = int(str(err.value).rsplit(' ', 1)[1])
    assert child != os.getpid()
    with pytest.raises(ChildProcessError):
        os.waitpid(child, os.WNOHANG)   # reaped: not left a zombie
