# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Pure lockstep scheduler against the monolithic hybrid reference (analysis/reference.py).

Alignment: under the Jacobi schedule the load publishes at step k what it computed from the
drive's outputs of step k - 1, so the scheduler's ``load.*`` at index k is the slide at
t_(k-1).  The reference's ``load.*`` at index k is the slide at t_k.  Slide speeds are
therefore compared as ``sched[k + 1]`` against ``ref[k]``.

The reference is integrated with Radau at rtol = 1e-7 here (default 1e-10) to keep the
run time down; test_reference_is_converged shows that moves the result by < 1e-8 of the
peak speed, five orders below the 1e-3 bound.

The load linearises its friction about the predicted end-of-step speed and the drive
sub-steps near the amplifier limits; before those two changes this file caught a 0.18 %
error at slideway breakaway and a missed saturation inside a step.
"""

import numpy as np
import pytest

from axis_drive_ros.analysis.linear import linear_overrides
from axis_drive_ros.analysis.reference import simulate_reference
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate
from axis_drive_ros.model.tuning import tune

RTOL = 1e-7
BOUND = 1e-3          # 0.1 % of the peak slide speed
RATIOS = (0.1, 1.0, 10.0, 100.0)

def speed_error(machine, steps=None):
    """Max |slide speed (scheduler) - slide speed (reference)| / peak, at the same stamps."""
    ref = simulate_reference(machine, steps=steps, rtol=RTOL)
    sched = simulate(machine, steps=steps)
    peak = machine['controller.demand'].peak_velocity
    err = sched['load.slide_speed'] - ref['load.slide_speed']
    return float(np.max(np.abs(err)) / peak), sched, ref


def ratio_machine(ratio, base=None):
    """Machine with J_L / J_m = ratio (rotor inertia changed), gains re-tuned."""
    base = Machine.default() if base is None else base
    j_load = base.build_load().reflected_inertia
    m = base.with_overrides([f'drive.motor.rotor_inertia={j_load / ratio!r}'])
    return m.with_overrides(tune(m).overrides())


@pytest.fixture(scope='module')
def default_run():
    return speed_error(Machine.default())


@pytest.fixture(scope='module', params=RATIOS, ids=lambda r: f'JL/Jm={r:g}')
def ratio_run(request):
    m = ratio_machine(request.param)
    return (m, *speed_error(m))


def test_reference_is_converged():
    m = Machine.default()
    a = simulate_reference(m, steps=40, rtol=1e-10)
    b = simulate_reference(m, steps=40, rtol=RTOL)
    peak = m['controller.demand'].peak_velocity
    np.testing.assert_allclose(b['load.slide_speed'], a['load.slide_speed'], rtol=0,
                               atol=1e-8 * peak)


def test_reference_has_scheduler_outputs(default_run):
    _, sched, ref = default_run
    names = ('drive.speed', 'drive.angle', 'drive.current', 'drive.voltage',
             'drive.encoder_count', 'controller.command', 'load.slide_speed',
             'load.slide_position', 'load.reaction_torque')
    for name in names:
        assert ref[name].shape == sched[name].shape, name
    for module, outputs in sched.outputs.items():
        assert set(outputs) <= set(ref.outputs[module]), module


def test_reference_controller_is_sampled_with_one_step_delay(default_run):
    # Eq. 1 from the parameters: u[k+1] = clip(G2 G3 A (x*(t_k) N_per_m - n_enc[k])).
    _, _, ref = default_run
    m = Machine.default()
    pc, enc = m['controller.position_controller'], m['drive.encoder']
    cp, bs = m['load.coupling'], m['load.ballscrew']
    counts_per_metre = enc.counts_per_rev / bs.lead * cp.ratio
    error = ref['controller.demand_position'] * counts_per_metre - ref['drive.encoder_count']
    gain = pc.dac_gain * pc.dac_scaling * pc.pot_setting
    expected = np.clip(gain * error[:-1], -pc.dac_limit, pc.dac_limit)
    assert ref['controller.command'][0] == 0.0
    np.testing.assert_allclose(ref['controller.command'][1:], expected, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(
        ref['drive.encoder_count'], np.floor(ref['drive.angle'] * enc.counts_per_rev / 2 / np.pi))


def test_reference_load_outputs_are_at_the_sample_instant(default_run):
    _, _, ref = default_run
    m = Machine.default()
    cp, bs = m['load.coupling'], m['load.ballscrew']
    metres_per_rad = bs.lead / (2 * np.pi * cp.ratio)
    np.testing.assert_allclose(ref['load.slide_speed'], ref['drive.speed'] * metres_per_rad,
                               rtol=1e-14, atol=0)
    np.testing.assert_allclose(ref['load.slide_position'], ref['drive.angle'] * metres_per_rad,
                               rtol=1e-14, atol=0)


def test_default_split_does_not_diverge(default_run):
    err, sched, _ = default_run
    peak = Machine.default()['controller.demand'].peak_velocity
    assert np.all(np.isfinite(sched['load.slide_speed']))
    assert err < 1e-2
    assert np.max(np.abs(sched['load.slide_speed'])) < 1.05 * peak


def test_default_trapezoid_within_bound(default_run):
    err, _, _ = default_run
    assert err < BOUND          # measured 3.5e-4


def test_inertia_ratio_split_does_not_diverge(ratio_run):
    m, err, sched, _ = ratio_run
    peak = m['controller.demand'].peak_velocity
    assert np.all(np.isfinite(sched['load.slide_speed']))
    assert err < 1e-2
    assert np.max(np.abs(sched['load.slide_speed'])) < 1.05 * peak


def test_inertia_ratio_within_bound(ratio_run):
    _, err, _, _ = ratio_run
    assert err < BOUND          # measured 2.0e-4, 4.6e-4, 5.4e-4, 5.6e-4


@pytest.mark.parametrize('ratio', (None,) + RATIOS, ids=lambda r: f'JL/Jm={r}' if r else 'default')
def test_split_within_bound_without_slideway_friction(ratio):
    # With the slideway (Stribeck) friction off, the rest of the split (bearings, preload
    # drag, quantisation, saturation) on its own, over the first 420 steps.
    base = Machine.default().with_overrides(['load.slide.variable_friction=false'])
    m = base if ratio is None else ratio_machine(ratio, base)
    err, _, _ = speed_error(m, steps=420)
    assert err < BOUND          # measured 8.8e-5, 5.1e-5, 1.7e-4, 2.3e-4, 2.5e-4


def test_saturation_inside_a_step_is_resolved():
    # Linear plant (no friction, no quantisation) but with the current limit active:
    # the only split error left is the saturation handling.  Before the mode was checked
    # inside a step it was 8.95e-4 of peak whatever the internal step (the sub-steps were
    # never taken); measured now 1.2e-8, at internal_step 1e-6 as at 1e-4.
    base = ratio_machine(0.1)
    amp, pc = base['drive.amplifier'], base['controller.position_controller']
    limits = [f'drive.amplifier.current_limit={amp.current_limit!r}',
              f'drive.amplifier.bridge_voltage={amp.bridge_voltage!r}',
              f'drive.amplifier.current_loop_scaling={amp.current_loop_scaling!r}',
              f'controller.position_controller.dac_limit={pc.dac_limit!r}']
    m = base.with_overrides(linear_overrides(base) + limits + ['run.internal_step=1e-6'])
    err, sched, _ = speed_error(m, steps=120)
    assert np.max(np.abs(sched['drive.current_demand'])) == pytest.approx(
        amp.current_sense_gain * amp.current_limit)          # the limit is reached
    assert err < 1e-6
