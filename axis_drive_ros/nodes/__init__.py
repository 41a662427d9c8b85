# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""rclpy nodes hosting the core modules on the lockstep clock (no physics here)."""

import os
import signal

STARTED_BY = os.getppid()
"""The process that started this one, read before anything slow is imported: a node
that finds another parent later was orphaned before it could ask to end with it."""


def end_with_parent(name: str) -> None:
    """Have the kernel send this process SIGTERM when the process that started it dies.

    A node started by the runner, by ``ros2 launch`` or ``ros2 run`` must not outlive it,
    even when it is SIGKILLed (``prctl(PR_SET_PDEATHSIG)``, Linux; the signal follows the
    thread that started the node, which for all three is their main thread).  A parent
    that died before the call has left this process reparented: it stops itself the same
    way.  Light (no rclpy): the entry points call it before the node's imports.
    """
    import ctypes
    import sys
    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM, 0, 0, 0)  # PR_SET_PDEATHSIG
    except (AttributeError, OSError):
        return
    if os.getppid() != STARTED_BY:
        print(f'{name}: the process that started it (pid {STARTED_BY}) has ended; stopping',
              file=sys.stderr, flush=True)
        os.kill(os.getpid(), signal.SIGTERM)
