# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The ``axis-sim`` executable.

A Ctrl-C while Python is still loading the program (numpy, the commands) is an interruption
like one during a run (``cli.main``'s): one line, exit status 130, not a KeyboardInterrupt
traceback.
"""

import sys

INTERRUPTED = 'axis-sim: interrupted'
EXIT_INTERRUPTED = 130


def main() -> int:
    try:
        from .cli import main as run
        return run()
    except KeyboardInterrupt:   # one that cli.main's own handling did not take
        print(INTERRUPTED, file=sys.stderr)
        return EXIT_INTERRUPTED
