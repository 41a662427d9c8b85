# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""axis-sim identify (analysis/identify.py): J, B, Coulomb and Kt from a recorded run.

Independent truth: the run's own parameters, lumped at the motor shaft in closed form
here (the coupling reflects ``T / (i eta_c)``, the screw ``(lead / 2 pi) F / eta_s``; eq.
5-9), not by the model's code.  The bags are pure runs of a sine demand (the speed
reverses, accelerates and cruises), with the encoder quantised (the default) and, in the
noisy bags, seeded Gaussian noise added to the recorded current: the simulator has no
current-noise option, so the noise is put into the bag the test writes.  The bearings
are switched off in these machines: their Palmgren term grows as (nu n)^(2/3) and is
neither viscous nor Coulomb (docs/compare.md).
"""

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from axis_drive_ros import cli
from axis_drive_ros.analysis import identify as ident
from axis_drive_ros.bag.messages import write_trace
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate

GRAVITY = 9.80665
EXCITING = {
    'viscous': ['controller.demand.profile=sine', 'controller.demand.frequency=1',
                'run.duration=3', 'drive.motor.viscous_friction=0.01',
                'load.bearings.enabled=false'],
    'default_friction': ['controller.demand.profile=sine', 'controller.demand.frequency=2',
                         'run.duration=3', 'load.bearings.enabled=false',
                         'load.slide.mass=450'],
}
CURRENT_NOISE_A = 0.05


def truth(machine) -> dict:
    """J, B, Tc at the motor shaft and Kt, in closed form from the machine's parameters."""
    mot, cp = machine['drive.motor'], machine['load.coupling']
    bs, sl = machine['load.ballscrew'], machine['load.slide']
    screw = 1.0 / (cp.ratio * cp.efficiency)               # screw torque -> motor
    lead = bs.lead / (2 * math.pi)
    force = lead / bs.efficiency * screw                   # slide force -> motor
    j = (mot.rotor_inertia + cp.driving_inertia + (cp.driven_inertia + bs.inertia)
         * screw / cp.ratio + sl.mass * lead * force / cp.ratio)
    b = mot.viscous_friction + bs.viscous_drag * screw / cp.ratio \
        + sl.viscous_friction * lead * force / cp.ratio
    coulomb = sl.friction_coefficient * (sl.mass * GRAVITY + sl.normal_load) + sl.seal_drag
    tc = bs.preload_drag * screw + coulomb * force
    return {'J': j, 'B': b, 'Tc': tc, 'Kt': mot.torque_constant}


TOLERANCE = {'J': 0.02, 'B': 0.02, 'Tc': 0.05, 'Kt': 0.02}


def write_run(machine, where, noise: float = 0.0, seed: int = 3):
    """A run directory: the pure run's bag (with noise on the current) and its config."""
    trace = simulate(machine)
    if noise:
        rng = np.random.default_rng(seed)
        current = trace.outputs['drive']['current']
        trace.outputs['drive']['current'] = current + rng.normal(0.0, noise, len(current))
    where.mkdir()
    write_trace(trace, str(where / 'bag'))
    (where / 'config.yaml').write_text(machine.to_yaml())
    return where


@pytest.fixture(scope='module', params=[(name, noise) for name in EXCITING
                                        for noise in (0.0, CURRENT_NOISE_A)],
                ids=lambda p: f'{p[0]}-noise{p[1]:g}')
def exciting_run(request, tmp_path_factory):
    name, noise = request.param
    machine = Machine.default().with_overrides(EXCITING[name])
    assert machine['drive.encoder'].quantised
    return machine, write_run(machine, tmp_path_factory.mktemp('identify') / 'run', noise)


def test_a_sine_run_gives_back_its_parameters(exciting_run, capsys):
    machine, run = exciting_run
    assert cli.main(['identify', str(run)]) == 0
    printed = capsys.readouterr().out
    result = json.loads((run / 'identify.json').read_text())
    true = truth(machine)
    for name, tol in TOLERANCE.items():
        p = result['parameters'][name]
        assert p['identifiable'], (name, p)
        assert p['value'] == pytest.approx(true[name], rel=tol), name
        lo, hi = p['ci95']
        assert lo < p['value'] < hi and hi - lo < 0.1 * abs(p['value']), name
    assert result['kt_from'].startswith('Ke')
    assert not result['stribeck']['reported']
    assert 'does not dwell below the Stribeck' in result['parameters']['Ts']['reason']
    assert not re.search(r'^(J|B|Tc|Kt) .*not identifiable', printed, re.M)
    assert 'Kt' in printed
    assert (run / 'identify.png').read_bytes().startswith(b'\x89PNG\r\n\x1a\n')


