# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Interpolator: a program's segments as per-axis demands on the exchange grid.

The path speed follows a jerk-limited (S-curve) profile in each segment, from the speed at
its start junction to the speed at its end junction, with zero path acceleration at every
junction; the junction speeds come from a look-ahead over the whole program (a backward and
a forward pass), so every segment can brake for what follows.  The rules that keep every
axis within its velocity, acceleration and jerk limits, also on the sampled demand's finite
differences, are in docs/gcode.md ("Feed profile").
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .demand import RAPID_MM_PER_MIN
from .gcode import GcodeError, Segment, parse
from .params import ParameterError, Params, check_option, param

AXES = ('x', 'y', 'z')
CORNER_SHARE = 0.1
"""Share of each axis's acceleration and jerk kept for the steps at junctions (a corner's
step in velocity, a change of curvature's step in acceleration); the path's own profile
uses the rest, 1 - CORNER_SHARE."""
MIN_SEGMENT_PERIODS = 3
"""A segment lasts at least this many exchange periods, so that the finite differences of
the sampled demand never see two junctions' steps at once."""
BISECTIONS = 80


@dataclass(frozen=True)
class AxisLimits(Params):
    """What one axis may be asked for: speed, acceleration and jerk of its demand."""

    velocity: float = param(RAPID_MM_PER_MIN / 60e3, 'm/s', 0.0, 10.0, lo_open=True,
                            desc='largest demanded axis speed',
                            source='paper: fast traverse 5000 mm/min = 0.0833 m/s')
    acceleration: float = param(2.0, 'm/s^2', 0.0, 1e3, lo_open=True,
                                desc='largest demanded axis acceleration',
                                source='typical feed-axis acceleration 1-5 m/s^2')
    jerk: float = param(200.0, 'm/s^3', 0.0, 1e6, lo_open=True,
                        desc='largest demanded axis jerk',
                        source='typical machine-tool jerk limits 50-1000 m/s^3')


RUN_PROGRAM = 'program.nc'
"""A run's copy of its program in its output directory (``axis-sim run --program``): what
ran, for ``analyze`` (the config records the path it was read from)."""
MAX_PROGRAM_CHARS = 64 << 20
"""Longest program read (64 M characters): a device that never ends is refused."""


def read_program(path: str) -> str:
    """The text of the G-code program at ``path``; ParameterError ``file``, one line."""
    try:
        with open(path, encoding='utf-8') as f:
            text = f.read(MAX_PROGRAM_CHARS + 1)
    except OSError as err:
        raise ParameterError('file', path, f'cannot read: {err.strerror}') from None
    except UnicodeDecodeError as err:
        raise ParameterError('file', path, f'not a text file (byte {err.start}: not UTF-8); '
                                           'expected a G-code program') from None
    if len(text) > MAX_PROGRAM_CHARS:
        raise ParameterError('file', path, f'more than {MAX_PROGRAM_CHARS} characters: too '
                                           'large')
    return text


def program_segments(path: str) -> list[Segment]:
    """The segments of the program at ``path``; ParameterError ``file`` naming its line."""
    try:
        return parse(read_program(path))
    except GcodeError as err:
        raise ParameterError('file', path, str(err)) from None


@dataclass(frozen=True)
class ProgramParams(Params):
    """The part program the ``interpolator`` node plays (none: the controller's own demand)."""

    file: str = param('', desc='G-code program (docs/gcode.md) whose demand the axes follow, '
                               'from rest at 0; empty: no interpolator in the run, the '
                               "controller's demand generator drives the axis")
    rapid: float = param(RAPID_MM_PER_MIN / 60e3, 'm/s', 0.0, 10.0, lo_open=True,
                         desc='path speed of G0 moves, before the axes\' limits',
                         source='paper: fast traverse 5000 mm/min = 0.0833 m/s')
    axis: str = param('x', choices=AXES, desc="the program's axis this axis follows")
    machine_axes: str = param('x', desc="the machine's axes, each once (x, y, z: 'xy', "
                                        "'xyz'): the path keeps within their limits, a "
                                        'program moving another is refused')

    def validate(self):
        letters = self.machine_axes
        if not letters or any(a not in AXES for a in letters) or len(set(letters)) < len(
                letters) or self.axis not in letters:
            raise ParameterError('machine_axes', letters, "must list x, y, z each at most "
                                 f"once, with this axis's {self.axis!r}")
        if self.file:
            program_segments(self.file)


