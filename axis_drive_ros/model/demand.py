# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Demand generator: the slide velocity and position the CNC interpolator asks for."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .params import ParameterError, Params, param

RAPID_MM_PER_MIN = 5000.0


@dataclass(frozen=True)
class DemandParams(Params):
    profile: str = param('trapezoid', choices=('trapezoid', 'sine', 'chirp', 'multisine'),
                         desc='demand shape (paper Fig. 6 trapezoid, Fig. 7 sine; multisine: '
                              'identification, docs/compare.md)')
    peak_velocity: float = param(RAPID_MM_PER_MIN / 60e3, 'm/s', 0.0, 2.0, lo_open=True,
                                 desc='peak slide speed',
                                 source='paper: fast traverse 5000 mm/min = 0.0833 m/s')
    acceleration: float = param(2.0, 'm/s^2', 0.0, 100.0, lo_open=True,
                                desc='trapezoid acceleration',
                                source='typical rapid-traverse acceleration 1-5 m/s^2')
    deceleration: float = param(2.0, 'm/s^2', 0.0, 100.0, lo_open=True,
                                desc='trapezoid deceleration', source='as acceleration')
    start_time: float = param(0.01, 's', 0.0, 1e4, desc='time at which the motion starts')
    cruise_time: float = param(0.3, 's', 0.0, 1e4, desc='trapezoid time at peak velocity')
    frequency: float = param(2.0, 'Hz', 0.0, 1e3, lo_open=True, desc='sine frequency')
    chirp_start_frequency: float = param(0.5, 'Hz', 0.0, 1e3, lo_open=True,
                                         desc='chirp frequency at start_time')
    chirp_end_frequency: float = param(50.0, 'Hz', 0.0, 1e3, lo_open=True,
                                       desc='chirp frequency at start_time + chirp_duration')
    chirp_duration: float = param(2.0, 's', 0.0, 1e4, lo_open=True,
                                  desc='duration of the linear frequency sweep')
    reversal_period: float = param(4.0, 's', 0.0, 1e4, lo_open=True,
                                   desc='multisine: period of the slow triangular reversal '
                                        '(+-peak_velocity) the tones ride on')
    excitation_velocity: float = param(1e-3, 'm/s', 0.0, 1.0,
                                       desc='multisine: RMS slide speed of the tones')
    excitation_base_frequency: float = param(1.0, 'Hz', 0.0, 1e3, lo_open=True,
                                             desc='multisine: the lowest tone; the others are '
                                                  'its multiples')
    excitation_tones: int = param(10, '1', 1, 1000, integer=True,
                                  desc='multisine: number of tones (the highest at '
                                       'excitation_tones x excitation_base_frequency)')