def test_the_fragment_is_a_parameters_file_with_the_motors_share(exciting_run):
    machine, run = exciting_run
    if not (run / 'identify.yaml').exists():
        assert cli.main(['identify', str(run)]) == 0
    fitted = Machine.load(str(run / 'identify.yaml'))['drive.motor']
    mot = machine['drive.motor']
    assert fitted.torque_constant == pytest.approx(mot.torque_constant, rel=0.02)
    assert fitted.back_emf_constant == fitted.torque_constant
    assert fitted.rotor_inertia == pytest.approx(mot.rotor_inertia, rel=0.03)
    # The motor's viscous share is what is left of B: a 2 % error of B is 2 % of it at
    # b_m = 0.01, 20 % of the load's 1.6e-4 at the default 1e-3.
    assert fitted.viscous_friction == pytest.approx(mot.viscous_friction,
                                                    abs=0.02 * truth(machine)['B'])


def test_a_known_kt_replaces_the_armature_equation(exciting_run):
    machine, run = exciting_run
    out = run.parent / 'given_kt'
    assert cli.main(['identify', str(run), '--kt', '0.6', '--out', str(out), '--json']) == 0
    result = json.loads((out / 'identify.json').read_text())
    assert result['kt_from'] == 'given' and 'Ke' not in result['parameters']
    assert result['parameters']['J']['value'] == pytest.approx(truth(machine)['J'], rel=0.02)


@pytest.fixture(scope='module')
def trapezoid_run(tmp_path_factory):
    machine = Machine.default().with_overrides(['load.bearings.enabled=false'])
    return machine, write_run(machine, tmp_path_factory.mktemp('identify') / 'trapezoid')


def test_a_run_that_never_reverses_reports_coulomb_not_identifiable(trapezoid_run, capsys):
    machine, run = trapezoid_run
    assert cli.main(['identify', str(run)]) == 0
    printed = capsys.readouterr().out
    result = json.loads((run / 'identify.json').read_text())
    tc = result['parameters']['Tc']
    assert not tc['identifiable'] and 'value' not in tc
    assert 'never reverses' in tc['reason'] and 'condition number' in tc['reason']
    assert 'Tc  not identifiable: the speed never reverses' in printed
    t0 = result['parameters']['T0']
    assert 'includes Tc' in t0['note']
    assert t0['value'] == pytest.approx(truth(machine)['Tc'], rel=0.05)   # it absorbed Tc
    assert result['regressions']['rotor']['condition_number'] > ident.MAX_CONDITION
    assert result['parameters']['J']['value'] == pytest.approx(truth(machine)['J'], rel=0.02)
    assert 'Tc = not identifiable' in (run / 'identify.yaml').read_text()


def synthetic(speed, current, voltage=None, dt=1e-3):
    angle = np.concatenate(([0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * dt)))
    return ident.Recording(dt, current, speed, angle, voltage, 0.5 if voltage is not None
                           else None)


def test_a_constant_speed_leaves_the_inertia_unidentified():
    n = 500
    speed = np.full(n, 50.0)
    rng = np.random.default_rng(0)
    current = 1.2 + rng.normal(0.0, 0.01, n)
    voltage = 0.5 * current + 0.6 * speed
    result = ident.identify(synthetic(speed, current, voltage))
    j = result.estimates['J']
    assert not j.identified and 'constant speed' in j.reason
    assert result.estimates['Kt'].value == pytest.approx(0.6, rel=1e-3)


def test_without_voltage_or_kt_only_the_ratios_are_identified():
    t = np.arange(3000) * 1e-3
    speed = 60.0 * np.sin(2 * np.pi * t)
    accel = 120.0 * np.pi * np.cos(2 * np.pi * t)
    kt, j, b, tc = 0.6, 4e-3, 1e-2, 0.7
    current = (j * accel + b * speed + tc * np.sign(speed)) / kt
    result = ident.identify(synthetic(speed, current))
    assert not result.estimates['Kt'].identified
    reason = result.estimates['J'].reason
    assert 'J/Kt = ' in reason
    ratio = float(reason.split('J/Kt = ')[1].split()[0])
    assert ratio == pytest.approx(j / kt, rel=1e-3)


