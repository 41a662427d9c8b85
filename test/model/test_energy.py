# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Energy balance at the armature and the shaft, default trapezoid.

``int V i dt = dE_mag + dE_kin + int R i^2 dt + int b_m w^2 dt + int T w dt`` with
``E_mag = La i^2 / 2``, ``E_kin = (J_m + J_L) w^2 / 2`` (eq. 4 with Kt = Ke).  With
Kt != Ke it splits at the air gap: ``int V i = dE_mag + int R i^2 + Ke int i w`` at the
armature, ``Kt int i w = dE_kin + int b_m w^2 + int T w`` at the shaft; the balances
below are in that form and also run on a machine with Kt = 0.8 N*m/A, Ke = 0.45 V*s/rad.

On the scheduler's 1 ms samples the electrical side cannot close: the D/A holds each
command for a sample, and the preamplifier (lead T1) and the 1 kHz current loop answer
every step of that staircase within ~0.2 ms, so V (and less so i) carries a ripple at
exactly the sample rate.  Sampled at t_k it aliases to a constant bias: the trapezoidal
``int V i`` misses 7.2 % of the input energy.  The same quadrature on the reference's
samples misses the same 7.2 %, while the reference's own energy states close to 1e-11;
the bias is the sampling, not the split.  The mechanical side (``int Kt i w``) carries only
the current's ripple and closes to 0.5 % of the shaft work.
"""

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid

from axis_drive_ros.analysis.reference import simulate_reference
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate

KT_NOT_KE = ['drive.motor.torque_constant=0.8', 'drive.motor.back_emf_constant=0.45']


@pytest.fixture(scope='module')
def runs():
    m = Machine.default()
    return m, simulate_reference(m, rtol=1e-8), simulate(m)


@pytest.fixture(scope='module')
def kt_ke_runs():
    m = Machine.default().with_overrides(KT_NOT_KE)
    return m, simulate_reference(m, rtol=1e-8), simulate(m)


@pytest.fixture(params=['Kt=Ke', 'Kt!=Ke'])
def both(request):
    """The default machine's runs, and those of one with Kt != Ke."""
    return request.getfixturevalue('runs' if request.param == 'Kt=Ke' else 'kt_ke_runs')


def inertia(m):
    cp, bs, sl = m['load.coupling'], m['load.ballscrew'], m['load.slide']
    lead = bs.lead / (2 * np.pi)
    screw = (cp.driven_inertia + bs.inertia) / cp.ratio ** 2
    slide = sl.mass * lead ** 2 / cp.ratio ** 2
    physical = m['drive.motor'].rotor_inertia + cp.driving_inertia + screw + slide
    # The constant-efficiency form (eq. 6-9) divides every reflected term by eta.
    model = (m['drive.motor'].rotor_inertia + cp.driving_inertia + screw / cp.efficiency
             + slide / (cp.efficiency * bs.efficiency))
    return model, physical


def sampled(m, trace, torque):
    """Trapezoidal energy terms from 1 ms samples; ``torque[k]`` acts at t_k."""
    mot, dt = m['drive.motor'], m.run.exchange_period
    v, i, w = trace['drive.voltage'], trace['drive.current'], trace['drive.speed']

    def integral(p):
        return cumulative_trapezoid(p, dx=dt, initial=0.0)
    return dict(e_in=integral(v * i), e_r=integral(mot.resistance * i * i),
                e_b=integral(mot.viscous_friction * w * w), e_t=integral(torque * w),
                e_shaft=integral(mot.torque_constant * i * w),
                e_mag=0.5 * mot.inductance * i * i, e_kin=0.5 * inertia(m)[0] * w * w)


def load_torque(sched):
    """T(w_k): the load's non-inertial terms, at the drive's stamps."""
    return sum(sched['load.torque_' + t] for t in ('ballscrew_drag', 'slideway_friction',
                                                    'bearings'))


