# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Each module's outputs are what their declared names say, by name.

A module returns a plain tuple (nothing per step beyond it); its ``OUTPUTS`` name the
entries, and everything downstream (wiring, topics, bags, the reference) reads them by
those names.  Here every named output of every module is computed again from the module's
components, at a state where all of them differ, so a reordered, missing or extra entry
(declaration and return out of step) fails.
"""

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.system import MODULES, OPTIONAL

RTOL = 1e-12
STANDARD_GRAVITY = 9.80665   # m/s^2, CGPM 1901
DT = Machine.default().run.exchange_period


def _expected_controller(controller, k, x):
    position, velocity, acceleration = (float(v[0]) for v in controller.demand.sample(
        np.array([k * controller.dt])))
    return {'command': x[0], 'demand_position': position, 'demand_velocity': velocity,
            'demand_acceleration': acceleration, 'following_error': x[1],
            'command_gain': controller.controller.gain,
            'following_error_limit': controller.controller.p.following_error_limit}


def _expected_drive(drive, k, x):
    p1, p2, i, w, theta, t_applied, load_inertia = x[:7]
    theta2, w2 = theta, w   # a rigid transmission: the motor's own motion
    acceleration = None
    if len(x) > 7:   # compliant: the spring's torque on the motor side, the far motion
        w2, twist, t2_applied, stiffness, damping, j2 = x[7:13]
        spring = stiffness * twist + damping * (w - w2)
        t_applied += spring
        theta2 = theta - twist
        acceleration = (spring - t2_applied) / j2
    u_p = drive.preamp.output(np.array([p1, p2]))
    pre = drive.preamp.p
    alpha = drive.motor.derivatives(np.array([i, w, theta]), 0.0, t_applied, load_inertia)[1]
    return {'angle': theta, 'speed': w,
            'acceleration': alpha,
            'encoder_count': drive.encoder.count(theta),
            'encoder_counts_per_rad': drive.encoder.counts_per_rad,
            'tacho_voltage': drive.tacho.voltage(w), 'current': i,
            'voltage': drive.amp.voltage(u_p, i),
            'motor_torque': drive.motor.torque(np.array([i, w, theta])),
            'current_demand': drive.amp.clamped_demand(u_p), 'load_torque_applied': t_applied,
            'preamp_gain': pre.gain, 'preamp_t1': pre.t1, 'preamp_t2': pre.t2,
            'preamp_t3': pre.t3, 'second_angle': theta2, 'second_speed': w2,
            'second_acceleration': alpha if acceleration is None else acceleration}


def _load_terms(load, w, alpha):
    """The eq. 5 terms at the motor for motor speed ``w`` and acceleration ``alpha``."""
    cp, bs, sl, br = load.coupling, load.ballscrew, load.slide, load.bearings
    at_motor = cp.torque_at_a
    w2, a2 = cp.speed_b(w), cp.speed_b(alpha)
    return {'driving_pulley': cp.torque_p1(alpha),
            'driven_pulley': at_motor(cp.torque_p2(a2)),
            'ballscrew_inertia': at_motor(bs.torque_inertia(a2)),
            'ballscrew_drag': at_motor(bs.torque_drag(w2)[0]),
            'slide_inertia': at_motor(bs.torque_for_force(sl.force_inertia(
                a2 * bs.metres_per_rad))),
            'slideway_friction': at_motor(bs.torque_for_force(sl.force_friction(
                w2 * bs.metres_per_rad)[0])),
            'bearings': at_motor(br.torque(w2)[0])}


def _load_torque(load, w):
    terms = _load_terms(load, w, 0.0)
    return terms['ballscrew_drag'] + terms['slideway_friction'] + terms['bearings']


def _slope(torque, w):
    h = 1e-6 * abs(w)
    return (torque(w + h) - torque(w - h)) / (2 * h)


def _expected_load(load, k, u):
    theta, w, alpha = u[:3]
    cp, bs = load.coupling, load.ballscrew
    metres_per_rad = cp.speed_b(bs.metres_per_rad)
    newton_per_motor_torque = 1.0 / cp.torque_at_a(bs.torque_for_force(1.0))
    inertial = _load_terms(load, w, 1.0)
    w_ref = w + 2.0 * DT * alpha   # the speed predicted for the end of the step
    if load.compliance.p.kind == 'torsional':
        # Everything beyond the driving pulley turns with the second inertia.
        theta2, w2, alpha2 = u[3:6]   # the far motion, as the drive integrates it
        k_t, c_t = load.compliance.stiffness, load.compliance.damping
        j2 = sum(inertial[t] for t in ('driven_pulley', 'ballscrew_inertia', 'slide_inertia'))
        terms = _load_terms(load, w2, alpha2)
        terms['driving_pulley'] = cp.torque_p1(alpha)
        w2_ref = w2 + 2.0 * DT * alpha2   # sliding (41 rad/s): as the motor side
        second = {'stiffness': k_t, 'damping': c_t, 'second_inertia': j2,
                  'second_torque': _load_torque(load, w2_ref),
                  'second_torque_slope': _slope(lambda v: _load_torque(load, v), w2_ref),
                  'second_reference_speed': w2_ref}
        near_torque = near_slope = 0.0
        reflected, slide = inertial['driving_pulley'], (theta2, w2, alpha2)
    else:
        terms = _load_terms(load, w, alpha)
        second = dict.fromkeys(('stiffness', 'damping', 'second_inertia', 'second_torque',
                                'second_torque_slope', 'second_reference_speed'), 0.0)
        near_torque = _load_torque(load, w_ref)
        near_slope = _slope(lambda v: _load_torque(load, v), w_ref)
        reflected = sum(inertial[t] for t in ('driving_pulley', 'driven_pulley',
                                              'ballscrew_inertia', 'slide_inertia'))
        slide = (theta, w, alpha)
    out = {'reflected_inertia': reflected, 'load_torque': near_torque,
           'load_torque_slope': near_slope,
           'reference_speed': w_ref, 'motor_angle_per_metre': 1.0 / metres_per_rad,
           'reaction_torque': sum(terms.values()),
           'slide_position': slide[0] * metres_per_rad, 'slide_speed': slide[1] * metres_per_rad,
           'slide_acceleration': slide[2] * metres_per_rad,
           'slide_force': (terms['slide_inertia'] + terms['slideway_friction'])
           * newton_per_motor_torque, **second}
    out.update({'torque_' + t: v for t, v in terms.items()})
    out.update({'force_' + t: v * newton_per_motor_torque for t, v in terms.items()})
    # The cut's force at the slide, through the screw and the coupling; on the slide's
    # side of a spring.
    force = u[6]
    cut = cp.torque_at_a(bs.torque_for_force(force))
    beyond = 'second_torque' if load.compliance.p.kind == 'torsional' else 'load_torque'
    out[beyond] += cut
    out['reaction_torque'] += cut
    out['slide_force'] += force
    out.update({'torque_cutting': cut, 'force_cutting': force})
    # A vertical slide's weight less its counterweight's, against positive motion when
    # gravity points to negative positions, likewise at the slide.
    sl = load.slide.p
    weight = {'none': 0.0, 'negative': 1.0, 'positive': -1.0}[sl.gravity] * (
        sl.mass - sl.counterweight_mass) * STANDARD_GRAVITY
    held = cp.torque_at_a(bs.torque_for_force(weight))
    out[beyond] += held
    out['reaction_torque'] += held
    out['slide_force'] += weight
    out.update({'torque_weight': held, 'force_weight': weight})
    return out


def _expected_cutting_force(cut, k, x):
    return {'cutting_force': cut.cutting.force(k * cut.dt)}


def _expected_interpolator(interpolator, k, x):
    demand = interpolator.plan.sample(np.array([k + 1]))   # a step ahead, of X
    return {name: float(getattr(demand, name)[0, 0])
            for name in ('position', 'velocity', 'acceleration')}


def _expected_interpolated_controller(controller, k, x):
    return {'command': x[0], 'demand_position': x[2], 'demand_velocity': x[3],
            'demand_acceleration': x[4], 'following_error': x[1],
            'command_gain': controller.controller.gain,
            'following_error_limit': controller.controller.p.following_error_limit}


TORSIONAL = ['load.compliance.kind=torsional']
VERTICAL = ['load.slide.gravity=positive', 'load.slide.counterweight_mass=40']
CUT = ['cutting_force.cutting.profile=step', 'cutting_force.cutting.force=250.0',
       'cutting_force.cutting.start_time=0.05']
PROGRAM = [f"interpolator.program.file={Path(__file__).parent.parent / 'data' / 'x_move.nc'}"]
CASES = [
    # (module, overrides, what the test computes, step, state or inputs, the module's outputs)
    ('controller', [], _expected_controller, 120, (0.37, 2.1e-5),
     lambda m, k, x: m.output(k, x)),
    ('drive', [], _expected_drive, 7, (0.011, 0.23, 1.7, 41.0, 3.3, 0.052, 4.4e-4),
     lambda m, k, x: m.output(k, x)),
    ('drive', TORSIONAL, _expected_drive, 7,
     (0.011, 0.23, 1.7, 41.0, 3.3, 0.052, 4.4e-4, 40.2, 1.3e-3, 0.031, 1.1e3, 0.07, 2.3e-3),
     lambda m, k, x: m.output(k, x)),
    ('load', [], _expected_load, 9, (3.3, 41.0, 260.0, 3.3, 41.0, 260.0, 157.0),
     lambda m, k, u: m.update(k, None, u)),
    ('load', TORSIONAL, _expected_load, 9, (3.3, 41.0, 260.0, 3.29, 40.2, 255.0, -157.0),
     lambda m, k, u: m.update(k, None, u)),
    ('load', VERTICAL, _expected_load, 9, (3.3, 41.0, 260.0, 3.3, 41.0, 260.0, 157.0),
     lambda m, k, u: m.update(k, None, u)),
    ('load', [*TORSIONAL, *VERTICAL[:1]], _expected_load, 9,
     (3.3, 41.0, 260.0, 3.29, 40.2, 255.0, -157.0), lambda m, k, u: m.update(k, None, u)),
    ('cutting_force', CUT, _expected_cutting_force, 120, (), lambda m, k, x: m.output(k, x)),
    ('interpolator', PROGRAM, _expected_interpolator, 40, (), lambda m, k, x: m.output(k, x)),
    ('controller', PROGRAM, _expected_interpolated_controller, 120,
     (0.37, 2.1e-5, 3.1e-3, 0.049, -1.2), lambda m, k, x: m.output(k, x)),
]
SLOPES = ('load_torque_slope', 'second_torque_slope')
SLOPE_RTOL = 1e-6   # a slope against a central difference
EQUAL_BY_DESIGN = {('angle', 'second_angle'), ('speed', 'second_speed'),
                   ('acceleration', 'second_acceleration')}
"""Outputs equal for a rigid transmission (the motor's own motion); zeros may coincide."""


def test_every_module_is_checked():
    assert {case[0] for case in CASES} == {spec.name for spec in (*MODULES, *OPTIONAL)}


@pytest.mark.parametrize('case', CASES, ids=lambda c: '-'.join([c[0], *c[1]]))
def test_declared_outputs_are_what_the_module_returns(case):
    name, overrides, expect, k, x, outputs = case
    module = Machine.default().with_overrides(overrides).build(name)
    returned = outputs(module, k, x)
    expected = expect(module, k, x)
    assert len(returned) == len(type(module).OUTPUTS)
    assert set(expected) == set(module.output_names())
    # Distinct values: a swap of any two entries cannot go unnoticed.
    for (a, va), (b, vb) in itertools.combinations(expected.items(), 2):
        if va or vb:
            assert (a, b) in EQUAL_BY_DESIGN or not math.isclose(
                va, vb, rel_tol=1e-6, abs_tol=1e-300), (a, b)
    for output, value in zip(module.output_names(), returned, strict=True):
        rtol = SLOPE_RTOL if output in SLOPES else RTOL
        assert value == pytest.approx(expected[output], rel=rtol, abs=0), output


@pytest.mark.parametrize('kind', ['rigid', 'axial', 'torsional'])
def test_each_stepping_is_the_modules_own_step_less_its_constants(kind):
    # The pure scheduler steps each module as its Stepping for the run says (the ports
    # its configuration has): step after step, its outputs followed by its constants must
    # be the module's own full step's, bit for bit, fed by the full wiring; and a compliant
    # load leaves out none of its spring's ports (they feed the drive's integration).
    from axis_drive_ros.model.scheduler import LockstepScheduler, gather
    machine = Machine.default().with_overrides(
        [f'load.compliance.kind={kind}', 'run.duration=0.3'])
    modules = machine.build_modules()
    scheduler = LockstepScheduler(modules, machine.run.exchange_period)
    steppings = scheduler.steppings
    full = [m.initial_state() for m in modules]
    fast = [s.initial_state() for s in steppings]
    for k in range(machine.run.steps):
        ys = [m.output(k, x) for m, x in zip(modules, full)]
        yf = [s.output(k, x) for s, x in zip(steppings, fast)]
        for m, s, y, f in zip(modules, steppings, ys, yf):
            left_out = [s.constants[n] if n in s.constants else f[m.output_index(s.copies[n])]
                        for n in m.output_names()[len(f):]]
            assert np.array([*f, *left_out]).tobytes() == np.array(y).tobytes(), (m.NAME, k)
        full = [m.update(k, x, gather(ys, src))
                for m, x, src in zip(modules, full, scheduler.plan)]
        fast = [s.update(k, x, gather(yf, src))
                for s, x, src in zip(steppings, fast, scheduler.sources)]
    by_name = dict(zip((m.NAME for m in modules), steppings))
    assert len(by_name['load'].constants) == (10 if kind == 'rigid' else 0)
    assert by_name['drive'].inputs == (5 if kind == 'rigid' else len(modules[1].INPUTS))
    assert len(by_name['drive'].copies) == (3 if kind == 'rigid' else 0)
