# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Each component against hand formulas, scipy transfer functions and ODE solutions."""

import math

import numpy as np
import pytest
import scipy.signal
from scipy.integrate import solve_ivp

from axis_drive_ros.model.amplifier import Amplifier, AmplifierParams
from axis_drive_ros.model.ballscrew import Ballscrew, BallscrewParams
from axis_drive_ros.model.bearings import BearingParams, SupportBearings
from axis_drive_ros.model.controller import PositionController, PositionControllerParams
from axis_drive_ros.model.coupling import Coupling, CouplingParams
from axis_drive_ros.model.friction import stribeck
from axis_drive_ros.model.motor import DCMotor, MotorParams
from axis_drive_ros.model.params import ParameterError
from axis_drive_ros.model.preamplifier import Preamplifier, PreamplifierParams
from axis_drive_ros.model.sensors import Encoder, EncoderParams, Tachometer, TachometerParams
from axis_drive_ros.model.slide import Slide, SlideParams

# Controller, eq. 1 -----------------------------------------------------------------------

CONTROLLERS = [
    dict(),
    dict(dac_gain=1e-3, dac_scaling=2.0, pot_setting=3.0, dac_limit=5.0),
    dict(dac_gain=0.5, dac_scaling=0.1, pot_setting=100.0, dac_limit=12.0),
]


@pytest.mark.parametrize('over', CONTROLLERS)
def test_controller_gain_and_clip(over):
    p = PositionControllerParams(**over)
    c = PositionController(p)
    g = p.dac_gain * p.dac_scaling * p.pot_setting
    lim = p.dac_limit
    inside = np.linspace(-0.999, 0.999, 41) * lim / g
    np.testing.assert_allclose([c.command(e) for e in inside], g * inside, rtol=1e-14, atol=0)
    for e in (1.001 * lim / g, 10 * lim / g, 1e12):
        assert c.command(e) == lim
        assert c.command(-e) == -lim
    assert c.command(0.0) == 0.0


def test_controller_default_gain_hand_value():
    # 10 V / 32768 counts * 1 * 5.629 = 1.71783e-3 V per count of position error
    c = PositionController(PositionControllerParams())
    np.testing.assert_allclose(c.command(100.0), 100 * 10.0 / 32768 * 5.629, rtol=1e-14, atol=0)


# Preamplifier, eq. 2 ---------------------------------------------------------------------

PREAMPS = [
    (1.0, 0.01, 100.0, 0.0),
    (1.177e6, 9.549e-3, 942.5, 0.0),
    (2.0, 0.05, 30.0, 200.0),
    (1e3, 1e-3, 942.5, 1e4),
    (0.5, 0.0, 10.0, 25.0),
    (5.0, 0.2, 1.0, 100.0),   # lightly damped: zeta = 0.05
]


@pytest.mark.parametrize('k, t1, t2, t3', PREAMPS)
def test_preamp_step_matches_transfer_function(k, t1, t2, t3):
    pre = Preamplifier(PreamplifierParams(gain=k, t1=t1, t2=t2, t3=t3))
    t_end = 10.0 / max(min(t2, 1e3), math.sqrt(t3) if t3 else 1.0)
    t = np.linspace(0.0, t_end, 401)
    sol = solve_ivp(lambda _, x: pre.derivatives(x, 1.0), (0.0, t_end), [0.0, 0.0],
                    method='DOP853', t_eval=t, rtol=1e-11, atol=1e-14)
    y = np.array([pre.output(x) for x in sol.y.T])
    # K (1 + s T1) / (s^2 + s T2 + T3), coefficients straight from eq. 2
    num = [k * t1, k] if t1 else [k]
    _, ref = scipy.signal.step((num, [1.0, t2, t3]), T=t)
    np.testing.assert_allclose(y, ref, rtol=1e-6, atol=1e-8 * np.abs(ref).max())


@pytest.mark.parametrize('k, t1, t2', [(1.0, 0.01, 100.0), (1.177e6, 9.549e-3, 942.5),
                                       (3.0, 0.0, 7.0)])
