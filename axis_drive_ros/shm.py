# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The Fast DDS shared-memory files a node leaves in /dev/shm when it dies unclean.

Each Fast DDS participant (one per node process) creates, on Linux, in ``/dev/shm``:

- its segment ``fastrtps_<16 hex digits>`` (the messages it publishes), with the lock file
  ``fastrtps_<16 hex digits>_el``;
- a port per unicast locator it listens on, ``fastrtps_port<N>``, with the lock file
  ``fastrtps_port<N>_el`` and the semaphore ``sem.fastrtps_port<N>_mutex``.

The owner holds an exclusive ``flock`` on each ``_el`` file for as long as it lives, and
removes the files when it closes.  A process killed outright leaves them behind; the
kernel drops its locks.  Other processes map these files too (to read a segment, to write
to a port), but only the owner holds the ``_el`` file open.

``fastdds shm clean`` removes every unlocked Fast DDS file on the machine, whoever made
it; the runner removes only those of its own nodes: the ``_el`` files each node held open
(read from ``/proc/PID/fd`` while it ran) and their companions, each only if no process
holds its lock any more.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import re
import time

SHM_DIR = '/dev/shm'
LOCK_FILE = re.compile(r'^fastrtps_(port\d{1,5}|[0-9a-f]{16})_el$')


def held_locks(pid: int, shm_dir: str = SHM_DIR) -> set[str]:
    """Names of the Fast DDS lock files that process ``pid`` holds open (none once gone)."""
    found = set()
    with contextlib.suppress(OSError):
        for fd in os.listdir(f'/proc/{pid}/fd'):
            with contextlib.suppress(OSError):
                where, name = os.path.split(os.readlink(f'/proc/{pid}/fd/{fd}'))
                if where == shm_dir and LOCK_FILE.match(name):
                    found.add(name)
    return found


def companions(lock: str) -> list[str]:
    """Lock file ``lock``, its segment or port, and a port's semaphore."""
    base = lock[:-len('_el')]
    return [base, lock] + ([f'sem.{base}_mutex'] if base.startswith('fastrtps_port') else [])


def remove_abandoned(locks, shm_dir: str = SHM_DIR, patience: float = 1.0) -> list[str]:
    """Remove the files of each lock in ``locks`` that no process holds; the names removed.

    The lock is taken (the file is never created) while its files are removed, so a
    process that tries to take the same port meanwhile finds it in use and picks another.
    A lock still held is tried again for ``patience`` seconds: the kernel may release a
    killed process's locks a little after its parent has reaped it.
    """
    removed: list[str] = []
    pending = sorted(locks)
    deadline = time.monotonic() + patience
    while pending:
        pending = [lock for lock in pending if not _remove_if_free(lock, shm_dir, removed)]
        if not pending or time.monotonic() >= deadline:
            break
        time.sleep(0.1)
    return removed


def _remove_if_free(lock: str, shm_dir: str, removed: list[str]) -> bool:
    """Remove ``lock``'s files if no process holds it; False if one does."""
    try:   # read-only: flock needs no write access, and the file may be mode 0444
        fd = os.open(os.path.join(shm_dir, lock), os.O_RDONLY)
    except OSError:
        return True   # gone: its owner closed it
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return False   # held: a live process owns it (a port number taken again)
        for name in companions(lock):
            with contextlib.suppress(FileNotFoundError):
                os.unlink(os.path.join(shm_dir, name))
                removed.append(name)
        return True
    finally:
        os.close(fd)
