# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Compare a simulated run with a measurement: align the time axes, then the errors.

The measurement is a bag (another run) or a CSV of a real machine's signals
(:data:`COLUMNS`, docs/compare.md).  Both are reduced to a :class:`Series`: a strictly
increasing time axis and up to four signals in SI units.  The delay of the measurement
against the simulation is the lag of the peak of the cross-correlation of one signal
(:data:`ALIGN_ORDER`), to a sample on the simulation's time step, refined to a fraction
of a sample by a parabola through the normalised correlation at the peak and its two
neighbours.  The measurement is then read at ``t_sim + delay`` (linear interpolation)
over the time both cover, and each signal's RMS and maximum error reported.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass

import numpy as np

COLUMNS = {
    'time_s': ('time', 's'),
    'position_m': ('slide position', 'm'),
    'speed_m_per_s': ('slide speed', 'm/s'),
    'motor_speed_rad_per_s': ('motor speed', 'rad/s'),
    'current_a': ('armature current', 'A'),
}
"""The columns a measured CSV may have: name -> (meaning, unit).  ``time_s`` is required,
with at least one of the others."""
SIGNALS = tuple(c for c in COLUMNS if c != 'time_s')
BAG_SIGNALS = {'position_m': 'load.slide_position', 'speed_m_per_s': 'load.slide_speed',
               'motor_speed_rad_per_s': 'drive.speed', 'current_a': 'drive.current'}
"""Where a bag's trace holds each signal."""
ALIGN_ORDER = ('speed_m_per_s', 'motor_speed_rad_per_s', 'current_a', 'position_m')
"""The signal the time axes are aligned on: the first of these both sides have (a speed
has a sharp correlation peak; a position, a ramp, has a flat one)."""
MIN_ROWS = 3
FILES = ('compare.json', 'compare.png')


class CompareError(ValueError):
    """Input that cannot be compared (one line)."""


@dataclass(frozen=True)
class Series:
    """Time-stamped signals (SI): ``time`` (s, strictly increasing) and ``signals``."""

    time: np.ndarray
    signals: dict[str, np.ndarray]
    source: str
    problem: str | None = None          # an incomplete bag: what was recovered

    @property
    def dt(self) -> float:
        """The median sample interval (s)."""
        return float(np.median(np.diff(self.time)))


# Reading -------------------------------------------------------------------------------

