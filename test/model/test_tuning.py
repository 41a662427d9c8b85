# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""tune(): the default gains follow from the design rules, checked on a hand-built model."""

import functools
import math

import numpy as np
import pytest
import scipy.signal

from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.tuning import TuningTargets, tune

MACHINES = {
    'default': [],
    'heavy_gear': ['load.slide.mass=500', 'load.coupling.kind=gear', 'load.coupling.ratio=2.0'],
    'direct_5mm': ['load.coupling.kind=direct', 'load.coupling.ratio=1.0',
                   'load.ballscrew.lead=0.005', 'drive.motor.rotor_inertia=0.006'],
}
TARGETS = {
    'default': TuningTargets(),
    'slow': TuningTargets(velocity_crossover_hz=30.0, target_rise_time=0.09),
    'a2.5': TuningTargets(velocity_crossover_hz=60.0, symmetric_optimum_a=2.5,
                          target_rise_time=0.07),
}


@functools.lru_cache(maxsize=None)
def _tuned(machine, targets):
    m = Machine.default().with_overrides(MACHINES[machine])
    return m, tune(m, TARGETS[targets])


def _hand_inertia(m):
    c, bs, sl = m['load.coupling'], m['load.ballscrew'], m['load.slide']
    r = bs.lead / (2 * math.pi)
    return m['drive.motor'].rotor_inertia + c.driving_inertia + (
        c.driven_inertia + bs.inertia + sl.mass * r * r / bs.efficiency) / (
        c.ratio ** 2 * c.efficiency)


def _loop_gain(m, k, t1, t2, w):
    """Velocity-loop return ratio at s = jw, cut at the tacho, from eqs. 2-4 by hand."""
    ap, mp = m['drive.amplifier'], m['drive.motor']
    s = 1j * w
    g = ap.bridge_voltage * ap.current_loop_scaling
    plant = g * mp.torque_constant / (
        (s * mp.inductance + mp.resistance + g * ap.current_sense_gain)
        * (s * _hand_inertia(m) + mp.viscous_friction) + mp.back_emf_constant * mp.torque_constant)
    return m['drive.tachometer'].gain * k * (1 + s * t1) / (s * (s + t2)) * plant


def _hand_state_space(m, k, t1, t2):
    """z = [p1, p2, i, w, theta], input u_c; the linear drive of eqs. 2-4."""
    ap, mp = m['drive.amplifier'], m['drive.motor']
    kt = m['drive.tachometer'].gain
    g = ap.bridge_voltage * ap.current_loop_scaling
    j = _hand_inertia(m)
    a = np.array([
        [0.0, 1.0, 0.0, 0.0, 0.0],
        [0.0, -t2, 0.0, -kt, 0.0],
        [g * k / mp.inductance, g * k * t1 / mp.inductance,
         -(mp.resistance + g * ap.current_sense_gain) / mp.inductance,
         -mp.back_emf_constant / mp.inductance, 0.0],
        [0.0, 0.0, mp.torque_constant / j, -mp.viscous_friction / j, 0.0],
        [0.0, 0.0, 0.0, 1.0, 0.0]])
    b = np.array([[0.0], [1.0], [0.0], [0.0], [0.0]])
    return a, b


def _closed_loop(m, k, t1, t2, kv):
    """Sampled position loop, state [z; u_c]: u_c[k+1] = Kv K_tach (theta*[k] - theta[k])."""
    dt = m.run.exchange_period
    a, b = _hand_state_space(m, k, t1, t2)
    phi, gamma, *_ = scipy.signal.cont2discrete((a, b, np.eye(5), np.zeros((5, 1))), dt,
                                                method='zoh')
    kt = m['drive.tachometer'].gain
    mcl = np.zeros((6, 6))
    mcl[:5, :5], mcl[:5, 5] = phi, gamma[:, 0]
    mcl[5, 4] = -kv * kt
    ncl = np.zeros(6)
    ncl[5] = kv * kt
    return mcl, ncl


