# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Closed-loop frequency response: sine fits, a sine sweep and a chirp estimate.

Paper Fig. 7: the slide is driven by a sine demand at the maximum velocity amplitude and
the gain of slide speed against demand velocity is read against frequency.

* **Sine sweep.** Each frequency is a run of its own (``sine`` profile).  The fit skips
  the start until the slowest closed-loop mode of the linear model has decayed
  (:data:`SETTLE_TIME_CONSTANTS` time constants, and at least one cycle), then fits the
  fundamental ``y = a sin(w t) + b cos(w t) + c`` by least squares over a whole number
  of cycles, to the slide speed and to the demand velocity alike.  Gain and phase are
  the ratio of the two complex amplitudes, not a peak reading, so an offset, noise and
  the harmonics of friction, quantisation or a limit do not bias them.
* **Chirp.** One run with the ``chirp`` profile; the response at each frequency is the
  ratio of the cross spectrum to the auto spectrum of one record, ``Y(w) / U(w)``
  (discrete-time Fourier transforms at exactly the frequencies asked for, no FFT bins,
  no window).  The input ``U`` is the increment of the demanded position over each
  sample, which is what the sampled loop is driven by, and the record runs until the
  response has decayed, so both transforms are of finite, fully captured signals: for
  a linear axis the estimate is exact at every frequency the chirp sweeps.  Outside
  ``[f0, f1]`` the chirp carries little energy and no estimate is made.

Phase is measured modulo 360 deg; each measured phase is put on the branch nearest the
linear model's (continuous in frequency), as a sine test cannot tell branches apart.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass

import numpy as np

from .metrics import slide_motion

# .linear (python-control, scipy) is imported where it is used: registering the
# ``sweep`` subcommand imports this module for its defaults, on every axis-sim call.

SETTLE_TIME_CONSTANTS = 12.0
"""Transient skipped before a fit, in time constants of the slowest closed-loop mode
(``exp(-12)`` = 6e-6 of its initial size)."""
MIN_FIT_CYCLES = 2
MIN_FIT_TIME = 0.2        # s: at least this much record in every fit
BANDWIDTH_DB = -3.0
DEFAULT_RANGE_HZ = (0.5, 100.0)
DEFAULT_POINTS = 12


@dataclass(frozen=True)
class SineFit:
    """Least-squares fit ``y = amplitude sin(w t + phase) + offset`` at a known frequency."""

    amplitude: float
    phase: float          # rad
    offset: float
    residual_rms: float

    @property
    def phasor(self) -> complex:
        """Complex amplitude ``amplitude exp(j phase)`` (sine reference)."""
        return self.amplitude * complex(math.cos(self.phase), math.sin(self.phase))


def fit_sine(t, y, freq: float) -> SineFit:
    """Fit the fundamental at ``freq`` (Hz) and an offset to samples ``y(t)``.

    Parameters
    ----------
    t, y : array_like
        Sample instants (s) and values, same length, at least three samples.
    freq : float
        The known frequency (Hz).

    Returns
    -------
    SineFit
        ``y ~ a sin(w t) + b cos(w t) + c`` with ``amplitude = hypot(a, b)`` and
        ``phase = atan2(b, a)``.
    """
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    wt = 2.0 * np.pi * freq * t
    basis = np.column_stack([np.sin(wt), np.cos(wt), np.ones_like(wt)])
    (a, b, c), *_ = np.linalg.lstsq(basis, y, rcond=None)
    rms = float(np.sqrt(np.mean((basis @ [a, b, c] - y) ** 2)))
    return SineFit(float(math.hypot(a, b)), float(math.atan2(b, a)), float(c), rms)


def settle_time(machine) -> float:
    """Time (s) for the slowest mode of the linear closed loop to decay to ``exp(-12)``.

    Raises
    ------
    ValueError
        If the linear model of ``machine`` is not asymptotically stable.
    """
    from . import linear
    loop = linear.closed_loop(machine)
    z = np.asarray(loop.poles(), dtype=complex)
    z = z[np.abs(z) > 1e-12]                      # pure delays decay in one sample
    if z.size == 0:
        return 0.0
    if np.max(np.abs(z)) >= 1.0:
        raise ValueError('the linear closed loop of this machine is not stable')
    rate = float(np.min(-np.log(np.abs(z)))) / machine.run.exchange_period
    return SETTLE_TIME_CONSTANTS / rate


