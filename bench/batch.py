# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Benchmark of the batch scheduler (model/batch.py) and of the engines it could use.

Prints, measured side by side in one run on the same machine sets (the default trapezoid,
0.6 s at 1 kHz, the slide mass, position gain and torque constant drawn per set):

1. The whole machine: the batch scheduler for N = 1, 10, 100, 1000 sets, recording the
   signals the study's metrics read, on its two engines (``numpy``: the stacked modules'
   code, a numpy call per operation; ``compiled``: that code traced once and compiled to
   one C loop over the rows, model/kernel.py) and on the compiled one over 2 processes
   (model.batch.in_processes, the rows split in two): aggregate real-time factor
   (simulated time of all sets / wall time, set-up included: each set's modules, the
   stacking, the discretisations, the trace; the array forms' and the C code's one-time
   compilation is printed apart), the cost per set, the ratio to N single runs of the
   pure scheduler (min(N, 40) runs, scaled to N), and the CPU time (this process and its
   children: the ratio load does not change).  Best of 3 rounds, the order alternated.
   Target (issue 15): 1000 sets at >= 5000x real time aggregate on 2 cores.
2. The engines on one kernel, the slideway's Stribeck friction (friction.stribeck, the
   largest piece of a batch step): numpy's array form (what the batch scheduler runs),
   numba compiling the same scalar source (njit, a loop over the rows) and JAX
   compiling its array form for jax.numpy (jit + vmap): first-call (compile) time and
   per-call time for N rows, and how far each is from the scalar function's values.
   numba and JAX are optional: a missing one is skipped with a line.
3. The study's engines (analysis/study.py), metrics included, for 1000 sets: the local
   engine in 1 and in 2 processes, the per-set path it replaced (run_set, measured on 40
   sets, scaled) and a Dask LocalCluster of 2 workers (batches as tasks; its start-up is
   printed apart).  ``--no-dask`` skips the cluster.
"""

import math
import os
import resource
import sys
import time

import numpy as np

from axis_drive_ros.model import batch
from axis_drive_ros.model.batch import BatchScheduler, in_processes
from axis_drive_ros.model.friction import stribeck
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate

COUNTS = (1, 10, 100, 1000)
ENGINES = ('numpy', 'compiled')
SIGNALS = ('load.motor_angle_per_metre', 'drive.second_angle', 'drive.second_speed',
           'controller.demand_position', 'controller.demand_velocity', 'drive.current',
           'drive.motor_torque', 'drive.voltage', 'load.torque_slideway_friction')


def machine_sets(count, seed=0):
    rng = np.random.default_rng(seed)
    base = Machine.default()
    return [base.with_overrides([
        f'load.slide.mass={float(rng.uniform(200, 500))!r}',
        f'controller.position_controller.pot_setting={float(rng.uniform(4, 8))!r}',
        f'drive.motor.torque_constant={float(rng.uniform(0.5, 0.8))!r}'])
        for _ in range(count)]


def timed(fn, repeats=1):
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def children_cpu():
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def batch_run(machines, engine, processes=1):
    """Wall, CPU (this process and its children), the busiest process's CPU and the
    set-up's wall time (s) of one batch run."""
    wall, cpu, children = time.perf_counter(), time.process_time(), children_cpu()
    setup = []

    def part(rows):
        start, own = time.perf_counter(), time.process_time()
        scheduler = BatchScheduler(rows, engine=engine)
        setup.append(time.perf_counter() - start)
        scheduler.run(lambda chunk: None, record=SIGNALS)
        return time.process_time() - own
    size = math.ceil(len(machines) / processes)
    parts = [machines[i:i + size] for i in range(0, len(machines), size)]
    busiest = max(in_processes(part, parts))
    return (time.perf_counter() - wall,
            time.process_time() - cpu + children_cpu() - children, busiest, setup[0])


def whole_machine(rounds=3):
    sets = machine_sets(max(COUNTS))
    simulated = sets[0].run.steps * sets[0].run.exchange_period
    singles = sets[:40]
    start = time.process_time()
    single = timed(lambda: [simulate(m) for m in singles]) / len(singles)
    single_cpu = (time.process_time() - start) / len(singles)
    print(f'1. whole machine: {sets[0].run.steps} steps ({simulated:g} s simulated) per set; '
          f'one pure run {single * 1e3:.2f} ms = {simulated / single:.0f}x real time '
          f'(CPU {single_cpu * 1e3:.2f} ms)')
    start = time.perf_counter()
    for engine in ENGINES:
        for n in (1, 2):   # one set's step has numbers where more have arrays
            BatchScheduler(sets[:n], engine=engine).run(lambda chunk: None, record=SIGNALS)
    print(f'   the array forms and the traced step compiled, once per process: '
          f'{time.perf_counter() - start:.3f} s (not in the times below)')
    print(f'   best of {rounds} rounds, the engines alternated; CPU: of this process and its '
          'children (the ratio load does not change); busiest: the CPU time of the process '
          'with the most work, N x simulated / it: the RTF idle cores would give (est.)')
    print(f'   {"N":>5} {"engine":21} {"batch s":>8} {"set-up s":>8} {"CPU s":>6} '
          f'{"per set ms":>10} {"aggregate RTF":>13} {"vs N single":>11} '
          f'{"CPU vs numpy":>12} {"busiest s":>9} {"RTF est.":>8}')
    rtf = {}
    for n in COUNTS:
        configs = [(engine, 1) for engine in ENGINES] + ([('compiled', 2)] if n > 1 else [])
        best = {c: (math.inf,) * 4 for c in configs}
        for r in range(rounds):
            for config in (configs if r % 2 == 0 else configs[::-1]):
                best[config] = tuple(map(min, best[config], batch_run(sets[:n], *config)))
        for (engine, processes), (wall, cpu, busiest, setup) in best.items():
            name = engine + (f', {processes} processes' if processes > 1 else '')
            rtf[n, engine, processes] = n * simulated / wall, n * simulated / busiest
            print(f'   {n:5d} {name:21} {wall:8.3f} {setup:8.3f} {cpu:6.3f} '
                  f'{wall / n * 1e3:10.3f} {n * simulated / wall:12.0f}x '
                  f'{n * single / wall:10.2f}x {best["numpy", 1][1] / cpu:11.2f}x '
                  f'{busiest:9.3f} {n * simulated / busiest:7.0f}x')
    top = max(COUNTS)
    reached, estimate = rtf[top, 'compiled', 2]
    print(f'   target: {top} sets >= 5000x real time aggregate on 2 cores: '
          f'{"met" if reached >= 5000 else "NOT met"} ({reached:.0f}x measured, {estimate:.0f}x '
          f'from the busiest process\'s CPU; load average {os.getloadavg()[0]:.1f}: on a busy '
          'machine the wall times are not the idle ones)')


