# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""``axis-sim study``: a grid, a sample or a file of parameter sets, one metrics row each.

``cli.build_parser`` registers it with :func:`add_study`.  The design, the engines and the
table are :mod:`axis_drive_ros.analysis.study`; this module reads the options, checks
every set before anything runs, and writes the output whole (``output.Output``).

Exit status: 0 done; 1 the study failed while running (a Dask cluster lost or not
reached); 2 bad input (nothing is written).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import time

from ..model.params import check_option
from .common import SUMMARY, CliError, RunError, load_machine, machine_options

TABLE = ('study.csv', 'study.parquet')
MAP_METRICS = ('rise_time_s', 'overshoot_pct', 'settling_time_s', 'max_following_error_um',
               'peak_current_a', 'rms_current_a')
"""The metrics of ``tuning_map.png`` (the other plots show :data:`SUMMARY`)."""
MAX_WORKERS = 256


def add_study(subparsers) -> None:
    """Register ``study (--vary ... [--sample N] | --sets FILE) --out DIR ...``."""
    from ..analysis.study import MAX_SETS, METHODS
    from ..output import FORCE_HELP
    p = subparsers.add_parser(
        'study', help='many parameter sets of the machine: a metrics table and plots',
        description='Run parameter sets of the machine on the batch scheduler, each '
                    'giving the metrics of metrics.json: a grid (every --vary KEY=LO:HI:N '
                    'or KEY=V1,V2,... combined), a sample (--sample N, each --vary '
                    'KEY=LO:HI) or the sets of a CSV file (--sets, header = parameter '
                    'keys).  Writes DIR/study.csv and DIR/study.parquet (a row per set), '
                    'DIR/study.json, DIR/config.yaml (the base machine), a plot of the '
                    'metrics against each varied parameter and, with two varied, '
                    'DIR/tuning_map.png.  Every set is checked before the first runs.  '
                    'See docs/study.md.')
    machine_options(p)
    p.add_argument('--duration', type=float, metavar='S',
                   help='simulated time of every set (s; default: run.duration)')
    p.add_argument('--vary', action='append', metavar='KEY=LO:HI[:N]',
                   help='a varied parameter: LO:HI:N a grid of N values, LO:HI a range to '
                        'sample, V1,V2,... listed values (repeatable)')
    design = p.add_mutually_exclusive_group()
    design.add_argument('--sample', type=int, metavar='N',
                        help=f'N sets drawn over the --vary ranges (at most {MAX_SETS})')
    design.add_argument('--sets', metavar='FILE.csv',
                        help='the parameter sets of a CSV file: a header of parameter keys, '
                             'a set a line')
    p.add_argument('--method', choices=METHODS, default='lhs',
                   help='--sample: lhs, a Latin hypercube (default), or random')
    p.add_argument('--seed', type=int, default=0, help='--sample: random seed (default 0)')
    where = p.add_mutually_exclusive_group()
    where.add_argument('--workers', type=int, metavar='N',
                       help='run on a Dask LocalCluster of N worker processes here')
    where.add_argument('--cluster', metavar='tcp://HOST:PORT',
                       help="run on an existing Dask cluster's scheduler")
    p.add_argument('--out', required=True, metavar='DIR', help='output directory')
    p.add_argument('--force', action='store_true', help=FORCE_HELP)
    p.add_argument('--progress', action=argparse.BooleanOptionalAction, default=None,
                   help='progress bar (default: on on a terminal)')
    p.add_argument('--quiet', action='store_true', help='do not print the summary')
    p.set_defaults(func=cmd_study)


def design_sets(args, base):
    """``(kind, sets, labels)`` of the request; StudyError or ParameterError if bad."""
    from ..analysis import study
    if args.sets:
        if args.vary:
            raise study.StudyError('--sets takes the parameters from the file: no --vary')
        return ('sets', *study.read_sets(base, args.sets))
    if not args.vary:
        raise study.StudyError('nothing to vary: give --vary KEY=LO:HI:N (a grid), '
                               '--sample N with --vary KEY=LO:HI, or --sets FILE.csv')
    varied = [study.parse_vary(base, text) for text in args.vary]
    keys = [v.key for v in varied]
    twice = next((k for i, k in enumerate(keys) if k in keys[:i]), None)
    if twice:
        raise study.StudyError(f'--vary {twice}: given twice')
    if args.sample is not None:
        return args.method, study.sample(varied, args.sample, args.method, args.seed), None
    return 'grid', study.grid(varied), None


def choose_engine(args):
    from ..analysis.study import DaskEngine, LocalEngine
    if args.cluster is not None:
        if not args.cluster.startswith(('tcp://', 'tls://')):
            raise CliError(f'--cluster {args.cluster!r}: expected a scheduler address '
                           'tcp://HOST:PORT')
        return DaskEngine(address=args.cluster)
    if args.workers is not None:
        check_option('--workers', args.workers, '', 1, MAX_WORKERS, integer=True)
        return DaskEngine(workers=args.workers)
    return LocalEngine()


