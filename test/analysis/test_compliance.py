# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Compliant transmission: the resonance the sine sweep measures, against a two-mass
linear model written here from the parameters alone (python-control, continuous plant,
sampled as the CNC samples it), its convergence in the exchange period, and the refusal
beyond the documented limit."""

import math
import subprocess
import sys

import control as ct
import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from axis_drive_ros.analysis import frequency
from axis_drive_ros.analysis.linear import linear_overrides
from axis_drive_ros.model.compliance import machine_mode_frequency
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate

STIFFNESS = {'axial': 'axial_stiffness', 'torsional': 'torsional_stiffness'}


def two_inertias(m):
    """``(J1, J2, k, c, scale)`` at the motor shaft; ``scale`` reflects k and c there.

    Axial: the slide alone sits on the spring, reflected through screw and coupling
    (``(lead / 2 pi i)^2 / (eta_c eta_BS)``); torsional: driven pulley, screw and slide
    beyond the belt, reflected through the coupling (``1 / (i^2 eta_c)``).
    """
    cp, bs, sl = m['load.coupling'], m['load.ballscrew'], m['load.slide']
    spring = m['load.compliance']
    jm = m['drive.motor'].rotor_inertia
    lead_rad = bs.lead / (2 * math.pi)
    through_coupling = 1.0 / (cp.ratio ** 2 * cp.efficiency)
    if spring.kind == 'axial':
        scale = through_coupling * lead_rad ** 2 / bs.efficiency
        j1 = jm + cp.driving_inertia + (cp.driven_inertia + bs.inertia) * through_coupling
        j2 = sl.mass * scale
        k, c = spring.axial_stiffness, spring.axial_damping
    else:
        scale = through_coupling
        j1 = jm + cp.driving_inertia
        j2 = (cp.driven_inertia + bs.inertia + sl.mass * lead_rad ** 2 / bs.efficiency) * scale
        k, c = spring.torsional_stiffness, spring.torsional_damping
    return j1, j2, k * scale, c * scale, scale


def machine_with_mode(kind, mode_hz=None, dt=1e-3, linear=True, extra=()):
    """The default machine with a ``kind`` spring, its free mode at ``mode_hz``."""
    m = Machine.default()
    over = (linear_overrides(m) if linear else []) + [
        f'load.compliance.kind={kind}', f'run.exchange_period={dt!r}', *extra]
    m = m.with_overrides(over)
    if mode_hz is not None:
        j1, j2, _, _, scale = two_inertias(m)
        k = (2 * math.pi * mode_hz) ** 2 / (1 / j1 + 1 / j2) / scale
        m = m.with_overrides([f'load.compliance.{STIFFNESS[kind]}={k!r}'])
    return m


def model_response(m):
    """``G(f)``: slide speed over demand velocity of the sampled two-mass loop.

    States ``[p1, p2, i, w, theta, w2, theta2]``: the preamplifier (eq. 2) in
    controllable form on ``u_c - K_tach w``, the current loop (eq. 3), the armature and
    motor side (eq. 4) with the spring torque ``k (theta - theta2) + c (w - w2)``, the
    second inertia.  Sampled with a zero-order hold; eq. 1 closes it with its one-step
    delay, ``C(z) = G2 G3 A N / (2 pi z)``.
    """
    pc, pre = m['controller.position_controller'], m['drive.preamplifier']
    amp, mot, tach = m['drive.amplifier'], m['drive.motor'], m['drive.tachometer']
    j1, j2, k, c, _ = two_inertias(m)
    ka = amp.bridge_voltage * amp.current_loop_scaling
    a = np.zeros((7, 7))
    a[0, 1] = 1.0
    a[1] = [-pre.t3, -pre.t2, 0, -tach.gain, 0, 0, 0]
    a[2] = [ka * pre.gain / mot.inductance, ka * pre.gain * pre.t1 / mot.inductance,
            -(ka * amp.current_sense_gain + mot.resistance) / mot.inductance,
            -mot.back_emf_constant / mot.inductance, 0, 0, 0]
    a[3] = [0, 0, mot.torque_constant / j1, -(mot.viscous_friction + c) / j1, -k / j1,
            c / j1, k / j1]
    a[4, 3] = 1.0
    a[5] = [0, 0, 0, c / j2, k / j2, -c / j2, -k / j2]
    a[6, 5] = 1.0
    b = np.zeros((7, 1))
    b[1, 0] = 1.0
    c_out = np.zeros((2, 7))
    c_out[0, 4] = 1.0     # theta: the encoder
    c_out[1, 5] = 1.0     # w2: the slide (times metres per motor radian)
    dt = m.run.exchange_period
    plant = ct.sample_system(ct.ss(a, b, c_out, np.zeros((2, 1))), dt, method='zoh')
    gain = (pc.dac_gain * pc.dac_scaling * pc.pot_setting
            * m['drive.encoder'].counts_per_rev / (2 * math.pi))

    def response(f):
        z = np.exp(2j * math.pi * f * dt)
        p = plant(z)
        loop = gain / z
        return p[1, 0] * loop / (1 + p[0, 0] * loop) / (2j * math.pi * f)
    return response


def peak(gain_at, near_hz):
    """Frequency and gain of the highest gain within 30 % of ``near_hz``."""
    best = minimize_scalar(lambda f: -gain_at(f), bounds=(0.7 * near_hz, 1.3 * near_hz),
                           method='bounded', options={'xatol': 1e-3})
    return best.x, -best.fun


def measured_gain(m):
    settle = frequency.settle_time(m)

    def gain_at(f):
        plan = frequency.plan_sine(m, float(f), settle)
        return abs(frequency.sine_response(simulate(plan.machine), plan.freq, plan.t0,
                                           plan.cycles))
    return gain_at


@pytest.mark.parametrize('kind, mode_hz', [('axial', None), ('torsional', None),
                                           ('axial', 150.0), ('torsional', 150.0)])
def test_sweep_resonance_matches_the_two_mass_model(kind, mode_hz):
    """Default springs (96 and 148 Hz) and both kinds at 150 Hz, at the 1 ms exchange."""
    m = machine_with_mode(kind, mode_hz)
    j1, j2, k, _, _ = two_inertias(m)
    free_mode = math.sqrt(k * (1 / j1 + 1 / j2)) / (2 * math.pi)
    model = model_response(m)
    f_model, g_model = peak(lambda f: abs(model(f)), free_mode)
    f_run, g_run = peak(measured_gain(m), free_mode)
    assert abs(f_run / f_model - 1) < 0.02
    assert abs(g_run / g_model - 1) < 0.02
    assert g_model > 1.5 * abs(model(0.8 * f_model))   # a resonance, not a roll-off


@pytest.mark.parametrize('kind, mode_hz', [('axial', None), ('axial', 150.0),
                                           ('torsional', 150.0)])
def test_the_resonance_converges_in_the_exchange_period(kind, mode_hz):
    """Halving the exchange period moves the peak's frequency by less than 1 %, and the
    default spring's (96.5 Hz) gain too (measured 0.06 % and 0.65 %).

    At 150 Hz the peak gain moves by 4 %: the CNC samples at the exchange period, so the
    loop itself changes with it, and the sampled two-mass model moves as much; the split's
    own share of the move is below 1e-4 (measured 2e-8).
    """
    peaks, models = [], []
    for dt in (1e-3, 5e-4):
        m = machine_with_mode(kind, mode_hz, dt=dt)
        peaks.append(peak(measured_gain(m), machine_mode_frequency(m)))
        models.append(peak(lambda f: abs(model_response(m)(f)), machine_mode_frequency(m)))
    (f1, g1), (f2, g2) = peaks
    (fm1, gm1), (fm2, gm2) = models
    assert abs(f2 / f1 - 1) < 0.01
    assert abs(g2 / g1 - 1) < (0.01 if mode_hz is None else 0.05)
    assert (g2 / g1) / (gm2 / gm1) == pytest.approx(1.0, abs=1e-4)
    assert (f2 / f1) / (fm2 / fm1) == pytest.approx(1.0, abs=1e-4)


def test_sweep_prints_the_resonance(tmp_path):
    """``axis-sim sweep`` of an axial spring: the printed peak and the linear model's."""
    out = subprocess.run([sys.executable, '-m', 'axis_drive_ros.cli', 'sweep',
                          '--set', 'load.compliance.kind=axial',
                          *[a for o in linear_overrides(Machine.default()) for a in ('--set', o)],
                          '--freqs', '80', '90', '96', '100', '110', '--out',
                          str(tmp_path / 'sweep')],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    rows = np.loadtxt(tmp_path / 'sweep' / 'sweep.csv', delimiter=',', skiprows=1)
    gain, predicted = rows[:, 1], rows[:, 4]
    np.testing.assert_allclose(gain, predicted, rtol=1e-3)
    assert np.argmax(gain) in (2, 3) and gain.max() > 2 * gain[0]


def test_a_mode_beyond_the_limit_is_refused_naming_the_limit_and_a_period_that_works(
        tmp_path):
    over = ['load.compliance.kind=axial', 'load.compliance.axial_stiffness=2e9']
    out = subprocess.run([sys.executable, '-m', 'axis_drive_ros.cli', 'run', '--mode', 'pure',
                          *[a for o in over for a in ('--set', o)], '--out',
                          str(tmp_path / 'run')], capture_output=True, text=True, timeout=120)
    assert out.returncode == 2
    line, = out.stderr.strip().splitlines()
    assert 'load.compliance.axial_stiffness = 2000000000.0' in line
    assert 'above the limit 0.4 / run.exchange_period = 400 Hz' in line
    period = float(line.split('use run.exchange_period = ')[1].split(' s')[0])
    assert not (tmp_path / 'run').exists()
    works = Machine.default().with_overrides(over + [f'run.exchange_period={period!r}'])
    assert machine_mode_frequency(works) * period <= 0.4 * (1 + 1e-9)
    with pytest.raises(ValueError, match='above the limit'):
        Machine.default().with_overrides(over + [f'run.exchange_period={period + 1e-4!r}'])


@pytest.mark.parametrize('kind', ['axial', 'torsional'])
def test_with_friction_at_150_hz_the_split_follows_the_stiff_solver_reference(kind):
    """The default machine (slideway Stribeck friction, drag, bearings, saturation) with
    its mode at 150 Hz, at the 1 ms exchange, through the start: stick, breakaway and
    acceleration, against the monolithic reference integrated by Radau."""
    from axis_drive_ros.analysis.metrics import slide_motion
    from axis_drive_ros.analysis.reference import simulate_reference
    m = machine_with_mode(kind, 150.0, linear=False, extra=['run.duration=0.08'])
    x, v = slide_motion(simulate(m))
    x_ref, v_ref = slide_motion(simulate_reference(m, rtol=1e-8))
    assert np.max(np.abs(v_ref)) > 0.05                  # it was under way
    assert np.max(np.abs(x - x_ref)) < 1.5e-6            # m
    assert np.max(np.abs(v - v_ref)) < 1e-3              # m/s: 1.2 % of full speed


def test_with_friction_a_sine_at_the_axial_mode_keeps_the_stuck_slide_stuck():
    """At 100 Hz the default machine's slide sticks (its spring stays below breakaway):
    the sine response against the stiff-solver reference.  Linearising a stuck slide's
    friction at an extrapolated speed let it move, 19 dB too much."""
    from axis_drive_ros.analysis.reference import simulate_reference
    m = Machine.default().with_overrides(['load.compliance.kind=axial'])
    plan = frequency.plan_sine(m, 100.0, frequency.settle_time(m))

    def gain_db(trace):
        return 20 * math.log10(abs(frequency.sine_response(trace, plan.freq, plan.t0,
                                                           plan.cycles)))
    reference = gain_db(simulate_reference(plan.machine, rtol=1e-8))
    assert reference < -45.0                              # stuck: far below the linear -11 dB
    assert abs(gain_db(simulate(plan.machine)) - reference) < 1.0


def test_the_documented_sweep_of_the_shipped_config_shows_the_resonance(tmp_path):
    """docs/compliance.md's command with config/compliant.yaml: the sweep's peak, frequency
    and gain, within 2 % of the two-mass model written here, and printed beside
    analysis/linear.py's."""
    import json
    import os
    import shlex
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    with open(os.path.join(root, 'docs', 'compliance.md'), encoding='utf-8') as f:
        line, = [s for s in f.read().splitlines()
                 if s.startswith('axis-sim sweep --config config/compliant.yaml')]
    args = shlex.split(line)[1:]
    args[args.index('--out') + 1] = str(tmp_path / 'sweep')
    out = subprocess.run([sys.executable, '-m', 'axis_drive_ros.cli', *args], cwd=root,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    with open(tmp_path / 'sweep' / 'sweep.json', encoding='utf-8') as f:
        summary = json.load(f)
    m = Machine.load(os.path.join(root, 'config', 'compliant.yaml'))
    assert m == machine_with_mode('axial')          # the default spring, linear
    f_model, g_model = peak(lambda f: abs(model_response(m)(f)), machine_mode_frequency(m))
    assert summary['resonance_hz'] == pytest.approx(f_model, rel=0.02)
    assert 10 ** (summary['resonance_gain_db'] / 20) == pytest.approx(g_model, rel=0.02)
    assert summary['predicted_resonance_hz'] == pytest.approx(f_model, rel=1e-4)
    assert 10 ** (summary['predicted_resonance_gain_db'] / 20) == pytest.approx(g_model,
                                                                              rel=1e-4)
    assert (f"resonance peak: {summary['resonance_gain_db']:+.3f} dB at "
            f"{summary['resonance_hz']:.4g} Hz; linear model") in out.stdout


@pytest.mark.parametrize('kind, dt, mode', [('axial', 1e-3, 450.0), ('torsional', 1e-3, 450.0),
                                            ('torsional', 5e-4, 870.0),
                                            ('torsional', 1e-3, 500.0)])
def test_the_refusal_names_the_limit_and_a_period_that_works_for_either_spring(kind, dt,
                                                                               mode):
    """Modes beyond 0.4 / dt: the line names the stiffness, the limit for that exchange
    period and a period that the same machine then accepts, its mode at most 0.4 cycles
    per exchange.  A 500 Hz mode is at the limit of the 0.8 ms it names (to rounding): that
    period was refused in its turn."""
    from axis_drive_ros.model.params import ParameterError
    m = machine_with_mode(kind, None, dt=dt, linear=False)
    j1, j2, _, _, scale = two_inertias(m)
    k = (2 * math.pi * mode) ** 2 / (1 / j1 + 1 / j2) / scale
    over = [f'load.compliance.kind={kind}', f'run.exchange_period={dt!r}',
            f'load.compliance.{STIFFNESS[kind]}={k!r}']
    with pytest.raises(ParameterError) as refused:
        Machine.default().with_overrides(over)
    line = str(refused.value)
    assert '\n' not in line and f'load.compliance.{STIFFNESS[kind]} = ' in line
    assert f'above the limit 0.4 / run.exchange_period = {0.4 / dt:.4g} Hz' in line
    period = float(line.split('use run.exchange_period = ')[1].split(' s')[0])
    works = Machine.default().with_overrides(over + [f'run.exchange_period={period!r}'])
    assert machine_mode_frequency(works) == pytest.approx(mode, rel=1e-6)
    assert machine_mode_frequency(works) * period <= 0.4 * (1 + 1e-9)
