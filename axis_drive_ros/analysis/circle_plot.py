# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""``circle.png``: the circular test's radial deviation on a polar plot, magnified.

As a ballbar's report: the nominal circle, and each direction's path drawn at
radius + magnification x (its radial deviation), so micrometres show on a circle of
tens of millimetres; the rings are labelled with the deviation they stand for.
"""

from __future__ import annotations

import math

import matplotlib
import numpy as np

from .contour import circular_deviation

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

SHOWN_SHARE = 0.25
"""The largest deviation is drawn at this share of the radius (the default magnification)."""


def polar_trace(points, centre, radius: float, magnification: float):
    """Angle (rad) and drawn radius (m) of each point: radius + magnification x deviation."""
    rel = np.asarray(points, dtype=float)[:, :2] - np.asarray(centre, dtype=float)
    deviation = np.hypot(rel[:, 0], rel[:, 1]) - radius
    return np.arctan2(rel[:, 1], rel[:, 0]), radius + magnification * deviation


def default_magnification(largest_deviation: float, radius: float) -> float:
    """A round magnification: 1, 2 or 5 x a power of ten.

    The largest such step that draws ``largest_deviation`` at no more than
    :data:`SHOWN_SHARE` of ``radius`` (1 if there is no deviation).
    """
    if largest_deviation <= 0.0:
        return 1.0
    exact = SHOWN_SHARE * radius / largest_deviation
    decade = 10.0 ** math.floor(math.log10(exact))
    return max(step * decade for step in (1.0, 2.0, 5.0) if step * decade <= exact)


def plot_circle(paths: dict, centre, radius: float, path: str,
                magnification: float | None = None) -> float:
    """Write the polar plot of each path in ``paths`` ({label: XY points}) to ``path``.

    Returns the magnification used (default: :func:`default_magnification` of the largest
    deviation of any path).  Each label's legend entry gives its G, F_max and F_min in um.
    """
    metrics = {label: circular_deviation(points, centre, radius)
               for label, points in paths.items()}
    if magnification is None:
        largest = max((max(abs(m['radial_deviation_max']), abs(m['radial_deviation_min']))
                       for m in metrics.values()), default=0.0)
        magnification = default_magnification(largest, radius)
    fig = plt.figure(figsize=(7, 7.4))
    ax = fig.add_subplot(projection='polar')
    ring = np.linspace(0.0, 2.0 * math.pi, 721)
    ax.plot(ring, np.full_like(ring, radius * 1e3), 'k--', lw=0.8, label='nominal circle')
    for label, points in paths.items():
        theta, shown = polar_trace(points, centre, radius, magnification)
        m = metrics[label]
        ax.plot(theta, shown * 1e3, lw=1.1,
                label=f"{label}: G {m['circular_deviation'] * 1e6:.2f} um, F_max "
                      f"{m['radial_deviation_max'] * 1e6:+.2f}, F_min "
                      f"{m['radial_deviation_min'] * 1e6:+.2f} um")
    ax.set_rlim(0.0, radius * 1e3 * (1.0 + 2.0 * SHOWN_SHARE))
    step = SHOWN_SHARE * radius / magnification / 2.0      # a ring every half quarter
    rings = step * np.arange(-2, 3)
    ax.set_rticks((radius + magnification * rings) * 1e3)
    ax.set_yticklabels([f'{d * 1e6:+.3g} um' for d in rings], fontsize=7)
    ax.set_title(f'circular test (ISO 230-4), R = {radius * 1e3:g} mm; radial deviation '
                 f'x {magnification:g}', fontsize=10)
    ax.legend(loc='lower center', bbox_to_anchor=(0.5, -0.14), fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return magnification
