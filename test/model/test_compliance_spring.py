# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The compliant transmission's spring reflected to the motor (k g^2 / eta, docs/compliance.md),
the two-inertia mode's closed form, and the one-line refusal of a mode above the limit."""

import math

import pytest

from axis_drive_ros.model.ballscrew import Ballscrew, BallscrewParams
from axis_drive_ros.model.compliance import Compliance, ComplianceParams, check_mode, mode_frequency
from axis_drive_ros.model.coupling import Coupling, CouplingParams
from axis_drive_ros.model.params import ParameterError

RATIO, ETA_C, LEAD, ETA_BS = 2.5, 0.9, 0.02, 0.8


def spring(kind, k=3.0e8, c=4.0e3):
    coupling = Coupling(CouplingParams(kind='belt', ratio=RATIO, efficiency=ETA_C))
    ballscrew = Ballscrew(BallscrewParams(lead=LEAD, efficiency=ETA_BS))
    return Compliance(ComplianceParams(kind=kind, axial_stiffness=k, axial_damping=c,
                                       torsional_stiffness=k, torsional_damping=c),
                      coupling, ballscrew)


def test_the_axial_spring_seen_from_the_motor():
    g = LEAD / (2 * math.pi * RATIO)                 # slide metres per motor radian
    s = spring('axial')
    assert s.stiffness == pytest.approx(3.0e8 * g ** 2 / (ETA_C * ETA_BS), rel=1e-12)
    assert s.damping == pytest.approx(4.0e3 * g ** 2 / (ETA_C * ETA_BS), rel=1e-12)
    assert s.second_side == ('slide_inertia', 'slideway_friction')


def test_the_torsional_spring_seen_from_the_motor():
    s = spring('torsional')
    assert s.stiffness == pytest.approx(3.0e8 / (RATIO ** 2 * ETA_C), rel=1e-12)
    assert s.damping == pytest.approx(4.0e3 / (RATIO ** 2 * ETA_C), rel=1e-12)
    assert 'ballscrew_inertia' in s.second_side and 'bearings' in s.second_side


def test_a_rigid_transmission_has_no_spring():
    s = spring('rigid')
    assert (s.stiffness, s.damping, s.second_side) == (0.0, 0.0, ())


@pytest.mark.parametrize('j1, j2, f', [(2.0, 3.0, 10.0), (1e-4, 5e-3, 96.0), (7.0, 7.0, 1.0)])
def test_the_mode_of_two_inertias_on_a_spring(j1, j2, f):
    k = (2 * math.pi * f) ** 2 * j1 * j2 / (j1 + j2)     # k = w^2 J1 J2 / (J1 + J2)
    assert mode_frequency(k, j1, j2) == pytest.approx(f, rel=1e-12)


def test_a_mode_at_the_limit_is_accepted():
    params = ComplianceParams(kind='axial')
    assert check_mode(params, 400.0, 1e-3, 1e-4) is None
    assert check_mode(params, 10.0, 1e-3, 1e-4) is None


def refusal(params, frequency, exchange, internal):
    with pytest.raises(ParameterError) as err:
        check_mode(params, frequency, exchange, internal)
    return err.value


def test_a_mode_above_the_limit_names_a_period_that_accepts_it_and_a_stiffness():
    err = refusal(ComplianceParams(kind='axial', axial_stiffness=1e8), 500.0, 1e-3, 1e-4)
    assert (err.key, err.value) == ('load.compliance.axial_stiffness', 1e8)
    # 0.4 / 500 Hz = 0.8 ms, eight 0.1 ms steps; k (400 / 500)^2 = 6.4e7.
    assert err.allowed == ('its 500 Hz mode is above the limit 0.4 / run.exchange_period = '
                           '400 Hz; use run.exchange_period = 0.0008 s (or a stiffness <= '
                           '6.4e+07)')


def test_a_mode_too_fast_for_any_whole_step_names_the_internal_step_too():
    err = refusal(ComplianceParams(kind='torsional', torsional_stiffness=2e3), 5000.0, 1e-3,
                  1e-4)
    assert (err.key, err.value) == ('load.compliance.torsional_stiffness', 2e3)
    # 0.4 / 5000 Hz = 80 us, less than one 0.1 ms step; 2e3 (400 / 5000)^2 = 12.8.
    assert err.allowed == ('its 5000 Hz mode is above the limit 0.4 / run.exchange_period = '
                           '400 Hz; use run.exchange_period = run.internal_step = 8e-05 s '
                           '(or a stiffness <= 12.8)')
