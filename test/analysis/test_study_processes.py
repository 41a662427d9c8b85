# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The local engine over two processes (analysis/study.py, model/batch.py in_processes).

Independent truth: the same study in one process; each set's row from the pure scheduler.
"""

import contextlib
import functools
import os
import signal
import subprocess
import tempfile
import time

import pytest

from axis_drive_ros.analysis import study
from axis_drive_ros.commands.common import RunError
from axis_drive_ros.commands.study import engine_rows
from axis_drive_ros.model import batch, kernel
from axis_drive_ros.model.batch import ProcessEnded, in_processes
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


def _running(child: int) -> bool:
    try:
        return os.waitpid(child, os.WNOHANG) == (0, 0)
    except ChildProcessError:   # ended and reaped
        return False


class _Interrupted(BaseException):
    """What the test's alarm raises in the parent, as Ctrl-C's KeyboardInterrupt does."""


@contextlib.contextmanager
def interrupted_after(seconds: float):
    """``_Interrupted`` raised here after ``seconds`` (as Ctrl-C raises KeyboardInterrupt)."""
    def interrupt(*_):
        raise _Interrupted
    previous = signal.signal(signal.SIGALRM, interrupt)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        with pytest.raises(_Interrupted):
            yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


@pytest.fixture
def forked(monkeypatch):
    """The pids of the processes forked; any still running at the end killed."""
    pids = []
    fork = os.fork

    def recorded_fork():
        pid = fork()
        if pid:
            pids.append(pid)
        return pid
    monkeypatch.setattr(os, 'fork', recorded_fork)
    yield pids
    for pid in filter(_running, pids):
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)


def test_an_interruption_while_waiting_for_a_child_ends_every_child_and_is_raised(forked):
    with interrupted_after(0.5):   # here: 0.05 s, then waiting on the children
        in_processes(time.sleep, [0.05, 30, 30])
    assert len(forked) == 2 and not any(map(_running, forked))


def _compiles_in(directory, part):
    """As kernel.compiled: a temporary directory, a compiler (here ``sleep``) run in it."""
    with tempfile.TemporaryDirectory(prefix='axis-sim-kernel-', dir=directory):
        subprocess.run(['sleep', str(part)], check=False)


def test_an_interruption_while_the_children_compile_leaves_no_temporary_files(tmp_path, forked):
    with interrupted_after(1.0):
        in_processes(functools.partial(_compiles_in, tmp_path), [0.1, 30, 30])
    assert len(forked) == 2 and not any(map(_running, forked))
    assert list(tmp_path.iterdir()) == []


def _killed_in_a_child(part):
    if part == 'child':
        os.kill(os.getpid(), signal.SIGKILL)
    return part


def test_a_killed_child_is_one_line_of_the_study_command(forked):
    with pytest.raises(ProcessEnded, match=r'\(pid \d+\) ended without a result '
                                           r'\(killed by signal 9\)') as err:
        in_processes(_killed_in_a_child, ['here', 'child'])
    assert not any(map(_running, forked))

    class Killed:
        name = 'local'

        def rows(self, base, sets):
            raise err.value
    with pytest.raises(RunError) as one:
        engine_rows(Killed(), None, [], None, None)
    assert str(one.value) == f'local: {err.value}' and '\n' not in str(one.value)


def _terminated_in_a_child(part):
    if part == 'child':
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(60)
    return part


def test_a_child_terminated_from_outside_is_one_line_not_a_silent_exit(forked):
    # The child's SIGTERM handler unwinds it with SystemExit(143); raised here as it came,
    # axis-sim study exited 143 with no word.
    with pytest.raises(ProcessEnded, match=r'\(pid \d+\) ended without a result '
                                           r'\(stopped by SIGTERM\)'):
        in_processes(_terminated_in_a_child, ['here', 'child'])
    assert not any(map(_running, forked))


def test_without_fork_the_parts_run_here_one_after_the_other(monkeypatch):
    monkeypatch.delattr(os, 'fork')
    assert in_processes(lambda part: (os.getpid(), part), ['a', 'b', 'c']) == [
        (os.getpid(), 'a'), (os.getpid(), 'b'), (os.getpid(), 'c')]


def _stays_after_sigterm(flag, part):
    """Here: wait until the child ignores SIGTERM, then fail; the child: sleep on."""
    if part == 'child':
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        flag.touch()
        time.sleep(60)
    deadline = time.monotonic() + 60
    while not flag.exists() and time.monotonic() < deadline:
        time.sleep(0.01)
    raise ValueError('here')


def test_a_child_that_ignores_sigterm_is_killed_after_ending_s(tmp_path, forked, monkeypatch):
    monkeypatch.setattr(batch, 'ENDING_S', 0.5)
    start = time.monotonic()
    with pytest.raises(ValueError, match='here'):
        in_processes(functools.partial(_stays_after_sigterm, tmp_path / 'flag'),
                     ['here', 'child'])
    assert time.monotonic() - start < 30.0   # killed, not waited for (it sleeps 60 s)
    assert len(forked) == 1
    with pytest.raises(ChildProcessError):
        os.waitpid(forked[0], os.WNOHANG)   # killed and reaped


def _fails_after_the_child_ended(forked, part):
    if part == 'child':
        return part
    os.waitid(os.P_PID, forked[0], os.WEXITED | os.WNOWAIT)   # ended, left to reap
    raise ValueError('here')


def test_a_child_that_ended_with_status_0_is_reaped_at_once(forked, monkeypatch):
    monkeypatch.setattr(batch, 'ENDING_S', 30.0)
    start = time.monotonic()
    with pytest.raises(ValueError, match='here'):
        in_processes(functools.partial(_fails_after_the_child_ended, forked), ['here', 'child'])
    assert time.monotonic() - start < 15.0   # not ENDING_S's wait for a running child
    with pytest.raises(ChildProcessError):
        os.waitpid(forked[0], os.WNOHANG)


class _Unpicklable(Exception):
    def __init__(self, text):
        super().__init__(text)
        self.held = lambda: text


def _fails_unpicklably_in_a_child(part):
    if part == 'child':
        raise _Unpicklable('held a lambda')
    return part


def test_a_child_s_exception_that_does_not_pickle_comes_back_as_its_text(forked):
    with pytest.raises(RuntimeError, match=r'^_Unpicklable: held a lambda$'):
        in_processes(_fails_unpicklably_in_a_child, ['here', 'child'])


def _exits_in_a_child(part):
    if part == 'child':
        os._exit(3)
    return part


def test_a_child_that_exits_without_a_result_is_named_by_its_exit_status(forked):
    with pytest.raises(ProcessEnded, match=r'ended without a result \(exit status 3\)$'):
        in_processes(_exits_in_a_child, ['here', 'child'])
