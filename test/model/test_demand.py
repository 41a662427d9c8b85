# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""DemandGenerator against hand-written closed forms and numerical integrals."""

import math

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid, quad
from scipy.optimize import brentq
from scipy.special import fresnel

from axis_drive_ros.model.demand import DemandGenerator, DemandParams

TRAPEZOIDS = [
    dict(),  # the defaults: 5000 mm/min, 2 m/s^2, 0.3 s cruise
    dict(peak_velocity=0.05, acceleration=1.0, deceleration=4.0, start_time=0.0,
         cruise_time=0.1),
    dict(peak_velocity=0.2, acceleration=5.0, deceleration=0.5, start_time=0.123,
         cruise_time=0.0),
    dict(peak_velocity=1.5, acceleration=30.0, deceleration=30.0, start_time=0.2,
         cruise_time=0.05),
]


def _trapezoid_truth(p, t):
    """Scalar piecewise closed form, written from the textbook profile."""
    v, a, d = p.peak_velocity, p.acceleration, p.deceleration
    ta, tc, td = v / a, p.cruise_time, v / d
    s = t - p.start_time
    if s < 0:
        return 0.0, 0.0, 0.0
    if s < ta:
        return a * s * s / 2, a * s, a
    if s < ta + tc:
        return v * ta / 2 + v * (s - ta), v, 0.0
    if s < ta + tc + td:
        r = s - ta - tc
        return v * ta / 2 + v * tc + v * r - d * r * r / 2, v - d * r, -d
    return v * ta / 2 + v * tc + v * td / 2, 0.0, 0.0


def _grid(gen, pad=0.1, n=200001):
    return np.linspace(0.0, gen.motion_end_time() + pad, n)


@pytest.mark.parametrize('over', TRAPEZOIDS)
def test_trapezoid_piecewise_closed_form(over):
    p = DemandParams(**over)
    gen = DemandGenerator(p)
    t = np.concatenate([_grid(gen, n=4001), np.random.default_rng(3).uniform(
        -0.1, gen.motion_end_time() + 0.1, 500)])
    pos, vel, acc = gen.sample(t)
    truth = np.array([_trapezoid_truth(p, ti) for ti in t])
    np.testing.assert_allclose(pos, truth[:, 0], rtol=0, atol=1e-13)
    np.testing.assert_allclose(vel, truth[:, 1], rtol=0, atol=1e-13)
    # Acceleration is discontinuous; skip samples within 1e-12 s of a corner.
    v, a, d = p.peak_velocity, p.acceleration, p.deceleration
    corners = p.start_time + np.cumsum([0.0, v / a, p.cruise_time, v / d])
    away = np.min(np.abs(t[:, None] - corners[None, :]), axis=1) > 1e-12
    np.testing.assert_allclose(acc[away], truth[away, 2], rtol=0, atol=1e-12)


@pytest.mark.parametrize('over', TRAPEZOIDS)
def test_trapezoid_position_is_integral_of_velocity(over):
    gen = DemandGenerator(DemandParams(**over))
    t = _grid(gen)
    pos, vel, _ = gen.sample(t)
    integral = cumulative_trapezoid(vel, t, initial=0.0)
    # Trapezoid rule on a piecewise-linear velocity: error a h^2 / 8 per kink only.
    np.testing.assert_allclose(pos, integral, rtol=0, atol=1e-9)


@pytest.mark.parametrize('over', TRAPEZOIDS)
def test_trapezoid_acceleration_is_derivative_of_velocity(over):
    gen = DemandGenerator(DemandParams(**over))
    t = _grid(gen, n=20001)
    h = 1e-7
    fd = (gen.sample(t + h)[1] - gen.sample(t - h)[1]) / (2 * h)
    acc = gen.sample(t)[2]
    p = gen.p
    corners = p.start_time + np.cumsum([0.0, p.peak_velocity / p.acceleration, p.cruise_time,
                                        p.peak_velocity / p.deceleration])
    away = np.min(np.abs(t[:, None] - corners[None, :]), axis=1) > 10 * h
    np.testing.assert_allclose(acc[away], fd[away], rtol=0, atol=1e-6 * p.acceleration)


