# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Soak: one long processes-mode run, watching throughput and each node's memory.

Starts the five node processes itself (as the runner does), then every ``--interval`` s of
wall time samples the recorder's progress (its stats file, rewritten at every chunk of
200 steps) and each process's VmRSS.  Prints steps/s per interval (is it steady?), RSS at
the start of stepping and at the end per process, then the overall steps/s and real-time
factor of the stepping.  Every process it started is ended, also on Ctrl-C or SIGTERM.

    .venv/bin/python bench/soak.py                  # 600 s of sim time
    .venv/bin/python bench/soak.py --duration 20    # a quick check

``ROS_DOMAIN_ID`` is honoured; discovery stays on localhost unless
``ROS_AUTOMATIC_DISCOVERY_RANGE`` says otherwise.
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

from axis_drive_ros import runner
from axis_drive_ros.model.machine import Machine


def rss_kib(pid: int, field: str = 'VmRSS') -> int | None:
    try:
        with open(f'/proc/{pid}/status', encoding='ascii') as f:
            for line in f:
                if line.startswith(field + ':'):
                    return int(line.split()[1])
    except OSError:
        pass
    return None


def soak(duration: float, interval: float, workdir: str) -> int:
    machine = Machine.default().with_overrides([f'run.duration={duration}'])
    final = machine.run.steps
    stats = os.path.join(workdir, runner.RECORDER_STATS)
    extra = runner.recorder_params(None, os.path.join(workdir, runner.BAG), stats)
    args = runner.ros_args(runner.write_params(machine, os.path.join(workdir, 'params.yaml'),
                                               extra), runner.DEFAULT_NAMESPACE)
    env = {**os.environ, 'ROS_AUTOMATIC_DISCOVERY_RANGE':
           os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')}
    procs: dict[str, subprocess.Popen] = {}
    first: dict[str, int | None] = {}
    last: dict[str, int | None] = {}
    try:
        for name in runner.NODES:
            with open(os.path.join(workdir, f'{name}.log'), 'w', encoding='utf-8') as log:
                procs[name] = runner.start_node(name, args, log, env)
        print(f'soak: {duration:g} s sim time, {final} steps, logs and bag in {workdir}')
        print(f'{"wall s":>8} {"step":>8} {"steps/s":>8}  ' + ' '.join(
            f'{n + " MiB":>18}' for n in runner.NODES))
        t0 = prev_t = time.monotonic()
        prev_steps = 0
        while any(p.poll() is None for p in procs.values()):
            time.sleep(interval)
            now, steps = time.monotonic(), runner.read_stats(stats).get('steps', 0)
            rss = {n: rss_kib(p.pid) for n, p in procs.items()}
            if steps and not first:
                first = rss
            last = {n: rss[n] or last.get(n) for n in procs}
            rate = (steps - prev_steps) / (now - prev_t)
            print(f'{now - t0:8.1f} {steps:8d} {rate:8.0f}  ' + ' '.join(
                f'{r / 1024:18.1f}' if r else f'{"exited":>18}' for r in rss.values()),
                  flush=True)
            prev_t, prev_steps = now, steps
            failed = [n for n, p in procs.items() if p.poll() not in (None, 0)]
            if failed or now - t0 > 10 * duration + 120:
                what = f'exited {procs[failed[0]].returncode}' if failed else 'still running'
                name = failed[0] if failed else 'lockstep_clock'
                print(f'soak: {name} {what}; see {workdir}/{name}.log', file=sys.stderr)
                return 1
        result = runner.read_stats(stats)
        print('\nRSS MiB     start      end   growth')
        for n in runner.NODES:
            a, b = (first.get(n) or 0) / 1024, (last.get(n) or 0) / 1024
            print(f'{n:<15} {a:8.1f} {b:8.1f} {b - a:+8.1f}')
        wall = result.get('stepping_wall_time')
        if result.get('end') != 'complete' or not wall:
            print(f'soak: recorder ended {result.get("end")!r}', file=sys.stderr)
            return 1
        print(f'\noverall: {final} steps in {wall:.1f} s of stepping: {final / wall:.0f} '
              f'steps/s, real-time factor {duration / wall:.2f}')
        return 0
    except KeyboardInterrupt:
        print('soak: interrupted', file=sys.stderr)
        return 130
    finally:
        runner.stop_processes(procs)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=600.0, help='sim time [s]')
    parser.add_argument('--interval', type=float, default=5.0, help='sampling period [s]')
    parser.add_argument('--out', help='keep logs and bag here (default: a temporary dir)')
    opts = parser.parse_args()
    signal.signal(signal.SIGTERM, signal.default_int_handler)   # SIGTERM as Ctrl-C
    workdir = opts.out or tempfile.mkdtemp(prefix='axis_soak_')
    os.makedirs(workdir, exist_ok=True)
    code = soak(opts.duration, opts.interval, workdir)
    if code == 0 and not opts.out:
        shutil.rmtree(workdir, ignore_errors=True)
    return code


if __name__ == '__main__':
    sys.exit(main())
