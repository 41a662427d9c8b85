# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""``axis-sim analyze`` and ``axis-sim sweep``: argparse wiring and the two commands.

``cli.build_parser`` registers them with :func:`add_analyze` and :func:`add_sweep`; each
command returns its exit status and raises :class:`~axis_drive_ros.commands.common.CliError`
for a user error (one line, exit status 2).

Exit status of ``analyze``: 0 analysed; 1 the bag is incomplete (its problem is printed
as one warning line on stderr and what was recovered is analysed); 2 missing or
unreadable input.  ``sweep``: 0 done; 1 a ROS run failed; 2 bad input.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time

import numpy as np

from ..model.params import check_option
from .common import (
    SUMMARY,
    CliError,
    RunError,
    load_machine,
    machine_options,
    print_metrics,
    simulate_in_mode,
    warn,
)

MAX_POINTS = 1000   # frequencies of one sweep (each a run of its own for sine sweeps)
ENERGY_SUMMARY = ('electrical_input_j', 'copper_loss_j', 'motor_viscous_loss_j',
                  'load_work_j', 'kinetic_energy_change_j', 'magnetic_energy_change_j',
                  'shaft_work_j', 'shaft_residual_rel', 'balance_residual_rel')


def add_analyze(subparsers) -> None:
    """Register ``analyze BAG_OR_RUN_DIR [--out DIR] [--json] [--config PATH]``."""
    p = subparsers.add_parser(
        'analyze', help='metrics, energy split and plots from a recorded bag',
        description='Read the bag of a run (or a bag directly) and compute the metrics of '
                    'metrics.json with an energy split; write response.png, torques.png and '
                    'electrical.png.  Exit status 1 if the bag is incomplete (what was '
                    'recovered is analysed), 2 if it cannot be read.')
    p.add_argument('path', metavar='BAG_OR_RUN_DIR', help='run directory (with bag/) or a bag')
    p.add_argument('--out', metavar='DIR',
                   help='where to write the plots (default: the run directory, or the '
                        "bag's parent)")
    p.add_argument('--config', metavar='PATH',
                   help="the run's machine (default: config.yaml of the run directory, "
                        'else the built-in default machine)')
    p.add_argument('--json', action='store_true', help='print the metrics as JSON on stdout')
    p.set_defaults(func=cmd_analyze)


def cmd_analyze(args) -> int:
    from ..analysis.analyze import AnalysisError, analyze
    try:
        result = analyze(args.path, args.out, args.config)
    except AnalysisError as err:
        raise CliError(str(err)) from None
    if result.config is None:
        warn('no config.yaml beside the bag: the default machine is assumed')
    if not result.complete:
        warn(result.problem or 'the bag is incomplete')
    m = result.metrics
    if result.warning:
        warn(result.warning)
    if args.json:
        json.dump(m, sys.stdout, indent=2)
        print()
    else:
        per_axis = m['axes'] if 'axes' in m else {'': m}   # a machine's run: axis by axis
        print_metrics([(f'{axis}.{k}' if axis else k, v) for axis, am in per_axis.items()
                       for k, v in [*((k, am.get(k)) for k in SUMMARY),
                                    *((k, am['energy'][k]) for k in ENERGY_SUMMARY)]])
        names = ','.join(os.path.basename(p) for p in result.plots)
        print(f'written: {result.out}/{{{names}}}')
    return 0 if result.complete else 1


def add_sweep(subparsers) -> None:
    """Register ``sweep [--freqs F ... | --chirp F0 F1] --out DIR ...``."""
    from ..analysis.frequency import DEFAULT_POINTS, DEFAULT_RANGE_HZ
    from ..output import FORCE_HELP
    p = subparsers.add_parser(
        'sweep', help='closed-loop gain and phase against frequency (paper Fig. 7)',
        description='Sine demands at the peak velocity over a range of frequencies (or one '
                    'chirp); gain and phase of slide speed against demand velocity by a '
                    'least-squares fit of the fundamental, with the linear model overlaid. '
                    'Writes DIR/bode.png, DIR/sweep.csv and DIR/sweep.json.')
    machine_options(p)
    how = p.add_mutually_exclusive_group()
    how.add_argument('--freqs', nargs='+', type=float, metavar='F',
                     help=f'sine frequencies (Hz; default {DEFAULT_POINTS} log-spaced from '
                          f'{DEFAULT_RANGE_HZ[0]:g} to {DEFAULT_RANGE_HZ[1]:g})')
    how.add_argument('--chirp', nargs=2, type=float, metavar=('F0', 'F1'),
                     help='one chirp run from F0 to F1 Hz (controller.demand.chirp_duration '
                          'long) instead of sine runs')
    p.add_argument('--points', type=int, default=DEFAULT_POINTS,
                   help=f'frequencies of the default set or of --chirp (default {DEFAULT_POINTS})')
    p.add_argument('--mode', choices=('pure', 'in-process', 'processes'), default='pure',
                   help='how each run is simulated (default pure: the core scheduler; every '
                        'mode gives the same numbers)')
    p.add_argument('--out', required=True, metavar='DIR', help='output directory')
    p.add_argument('--force', action='store_true', help=FORCE_HELP)
    p.add_argument('--quiet', action='store_true', help='do not print the table')
    p.set_defaults(func=cmd_sweep)


