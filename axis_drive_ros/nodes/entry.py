# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The node executables' entry points, light enough to run before rclpy is imported.

Importing a node takes 0.3-1 s (rclpy, numpy, the model).  A stop signal in that time
would surface as a KeyboardInterrupt traceback from some import; here it ends the process
at once and quietly, with the status of a stopped node (:data:`STOPPED`): nothing is open
yet.  Once the node runs, its own handlers take over (:func:`.lockstep.ros_session`).

``python -m axis_drive_ros.nodes.entry NODE [ARGS]`` runs the same as the executable NODE.
"""

import importlib
import importlib.util
import os
import signal
import sys

from . import end_with_parent

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
"""Signals that stop a node cleanly: Ctrl-C, ``kill``, launch's escalation, the terminal
closing."""

STOPPED = 0
"""Exit status of a node stopped by one of STOP_SIGNALS, as in the ROS 2 demos (a stop is
``except (KeyboardInterrupt, ExternalShutdownException): pass``): ``ros2 launch`` logs it as
"process has finished cleanly", not as "process has died".  Whether the run completed is
in the bag's metadata and in the node's last line (``NODE: stopped by SIGNAL``)."""

ROS_EXTRA = "pip install 'axis_drive_ros[ros]'"
"""What brings the ROS 2 wheels (rclpy and the message packages) when they are missing."""


def ros_missing(what: str) -> str | None:
    """The one line saying that ``what`` needs ROS and what to install; None if it is here.

    Looked up, not imported: this module runs before rclpy is imported (see above).
    """
    if importlib.util.find_spec('rclpy') is None:
        return f'{what} needs ROS 2 (rclpy), which is not installed here: {ROS_EXTRA}'
    return None


def _stopped_while_starting(signum, frame):
    os._exit(STOPPED)


def executables() -> tuple[str, ...]:
    """The node executables, from the system table: imports the model, so only once quiet."""
    from ..model.system import EXECUTABLES
    return EXECUTABLES


def start_quietly(node: str) -> None:
    """Quiet stop handlers, and end with the parent: before anything slow is imported."""
    for s in STOP_SIGNALS:
        signal.signal(s, _stopped_while_starting)
    end_with_parent(node)


def run(node: str) -> int:
    """Import node ``node``'s module (after :func:`start_quietly`), then run its ``main``."""
    problem = ros_missing(node)
    if problem:
        print(problem, file=sys.stderr)
        return 1
    main = importlib.import_module(f'{__package__}.{node}').main
    code = main()
    for s in STOP_SIGNALS:   # the node has ended: its status stands
        signal.signal(s, signal.SIG_IGN)
    return code


def main() -> None:
    """The executable ``scripts/NODE`` (named by its file): run node NODE, exit its status."""
    name = os.path.basename(sys.argv[0])
    start_quietly(name)
    if name not in executables():
        sys.exit(f'{name}: not a node executable (one of {", ".join(executables())})')
    sys.exit(run(name))


if __name__ == '__main__':
    start_quietly(sys.argv[1] if len(sys.argv) > 1 else __spec__.name)
    if len(sys.argv) < 2 or sys.argv[1] not in executables():
        sys.exit(f'usage: python -m {__spec__.name} {{{",".join(executables())}}} [ARGS]')
    sys.exit(run(sys.argv.pop(1)))
