# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Start-up time of ``axis-sim``: ``--help`` and ``params`` beside a bare interpreter.

Each command is run ``--repeat`` times as a fresh process of this interpreter
(``python -m axis_drive_ros.cli``, what the console script does); the table gives the
median and the best wall time of each, and the median less that of ``python -c pass``
(the interpreter's own start-up, measured in the same loop), and the median CPU time
(user + system), which a loaded machine inflates less than the wall time.  Target:
``--help`` and ``params`` under 0.3 s.  The heavy analysis libraries (python-control, scipy,
matplotlib) are imported only by the subcommands that use them; ``-X importtime`` on a
command shows what its start-up costs.
"""

from __future__ import annotations

import argparse
import os
import resource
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


def times(argv: list[str]) -> tuple[float, float]:
    """Wall time and CPU time (user + system) of one run of ``argv``."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, env=os.environ)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeat', type=int, default=7)
    args = parser.parse_args()
    samples: dict[str, list[tuple[float, float]]] = {name: [] for name in COMMANDS}
    for _ in range(args.repeat):          # interleaved: load changes hit every command alike
        for name, argv in COMMANDS.items():
            samples[name].append(times(argv))
    bare = statistics.median(w for w, _ in samples['python -c pass'])
    print(f'{"command":<24} {"median s":>9} {"best s":>8} {"- bare s":>9} {"cpu s":>7}  target')
    for name, runs in samples.items():
        median = statistics.median(w for w, _ in runs)
        cpu = statistics.median(c for _, c in runs)
        verdict = '' if name.startswith('python') else (
            f'< {TARGET_S:g} s: {"yes" if median < TARGET_S else "NO"}')
        print(f'{name:<24} {median:9.3f} {min(w for w, _ in runs):8.3f} {median - bare:9.3f} '
              f'{cpu:7.3f}  {verdict}')

if __name__ == '__main__':
    main()