def progress_bar(total: int, enabled: bool):
    """A tqdm bar of sets done, with the aggregate real-time factor; None when disabled."""
    if not enabled:
        return None
    from tqdm import tqdm
    return tqdm(total=total, unit='set', file=sys.stderr, dynamic_ncols=True,
                mininterval=0.5)


def run_study(engine, base, sets, table, bar) -> float:
    """Every set's row into ``table``, in order; the simulated time of all (s)."""
    simulated, start = 0.0, time.perf_counter()
    with contextlib.closing(engine.rows(base, sets)) as rows:
        for values, metrics in zip(sets, rows):
            table.add(values, metrics)
            simulated += metrics['duration_s']
            if bar is not None:
                wall = time.perf_counter() - start
                bar.update(1)
                if wall > 0:
                    bar.set_postfix_str(f'{simulated / wall:.1f}x real time', refresh=False)
    return simulated


def engine_rows(engine, base, sets, table, bar) -> float:
    """:func:`run_study`; a Dask cluster's failure, a local process's end, a RunError (one line)."""
    if engine.name == 'local':
        from ..model.batch import ProcessEnded
        try:
            return run_study(engine, base, sets, table, bar)
        except ProcessEnded as err:
            raise RunError(f'{engine.name}: {err}') from None
    try:
        return run_study(engine, base, sets, table, bar)
    except (KeyboardInterrupt, SystemExit):
        raise
    except Exception as err:  # noqa: BLE001 - the cluster's every failure is one line here
        reason = str(err).strip().splitlines()
        raise RunError(f'{engine.name}: {type(err).__name__}: '
                       f'{reason[0] if reason else "failed"}') from None


def step_engine(engine) -> str | None:
    """The batch step's engine on this machine; None on a Dask cluster (its workers').

    ``compiled``: rows bit for bit with their single runs; ``numpy`` (no usable C
    compiler): rows to ~1e-15.
    """
    if engine.name != 'local':
        return None
    from ..model import kernel
    return kernel.engine()


def write_plots(table, keys, staging: str, title: str) -> list[str]:
    from ..analysis.study_plots import plot_against, plot_tuning_map
    names = []
    for key in keys:
        name = f'vs_{key}.png'
        plot_against(table, key, SUMMARY, os.path.join(staging, name), title)
        names.append(name)
    if len(keys) == 2 and plot_tuning_map(table, tuple(keys), MAP_METRICS,
                                          os.path.join(staging, 'tuning_map.png'), title):
        names.append('tuning_map.png')
    return names


def cmd_study(args) -> int:
    from ..analysis.study import StudyError, StudyTable, check_sets
    from ..output import Output
    base = load_machine(args)
    try:
        kind, sets, labels = design_sets(args, base)
        alone = check_sets(base, sets, labels)
    except StudyError as err:
        raise CliError(str(err)) from None
    engine = choose_engine(args)
    keys = list(sets[0])
    output = Output(args.out, args.force, 'study')
    staging = output.path
    show = args.progress or (args.progress is None and sys.stderr.isatty())
    with output:
        table = StudyTable(keys)
        bar = progress_bar(len(sets), show)
        start = time.perf_counter()
        try:
            simulated = engine_rows(engine, base, sets, table, bar)
        finally:
            if bar is not None:
                bar.close()
        wall = time.perf_counter() - start
        table.write_csv(os.path.join(staging, TABLE[0]))
        table.write_parquet(os.path.join(staging, TABLE[1]))
        summary = {'design': kind, 'sets': len(table), 'varied': keys,
                   'seed': args.seed if kind in ('lhs', 'random') else None,
                   'sets_file': os.path.abspath(args.sets) if args.sets else None,
                   'config': os.path.abspath(args.config) if args.config else None,
                   'set': list(args.set or []), 'engine': engine.name,
                   'step_engine': step_engine(engine),
                   'sets_run_alone': len(alone),
                   'wall_time_s': wall, 'simulated_time_s': simulated,
                   'aggregate_real_time_factor': simulated / wall if wall > 0 else None}
        with open(os.path.join(staging, 'study.json'), 'w', encoding='utf-8') as f:
            json.dump(summary, f, indent=2)
        with open(os.path.join(staging, 'config.yaml'), 'w', encoding='utf-8') as f:
            f.write(base.to_yaml())
        plots = write_plots(table, keys, staging, f'{kind} study, {len(table)} sets')
        output.publish()
    if not args.quiet:
        rtf = summary['aggregate_real_time_factor']
        print(f'{len(table)} sets ({kind}, {engine.name}) in {wall:.3g} s'
              + (f', {rtf:.4g}x real time aggregate' if rtf else ''))
        if alone:
            print(f'{len(alone)} of them one at a time on the pure scheduler: the batch '
                  f'scheduler runs the rigid axis without a cut, not {alone[0]}')
        names = ','.join([*TABLE, 'study.json', 'config.yaml', *plots])
        print(f'written: {os.path.abspath(args.out)}/{{{names}}}')
    return 0
