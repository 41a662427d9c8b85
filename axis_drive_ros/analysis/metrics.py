# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Run metrics from a recorded time series (paper Fig. 6 quantities and more).

The load's outputs at step ``k`` describe the drive motion it was sent at ``k - 1``
(one exchange of latency), so slide kinematics here are taken from the drive's motion at
``t_k`` (the system table's ``SLIDE_MOTION``) and the load's (constant) transmission ratio.

:class:`RunMetrics` takes a run one chunk of steps at a time, so a run of any length is
summarised in bounded memory; its sums are added in step order, so the result does not
depend on where the chunks were cut (``axis-sim run`` and ``analyze`` agree bit for bit).
Instants on the demand's time line (start, end of cruise) are taken to the sample grid
as steps: the samples inside ``[start, until]`` are those with ``start <= k dt <= until``.
"""

from __future__ import annotations

import math

import numpy as np

from ..model.modules import LOAD_TERMS
from ..model.system import RIGID_SLIDE_MOTION, SLIDE_MOTION

SETTLING_BAND = 0.02
"""Settled: within +-2 % of the demanded speed."""
NOT_FOLLOWING = 0.1
"""Peak slide speed below this fraction of the demand's: the axis did not follow it."""
PEAKS = {'peak_current_a': 'drive.current', 'peak_torque_nm': 'drive.motor_torque',
         'peak_voltage_v': 'drive.voltage'}
RMS = {'rms_current_a': 'drive.current', 'rms_torque_nm': 'drive.motor_torque',
       **{f'rms_torque_{term}_nm': 'load.torque_' + term for term in LOAD_TERMS}}
SIGNALS = ('load.motor_angle_per_metre', *SLIDE_MOTION, 'controller.demand_position',
           'controller.demand_velocity', *PEAKS.values(), *RMS.values())
"""Every signal :meth:`RunMetrics.add` reads (a run recording only these gives the same
metrics)."""
_GRID = 1e-6   # an instant within a millionth of a step of a sample is on that sample


def slide_motion(trace) -> tuple[np.ndarray, np.ndarray]:
    """Slide position (m) and speed (m/s) at the sample instants ``t_k``.

    From the system table's :data:`~..model.system.SLIDE_MOTION` (beyond a compliant
    transmission's spring), or the motor's motion in a bag recorded before they existed.
    """
    rad_per_m = trace['load.motor_angle_per_metre']
    recorded = all(name.split('.')[1] in trace.outputs.get(name.split('.')[0], {})
                   for name in SLIDE_MOTION)
    angle, speed = SLIDE_MOTION if recorded else RIGID_SLIDE_MOTION
    return trace[angle] / rad_per_m, trace[speed] / rad_per_m


def first_step_at_or_after(time: float, dt: float) -> int:
    """The first step ``k`` with ``k dt >= time``."""
    return math.ceil(time / dt - _GRID)


def last_step_at_or_before(time: float, dt: float) -> int:
    """The last step ``k`` with ``k dt <= time``."""
    return math.floor(time / dt + _GRID)


def motion_end(demand_params) -> float:
    """Time at which the demanded motion ends (s); infinite for a sine."""
    from ..model.demand import DemandGenerator
    return DemandGenerator(demand_params).motion_end_time()


def ordered_sum(total: float, values: np.ndarray) -> float:
    """``total + values[0] + values[1] + ...``, added in that order (chunking-invariant)."""
    if len(values) == 0:
        return total
    return float(np.add.accumulate(np.concatenate(([total], values)))[-1])


class FirstCrossing:
    """The first instant a signal reaches ``level`` (linear interpolation between samples)."""

    def __init__(self, level: float):
        self.level = level
        self.time = math.nan

    def add(self, t: np.ndarray, v: np.ndarray, before: tuple[float, float] | None) -> None:
        """Samples ``(t, v)``; ``before`` is the sample preceding them (None at step 0)."""
        if math.isfinite(self.time) or not len(v):
            return
        i = int(np.argmax(v >= self.level))
        if v[i] < self.level:
            return
        t0, v0 = (t[i - 1], v[i - 1]) if i > 0 else (before or (None, None))
        if t0 is None:
            self.time = float(t[i])
        else:
            self.time = float(t0 + (self.level - v0) * (t[i] - t0) / (v[i] - v0))


class Settling:
    """When ``v`` enters ``target * (1 +- band)`` for good within the steps ``first..last``.

    Settled at the first sample after the last one outside the band, provided that sample
    is still inside the window and the run; undefined (NaN) otherwise, and when the
    window holds no sample.
    """

    def __init__(self, target: float, start: float, until: float, dt: float,
                 band: float = SETTLING_BAND):
        self.target, self.start, self.dt = target, start, dt
        self.tolerance = band * abs(target)
        self.first = first_step_at_or_after(start, dt)
        self.last = last_step_at_or_before(until, dt)
        self.last_outside: int | None = None
        self.seen = -1                     # the last step added

    def add(self, k: np.ndarray, v: np.ndarray) -> None:
        if len(k):
            self.seen = int(k[-1])
        window = (k >= self.first) & (k <= self.last)
        outside = np.flatnonzero(window & (np.abs(v - self.target) > self.tolerance))
        if outside.size:
            self.last_outside = int(k[outside[-1]])

    def time(self) -> float:
        end = min(self.last, self.seen)
        if self.first > end:
            return math.nan
        if self.last_outside is None:
            return 0.0
        entered = self.last_outside + 1
        return entered * self.dt - self.start if entered <= end else math.nan


def _following(chunk, last_step: int) -> int:
    """The number of steps of ``chunk``, which must start right after ``last_step``."""
    if chunk.first_step != last_step + 1:
        raise ValueError(f'chunk starts at step {chunk.first_step}, '
                         f'expected {last_step + 1}')
    return len(chunk)


def _peaks(metrics, chunk):
    """The chunk's peaks into ``metrics`` (its ``_peak``); the slide's motion and error."""
    x, v = slide_motion(chunk)
    error = chunk['controller.demand_position'] - x
    metrics._peak('error', error)
    metrics._peak('speed', v)
    metrics._peak('demand_speed', chunk['controller.demand_velocity'])
    for name, signal in PEAKS.items():
        metrics._peak(name, chunk[signal])
    return x, v, error


STEP_RESPONSE = ('rise_time_s', 'overshoot_pct', 'settling_time_s', 'cruise_following_error_m',
                 'steady_state_error_m', 'steady_state_error_um')
"""The metrics of the demand generator's profile (its rise, its end), not of a program."""


class RunMetrics:
    """Every metric of ``metrics.json``, accumulated one chunk of the run at a time.

    Parameters
    ----------
    demand_params : axis_drive_ros.model.demand.DemandParams
        The run's demand (profile, peak speed, trapezoid instants).
    dt : float
        Exchange period (s).
    program : str, optional
        The part program's file name when the interpolator made the demand: reported as
        ``program`` (``profile``: ``'program'``), without the step-response metrics
        (:data:`STEP_RESPONSE`), which ``demand_params``' profile defines and did not run.
    """

    def __init__(self, demand_params, dt: float, program: str | None = None):
        self.p, self.dt, self.program = demand_params, dt, program
        self.rows = 0
        self.last_step = -1
        self.peaks = dict.fromkeys(('error', 'speed', 'demand_speed', *PEAKS), 0.0)
        self.squares = dict.fromkeys(RMS, 0.0)
        self.max_speed = -math.inf         # signed, for the overshoot
        self.last_error = math.nan
        self.cruise_error = math.nan
        self.before: tuple[float, float] | None = None
        p = demand_params
        self.trapezoid = p.profile == 'trapezoid'
        self.crossings = (FirstCrossing(0.1 * p.peak_velocity),
                          FirstCrossing(0.9 * p.peak_velocity))
        t_decel = p.start_time + p.peak_velocity / p.acceleration + p.cruise_time
        self.settling = Settling(p.peak_velocity, p.start_time, t_decel, dt)
        self.cruise_step = int(round(t_decel / dt))

    def add(self, chunk) -> None:
        """The next rows of the run: a Trace whose ``first_step`` follows the last added."""
        n = _following(chunk, self.last_step)
        if n == 0:
            return
        k, t = chunk.steps, chunk.time
        x, v, error = _peaks(self, chunk)
        for name, signal in RMS.items():
            self.squares[name] = ordered_sum(self.squares[name], chunk[signal] ** 2)
        self.max_speed = max(self.max_speed, float(np.max(v)))
        for crossing in self.crossings:
            crossing.add(t, v, self.before)
        self.settling.add(k, v)
        if k[0] <= self.cruise_step <= k[-1]:
            self.cruise_error = float(abs(error[self.cruise_step - k[0]]))
        self.before = (float(t[-1]), float(v[-1]))
        self.last_error = float(abs(error[-1]))
        self.rows += n
        self.last_step = int(k[-1])

    def _peak(self, name: str, values: np.ndarray) -> None:
        self.peaks[name] = max(self.peaks[name], float(np.max(np.abs(values))))

    def result(self, wall_time: float | None = None) -> dict:
        """The metrics (SI units; ``*_um`` in micrometres); undefined ones are None."""
        if self.rows == 0:
            raise ValueError('no steps to compute metrics from')
        p, duration = self.p, self.last_step * self.dt
        end = motion_end(p)                          # infinite for a sine: never ends
        ended = math.isfinite(end) and self.last_step >= first_step_at_or_after(end, self.dt)
        out = {
            'profile': p.profile,
            'duration_s': duration,
            'steps': self.last_step,
            'exchange_period_s': float(self.dt),
            'max_following_error_m': self.peaks['error'],
            # The final error is steady-state only once the motion has ended.
            'steady_state_error_m': self.last_error if ended else math.nan,
            'peak_speed_m_per_s': self.peaks['speed'],
            'peak_demand_speed_m_per_s': self.peaks['demand_speed'],
        }
        out.update({name: self.peaks[name] for name in PEAKS})
        out.update({name: math.sqrt(s / self.rows) for name, s in self.squares.items()})
        out['max_following_error_um'] = out['max_following_error_m'] * 1e6
        out['steady_state_error_um'] = out['steady_state_error_m'] * 1e6
        out.update(self._trapezoid() if self.trapezoid else
                   dict.fromkeys(('rise_time_s', 'overshoot_pct', 'settling_time_s',
                                  'cruise_following_error_m'), math.nan))
        if self.program is not None:
            out = {key: val for key, val in out.items() if key not in STEP_RESPONSE}
            out.update(profile='program', program=self.program)
        if wall_time is not None:
            out['wall_time_s'] = float(wall_time)
            out['real_time_factor'] = float(duration / wall_time) if wall_time > 0 else math.inf
        return {k: (None if isinstance(val, float) and not math.isfinite(val) else val)
                for k, val in out.items()}

    def _trapezoid(self) -> dict:
        """Rise 10-90 %, overshoot (%), settling (2 %) of the cruise speed; cruise error."""
        peak = self.p.peak_velocity
        low, high = (c.time for c in self.crossings)
        # Never reaching 90 % of the demand leaves overshoot as undefined as the rise.
        overshoot = (max(0.0, (self.max_speed - peak) / peak * 100.0) if math.isfinite(high)
                     else math.nan)
        return {'rise_time_s': high - low, 'overshoot_pct': overshoot,
                'settling_time_s': self.settling.time(),
                'cruise_following_error_m': self.cruise_error}


class BatchMetrics:
    """:class:`RunMetrics` of every row of a batch, accumulated for all rows at once.

    Takes the batch scheduler's chunks (``model.batch.BatchTrace``: every signal an
    array ``(rows, steps)``) and keeps each row's :class:`RunMetrics` state as arrays
    over the rows, each updated with the operations :meth:`RunMetrics.add` makes, in
    its order; :meth:`results` hands every row's state to its own :class:`RunMetrics`,
    whose ``result`` computes the metrics.  The same metrics as a RunMetrics per row,
    bit for bit (tested), for a few numpy calls a chunk instead of a few per row.

    Parameters
    ----------
    runs : sequence of RunMetrics
        One per row, unfed (their demands and the exchange period, one for all).
    """

    def __init__(self, runs):
        self.runs, self.dt = list(runs), runs[0].dt
        count = len(self.runs)
        self.peaks = {name: np.zeros(count) for name in self.runs[0].peaks}
        self.squares = {name: np.zeros(count) for name in RMS}
        self.max_speed = np.full(count, -math.inf)
        self.levels = np.array([[c.level for c in r.crossings] for r in self.runs]).T
        self.crossed = np.full(self.levels.shape, math.nan)
        self.window = np.array([(r.settling.first, r.settling.last) for r in self.runs]).T
        self.target = np.array([r.settling.target for r in self.runs])
        self.tolerance = np.array([r.settling.tolerance for r in self.runs])
        self.last_outside = np.full(count, -1)          # -1: none yet
        self.cruise_step = np.array([r.cruise_step for r in self.runs])
        self.cruise_error = np.full(count, math.nan)
        self.before = None                               # (t, v of every row)
        self.last_error = np.full(count, math.nan)
        self.steps, self.last_step = 0, -1

    def add(self, chunk) -> None:
        """The next steps of every row (``chunk.first_step`` follows the last added)."""
        n = _following(chunk, self.last_step)
        if n == 0:
            return
        k = chunk.first_step + np.arange(n)
        t = k * self.dt
        x, v, error = _peaks(self, chunk)
        for name, signal in RMS.items():
            with_total = np.concatenate((self.squares[name][:, None], chunk[signal] ** 2), 1)
            self.squares[name] = np.add.accumulate(with_total, axis=1)[:, -1]
        self.max_speed = _larger(self.max_speed, np.max(v, axis=1))
        with np.errstate(invalid='ignore', divide='ignore'):
            for j in range(len(self.levels)):
                self._cross(j, t, v)
        self._settle(k, v)
        at = self.cruise_step - k[0]
        inside = np.flatnonzero((at >= 0) & (at < n))
        self.cruise_error[inside] = np.abs(error[inside, at[inside]])
        self.before = (t[-1], v[:, -1].copy())
        self.last_error = np.abs(error[:, -1])
        self.steps += n
        self.last_step = int(k[-1])

    def _peak(self, name: str, values: np.ndarray) -> None:
        self.peaks[name] = _larger(self.peaks[name], np.max(np.abs(values), axis=1))

    def _cross(self, j: int, t: np.ndarray, v: np.ndarray) -> None:
        """:meth:`FirstCrossing.add` of crossing ``j`` on every row still below it."""
        level = self.levels[j]
        reached = v >= level[:, None]
        i = np.argmax(reached, axis=1)
        rows = np.arange(len(v))
        vi = v[rows, i]
        live = ~np.isfinite(self.crossed[j]) & ~(vi < level)
        if self.before is None:
            t0, v0, known = t[i - 1], v[rows, i - 1], i > 0
        else:
            t0 = np.where(i > 0, t[i - 1], self.before[0])
            v0 = np.where(i > 0, v[rows, i - 1], self.before[1])
            known = np.ones(len(v), bool)
        crossed = np.where(known, t0 + (level - v0) * (t[i] - t0) / (vi - v0), t[i])
        self.crossed[j] = np.where(live, crossed, self.crossed[j])

    def _settle(self, k: np.ndarray, v: np.ndarray) -> None:
        """:meth:`Settling.add` on every row."""
        window = (k >= self.window[0][:, None]) & (k <= self.window[1][:, None])
        outside = window & (np.abs(v - self.target[:, None]) > self.tolerance[:, None])
        last = len(k) - 1 - np.argmax(outside[:, ::-1], axis=1)
        self.last_outside = np.where(outside.any(axis=1), k[last], self.last_outside)

    def results(self) -> list[dict]:
        """Every row's metrics, by its own :meth:`RunMetrics.result`."""
        for r, run in enumerate(self.runs):
            run.peaks = {name: float(values[r]) for name, values in self.peaks.items()}
            run.squares = {name: float(values[r]) for name, values in self.squares.items()}
            run.max_speed = float(self.max_speed[r])
            for crossing, crossed in zip(run.crossings, self.crossed[:, r]):
                crossing.time = float(crossed)
            run.settling.seen = self.last_step
            run.settling.last_outside = (int(self.last_outside[r])
                                         if self.last_outside[r] >= 0 else None)
            run.cruise_error = float(self.cruise_error[r])
            run.last_error = float(self.last_error[r])
            run.rows, run.last_step = self.steps, self.last_step
            if self.before is not None:
                run.before = (float(self.before[0]), float(self.before[1][r]))
        return [run.result() for run in self.runs]


def _larger(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``max(a, b)`` of Python, elementwise: ``b`` where it is larger, else ``a``."""
    return np.where(b > a, b, a)


def compute_metrics(trace, demand_params, wall_time: float | None = None) -> dict:
    """Every metric of ``metrics.json`` for a whole Trace (see :class:`RunMetrics`)."""
    metrics = RunMetrics(demand_params, trace.dt)
    metrics.add(trace)
    return metrics.result(wall_time)


def static_friction_and_drive_torque(machine) -> tuple[float, float]:
    """The friction an axis at rest must overcome and the most the drive can give (N*m).

    Friction: the slideway's breakaway force (when it has friction) and the nut's preload
    drag, reflected to the motor shaft (eq. 8-9, ``T / (i eta)`` through the coupling).
    Drive: ``Kt`` times the amplifier's current limit.
    """
    _, _, load = machine.build_modules()
    force = load.slide.breakaway if machine['load.slide'].variable_friction else 0.0
    screw = load.ballscrew.torque_for_force(force) + machine['load.ballscrew'].preload_drag
    drive = machine['drive.motor'].torque_constant * machine['drive.amplifier'].current_limit
    return load.coupling.torque_at_a(screw), drive


def following_warning(metrics: dict, machine=None) -> str | None:
    """A warning (one line) when the axis did not follow its demand, else None.

    It did not when its peak speed stayed below 10 % of the demand's, or (given the
    ``machine``) when its static friction is above the torque the drive can give.
    """
    peak, demand = metrics['peak_speed_m_per_s'], metrics['peak_demand_speed_m_per_s']
    reasons = []
    if demand and peak < NOT_FOLLOWING * demand:
        reasons.append(f'peak slide speed {peak:.3g} m/s is below {NOT_FOLLOWING * 100:g} % of '
                       f'the demanded {demand:.3g} m/s')
    if machine is not None:
        friction, drive = static_friction_and_drive_torque(machine)
        if friction > drive:
            reasons.append(f'static friction at the motor {friction:.3g} N*m is above the '
                           f'{drive:.3g} N*m the drive can give (Kt x current limit)')
    if not reasons:
        return None
    return (f'the axis did not follow the demand: {"; ".join(reasons)}; rise, overshoot and '
            'settling are undefined (null)')
