# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A motor whose torque constant differs from its back-EMF constant, end to end.

Every other drive in the tests has Kt = Ke (SI values of an ideal DC motor), so using one
constant for the other anywhere in the drive would pass them.  Here Kt = 0.8 N*m/A and
Ke = 0.45 V*s/rad (a motor with its EMF constant quoted in other units and converted
wrongly, or a non-ideal one); eq. 4 keeps them apart: ``La i' = V - R i - Ke w`` and
``T_m = Kt i``.  Independent truths: the literal constants, the monolithic reference
(stiff solver), the python-control model, and the armature/shaft energy balances, whose
ratio is ``Kt / Ke`` whatever the run.
"""

import numpy as np
import pytest

from axis_drive_ros.analysis import linear
from axis_drive_ros.analysis.reference import simulate_reference
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate

KT, KE = 0.8, 0.45
CONSTANTS = [f'drive.motor.torque_constant={KT}', f'drive.motor.back_emf_constant={KE}']


def kt_ke_machine(extra=()):
    return Machine.default().with_overrides(CONSTANTS + list(extra))


@pytest.fixture(scope='module')
def runs():
    m = kt_ke_machine()
    return m, simulate_reference(m, rtol=1e-8), simulate(m)


@pytest.fixture(scope='module')
def linear_runs():
    base = kt_ke_machine()
    m = base.with_overrides(linear.linear_overrides(base))
    _, v = linear.slide_speed_response(m, linear.demand_positions(m))
    return m, v, m['controller.demand'].peak_velocity


def test_the_constants_reach_the_motor():
    motor = kt_ke_machine()['drive.motor']
    assert (motor.torque_constant, motor.back_emf_constant) == (KT, KE)


@pytest.mark.parametrize('source', ['scheduler', 'reference'])
def test_motor_torque_is_kt_times_current(runs, source):
    _, ref, sched = runs
    trace = sched if source == 'scheduler' else ref
    i = trace['drive.current']
    assert np.max(np.abs(i)) > 1.0                       # the motor carries current
    np.testing.assert_allclose(trace['drive.motor_torque'], KT * i, rtol=1e-15, atol=0)


@pytest.mark.parametrize('source', ['scheduler', 'reference'])
def test_acceleration_is_the_shaft_balance(runs, source):
    # (J_m + J_L) w' = Kt i - b_m w - T_load (eq. 4), with the load torque the drive used.
    m, ref, sched = runs
    trace = sched if source == 'scheduler' else ref
    mot = m['drive.motor']
    j = mot.rotor_inertia + m.build_load().reflected_inertia
    i, w = trace['drive.current'], trace['drive.speed']
    expected = (KT * i - mot.viscous_friction * w - trace['drive.load_torque_applied']) / j
    np.testing.assert_allclose(trace['drive.acceleration'], expected, rtol=1e-12,
                               atol=1e-12 * np.max(np.abs(expected)))


def test_scheduler_matches_reference(runs):
    # As test_reference.py: slide speed within 0.1 % of the peak; the speed and current of
    # the drive itself, all at the same stamps.
    m, ref, sched = runs
    peak = m['controller.demand'].peak_velocity
    err = sched['load.slide_speed'] - ref['load.slide_speed']
    assert np.max(np.abs(err)) < 1e-3 * peak                         # measured 4.0e-4
    w_peak = np.max(np.abs(ref['drive.speed']))
    np.testing.assert_allclose(sched['drive.speed'], ref['drive.speed'], rtol=0,
                               atol=1e-3 * w_peak)                   # measured 4.0e-4
    i_peak = np.max(np.abs(ref['drive.current']))
    np.testing.assert_allclose(sched['drive.current'], ref['drive.current'], rtol=0,
                               atol=0.02 * i_peak)                   # measured 0.94 %


def test_energy_split_between_the_armature_and_the_shaft(runs):
    # Armature: int V i = La i^2/2 + int R i^2 + Ke int i w;  shaft: Kt int i w = E_kin
    # + int b w^2 + int T w.  The reference carries each term as an exact state, so the
    # two sides' ratio is Kt / Ke, with no quadrature of i w.
    _, ref, _ = runs
    e = ref.outputs['energy']
    armature = e['electrical_input'] - e['magnetic'] - e['resistive_loss']
    shaft = e['kinetic'] + e['motor_viscous_loss'] + e['load_work']
    later = armature > 0.05 * armature[-1]
    assert later.sum() > 100
    np.testing.assert_allclose(shaft[later] / armature[later], KT / KE, rtol=1e-8)  # 2e-11
    # The whole balance misses (Ke - Kt) int i w (i w sampled: measured 2e-4).
    iw = np.trapezoid(ref['drive.current'] * ref['drive.speed'], dx=ref.dt)
    total = e['electrical_input'][-1]
    residual = total - (e['magnetic'][-1] + shaft[-1] + e['resistive_loss'][-1])
    np.testing.assert_allclose(residual, (KE - KT) * iw, rtol=5e-3)


def test_scheduler_matches_python_control_model(linear_runs):
    # The linear model's blocks take Ke for the back-EMF and Kt for the torque on their
    # own (analysis/linear.py); the scheduler's exact ZOH must give the same response.
    m, v, peak = linear_runs
    sched = simulate(m)
    np.testing.assert_allclose(sched['drive.speed'] * linear.LinearAxis.from_machine(m)
                               .metres_per_rad, v, rtol=0, atol=1e-8 * peak)


def test_reference_matches_python_control_model(linear_runs):
    m, v, peak = linear_runs
    ref = simulate_reference(m, rtol=1e-8)
    np.testing.assert_allclose(ref['load.slide_speed'], v, rtol=0, atol=1e-6 * peak)


def test_python_control_plant_uses_each_constant():
    # The bare motor (unit preamplifier and bridge, no current or tacho feedback): the
    # speed per volt at DC is Kt / (R b + Kt Ke) (eq. 4 at steady state).
    axis = linear.LinearAxis.from_machine(kt_ke_machine())
    assert (axis.torque_constant, axis.back_emf_constant) == (KT, KE)
    bare = axis.replace(preamp_gain=1.0, t1=0.0, t2=0.0, t3=1.0, amp_gain=1.0,
                        current_sense_gain=0.0, tacho_gain=0.0)
    speed_per_volt = linear.plant(bare)(1e-7j)[0, 0]
    np.testing.assert_allclose(speed_per_volt, KT / (bare.resistance * bare.damping + KT * KE),
                               rtol=1e-5)
