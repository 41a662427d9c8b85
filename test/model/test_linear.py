# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The python-control linear model (analysis/linear.py) against the reference and the split.

Independent truths used here: the LoadModule / DriveModule assemblies for the plant
coefficients, the monolithic hybrid reference (stiff ODE solver) for the linear response,
the pure scheduler for the sampled sine response (a separate implementation of the same
exact zero-order hold), and the tuning module's eigenvalue calculation for the poles.
"""

import numpy as np
import pytest

from axis_drive_ros.analysis import linear
from axis_drive_ros.analysis.reference import simulate_reference
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate
from axis_drive_ros.model.tuning import tune


def linear_machine(extra=()):
    m = Machine.default()
    return m.with_overrides(linear.linear_overrides(m) + list(extra))


@pytest.fixture(scope='module')
def lin():
    m = linear_machine()
    _, v = linear.slide_speed_response(m, linear.demand_positions(m))
    return m, v, m['controller.demand'].peak_velocity


def test_coefficients_match_load_module():
    m = Machine.default()
    axis = linear.LinearAxis.from_machine(m)
    _, drive, load = m.build_modules()
    np.testing.assert_allclose(axis.inertia, m['drive.motor'].rotor_inertia
                               + load.reflected_inertia, rtol=1e-13)
    np.testing.assert_allclose(axis.metres_per_rad, load.metres_per_rad, rtol=1e-14)
    # Linear drag only: the load's torque slope is the reflected viscous coefficient.
    only_viscous = m.with_overrides(['load.slide.variable_friction=false',
                                     'load.bearings.enabled=false',
                                     'load.ballscrew.preload_drag=0.0'])
    slope = only_viscous.build_load().non_inertial_torque(3.0)[1]
    np.testing.assert_allclose(axis.damping - m['drive.motor'].viscous_friction, slope,
                               rtol=1e-13)


def test_plant_matches_drive_state_space():
    m = Machine.default()
    axis = linear.LinearAxis.from_machine(m)
    _, drive, load = m.build_modules()
    a, b = drive.linear_system(load.reflected_inertia)
    p = linear.plant(axis.replace(damping=m['drive.motor'].viscous_friction))
    w = 2 * np.pi * np.array([0.3, 3.0, 30.0, 300.0, 3000.0])
    for k, s in enumerate(1j * w):
        x = np.linalg.solve(s * np.eye(5) - a, b[:, :2])      # columns: u_c, T_load
        np.testing.assert_allclose(p(s), x[[3, 4], :], rtol=1e-9, atol=0)


def test_dominant_pole_matches_tuning():
    m = Machine.default()
    result = tune(m)
    # The tuning's linear model has no load drag: compare with the motor's b_m alone.
    axis = linear.LinearAxis.from_machine(m.with_overrides(result.overrides()))
    loop = linear.closed_loop(axis.replace(damping=m['drive.motor'].viscous_friction))
    z = loop.poles()
    s = np.log(z[np.argmax(np.abs(z))]) / m.run.exchange_period
    np.testing.assert_allclose(s, result.dominant_pole, rtol=1e-8)


def test_reference_matches_discrete_closed_loop(lin):
    # Same hybrid system, both exact: ZOH of the linear plant vs a stiff ODE solver.
    m, v, peak = lin
    ref = simulate_reference(m, rtol=1e-8)
    np.testing.assert_allclose(ref['load.slide_speed'], v, rtol=0, atol=1e-6 * peak)
    # measured 6e-13 of peak


def test_scheduler_matches_discrete_closed_loop(lin):
    # With no non-inertial load torque the split is exact; what is left is rounding in the
    # two matrix exponentials, amplified by the preamplifier's scaling (K ~ 1e6, p1 ~ 1e-6).
    m, v, peak = lin
    sched = simulate(m)
    np.testing.assert_allclose(sched['drive.speed'] * linear.LinearAxis.from_machine(m)
                               .metres_per_rad, v, rtol=0, atol=1e-8 * peak)
    np.testing.assert_allclose(sched['load.slide_speed'], v, rtol=0, atol=1e-8 * peak)
    # measured 5.5e-10 of peak


def split_error(c_bs, dt):
    """Scheduler error against the exact loop, and its first-order prediction (c h / 2) dv/dJ."""
    m = linear_machine([f'load.ballscrew.viscous_drag={c_bs!r}', f'run.exchange_period={dt!r}',
                        f'run.internal_step={dt / 10!r}'])
    axis = linear.LinearAxis.from_machine(m)
    x = linear.demand_positions(m)
    _, v = linear.slide_speed_response(axis, x)
    c = axis.damping - m['drive.motor'].viscous_friction
    dj = 1e-3 * axis.inertia
    _, v_up = linear.slide_speed_response(axis.replace(inertia=axis.inertia + dj), x)
    _, v_dn = linear.slide_speed_response(axis.replace(inertia=axis.inertia - dj), x)
    predicted = c * dt / 2 * (v_up - v_dn) / (2 * dj)
    err = simulate(m)['drive.speed'] * axis.metres_per_rad - v
    return err, predicted


@pytest.mark.parametrize('c_bs', [2e-4, 0.1])
def test_linear_drag_split_is_first_order(c_bs):
    # Module docstring of analysis/linear.py: dv = (c h / 2) dv/dJ + O(h^2).  This pins the
    # present end-of-step (linearly implicit) exchange; a mid-step exchange would be second
    # order and this test would have to change with it.
    err, pred = split_error(c_bs, 1e-3)
    scale = np.max(np.abs(pred))
    assert np.max(np.abs(err)) <= 1.25 * scale                # measured 1.09-1.10 x
    np.testing.assert_allclose(err, pred, rtol=0, atol=0.25 * scale)   # measured 0.17
    # First order: halving dt halves the error; the remainder is second order.
    err2, pred2 = split_error(c_bs, 0.5e-3)
    ratio = np.max(np.abs(err)) / np.max(np.abs(err2))
    assert 1.8 < ratio < 2.4                                   # measured 2.17-2.18
    rest = np.max(np.abs(err - pred)) / np.max(np.abs(err2 - pred2))
    assert 3.0 < rest < 5.0                                    # measured 3.9-4.1


@pytest.mark.parametrize('freq', [2.5, 10.0, 25.0])
def test_frequency_response_matches_sine_run(freq):
    m = linear_machine(['controller.demand.profile=sine', f'controller.demand.frequency={freq}',
                        'run.duration=0.8'])
    sched = simulate(m)
    t, v = sched.time, sched['drive.speed'] * linear.LinearAxis.from_machine(m).metres_per_rad
    d = m['controller.demand']
    keep = t >= 0.4 - 1e-12                      # transients (29 1/s) decayed to 1e-5
    tau = 2 * np.pi * freq * (t[keep] - d.start_time)
    basis = np.column_stack([np.sin(tau), np.cos(tau), np.ones_like(tau)])
    (a, b, _), *_ = np.linalg.lstsq(basis, v[keep], rcond=None)
    gain, phase = linear.frequency_response(m, [freq])
    # measured: gain 4e-7 relative, phase 4e-5 deg
    np.testing.assert_allclose(np.hypot(a, b) / d.peak_velocity, gain[0], rtol=1e-5)
    np.testing.assert_allclose(np.degrees(np.arctan2(b, a)), phase[0], rtol=0, atol=1e-3)


def test_frequency_response_tends_to_unity():
    # A type-1 position loop follows a slow demand with unit gain; the phase lag is the
    # velocity lag 1/Kv (35 ms) plus the sample delays, -0.0013 deg at 1e-4 Hz.
    gain, phase = linear.frequency_response(Machine.default(), [1e-4])
    np.testing.assert_allclose(gain, 1.0, rtol=1e-6)
    np.testing.assert_allclose(phase, 0.0, atol=0.002)