@pytest.mark.parametrize('over', TRAPEZOIDS)
def test_trapezoid_distance_and_motion_end_time(over):
    p = DemandParams(**over)
    gen = DemandGenerator(p)
    v, a, d = p.peak_velocity, p.acceleration, p.deceleration
    end = p.start_time + v / a + p.cruise_time + v / d
    np.testing.assert_allclose(gen.motion_end_time(), end, rtol=1e-15, atol=0)
    pos, vel, acc = gen.sample(np.array([end - 1e-6, end + 1e-9, end + 1.0, end + 1e3]))
    assert vel[0] > 0.0
    np.testing.assert_allclose(vel[1:], 0.0, rtol=0, atol=0)
    np.testing.assert_allclose(acc[1:], 0.0, rtol=0, atol=0)
    distance = v * v / (2 * a) + v * p.cruise_time + v * v / (2 * d)
    np.testing.assert_allclose(pos[1:], distance, rtol=1e-13, atol=0)


def test_default_peak_is_5000_mm_per_min():
    p = DemandParams()
    np.testing.assert_allclose(p.peak_velocity, 5000e-3 / 60, rtol=1e-15, atol=0)
    np.testing.assert_allclose(p.peak_velocity, 0.08333, rtol=0, atol=4e-6)
    gen = DemandGenerator(p)
    _, vel, _ = gen.sample(_grid(gen, n=10001))
    np.testing.assert_allclose(vel.max(), 5000e-3 / 60, rtol=1e-15, atol=0)
    assert vel.min() == 0.0


SINES = [
    dict(profile='sine'),
    dict(profile='sine', frequency=0.25, peak_velocity=0.02, start_time=0.0),
    dict(profile='sine', frequency=37.0, peak_velocity=0.1, start_time=0.333),
]


@pytest.mark.parametrize('over', SINES)
def test_sine_closed_form(over):
    p = DemandParams(**over)
    gen = DemandGenerator(p)
    t = np.linspace(-0.05, p.start_time + 3.0 / p.frequency, 30001)
    pos, vel, acc = gen.sample(t)
    w = 2 * math.pi * p.frequency
    tau = t - p.start_time
    on = tau >= 0
    vv = p.peak_velocity
    np.testing.assert_allclose(vel, np.where(on, vv * np.sin(w * tau), 0.0), rtol=0, atol=1e-15)
    np.testing.assert_allclose(acc, np.where(on, vv * w * np.cos(w * tau), 0.0), rtol=0,
                               atol=1e-12 * vv * w)
    np.testing.assert_allclose(pos, np.where(on, vv / w * (1 - np.cos(w * tau)), 0.0), rtol=0,
                               atol=1e-15)
    integral = cumulative_trapezoid(vel, t, initial=0.0)
    h = t[1] - t[0]
    np.testing.assert_allclose(pos, integral, rtol=0, atol=vv * w * h * h * t[-1])
    assert math.isinf(gen.motion_end_time())


CHIRPS = [
    dict(profile='chirp'),  # defaults: 0.5 -> 50 Hz in 2 s
    dict(profile='chirp', chirp_start_frequency=5.0, chirp_end_frequency=1.0,
         chirp_duration=1.5, start_time=0.1, peak_velocity=0.08),
    dict(profile='chirp', chirp_start_frequency=2.0, chirp_end_frequency=2.5,
         chirp_duration=1.0, start_time=0.0, peak_velocity=0.05),
    dict(profile='chirp', chirp_start_frequency=10.0, chirp_end_frequency=200.0,
         chirp_duration=0.5, start_time=0.05, peak_velocity=0.02),
]


