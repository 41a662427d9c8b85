# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""LoadModule and DriveModule against hand formulas, scipy expm and a stiff ODE solver."""

import math

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp

from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.modules import LOAD_TERMS, DriveModule

GRAVITY = 9.80665

LOADS = [
    [],
    ['load.coupling.ratio=2.0', 'load.coupling.efficiency=0.9', 'load.ballscrew.lead=0.005',
     'load.ballscrew.efficiency=0.85', 'load.slide.mass=500'],
    ['load.coupling.kind=direct', 'load.coupling.ratio=1.0', 'load.coupling.efficiency=1.0',
     'load.ballscrew.efficiency=1.0', 'load.ballscrew.lead=0.02', 'load.slide.mass=200',
     'load.coupling.driving_inertia=0.0', 'load.coupling.driven_inertia=3e-4'],
    ['load.coupling.kind=gear', 'load.coupling.ratio=0.5', 'load.slide.normal_load=3000',
     'load.slide.friction_coefficient=0.05', 'load.bearings.f0=2.0'],
]


def _machine(over):
    return Machine.default().with_overrides(over)


def _load(over):
    return _machine(over).build_load()


def _hand_reflected_inertia(m):
    c, bs, sl = m['load.coupling'], m['load.ballscrew'], m['load.slide']
    i, ec, eb, r = c.ratio, c.efficiency, bs.efficiency, bs.lead / (2 * math.pi)
    return c.driving_inertia + (c.driven_inertia + bs.inertia + sl.mass * r * r / eb) / (
        i * i * ec)


def _outputs(load, theta, w, alpha):
    # By name; rigid: a compliant transmission's far side (second_*) moves with the motor.
    motion = {'angle': theta, 'speed': w, 'acceleration': alpha}
    u = {n: motion[n.split('_', 1)[1]] if n.split('_', 1)[1] in motion else load.DEFAULTS[n]
         for n in load.input_names()}
    return dict(zip(load.output_names(), load.update(0, None, tuple(u.values()))))


@pytest.mark.parametrize('over', LOADS)
def test_reflected_inertia_hand_formula(over):
    m = _machine(over)
    load = m.build_load()
    y = _outputs(load, 0.0, 0.0, 0.0)
    np.testing.assert_allclose(y['reflected_inertia'], _hand_reflected_inertia(m), rtol=1e-13,
                               atol=0)
    np.testing.assert_allclose(load.reflected_inertia, _hand_reflected_inertia(m), rtol=1e-13,
                               atol=0)


def test_default_reflected_inertia_number():
    # 1.4e-4 + (6.6e-4 + 8.1e-4 + 300 (0.01 / 2 pi)^2 / 0.9) / (1.5^2 * 0.96)
    jl = 1.4e-4 + (6.6e-4 + 8.1e-4 + 300 * (0.01 / (2 * math.pi)) ** 2 / 0.9) / (2.25 * 0.96)
    np.testing.assert_allclose(_load([]).reflected_inertia, jl, rtol=1e-14, atol=0)
    np.testing.assert_allclose(jl, 1.2114e-3, rtol=1e-4, atol=0)


STATES = [(0.0, 0.0, 0.0), (12.3, 150.0, 800.0), (-4.0, -80.0, 2500.0), (0.7, 0.2, -300.0),
          (1e3, 1e-4, 0.0)]


