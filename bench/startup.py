# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Start-up time of ``axis-sim``: ``--help`` and ``params`` beside a bare interpreter.

Each command is run ``--repeat`` times as a fresh process of this interpreter
(``python -m axis_drive_ros.cli``, what the console script does); the table gives the
median and the best wall time of each, and the median less that of ``python -c pass``
(the interpreter's own start-up, measured in the same loop).  Target: ``--help`` and
``params`` under 0.3 s.  The heavy analysis libraries (python-control, scipy,
matplotlib) are imported only by the subcommands that use them; ``-X importtime`` on a
command shows what its start-up costs.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time

CLI = [sys.executable, '-m', 'axis_drive_ros.cli']
COMMANDS = {
    'python -c pass': [sys.executable, '-c', 'pass'],
    'axis-sim --help': CLI + ['--help'],
    'axis-sim params': CLI + ['params'],
    'axis-sim params --yaml': CLI + ['params', '--yaml'],
}
TARGET_S = 0.3


def wall_time(argv: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, env=os.environ)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeat', type=int, default=7)
    args = parser.parse_args()
    times: dict[str, list[float]] = {name: [] for name in COMMANDS}
    for _ in range(args.repeat):          # interleaved: load changes hit every command alike
        for name, argv in COMMANDS.items():
            times[name].append(wall_time(argv))
    bare = statistics.median(times['python -c pass'])
    print(f'{"command":<24} {"median s":>9} {"best s":>8} {"- bare s":>9}  target')
    for name, samples in times.items():
        median = statistics.median(samples)
        verdict = '' if name.startswith('python') else (
            f'< {TARGET_S:g} s: {"yes" if median < TARGET_S else "NO"}')
        print(f'{name:<24} {median:9.3f} {min(samples):8.3f} {median - bare:9.3f}  {verdict}')


if __name__ == '__main__':
    main()