def _chirp_velocity(p, tau):
    k = (p.chirp_end_frequency - p.chirp_start_frequency) / p.chirp_duration
    return p.peak_velocity * math.sin(2 * math.pi * (p.chirp_start_frequency * tau
                                                     + k * tau * tau / 2))


def _chirp_position_fresnel(p, tau):
    """Closed-form integral of v sin(2 pi (f0 s + k s^2 / 2)) over [0, tau], Fresnel S and C.

    Completing the square, phase = (pi / 2) u^2 - pi f0^2 / k with u = sqrt(2 k) (s + f0 / k);
    a down-sweep (k < 0) is the up-sweep of -f0 with the sign of the sine flipped.
    """
    f0 = p.chirp_start_frequency
    k = (p.chirp_end_frequency - f0) / p.chirp_duration
    sign = 1.0
    if k < 0:
        f0, k, sign = -f0, -k, -1.0
    theta0 = math.pi * f0 * f0 / k
    r = math.sqrt(2 * k)
    s_b, c_b = fresnel(r * (tau + f0 / k))
    s_a, c_a = fresnel(r * f0 / k)
    return sign * p.peak_velocity / r * (math.cos(theta0) * (s_b - s_a)
                                         - math.sin(theta0) * (c_b - c_a))


@pytest.mark.parametrize('over', CHIRPS)
def test_chirp_position_is_integral_of_velocity(over):
    p = DemandParams(**over)
    gen = DemandGenerator(p)
    t = np.concatenate([np.linspace(0.0, gen.motion_end_time() + 0.2, 41),
                        p.start_time + p.chirp_duration * np.array([1e-6, 0.5, 1.0 - 1e-7])])
    pos, _, _ = gen.sample(t)
    tau = np.clip(t - p.start_time, 0.0, p.chirp_duration)
    truth = [_chirp_position_fresnel(p, s) for s in tau]
    np.testing.assert_allclose(truth[-2], quad(lambda s: _chirp_velocity(p, s), 0.0, tau[-2],
                                               limit=5000)[0], rtol=0, atol=1e-12)
    # Composite Simpson: within 1e-9 m for the default sweep, 1e-8 m (< 1 % of an encoder
    # count) for the slow sweeps, whose Simpson error grows with the amplitude v / w.
    atol = 1e-9 if over == {'profile': 'chirp'} else 1e-8
    np.testing.assert_allclose(pos, truth, rtol=0, atol=atol)


@pytest.mark.parametrize('over', CHIRPS)
def test_chirp_velocity_and_acceleration(over):
    p = DemandParams(**over)
    gen = DemandGenerator(p)
    tau = np.linspace(0.0, p.chirp_duration, 2001)[1:-1]
    _, vel, acc = gen.sample(p.start_time + tau)
    np.testing.assert_allclose(vel, [_chirp_velocity(p, s) for s in tau], rtol=0,
                               atol=1e-12 * p.peak_velocity)
    h = 1e-7
    fd = np.array([(_chirp_velocity(p, s + h) - _chirp_velocity(p, s - h)) / (2 * h)
                   for s in tau])
    fmax = max(p.chirp_start_frequency, p.chirp_end_frequency)
    np.testing.assert_allclose(acc, fd, rtol=0, atol=1e-6 * p.peak_velocity * fmax)
    # Off outside the sweep.
    _, vel, acc = gen.sample(np.array([p.start_time - 1e-3, p.start_time + p.chirp_duration
                                       + 1e-3]))
    np.testing.assert_allclose(vel, 0.0, rtol=0, atol=0)
    np.testing.assert_allclose(acc, 0.0, rtol=0, atol=0)
    np.testing.assert_allclose(gen.motion_end_time(), p.start_time + p.chirp_duration,
                               rtol=1e-15, atol=0)