def _hand_terms(m, w, alpha):
    """The seven eq. 5-10 reaction torques at the motor shaft, from the paper's formulas."""
    c, bs, sl, be = m['load.coupling'], m['load.ballscrew'], m['load.slide'], m['load.bearings']
    i, ec, eb = c.ratio, c.efficiency, bs.efficiency
    r = bs.lead / (2 * math.pi)
    w2, a2 = w / i, alpha / i
    v, a = w2 * r, a2 * r
    to_motor = 1 / (i * ec)
    # Stribeck curve with F_C = mu (M g + N) + seal drag
    f_c = sl.friction_coefficient * (sl.mass * GRAVITY + sl.normal_load) + sl.seal_drag
    f_brk = sl.breakaway_ratio * f_c
    x = v / sl.stribeck_velocity
    friction = (math.sqrt(2 * math.e) * (f_brk - f_c) * math.exp(-x * x) * x
                + f_c * math.tanh(v / sl.coulomb_velocity) + sl.viscous_friction * v)
    # Palmgren bearings, n in rpm, N*mm -> N*m
    nu_n = be.viscosity * abs(w2) * 60 / (2 * math.pi)
    dm3 = be.pitch_diameter ** 3
    m0 = 160e-7 * be.f0 * dm3 if nu_n < 2000 else 1e-7 * be.f0 * nu_n ** (2 / 3) * dm3
    m1 = be.mu1 * be.f1 * be.axial_load * be.pitch_diameter / 2
    bearing = (m0 + m1) * 1e-3 * math.tanh(w2 / be.smoothing_speed)
    drag = bs.preload_drag * math.tanh(w2 / bs.smoothing_speed) + bs.viscous_drag * w2
    return {
        'driving_pulley': c.driving_inertia * alpha,
        'driven_pulley': c.driven_inertia * a2 * to_motor,
        'ballscrew_inertia': bs.inertia * a2 * to_motor,
        'ballscrew_drag': drag * to_motor,
        'slide_inertia': r * sl.mass * a / eb * to_motor,
        'slideway_friction': r * friction / eb * to_motor,
        'bearings': bearing * to_motor,
    }, sl.mass * a + friction


NON_INERTIAL = ('ballscrew_drag', 'slideway_friction', 'bearings')


def _hand_non_inertial(m, w):
    terms, _ = _hand_terms(m, w, 0.0)
    return sum(terms[t] for t in NON_INERTIAL)


@pytest.mark.parametrize('over', LOADS)
@pytest.mark.parametrize('theta, w, alpha', STATES)
def test_reaction_is_sum_of_terms_and_forces_scale(over, theta, w, alpha):
    m = _machine(over)
    load = m.build_load()
    y = _outputs(load, theta, w, alpha)
    torques = np.array([y['torque_' + t] for t in LOAD_TERMS])
    forces = np.array([y['force_' + t] for t in LOAD_TERMS])
    scale = max(1.0, np.abs(torques).max())
    np.testing.assert_allclose(y['reaction_torque'], torques.sum(), rtol=1e-13,
                               atol=1e-15 * scale)
    c, bs = m['load.coupling'], m['load.ballscrew']
    f_per_t = c.ratio * c.efficiency * bs.efficiency * 2 * math.pi / bs.lead
    np.testing.assert_allclose(forces, torques * f_per_t, rtol=1e-13, atol=1e-12)
    # inertial part J_L alpha, the rest the non-inertial torque at the motion it was sent
    np.testing.assert_allclose(y['reaction_torque'],
                               _hand_reflected_inertia(m) * alpha + _hand_non_inertial(m, w),
                               rtol=1e-12, atol=1e-12 * scale)


