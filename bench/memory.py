# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Benchmark of memory against run length: peak RSS of ``axis-sim run`` and ``analyze``.

For each duration (sim time, default trapezoid machine with ``run.duration`` set) and
mode, one fresh process runs ``axis-sim run`` (through ``cli.main``) and reports its own
peak RSS (the runner; in-process and pure mode: everything) and that of its largest child
(processes mode: the biggest node).  ``analyze`` is measured the same way on the bag of
the pure run of that duration.  Each row is also given as a ratio to the same mode's
shortest duration: target (issue 11) <= 1.5 for 3600 s against 10 s, in every mode.

Run with ``nice -n 10`` on a shared machine; 3600 s takes ~1 min in pure mode, ~15 min
in-process and ~25 min in processes mode.  Outputs go to a temporary directory of the
benchmark's own (or ``--work``), deleted run by run.
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

MODES = ('pure', 'in-process', 'processes', 'analyze')

MEASURE = r'''
import json, resource, sys, time
from axis_drive_ros.cli import main
start = time.perf_counter()
status = main(sys.argv[1:])
wall = time.perf_counter() - start
own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
children = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
print(json.dumps({'status': status, 'wall_s': wall, 'self_kib': own, 'child_kib': children}),
      file=sys.__stderr__)
'''


def measure(argv: list[str]) -> dict:
    """Run ``axis-sim ARGV`` in a fresh interpreter; its exit status, wall time and peaks."""
    proc = subprocess.run([sys.executable, '-c', MEASURE, *argv], stdout=subprocess.DEVNULL,
                          stderr=subprocess.PIPE, text=True, check=False)
    last = proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else ''
    try:
        result = json.loads(last)
    except ValueError:
        raise SystemExit(f'axis-sim {" ".join(argv)} failed:\n{proc.stderr}') from None
    if result['status'] != 0:
        raise SystemExit(f'axis-sim {" ".join(argv)}: exit status {result["status"]}\n'
                         f'{proc.stderr}')
    return result


def run_argv(mode: str, duration: float, out: str, timeout: float | None = None) -> list[str]:
    argv = ['run', '--mode', mode, '--quiet', '--no-progress', '--out', out,
            '--set', f'run.duration={duration:g}']
    if timeout is not None and mode != 'pure':
        argv += ['--ros-param', f'lockstep_clock.participant_timeout={timeout!r}']
    return argv


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--durations', type=float, nargs='+', default=[10, 60, 600],
                        metavar='S', help='sim times to run (s); default 10 60 600')
    parser.add_argument('--modes', nargs='+', choices=MODES, default=list(MODES))
    parser.add_argument('--work', help='directory for the runs (default: a new temporary one)')
    parser.add_argument('--participant-timeout', type=float, metavar='S',
                        help="the lockstep clock's participant_timeout in the ROS modes "
                             '(default 2 s; longer on a heavily loaded machine)')
    args = parser.parse_args()
    # The ROS modes' nodes in a domain of their own, on this host (give each benchmark
    # running at the same time its own ROS_DOMAIN_ID).
    os.environ.setdefault('ROS_DOMAIN_ID', '44')
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    work = tempfile.mkdtemp(prefix='axis-memory-', dir=args.work)
    rows = []
    print(f'{"mode":<11} {"sim_s":>7} {"wall_s":>8} {"peak_mib":>9} {"child_mib":>9} '
          f'{"vs_first":>8} {"child_vs":>8}', flush=True)
    first, first_child = {}, {}
    try:
        for duration in sorted(args.durations):
            pure_out = None
            for mode in args.modes:
                if mode == 'analyze':
                    if pure_out is None:
                        pure_out = os.path.join(work, f'pure-{duration:g}')
                        measure(run_argv('pure', duration, pure_out))
                    result = measure(['analyze', pure_out, '--json'])
                else:
                    out = os.path.join(work, f'{mode}-{duration:g}')
                    result = measure(run_argv(mode, duration, out, args.participant_timeout))
                    if mode == 'pure':
                        pure_out = out
                    else:
                        shutil.rmtree(out)
                peak, child = result['self_kib'] / 1024, result['child_kib'] / 1024
                first.setdefault(mode, peak)
                first_child.setdefault(mode, child)
                rows.append((mode, duration, result))
                # The nodes (processes mode) are held to the same target as the runner.
                child_vs = f'{child / first_child[mode]:7.2f}x' if first_child[mode] else '      -'
                print(f'{mode:<11} {duration:7g} {result["wall_s"]:8.1f} {peak:9.1f} '
                      f'{child:9.1f} {peak / first[mode]:7.2f}x {child_vs}', flush=True)
            if pure_out is not None:
                shutil.rmtree(pure_out)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    print(f'(at {time.strftime("%Y-%m-%d %H:%M")}; vs_first, child_vs: peak RSS of the '
          "process and of its largest child over the same mode's shortest run; target <= 1.5x)")


if __name__ == '__main__':
    main()