@pytest.mark.parametrize('over', CHIRPS)
def test_chirp_instantaneous_frequency_sweeps_f0_to_f1(over):
    # Between consecutive zeros of v = sin(phase) the phase advances by pi; for a linear
    # sweep the phase is quadratic, so f(midpoint) = 1 / (2 (t_{j+1} - t_j)) exactly.
    p = DemandParams(**over)
    gen = DemandGenerator(p)

    def v(t):
        return float(gen.sample(np.array([t]))[1][0])

    t = p.start_time + np.linspace(1e-9, p.chirp_duration * (1 - 1e-9), 40001)
    vel = gen.sample(t)[1]
    idx = np.nonzero(np.sign(vel[:-1]) * np.sign(vel[1:]) < 0)[0]
    zeros = np.array([brentq(v, t[i], t[i + 1], xtol=1e-15, rtol=1e-15) for i in idx])
    mid = (zeros[1:] + zeros[:-1]) / 2
    freq = 1 / (2 * np.diff(zeros))
    f0, f1, dur = p.chirp_start_frequency, p.chirp_end_frequency, p.chirp_duration
    expected = f0 + (f1 - f0) * (mid - p.start_time) / dur
    np.testing.assert_allclose(freq, expected, rtol=1e-7, atol=0)
    slope, intercept = np.polyfit(mid - p.start_time, freq, 1)
    np.testing.assert_allclose([intercept, intercept + slope * dur], [f0, f1], rtol=1e-6,
                               atol=0)


MULTISINES = [
    dict(profile='multisine'),  # defaults: +-0.083 m/s in 4 s, ten tones 1-10 Hz, 1 mm/s RMS
    dict(profile='multisine', peak_velocity=0.02, reversal_period=2.0, start_time=0.05,
         excitation_velocity=3e-3, excitation_base_frequency=0.7, excitation_tones=25),
]


@pytest.mark.parametrize('over', MULTISINES)
def test_multisine_is_a_triangle_plus_tones_of_the_rms_asked(over):
    p = DemandParams(**over)
    t = p.start_time + np.linspace(0.0, 2 * p.reversal_period, 400001)
    pos, vel, acc = DemandGenerator(p).sample(t)
    s = np.mod((t - p.start_time) / p.reversal_period, 1.0)
    triangle = p.peak_velocity * np.interp(s, [0, 0.25, 0.75, 1], [0, 1, -1, 0])
    tones = vel - triangle
    period = 1 / p.excitation_base_frequency       # the tones repeat over whole periods
    whole = t - p.start_time < period * math.floor(2 * p.reversal_period / period)
    assert np.sqrt(np.mean(tones[whole] ** 2)) == pytest.approx(p.excitation_velocity,
                                                                rel=1e-3)
    assert abs(vel[0]) < 1e-6 * p.excitation_velocity          # starts at rest
    spectrum = np.abs(np.fft.rfft(tones[whole]))
    freqs = np.fft.rfftfreq(np.count_nonzero(whole), t[1] - t[0])
    top = freqs[spectrum > 0.1 * spectrum.max()]
    assert top.max() == pytest.approx(p.excitation_tones * p.excitation_base_frequency,
                                      rel=1e-2)
    assert np.allclose(pos - pos[0], cumulative_trapezoid(vel, t, initial=0.0), atol=1e-10)
    off = np.mod(s - 0.25, 0.5)                  # the triangle's corners at s = 1/4, 3/4
    corner = np.minimum(off, 0.5 - off) * p.reversal_period < 2 * (t[1] - t[0])
    corner[[0, -1]] = True                       # np.gradient is one-sided there
    assert np.allclose(np.gradient(vel, t)[~corner], acc[~corner],
                       atol=1e-5 * np.abs(acc).max())


def test_multisine_tones_above_nyquist_are_refused():
    from axis_drive_ros.model.machine import Machine
    from axis_drive_ros.model.params import ParameterError
    with pytest.raises(ParameterError, match='highest tone 600 Hz, must be below 500 Hz'):
        Machine.default().with_overrides(['controller.demand.profile=multisine',
                                          'controller.demand.excitation_base_frequency=60'])
