# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""One rigid drive step against the step written here from its definition (DriveModule
docstring): the exact zero-order-hold step of ``z' = A z + B [u_c, T, 1]`` (scipy's
``expm`` of ``linear_system``), the load torque ``T + D (w_end - w_ref)`` linear in the
end-of-step speed, solved with ``numpy.linalg.solve``.

With ``internal_step = exchange_period`` a saturated step's one sub-step is as long as
the whole step, so the systems of both kinds of step are cached under the same step
length; the linear states below end within the margins whichever system takes them, so
a one-piece step in the wrong one is not redone (mutation pass on modules.py)."""

import numpy as np
import pytest
from scipy.linalg import expm

from axis_drive_ros.model.machine import Machine

TORQUE, SLOPE = 0.1, 0.01


def one_substep_drive():
    m = Machine.default().with_overrides(['run.internal_step=1e-3'])
    drive, load = m.build_drive(), m.build_load()
    assert drive.substeps == 1
    y = dict(zip(load.output_names(), load.initial_state()))
    return drive, y['reflected_inertia']


def state_for(drive, demand, current, speed):
    """A rigid state with the preamplifier's output ``demand`` (V), p2 = 0."""
    return (demand / drive.preamp.p.gain, 0.0, current, speed, 0.0, 0.0, 0.0)


def exact_linear_step(drive, load_inertia, x, command, w_ref):
    a, b = drive.linear_system(load_inertia, (0, 0))
    n, m = b.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = a, b
    e = expm(block * drive.dt)
    phi, gamma = e[:n, :n], e[:n, n:]
    rhs = phi @ np.array(x[:5]) + gamma @ np.array([command, TORQUE - SLOPE * w_ref, 1.0])
    lhs = np.eye(n)
    lhs[:, 3] -= gamma[:, 1] * SLOPE
    z1 = np.linalg.solve(lhs, rhs)
    return (*z1, TORQUE + SLOPE * (z1[3] - w_ref), load_inertia)


@pytest.mark.parametrize('demand, current, speed, command', [(0.0, 4.6, 80.0, 9.1),
                                                             (-9.7, -23.5, 75.0, 8.7)])
def test_after_steps_at_both_limits_a_linear_step_is_the_exact_linear_step(
        demand, current, speed, command):
    drive, load_inertia = one_substep_drive()
    for saturated, mode in ((state_for(drive, 30.0, 25.0, 0.0), (1, 0)),
                            (state_for(drive, 10.0, -20.0, 0.0), (0, 1))):
        assert drive.mode(*saturated[:3]) == mode
        drive.update(0, saturated, (0.0, TORQUE, SLOPE, 0.0, load_inertia))
    x = state_for(drive, demand, current, speed)
    want = exact_linear_step(drive, load_inertia, x, command, speed)
    assert drive.mode(*x[:3]) == drive.mode(*want[:3]) == (0, 0)
    got = drive.update(1, x, (command, TORQUE, SLOPE, speed, load_inertia))
    scale = np.maximum(np.abs(want), 1.0)
    assert np.max(np.abs(np.array(got) - want) / scale) < 1e-9


def test_a_current_limited_steps_applied_torque_is_the_torque_at_its_end_speed():
    drive, load_inertia = one_substep_drive()
    w_ref = 40.0
    x = state_for(drive, 30.0, 25.0, 39.0)
    assert drive.mode(*x[:3]) == (1, 0)
    got = drive.update(0, x, (0.0, TORQUE, SLOPE, w_ref, load_inertia))
    assert got[5] == pytest.approx(TORQUE + SLOPE * (got[3] - w_ref), rel=1e-12, abs=1e-15)
    assert got[3] != pytest.approx(w_ref, rel=1e-3)
