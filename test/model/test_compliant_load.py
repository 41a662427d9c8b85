# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The compliant load's outputs of one step, against the components' own equations
evaluated here (mutation pass on modules.py: with friction on, the runs are compared with
the stiff-solver reference only to 1e-3 m/s, too loose to see a term reported for the
wrong body, a wrong spring torque in the stick test, or a stuck slide's friction
extrapolated).

Which terms lie beyond the spring is docs/compliance.md's: the slide (its inertia and
the slideway friction) for an axial spring, everything beyond the driving pulley for a
belt.  A term beyond it acts at the far body's motion (``second_*``), the others at the
motor's; the far side's friction is linearised at the far body's own speed while the
spring's torque is below the far side's friction at ``v_s / sqrt 2`` (the Stribeck
peak) and the slide slower than ``v_s``, at the speed extrapolated over the step
otherwise."""

import math

import pytest

from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.modules import LoadModule

BEYOND = {'axial': {'slide_inertia', 'slideway_friction'},
          'torsional': {'driven_pulley', 'ballscrew_inertia', 'ballscrew_drag',
                        'slide_inertia', 'slideway_friction', 'bearings'}}
NON_INERTIAL = ('ballscrew_drag', 'slideway_friction', 'bearings')


def compliant_load(kind):
    return Machine.default().with_overrides([f'load.compliance.kind={kind}']).build_load()


EXCHANGE_PERIOD = Machine.default().run.exchange_period


def non_inertial(load, name, w):
    """``(torque, dT/dw)`` at the motor of one term at motor-shaft speed ``w``."""
    cp, bs = load.coupling, load.ballscrew
    if name == 'slideway_friction':
        f, df = load.slide.force_friction(w * cp.speed_b(bs.metres_per_rad))
        return (cp.torque_at_a(bs.torque_for_force(f)),
                cp.torque_at_a(bs.torque_for_force(df * cp.speed_b(bs.metres_per_rad))))
    screw = load.ballscrew.torque_drag if name == 'ballscrew_drag' else load.bearings.torque
    t, dt = screw(cp.speed_b(w))
    return cp.torque_at_a(t), cp.torque_at_a(dt * cp.speed_b(1.0))


def inertial(load, name, alpha):
    cp, bs = load.coupling, load.ballscrew
    a_screw = cp.speed_b(alpha)
    return {'driving_pulley': cp.torque_p1(alpha),
            'driven_pulley': cp.torque_at_a(cp.torque_p2(a_screw)),
            'ballscrew_inertia': cp.torque_at_a(bs.torque_inertia(a_screw)),
            'slide_inertia': cp.torque_at_a(bs.torque_for_force(
                load.slide.force_inertia(a_screw * bs.metres_per_rad)))}[name]


def side(load, kind, far, w):
    terms = [non_inertial(load, n, w) for n in NON_INERTIAL if (n in BEYOND[kind]) == far]
    return sum(t for t, _ in terms), sum(d for _, d in terms)


def far_limits(load, kind):
    """The stick test's bounds: spring torque (N*m) and far speed (rad/s)."""
    cp, bs = load.coupling, load.ballscrew
    stribeck = load.slide.p.stribeck_velocity / cp.speed_b(bs.metres_per_rad)
    return abs(side(load, kind, True, stribeck / math.sqrt(2.0))[0]), stribeck


def spring_state(load, kind, spring, damped, w2, alpha, alpha2):
    """Inputs whose spring torque is ``spring`` N*m, ``damped`` of it from the damping."""
    cp = load.compliance
    w = w2 + damped / cp.damping
    twist = (spring - damped) / cp.stiffness
    theta2 = 0.37
    return (theta2 + twist, w, alpha, theta2, w2, alpha2, 0.0)


