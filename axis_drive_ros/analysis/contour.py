# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Contouring metrics: how far an actual path is from the programmed one.

Per-axis following error says how late each axis is; a machined part sees the distance of
the tool's path from the programmed path, normal to it (a late axis on a straight line at
45 deg makes a following error but no contour error if the other is as late).  The circular
test metrics follow ISO 230-4 (docs/gcode.md, "Contour and circular test").
"""

from __future__ import annotations

import math

import numpy as np

from ..model.gcode import Segment
from ..model.interpolator import tangent

QUADRANTS_DEG = (0.0, 90.0, 180.0, 270.0)
"""Where an axis reverses on a circle about its centre: X at 0 and 180 deg, Y at 90 and 270."""


def _xy(points) -> np.ndarray:
    points = np.asarray(points, dtype=float)
    return points[:, :2]


def _xyz(points) -> np.ndarray:
    """The points' X, Y and, when they have it, Z (n, 2 or 3)."""
    points = np.asarray(points, dtype=float)
    return points[:, :3]


def segment_distance(points, seg: Segment) -> np.ndarray:
    """Distance (m) of each point (n, 2: XY, or 3+: XYZ) from one segment."""
    p = _xyz(points)
    return np.linalg.norm(p - segment_nearest(p, seg), axis=1)


def segment_nearest(points, seg: Segment) -> np.ndarray:
    """The point of one segment nearest to each point, in the points' axes.

    Points (n, 2) are taken in XY (the segment's XY projection), points (n, 3+) in XYZ:
    a line in 3-D, an arc (in the XY plane: G17, helical arcs are refused by the parser)
    at its Z.
    """
    p = _xyz(points)
    dims = p.shape[1]
    start, end = np.array(seg.start[:dims]), np.array(seg.end[:dims])
    if seg.kind == 'arc':
        xy = _arc_nearest(p[:, :2], seg, start[:2], end[:2])
        return xy if dims == 2 else np.column_stack([xy, np.full(len(p), seg.start[2])])
    chord = end - start
    length2 = float(chord @ chord)
    along = np.zeros(len(p)) if length2 == 0.0 else np.clip((p - start) @ chord / length2,
                                                            0.0, 1.0)
    return start + along[:, None] * chord


def _arc_nearest(p, seg: Segment, start, end) -> np.ndarray:
    """On the circle where the point's angle is within the sweep, else the nearer end."""
    centre = np.array(seg.centre)
    rel = p - centre
    turn = -1.0 if seg.clockwise else 1.0
    angle0 = math.atan2(start[1] - centre[1], start[0] - centre[0])
    travelled = (turn * (np.arctan2(rel[:, 1], rel[:, 0]) - angle0)) % (2.0 * math.pi)
    on_arc = travelled <= abs(seg.sweep)
    norm = np.linalg.norm(rel, axis=1)
    safe = np.where(norm > 0.0, norm, 1.0)
    on_circle = centre + rel * (seg.radius / safe)[:, None]
    on_circle[norm == 0.0] = start          # the centre: every point of the arc is nearest
    nearer_end = np.where((np.linalg.norm(p - start, axis=1)
                           <= np.linalg.norm(p - end, axis=1))[:, None], start, end)
    return np.where(on_arc[:, None], on_circle, nearer_end)


def moves(segments: list[Segment], in_xy: bool = False) -> list[Segment]:
    """The segments that move (dwells leave no path); ``in_xy``: those that move in XY."""
    moved = (lambda s: s.start[:2] != s.end[:2]) if in_xy else (lambda s: s.start != s.end)
    return [s for s in segments if s.kind == 'arc' or (s.kind == 'line' and moved(s))]


def path_distance(points, segments: list[Segment]) -> tuple[np.ndarray, np.ndarray]:
    """Contour error: each point's normal distance (m) to the programmed path.

    Points (n, 3) are XYZ positions (the distance in 3-D), points (n, 2) XY ones (the
    distance to the path's XY projection).

    Returns the distances and the index (into :func:`moves`) of the segment each point is
    nearest to: the distance is taken segment by segment, the smallest kept.
    """
    best, nearest, _ = path_nearest(points, segments)
    return best, nearest


def path_nearest(points, segments: list[Segment]):
    """:func:`path_distance` with the nearest point of the path to each point."""
    path = moves(segments)
    if not path:
        raise ValueError('the program does not move: no path to measure against')
    p = _xyz(points)
    foot = segment_nearest(p, path[0])
    best = np.linalg.norm(p - foot, axis=1)
    nearest = np.zeros(len(best), dtype=np.int64)
    for index, seg in enumerate(path[1:], start=1):   # a running minimum: memory O(points)
        here = segment_nearest(p, seg)
        distance = np.linalg.norm(p - here, axis=1)
        closer = distance < best
        best[closer], nearest[closer], foot[closer] = distance[closer], index, here[closer]
    return best, nearest, foot