def friction_rows(n, seed=1):
    rng = np.random.default_rng(seed)
    coulomb = rng.uniform(400, 900, n)
    return (rng.uniform(-0.01, 0.01, n), 1.2 * coulomb, coulomb, np.full(n, 2e-3),
            np.full(n, 2e-4), rng.uniform(20, 80, n))


def scalar_truth(args):
    return np.array([stribeck(*map(float, row))[0] for row in zip(*args)])


def numpy_engine():
    form = batch.array_function(stribeck)
    return 'numpy array form', lambda args: form(*args)[0]


def numba_engine():
    import numba
    kernel = numba.njit(stribeck)       # the scalar source, compiled

    @numba.njit
    def over_rows(v, breakaway, coulomb, v_st, v_c, viscous):
        out = np.empty(v.shape[0])
        for r in range(v.shape[0]):
            out[r] = kernel(v[r], breakaway[r], coulomb[r], v_st[r], v_c[r], viscous[r])[0]
        return out
    return f'numba {numba.__version__} njit', lambda args: over_rows(*args)


def jax_engine():
    import jax
    import jax.numpy as jnp
    jax.config.update('jax_enable_x64', True)
    batch.BACKENDS['jax'] = lambda: jnp
    compiled = jax.jit(jax.vmap(batch.array_function(stribeck, 'jax')))
    return (f'JAX {jax.__version__} jit+vmap',
            lambda args: np.asarray(compiled(*args)[0].block_until_ready()))


def engines():
    print('2. one kernel, the slideway friction (friction.stribeck) over N rows:')
    print(f'   {"engine":28} {"first call s":>12} ' + ' '.join(f'{f"N={n} us":>11}'
                                                          for n in COUNTS)
          + '  max rel. diff. from the scalar code')
    for make in (numpy_engine, numba_engine, jax_engine):
        try:
            name, run = make()
        except ImportError as err:
            print(f'   {make.__name__.removesuffix("_engine")}: skipped ({err.name} is not '
                  'installed; pip install it to compare)')
            continue
        cells, worst = [], 0.0
        first = None
        for n in COUNTS:
            args = friction_rows(n)
            start = time.perf_counter()
            out = run(args)
            first = time.perf_counter() - start if first is None else first
            per_call = timed(lambda: run(args), 200 if n < 1000 else 50)
            cells.append(f'{per_call * 1e6:11.2f}')
            truth = scalar_truth(args)
            worst = max(worst, float(np.max(np.abs(out - truth) / np.abs(truth))))
        print(f'   {name:28} {first:12.3f} ' + ' '.join(cells) + f'  {worst:.1e}')


def study_engines(dask=True):
    from axis_drive_ros.analysis import study
    rng = np.random.default_rng(2)
    base = Machine.default()
    sets = [{'load.slide.mass': float(m), 'controller.position_controller.pot_setting': float(a)}
            for m, a in zip(rng.uniform(200, 500, 1000), rng.uniform(4, 8, 1000))]
    simulated = len(sets) * base.run.steps * base.run.exchange_period
    print(f'3. the study, metrics included, {len(sets)} sets:')
    per_set = timed(lambda: [study.run_set(base, v) for v in sets[:40]]) / 40 * len(sets)
    print(f'   per-set path (run_set)       {per_set:8.2f} s  {simulated / per_set:7.0f}x real '
          'time (40 sets, scaled)')
    for processes in (1, 2):
        local = timed(lambda: list(study.LocalEngine(processes).rows(base, sets)), 3)
        print(f'   local engine, {processes} process{"es" if processes > 1 else "  "}  '
              f'{local:8.2f} s  {simulated / local:7.0f}x real time '
              f'({per_set / local:.1f}x the per-set path)')
    if not dask:
        return
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        print('   Dask: skipped (distributed is not installed)')
        return
    import logging
    start = time.perf_counter()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None, silence_logs=logging.CRITICAL) as cluster, \
            Client(cluster) as client:
        up = time.perf_counter() - start
        client.run(lambda: __import__('axis_drive_ros.model.batch'))
        engine = study.DaskEngine(address=cluster.scheduler_address)
        wall = timed(lambda: list(engine.rows(base, sets)))
    print(f'   Dask LocalCluster, 2 workers {wall:8.2f} s  {simulated / wall:7.0f}x real time '
          f'({per_set / wall:.1f}x the per-set path; the cluster started in {up:.1f} s, '
          'not counted)')


def main():
    whole_machine()
    engines()
    study_engines(dask='--no-dask' not in sys.argv[1:])


if __name__ == '__main__':
    main()
