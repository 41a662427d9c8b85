# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A node killed outright leaves its Fast DDS shared-memory files in /dev/shm: the runner
removes those of the nodes it started, and nothing another process holds."""

import fcntl
import os
import shutil
import signal
import subprocess
import sys
import threading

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


def diagnosis(files, locks, err: str) -> str:
    """What a failure report needs: the files' modes and owners, who locks them, our caps."""
    modes = {}
    for name in sorted(files):
        try:
            st = os.stat(f'{SHM}/{name}')
            modes[name] = f'{st.st_mode & 0o7777:o} uid {st.st_uid}'
        except OSError as e:
            modes[name] = str(e)
    with open('/proc/self/status', encoding='ascii') as f:
        caps = [line.strip() for line in f if line.startswith('CapEff')]
    return f'modes {modes}; locks {sorted(locks)}; {caps}; runner said {err!r}'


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

    assert not left(held[victim]), (f'{victim} killed: left {sorted(left(held[victim]))}; '
                                    + diagnosis(left(held[victim]), held[victim], err))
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


SETPRIV = shutil.which('setpriv')


@pytest.mark.skipif(SETPRIV is None, reason='no setpriv')
def test_read_only_lock_files_are_removed_without_root_privileges(tmp_path):
    # Fast DDS makes its files with the creator's umask: under umask 0222 they are
    # read-only, which only CAP_DAC_OVERRIDE (taken away here) could open for writing.
    names = ['fastrtps_0123456789abcdef', 'fastrtps_0123456789abcdef_el']
    for name in names:
        (tmp_path / name).write_bytes(b'')
        (tmp_path / name).chmod(0o444)
    code = ('import sys; from axis_drive_ros import shm; '
            'print(sorted(shm.remove_abandoned([sys.argv[2]], shm_dir=sys.argv[1])))')
    out = subprocess.run([SETPRIV, '--bounding-set', '-dac_override', sys.executable, '-c',
                          code, str(tmp_path), names[1]],
                         capture_output=True, text=True, check=True).stdout
    assert out.strip() == str(sorted(names))
    assert os.listdir(tmp_path) == []


def test_a_lock_released_soon_after_is_still_removed(tmp_path):
    names = ['fastrtps_port7411', 'fastrtps_port7411_el', 'sem.fastrtps_port7411_mutex']
    for name in names:
        (tmp_path / name).write_bytes(b'')
    held = os.open(tmp_path / names[1], os.O_RDONLY)
    fcntl.flock(held, fcntl.LOCK_EX)
    release = threading.Timer(0.3, os.close, (held,))
    release.start()
    try:
        removed = shm.remove_abandoned([names[1]], shm_dir=str(tmp_path), patience=5.0)
    finally:
        release.join()
    assert sorted(removed) == sorted(names) and os.listdir(tmp_path) == []
    # Held beyond the patience: left as it is.
    (tmp_path / names[1]).write_bytes(b'')
    held = os.open(tmp_path / names[1], os.O_RDONLY)
    fcntl.flock(held, fcntl.LOCK_EX)
    try:
        assert shm.remove_abandoned([names[1]], shm_dir=str(tmp_path), patience=0.2) == []
    finally:
        os.close(held)
    assert os.listdir(tmp_path) == [names[1]]