def _trapezoid_position(p, t):
    v, a, d, tc = p.peak_velocity, p.acceleration, p.deceleration, p.cruise_time
    s = np.asarray(t) - p.start_time
    ta, td = v / a, v / d
    out = np.zeros_like(s)
    r = s - ta - tc
    out = np.where(s > 0, a * s * s / 2, out)
    out = np.where(s > ta, v * ta / 2 + v * (s - ta), out)
    out = np.where(s > ta + tc, v * ta / 2 + v * tc + v * r - d * r * r / 2, out)
    return np.where(s > ta + tc + td, v * ta / 2 + v * tc + v * td / 2, out)


def _slide_speed(m, k, t1, t2, kv):
    dt = m.run.exchange_period
    steps = int(round(m.run.duration / dt))
    c, bs = m['load.coupling'], m['load.ballscrew']
    metres_per_rad = bs.lead / (2 * math.pi * c.ratio)
    mcl, ncl = _closed_loop(m, k, t1, t2, kv)
    theta_star = _trapezoid_position(m['controller.demand'], np.arange(steps + 1) * dt) / (
        metres_per_rad)
    x = np.zeros(6)
    v = np.empty(steps + 1)
    for n in range(steps + 1):
        v[n] = x[3] * metres_per_rad
        x = mcl @ x + ncl * theta_star[n]
    return np.arange(steps + 1) * dt, v


def _rise(t, v, peak):
    i90 = int(np.argmax(v >= 0.9 * peak))
    assert v[i90] >= 0.9 * peak
    rising = slice(0, i90 + 1)
    assert np.all(np.diff(v[rising]) >= 0)
    return (np.interp(0.9 * peak, v[rising], t[rising])
            - np.interp(0.1 * peak, v[rising], t[rising]))


def _kv_from_pot(m, pot):
    pc = m['controller.position_controller']
    return (pc.dac_gain * pc.dac_scaling * pot * m['drive.encoder'].counts_per_rev
            / (2 * math.pi * m['drive.tachometer'].gain))


# The shipped defaults are the tuning result ----------------------------------------------

def test_tune_reproduces_the_default_gains():
    m, r = _tuned('default', 'default')
    pre, pc = m['drive.preamplifier'], m['controller.position_controller']
    np.testing.assert_allclose(r.preamp_gain, pre.gain, rtol=1e-3, atol=0)
    np.testing.assert_allclose(r.preamp_t1, pre.t1, rtol=1e-3, atol=0)
    np.testing.assert_allclose(r.preamp_t2, pre.t2, rtol=1e-3, atol=0)
    assert pre.t3 == 0.0
    np.testing.assert_allclose(r.pot_setting, pc.pot_setting, rtol=1e-3, atol=0)
    assert 'drive.preamplifier.t3=0.0' in r.overrides()
    tuned = m.with_overrides(r.overrides())
    assert tuned['drive.preamplifier'].gain == r.preamp_gain
    assert tuned['controller.position_controller'].pot_setting == r.pot_setting


@pytest.mark.parametrize('machine', list(MACHINES))
@pytest.mark.parametrize('targets', list(TARGETS))
def test_symmetric_optimum_time_constants(machine, targets):
    _, r = _tuned(machine, targets)
    tg = TARGETS[targets]
    wc = 2 * math.pi * tg.velocity_crossover_hz
    np.testing.assert_allclose(r.preamp_t1, tg.symmetric_optimum_a / wc, rtol=1e-14, atol=0)
    np.testing.assert_allclose(r.preamp_t2, tg.symmetric_optimum_a * wc, rtol=1e-14, atol=0)


@pytest.mark.parametrize('machine', list(MACHINES))
@pytest.mark.parametrize('targets', list(TARGETS))
def test_unity_loop_gain_at_crossover(machine, targets):
    m, r = _tuned(machine, targets)
    wc = 2 * math.pi * TARGETS[targets].velocity_crossover_hz
    lw = _loop_gain(m, r.preamp_gain, r.preamp_t1, r.preamp_t2, wc)
    np.testing.assert_allclose(abs(lw), 1.0, rtol=1e-10, atol=0)
    np.testing.assert_allclose(r.phase_margin_deg, 180 + math.degrees(np.angle(lw)), rtol=1e-9,
                               atol=0)
    # |L| = 1 is a crossing: above 1 just below wc, below 1 just above
    assert abs(_loop_gain(m, r.preamp_gain, r.preamp_t1, r.preamp_t2, 0.9 * wc)) > 1
    assert abs(_loop_gain(m, r.preamp_gain, r.preamp_t1, r.preamp_t2, 1.1 * wc)) < 1
    # the symmetric optimum gives atan((a^2 - 1) / 2a); the current loop takes a little
    a = TARGETS[targets].symmetric_optimum_a
    ideal = math.degrees(math.atan((a * a - 1) / (2 * a)))
    assert ideal - 5 < r.phase_margin_deg < ideal


