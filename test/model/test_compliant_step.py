# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""One compliant drive step with friction slopes, against the step written here from its
definition (MODEL.md, "The coupling problem"; DriveModule docstring): the exact
zero-order-hold step of ``z' = A z + B [u_c, T1, 1, T2]`` (scipy's ``expm``), with each
side's torque ``T + D (w_end - w_ref)`` linear in its own end-of-step speed, solved as
one 7 x 7 linear system (``numpy.linalg.solve``).  ``A`` and ``B`` are
``compliant_system``'s, checked against the two-mass model elsewhere (test_compliance).

The slopes are set large enough that the implicit terms move the end state well beyond
rounding (mutation pass on modules.py: with friction on, the runs are compared with the
stiff-solver reference only to 1e-3 m/s, too loose to see a wrong implicit solve, and
without friction the slopes are 0).  The linear state also has preamplifier and
current states that put the amplifier far beyond its limits if any of them is read in
another's place, so a wrong linearity test takes the sub-stepped path, which with
slopes ends elsewhere."""

import numpy as np
import pytest
from scipy.linalg import expm

from axis_drive_ros.model.machine import Machine

SUBSTEPS = 10


def compliant_modules(kind, extra=()):
    m = Machine.default().with_overrides([f'load.compliance.kind={kind}', *extra])
    return m.build_drive(), m.build_load()


def structure_of(load):
    y = dict(zip(load.output_names(), load.initial_state()))
    return (y['reflected_inertia'], y['stiffness'], y['damping'], y['second_inertia'])


def implicit_step(drive, structure, mode, z, h, command, torques, slopes, refs):
    """End state and applied torques of one step of length ``h`` in ``mode``."""
    a, b = drive.compliant_system(structure, mode)
    n, m = b.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = a, b
    e = expm(block * h)
    phi, gamma = e[:n, :n], e[:n, n:]
    (t1, t2), (d1, d2), (r1, r2) = torques, slopes, refs
    rhs = phi @ z + gamma @ np.array([command, t1 - d1 * r1, 1.0, t2 - d2 * r2])
    lhs = np.eye(n)
    lhs[:, 3] -= gamma[:, 1] * d1          # T1 = ... + d1 w1, w1 = z1[3]
    lhs[:, 5] -= gamma[:, 3] * d2          # T2 = ... + d2 w21, w21 = z1[5]
    z1 = np.linalg.solve(lhs, rhs)
    return z1, (t1 + d1 * (z1[3] - r1), t2 + d2 * (z1[5] - r2))


def amplifier_mode(drive, z):
    """``(current, voltage)`` saturation of the amplifier at ``z``, from the components."""
    pre, amp = drive.preamp.p, drive.amp
    demand = pre.gain * (z[0] + pre.t1 * z[1])
    clamped = min(max(demand, -amp.demand_limit), amp.demand_limit)
    voltage = amp.gain * (clamped - amp.p.current_sense_gain * z[2])
    return (int(np.sign(demand)) if abs(demand) > amp.demand_limit else 0,
            int(np.sign(voltage)) if abs(voltage) > amp.p.bridge_voltage else 0)


def within_margin(drive, z, margin=0.8):
    pre, amp = drive.preamp.p, drive.amp
    demand = pre.gain * (z[0] + pre.t1 * z[1])
    voltage = amp.gain * (demand - amp.p.current_sense_gain * z[2])
    return (abs(demand) <= margin * amp.demand_limit
            and abs(voltage) <= margin * amp.p.bridge_voltage)


def step_inputs(structure, command, torques, slopes, refs):
    (t1, t2), (d1, d2), (r1, r2) = torques, slopes, refs
    load_inertia, stiffness, damping, second_inertia = structure
    return (command, t1, d1, r1, load_inertia, stiffness, damping, second_inertia,
            t2, d2, r2)


def drive_state(z, structure, applied=(0.0, 0.0)):
    """The drive's compliant state for ``z = [p1, p2, i, w, theta, w2, twist]``."""
    return (*z[:5], applied[0], structure[0], z[5], z[6], applied[1], *structure[1:])


def check_step(drive, structure, z, command, torques, slopes, refs, z1, applied):
    got = drive.update(7, drive_state(z, structure, (0.3, -0.2)),
                       step_inputs(structure, command, torques, slopes, refs))
    want = drive_state(z1, structure, applied)
    scale = np.maximum(np.abs(want), 1.0)
    assert np.max(np.abs(np.array(got) - want) / scale) < 1e-9