def check_outputs(load, kind, u, stuck):
    theta, w, alpha, theta2, w2, alpha2, _ = u
    y = dict(zip(load.output_names(), load.update(3, None, u)))
    lookahead = 2.0 * EXCHANGE_PERIOD
    w_ref = w + lookahead * alpha
    w2_ref = w2 if stuck else w2 + lookahead * alpha2
    assert y['reference_speed'] == pytest.approx(w_ref, rel=1e-12)
    assert y['second_reference_speed'] == pytest.approx(w2_ref, rel=1e-12)
    for name in NON_INERTIAL:
        want = non_inertial(load, name, w2 if name in BEYOND[kind] else w)[0]
        assert y['torque_' + name] == pytest.approx(want, rel=1e-12, abs=1e-15), name
    for name in ('driving_pulley', 'driven_pulley', 'ballscrew_inertia', 'slide_inertia'):
        want = inertial(load, name, alpha2 if name in BEYOND[kind] else alpha)
        assert y['torque_' + name] == pytest.approx(want, rel=1e-12, abs=1e-15), name
    near, near_slope = side(load, kind, False, w_ref)
    far, far_slope = side(load, kind, True, w2_ref)
    for name, want in (('load_torque', near), ('load_torque_slope', near_slope),
                       ('second_torque', far), ('second_torque_slope', far_slope)):
        assert y[name] == pytest.approx(want, rel=1e-12, abs=1e-15), name
    check_totals(load, kind, y, theta2, w2, alpha2)


def check_totals(load, kind, y, theta2, w2, alpha2):
    """The sums, the slide's motion and forces, the spring's ports of one output."""
    cp, bs = load.coupling, load.ballscrew
    metres_per_rad = cp.speed_b(bs.metres_per_rad)
    force_per_torque = 1.0 / cp.torque_at_a(bs.torque_for_force(1.0))
    terms = ('driving_pulley', 'driven_pulley', 'ballscrew_inertia', 'ballscrew_drag',
             'slide_inertia', 'slideway_friction', 'bearings')
    inertias = {n: inertial(load, n, 1.0) for n in terms if n not in NON_INERTIAL}
    want = {'reflected_inertia': sum(j for n, j in inertias.items() if n not in BEYOND[kind]),
            'second_inertia': sum(j for n, j in inertias.items() if n in BEYOND[kind]),
            'stiffness': load.compliance.stiffness, 'damping': load.compliance.damping,
            'motor_angle_per_metre': 1.0 / metres_per_rad,
            'reaction_torque': sum(y['torque_' + n] for n in terms),
            'slide_position': theta2 * metres_per_rad, 'slide_speed': w2 * metres_per_rad,
            'slide_acceleration': alpha2 * metres_per_rad,
            'slide_force': (y['torque_slide_inertia'] + y['torque_slideway_friction'])
            * force_per_torque,
            'torque_cutting': 0.0, 'force_cutting': 0.0, 'torque_weight': 0.0,
            'force_weight': 0.0}
    want.update({'force_' + n: y['torque_' + n] * force_per_torque for n in terms})
    for name, value in want.items():
        assert y[name] == pytest.approx(value, rel=1e-12, abs=1e-15), name
    assert set(want) | {'torque_' + n for n in terms} | {
        'load_torque', 'load_torque_slope', 'reference_speed', 'second_torque',
        'second_torque_slope', 'second_reference_speed'} == set(y)     # every output


@pytest.mark.parametrize('kind', ['axial', 'torsional'])
def test_a_stuck_slide_is_linearised_at_its_own_speed(kind):
    load = compliant_load(kind)
    breakaway, stribeck = far_limits(load, kind)
    # 1 % below breakaway; with the damping's part of the torque reversed, or the far
    # speed added to the motor's, or the angles added, it would be above.
    u = spring_state(load, kind, 0.99 * breakaway, 0.02 * breakaway, 0.5 * stribeck,
                     120.0, 300.0)
    check_outputs(load, kind, u, stuck=True)