def check_frequencies(machine, freqs) -> np.ndarray:
    """``freqs`` as a sorted array; each must be in ``(0, 1 / (2 dt))``."""
    f = np.unique(np.asarray(freqs, dtype=float))
    nyquist = 0.5 / machine.run.exchange_period
    bad = f[~((f > 0) & (f < nyquist))]
    if bad.size or not f.size:
        shown = f'{bad[0]:g} Hz' if bad.size else 'none given'
        raise ValueError(f'frequency {shown}: out of range (0, {nyquist:g}) Hz '
                         f'(the Nyquist frequency of the {machine.run.exchange_period:g} s step)')
    return f


def default_frequencies(machine, lo=DEFAULT_RANGE_HZ[0], hi=DEFAULT_RANGE_HZ[1],
                        points=DEFAULT_POINTS) -> np.ndarray:
    """Log-spaced frequencies (Hz), the upper end kept below 0.4 of the sample rate."""
    hi = min(hi, 0.4 / machine.run.exchange_period)
    return np.geomspace(lo, hi, points)


@dataclass(frozen=True)
class SinePlan:
    """One sine run: its machine and the fit window ``[t0, t0 + cycles / freq)``."""

    freq: float
    machine: object
    t0: float
    cycles: int


def plan_sine(machine, freq: float, settle: float) -> SinePlan:
    """The run at ``freq`` (Hz): sine profile at the configured peak velocity."""
    d = machine['controller.demand']
    period = 1.0 / freq
    skip = max(settle, period)
    t0 = d.start_time + math.ceil(skip / period - 1e-9) * period     # on a cycle boundary
    cycles = max(MIN_FIT_CYCLES, math.ceil(MIN_FIT_TIME * freq - 1e-9))
    duration = t0 + cycles * period + 2.0 * machine.run.exchange_period
    run = machine.with_overrides(['controller.demand.profile=sine',
                                  f'controller.demand.frequency={freq!r}',
                                  f'run.duration={duration!r}'])
    return SinePlan(freq, run, t0, cycles)


def sine_response(trace, freq: float, t0: float, cycles: int) -> complex:
    """Complex gain of slide speed over demand velocity at ``freq`` from one sine run.

    Both signals are fitted over the samples ``t0 <= t_k < t0 + cycles / freq``.
    """
    t = trace.time
    n = int(round(cycles / (freq * trace.dt)))
    k0 = int(math.ceil(t0 / trace.dt - 1e-9))
    if k0 + n > len(t):
        raise ValueError(f'{freq:g} Hz: the run ends before the fit window '
                         f'({len(t) - 1} steps, need {k0 + n - 1})')
    sl = slice(k0, k0 + n)
    _, v = slide_motion(trace)
    out = fit_sine(t[sl], v[sl], freq).phasor
    dem = fit_sine(t[sl], trace['controller.demand_velocity'][sl], freq).phasor
    return out / dem


def plan_chirp(machine, f0: float, f1: float, settle: float):
    """The chirp run from ``f0`` to ``f1`` (Hz), long enough for the response to decay."""
    d = machine['controller.demand']
    duration = d.start_time + d.chirp_duration + settle
    return machine.with_overrides(['controller.demand.profile=chirp',
                                   f'controller.demand.chirp_start_frequency={f0!r}',
                                   f'controller.demand.chirp_end_frequency={f1!r}',
                                   f'run.duration={duration!r}'])


def chirp_response(trace, freqs) -> np.ndarray:
    """Complex gain at ``freqs`` (Hz) from one chirp record (module docstring).

    ``G(w) = V(w) / dX(w) * (1 - exp(-j w dt)) / (j w)``, with ``V`` and ``dX`` the
    discrete-time Fourier transforms of the slide speed and of the demand position's
    sample increments: the same ``G`` as a sine run measures (see
    :func:`axis_drive_ros.analysis.linear.frequency_response`).
    """
    dt = trace.dt
    _, v = slide_motion(trace)
    x = trace['controller.demand_position']
    dx = np.diff(x, prepend=0.0)
    w = 2.0 * np.pi * np.atleast_1d(np.asarray(freqs, dtype=float))
    kernel = np.exp(-1j * np.outer(w, trace.time))
    return (kernel @ v) / (kernel @ dx) * (1.0 - np.exp(-1j * w * dt)) / (1j * w)