def _runner(mode: str, workdir: str):
    """``run(machine, index) -> Trace``: the pure scheduler, or a ROS run and its bag."""
    if mode == 'pure':
        from ..model.scheduler import simulate
        return lambda machine, index: simulate(machine)
    def run(machine, index):
        where = os.path.join(workdir, 'runs', f'{index:02d}')
        os.makedirs(where)
        trace = simulate_in_mode(machine, mode, where)
        bag = os.path.join(where, 'bag')
        if not os.path.isdir(bag):
            return trace                      # no recorder bag yet: the in-memory run
        from ..analysis.analyze import read_bag
        recorded = read_bag(bag)
        if not recorded.complete:
            raise RunError(f'{bag}: {recorded.problem or "incomplete bag"}')
        return recorded.trace
    return run


def _plan(args, machine):
    """Validate the request before anything is written; ``(kind, freqs)``."""
    from ..analysis import frequency
    check_option('--points', args.points, '', 2, MAX_POINTS, integer=True)
    frequency.settle_time(machine)                       # a stable linear loop
    if args.chirp:
        lo, hi = sorted(args.chirp)
        frequency.check_frequencies(machine, [lo, hi])
        if not hi > lo:
            raise ValueError('--chirp F0 F1: the two frequencies must differ')
        return 'chirp', None
    freqs = args.freqs if args.freqs else frequency.default_frequencies(machine,
                                                                        points=args.points)
    return 'sine', frequency.check_frequencies(machine, freqs)


def cmd_sweep(args) -> int:
    from ..analysis import frequency
    from ..analysis.plots_more import plot_bode
    from ..output import Output
    machine = load_machine(args)
    try:
        kind, freqs = _plan(args, machine)
    except ValueError as err:
        raise CliError(str(err)) from None
    output = Output(args.out, args.force, 'sweep')
    staging = output.path
    start = time.perf_counter()
    with output:
        run = _runner(args.mode, staging)
        if kind == 'chirp':
            sweep = frequency.chirp_sweep(machine, *args.chirp, run, points=args.points)
        else:
            sweep = frequency.sine_sweep(machine, freqs, run)
        wall = time.perf_counter() - start
        bw = frequency.bandwidth(sweep.freqs, sweep.gain)
        bw_model = frequency.predicted_bandwidth(machine)
        peak = frequency.resonance(sweep.freqs, sweep.gain)
        model_peak = peak and frequency.predicted_resonance(machine, *_around(sweep.freqs,
                                                                             peak[0]))
        frequency.write_csv(sweep, os.path.join(staging, 'sweep.csv'))
        dense = np.geomspace(sweep.freqs[0] / 2,
                             min(2 * sweep.freqs[-1], 0.499 / machine.run.exchange_period), 300)
        model, model_phase = frequency.predict(machine, dense)
        plot_bode(sweep, os.path.join(staging, 'bode.png'), dense, np.abs(model), model_phase,
                  bw,
                  f'{kind} sweep at {machine["controller.demand"].peak_velocity * 60e3:g} '
                  f'mm/min, {args.mode} mode')
        summary = {'method': kind, 'mode': args.mode,
                   'amplitude_m_per_s': machine['controller.demand'].peak_velocity,
                   'bandwidth_hz': bw, 'predicted_bandwidth_hz': bw_model,
                   'resonance_hz': peak and peak[0], 'resonance_gain_db': peak and peak[1],
                   'predicted_resonance_hz': model_peak and model_peak[0],
                   'predicted_resonance_gain_db': model_peak and model_peak[1],
                   'max_gain_db': float(np.max(sweep.gain_db)), 'points': len(sweep.freqs),
                   'wall_time_s': wall}
        with open(os.path.join(staging, 'sweep.json'), 'w', encoding='utf-8') as f:
            json.dump(summary, f, indent=2)
        output.publish()
    if not args.quiet:
        _print_sweep(sweep, bw, bw_model, peak, model_peak, os.path.abspath(args.out))
    return 0


def _around(freqs, f: float) -> tuple[float, float]:
    """The swept frequencies on either side of ``f`` (the ends: ``f`` itself)."""
    freqs = np.asarray(freqs)
    below, above = freqs[freqs < f], freqs[freqs > f]
    return (below.max() if below.size else f), (above.min() if above.size else f)


def _fmt(x) -> str:
    return 'n/a' if x is None or not math.isfinite(x) else f'{x:.4g}'


def _print_sweep(sweep, bw, bw_model, peak, model_peak, out: str) -> None:
    print(f'{"freq_hz":>9} {"gain_db":>9} {"phase_deg":>10} {"model_db":>9} {"model_deg":>10}')
    model_db = 20 * np.log10(np.abs(sweep.predicted))
    for row in zip(sweep.freqs, sweep.gain_db, sweep.phase_deg, model_db,
                   sweep.predicted_phase_deg):
        print(f'{row[0]:9.4g} {row[1]:9.3f} {row[2]:10.2f} {row[3]:9.3f} {row[4]:10.2f}')
    where = '' if bw is not None else ' (the gain does not cross -3 dB within the sweep)'
    print(f'-3 dB bandwidth: {_fmt(bw)} Hz{where}; linear model {_fmt(bw_model)} Hz')
    if peak is None:
        print(f'resonance peak: none (max gain {np.max(sweep.gain_db):.3f} dB)')
    else:
        print(f'resonance peak: {peak[1]:+.3f} dB at {peak[0]:.4g} Hz; linear model '
              f'{model_peak[1]:+.3f} dB at {model_peak[0]:.4g} Hz')
    print(f'written: {out}/{{bode.png,sweep.csv,sweep.json}}')