def corner_overshoot(points, segments: list[Segment], min_angle_deg: float = 1.0) -> list[dict]:
    """How far the actual path goes outside each corner of the programmed path (m).

    A corner is a junction whose tangent turns by more than ``min_angle_deg``.  Within half
    the shorter of its two segments' lengths of the corner point, the overshoot is the
    largest distance of a point beyond the following segment's tangent line, on the side
    the incoming direction points to (0 if the path stays inside).  Returns one dict per
    corner: ``line`` (of the following segment), ``corner`` (x, y) and ``overshoot``.
    """
    p = _xy(points)
    path = moves(segments, in_xy=True)
    corners = []
    for before, after in zip(path, path[1:]):
        u_in, u_out = tangent(before, 'end')[:2], tangent(after, 'start')[:2]
        turn = math.degrees(math.atan2(abs(u_in[0] * u_out[1] - u_in[1] * u_out[0]),
                                       float(u_in @ u_out)))
        if turn <= min_angle_deg:
            continue
        corner = np.array(after.start[:2])
        left = np.array([-u_out[1], u_out[0]])
        outside = left if u_in @ left > 0 else -left
        reach = 0.5 * min(before.length, after.length)
        near = np.linalg.norm(p - corner, axis=1) <= reach
        beyond = (p[near] - corner) @ outside
        corners.append({'line': after.line, 'corner': tuple(corner),
                        'overshoot': max(float(beyond.max(initial=0.0)), 0.0)})
    return corners


def following_error(demand, actual) -> dict[str, np.ndarray]:
    """Per-axis following error e = demand - actual (n, axes): its largest |e| and RMS."""
    error = np.asarray(demand, dtype=float) - np.asarray(actual, dtype=float)
    return {'max_abs': np.abs(error).max(axis=0), 'rms': np.sqrt((error ** 2).mean(axis=0))}


def least_squares_circle(points) -> tuple[np.ndarray, float]:
    """Centre (x, y) and radius of the least-squares circle (ISO 230-4's LSC centre).

    Starts from the algebraic (Kasa) fit, then Gauss-Newton on the geometric residuals
    |p - c| - r, which is the least-squares circle proper.
    """
    p = _xy(points)
    design = np.column_stack([p, np.ones(len(p))])
    solution = np.linalg.lstsq(design, (p ** 2).sum(axis=1), rcond=None)[0]
    centre = solution[:2] / 2.0
    radius = math.sqrt(solution[2] + centre @ centre)
    for _ in range(10):
        rel = p - centre
        dist = np.linalg.norm(rel, axis=1)
        jac = np.column_stack([-rel / dist[:, None], -np.ones(len(p))])
        step = np.linalg.lstsq(jac, -(dist - radius), rcond=None)[0]
        centre, radius = centre + step[:2], radius + step[2]
        if np.abs(step).max() < 1e-15 * max(radius, 1.0):
            break
    return centre, float(radius)


def circular_deviation(points, centre, radius: float) -> dict[str, float]:
    """ISO 230-4 metrics of a circular path about the nominal ``centre`` and ``radius``.

    ========================  ====  =====================================================
    key                       unit  meaning
    ========================  ====  =====================================================
    circular_deviation        m     G: the radial width of the band of two circles about
                                    the least-squares centre that holds the whole path
    radial_deviation_max      m     F_max: the largest |p - centre| - radius
    radial_deviation_min      m     F_min: the smallest (negative: inside the circle)
    mean_radial_deviation     m     mean of |p - centre| - radius (the radius loss, < 0)
    lsc_x, lsc_y, lsc_radius  m     the least-squares circle
    ========================  ====  =====================================================
    """
    p = _xy(points)
    lsc, lsc_radius = least_squares_circle(p)
    about_lsc = np.linalg.norm(p - lsc, axis=1)
    radial = np.linalg.norm(p - np.asarray(centre, dtype=float), axis=1) - radius
    return {'circular_deviation': float(about_lsc.max() - about_lsc.min()),
            'radial_deviation_max': float(radial.max()),
            'radial_deviation_min': float(radial.min()),
            'mean_radial_deviation': float(radial.mean()),
            'lsc_x': float(lsc[0]), 'lsc_y': float(lsc[1]), 'lsc_radius': lsc_radius}