class DemandGenerator:
    """Slide motion demand: position, velocity and acceleration against time.

    ===========  ======  ==========================================
    output       unit    meaning
    ===========  ======  ==========================================
    position     m       demanded slide position x*(t)
    velocity     m/s     demanded slide speed v*(t)
    acceleration m/s^2   demanded slide acceleration
    ===========  ======  ==========================================

    Position is the integral of velocity, exact for trapezoid and sine (closed form) and
    by composite Simpson on a fine grid for the chirp (within ~1e-8 m, under a hundredth
    of an encoder count), so the controller's integrator of eq. 1 sees the true demand,
    not an accumulated sum.
    """

    def __init__(self, params: DemandParams):
        self.p = params
        if params.profile == 'multisine':    # plain floats: the batch scheduler stacks them
            self._tones = tuple(tuple(a.tolist()) for a in multisine_tones(params))

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Demand at times ``t`` (array, s): ``(position, velocity, acceleration)``."""
        t = np.asarray(t, dtype=float)
        return getattr(self, '_' + self.p.profile)(t)

    def _trapezoid(self, t):
        p = self.p
        v, a1, a2 = p.peak_velocity, p.acceleration, p.deceleration
        t1 = v / a1
        t2 = t1 + p.cruise_time
        t3 = t2 + v / a2
        tau = t - p.start_time
        x1, x2 = 0.5 * v * t1, 0.5 * v * t1 + v * p.cruise_time
        acc = np.select([tau < 0, tau < t1, tau < t2, tau < t3], [0.0, a1, 0.0, -a2], 0.0)
        d2 = np.clip(tau - t2, 0.0, None)
        vel = np.select([tau < 0, tau < t1, tau < t2, tau < t3],
                        [0.0, a1 * tau, v, v - a2 * d2], 0.0)
        d3 = np.clip(tau - t2, 0.0, t3 - t2)
        pos = np.select([tau < 0, tau < t1, tau < t2],
                        [0.0, 0.5 * a1 * tau ** 2, x1 + v * (tau - t1)],
                        x2 + v * d3 - 0.5 * a2 * d3 ** 2)
        return pos, vel, acc

    def _sine(self, t):
        p = self.p
        w = 2.0 * np.pi * p.frequency
        tau = np.clip(t - p.start_time, 0.0, None)
        on = t >= p.start_time
        vel = np.where(on, p.peak_velocity * np.sin(w * tau), 0.0)
        acc = np.where(on, p.peak_velocity * w * np.cos(w * tau), 0.0)
        pos = p.peak_velocity / w * (1.0 - np.cos(w * tau))
        return pos, vel, acc

    def _multisine(self, t):
        """A triangle of +-peak_velocity (period reversal_period) plus the tones."""
        p = self.p
        tau = np.clip(t - p.start_time, 0.0, None)
        on = t >= p.start_time
        period, v = p.reversal_period, p.peak_velocity
        s = np.mod(tau / period, 1.0)
        up = (s < 0.25) | (s >= 0.75)
        tri = np.where(s < 0.25, 4 * s, np.where(s < 0.75, 2 - 4 * s, 4 * s - 4))
        # int_0^s tri ds' (per period 0): 2 s^2, 2 s - 2 s^2 - 1/4, 2 (1 - s)^2.
        area = np.where(s < 0.25, 2 * s * s, np.where(s < 0.75, 2 * s - 2 * s * s - 0.25,
                                                       2 * (1 - s) ** 2))
        amp, omega, phase = (np.asarray(a)[:, None] for a in self._tones)
        arg = omega * tau.ravel()[None, :] + phase
        shape = tau.shape
        vel = v * tri + (amp * np.sin(arg)).sum(0).reshape(shape)
        acc = np.where(up, 4 * v / period, -4 * v / period) + (
            amp * omega * np.cos(arg)).sum(0).reshape(shape)
        pos = v * period * area + (amp / omega * (np.cos(phase) - np.cos(arg))).sum(0).reshape(
            shape)
        return pos, np.where(on, vel, 0.0), np.where(on, acc, 0.0)

    def _chirp_phase(self, tau):
        p = self.p
        tau = np.clip(tau, 0.0, p.chirp_duration)
        rate = (p.chirp_end_frequency - p.chirp_start_frequency) / p.chirp_duration
        return 2.0 * np.pi * (p.chirp_start_frequency * tau + 0.5 * rate * tau ** 2), rate

    def _chirp(self, t):
        p = self.p
        tau = t - p.start_time
        on = (tau >= 0) & (tau <= p.chirp_duration)
        phase, rate = self._chirp_phase(tau)
        freq = p.chirp_start_frequency + rate * np.clip(tau, 0.0, p.chirp_duration)
        vel = np.where(on, p.peak_velocity * np.sin(phase), 0.0)
        acc = np.where(on, p.peak_velocity * 2 * np.pi * freq * np.cos(phase), 0.0)
        return self._chirp_position(t), vel, acc

    def _chirp_position(self, t):
        # Composite Simpson over a grid 64x finer than the fastest period asks for.
        p = self.p
        f_max = max(p.chirp_start_frequency, p.chirp_end_frequency)
        n = 2 * int(np.ceil(32 * f_max * p.chirp_duration)) + 2
        grid = np.linspace(0.0, p.chirp_duration, n + 1)
        v = p.peak_velocity * np.sin(self._chirp_phase(grid)[0])
        h = grid[1] - grid[0]
        pairs = h / 3.0 * (v[0:-1:2] + 4 * v[1::2] + v[2::2])
        cum = np.concatenate([[0.0], np.cumsum(pairs)])
        even = grid[::2]
        tau = np.clip(np.asarray(t, dtype=float) - p.start_time, 0.0, p.chirp_duration)
        i = np.minimum(np.searchsorted(even, tau, side='right') - 1, len(even) - 2)
        # Between Simpson nodes: Simpson on the partial interval with a midpoint sample.
        t0 = even[i]
        mid = 0.5 * (t0 + tau)
        vs = [p.peak_velocity * np.sin(self._chirp_phase(x)[0]) for x in (t0, mid, tau)]
        return cum[i] + (tau - t0) / 6.0 * (vs[0] + 4 * vs[1] + vs[2])

    def motion_end_time(self) -> float:
        """Time at which the demanded motion ends (s)."""
        p = self.p
        if p.profile == 'trapezoid':
            return (p.start_time + p.peak_velocity / p.acceleration + p.cruise_time
                    + p.peak_velocity / p.deceleration)
        if p.profile == 'chirp':
            return p.start_time + p.chirp_duration
        return float('inf')


def multisine_tones(p: DemandParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(amplitude, omega, phase)`` of the multisine's tones.

    Tone ``k = 1..N`` at ``k f0``, amplitude ``rms sqrt(2 / N)`` (the sum's RMS is
    ``excitation_velocity``), Schroeder's phases ``-pi k (k - 1) / N`` (a low crest factor,
    ~1.5 rather than sqrt(2 N)), all shifted in time to an upward zero crossing of the sum,
    so the demand starts at rest.
    """
    n = p.excitation_tones
    k = np.arange(1, n + 1)
    omega = 2.0 * np.pi * p.excitation_base_frequency * k
    amp = np.full(n, p.excitation_velocity * np.sqrt(2.0 / n))
    phase = -np.pi * k * (k - 1) / n
    grid = np.linspace(0.0, 2 * np.pi / omega[0], 64 * n + 1)
    v = (amp[:, None] * np.sin(omega[:, None] * grid + phase[:, None])).sum(0)
    up = np.flatnonzero((v[:-1] <= 0) & (v[1:] > 0))
    if up.size:
        j = up[0]
        t0 = grid[j] - v[j] * (grid[j + 1] - grid[j]) / (v[j + 1] - v[j])
        for _ in range(3):          # Newton on the sum, from the chord's root
            arg = omega * t0 + phase
            t0 -= (amp * np.sin(arg)).sum() / (amp * omega * np.cos(arg)).sum()
        phase = phase + omega * t0
    return amp, omega, phase


def check_sampling(machine) -> None:
    """A sine, chirp or multisine demand below the Nyquist frequency of the exchange.

    The controller samples the demand once a step: at or above ``1 / (2 exchange_period)``
    a sine aliases to a slower one (at exactly that frequency, to zero).
    """
    demand, run = machine['controller.demand'], machine.run
    nyquist = 0.5 / run.exchange_period
    within = (f'must be below {nyquist:g} Hz, the Nyquist frequency of run.exchange_period = '
              f'{run.exchange_period:g} s ({demand.profile} profile)')
    if demand.profile == 'multisine':
        top = demand.excitation_tones * demand.excitation_base_frequency
        if top >= nyquist:
            raise ParameterError('controller.demand.excitation_base_frequency',
                                 demand.excitation_base_frequency,
                                 f'x excitation_tones = {demand.excitation_tones}, the highest '
                                 f'tone {top:g} Hz, {within}')
    names = {'sine': ('frequency',),
             'chirp': ('chirp_start_frequency', 'chirp_end_frequency')}.get(demand.profile, ())
    for name in names:
        value = getattr(demand, name)
        if value >= nyquist:
            raise ParameterError(f'controller.demand.{name}', value, within)
