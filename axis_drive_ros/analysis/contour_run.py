# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Contouring metrics of a run of a part program, from its bag: how far the tool went off.

The programmed path is the run's program (``program.nc`` in the run directory, the copy
``axis-sim run --program`` made; else the file ``interpolator.program.file`` of its
config names).  The actual path is the slides' positions, each axis's ``slide_position``,
the demand each controller's ``demand_position``.  Metrics (``metrics.json``'s
``contour``): the normal distance of the actual path to the programmed one (its largest
and RMS value: the contour error), the overshoot at each corner, and each axis's
following error.  ``path.png`` draws the programmed path and the actual one with its
distance to the path magnified (docs/gcode.md, "Contour metrics of a run").
"""

from __future__ import annotations

import math
import os

import matplotlib
import numpy as np

from ..model.gcode import GcodeError, parse
from ..model.interpolator import AXES, RUN_PROGRAM
from .circle_plot import default_magnification
from .contour import corner_overshoot, following_error, moves, path_nearest

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402


class ProgramMissing(ValueError):
    """The run's program cannot be read back (one line)."""


def run_program(run_dir: str, path: str) -> tuple[str, list]:
    """The name and segments of a run's program: its copy in ``run_dir``, else ``path``."""
    copy = os.path.join(run_dir, RUN_PROGRAM)
    source = copy if os.path.isfile(copy) else path
    try:
        with open(source, encoding='utf-8') as f:
            text = f.read()
        return source, parse(text, program=source)
    except (OSError, UnicodeDecodeError, GcodeError) as err:
        raise ProgramMissing(f'{source}: the run\'s program cannot be read back: '
                             f'{getattr(err, "strerror", None) or err}') from None


def axis_columns(letters: str, paths: dict) -> tuple[np.ndarray, np.ndarray]:
    """Demand and actual positions (n, 3), columns X, Y, Z; an axis not in ``letters``: 0.

    ``paths``: program letter -> (demand positions, actual positions) of that axis.
    """
    n = len(next(iter(paths.values()))[0])
    demand, actual = np.zeros((n, 3)), np.zeros((n, 3))
    for letter in letters:
        i = AXES.index(letter)
        demand[:, i], actual[:, i] = paths[letter]
    return demand, actual


def contour_metrics(segments, demand, actual, letters: str) -> dict:
    """``contour`` of metrics.json: contour error, corners and following error (m).

    ``demand``, ``actual``: (n, 3) positions of X, Y, Z at every step; ``letters``: the
    machine's axes.
    """
    distance, _, _ = path_nearest(actual, segments)
    errors = following_error(demand, actual)
    return {'contour_error_max_m': float(distance.max()),
            'contour_error_rms_m': float(math.sqrt(np.mean(distance ** 2))),
            'corners': [{'line': c['line'], 'corner_m': list(c['corner']),
                         'overshoot_m': c['overshoot']}
                        for c in corner_overshoot(actual, segments)],
            'following_error': {letter: {'max_abs_m': float(errors['max_abs'][AXES.index(letter)]),
                                         'rms_m': float(errors['rms'][AXES.index(letter)])}
                                for letter in letters}}


def programmed_xy(segments, points_per_arc: int = 361) -> list[np.ndarray]:
    """Each XY move of the program as a polyline (m)."""
    lines = []
    for seg in moves(segments, in_xy=True):
        if seg.kind == 'line':
            lines.append(np.array([seg.start[:2], seg.end[:2]]))
            continue
        angle0 = math.atan2(seg.start[1] - seg.centre[1], seg.start[0] - seg.centre[0])
        angle = angle0 + np.linspace(0.0, seg.sweep, points_per_arc)
        lines.append(np.column_stack([seg.centre[0] + seg.radius * np.cos(angle),
                                      seg.centre[1] + seg.radius * np.sin(angle)]))
    return lines


def plot_path(segments, actual, path: str, title: str) -> float:
    """``path.png``: the programmed XY path and the actual one, its deviation magnified.

    Each actual point is drawn at its nearest point of the path plus the magnification
    times its offset from it.  Returns the magnification (the 1-2-5 step drawing the
    largest deviation at no more than a quarter of the path's extent).
    """
    distance, _, foot = path_nearest(actual, segments)
    polylines = programmed_xy(segments)
    corners = np.vstack(polylines)
    extent = float(max(np.ptp(corners[:, 0]), np.ptp(corners[:, 1]), 1e-9))
    largest = float(distance.max())   # below a nanometre: rounding, drawn unmagnified
    magnification = default_magnification(largest if largest > 1e-9 else 0.0, extent)
    foot = foot[:, :2]
    drawn = foot + magnification * (np.asarray(actual)[:, :2] - foot)
    fig, ax = plt.subplots(figsize=(7, 6))
    for i, line in enumerate(polylines):
        ax.plot(line[:, 0] * 1e3, line[:, 1] * 1e3, 'k--', lw=0.9,
                label='programmed' if i == 0 else None)
    ax.plot(drawn[:, 0] * 1e3, drawn[:, 1] * 1e3, lw=1.1,
            label=f'actual, deviation x {magnification:g} (largest '
                  f'{distance.max() * 1e6:.3g} um)')
    ax.set_xlabel('X (mm)')
    ax.set_ylabel('Y (mm)')
    ax.set_aspect('equal', adjustable='datalim')
    ax.set_title(title, fontsize=10)
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return magnification
