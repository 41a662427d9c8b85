# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Run metrics (analysis/metrics.py) against independent truths.

Synthetic traces whose overshoot (%), settling instant (2 % band), rise 10-90 %, RMS,
peaks and following errors are known in closed form; a machine tuned to overshoot,
against the python-control linear model of the same machine (analysis/linear.py);
an axis too weak to move; and the same run cut into chunks, which must give the same
numbers bit for bit.
"""

import json
import math

import numpy as np
import pytest

from axis_drive_ros import cli
from axis_drive_ros.analysis import linear
from axis_drive_ros.analysis.metrics import (
    RunMetrics,
    compute_metrics,
    following_warning,
    static_friction_and_drive_torque,
)
from axis_drive_ros.model.demand import DemandParams
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.modules import LOAD_TERMS
from axis_drive_ros.model.scheduler import Trace, simulate

DT = 1e-3
PEAK = 0.1                       # m/s
RAD_PER_M = 1256.0               # motor rad per slide metre
# Start and end of cruise off the sample grid: cruise ends at 0.3103 s, between steps
# 310 and 311; the motion ends at 0.4103 s.
DEMAND = DemandParams(profile='trapezoid', peak_velocity=PEAK, acceleration=1.0,
                      deceleration=1.0, start_time=0.0103, cruise_time=0.2)
LAST_CRUISE_STEP = 310
ROWS = 500                       # steps 0..499
LOAD_TORQUES = dict(zip(LOAD_TERMS, (-0.25, 0.5, 1.5, -2.0, 0.125, -0.75, 3.0)))


def speed_profile() -> np.ndarray:
    """Slide speed / PEAK: rest, a ramp over 48 steps from step 20, a 5 % peak, a dip."""
    r = np.zeros(ROWS)
    k = np.arange(ROWS)
    ramp = (k >= 20) & (k < 68)
    r[ramp] = (k[ramp] - 20) / 48.0
    r[68:LAST_CRUISE_STEP + 1] = 1.0
    r[72] = 1.05                 # the overshoot: 5 %
    r[90] = 0.97                 # the last sample outside the 2 % band
    r[LAST_CRUISE_STEP + 1:] = np.maximum(0.0, 1.0 - (k[LAST_CRUISE_STEP + 1:] - 310) / 100.0)
    return r


def synthetic(speed=None, error=None, current=None, torque=None, voltage=None, rows=ROWS):
    """A Trace with the signals the metrics read, everything else absent."""
    k = np.arange(rows)
    speed = PEAK * speed_profile()[:rows] if speed is None else speed
    demand_position = 1e-3 * k * DT                  # any demand: the error is what counts
    error = np.full(rows, 1e-6) if error is None else error
    zeros = np.zeros(rows)
    outputs = {
        'controller': {'demand_position': demand_position,
                       'demand_velocity': np.clip(speed_profile()[:rows], 0, 1) * PEAK},
        'drive': {'angle': (demand_position - error) * RAD_PER_M, 'speed': speed * RAD_PER_M,
                  'current': zeros if current is None else current,
                  'motor_torque': zeros if torque is None else torque,
                  'voltage': zeros if voltage is None else voltage},
        'load': {'motor_angle_per_metre': np.full(rows, RAD_PER_M),
                 **{'torque_' + t: np.full(rows, c) for t, c in LOAD_TORQUES.items()}},
    }
    return Trace(DT, outputs)


def test_overshoot_is_a_percentage_of_the_demanded_speed():
    m = compute_metrics(synthetic(), DEMAND)
    assert m['overshoot_pct'] == pytest.approx(5.0, rel=1e-9)
    assert m['peak_speed_m_per_s'] == pytest.approx(1.05 * PEAK, rel=1e-12)


def test_rise_10_90_interpolates_between_samples():
    # A ramp over 48 steps: 10 % at step 24.8, 90 % at step 63.2, so 38.4 steps apart.
    m = compute_metrics(synthetic(), DEMAND)
    assert m['rise_time_s'] == pytest.approx(38.4 * DT, abs=1e-12)


def test_settling_instant_is_the_sample_after_the_last_one_outside_the_band():
    # Outside the +-2 % band last at step 90: settled at t = 91 dt, counted from start_time.
    m = compute_metrics(synthetic(), DEMAND)
    assert m['settling_time_s'] == pytest.approx(91 * DT - DEMAND.start_time, abs=1e-12)


@pytest.mark.parametrize('enter_step, expected', [
    (LAST_CRUISE_STEP, LAST_CRUISE_STEP * DT - DEMAND.start_time),   # the last sample in cruise
    (LAST_CRUISE_STEP + 1, None),                                     # only after cruise ended
])
def test_settling_at_the_end_of_a_cruise_that_ends_between_samples(enter_step, expected):
    v = PEAK * speed_profile()
    v[90:enter_step] = 0.9 * PEAK
    m = compute_metrics(synthetic(speed=v), DEMAND)
    assert m['settling_time_s'] == (None if expected is None else pytest.approx(expected,
                                                                                abs=1e-12))


def test_settling_is_undefined_when_the_run_ends_outside_the_band():
    v = PEAK * speed_profile()
    v[200:] = 0.5 * PEAK
    m = compute_metrics(synthetic(speed=v[:250], rows=250), DEMAND)
    assert m['settling_time_s'] is None


def test_rms_is_the_root_mean_square_and_peaks_are_absolute():
    # Whole periods of a sine: mean(sin) = 0 and mean(sin^2) = 1/2, so the RMS of
    # c + a sin is sqrt(c^2 + a^2 / 2); its mean is c and its mean magnitude differs.
    k = np.arange(ROWS)
    current = -2.0 + 3.0 * np.sin(2 * np.pi * k / 20)          # peak |i| = 5 (at -5 A)
    torque = 1.5 * (-1.0) ** k                                 # mean 0, RMS 1.5
    voltage = np.full(ROWS, -12.0)
    voltage[333] = -20.0
    m = compute_metrics(synthetic(current=current, torque=torque, voltage=voltage), DEMAND)
    assert m['rms_current_a'] == pytest.approx(math.sqrt(4.0 + 4.5), rel=1e-12)
    assert m['rms_torque_nm'] == pytest.approx(1.5, rel=1e-12)
    assert m['peak_current_a'] == pytest.approx(5.0, rel=1e-12)
    assert m['peak_torque_nm'] == pytest.approx(1.5, rel=1e-12)
    assert m['peak_voltage_v'] == pytest.approx(20.0, rel=1e-12)
    for term, c in LOAD_TORQUES.items():
        assert m[f'rms_torque_{term}_nm'] == pytest.approx(abs(c), rel=1e-12)


def test_following_errors():
    error = np.full(ROWS, 2e-6)
    error[150] = -40e-6                           # the largest in magnitude is negative
    error[LAST_CRUISE_STEP] = 7e-6                # the sample closest to the end of cruise
    error[-1] = -3e-6                             # the motion has ended (0.4103 s < 0.499 s)
    m = compute_metrics(synthetic(error=error), DEMAND)
    assert m['max_following_error_m'] == pytest.approx(40e-6, rel=1e-9)
    assert m['max_following_error_um'] == pytest.approx(40.0, rel=1e-9)
    assert m['cruise_following_error_m'] == pytest.approx(7e-6, rel=1e-9)
    assert m['steady_state_error_m'] == pytest.approx(3e-6, rel=1e-9)
    assert m['steady_state_error_um'] == pytest.approx(3.0, rel=1e-9)
    # Stopped at step 410 (0.410 s), before the motion's end: no steady state yet.
    short = compute_metrics(synthetic(error=error[:411], rows=411), DEMAND)
    assert short['steady_state_error_m'] is None and short['duration_s'] == pytest.approx(0.41)
    assert short['steps'] == 410


@pytest.fixture(scope='module')
def short_default_run():
    m = Machine.default().with_overrides(['run.duration=0.45'])
    return m, simulate(m)


def test_chunks_give_the_whole_runs_metrics_bit_for_bit(short_default_run):
    machine, trace = short_default_run
    demand = machine['controller.demand']
    whole = compute_metrics(trace, demand)
    cuts = [0, 1, 2, 57, 200, 311, 312, len(trace)]
    metrics = RunMetrics(demand, trace.dt)
    for a, b in zip(cuts, cuts[1:]):
        metrics.add(Trace(trace.dt, {mod: {n: v[a:b] for n, v in outs.items()}
                                     for mod, outs in trace.outputs.items()}, first_step=a))
    assert metrics.result() == whole
    with pytest.raises(ValueError, match='expected'):
        metrics.add(trace)


@pytest.mark.parametrize('pot_setting', [40.0, 55.0])
def test_overshoot_of_a_machine_tuned_to_overshoot_matches_the_linear_model(pot_setting):
    # A position gain 7-10x the default's gives a lightly damped loop; with friction,
    # quantisation and limits off (linear.linear_overrides) the simulated axis is the
    # python-control model of the same machine, sampled the same way.
    base = Machine.default()
    machine = base.with_overrides(linear.linear_overrides(base) + [
        f'controller.position_controller.pot_setting={pot_setting!r}'])
    p = machine['controller.demand']
    metrics = compute_metrics(simulate(machine), p)
    t, v = linear.slide_speed_response(machine, linear.demand_positions(machine))
    predicted = (np.max(v) - p.peak_velocity) / p.peak_velocity * 100.0
    assert predicted > 2.0
    assert metrics['overshoot_pct'] == pytest.approx(predicted, rel=1e-6)
    t_decel = p.start_time + p.peak_velocity / p.acceleration + p.cruise_time
    outside = np.flatnonzero((t >= p.start_time) & (t <= t_decel)
                             & (np.abs(v - p.peak_velocity) > 0.02 * p.peak_velocity))
    settled = t[outside[-1] + 1]
    expected = settled - p.start_time if settled <= t_decel else None
    assert metrics['settling_time_s'] == (None if expected is None
                                          else pytest.approx(expected, abs=1e-9))


def test_motionless_axis_has_no_settling_rise_or_overshoot():
    # A 1 m lead: the slideway friction reflected to the motor exceeds what the drive gives.
    machine = Machine.default().with_overrides(['load.ballscrew.lead=1.0'])
    metrics = compute_metrics(simulate(machine), machine['controller.demand'])
    assert metrics['peak_speed_m_per_s'] < 1e-3 * machine['controller.demand'].peak_velocity
    assert metrics['settling_time_s'] is None
    assert metrics['rise_time_s'] is None and metrics['overshoot_pct'] is None
    assert 'did not follow the demand' in following_warning(metrics)


def test_default_run_has_no_following_warning(short_default_run):
    machine, trace = short_default_run
    assert following_warning(compute_metrics(trace, machine['controller.demand']),
                             machine) is None


@pytest.mark.parametrize('lead', [0.01, 1.0])
def test_static_friction_against_the_drive_torque_closed_form(lead):
    # Breakaway F_s = r (mu (M g + N) + F_seal) at the slide; at the screw F_s lead /
    # (2 pi eta_s) plus the preload drag; at the motor / (i eta_c).  Drive: Kt I_max.
    machine = Machine.default().with_overrides([f'load.ballscrew.lead={lead}'])
    sl, bs, cp = machine['load.slide'], machine['load.ballscrew'], machine['load.coupling']
    breakaway = sl.breakaway_ratio * (sl.friction_coefficient * (sl.mass * 9.80665
                                                                 + sl.normal_load)
                                      + sl.seal_drag)
    screw = breakaway * lead / (2 * math.pi * bs.efficiency) + bs.preload_drag
    friction, drive = static_friction_and_drive_torque(machine)
    assert friction == pytest.approx(screw / (cp.ratio * cp.efficiency), rel=1e-9)
    assert drive == pytest.approx(machine['drive.motor'].torque_constant
                                  * machine['drive.amplifier'].current_limit, rel=1e-12)
    # The friction alone, on metrics of an axis that did move, is reason to warn.
    moving = {'peak_speed_m_per_s': 0.08, 'peak_demand_speed_m_per_s': 0.08}
    warning = following_warning(moving, machine)
    assert (warning is not None) == (lead == 1.0)
    if warning:
        assert f'{friction:.3g} N*m is above the {drive:.3g} N*m' in warning


def test_run_of_a_motionless_axis_warns_and_writes_null(tmp_path, capsys):
    out = tmp_path / 'run'
    assert cli.main(['run', '--mode', 'pure', '--quiet', '--out', str(out),
                     '--set', 'load.ballscrew.lead=1.0']) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('axis-sim: warning: the axis did not follow')
    metrics = json.loads((out / 'metrics.json').read_text())
    assert metrics['settling_time_s'] is None and metrics['rise_time_s'] is None
    capsys.readouterr()
    assert cli.main(['analyze', str(out), '--json']) == 0
    assert 'did not follow the demand' in capsys.readouterr().err


def test_a_sine_demand_never_ends_so_has_no_steady_state_error():
    """A sine's motion has no end (motion_end is infinite): metrics, not an OverflowError."""
    sine = DemandParams(profile='sine', peak_velocity=PEAK, frequency=5.0)
    k = np.arange(ROWS)
    current = 3.0 * np.sin(2 * np.pi * k / 20)                 # whole periods: RMS 3 / sqrt 2
    m = compute_metrics(synthetic(current=current), sine)
    assert m['steady_state_error_m'] is None and m['rise_time_s'] is None
    assert m['rms_current_a'] == pytest.approx(3.0 / math.sqrt(2.0), rel=1e-12)
    assert m['max_following_error_m'] == pytest.approx(1e-6, rel=1e-12)