@pytest.mark.parametrize('kind', ['axial', 'torsional'])
def test_a_spring_above_breakaway_extrapolates_the_slide_speed(kind):
    load = compliant_load(kind)
    breakaway, stribeck = far_limits(load, kind)
    # 1 % above breakaway, the slide slow (either test alone would call it stuck)
    u = spring_state(load, kind, 1.01 * breakaway, 0.02 * breakaway, 0.5 * stribeck,
                     120.0, 300.0)
    check_outputs(load, kind, u, stuck=False)


@pytest.mark.parametrize('kind', ['axial', 'torsional'])
def test_a_fast_slide_extrapolates_its_speed(kind):
    load = compliant_load(kind)
    breakaway, stribeck = far_limits(load, kind)
    u = spring_state(load, kind, 0.5 * breakaway, 0.02 * breakaway, -1.5 * stribeck,
                     -80.0, 250.0)
    check_outputs(load, kind, u, stuck=False)


def test_a_rigid_loads_update_through_the_class_is_its_per_step_update():
    """A rigid load's instance steps with ``_update_rigid`` directly (its ``update`` is
    replaced at construction, so neither the scheduler nor a node calls the class's);
    :meth:`LoadModule.update` itself, called through the class, gives the same outputs."""
    m = Machine.default().with_overrides(['load.slide.gravity=negative'])
    load = m.build_load()
    u = (0.4, 35.0, 900.0, 0.0, 0.0, 0.0, 120.0)
    assert LoadModule.update(load, 5, None, u) == load.update(5, None, u)
    assert load.update(5, None, u) != load.update(5, None, u[:6] + (0.0,))  # the cut counts


def slide_forces(load, cut):
    """The outputs a cut of ``cut`` N and the slide's weight add (docstring of
    ``LoadModule._with_slide_forces``): beyond either spring, as the slide is."""
    cp, bs = load.coupling, load.ballscrew
    weight = load.slide.force_weight()
    torque = cp.torque_at_a(bs.torque_for_force(cut + weight))
    return {'second_torque': torque, 'reaction_torque': torque, 'slide_force': cut + weight,
            'torque_cutting': cp.torque_at_a(bs.torque_for_force(cut)), 'force_cutting': cut,
            'torque_weight': cp.torque_at_a(bs.torque_for_force(weight)),
            'force_weight': weight}


U = (0.5, 30.0, 400.0, 0.49, 29.0, 350.0)


@pytest.mark.parametrize('kind', ['axial', 'torsional'])
def test_a_cut_loads_the_far_side(kind):
    load = compliant_load(kind)
    y = dict(zip(load.output_names(), load.update(3, None, U + (120.0,))))
    base = dict(zip(load.output_names(), load.update(3, None, U + (0.0,))))
    extra = slide_forces(load, 120.0)
    for name, value in y.items():
        assert value == pytest.approx(base[name] + extra.get(name, 0.0), rel=1e-12,
                                      abs=1e-12), name


@pytest.mark.parametrize('kind', ['axial', 'torsional'])
@pytest.mark.parametrize('gravity, cut', [('negative', 0.0), ('positive', -75.0)])
def test_the_weight_of_a_vertical_slide_loads_the_far_side(kind, gravity, cut):
    load = Machine.default().with_overrides([f'load.compliance.kind={kind}',
                                             f'load.slide.gravity={gravity}']).build_load()
    assert load.slide.force_weight() != 0.0
    y = dict(zip(load.output_names(), load.update(3, None, U + (cut,))))
    extra = slide_forces(load, cut)
    for name in ('torque_cutting', 'force_cutting', 'torque_weight', 'force_weight'):
        assert y[name] == pytest.approx(extra[name], rel=1e-12, abs=1e-15), name
    # the far side's torque is its friction and bearings' (side()) plus both forces
    w2_ref = U[4] + 2.0 * EXCHANGE_PERIOD * U[5]
    assert y['second_torque'] == pytest.approx(
        side(load, kind, True, w2_ref)[0] + extra['second_torque'], rel=1e-12)