@dataclass(frozen=True)
class Sweep:
    """Measured and predicted closed-loop response at ``freqs`` (Hz)."""

    freqs: np.ndarray
    response: np.ndarray              # complex, measured
    predicted: np.ndarray             # complex, linear model
    predicted_phase_deg: np.ndarray   # its phase, unwrapped on a dense grid from ~0 Hz

    @property
    def gain(self) -> np.ndarray:
        return np.abs(self.response)

    @property
    def gain_db(self) -> np.ndarray:
        return 20.0 * np.log10(self.gain)

    @property
    def phase_deg(self) -> np.ndarray:
        """Measured phase on the branch nearest the prediction (module docstring)."""
        ref = self.predicted_phase_deg
        raw = np.degrees(np.angle(self.response))
        return raw + 360.0 * np.round((ref - raw) / 360.0)


def predict(machine, freqs) -> tuple[np.ndarray, np.ndarray]:
    """Linear-model complex gain at ``freqs`` (Hz) and its phase (deg).

    The phase is unwrapped on a dense grid from 1e-3 Hz, so it is continuous in
    frequency however sparse ``freqs`` are.
    """
    freqs = np.atleast_1d(np.asarray(freqs, dtype=float))
    grid = np.union1d(np.geomspace(min(1e-3, freqs.min()), freqs.max(), 400), freqs)
    from . import linear
    gain, phase = linear.frequency_response(machine, grid)
    pick = np.searchsorted(grid, freqs)
    return gain[pick] * np.exp(1j * np.radians(phase[pick])), phase[pick]


def _sweep(machine, freqs, response) -> Sweep:
    return Sweep(freqs, np.asarray(response, dtype=complex), *predict(machine, freqs))


def sine_sweep(machine, freqs, run) -> Sweep:
    """Closed-loop response from one sine run per frequency (paper Fig. 7).

    Parameters
    ----------
    machine : axis_drive_ros.model.machine.Machine
        The axis; the sine amplitude is its ``controller.demand.peak_velocity``.
    freqs : array_like
        Frequencies (Hz), below the Nyquist frequency.
    run : callable
        ``run(machine, index) -> Trace`` simulates one run (pure scheduler, or a ROS run
        read back from its bag).

    Returns
    -------
    Sweep
        Measured and linear-model response at the sorted, distinct ``freqs``.
    """
    freqs = check_frequencies(machine, freqs)
    settle = settle_time(machine)
    resp = []
    for i, f in enumerate(freqs):
        plan = plan_sine(machine, float(f), settle)
        resp.append(sine_response(run(plan.machine, i), plan.freq, plan.t0, plan.cycles))
    return _sweep(machine, freqs, resp)


def chirp_sweep(machine, f0: float, f1: float, run, points=DEFAULT_POINTS) -> Sweep:
    """Closed-loop response from one chirp run (module docstring).

    Parameters
    ----------
    machine : axis_drive_ros.model.machine.Machine
        The axis; amplitude ``peak_velocity``, sweep time ``chirp_duration``.
    f0, f1 : float
        Start and end frequency of the chirp (Hz).
    run : callable
        ``run(machine, index) -> Trace``, as for :func:`sine_sweep`.
    points : int
        Number of log-spaced frequencies from ``min(f0, f1)`` to ``max(f0, f1)``.

    Returns
    -------
    Sweep
        Measured and linear-model response at those frequencies.
    """
    lo, hi = sorted((f0, f1))
    check_frequencies(machine, [lo, hi])
    if not hi > lo:
        raise ValueError(f'chirp {f0:g} -> {f1:g} Hz: the two frequencies must differ')
    freqs = np.geomspace(lo, hi, points)
    trace = run(plan_chirp(machine, f0, f1, settle_time(machine)), 0)
    return _sweep(machine, freqs, chirp_response(trace, freqs))