@pytest.mark.parametrize('args, text', [
    (['--kt', '-1'], '--kt = -1'),
    (['--resistance', '0'], '--resistance = 0'),
    (['--min-speed', '1e5'], 'steps faster than'),
])
def test_bad_options_are_one_line_and_nothing_is_written(trapezoid_run, tmp_path, capsys,
                                                         args, text):
    _, run = trapezoid_run
    out = tmp_path / 'out'
    assert cli.main(['identify', str(run), '--out', str(out), *args]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and text in err and 'Traceback' not in err
    assert not out.exists()


def test_a_missing_bag_is_one_line(tmp_path, capsys):
    assert cli.main(['identify', str(tmp_path / 'none')]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'no such bag' in err


# Stribeck friction: the bounded nonlinear fit (analysis/friction_fit.py) -----------------

MULTISINE = ['controller.demand.profile=multisine', 'controller.demand.peak_velocity=0.04',
             'controller.demand.reversal_period=2', 'run.duration=2.05',
             'drive.motor.viscous_friction=0.01', 'load.bearings.enabled=false',
             'load.ballscrew.smoothing_speed=0.02', 'load.slide.coulomb_velocity=2e-5']
"""The excitation profile: one slow reversal (+-0.04 m/s, 10 x v_St, in 2 s) with ten tones
of 1 mm/s RMS on it.  The simulator's tanh smoothing of sign(w) (numerical, no real axis
has it) is made small: at its default 0.5 rad/s (screw) it bends the friction curve where
the hump is and biased Ts by -6 %, ws by +13 %."""


def stribeck_truth(machine) -> dict:
    """Ts (breakaway - Coulomb) and ws at the motor shaft, closed form (eq. 9, Fig. 3)."""
    cp, bs, sl = machine['load.coupling'], machine['load.ballscrew'], machine['load.slide']
    coulomb = sl.friction_coefficient * (sl.mass * GRAVITY + sl.normal_load) + sl.seal_drag
    force = bs.lead / (2 * math.pi) / bs.efficiency / (cp.ratio * cp.efficiency)
    rad_per_m = 2 * math.pi * cp.ratio / bs.lead
    return truth(machine) | {'Ts': (sl.breakaway_ratio - 1) * coulomb * force,
                             'ws': sl.stribeck_velocity * rad_per_m}


@pytest.fixture(scope='module', params=[0.0, CURRENT_NOISE_A], ids=lambda n: f'noise{n:g}')
def multisine_run(request, tmp_path_factory):
    machine = Machine.default().with_overrides(MULTISINE)
    run = write_run(machine, tmp_path_factory.mktemp('identify') / 'multisine', request.param)
    assert cli.main(['identify', str(run)]) == 0
    return machine, run, json.loads((run / 'identify.json').read_text())


def test_the_multisine_run_gives_back_stribeck_friction_in_its_intervals(multisine_run):
    machine, _, result = multisine_run
    true = stribeck_truth(machine)
    assert result['stribeck']['reported'] and 'Gauss-Newton' in result['stribeck']['confidence']
    for name, tol in (TOLERANCE | {'Ts': 0.05, 'ws': 0.05}).items():
        p = result['parameters'][name]
        assert p['identifiable'], (name, p)
        assert p['value'] == pytest.approx(true[name], rel=tol), name
        lo, hi = p['ci95']
        if name == 'J':                      # the known bias of the 1 ms samples
            hi += ident.J_SAMPLING_BIAS * p['value']
        assert lo <= true[name] <= hi, (name, true[name], p)
    assert 'J' in result['known_bias']


def test_the_fragment_sets_the_slideways_stribeck_velocity_and_breakaway(multisine_run):
    machine, run, _ = multisine_run
    fitted = Machine.load(str(run / 'identify.yaml'))['load.slide']
    slide = machine['load.slide']
    assert fitted.stribeck_velocity == pytest.approx(slide.stribeck_velocity, rel=0.05)
    assert fitted.breakaway_ratio == pytest.approx(slide.breakaway_ratio, rel=0.01)
    assert (run / 'identify.png').read_bytes().startswith(b'\x89PNG\r\n\x1a\n')


def test_a_fast_sine_does_not_show_the_hump(exciting_run):
    machine, run = exciting_run
    if not (run / 'identify.json').exists():
        assert cli.main(['identify', str(run)]) == 0
    result = json.loads((run / 'identify.json').read_text())
    for name in ('Ts', 'ws'):
        p = result['parameters'][name]
        assert not p['identifiable'] and 'value' not in p
        assert 'does not dwell below the Stribeck velocity' in p['reason']


def stribeck_recording(speed, params, dt=1e-3, kt=0.6):
    """A closed-form recording: the current the rotor balance with Stribeck friction asks."""
    j, b, tc, ts, ws = params
    accel = np.gradient(speed, dt)
    hump = math.sqrt(2 * math.e) * np.exp(-(speed / ws) ** 2) * speed / ws
    current = (j * accel + b * speed + tc * np.sign(speed) + ts * hump) / kt
    return synthetic(speed, current)


def test_closed_form_data_give_back_all_five_and_the_jacobian_is_one_batch():
    t = np.arange(6000) * 1e-3
    speed = 20.0 * (2 * np.abs(2 * (t / 3 - np.floor(t / 3 + 0.5))) - 1) \
        + 0.5 * np.sin(2 * np.pi * 7 * t)          # a slow triangle with a tone
    true = (4e-3, 1e-2, 0.7, 0.12, 1.9)
    rec = stribeck_recording(speed, true)
    batches = []

    def counted(model):          # what a batch scheduler's evaluator would be handed
        def evaluate(rows):
            batches.append(len(np.atleast_2d(rows)))
            return model.evaluate(rows)
        return evaluate
    result = ident.identify(rec, kt=0.6, evaluator=counted)
    assert result.stribeck.shown
    for name, value in zip(('J', 'B', 'Tc', 'Ts', 'ws'), true):
        assert result.estimates[name].value == pytest.approx(value, rel=2e-3), name
    assert 7 in batches and set(batches) <= {1, 7}


@pytest.mark.parametrize('amplitude, hz, text', [
    (2.5, 0.5, 'never rises well above the Stribeck velocity'),
    (60.0, 2.0, 'does not dwell below the Stribeck velocity'),
])
def test_a_speed_range_without_both_sides_of_the_hump_is_reported(amplitude, hz, text):
    t = np.arange(4000) * 1e-3
    speed = amplitude * np.sin(2 * np.pi * hz * t) + 0.05 * amplitude * np.sin(
        2 * np.pi * 9 * t)
    rec = stribeck_recording(speed, (4e-3, 1e-2, 0.7, 0.12, 1.9))
    result = ident.identify(rec, kt=0.6, min_speed=0.1 * amplitude)
    for name in ('Ts', 'ws'):
        assert not result.estimates[name].identified
        assert text in result.estimates[name].reason


@pytest.mark.parametrize('multisine_run', [CURRENT_NOISE_A], indirect=True,
                         ids=['noise0.05'])
def test_simulated_candidates_remove_the_sampling_bias_of_j(multisine_run, tmp_path):
    machine, run, equation_error = multisine_run
    assert cli.main(['identify', str(run), '--simulate', '--out', str(tmp_path)]) == 0
    result = json.loads((tmp_path / 'identify.json').read_text())
    simulated = result['stribeck']['simulated']
    assert simulated['run'] and simulated['machines_per_jacobian'] == 6
    true = stribeck_truth(machine)
    for name in ('J', 'B', 'Tc', 'Ts', 'ws'):
        p = result['parameters'][name]
        lo, hi = p['ci95']
        assert lo <= true[name] <= hi, (name, true[name], p)     # J's too: no bias left
    assert result['parameters']['J']['value'] == pytest.approx(true['J'], rel=2e-3)
    assert 'none from the sampling' in result['known_bias']['J']
    for name in ('J', 'B', 'Tc', 'Ts', 'ws'):   # what it started from, in the same units
        assert simulated['equation_error_estimates'][name] == pytest.approx(
            equation_error['parameters'][name]['value'], rel=1e-12), name


def test_simulate_refuses_a_bag_that_did_not_record_its_machines_demand(tmp_path, capsys):
    # An imported measurement has the default machine's config.yaml but no demand (NaN).
    measured = Path(__file__).parents[2] / 'examples' / 'measured.csv'
    assert cli.main(['import', str(measured), '--out', str(tmp_path / 'meas')]) == 0
    capsys.readouterr()
    assert cli.main(['identify', str(tmp_path / 'meas'), '--simulate']) == 2
    err = capsys.readouterr().err
    assert 'did not record the demand' in err and err.count('\n') == 1
    assert not (tmp_path / 'meas' / 'identify.json').exists()


def test_an_output_error_fit_worse_than_the_equation_errors_is_not_used(
        multisine_run, tmp_path, monkeypatch):
    import dataclasses

    from axis_drive_ros.analysis import output_error as oe
    refine = oe.refine
    # Its residual made a million times the one it found: the candidates fit the worse.
    monkeypatch.setattr(oe, 'refine', lambda model, start: dataclasses.replace(
        found := refine(model, start), ss=found.ss * 1e12))
    _, run, equation_error = multisine_run
    assert cli.main(['identify', str(run), '--simulate', '--out', str(tmp_path)]) == 0
    result = json.loads((tmp_path / 'identify.json').read_text())
    simulated = result['stribeck']['simulated']
    assert not simulated['run'] and 'equation-error estimates are kept' in simulated['reason']
    assert result['parameters'] == equation_error['parameters']