@dataclass(frozen=True)
class Profile:
    """A segment's path speed: phases of constant path jerk, from rest state (0, v0, 0).

    ``durations`` (s) and ``jerks`` (m/s^3) of the phases; ``starts`` the (s, v, a) at
    each phase's start, integrated exactly; ``length`` the path length (m).
    """

    durations: np.ndarray
    jerks: np.ndarray
    starts: np.ndarray
    length: float

    @property
    def duration(self) -> float:
        return float(self.durations.sum())

    def evaluate(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Path position, speed and acceleration at times ``tau`` from the segment start."""
        edges = np.concatenate([[0.0], np.cumsum(self.durations)])
        phase = np.clip(np.searchsorted(edges, tau, side='right') - 1, 0, len(self.jerks) - 1)
        h = tau - edges[phase]
        s0, v0, a0 = self.starts[phase].T
        j = self.jerks[phase]
        s = s0 + v0 * h + a0 * h ** 2 / 2.0 + j * h ** 3 / 6.0
        return (np.clip(s, 0.0, self.length), v0 + a0 * h + j * h ** 2 / 2.0, a0 + j * h)


def scaled_limits(lim: AxisLimits) -> tuple[float, float, float]:
    """(velocity, acceleration, jerk) of one axis left for the path's own profile."""
    keep = 1.0 - CORNER_SHARE
    return lim.velocity, keep * lim.acceleration, keep * lim.jerk


def arc_speed_limit(x: AxisLimits, y: AxisLimits, radius: float) -> float:
    """Largest path speed (m/s) on an XY arc of ``radius`` within X's and Y's limits.

    min(v_lim, sqrt(a_lim r / 2), (j_lim r^2 / 3)^(1/3)) of the smaller of the two axes'
    :func:`scaled_limits` (:meth:`Interpolator._arc_limits`); a short arc may be capped
    lower still (:data:`MIN_SEGMENT_PERIODS`).
    """
    v_lim, a_lim, j_lim = (min(a, b) for a, b in zip(scaled_limits(x), scaled_limits(y)))
    return min(v_lim, math.sqrt(a_lim * radius / 2.0), (j_lim * radius * radius / 3.0) ** (1 / 3))


def ramp_time(dv: float, accel: float, jerk: float) -> float:
    """Time of a jerk-limited speed change by ``dv`` from and to zero acceleration (s).

    dv >= a^2/j: jerk a/j, constant ``accel``, jerk a/j: dv/a + a/j; else two jerk
    phases of sqrt(dv/j) each.
    """
    dv = abs(dv)
    if dv >= accel * accel / jerk:
        return dv / accel + accel / jerk
    return 2.0 * math.sqrt(dv / jerk)


def ramp_distance(v0: float, v1: float, accel: float, jerk: float) -> float:
    """Path length of the speed change v0 -> v1 (m).

    Mean speed x time: the speed is point-symmetric about the change's middle.
    """
    return 0.5 * (v0 + v1) * ramp_time(v1 - v0, accel, jerk)


def ramp_phases(v0: float, v1: float, accel: float, jerk: float) -> list[tuple[float, float]]:
    """(duration, jerk) phases of the speed change v0 -> v1."""
    dv = v1 - v0
    sign = 1.0 if dv > 0 else -1.0
    dv = abs(dv)
    if dv == 0.0:
        return []
    if dv >= accel * accel / jerk:
        ramp = accel / jerk
        return [(ramp, sign * jerk), (dv / accel - ramp, 0.0), (ramp, -sign * jerk)]
    ramp = math.sqrt(dv / jerk)
    return [(ramp, sign * jerk), (ramp, -sign * jerk)]


def reachable(v0: float, cap: float, length: float, accel: float, jerk: float) -> float:
    """The highest speed up to ``cap`` that a change from ``v0`` reaches within ``length``."""
    if cap <= v0 or ramp_distance(v0, cap, accel, jerk) <= length:
        return cap
    lo, hi = v0, cap
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ramp_distance(v0, mid, accel, jerk) <= length else (lo, mid)
    return lo


def segment_profile(length: float, v0: float, v1: float, v_max: float, accel: float,
                    jerk: float) -> Profile:
    """Speed v0 -> peak -> v1 over ``length``.

    Cruise at ``v_max`` if there is room, else rise to the highest peak that fits
    (bisection) and fall from it at once.
    """
    def both(peak):
        return (ramp_distance(v0, peak, accel, jerk)
                + ramp_distance(peak, v1, accel, jerk))
    peak = v_max
    if both(v_max) > length:
        lo, hi = max(v0, v1), v_max
        for _ in range(BISECTIONS):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if both(mid) <= length else (lo, mid)
        peak = lo
    cruise = max(length - both(peak), 0.0) / peak if peak > 0 else 0.0
    phases = ramp_phases(v0, peak, accel, jerk) + [(cruise, 0.0)]
    phases += ramp_phases(peak, v1, accel, jerk)
    return _integrate(phases, v0, length)


def _integrate(phases, v0: float, length: float) -> Profile:
    durations = np.array([d for d, _ in phases])
    jerks = np.array([j for _, j in phases])
    starts = np.zeros((len(phases), 3))
    s, v, a = 0.0, v0, 0.0
    for i, (h, j) in enumerate(phases):
        starts[i] = s, v, a
        s, v, a = (s + v * h + a * h * h / 2.0 + j * h ** 3 / 6.0,
                   v + a * h + j * h * h / 2.0, a + j * h)
    return Profile(durations, jerks, starts, length)


@dataclass(frozen=True)
class Demand:
    """Per-axis demand sampled at t = k dt (k = ``steps``), columns x, y, z.

    ============  =======  =====================================
    field         unit     meaning
    ============  =======  =====================================
    steps         -        exchange step numbers k, from 0
    position      m        (n, 3) demanded axis positions
    velocity      m/s      (n, 3) demanded axis speeds
    acceleration  m/s^2    (n, 3) demanded axis accelerations
    ============  =======  =====================================
    """

    steps: np.ndarray
    dt: float
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray

    @property
    def time(self) -> np.ndarray:
        """Sample times k dt (s), from the integer step numbers."""
        return self.steps * self.dt


class Interpolator:
    """A program's feed profile and its per-axis demand.

    Parameters
    ----------
    segments : list of Segment
        The program (:func:`axis_drive_ros.model.gcode.parse`).
    limits : mapping of axis name ('x', 'y', 'z') to AxisLimits
        The machine's axes; a program moving an axis not in it is refused (GcodeError).
    dt : float
        Exchange period (s): the demand is sampled at t = k dt.
    rapid : float
        Path speed of G0 moves (m/s), before the axes' limits.

    Raises
    ------
    ParameterError
        ``dt`` outside (0, 1] s or ``rapid`` outside (0, 10] m/s, in one line.
    GcodeError
        A segment moves an axis that ``limits`` does not have.
    """

    def __init__(self, segments: list[Segment], limits: Mapping[str, AxisLimits], dt: float,
                 rapid: float = RAPID_MM_PER_MIN / 60e3):
        self.segments = list(segments)
        self.limits = dict(limits)
        self.dt = check_option('dt', dt, 's', 0.0, 1.0, lo_open=True)
        self.rapid = check_option('rapid', rapid, 'm/s', 0.0, 10.0, lo_open=True)
        self._check_axes()
        caps = [self._segment_limits(seg) for seg in self.segments]
        speeds = self._junction_speeds(caps)
        self.profiles = [None if seg.kind == 'dwell' else
                         segment_profile(seg.length, speeds[i], speeds[i + 1], *caps[i])
                         for i, seg in enumerate(self.segments)]
        self.junction_speeds = speeds
        durations = [seg.dwell if prof is None else prof.duration
                     for seg, prof in zip(self.segments, self.profiles)]
        self.starts = np.concatenate([[0.0], np.cumsum(durations)])

    @property
    def duration(self) -> float:
        """Time from the program's start to its end (s)."""
        return float(self.starts[-1])

    def _check_axes(self) -> None:
        for seg in self.segments:
            for i, axis in enumerate(AXES):
                if seg.start[i] != seg.end[i] and axis not in self.limits:
                    raise GcodeError(seg.line, f'moves {axis.upper()}: the machine has no '
                                     f'{axis.upper()} axis (axes: '
                                     f"{', '.join(sorted(self.limits)) or 'none'})")

    def _scaled(self, axis: str) -> tuple[float, float, float]:
        return scaled_limits(self.limits[axis])

    def _segment_limits(self, seg: Segment) -> tuple[float, float, float]:
        """(largest path speed, path acceleration, path jerk) of one segment."""
        if seg.kind == 'dwell':
            return 0.0, 1.0, 1.0
        feed = self.rapid if seg.rapid else seg.feed
        feed = min(feed, seg.length / (MIN_SEGMENT_PERIODS * self.dt))
        if seg.kind == 'line':
            return self._line_limits(seg, feed)
        return self._arc_limits(seg, feed)

    def _line_limits(self, seg: Segment, feed: float):
        direction = (np.subtract(seg.end, seg.start)) / seg.length
        v, a, j = feed, math.inf, math.inf
        for axis, share in zip(AXES, np.abs(direction)):
            if share > 0.0:
                v_lim, a_lim, j_lim = self._scaled(axis)
                v, a, j = min(v, v_lim / share), min(a, a_lim / share), min(j, j_lim / share)
        return v, a, j

    def _arc_limits(self, seg: Segment, feed: float):
        """An arc's limits, from the smaller of X's and Y's.

        On a circle of radius r at speed v, path acceleration a_t, jerk j_t, an axis sees
        at most a_t + v^2/r and j_t + v^3/r^2 + 3 v a_t / r (the tangent's and the
        normal's parts); each part is given its share of the limit.
        """
        _, a_lim, j_lim = (min(x, y) for x, y in zip(self._scaled('x'), self._scaled('y')))
        r = seg.radius
        v = min(feed, arc_speed_limit(self.limits['x'], self.limits['y'], r))
        return v, min(a_lim / 2.0, j_lim * r / (9.0 * v)), j_lim / 3.0

    def _junction_speeds(self, caps) -> list[float]:
        """Speed at each junction: the corner rule, then the look-ahead passes."""
        n = len(self.segments)
        speeds = [0.0] * (n + 1)
        for i in range(1, n):
            before, after = self.segments[i - 1], self.segments[i]
            if 'dwell' in (before.kind, after.kind):
                continue
            speeds[i] = min(caps[i - 1][0], caps[i][0], self._corner_speed(before, after))
        for i in range(n - 1, -1, -1):      # backward: brake in time for what follows
            speeds[i] = min(speeds[i], self._reach(caps[i], speeds[i + 1], i))
        for i in range(n):                  # forward: only what can be reached
            speeds[i + 1] = min(speeds[i + 1], self._reach(caps[i], speeds[i], i))
        return speeds

    def _reach(self, cap, v_from: float, i: int) -> float:
        if self.segments[i].kind == 'dwell':
            return 0.0
        v_max, accel, jerk = cap
        return reachable(v_from, v_max, self.segments[i].length, accel, jerk)

    def _corner_speed(self, before: Segment, after: Segment) -> float:
        """Largest speed through a junction (docs/gcode.md, "Corner rule").

        Passing at speed v steps axis i's velocity by v |du_i| (du: the tangent's change)
        and its acceleration by v^2 |dc_i| (dc: the curvature vector's change).  Sampled at
        dt, the first step is a jerk of up to v |du_i| / dt^2 and an acceleration of
        v |du_i| / dt, the second a jerk of up to v^2 |dc_i| / dt; together they may use
        CORNER_SHARE of the axis's jerk and acceleration.
        """
        du = tangent(after, 'start') - tangent(before, 'end')
        dc = curvature(after, 'start') - curvature(before, 'end')
        speed = math.inf
        for axis, step_u, step_c in zip(AXES, np.abs(du), np.abs(dc)):
            if axis not in self.limits or (step_u < 1e-12 and step_c == 0.0):
                continue
            lim = self.limits[axis]
            a_reserve, j_reserve = CORNER_SHARE * lim.acceleration, CORNER_SHARE * lim.jerk
            b, a = step_u / self.dt ** 2, step_c / self.dt
            speed = min(speed, 2.0 * j_reserve / (b + math.sqrt(b * b + 4.0 * a * j_reserve)))
            if step_u > 0.0:
                speed = min(speed, a_reserve * self.dt / step_u)
        return speed

    def sample(self, steps: np.ndarray | None = None) -> Demand:
        """The demand at steps ``steps`` (default: 0 to the first step at or after the end).

        From the end on every axis holds the program's last point, exactly, before step
        0 its first.  Any steps, in any order: each sample is computed on its own (one
        step at a time gives the same bits as all at once).
        """
        if steps is None:
            steps = np.arange(math.ceil(self.duration / self.dt) + 1)
        steps = np.asarray(steps, dtype=np.int64)
        t = steps * self.dt
        position = np.tile(self._final_point(), (len(t), 1))
        if self.segments:
            position[t < 0] = self.segments[0].start
        velocity, acceleration = np.zeros_like(position), np.zeros_like(position)
        which = np.searchsorted(self.starts, t, side='right') - 1
        for i, here in _groups(which, len(self.segments)):
            seg = self.segments[i]
            tau = t[here] - self.starts[i]
            if self.profiles[i] is None:
                position[here] = seg.start
                continue
            s, v, a = self.profiles[i].evaluate(tau)
            position[here], velocity[here], acceleration[here] = path_point(seg, s, v, a)
        return Demand(steps, self.dt, position, velocity, acceleration)

    def _final_point(self) -> np.ndarray:
        return np.array(self.segments[-1].end if self.segments else (0.0, 0.0, 0.0))


def _groups(which: np.ndarray, count: int):
    """(i, indices of ``which`` equal to i) for each i in [0, count) that occurs."""
    order = np.argsort(which, kind='stable')
    ordered = which[order]
    present = np.unique(ordered[(ordered >= 0) & (ordered < count)])
    lo = np.searchsorted(ordered, present, side='left')
    hi = np.searchsorted(ordered, present, side='right')
    return [(int(i), order[a:b]) for i, a, b in zip(present, lo, hi)]


def path_point(seg: Segment, s, v, a):
    """Axis positions, velocities and accelerations (n, 3) along ``seg``.

    At path position ``s`` (m), path speed ``v`` and path acceleration ``a``.
    """
    s, v, a = (np.asarray(x, dtype=float)[:, None] for x in (s, v, a))
    if seg.kind == 'line':
        direction = np.subtract(seg.end, seg.start) / seg.length
        return np.asarray(seg.start) + s * direction, v * direction, a * direction
    r, (cx, cy) = seg.radius, seg.centre
    turn = -1.0 if seg.clockwise else 1.0
    theta = _start_angle(seg) + turn * s[:, 0] / r
    radial = np.stack([np.cos(theta), np.sin(theta), np.zeros_like(theta)], axis=1)
    tang = turn * np.stack([-np.sin(theta), np.cos(theta), np.zeros_like(theta)], axis=1)
    position = np.array([cx, cy, seg.start[2]]) + r * radial
    return position, v * tang, a * tang - v * v / r * radial


def _start_angle(seg: Segment) -> float:
    return math.atan2(seg.start[1] - seg.centre[1], seg.start[0] - seg.centre[0])


def tangent(seg: Segment, where: str) -> np.ndarray:
    """Unit tangent (x, y, z) of ``seg`` at its 'start' or 'end'."""
    if seg.kind == 'line':
        return np.subtract(seg.end, seg.start) / seg.length
    point = seg.start if where == 'start' else seg.end
    rx, ry = point[0] - seg.centre[0], point[1] - seg.centre[1]
    turn = -1.0 if seg.clockwise else 1.0
    return turn * np.array([-ry, rx, 0.0]) / seg.radius


def curvature(seg: Segment, where: str) -> np.ndarray:
    """Curvature vector (1/m, towards the centre) of ``seg`` at its 'start' or 'end'."""
    if seg.kind == 'line':
        return np.zeros(3)
    point = seg.start if where == 'start' else seg.end
    r = seg.radius
    return np.array([seg.centre[0] - point[0], seg.centre[1] - point[1], 0.0]) / (r * r)


def check_program(machine) -> None:
    """The program of ``machine``'s interpolator moves only the axes the machine has.

    ParameterError naming ``interpolator.program.file`` and the program's line.
    """
    if 'interpolator' not in machine.optional_modules():
        return
    try:
        machine.build('interpolator')
    except GcodeError as err:
        path = machine['interpolator.program'].file
        raise ParameterError('interpolator.program.file', path, str(err)) from None