def _number(text: str, where: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise CompareError(f'{where}: {text.strip()!r} is not a number') from None
    if not math.isfinite(value):
        raise CompareError(f'{where}: {text.strip()!r} is not a finite number')
    return value


def _header(row: list[str] | None, path: str) -> list[str]:
    """The column names of the header line; CompareError naming the line and column."""
    if row is None:
        raise CompareError(f'{path} line 1: empty file, expected a header line naming the '
                           f"columns ({', '.join(COLUMNS)})")
    names = [c.strip() for c in row]
    for col, name in enumerate(names, 1):
        if name not in COLUMNS:
            raise CompareError(f'{path} line 1, column {col}: {name!r} is not a known column '
                               f"(one of {', '.join(COLUMNS)}; a header line is required)")
        if names.index(name) != col - 1:
            raise CompareError(f'{path} line 1, column {col}: {name!r} given twice')
    if 'time_s' not in names:
        raise CompareError(f'{path} line 1: no column time_s (the header names '
                           f"{', '.join(names)})")
    if len(names) < 2:
        raise CompareError(f'{path} line 1: only time_s; at least one of '
                           f"{', '.join(SIGNALS)} is needed")
    return names


def read_csv(path: str) -> Series:
    """A measured CSV (:data:`COLUMNS`) as a :class:`Series`.

    Raises
    ------
    CompareError
        Anything else, naming the line and column: a missing header, an unknown or
        repeated column, a row of the wrong length, a value that is not a finite number,
        a time that does not increase, fewer than :data:`MIN_ROWS` rows.
    """
    try:
        with open(path, encoding='utf-8', newline='') as f:
            rows = list(csv.reader(f))
    except UnicodeDecodeError as err:
        raise CompareError(f'{path}: not UTF-8 text (byte {err.start})') from None
    except OSError as err:
        raise CompareError(f'{path}: cannot read: {err.strerror}') from None
    except csv.Error as err:
        raise CompareError(f'{path}: not a CSV file: {err}') from None
    names = _header(rows[0] if rows else None, path)
    values = []
    for line, row in enumerate(rows[1:], 2):
        if not any(c.strip() for c in row):
            continue                                  # a blank line (e.g. at the end)
        if len(row) != len(names):
            raise CompareError(f'{path} line {line}: {len(row)} values, the header names '
                               f'{len(names)} columns')
        values.append([_number(c, f'{path} line {line}, column {name}')
                       for c, name in zip(row, names)])
        t = values[-1][names.index('time_s')]
        if len(values) > 1 and not t > values[-2][names.index('time_s')]:
            raise CompareError(f'{path} line {line}, column time_s: {t!r} is not after the '
                               f'time of the line before ({values[-2][names.index("time_s")]!r})'
                               '; times must increase')
    if len(values) < MIN_ROWS:
        raise CompareError(f'{path} line {len(rows) + 1}: {len(values)} data rows, at least '
                           f'{MIN_ROWS} are needed')
    table = np.array(values)
    return Series(table[:, names.index('time_s')],
                  {n: table[:, c] for c, n in enumerate(names) if n != 'time_s'}, path)


def read_bag_series(path: str, axis: str | None = None) -> Series:
    """A bag's (or run directory's) signals as a :class:`Series`; CompareError if unreadable.

    ``axis``: the axis of a machine's bag (:func:`~.analyze.bag_axis`; needed there).
    """
    from ..model.axes import axis_trace
    from .analyze import AnalysisError, bag_axis, read_bag
    try:
        axis = bag_axis(path, axis)
        run = read_bag(path)
    except AnalysisError as err:
        raise CompareError(str(err)) from None
    trace = axis_trace(run.trace, axis) if axis else run.trace
    signals = {}
    for name, where in BAG_SIGNALS.items():
        module, output = where.split('.')
        signals[name] = np.asarray(trace.outputs[module][output], dtype=float)
    return Series(trace.steps * trace.dt, signals, path, None if run.complete else (
        run.problem or 'the bag is incomplete'))


def read_series(path: str, axis: str | None = None) -> Series:
    """A ``.csv`` file as :func:`read_csv`, anything else as a bag (:func:`read_bag_series`).

    ``axis``: the axis of a machine's bag; a CSV is one axis's measurement, whatever it is.
    """
    if path.lower().endswith('.csv'):
        return read_csv(path)
    return read_bag_series(path, axis)


# Alignment -----------------------------------------------------------------------------

def _resampled(series: Series, name: str, dt: float) -> tuple[float, np.ndarray]:
    """``(t0, y)``: the signal on a grid of step ``dt`` from its first time, mean removed."""
    n = int(math.floor((series.time[-1] - series.time[0]) / dt + 1e-9)) + 1
    grid = series.time[0] + dt * np.arange(n)
    y = np.interp(grid, series.time, series.signals[name])
    return float(series.time[0]), y - y.mean()


def _sums(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cumulative sums of ``v`` and ``v**2`` with a leading 0 (window sums by difference)."""
    zero = np.zeros(1)
    return np.concatenate((zero, np.cumsum(v))), np.concatenate((zero, np.cumsum(v * v)))


def correlation_coefficients(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(lags, r)``: the correlation coefficient of ``x[n]`` and ``y[n + L]`` for each lag L.

    Each coefficient is taken over the overlap at its lag (the sums of products by FFT,
    the overlap's sums by cumulative sums), so a short overlap is not penalised as an
    unnormalised correlation penalises it, which would pull the peak towards the lag of
    the largest overlap.  Only lags where the overlap is at least half the shorter
    signal are considered (elsewhere r is -inf).
    """
    nx, ny = len(x), len(y)
    size = 1 << (nx + ny - 2).bit_length()
    c = np.fft.irfft(np.fft.rfft(y, size) * np.conj(np.fft.rfft(x, size)), size)
    lags = np.arange(-(nx - 1), ny)
    products = c[lags % size]
    lo, hi = np.maximum(0, -lags), np.minimum(nx, ny - lags)
    n = hi - lo
    (sx, sxx), (sy, syy) = _sums(x), _sums(y)
    ax, axx = sx[hi] - sx[lo], sxx[hi] - sxx[lo]
    ay, ayy = sy[hi + lags] - sy[lo + lags], syy[hi + lags] - syy[lo + lags]
    with np.errstate(invalid='ignore', divide='ignore'):
        r = (products - ax * ay / n) / np.sqrt((axx - ax * ax / n) * (ayy - ay * ay / n))
    r[(n < max(MIN_ROWS, min(nx, ny) // 2)) | ~np.isfinite(r)] = -np.inf
    return lags, r


def estimate_delay(sim: Series, measured: Series, name: str) -> tuple[float, float]:
    """``(delay, peak)``: the measurement's delay (s) behind the simulation on ``name``.

    ``measured(t + delay)`` matches ``sim(t)``.  The integer lag is the peak of the
    correlation coefficient (:func:`correlation_coefficients`) on the simulation's time
    step; a parabola through the coefficients at that lag and its neighbours places it
    within the step.  ``peak`` is the coefficient at the integer lag (1: the same shape).
    """
    dt = sim.dt
    t_sim, x = _resampled(sim, name, dt)
    t_meas, y = _resampled(measured, name, dt)
    if not (np.ptp(x) > 0 and np.ptp(y) > 0):
        raise CompareError(f'{name}: constant on one side, nothing to align the time axes on')
    lags, r = correlation_coefficients(x, y)
    best = int(np.argmax(r))
    if not np.isfinite(r[best]):
        raise CompareError(f'{name}: the records overlap too little to align them')
    shift = 0.0
    if 0 < best < len(r) - 1 and np.all(np.isfinite(r[best - 1:best + 2])):
        before, peak, after = r[best - 1:best + 2]
        curvature = before - 2.0 * peak + after
        if curvature < 0:
            shift = float(np.clip(0.5 * (before - after) / curvature, -0.5, 0.5))
    return t_meas - t_sim + (lags[best] + shift) * dt, float(r[best])


def align_signal(sim: Series, measured: Series) -> str:
    """The signal of :data:`ALIGN_ORDER` both have; CompareError if they share none."""
    for name in ALIGN_ORDER:
        if name in sim.signals and name in measured.signals:
            return name
    raise CompareError(f'{measured.source}: no signal in common with {sim.source} '
                       f"(columns {', '.join(SIGNALS)})")


# Errors --------------------------------------------------------------------------------

@dataclass(frozen=True)
class Comparison:
    """The result of :func:`compare`: the delay, the errors and the aligned signals."""

    delay_s: float
    aligned_on: str
    correlation: float
    time: np.ndarray                      # the simulation's times both cover
    sim: dict[str, np.ndarray]
    measured: dict[str, np.ndarray]       # read at time + delay_s
    errors: dict[str, dict]

    def summary(self, sim_source: str, measured_source: str, resolution: float) -> dict:
        """What ``compare.json`` holds."""
        return {'sim': sim_source, 'measured': measured_source, 'delay_s': self.delay_s,
                'delay_resolution_s': resolution, 'aligned_on': self.aligned_on,
                'correlation': self.correlation, 'overlap_s': float(self.time[-1]
                                                                     - self.time[0]),
                'samples': len(self.time), 'signals': self.errors}


def signal_errors(sim: np.ndarray, measured: np.ndarray) -> dict:
    """RMS and maximum of ``measured - sim``, with the simulation's RMS for scale."""
    e = measured - sim
    rms_sim = float(np.sqrt(np.mean(sim * sim)))
    rms = float(np.sqrt(np.mean(e * e)))
    return {'rms_error': rms, 'max_error': float(np.max(np.abs(e))), 'rms_sim': rms_sim,
            'relative_rms_error': rms / rms_sim if rms_sim > 0 else None}


def compare(sim: Series, measured: Series) -> Comparison:
    """Align ``measured`` on ``sim`` and compute every shared signal's errors."""
    name = align_signal(sim, measured)
    delay, peak = estimate_delay(sim, measured, name)
    inside = ((sim.time + delay >= measured.time[0] - 1e-12)
              & (sim.time + delay <= measured.time[-1] + 1e-12))
    if np.count_nonzero(inside) < MIN_ROWS:
        raise CompareError(f'{measured.source}: after the delay of {delay:.6g} s it overlaps '
                           f'{sim.source} in fewer than {MIN_ROWS} samples')
    t = sim.time[inside]
    shared = [n for n in SIGNALS if n in sim.signals and n in measured.signals]
    at = {n: np.interp(t + delay, measured.time, measured.signals[n]) for n in shared}
    own = {n: sim.signals[n][inside] for n in shared}
    errors = {n: {'unit': COLUMNS[n][1], **signal_errors(own[n], at[n])} for n in shared}
    return Comparison(delay, name, peak, t, own, at, errors)


def resolution(sim: Series) -> float:
    """The stated delay resolution: a hundredth of the simulation's step.

    The parabola's bias on the bags of test/analysis/test_compare.py is below 0.002 of a
    step for delays anywhere within a step; noise adds its own scatter (docs/compare.md).
    """
    return 0.01 * sim.dt


# The command's work --------------------------------------------------------------------

def plot_comparison(result: Comparison, path: str, title: str) -> None:
    """``compare.png``: each shared signal, simulated and measured (aligned), and the error."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    names = list(result.errors)
    fig, ax = plt.subplots(len(names), 2, figsize=(11, 2.6 * len(names) + 0.6),
                           sharex=True, squeeze=False, gridspec_kw={'width_ratios': (3, 2)})
    for row, name in zip(ax, names):
        meaning, unit = COLUMNS[name]
        row[0].plot(result.time, result.sim[name], label='simulated')
        row[0].plot(result.time, result.measured[name], lw=0.8, label='measured (aligned)')
        row[0].set_ylabel(f'{meaning} ({unit})')
        row[0].legend(loc='best', fontsize=7)
        row[1].plot(result.time, result.measured[name] - result.sim[name], lw=0.8, color='C3')
        row[1].set_ylabel(f'error ({unit})')
    ax[0][0].set_title(title)
    ax[0][1].set_title(f'measured - simulated, delay {result.delay_s * 1e3:.4g} ms')
    save_figure(fig, ax, path, 'simulated time (s)')


def save_figure(fig, ax, path: str, xlabel: str) -> None:
    """Grid every axis of the 2-D array ``ax``, label the bottom row, write, close."""
    import matplotlib.pyplot as plt
    for a in ax.flat:
        a.grid(True, alpha=0.3)
    for a in ax[-1]:
        a.set_xlabel(xlabel)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def default_out(sim_path: str) -> str:
    """Where ``compare`` writes without ``--out``: the simulated run's directory."""
    from .analyze import locate
    return locate(sim_path).out if os.path.exists(sim_path) else os.path.dirname(
        os.path.abspath(sim_path))