def bandwidth(freqs, gain, level_db=BANDWIDTH_DB) -> float | None:
    """First frequency (Hz) where the gain falls through ``level_db``.

    Interpolated by a cubic spline of the gain in dB against log frequency (error 3e-4 of
    the bandwidth on the default 12 points, where straight lines give 2e-2), its root
    taken in the first interval whose ends straddle the level.  None when the gain is
    below the level at the first frequency or never falls below it.
    """
    from scipy.interpolate import CubicSpline
    from scipy.optimize import brentq
    x = np.log10(np.asarray(freqs, dtype=float))
    db = 20.0 * np.log10(np.asarray(gain, dtype=float))
    below = np.flatnonzero(db < level_db)
    if below.size == 0 or below[0] == 0:
        return None
    i = below[0]
    if db[i - 1] == level_db:
        return float(10.0 ** x[i - 1])
    spline = CubicSpline(x, db)
    return float(10.0 ** brentq(lambda u: spline(u) - level_db, x[i - 1], x[i], xtol=1e-12))


def predicted_bandwidth(machine, lo=1e-3, level_db=BANDWIDTH_DB) -> float | None:
    """Linear-model ``level_db`` bandwidth (Hz), to 1e-9 relative, None below Nyquist."""
    from scipy.optimize import brentq

    from . import linear
    target = 10.0 ** (level_db / 20.0)
    hi = 0.499 / machine.run.exchange_period
    grid = np.geomspace(lo, hi, 400)
    gain, _ = linear.frequency_response(machine, grid)
    below = np.flatnonzero(gain < target)
    if below.size == 0 or below[0] == 0:
        return None
    a, b = grid[below[0] - 1], grid[below[0]]
    return float(brentq(lambda f: linear.frequency_response(machine, [f])[0][0] - target,
                        a, b, rtol=1e-12))


PEAK_PROMINENCE_DB = 1.0
"""An interior maximum of the gain counts as a resonance only this far above the lowest
gain below its frequency: a mode the loop attenuates, not ripple of a roll-off."""


def resonance(freqs, gain) -> tuple[float, float] | None:
    """``(frequency, gain in dB)`` of the resonance peak, None if there is none.

    The highest gain if it is above 0 dB (the overshoot of the paper's loop), else the
    highest maximum inside the sweep that stands at least :data:`PEAK_PROMINENCE_DB`
    above every gain below its frequency (a transmission mode, below 0 dB in the slide's
    response); refined by the parabola in (frequency, dB) through it and its neighbours.
    """
    freqs = np.asarray(freqs, dtype=float)
    db = 20.0 * np.log10(np.asarray(gain, dtype=float))
    i = int(np.argmax(db))
    if not db[i] > 0.0:
        modes = [j for j in range(1, len(db) - 1) if db[j - 1] < db[j] >= db[j + 1]
                 and db[j] - db[:j].min() >= PEAK_PROMINENCE_DB]
        if not modes:
            return None
        i = max(modes, key=lambda j: db[j])
    if not 0 < i < len(db) - 1:
        return float(freqs[i]), float(db[i])
    a, b, c = np.polyfit(freqs[i - 1:i + 2] - freqs[i], db[i - 1:i + 2], 2)
    return float(freqs[i] - b / (2.0 * a)), float(c - b * b / (4.0 * a))


def predicted_resonance(machine, lo: float, hi: float) -> tuple[float, float]:
    """The linear model's highest gain between ``lo`` and ``hi`` Hz: ``(Hz, dB)``."""
    from scipy.optimize import minimize_scalar

    from . import linear
    if hi <= lo:
        return float(lo), float(20.0 * math.log10(linear.frequency_response(machine, [lo])[0][0]))
    best = minimize_scalar(lambda f: -linear.frequency_response(machine, [f])[0][0],
                           bounds=(lo, hi), method='bounded', options={'xatol': 1e-6 * hi})
    return float(best.x), float(20.0 * math.log10(-best.fun))


CSV_COLUMNS = ('freq_hz', 'gain', 'gain_db', 'phase_deg', 'predicted_gain',
               'predicted_gain_db', 'predicted_phase_deg')


def write_csv(sweep: Sweep, path: str) -> None:
    """``sweep.csv``: one row per frequency, the columns of :data:`CSV_COLUMNS`."""
    pg = np.abs(sweep.predicted)
    cols = (sweep.freqs, sweep.gain, sweep.gain_db, sweep.phase_deg, pg,
            20.0 * np.log10(pg), sweep.predicted_phase_deg)
    with open(path, 'w', newline='', encoding='utf-8') as f:
        out = csv.writer(f)
        out.writerow(CSV_COLUMNS)
        for row in zip(*cols):
            out.writerow([f'{x:.10g}' for x in row])
