# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""``axis-sim compare`` and ``axis-sim identify``: a run against a measurement.

``identify`` estimates the parameters a recording implies.

``cli.build_parser`` registers them with :func:`add_compare` and :func:`add_identify`;
the analysis modules are imported inside the commands.  Exit status: 0 done; 1 the output
could not be written; 2 bad or unreadable input (one line naming the file, line and
column).  docs/compare.md describes both.
"""

from __future__ import annotations

import json
import os
import sys

from .common import CliError, warn


def add_compare(subparsers) -> None:
    """Register ``compare SIM MEASURED [--out DIR]``."""
    p = subparsers.add_parser(
        'compare', help='a run against a measurement (bag or CSV): delay, RMS and max error',
        description='Align the measurement on the simulated run by cross-correlation '
                    '(sub-sample), then report the RMS and maximum error of each signal both '
                    'have; write compare.json and compare.png.  MEASURED is a bag or a CSV '
                    'with a header of time_s and any of position_m, speed_m_per_s, '
                    'motor_speed_rad_per_s, current_a (docs/compare.md).')
    p.add_argument('sim', metavar='SIM', help="the simulated run's directory or bag")
    p.add_argument('measured', metavar='MEASURED', help='a bag, run directory or .csv file')
    p.add_argument('--out', metavar='DIR',
                   help="where to write (default: the simulated run's directory)")
    p.add_argument('--json', action='store_true', help='print compare.json on stdout')
    p.set_defaults(func=cmd_compare)


def _write_json(data: dict):
    def write(path: str) -> None:
        with open(path, 'w', encoding='utf-8') as f:
            json.dump(data, f, indent=2)
            f.write('\n')
    return write


def cmd_compare(args) -> int:
    from ..analysis import compare as cmp
    from ..output import write_files
    try:
        sim = cmp.read_bag_series(args.sim)
        measured = cmp.read_series(args.measured)
        result = cmp.compare(sim, measured)
    except cmp.CompareError as err:
        raise CliError(str(err)) from None
    for series in (sim, measured):
        if series.problem:
            warn(f'{series.source}: {series.problem}; what was recovered is compared')
    summary = result.summary(sim.source, measured.source, cmp.resolution(sim))
    out = os.path.abspath(args.out or cmp.default_out(args.sim))
    writers = {'compare.json': _write_json(summary),
               'compare.png': lambda path: cmp.plot_comparison(
                   result, path, f'{sim.source} against {measured.source}')}
    write_files(out, cmp.FILES, 'compare', lambda name, path: writers[name](path))
    if args.json:
        json.dump(summary, sys.stdout, indent=2)
        print()
    else:
        _print_comparison(summary, out)
    return 0


def _print_comparison(summary: dict, out: str) -> None:
    print(f'delay {summary["delay_s"] * 1e3:.4f} ms (measured behind simulated; resolution '
          f'{summary["delay_resolution_s"] * 1e3:.2g} ms), aligned on '
          f'{summary["aligned_on"]}, correlation {summary["correlation"]:.4f}, overlap '
          f'{summary["overlap_s"]:.4g} s')
    print(f'{"signal":<22} {"unit":<6} {"rms_error":>11} {"max_error":>11} {"rms_sim":>11} '
          f'{"rel_rms":>8}')
    for name, e in summary['signals'].items():
        rel = 'n/a' if e['relative_rms_error'] is None else f'{e["relative_rms_error"]:.3%}'
        print(f'{name:<22} {e["unit"]:<6} {e["rms_error"]:11.4g} {e["max_error"]:11.4g} '
              f'{e["rms_sim"]:11.4g} {rel:>8}')
    print(f'written: {out}/{{compare.json,compare.png}}')
