# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""rclpy nodes hosting the core modules on the lockstep clock (no physics here)."""

import os
import signal

STARTED_BY = os.getppid()
"""The process that started this one, read before anything slow is imported: a node
that finds another parent later was orphaned before it could ask to end with it."""


_ends_with_parent = False
"""Whether this process asked to end with its parent (:func:`end_with_parent`)."""


def end_with_parent(name: str) -> None:
    """Have the kernel end this process when the process that started it dies.

    A node started by the runner, by ``ros2 launch`` or ``ros2 run`` must not outlive it,
    even when it is SIGKILLed (``prctl(PR_SET_PDEATHSIG)``, Linux; the signal follows the
    thread that started the node, which for all three is their main thread).  While the
    node starts the signal is SIGKILL: a node stuck inside the middleware's set-up cannot
    take SIGTERM (seen: Fast DDS spinning for ever in the creation of a node, on a
    shared-memory port whose creator was killed half-way; Python runs a handler only once
    the C call returns), and there is nothing of its own to save yet.  Once it serves,
    :func:`stop_with_parent` makes it SIGTERM.  A parent that died before the call has left
    this process reparented: it stops itself.  Light (no rclpy): the entry points call it
    before the node's imports.
    """
    import sys
    global _ends_with_parent
    if not _parent_death_signal(signal.SIGKILL):
        return
    _ends_with_parent = True
    if os.getppid() != STARTED_BY:
        print(f'{name}: the process that started it (pid {STARTED_BY}) has ended; stopping',
              file=sys.stderr, flush=True)
        os.kill(os.getpid(), signal.SIGTERM)


def stop_with_parent() -> None:
    """From now on the parent's death is SIGTERM: the node stops as on any stop signal.

    Called by a node about to serve (its handlers in place; the recorder closes its bag);
    nothing in a process that did not call :func:`end_with_parent` (an in-process run's).
    """
    if _ends_with_parent and _parent_death_signal(signal.SIGTERM) and \
            os.getppid() != STARTED_BY:
        os.kill(os.getpid(), signal.SIGTERM)


def _parent_death_signal(signum: int) -> bool:
    """``prctl(PR_SET_PDEATHSIG, signum)``; False where there is no such call."""
    import ctypes
    try:
        return ctypes.CDLL(None, use_errno=True).prctl(1, signum, 0, 0, 0) == 0
    except (AttributeError, OSError):
        return False