def reversal_spikes(points, centre, radius: float, window_deg: float = 5.0) -> dict:
    """The radial deviation's spike at each quadrant (where an axis reverses), in m.

    At each of :data:`QUADRANTS_DEG`, the spike is the radial deviation within
    +-``window_deg`` that is farthest from the baseline, minus that baseline; the baseline
    is the median deviation from ``window_deg`` to 3 ``window_deg`` on both sides.
    Signed: > 0 outward (an axis that stuck at its reversal).  NaN where no point is
    within the window.
    """
    p = _xy(points) - np.asarray(centre, dtype=float)
    angle = np.degrees(np.arctan2(p[:, 1], p[:, 0]))
    radial = np.linalg.norm(p, axis=1) - radius
    spikes = {}
    for quadrant in QUADRANTS_DEG:
        off = np.abs((angle - quadrant + 180.0) % 360.0 - 180.0)
        inside, band = off <= window_deg, (off > window_deg) & (off <= 3.0 * window_deg)
        if not inside.any() or not band.any():
            spikes[quadrant] = math.nan
            continue
        baseline = float(np.median(radial[band]))
        excess = radial[inside] - baseline
        spikes[quadrant] = float(excess[np.argmax(np.abs(excess))])
    return spikes


def fit_ellipse(points, centre=None) -> dict[str, float]:
    """Best-fit ellipse of an XY path: semi-axes and orientation (servo mismatch).

    About a given ``centre``: least squares on A x^2 + B x y + C y^2 = 1.  Without one,
    the centre is fitted too (A x^2 + B x y + C y^2 + D x + E y = 1 about the points'
    mean).  The quadratic form's eigenvalues give the semi-axes (1/sqrt), the eigenvector
    of the smaller one the major axis's direction.  Keys: ``major``, ``minor`` (semi-axes,
    m), ``angle_deg`` (the major axis from +X, counter-clockwise, in [0, 180): 45 or
    135 deg for two axes of mismatched gains) and ``centre_x``, ``centre_y`` (m).
    """
    p = _xy(points)
    origin = p.mean(axis=0) if centre is None else np.asarray(centre, dtype=float)
    x, y = (p - origin).T
    columns = [x * x, x * y, y * y] + ([x, y] if centre is None else [])
    fit = np.linalg.lstsq(np.column_stack(columns), np.ones(len(x)), rcond=None)[0]
    form = np.array([[fit[0], fit[1] / 2.0], [fit[1] / 2.0, fit[2]]])
    shift = np.zeros(2)
    if centre is None:
        shift = -0.5 * np.linalg.solve(form, fit[3:])
        form = form / (1.0 + shift @ form @ shift)     # q^T M q = 1 + p0^T M p0 about p0
    values, vectors = np.linalg.eigh(form)
    major = vectors[:, 0]
    middle = origin + shift
    return {'major': float(1.0 / math.sqrt(values[0])),
            'minor': float(1.0 / math.sqrt(values[1])),
            'angle_deg': float(math.degrees(math.atan2(major[1], major[0])) % 180.0),
            'centre_x': float(middle[0]), 'centre_y': float(middle[1])}


def first_order_circle(radius: float, speed: float, kv_x: float,
                       kv_y: float | None = None, clockwise: bool = False,
                       samples: int = 3600) -> dict[str, float]:
    """The steady-state path of two first-order position loops on a circle, predicted.

    Each axis i follows its sinusoid through Kv_i / (s + Kv_i): amplitude
    g_i = 1/sqrt(1 + (w/Kv_i)^2), lag atan(w/Kv_i), w = speed/radius.  So
    x = A cos(theta), y = B sin(theta - d), A, B = g_x R, g_y R, d the lags' difference:
    the unit circle's image under [[A, 0], [-B sin d, B cos d]], an ellipse whose squared
    semi-axes are the eigenvalues of [[A^2, -A B sin d], [-A B sin d, B^2]].  Clockwise,
    the path is that ellipse mirrored in X (y -> -y): the major axis at 180 deg - angle.

    Returns ``radius_loss`` (R minus the mean of |p(theta)| over ``samples`` points evenly
    spaced in theta, i.e. in time: the statistic :func:`circular_deviation`'s
    ``mean_radial_deviation`` measures; with Kv_x = Kv_y exactly
    R (1 - 1/sqrt(1 + (v/(R Kv))^2))), ``major``, ``minor`` (m) and ``angle_deg`` (the
    major axis, in [0, 180); NaN for a circle).
    """
    kv_y = kv_x if kv_y is None else kv_y
    w = speed / radius
    a, b = (radius / math.sqrt(1.0 + (w / kv) ** 2) for kv in (kv_x, kv_y))
    lag = math.atan(w / kv_y) - math.atan(w / kv_x)
    mean = (a * a + b * b) / 2.0
    half = math.hypot((a * a - b * b) / 2.0, a * b * math.sin(lag))
    angle = math.degrees(0.5 * math.atan2(-2.0 * a * b * math.sin(lag), a * a - b * b))
    theta = np.arange(samples) * (2.0 * math.pi / samples)
    mean_radius = float(np.hypot(a * np.cos(theta), b * np.sin(theta - lag)).mean())
    return {'radius_loss': radius - mean_radius,
            'major': math.sqrt(mean + half), 'minor': math.sqrt(mean - half),
            'angle_deg': ((-angle if clockwise else angle) % 180.0 if half > 0.0
                          else math.nan)}