def test_reference_energy_balance(both):
    # Ke int i w at the armature, Kt int i w at the shaft: Kt (armature) = Ke (shaft).
    m, ref, _ = both
    kt, ke = m['drive.motor'].torque_constant, m['drive.motor'].back_emf_constant
    e = ref.outputs['energy']
    armature = e['electrical_input'] - e['magnetic'] - e['resistive_loss']
    shaft = e['kinetic'] + e['motor_viscous_loss'] + e['load_work']
    total = e['electrical_input'][-1]                    # 27.05 J (default), 15.19 J
    np.testing.assert_allclose(kt * armature - ke * shaft, 0.0, rtol=0,
                               atol=1e-6 * kt * total)   # measured 5e-12
    np.testing.assert_allclose(e['kinetic'], 0.5 * inertia(m)[0] * ref['drive.speed'] ** 2,
                               rtol=1e-12)


def test_scheduler_shaft_balance(both):
    # int Kt i w = dE_kin + int b w^2 + int T w on the 1 ms samples (T(w_k) = load terms).
    m, ref, sched = both
    torque = load_torque(sched)
    s = sampled(m, sched, torque)
    residual = s['e_shaft'] - (s['e_kin'] + s['e_b'] + s['e_t'])
    work = np.max(s['e_shaft'])                          # 32.8 J, 32.7 J
    np.testing.assert_allclose(residual, 0.0, rtol=0, atol=0.01 * work)   # measured 0.38, 0.50 %


def test_scheduler_balance_is_the_reference_sampled(runs):
    # The full balance on samples misses 7.2 % (aliased D/A ripple, module docstring); the
    # reference's samples under the same quadrature miss the same amount to < 0.1 %.
    m, ref, sched = runs
    torque = load_torque(sched)
    s, r = sampled(m, sched, torque), sampled(m, ref, ref['drive.load_torque_applied'])

    def residual(e):
        return e['e_in'] - (e['e_mag'] + e['e_kin'] + e['e_r'] + e['e_b'] + e['e_t'])
    total = ref.outputs['energy']['electrical_input'][-1]
    assert 0.05 * total < np.max(np.abs(residual(r))) < 0.1 * total   # the bias is real
    np.testing.assert_allclose(residual(s), residual(r), rtol=0,
                               atol=1e-3 * total)                  # measured 1e-4


def test_exchanged_torque_does_the_load_work(runs):
    # Work of the torque the drive actually applied (held over each step) against the
    # reference's exact int T(w) w dt: the exchange lag costs little energy.
    m, ref, sched = runs
    w, dt = sched['drive.speed'], m.run.exchange_period
    applied = sched['drive.load_torque_applied'][1:]      # held over [t_(k-1), t_k]
    work = np.concatenate([[0.0], np.cumsum(applied * 0.5 * (w[1:] + w[:-1]) * dt)])
    exact = ref.outputs['energy']['load_work']
    np.testing.assert_allclose(work, exact, rtol=0, atol=1e-3 * exact[-1])  # measured 1e-4


def test_kinetic_energy_split(runs):
    # Model kinetic energy = physical (rotor, pulleys, screw, slide M v^2 / 2) plus the
    # efficiency term (J_model - J_physical) w^2 / 2 of the constant-efficiency form.
    m, ref, _ = runs
    cp, bs, sl = m['load.coupling'], m['load.ballscrew'], m['load.slide']
    w, v = ref['drive.speed'], ref['load.slide_speed']
    w2 = w / cp.ratio
    physical = (0.5 * (m['drive.motor'].rotor_inertia + cp.driving_inertia) * w ** 2
                + 0.5 * (cp.driven_inertia + bs.inertia) * w2 ** 2 + 0.5 * sl.mass * v ** 2)
    j_model, j_physical = inertia(m)
    efficiency_term = 0.5 * (j_model - j_physical) * w ** 2
    np.testing.assert_allclose(ref.outputs['energy']['kinetic'], physical + efficiency_term,
                               rtol=1e-12, atol=1e-12)
    k = np.argmax(w)
    assert 0.015 < efficiency_term[k] / ref.outputs['energy']['kinetic'][k] < 0.025   # 1.9 %