@pytest.mark.parametrize('over', LOADS)
@pytest.mark.parametrize('theta, w, alpha', STATES)
def test_each_term_by_hand(over, theta, w, alpha):
    m = _machine(over)
    y = _outputs(m.build_load(), theta, w, alpha)
    expected, slide_force = _hand_terms(m, w, alpha)
    for term, value in expected.items():
        np.testing.assert_allclose(y['torque_' + term], value, rtol=1e-12, atol=1e-15,
                                   err_msg=term)
    i, bs = m['load.coupling'].ratio, m['load.ballscrew']
    np.testing.assert_allclose(y['slide_force'], slide_force, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(y['slide_speed'], w * bs.lead / (2 * math.pi * i), rtol=1e-14,
                               atol=0)
    np.testing.assert_allclose(y['slide_position'], theta * bs.lead / (2 * math.pi * i),
                               rtol=1e-14, atol=0)
    np.testing.assert_allclose(y['slide_acceleration'], alpha * bs.lead / (2 * math.pi * i),
                               rtol=1e-14, atol=0)
    np.testing.assert_allclose(y['motor_angle_per_metre'], 2 * math.pi * i / bs.lead,
                               rtol=1e-14, atol=0)


@pytest.mark.parametrize('over', LOADS)
@pytest.mark.parametrize('theta, w, alpha', STATES)
def test_published_torque_is_linearised_at_predicted_speed(over, theta, w, alpha):
    # The motion sent at step k is that of step k - 1 and the torque is applied over
    # [t_k, t_k+1], so the load linearises about w_ref = w + 2 dt alpha (modules.py).
    m = _machine(over)
    y = _outputs(m.build_load(), theta, w, alpha)
    w_ref = w + 2 * m.run.exchange_period * alpha
    np.testing.assert_allclose(y['reference_speed'], w_ref, rtol=1e-15, atol=0)
    np.testing.assert_allclose(y['load_torque'], _hand_non_inertial(m, w_ref), rtol=1e-12,
                               atol=1e-15)
    h = 1e-7 * max(1.0, abs(w_ref))
    fd = (_hand_non_inertial(m, w_ref + h) - _hand_non_inertial(m, w_ref - h)) / (2 * h)
    np.testing.assert_allclose(y['load_torque_slope'], fd, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize('over', LOADS)
@pytest.mark.parametrize('w', [-200.0, -3.0, -0.4, -0.05, 0.0, 0.02, 0.3, 1.1, 5.0, 60.0, 400.0])
def test_non_inertial_slope_is_derivative(over, w):
    load = _load(over)
    _, slope, _ = load.non_inertial_torque(w)
    h = 1e-7
    fd = (_outputs(load, 0.0, w + h, 0.0)['load_torque']
          - _outputs(load, 0.0, w - h, 0.0)['load_torque']) / (2 * h)
    np.testing.assert_allclose(slope, fd, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(_outputs(load, 0.0, w, 0.0)['load_torque_slope'], slope,
                               rtol=1e-15, atol=0)


@pytest.mark.parametrize('over', LOADS)
def test_non_inertial_torque_parts(over):
    load = _load(over)
    for w in (-50.0, 0.0, 0.01, 3.0):
        total, _, parts = load.non_inertial_torque(w)
        y = _outputs(load, 0.0, w, 0.0)
        np.testing.assert_allclose(parts, [y['torque_ballscrew_drag'],
                                           y['torque_slideway_friction'], y['torque_bearings']],
                                   rtol=1e-15, atol=0)
        np.testing.assert_allclose(total, sum(parts), rtol=1e-14, atol=1e-300)


def test_load_initial_state_is_at_rest():
    load = _load([])
    y = dict(zip(load.output_names(), load.initial_state()))
    assert y['reaction_torque'] == 0.0
    assert y['slide_position'] == 0.0 and y['slide_speed'] == 0.0
    assert len(load.initial_state()) == len(load.OUTPUTS)


# DriveModule ----------------------------------------------------------------------------

DRIVES = [
    [],
    ['drive.motor.resistance=1.2', 'drive.motor.inductance=0.006',
     'drive.motor.torque_constant=0.9', 'drive.motor.back_emf_constant=0.55',
     'drive.amplifier.current_loop_scaling=0.4',
     'drive.preamplifier.t3=50.0', 'drive.tachometer.gain=0.05'],
    ['drive.preamplifier.gain=2e5', 'drive.preamplifier.t1=0.02', 'drive.preamplifier.t2=300',
     'drive.amplifier.bridge_voltage=300', 'drive.amplifier.current_sense_gain=1.0',
     'drive.amplifier.current_limit=12', 'drive.motor.viscous_friction=0.0',
     'run.exchange_period=0.002', 'run.internal_step=0.0002'],
]


def _hand_system(m, jl, mode=(0, 0)):
    """z' = A z + B [u_c, T, 1] written from eqs. 2-4, z = [p1, p2, i, w, theta]."""
    pp, ap, mp = m['drive.preamplifier'], m['drive.amplifier'], m['drive.motor']
    kt = m['drive.tachometer'].gain
    g = ap.bridge_voltage * ap.current_loop_scaling
    j = mp.rotor_inertia + jl
    a = np.zeros((5, 5))
    b = np.zeros((5, 3))
    a[0, 1] = 1.0
    a[1, :] = [-pp.t3, -pp.t2, 0.0, -kt, 0.0]
    b[1, 0] = 1.0
    # armature voltage V = cv . z + dv
    cv, dv = np.zeros(5), 0.0
    if mode[1]:
        dv = mode[1] * ap.bridge_voltage
    elif mode[0]:
        cv[2] = -g * ap.current_sense_gain
        dv = mode[0] * g * ap.current_sense_gain * ap.current_limit
    else:
        cv[:3] = [g * pp.gain, g * pp.gain * pp.t1, -g * ap.current_sense_gain]
    a[2, :] = cv / mp.inductance
    a[2, 2] -= mp.resistance / mp.inductance
    a[2, 3] -= mp.back_emf_constant / mp.inductance
    b[2, 2] = dv / mp.inductance
    a[3, 2] = mp.torque_constant / j
    a[3, 3] = -mp.viscous_friction / j
    b[3, 1] = -1.0 / j
    a[4, 3] = 1.0
    return a, b


def _scipy_zoh(a, b, h):
    n, k = b.shape
    aug = np.zeros((n + k, n + k))
    aug[:n, :n], aug[:n, n:] = a, b
    e = scipy.linalg.expm(aug * h)
    return e[:n, :n], e[:n, n:]


def _assert_zoh(actual, phi, gamma, z, u, rtol):
    """actual == phi z + gamma u, to rtol of the magnitudes summed in each component."""
    ref = phi @ z + gamma @ u
    scale = np.abs(phi) @ np.abs(z) + np.abs(gamma) @ np.abs(u)
    for j in range(len(ref)):
        np.testing.assert_allclose(actual[j], ref[j], rtol=0, atol=rtol * scale[j] + 1e-300,
                                   err_msg=f'state {j}')


def _linear_state(m, scale=1.0):
    """A state well inside the linear range of the amplifier."""
    pp = m['drive.preamplifier']
    return np.array([2e-6 / pp.gain * 1e6, 1e-6 / pp.gain * 1e6, 0.5, 20.0, 3.0]) * scale


@pytest.mark.parametrize('over', DRIVES)
@pytest.mark.parametrize('mode', [(0, 0), (1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (-1, -1)])
def test_linear_system_matches_hand_equations(over, mode):
    m = _machine(over)
    drive = m.build_drive()
    jl = m.build_load().reflected_inertia
    a, b = drive.linear_system(jl, mode)
    ha, hb = _hand_system(m, jl, mode)
    np.testing.assert_allclose(a, ha, rtol=1e-13, atol=1e-12)
    np.testing.assert_allclose(b, hb, rtol=1e-13, atol=1e-12)


@pytest.mark.parametrize('over', DRIVES)
@pytest.mark.parametrize('command, torque', [(0.1, 0.0), (-0.05, 0.4), (0.0, -1.0)])
def test_drive_linear_step_is_exact_zoh(over, command, torque):
    m = _machine(over)
    drive = m.build_drive()
    jl = m.build_load().reflected_inertia
    z = _linear_state(m)
    assert drive.mode(*z[:3]) == (0, 0)
    x1 = drive.update(0, (*z, 0.0, jl), (command, torque, 0.0, 7.0, jl))
    phi, gamma = _scipy_zoh(*_hand_system(m, jl), m.run.exchange_period)
    ref = phi @ z + gamma @ [command, torque, 1.0]
    assert drive.mode(*ref[:3]) == (0, 0)
    _assert_zoh(x1[:5], phi, gamma, z, [command, torque, 1.0], 1e-12)
    np.testing.assert_allclose(x1[5], torque, rtol=1e-15, atol=0)
    assert x1[6] == jl


# Regression (found by these tests, fixed since): linalg.expm picks the number of squarings
# from the 1-norm of the unbalanced matrix (1.5e7 for the drive: 25 squarings), so rounding
# is amplified ~2^25: the drive ZOH is only good to ~3e-9 relative


@pytest.mark.parametrize('over', DRIVES)
def test_drive_linear_step_to_rounding(over):
    m = _machine(over)
    drive = m.build_drive()
    jl = m.build_load().reflected_inertia
    z = _linear_state(m)
    x1 = drive.update(0, (*z, 0.0, jl), (0.1, 0.2, 0.0, 0.0, jl))
    phi, gamma = _scipy_zoh(*_hand_system(m, jl), m.run.exchange_period)
    _assert_zoh(x1[:5], phi, gamma, z, [0.1, 0.2, 1.0], 1e-12)


@pytest.mark.parametrize('over', DRIVES)
@pytest.mark.parametrize('slope, w_ref', [(0.05, 20.0), (2.0, 0.0), (40.0, -3.0)])
def test_drive_implicit_load_slope(over, slope, w_ref):
    m = _machine(over)
    drive = m.build_drive()
    jl = m.build_load().reflected_inertia
    z = _linear_state(m, 0.2)
    command, torque = 0.02, 0.3
    x1 = drive.update(0, (*z, 0.0, jl), (command, torque, slope, w_ref, jl))
    w1 = x1[3]
    phi, gamma = _scipy_zoh(*_hand_system(m, jl), m.run.exchange_period)
    # z1 = Phi z + Gamma [u_c, T(w_ref) + D (w1 - w_ref), 1], the applied torque held over dt
    applied = torque + slope * (w1 - w_ref)
    _assert_zoh(x1[:5], phi, gamma, z, [command, applied, 1.0], 1e-12)
    np.testing.assert_allclose(x1[5], applied, rtol=1e-12, atol=1e-14)
    # closed form of the implicit relation for w1
    pred = phi @ z + gamma @ [command, torque - slope * w_ref, 1.0]
    np.testing.assert_allclose(w1, pred[3] / (1 - gamma[3, 1] * slope), rtol=1e-11, atol=1e-14)
    # a positive slope damps: the end speed differs from the explicit one
    explicit = drive.update(0, (*z, 0.0, jl), (command, torque, 0.0, w_ref, jl))[3]
    assert abs(w1 - explicit) > 1e-9 * slope


@pytest.mark.parametrize('over', DRIVES)
def test_drive_negative_slope_is_ignored(over):
    m = _machine(over)
    drive = m.build_drive()
    jl = m.build_load().reflected_inertia
    z = _linear_state(m, 0.5)
    x1 = drive.update(0, (*z, 0.0, jl), (0.03, 0.2, -50.0, 10.0, jl))
    phi, gamma = _scipy_zoh(*_hand_system(m, jl), m.run.exchange_period)
    _assert_zoh(x1[:5], phi, gamma, z, [0.03, 0.2, 1.0], 1e-12)
    np.testing.assert_allclose(x1[5], 0.2, rtol=1e-15, atol=0)


@pytest.mark.parametrize('over', DRIVES)
def test_drive_mode_detection(over):
    m = _machine(over)
    drive = m.build_drive()
    pp, ap = m['drive.preamplifier'], m['drive.amplifier']
    g = ap.bridge_voltage * ap.current_loop_scaling
    lim = ap.current_sense_gain * ap.current_limit

    def state_for(demand, current):
        return demand / pp.gain, 0.0, current

    def expected(demand, current):
        mi = int(np.sign(demand)) if abs(demand) > lim else 0
        v = g * (np.clip(demand, -lim, lim) - ap.current_sense_gain * current)
        return mi, int(np.sign(v)) if abs(v) > ap.bridge_voltage else 0

    i_lim = ap.current_limit
    cases = [(0.0, 0.0), (0.5 * lim, 0.5 * i_lim), (10 * lim, 0.99 * i_lim),
             (-10 * lim, -0.99 * i_lim), (10 * lim, 0.0), (-10 * lim, 0.0),
             (10 * lim, 3 * i_lim), (-10 * lim, -3 * i_lim), (0.0, 10 * i_lim),
             (0.99 * lim, 0.0), (-0.99 * lim, 0.0)]
    seen = set()
    for demand, current in cases:
        mode = expected(demand, current)
        seen.add(mode)
        assert drive.mode(*state_for(demand, current)) == mode, (demand, current)
    assert len(seen) >= 6
    # demand through the T1 p2 term, too
    assert drive.mode(0.0, 2 * lim / (pp.gain * pp.t1), 0.0)[0] == 1


def _nonlinear_rhs(m, jl, command, torque):
    pp, ap, mp = m['drive.preamplifier'], m['drive.amplifier'], m['drive.motor']
    kt = m['drive.tachometer'].gain
    g = ap.bridge_voltage * ap.current_loop_scaling
    lim = ap.current_sense_gain * ap.current_limit

    def rhs(_, z):
        p1, p2, i, w, _th = z
        demand = min(max(pp.gain * (p1 + pp.t1 * p2), -lim), lim)
        v = min(max(g * (demand - ap.current_sense_gain * i), -ap.bridge_voltage),
                ap.bridge_voltage)
        return [p2, -pp.t3 * p1 - pp.t2 * p2 + command - kt * w,
                (v - mp.resistance * i - mp.back_emf_constant * w) / mp.inductance,
                (mp.torque_constant * i - mp.viscous_friction * w - torque)
                / (mp.rotor_inertia + jl), w]
    return rhs


def _run_drive(m, command, torque, steps, substeps=None):
    d = m.build_drive()
    if substeps is not None:
        d = DriveModule(d.preamp, d.amp, d.motor, d.tacho, d.encoder, d.dt, substeps)
    jl = m.build_load().reflected_inertia
    x = d.initial_state()
    xs, ys = [x[:5]], []
    for k in range(steps):
        ys.append(dict(zip(d.output_names(), d.output(k, x))))
        x = d.update(k, x, (command, torque, 0.0, 0.0, jl))
        xs.append(x[:5])
    return np.array(xs), ys


def _reference(m, command, torque, steps):
    jl = m.build_load().reflected_inertia
    dt = m.run.exchange_period
    sol = solve_ivp(_nonlinear_rhs(m, jl, command, torque), (0.0, steps * dt), np.zeros(5),
                    method='LSODA', rtol=1e-10, atol=1e-12, max_step=dt / 40,
                    t_eval=np.arange(steps + 1) * dt)
    assert sol.success
    return sol.y.T


def _assert_columns_close(xs, ref, rtol):
    for col, name in ((2, 'current'), (3, 'speed'), (4, 'angle'), (0, 'p1'), (1, 'p2')):
        np.testing.assert_allclose(xs[:, col], ref[:, col], rtol=0,
                                   atol=rtol * np.abs(ref[:, col]).max(), err_msg=name)


@pytest.mark.parametrize('over', DRIVES[:2])
@pytest.mark.parametrize('command', [10.0, -10.0])
def test_drive_saturated_steps_match_stiff_solver(over, command):
    # Full D/A command from rest: current limit, with a voltage-limited start.  Fine
    # substeps (10 us) resolve the mode changes; the reference is the nonlinear ODE with
    # the clamps written out by hand.
    m = _machine(over)
    ap = m['drive.amplifier']
    xs, ys = _run_drive(m, command, 0.5, 12, substeps=1000)
    _assert_columns_close(xs, _reference(m, command, 0.5, 12), 1e-5)
    lim = ap.current_sense_gain * ap.current_limit
    assert sum(abs(abs(y['current_demand']) - lim) < 1e-12 for y in ys) >= 10
    for y in ys:
        assert abs(y['voltage']) <= ap.bridge_voltage
        assert abs(y['current_demand']) <= lim * (1 + 1e-15)
    assert np.abs(xs[:, 2]).max() <= ap.current_limit
    assert np.abs(xs[:, 2]).max() > 0.9 * ap.current_limit


@pytest.mark.parametrize('over', [[], ['drive.motor.back_emf_constant=0.45']],
                         ids=['Kt=Ke', 'Kt!=Ke'])
@pytest.mark.parametrize('command', [1e3, -1e3])
def test_drive_voltage_limited_speed(command, over):
    # A huge command keeps the preamplifier saturated; at speed the back-EMF takes the
    # bridge into the voltage limit, and the speed settles where Kbr = R i + Ke w and
    # Kt i = b w + T:  w = (Kt Kbr - R T) / (R b + Kt Ke).
    m = _machine(over)
    ap, mp = m['drive.amplifier'], m['drive.motor']
    torque = 0.5 * np.sign(command)
    steps = 250
    xs, ys = _run_drive(m, command, torque, steps, substeps=100)
    sign = np.sign(command)
    w_ss = sign * (mp.torque_constant * ap.bridge_voltage - mp.resistance * abs(torque)) / (
        mp.resistance * mp.viscous_friction + mp.torque_constant * mp.back_emf_constant)
    np.testing.assert_allclose(xs[-1, 3], w_ss, rtol=1e-4, atol=0)
    np.testing.assert_allclose(ys[-1]['voltage'], sign * ap.bridge_voltage, rtol=1e-15, atol=0)
    assert sum(abs(y['voltage']) == ap.bridge_voltage for y in ys) > steps // 2
    assert np.abs(xs[:, 2]).max() <= ap.current_limit


# Regression (found by these tests, fixed since): DriveModule.update holds each substep in
# the mode found at its start; a substep that starts linear and saturates part-way is
# integrated with the unclamped voltage (|V| >> Kbr), so the current overshoots the limit


@pytest.mark.parametrize('command', [1e3, -1e3])
def test_drive_huge_command_respects_current_limit(command):
    # Default substeps (0.1 ms): from rest the first substep is taken in linear mode and
    # ends at i = 557 A, 19 times the 30 A limit (the exact solution never exceeds 29.1 A).
    m = _machine([])
    xs, _ = _run_drive(m, command, 0.5, 20)
    assert np.abs(xs[:, 2]).max() <= m['drive.amplifier'].current_limit
    _assert_columns_close(xs, _reference(m, command, 0.5, 20), 1e-3)


@pytest.mark.parametrize('over', DRIVES[:2])
@pytest.mark.parametrize('command', [10.0, -10.0])
def test_drive_default_substeps_full_command_from_rest(over, command):
    # The same start with the full +-10 V D/A command: after the first step the current is
    # 24.3 A against 22.3 A exact for DRIVES[1] (+9 %), 28.96 A against 28.91 A for the
    # default drive; splitting a substep whose end mode differs from its start mode brings
    # every state to within 1e-6 of the reference.
    m = _machine(over)
    xs, _ = _run_drive(m, command, 0.5, 12)
    _assert_columns_close(xs, _reference(m, command, 0.5, 12), 1e-3)


def _one_substep(command):
    """A drive stepped once at h = internal_step with one substep, from rest, and the
    bound Kbr / R (1 - e^(-h R/La)) that |V| <= Kbr puts on its current (the back-EMF
    only lowers it)."""
    m = _machine([])
    d0 = m.build_drive()
    ap, mp = m['drive.amplifier'], m['drive.motor']
    h = m.run.internal_step
    jl = m.build_load().reflected_inertia
    bound = ap.bridge_voltage / mp.resistance * -math.expm1(-h * mp.resistance / mp.inductance)
    d = DriveModule(d0.preamp, d0.amp, d0.motor, d0.tacho, d0.encoder, h, 1)
    return d, d.update(0, d.initial_state(), (command, 0.0, 0.0, 0.0, jl)), bound


def test_drive_single_substep_voltage_bound():
    # a command small enough to stay linear: the bound holds and is not tight
    d, x1, bound = _one_substep(0.5)
    assert d.mode(*x1[:3]) == (0, 0)
    assert 0.0 < x1[2] < bound


@pytest.mark.parametrize('command', [10.0, 1e3])
def test_drive_single_saturating_substep_voltage_bound(command):
    # i(h) = 5.57 A (10 V) and 557 A (1e3 V) against the bound 4.96 A without the clamp.
    d, x1, bound = _one_substep(command)
    assert d.mode(*x1[:3]) != (0, 0)
    assert x1[2] <= bound


@pytest.mark.parametrize('over', DRIVES)
def test_drive_outputs_by_hand(over):
    m = _machine(over)
    drive = m.build_drive()
    jl = m.build_load().reflected_inertia
    pp, ap, mp = m['drive.preamplifier'], m['drive.amplifier'], m['drive.motor']
    n = m['drive.encoder'].counts_per_rev
    p1, p2, i, w, theta, t_app = 1e-7, 2e-6, 3.0, 40.0, 1.234, 0.8
    y = dict(zip(drive.output_names(), drive.output(0, (p1, p2, i, w, theta, t_app, jl))))
    demand = pp.gain * (p1 + pp.t1 * p2)
    np.testing.assert_allclose(y['current_demand'], demand, rtol=1e-14, atol=0)
    np.testing.assert_allclose(y['motor_torque'], mp.torque_constant * i, rtol=1e-15, atol=0)
    np.testing.assert_allclose(y['acceleration'], (mp.torque_constant * i
                                                   - mp.viscous_friction * w - t_app)
                               / (mp.rotor_inertia + jl), rtol=1e-13, atol=0)
    np.testing.assert_allclose(y['tacho_voltage'], m['drive.tachometer'].gain * w, rtol=1e-15,
                               atol=0)
    assert y['encoder_count'] == math.floor(theta * n / (2 * math.pi))
    np.testing.assert_allclose(y['voltage'], np.clip(ap.bridge_voltage * ap.current_loop_scaling
                                                     * (demand - ap.current_sense_gain * i),
                                                     -ap.bridge_voltage, ap.bridge_voltage),
                               rtol=1e-13, atol=1e-12)
    assert (y['angle'], y['speed'], y['current'], y['load_torque_applied']) == (theta, w, i, t_app)
