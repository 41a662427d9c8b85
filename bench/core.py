# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Benchmark of the physics core: pure scheduler against the monolithic stiff solver.

Prints, measured side by side in one run on the default trapezoid (1 kHz exchange):
the pure lockstep scheduler's real-time factor (best of several runs, and the first
run including its one-time set-up; a 10 s run whole and streamed in chunks to a sink),
the monolithic reference's, and their ratio.
Target (issue 2): the pure scheduler >= 100x real time.
"""

import time

from axis_drive_ros.analysis.reference import simulate_reference
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate


def best_of(fn, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times), times[0]


def main():
    machine = Machine.default()
    sim_time = machine.run.steps * machine.run.exchange_period
    pure_best, pure_first = best_of(lambda: simulate(machine), 7)
    long = machine.with_overrides(['run.duration=10'])
    pure_long, _ = best_of(lambda: simulate(long), 3)
    streamed, _ = best_of(lambda: simulate(long, sink=lambda chunk: None), 3)
    ref_best, _ = best_of(lambda: simulate_reference(machine), 1)
    print(f'default trapezoid, {machine.run.steps} steps of '
          f'{machine.run.exchange_period * 1e3:g} ms ({sim_time:g} s simulated)')
    rtf_first, rtf_best = sim_time / pure_first, sim_time / pure_best
    print(f'pure scheduler    first run {pure_first * 1e3:8.2f} ms  RTF {rtf_first:7.1f}x')
    print(f'pure scheduler    best of 7 {pure_best * 1e3:8.2f} ms  RTF {rtf_best:7.1f}x')
    print(f'pure scheduler    10 s run  {pure_long * 1e3:8.2f} ms  RTF {10 / pure_long:7.1f}x '
          f'({pure_long / 1e4 * 1e6:.2f} us/step)')
    print(f'pure, streamed    10 s run  {streamed * 1e3:8.2f} ms  RTF {10 / streamed:7.1f}x '
          f'({streamed / 1e4 * 1e6:.2f} us/step; chunks of 1000 steps to a sink, as axis-sim '
          'run does)')
    print(f'monolithic ref.   one run   {ref_best * 1e3:8.2f} ms  RTF {sim_time / ref_best:7.1f}x')
    print(f'speed ratio pure / monolithic: {ref_best / pure_best:.1f}x')
    print(f'target >= 100x real time: {"met" if sim_time / pure_best >= 100 else "NOT met"}')


if __name__ == '__main__':
    main()
