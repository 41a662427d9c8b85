# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""``axis-sim circle``: the ISO 230-4 circular test on a machine's X and Y axes.

Each direction is a run of the test's program (:func:`~..model.gcode.circle_test_program`)
on the machine (``--machine``, else the built-in X/Y machine: two default axes), its
interpolator driving X and Y.  The output directory holds ``circle.png`` (the radial
deviation of both directions on a polar plot, magnified, with the nominal circle),
``metrics.json`` (per direction: G, F_max, F_min, the radius loss, the reversal spikes, the
fitted ellipse and the first-order prediction) and each direction's program
(``circle_ccw.nc``, ``circle_cw.nc``).  Written as ``run``'s ``--out`` (``output.Output``).
"""

from __future__ import annotations

import json
import os

from ..model.params import check_option
from ..output import FORCE_HELP, Output
from .common import CliError

AXES_XY = ('x_axis', 'y_axis')
"""The axes the test moves, by their machine names (docs/axes.md)."""
DIRECTIONS = {'ccw': False, 'cw': True}
"""Direction -> clockwise (G2)."""
SETTLE_S = 0.1
"""A direction's run lasts this long past its program's end."""


def add_circle(subparsers) -> None:
    """Register ``circle``."""
    p = subparsers.add_parser(
        'circle', help='the ISO 230-4 circular test on X and Y: circle.png and metrics.json',
        description='Run the circular test (ISO 230-4) on the X and Y axes of a machine: a '
                    'lead-in arc, the measured circle of radius R about (0, 0) at feed F, '
                    'a lead-out arc; both directions unless --cw or --ccw.  Writes '
                    'circle.png (the radial deviation, magnified, on a polar plot) and '
                    'metrics.json (G, F_max, F_min, radius loss, reversal spikes, the '
                    'mismatch ellipse and its first-order prediction) to --out.')
    p.add_argument('--set', action='append', metavar='[AXIS.]SECTION.KEY=VALUE',
                   help='override a parameter of every axis, or of one '
                        '(y_axis.load.slide.mass=200; repeatable)')
    p.add_argument('--machine', metavar='FILE',
                   help='machine file with x_axis and y_axis (docs/axes.md; default: two '
                        'default axes)')
    p.add_argument('--radius', type=float, required=True, metavar='M',
                   help='radius of the circle (m), (0, 1]')
    p.add_argument('--feed', type=float, required=True, metavar='M_PER_S',
                   help="path speed around it (m/s), (0, 1] and within the axes' limits "
                        '(interpolator.x_limits, y_limits)')
    way = p.add_mutually_exclusive_group()
    way.add_argument('--cw', action='store_true', help='clockwise only (G2)')
    way.add_argument('--ccw', action='store_true', help='counter-clockwise only (G3)')
    p.add_argument('--overrun', type=float, default=90.0, metavar='DEG',
                   help='lead-in and lead-out arcs (deg), (0, 180]; default 90')
    p.add_argument('--mode', choices=('pure', 'in-process', 'processes'), default='pure',
                   help="how each direction is run (default pure; the ROS modes, as run's, "
                        'give the same numbers and keep each direction\'s bag in DIR/ccw, '
                        'DIR/cw)')
    p.add_argument('--out', required=True, metavar='DIR', help='output directory')
    p.add_argument('--force', action='store_true', help=FORCE_HELP)
    p.add_argument('--quiet', action='store_true', help='do not print the metrics')
    p.set_defaults(func=cmd_circle)


def circle_machine(args):
    """The machine the test runs on: ``--machine`` or two default axes, ``--set`` applied."""
    from ..model.axes import Axes
    from ..model.machine import ConfigError
    axes = Axes.load(args.machine) if args.machine else Axes.from_nested(
        {}, {axis: {} for axis in AXES_XY})
    missing = [a for a in AXES_XY if a not in axes.names]
    if missing:
        raise CliError(f'--machine {args.machine}: no {missing[0]} (the test moves '
                       f'{" and ".join(AXES_XY)}; its axes: {", ".join(axes.names)})')
    try:
        return axes.with_overrides(list(args.set or [])) if args.set else axes
    except ConfigError as err:
        raise CliError(str(err)) from None


def directions(args) -> list[str]:
    return ['cw'] if args.cw else ['ccw'] if args.ccw else list(DIRECTIONS)


def run_direction(axes, program: str, line: int, radius: float, feed: float,
                  clockwise: bool, mode: str = 'pure', workdir: str = '') -> dict:
    """One direction's run in ``mode`` (in ``workdir``): its metrics and measured points."""
    from ..analysis.circle_test import (
        circle_metrics,
        measured_points,
        measured_window,
    )
    from ..model.axes import axis_trace
    from ..model.tuning import position_gain
    from .axes import simulate_axes_in_mode
    from .gcode import program_axes
    axes = program_axes(axes, program)
    plan = axes[AXES_XY[0]].build('interpolator').plan
    axes = axes.with_overrides([f'run.duration={plan.duration + SETTLE_S!r}'])
    if mode != 'pure':
        os.makedirs(workdir)
    trace = simulate_axes_in_mode(axes, mode, workdir, None, None)
    x, y = (axis_trace(trace, a)['load.slide_position'] for a in AXES_XY)
    points = measured_points(trace.time, x, y, measured_window(plan, line))
    kv = [position_gain(axes[a]) for a in AXES_XY]
    return {'points': points,
            'metrics': circle_metrics(points, (0.0, 0.0), radius, feed, *kv, clockwise)}