# p1 + t1 p2 puts the demand near 0.5 i (the current held); p2, i and w, read in another's
# place, put the demand or the voltage tens of times beyond their limits.
CRUISE = np.array([-8.7e-6, 1e-3, 2.0, 50.0, 3.0, 49.5, 2e-4])


@pytest.mark.parametrize('kind, extra', [('axial', ()), ('torsional', ()),
                                         ('axial', ('load.compliance.axial_damping=0.0',))])
@pytest.mark.parametrize('slopes', [(1.0, 3.5), (-0.4, 3.5), (1.0, -2.0)])
def test_a_linear_step_with_friction_slopes_is_the_implicit_exact_step(kind, extra, slopes):
    drive, load = compliant_modules(kind, extra)
    structure = structure_of(load)
    command = drive.tacho.p.gain * CRUISE[3]
    torques, refs = (0.25, 0.4), (51.0, 49.0)
    used = tuple(max(d, 0.0) for d in slopes)     # a falling torque is not made implicit
    z1, applied = implicit_step(drive, structure, (0, 0), CRUISE, drive.dt, command, torques,
                                used, refs)
    assert within_margin(drive, CRUISE) and within_margin(drive, z1)   # one piece
    # the slopes matter: without them the end speeds differ by far more than the bound
    z0, _ = implicit_step(drive, structure, (0, 0), CRUISE, drive.dt, command, torques,
                          (0.0, 0.0), refs)
    if used[1]:
        assert abs(z0[5] - z1[5]) > 1e-3 * abs(z1[5])
    check_step(drive, structure, CRUISE, command, torques, slopes, refs, z1, applied)


# Demand twice the limit throughout the step, the voltage within its limit: current-limited.
LIMITED = np.array([2.2e-5, 5e-4, 29.0, 10.0, 0.5, 9.8, 1e-4])


@pytest.mark.parametrize('kind', ['axial', 'torsional'])
def test_a_current_limited_step_is_ten_implicit_exact_sub_steps(kind):
    drive, load = compliant_modules(kind)
    structure = structure_of(load)
    command, torques, slopes, refs = 2.0, (0.25, 0.4), (1.0, 3.5), (10.5, 9.9)
    assert drive.substeps == SUBSTEPS
    h, z, applied = drive.dt / SUBSTEPS, LIMITED, None
    for _ in range(SUBSTEPS):
        mode = amplifier_mode(drive, z)
        assert mode == (1, 0)
        z, applied = implicit_step(drive, structure, mode, z, h, command, torques, slopes,
                                   refs)
    assert amplifier_mode(drive, z) == (1, 0)       # no sub-step changed mode
    check_step(drive, structure, LIMITED, command, torques, slopes, refs, z, applied)


def test_a_rigid_drives_update_with_every_input_is_its_rigid_step():
    """A node passes the drive every input; with a rigid load (stiffness 0) that is the
    step the pure scheduler takes with the first five (``stepping``)."""
    drive = Machine.default().build_drive()
    rigid = drive.stepping({'load_stiffness': 0.0})
    x = (*CRUISE[:5], 0.3, 1e-3)
    u = (0.4, 0.25, 1.0, 51.0, 1e-3)
    every = u + (0.0,) * (len(drive.INPUTS) - len(u))
    assert rigid.inputs == len(u)
    assert drive.update(7, x, every) == rigid.update(7, x, u)
    assert drive.update(7, x, every) != rigid.update(7, x, (0.5, *u[1:]))   # it is read


def test_the_saturation_mode_is_the_amplifiers_at_every_limit():
    """``mode`` against the amplifier's equations (eq. 3): the current limit where the
    demand is beyond it either way, the voltage limit where the bridge voltage of the
    clamped demand is; a grid through all nine modes."""
    drive = Machine.default().build_drive()
    pre = drive.preamp.p
    seen = set()
    for demand in (-30.0, -10.0, 0.0, 10.0, 30.0):
        for current in (-60.0, -30.0, -20.0, 0.0, 20.0, 30.0, 60.0):
            p2 = 1e-3
            z = (demand / pre.gain - pre.t1 * p2, p2, current)
            want = amplifier_mode(drive, z)
            assert drive.mode(*z) == want, (demand, current)
            seen.add(want)
    assert len(seen) == 9