def test_default_gain_hand_crossover():
    # with the rounded YAML numbers the crossover is still at 50 Hz to 0.1 %
    m = Machine.default()
    pre = m['drive.preamplifier']
    np.testing.assert_allclose(abs(_loop_gain(m, pre.gain, pre.t1, pre.t2, 2 * math.pi * 50)),
                               1.0, rtol=1e-3, atol=0)


@pytest.mark.parametrize('machine', list(MACHINES))
@pytest.mark.parametrize('targets', list(TARGETS))
def test_linear_rise_time_equals_target(machine, targets):
    m, r = _tuned(machine, targets)
    np.testing.assert_allclose(r.position_gain, _kv_from_pot(m, r.pot_setting), rtol=1e-12,
                               atol=0)
    t, v = _slide_speed(m, r.preamp_gain, r.preamp_t1, r.preamp_t2, r.position_gain)
    peak = m['controller.demand'].peak_velocity
    target = TARGETS[targets].target_rise_time
    np.testing.assert_allclose(_rise(t, v, peak), target, rtol=1e-6, atol=0)
    np.testing.assert_allclose(r.rise_time, target, rtol=1e-6, atol=0)
    # the smallest such gain: 1 % less gain misses the target
    t, v = _slide_speed(m, r.preamp_gain, r.preamp_t1, r.preamp_t2, 0.99 * r.position_gain)
    assert _rise(t, v, peak) > target
    # no overshoot of the demanded speed
    assert v.max() <= peak


def test_default_yaml_gains_meet_the_paper():
    # the shipped (rounded) gains: rise 0.08 s to 0.1 %, so well under the paper's 0.1 s
    m = Machine.default()
    pre = m['drive.preamplifier']
    kv = _kv_from_pot(m, m['controller.position_controller'].pot_setting)
    np.testing.assert_allclose(kv, 28.777, rtol=1e-3, atol=0)
    t, v = _slide_speed(m, pre.gain, pre.t1, pre.t2, kv)
    np.testing.assert_allclose(_rise(t, v, m['controller.demand'].peak_velocity), 0.08,
                               rtol=1e-3, atol=0)


@pytest.mark.parametrize('machine', list(MACHINES))
@pytest.mark.parametrize('targets', list(TARGETS))
def test_dominant_closed_loop_pole_is_real(machine, targets):
    m, r = _tuned(machine, targets)
    mcl, _ = _closed_loop(m, r.preamp_gain, r.preamp_t1, r.preamp_t2, r.position_gain)
    z = np.linalg.eigvals(mcl)
    assert np.all(np.abs(z) < 1)
    dom = z[np.argmax(np.abs(z))]
    assert abs(dom.imag) < 1e-12 and dom.real > 0
    # no other pole is as slow (a real double pole or a pair would tie)
    assert np.sort(np.abs(z))[-2] < np.abs(dom) - 1e-6
    s = math.log(dom.real) / m.run.exchange_period
    np.testing.assert_allclose(r.dominant_pole.real, s, rtol=1e-8, atol=0)
    assert r.dominant_pole.imag == 0.0


@pytest.mark.parametrize('kind', ['axial', 'torsional'])
def test_a_compliant_transmission_is_refused_in_one_line(kind, tmp_path):
    """The tuning model is rigid: it says so, naming the parameter, and exits 2."""
    import subprocess
    import sys
    out = subprocess.run([sys.executable, '-m', 'axis_drive_ros.cli', 'tune', '--set',
                          f'load.compliance.kind={kind}'], capture_output=True, text=True,
                         timeout=120, cwd=tmp_path)
    assert out.returncode == 2
    line, = out.stderr.strip().splitlines()
    assert f"load.compliance.kind = '{kind}'" in line and 'rigid' in line
    assert not out.stdout