def check_feed(axes, radius: float, feed: float) -> None:
    """CliError if the interpolator would run the circle slower than ``feed``.

    The path speed on an arc is capped by X's and Y's velocity, acceleration and jerk
    limits (:func:`~..model.interpolator.arc_speed_limit`); the prediction and the metrics
    take ``feed`` as the speed, so a feed above the cap is refused.
    """
    from ..model.interpolator import arc_speed_limit
    machine = axes[AXES_XY[0]]
    limit = arc_speed_limit(machine['interpolator.x_limits'], machine['interpolator.y_limits'],
                            radius)
    if feed > limit:
        raise CliError(f'--feed {feed:g}: must be at most {limit:.6g} m/s, the largest path '
                       f'speed the axes\' limits (interpolator.x_limits, y_limits) allow on '
                       f'a circle of radius {radius:g} m')


def cmd_circle(args) -> int:
    from ..analysis.circle_plot import plot_circle
    from ..model.gcode import circle_test_program
    radius = check_option('--radius', args.radius, 'm', 0.0, 1.0, lo_open=True)
    feed = check_option('--feed', args.feed, 'm/s', 0.0, 1.0, lo_open=True)
    overrun = check_option('--overrun', args.overrun, 'deg', 0.0, 180.0, lo_open=True)
    axes = circle_machine(args)
    check_feed(axes, radius, feed)
    with Output(args.out, args.force, 'circle') as output:
        results = {}
        for way in directions(args):
            text, line = circle_test_program(radius, feed, DIRECTIONS[way],
                                             overrun_deg=overrun)
            program = os.path.join(output.path, f'circle_{way}.nc')
            with open(program, 'w', encoding='utf-8') as f:
                f.write(text)
            results[way] = run_direction(axes, program, line, radius, feed, DIRECTIONS[way],
                                         args.mode, os.path.join(output.path, way))
        magnification = plot_circle({way: r['points'] for way, r in results.items()},
                                    (0.0, 0.0), radius, os.path.join(output.path, 'circle.png'))
        metrics = {'radius_m': radius, 'feed_m_per_s': feed, 'overrun_deg': overrun,
                   'magnification': magnification,
                   'directions': {way: r['metrics'] for way, r in results.items()}}
        with open(os.path.join(output.path, 'metrics.json'), 'w', encoding='utf-8') as f:
            json.dump(metrics, f, indent=2)
        output.publish()
    if not args.quiet:
        print_circle(metrics)
        print(f'written: {os.path.abspath(args.out)}/{{circle.png,metrics.json,circle_*.nc}}')
    return 0


def print_circle(metrics: dict) -> None:
    """Each direction's G, F_max, F_min, radius loss and ellipse against the prediction."""
    for way, m in metrics['directions'].items():
        e, p = m['ellipse'], m['predicted']
        print(f"{way}: G {m['circular_deviation'] * 1e6:.3f} um, F_max "
              f"{m['radial_deviation_max'] * 1e6:+.3f} um, F_min "
              f"{m['radial_deviation_min'] * 1e6:+.3f} um, radius loss "
              f"{m['radius_loss'] * 1e6:.3f} um (first order {p['radius_loss'] * 1e6:.3f}); "
              f"ellipse {(e['major'] - e['minor']) * 1e6:.3f} um at {e['angle_deg']:.1f} deg "
              f"(first order {(p['major'] - p['minor']) * 1e6:.3f} um at "
              f"{p['angle_deg']:.1f} deg)")
