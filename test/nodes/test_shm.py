# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A node killed outright leaves its Fast DDS shared-memory files in /dev/shm: the runner
removes those of the nodes it started, and nothing another process holds."""

import fcntl
import os
import signal

import pytest
from test_liveness import end, node_children, start_run, wait_for_steps

from axis_drive_ros import shm

SHM = '/dev/shm'


def fastdds_locks_held(pid: int) -> set[str]:
    """The /dev/shm/fastrtps_*_el files process ``pid`` has open, read from /proc."""
    out = set()
    for fd in os.listdir(f'/proc/{pid}/fd'):
        try:
            target = os.readlink(f'/proc/{pid}/fd/{fd}')
        except OSError:
            continue
        if target.startswith(f'{SHM}/fastrtps_') and target.endswith('_el'):
            out.add(os.path.basename(target))
    return out


def files_of(lock: str) -> set[str]:
    """What Fast DDS creates with a lock file: the segment or port, a port's semaphore."""
    base = lock.removesuffix('_el')
    return {lock, base} | ({f'sem.{base}_mutex'} if base.startswith('fastrtps_port') else set())


def locked(path: str) -> bool:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return False
    except OSError:
        return True
    finally:
        os.close(fd)


@pytest.mark.skipif(not os.path.isdir(SHM), reason='no /dev/shm')
@pytest.mark.parametrize('victim', ['load', 'recorder'])
def test_the_runner_removes_what_a_killed_node_left(tmp_path, victim):
    before = set(os.listdir(SHM))
    p = start_run(tmp_path / 'run', 60)
    try:
        wait_for_steps(tmp_path, p, 300)
        nodes = node_children(p.pid)
        held = {name: fastdds_locks_held(pid) for name, pid in nodes.items()}
        assert all(held.values()), held   # each node: its segment and its ports
        os.kill(nodes[victim], signal.SIGKILL)
        _, err = p.communicate(timeout=120)
    finally:
        end(p)
    assert p.returncode == 1 and f"node '{victim}'" in err, err
    after = set(os.listdir(SHM)) - before   # only files created during the test

    def left(locks):   # none whose lock a live process has taken since (a port reused)
        return {f for lock in locks if not locked(f'{SHM}/{lock}')
                for f in files_of(lock)} & after

    assert not left(held[victim]), f'{victim} killed: left {sorted(left(held[victim]))}'
    # The others closed their participants: their segments and locks are gone (Fast DDS
    # itself leaves a closed port's file and semaphore, for the next user of that port).
    others = {lock for name, locks in held.items() if name != victim for lock in locks}
    assert not {f for f in left(others) if not f.startswith(('fastrtps_port', 'sem.'))
                or f.endswith('_el')}


def test_only_unheld_files_of_the_given_locks_are_removed(tmp_path):
    names = ['fastrtps_0123456789abcdef', 'fastrtps_0123456789abcdef_el',
             'fastrtps_port7411', 'fastrtps_port7411_el', 'sem.fastrtps_port7411_mutex',
             'fastrtps_fedcba9876543210', 'fastrtps_fedcba9876543210_el',   # held
             'fastrtps_port7413', 'fastrtps_port7413_el',   # not ours
             'notes.txt']
    for name in names:
        (tmp_path / name).write_bytes(b'')
    held = os.open(tmp_path / 'fastrtps_fedcba9876543210_el', os.O_RDWR)
    fcntl.flock(held, fcntl.LOCK_EX)
    try:
        removed = shm.remove_abandoned(
            ['fastrtps_0123456789abcdef_el', 'fastrtps_port7411_el',
             'fastrtps_fedcba9876543210_el', 'fastrtps_port7999_el'], shm_dir=str(tmp_path))
    finally:
        os.close(held)
    assert sorted(removed) == sorted(names[:5])
    assert sorted(os.listdir(tmp_path)) == sorted(names[5:])
