# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Whole-axis behaviour of the default machine: the paper's Fig. 6 claims, coupling swaps."""

import numpy as np
import pytest

from axis_drive_ros.analysis.metrics import compute_metrics, slide_motion
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.modules import LOAD_TERMS
from axis_drive_ros.model.scheduler import LockstepScheduler, resolve_wiring, simulate

COUPLINGS = {
    'direct': ['load.coupling.kind=direct', 'load.coupling.ratio=1',
               'load.coupling.efficiency=1.0', 'load.coupling.driving_inertia=2e-4',
               'load.coupling.driven_inertia=2e-4'],
    'belt_2_to_1': ['load.coupling.kind=belt', 'load.coupling.ratio=2'],
    'gear_2_to_1': ['load.coupling.kind=gear', 'load.coupling.ratio=2',
                    'load.coupling.efficiency=0.97', 'load.coupling.driving_inertia=5e-5',
                    'load.coupling.driven_inertia=8e-4'],
}


@pytest.fixture(scope='module')
def default_run():
    machine = Machine.default()
    trace = simulate(machine)
    return machine, trace, compute_metrics(trace, machine['controller.demand'])


def test_fig6_rise_under_100ms_without_overshoot(default_run):
    machine, trace, metrics = default_run
    demand = machine['controller.demand']
    assert demand.profile == 'trapezoid'
    assert demand.peak_velocity == pytest.approx(5000 / 60e3)
    assert demand.acceleration == pytest.approx(2.0)  # a ramp, not a step
    assert metrics['rise_time_s'] < 0.1
    assert metrics['overshoot_pct'] < 0.5
    # Settles on the cruise speed, and back to rest within a few encoder counts.
    assert metrics['settling_time_s'] < 0.3
    counts_per_metre = trace['drive.encoder_counts_per_rad'][0] * trace[
        'load.motor_angle_per_metre'][0]
    assert metrics['steady_state_error_m'] < 5 / counts_per_metre


def test_following_error_at_cruise_is_v_over_kv(default_run):
    # A type-1 position loop follows a constant speed v with error v / Kv.
    machine, trace, metrics = default_run
    pc = machine['controller.position_controller']
    counts_per_rev = machine['drive.encoder'].counts_per_rev
    kv = (pc.dac_gain * pc.dac_scaling * pc.pot_setting * counts_per_rev
          / (2 * np.pi * machine['drive.tachometer'].gain))
    v = machine['controller.demand'].peak_velocity
    np.testing.assert_allclose(metrics['cruise_following_error_m'], v / kv, rtol=0.02)


def test_reaction_torque_terms_sum_and_slide_kinematics(default_run):
    machine, trace, _ = default_run
    total = sum(trace['load.torque_' + t] for t in LOAD_TERMS)
    np.testing.assert_allclose(trace['load.reaction_torque'], total, rtol=1e-12, atol=1e-12)
    # The load's outputs at step k describe the drive motion of step k.
    _, v = slide_motion(trace)
    np.testing.assert_allclose(trace['load.slide_speed'], v, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize('coupling', sorted(COUPLINGS))
def test_coupling_swap_touches_only_the_load_config(coupling):
    base = Machine.default()
    machine = base.with_overrides(COUPLINGS[coupling])
    assert machine.values['controller'] == base.values['controller']
    assert machine.values['drive'] == base.values['drive']
    trace = simulate(machine)
    metrics = compute_metrics(trace, machine['controller.demand'])
    assert np.all(np.isfinite(trace['drive.speed']))
    assert metrics['rise_time_s'] < 0.1
    assert metrics['overshoot_pct'] < 0.5
    # The controller takes the new transmission from the load: the slide reaches the demand.
    _, v = slide_motion(trace)
    peak = machine['controller.demand'].peak_velocity
    assert np.max(v) == pytest.approx(peak, rel=0.005)


def test_config_file_is_the_generated_default():
    with open('config/axis.yaml', encoding='utf-8') as f:
        assert f.read() == Machine.default().to_yaml()
    assert Machine.load('config/axis.yaml') == Machine.default()


def test_wiring_feeds_every_input_once():
    modules = list(Machine.default().build_modules())
    plan = resolve_wiring(modules)
    assert [len(p) for p in plan] == [len(m.INPUTS) for m in modules]
    with pytest.raises(ValueError, match='fed twice'):
        resolve_wiring(modules, wiring=(('drive.angle', 'load.motor_angle'),) * 2)
    with pytest.raises(ValueError, match='is not fed'):
        LockstepScheduler(modules, 1e-3, wiring=())


def test_time_is_integer_steps():
    machine = Machine.default().with_overrides(['run.duration=0.3', 'run.exchange_period=0.0003',
                                                'run.internal_step=0.0001'])
    trace = simulate(machine)
    assert len(trace.time) == machine.run.steps + 1 == 1001
    np.testing.assert_array_equal(trace.time, np.arange(1001) * 0.0003)