def test_preamp_step_closed_form_t3_zero(k, t1, t2):
    # K (1 + s T1) / (s (s + a)) step: K [t / a - (1 - e^-at) / a^2 + T1 (1 - e^-at) / a]
    pre = Preamplifier(PreamplifierParams(gain=k, t1=t1, t2=t2, t3=0.0))
    t = np.linspace(0.0, 20.0 / t2, 101)
    _, _, x = scipy.signal.lsim(pre.state_space(), np.ones_like(t), t, interp=False)
    a = t2
    e = -np.expm1(-a * t)
    ref = k * (t / a - e / a ** 2 + t1 * e / a)
    np.testing.assert_allclose([pre.output(xi) for xi in x], ref, rtol=1e-8,
                               atol=1e-12 * np.abs(ref).max())


@pytest.mark.parametrize('k, t1, t2, t3', PREAMPS)
def test_preamp_state_space_transfer_function(k, t1, t2, t3):
    a, b, c, d = Preamplifier(PreamplifierParams(gain=k, t1=t1, t2=t2, t3=t3)).state_space()
    num, den = scipy.signal.ss2tf(a, b, c, d)
    np.testing.assert_allclose(den, [1.0, t2, t3], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(num[0], [0.0, k * t1, k], rtol=1e-12, atol=1e-12 * k)


@pytest.mark.parametrize('k, t1, t2, t3', PREAMPS)
def test_preamp_state_space_consistent_with_derivatives(k, t1, t2, t3):
    pre = Preamplifier(PreamplifierParams(gain=k, t1=t1, t2=t2, t3=t3))
    a, b, c, d = pre.state_space()
    rng = np.random.default_rng(11)
    for _ in range(20):
        x, e = rng.standard_normal(2) * 10.0, rng.standard_normal() * 5.0
        np.testing.assert_allclose(pre.derivatives(x, e), a @ x + b[:, 0] * e, rtol=1e-13,
                                   atol=1e-12)
        np.testing.assert_allclose(pre.output(x), (c @ x + d[:, 0] * e)[0], rtol=1e-13,
                                   atol=1e-12)
        # and the canonical form written out by hand
        np.testing.assert_allclose(pre.derivatives(x, e), [x[1], -t3 * x[0] - t2 * x[1] + e],
                                   rtol=1e-14, atol=1e-12)
        np.testing.assert_allclose(pre.output(x), k * (x[0] + t1 * x[1]), rtol=1e-14, atol=0)


# Amplifier, eq. 3 ------------------------------------------------------------------------

AMPS = [
    dict(),
    dict(bridge_voltage=300.0, current_loop_scaling=0.1, current_sense_gain=1.0,
         current_limit=10.0),
    dict(bridge_voltage=48.0, current_loop_scaling=2.0, current_sense_gain=0.1,
         current_limit=50.0),
]


@pytest.mark.parametrize('over', AMPS)
def test_amplifier_linear_range(over):
    p = AmplifierParams(**over)
    amp = Amplifier(p)
    kbr, kia, kcs = p.bridge_voltage, p.current_loop_scaling, p.current_sense_gain
    rng = np.random.default_rng(5)
    n = 0
    for _ in range(2000):
        u = rng.uniform(-1, 1) * kcs * p.current_limit
        i = rng.uniform(-1, 1) * p.current_limit
        v = kbr * kia * (u - kcs * i)
        if abs(v) < kbr:
            n += 1
            np.testing.assert_allclose(amp.voltage(u, i), v, rtol=1e-13, atol=1e-12)
    assert n > 50


@pytest.mark.parametrize('over', AMPS)
def test_amplifier_current_demand_clamp(over):
    p = AmplifierParams(**over)
    amp = Amplifier(p)
    kbr, kia, kcs = p.bridge_voltage, p.current_loop_scaling, p.current_sense_gain
    lim = kcs * p.current_limit
    for u in (1.0001 * lim, 3 * lim, 1e9):
        assert amp.clamped_demand(u) == pytest.approx(lim, rel=1e-15)
        assert amp.clamped_demand(-u) == pytest.approx(-lim, rel=1e-15)
        # a current close to the limit keeps the bridge out of voltage saturation
        i = p.current_limit * (1 - 0.5 / (kbr * kia * kcs * p.current_limit))
        np.testing.assert_allclose(amp.voltage(u, i), kbr * kia * (lim - kcs * i), rtol=1e-12,
                                   atol=0)
        np.testing.assert_allclose(amp.voltage(-u, -i), -kbr * kia * (lim - kcs * i),
                                   rtol=1e-12, atol=0)
    np.testing.assert_allclose(amp.clamped_demand(0.3 * lim), 0.3 * lim, rtol=1e-15, atol=0)


@pytest.mark.parametrize('over', AMPS)
def test_amplifier_voltage_clamp(over):
    p = AmplifierParams(**over)
    amp = Amplifier(p)
    kbr, kia, kcs = p.bridge_voltage, p.current_loop_scaling, p.current_sense_gain
    u_sat = 1.5 * kbr / (kbr * kia)          # would ask for 1.5 Kbr at zero current
    u = min(u_sat, kcs * p.current_limit)
    i = (u - 1.2 / kia) / kcs                 # duty 1.2 -> clamps to +Kbr
    assert amp.voltage(u, i) == kbr
    assert amp.voltage(-u, -i) == -kbr
    assert amp.voltage(0.0, 1e6) == -kbr
    assert amp.voltage(0.0, -1e6) == kbr


# Motor, eq. 4 ----------------------------------------------------------------------------

MOTORS = [
    dict(),
    dict(resistance=2.0, inductance=10e-3, torque_constant=1.2, back_emf_constant=1.2,
         rotor_inertia=1e-2, viscous_friction=5e-3),
    dict(resistance=0.2, inductance=1e-3, torque_constant=0.3, back_emf_constant=0.31,
         rotor_inertia=1e-3, viscous_friction=0.0),
]


@pytest.mark.parametrize('over', MOTORS)
@pytest.mark.parametrize('volts', [24.0, -100.0])
def test_motor_locked_rotor_current(over, volts):
    p = MotorParams(**over)
    motor = DCMotor(p)
    r, la = p.resistance, p.inductance
    tau = la / r
    t = np.array([0.0, 0.1, 0.5, 1.0, 2.0, 5.0, 20.0]) * tau
    sol = solve_ivp(lambda _, y: [motor.derivatives(np.array([y[0], 0.0, 0.0]), volts, 0.0,
                                                    0.0)[0]],
                    (0.0, t[-1]), [0.0], t_eval=t, method='DOP853', rtol=1e-12, atol=1e-12)
    ref = volts / r * -np.expm1(-t / tau)
    np.testing.assert_allclose(sol.y[0], ref, rtol=1e-8, atol=1e-10 * abs(volts / r))
    # one electrical time constant: 1 - 1/e of the steady current V/R
    np.testing.assert_allclose(sol.y[0][3], volts / r * (1 - math.exp(-1.0)), rtol=1e-8, atol=0)
    # the steady current V / R is a fixed point of di/dt with the rotor locked
    di = motor.derivatives(np.array([volts / r, 0.0, 0.0]), volts, 0.0, 0.0)[0]
    np.testing.assert_allclose(di, 0.0, rtol=0, atol=1e-12 * abs(volts) / la)


@pytest.mark.parametrize('over', MOTORS)
@pytest.mark.parametrize('load_inertia', [0.0, 4e-3])
def test_motor_no_load_speed(over, load_inertia):
    p = MotorParams(**over)
    motor = DCMotor(p)
    volts = 60.0
    kt, ke, r, b = p.torque_constant, p.back_emf_constant, p.resistance, p.viscous_friction
    w_ss = kt * volts / (r * b + kt * ke)
    i_ss = b * w_ss / kt if b else 0.0
    np.testing.assert_allclose(motor.derivatives(np.array([i_ss, w_ss, 0.0]), volts, 0.0,
                                                 load_inertia)[:2], [0.0, 0.0], rtol=0,
                               atol=1e-10)
    # transient: s^2 + (R/La + b/J) s + (R b + Kt Ke) / (La J); run 40 slowest time constants
    j, la = p.rotor_inertia + load_inertia, p.inductance
    poles = np.roots([1.0, r / la + b / j, (r * b + kt * ke) / (la * j)])
    t_end = 40 / np.abs(poles.real).min()
    sol = solve_ivp(lambda _, x: motor.derivatives([*x, 0.0], volts, 0.0, load_inertia)[:2],
                    (0.0, t_end), [0.0, 0.0], method='DOP853', rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(sol.y[1, -1], w_ss, rtol=1e-8, atol=0)
    np.testing.assert_allclose(sol.y[0, -1], i_ss, rtol=0, atol=1e-7 * volts / r)


def test_motor_no_friction_speed_is_v_over_ke():
    p = MotorParams(viscous_friction=0.0, back_emf_constant=0.75)
    motor = DCMotor(p)
    sol = solve_ivp(lambda _, x: motor.derivatives([*x, 0.0], 30.0, 0.0, 0.0)[:2], (0.0, 0.5),
                    [0.0, 0.0], method='DOP853', rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(sol.y[1, -1], 30.0 / 0.75, rtol=1e-8, atol=0)


@pytest.mark.parametrize('over', MOTORS)
def test_motor_state_space_consistent_with_derivatives(over):
    p = MotorParams(**over)
    motor = DCMotor(p)
    rng = np.random.default_rng(2)
    for _ in range(20):
        x = rng.standard_normal(3) * [10.0, 100.0, 5.0]
        volts, torque, jl = rng.uniform(-150, 150), rng.uniform(-5, 5), rng.uniform(0, 1e-2)
        a, b = motor.state_space(jl)
        np.testing.assert_allclose(motor.derivatives(x, volts, torque, jl),
                                   a @ x + b @ [volts, torque], rtol=1e-12, atol=1e-9)
        # eq. 4 and the rotor balance by hand
        hand = [(volts - p.resistance * x[0] - p.back_emf_constant * x[1]) / p.inductance,
                (p.torque_constant * x[0] - p.viscous_friction * x[1] - torque)
                / (p.rotor_inertia + jl), x[1]]
        np.testing.assert_allclose(motor.derivatives(x, volts, torque, jl), hand, rtol=1e-13,
                                   atol=1e-9)
        np.testing.assert_allclose(motor.torque(x), p.torque_constant * x[0], rtol=1e-15, atol=0)


# Sensors ---------------------------------------------------------------------------------

@pytest.mark.parametrize('n', [10000, 4096, 3600, 1, 7])
@pytest.mark.parametrize('k', [0, 1, 2, 17, 9999, 123456, -1, -2, -17, -9999, -123456])
def test_encoder_floor_around_count_boundaries(n, k):
    enc = Encoder(EncoderParams(counts_per_rev=n))
    step = 2 * math.pi / n          # angle of one count
    for frac in (1e-6, 0.25, 0.5, 0.999999):
        assert enc.count((k + frac) * step) == k
    assert enc.count((k - 1e-6) * step) == k - 1
    assert isinstance(enc.count(k * step), float)


@pytest.mark.parametrize('n', [10000, 4096, 1])
def test_encoder_at_zero_and_exact_boundaries(n):
    enc = Encoder(EncoderParams(counts_per_rev=n))
    assert enc.count(0.0) == 0.0
    assert enc.count(-0.0) == 0.0
    assert enc.count(-1e-300) == -1.0
    assert enc.count(1e-300) == 0.0
    # Exactly on a nominal boundary the count is decided by rounding at 1e-16: fl(2 pi) is
    # below 2 pi, so either side is defensible.  It must be one of the two adjacent counts.
    for turns in range(-50, 51):
        assert enc.count(turns * 2 * math.pi) in (turns * n, turns * n - 1)


@pytest.mark.parametrize('n', [10000, 4096])
def test_encoder_unquantised(n):
    enc = Encoder(EncoderParams(counts_per_rev=n, quantised=False))
    for angle in (0.0, 1e-5, 0.1234, -0.5, 2 * math.pi, -17.3):
        np.testing.assert_allclose(enc.count(angle), angle * n / (2 * math.pi), rtol=1e-15,
                                   atol=1e-300)
    np.testing.assert_allclose(enc.counts_per_rad, n / (2 * math.pi), rtol=1e-15, atol=0)


@pytest.mark.parametrize('gain', [0.095, 0.01, 1.0])
def test_tachometer(gain):
    tach = Tachometer(TachometerParams(gain=gain))
    for w in (0.0, 1.0, -250.0, 1000 * 2 * math.pi / 60):
        np.testing.assert_allclose(tach.voltage(w), gain * w, rtol=1e-15, atol=0)


def test_tachometer_default_is_about_10v_per_1000rpm():
    np.testing.assert_allclose(Tachometer(TachometerParams()).voltage(1000 * 2 * math.pi / 60),
                               10.0, rtol=6e-3, atol=0)


# Stribeck friction -----------------------------------------------------------------------

STRIBECK = [
    # (F_brk, F_C, v_St, v_C, f_v)
    (1200.0, 1000.0, 2e-3, 2e-4, 50.0),
    (600.0, 500.0, 1e-2, 1e-3, 0.0),
    (10.0, 2.0, 5e-4, 1e-5, 1e3),
    (3.0, 3.0, 1e-3, 1e-4, 10.0),
]


@pytest.mark.parametrize('f_brk, f_c, v_st', [(1200.0, 1000.0, 2e-3), (600.0, 500.0, 1e-2),
                                              (10.0, 2.0, 5e-4)])
def test_stribeck_peak_is_breakaway(f_brk, f_c, v_st):
    v_c = 1e-9 * v_st                       # tanh(v / v_C) = 1 at the hump
    peak_v = v_st / math.sqrt(2)
    force, slope = stribeck(peak_v, f_brk, f_c, v_st, v_c, 0.0)
    np.testing.assert_allclose(force, f_brk, rtol=1e-13, atol=0)
    np.testing.assert_allclose(slope, 0.0, rtol=0, atol=1e-9 * f_brk / v_st)
    v = np.linspace(0.01, 10, 100001) * v_st
    forces = np.array([stribeck(x, f_brk, f_c, v_st, v_c, 0.0)[0] for x in v])
    np.testing.assert_allclose(forces.max(), f_brk, rtol=1e-9, atol=0)
    np.testing.assert_allclose(v[np.argmax(forces)], peak_v, rtol=2e-3, atol=0)


@pytest.mark.parametrize('f_brk, f_c, v_st, v_c, f_v', STRIBECK)
def test_stribeck_odd_symmetry_and_zero(f_brk, f_c, v_st, v_c, f_v):
    assert stribeck(0.0, f_brk, f_c, v_st, v_c, f_v)[0] == 0.0
    for v in np.array([1e-3, 0.3, 0.7071, 1.0, 3.0, 100.0]) * v_st:
        fp, sp = stribeck(v, f_brk, f_c, v_st, v_c, f_v)
        fm, sm = stribeck(-v, f_brk, f_c, v_st, v_c, f_v)
        np.testing.assert_allclose(fm, -fp, rtol=1e-15, atol=0)
        np.testing.assert_allclose(sm, sp, rtol=1e-15, atol=0)


@pytest.mark.parametrize('f_brk, f_c, v_st, v_c, f_v', STRIBECK)
def test_stribeck_large_speed_limit(f_brk, f_c, v_st, v_c, f_v):
    for v in (50 * v_st, 1000 * v_st, 0.5):
        force, slope = stribeck(v, f_brk, f_c, v_st, v_c, f_v)
        np.testing.assert_allclose(force, f_c + f_v * v, rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(slope, f_v, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize('f_brk, f_c, v_st, v_c, f_v', STRIBECK)
def test_stribeck_slope_is_derivative(f_brk, f_c, v_st, v_c, f_v):
    for v in np.array([-3.0, -0.71, -0.05, 0.0, 0.02, 0.3, 0.7071, 1.0, 1.7, 4.0]) * v_st:
        h = 1e-6 * v_c
        fd = (stribeck(v + h, f_brk, f_c, v_st, v_c, f_v)[0]
              - stribeck(v - h, f_brk, f_c, v_st, v_c, f_v)[0]) / (2 * h)
        slope = stribeck(v, f_brk, f_c, v_st, v_c, f_v)[1]
        np.testing.assert_allclose(slope, fd, rtol=1e-6, atol=1e-7 * f_c / v_c)


def test_stribeck_hand_value():
    # F(v) at v = v_St: sqrt(2e) (F_brk - F_C) e^-1 + F_C tanh(10) + f_v v_St
    f = stribeck(2e-3, 1200.0, 1000.0, 2e-3, 2e-4, 50.0)[0]
    ref = math.sqrt(2 * math.e) * 200.0 / math.e + 1000.0 * math.tanh(10.0) + 50.0 * 2e-3
    np.testing.assert_allclose(f, ref, rtol=1e-14, atol=0)


# Slide, eq. 9 ----------------------------------------------------------------------------

@pytest.mark.parametrize('over', [dict(), dict(mass=500.0, normal_load=2000.0,
                                               friction_coefficient=0.05, seal_drag=100.0,
                                               breakaway_ratio=1.5)])
def test_slide_friction_levels(over):
    p = SlideParams(**over)
    s = Slide(p)
    f_c = p.friction_coefficient * (p.mass * 9.80665 + p.normal_load) + p.seal_drag
    f_brk = p.breakaway_ratio * f_c
    v = 0.0123
    ref = stribeck(v, f_brk, f_c, p.stribeck_velocity, p.coulomb_velocity, p.viscous_friction)
    np.testing.assert_allclose(s.force_friction(v), ref, rtol=1e-14, atol=0)
    np.testing.assert_allclose(s.force_friction(1.0)[0], f_c + p.viscous_friction * 1.0,
                               rtol=1e-12, atol=0)
    np.testing.assert_allclose(s.force_inertia(2.5), p.mass * 2.5, rtol=1e-15, atol=0)
    off = Slide(p.replace(variable_friction=False))
    assert off.force_friction(0.05) == (0.0, 0.0)


# Support bearings, eq. 10 ----------------------------------------------------------------

RPM = 2 * math.pi / 60


def test_bearing_palmgren_hand_value():
    b = SupportBearings(BearingParams(f0=4.0, viscosity=100.0, pitch_diameter=45.0, mu1=1.0,
                                      f1=4.6e-4, axial_load=3000.0, smoothing_speed=0.5))
    m0 = 4e-7 * (100 * 500) ** (2 / 3) * 45 ** 3         # N*mm, nu n = 50000 >= 2000
    m1 = 1.0 * 4.6e-4 * 3000 * 45 / 2                     # N*mm
    np.testing.assert_allclose(m0, 49.4703, rtol=1e-5)    # the number worked on paper
    np.testing.assert_allclose(m1, 31.05, rtol=1e-12)
    torque, _ = b.torque(500 * RPM)
    np.testing.assert_allclose(torque, (m0 + m1) * 1e-3 * math.tanh(500 * RPM / 0.5),
                               rtol=1e-12, atol=0)
    np.testing.assert_allclose(torque, 0.0805203, rtol=1e-5, atol=0)
    np.testing.assert_allclose(b.torque(-500 * RPM)[0], -torque, rtol=1e-15, atol=0)


BEARINGS = [
    dict(),
    dict(f0=2.0, viscosity=32.0, pitch_diameter=30.0, mu1=0.8, f1=1e-3, axial_load=1000.0,
         smoothing_speed=0.1),
    dict(f0=6.0, viscosity=460.0, pitch_diameter=80.0, axial_load=1e4, smoothing_speed=2.0),
]


@pytest.mark.parametrize('over', BEARINGS)
@pytest.mark.parametrize('rpm', [0.5, 5.0, 19.0, 21.0, 100.0, 3000.0])
def test_bearing_both_branches_and_sign(over, rpm):
    p = BearingParams(**over)
    b = SupportBearings(p)
    nu_n = p.viscosity * rpm
    dm = p.pitch_diameter
    m0 = 160e-7 * p.f0 * dm ** 3 if nu_n < 2000 else 1e-7 * p.f0 * nu_n ** (2 / 3) * dm ** 3
    m1 = p.mu1 * p.f1 * p.axial_load * dm / 2
    w = rpm * RPM
    ref = (m0 + m1) * 1e-3 * math.tanh(w / p.smoothing_speed)
    np.testing.assert_allclose(b.torque(w)[0], ref, rtol=1e-12, atol=0)
    np.testing.assert_allclose(b.torque(-w)[0], -ref, rtol=1e-12, atol=0)
    assert b.torque(0.0)[0] == 0.0


@pytest.mark.parametrize('over', BEARINGS)
@pytest.mark.parametrize('rpm', [-3000.0, -30.0, -0.5, 0.0, 0.05, 1.0, 10.0, 50.0, 2500.0])
def test_bearing_slope_is_derivative(over, rpm):
    p = BearingParams(**over)
    b = SupportBearings(p)
    w = rpm * RPM
    assert abs(p.viscosity * abs(rpm) - 2000) > 1    # away from the branch boundary
    h = 1e-6 * p.smoothing_speed
    fd = (b.torque(w + h)[0] - b.torque(w - h)[0]) / (2 * h)
    np.testing.assert_allclose(b.torque(w)[1], fd, rtol=1e-6, atol=1e-9)


def test_bearing_disabled():
    b = SupportBearings(BearingParams(enabled=False))
    assert b.torque(10.0) == (0.0, 0.0)


# Coupling and ballscrew ------------------------------------------------------------------

@pytest.mark.parametrize('kind, ratio', [('belt', 1.5), ('gear', 3.0), ('belt', 0.5),
                                         ('direct', 1.0)])
def test_coupling_power_balance_ideal(kind, ratio):
    c = Coupling(CouplingParams(kind=kind, ratio=ratio, efficiency=1.0))
    for w_a, t_b in ((100.0, 2.0), (-37.0, 0.4), (5.0, -9.0)):
        w_b = c.speed_b(w_a)
        np.testing.assert_allclose(w_b, w_a / ratio, rtol=1e-15, atol=0)
        np.testing.assert_allclose(c.torque_at_a(t_b) * w_a, t_b * w_b, rtol=1e-14, atol=0)


@pytest.mark.parametrize('ratio, eta', [(1.5, 0.96), (2.0, 0.5), (1.0, 0.99)])
def test_coupling_efficiency(ratio, eta):
    c = Coupling(CouplingParams(ratio=ratio, efficiency=eta, driving_inertia=2e-4,
                                driven_inertia=5e-4))
    w_a, t_b = 150.0, 3.0
    # power in = power out / eta
    np.testing.assert_allclose(c.torque_at_a(t_b) * w_a, t_b * c.speed_b(w_a) / eta,
                               rtol=1e-14, atol=0)
    np.testing.assert_allclose(c.torque_at_a(t_b), t_b / (ratio * eta), rtol=1e-15, atol=0)
    np.testing.assert_allclose(c.torque_p1(10.0), 2e-3, rtol=1e-15, atol=0)
    np.testing.assert_allclose(c.torque_p2(10.0), 5e-3, rtol=1e-15, atol=0)


@pytest.mark.parametrize('ratio', [1.5, 0.999, 2.0])
def test_direct_coupling_with_ratio_rejected(ratio):
    with pytest.raises(ParameterError) as err:
        CouplingParams(kind='direct', ratio=ratio)
    assert 'ratio' in str(err.value)
    assert repr(ratio) in str(err.value)


BALLSCREWS = [
    dict(),
    dict(lead=0.005, inertia=2e-3, efficiency=0.85, preload_drag=0.5, viscous_drag=1e-3,
         smoothing_speed=0.1),
    dict(lead=0.02, efficiency=1.0, preload_drag=0.0, viscous_drag=0.0),
]


@pytest.mark.parametrize('over', BALLSCREWS)
def test_ballscrew_power_balance(over):
    p = BallscrewParams(**over)
    bs = Ballscrew(p)
    for w2, force in ((50.0, 1000.0), (-12.0, 300.0), (3.0, -5000.0)):
        v = w2 * p.lead / (2 * math.pi)
        np.testing.assert_allclose(bs.torque_for_force(force) * w2, force * v / p.efficiency,
                                   rtol=1e-14, atol=0)
    np.testing.assert_allclose(bs.torque_for_force(1000.0),
                               p.lead / (2 * math.pi) * 1000.0 / p.efficiency, rtol=1e-15)
    np.testing.assert_allclose(bs.torque_inertia(7.0), p.inertia * 7.0, rtol=1e-15, atol=0)


@pytest.mark.parametrize('over', BALLSCREWS)
@pytest.mark.parametrize('w2', [-40.0, -0.3, 0.0, 0.1, 0.5, 2.0, 100.0])
def test_ballscrew_drag_and_slope(over, w2):
    p = BallscrewParams(**over)
    bs = Ballscrew(p)
    torque, slope = bs.torque_drag(w2)
    ref = p.preload_drag * math.tanh(w2 / p.smoothing_speed) + p.viscous_drag * w2
    np.testing.assert_allclose(torque, ref, rtol=1e-14, atol=1e-300)
    h = 1e-6 * p.smoothing_speed
    fd = (bs.torque_drag(w2 + h)[0] - bs.torque_drag(w2 - h)[0]) / (2 * h)
    np.testing.assert_allclose(slope, fd, rtol=1e-6, atol=1e-10)
