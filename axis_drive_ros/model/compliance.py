# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Compliant transmission: the spring between the motor side and the slide side.

A ballscrew feed axis has its dominant mode where the slide's mass sits on the axial
stiffness of screw, nut and support bearings (``axial``, typically 50-150 Hz); a belt
drive adds the torsional stiffness of its belt between the two pulleys (``torsional``,
at the driven pulley).  ``rigid`` is the paper's model, the default.

Seen from the motor shaft either spring is a two-inertia system (docs/compliance.md):
``J1 w' = T_m - b w - T1 - T_s``, ``J2 w2' = T_s - T2``, ``T_s = k (theta - theta2) +
c (w - w2)``, where the stiffness, damping and inertias are reflected to the motor with
the same constant-efficiency form as the rigid load (``J2 = M (lead / 2 pi i)^2 /
(eta_c eta_BS)`` for the axial spring).  The drive integrates both inertias and the
spring exactly (zero-order hold of the extended linear system), so the stiff spring is
never split across the exchange between nodes (MODEL.md, "The coupling problem").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .params import ParameterError, Params, param

KINDS = ('rigid', 'axial', 'torsional')

MODE_LIMIT_CYCLES = 0.4
"""Highest free mode accepted, in cycles per exchange period (400 Hz at 1 ms).

The spring and both inertias are integrated exactly, so the split itself stays stable
above it (docs/compliance.md, "The limit"); but every signal, the CNC's encoder sample
and the sweep see the mode only through the exchange samples, and above 0.4 cycles per
sample (the top of the sweep's default range) it is no longer resolved: it aliases
towards a slower one at the Nyquist frequency."""


@dataclass(frozen=True)
class ComplianceParams(Params):
    kind: str = param('rigid', choices=KINDS,
                      desc='rigid: the paper model; axial: ballscrew axial stiffness with the '
                           'slide on it; torsional: belt (coupling) torsional stiffness at the '
                           'driven pulley',
                      source='ballscrew axial mode 50-150 Hz (docs/compliance.md)')
    axial_stiffness: float = param(1.0e8, 'N/m', 0.0, 1e12, lo_open=True,
                                   desc='k_ax, screw + nut + support bearing axial stiffness '
                                        '(kind axial)',
                                   source='32 mm screw, 1 m, fixed-fixed: 1e8-4e8 N/m')
    axial_damping: float = param(5.0e3, 'N*s/m', 0.0, 1e9,
                                 desc='c_ax, axial damping (kind axial)',
                                 source='damping ratio 0.01-0.05 of the slide mode')
    torsional_stiffness: float = param(1.5e3, 'N*m/rad', 0.0, 1e9, lo_open=True,
                                       desc='k_t, belt torsional stiffness at the driven '
                                            'pulley (kind torsional)',
                                       source='HTD belt, 40 mm pulley: 1e3-1e4 N*m/rad')
    torsional_damping: float = param(0.1, 'N*m*s/rad', 0.0, 1e6,
                                     desc='c_t, belt torsional damping at the driven pulley '
                                          '(kind torsional)',
                                     source='damping ratio 0.02-0.1 of the belt mode')

    @property
    def rigid(self) -> bool:
        return self.kind == 'rigid'


SECOND_SIDE = {
    'rigid': (),
    'axial': ('slide_inertia', 'slideway_friction'),
    'torsional': ('driven_pulley', 'ballscrew_inertia', 'ballscrew_drag', 'slide_inertia',
                  'slideway_friction', 'bearings'),
}
"""The eq. 5 terms that act beyond the spring (on the second inertia), by kind."""


class Compliance:
    """The spring's stiffness and damping reflected to the motor shaft.

    For ``axial`` the spring sits between the nut and the slide, so everything from the
    motor to the screw turns with the motor; for ``torsional`` between the driving and
    the driven pulley.  Reflected with the ratio ``g`` of the spring's far end per motor
    radian and the efficiency ``eta`` of everything in between (the rigid load's own
    constant-efficiency form): axial ``g = lead / (2 pi i)`` m/rad,
    ``eta = eta_c eta_BS``; torsional ``g = 1 / i``, ``eta = eta_c``.

    ================  ===========  =============================================
    port              unit         meaning
    ================  ===========  =============================================
    out stiffness     N*m/rad      k g^2 / eta (0: rigid)
    out damping       N*m*s/rad    c g^2 / eta
    ================  ===========  =============================================
    """

    def __init__(self, params: ComplianceParams, coupling, ballscrew):
        self.p = params
        self.second_side = SECOND_SIDE[params.kind]
        if params.kind == 'axial':
            g = coupling.speed_b(ballscrew.metres_per_rad)
            eta = coupling.p.efficiency * ballscrew.p.efficiency
            k, c = params.axial_stiffness, params.axial_damping
        else:
            g, eta = coupling.speed_b(1.0), coupling.p.efficiency
            k, c = params.torsional_stiffness, params.torsional_damping
        scale = 0.0 if params.rigid else g * g / eta
        self.stiffness, self.damping = k * scale, c * scale


def mode_frequency(stiffness: float, j1: float, j2: float) -> float:
    """Free-free natural frequency (Hz) of two inertias (kg*m^2) on a spring (N*m/rad)."""
    return math.sqrt(stiffness * (1.0 / j1 + 1.0 / j2)) / (2.0 * math.pi)


def machine_mode_frequency(machine) -> float:
    """Free-free frequency (Hz) of ``machine``'s compliant transmission (a Machine)."""
    load = machine.build('load')
    return mode_frequency(load.compliance.stiffness,
                          machine['drive.motor'].rotor_inertia + load.first_inertia,
                          load.second_inertia)


def check_machine(machine) -> None:
    """Refuse ``machine`` if its compliant transmission's mode is beyond the limit."""
    params = machine['load.compliance']
    if not params.rigid:
        check_mode(params, machine_mode_frequency(machine), machine.run.exchange_period,
                   machine.run.internal_step)


def check_mode(params: ComplianceParams, frequency: float, exchange_period: float,
               internal_step: float) -> None:
    """Refuse a mode above :data:`MODE_LIMIT_CYCLES` per exchange period, in one line.

    The line names the limit and the longest exchange period that accepts the mode, a
    whole multiple of ``internal_step`` (or ``internal_step`` too, if none is).
    """
    limit = MODE_LIMIT_CYCLES / exchange_period
    if frequency <= limit * (1 + 1e-9):   # at the limit to rounding: the period it names
        return
    longest = MODE_LIMIT_CYCLES / frequency
    multiple = math.floor(longest / internal_step * (1 + 1e-9)) * internal_step
    works = (f'run.exchange_period = {multiple:.6g} s' if multiple > 0 else
             f'run.exchange_period = run.internal_step = {longest:.3g} s')
    name = f'{params.kind}_stiffness'
    stiffness = getattr(params, name)
    raise ParameterError(f'load.compliance.{name}', stiffness,
                         f'its {frequency:.4g} Hz mode is above the limit '
                         f'{MODE_LIMIT_CYCLES:g} / run.exchange_period = {limit:.4g} Hz; '
                         f'use {works} (or a stiffness <= '
                         f'{stiffness * (limit / frequency) ** 2:.3g})')
