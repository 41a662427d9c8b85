# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Ballscrew and nut: ideal rotation-to-translation ratio with inertia and drag."""

from __future__ import annotations

import math
from dataclasses import dataclass

from .params import Params, param


@dataclass(frozen=True)
class BallscrewParams(Params):
    lead: float = param(0.010, 'm/rev', 0.0, 1.0, lo_open=True, desc='screw lead',
                        source='MODEL.md 5-10 mm')
    inertia: float = param(8.1e-4, 'kg*m^2', 0.0, 10.0,
                           desc='J_BS, screw inertia (steel, 32 mm x 1 m: rho pi L d^4 / 32)',
                           source='MODEL.md 8e-4-2e-3')
    efficiency: float = param(0.9, '1', 0.0, 1.0, lo_open=True,
                              desc='eta, ballscrew efficiency', source='MODEL.md 0.9 (0.85-0.97)')
    preload_drag: float = param(0.15, 'N*m', 0.0, 100.0,
                                desc='nut preload drag torque (Coulomb-like)',
                                source='typical preloaded nut 0.1-0.5 N*m')
    viscous_drag: float = param(2e-4, 'N*m*s/rad', 0.0, 10.0,
                                desc='viscous drag of nut and seals', source='estimate')
    smoothing_speed: float = param(0.5, 'rad/s', 0.0, 1e3, lo_open=True,
                                   desc='speed scale of tanh(w/ws) standing in for sign(w)',
                                   source='0.5 rad/s = 0.8 mm/s of slide at 10 mm lead')


class Ballscrew:
    """Ballscrew, ratio ``phi_a / s_b = 2 pi / lead``, with inertia (eq. 7) and drag.

    ==================  =========  ===============================================
    port                unit       meaning
    ==================  =========  ===============================================
    in speed            rad/s      screw speed w2
    in accel            rad/s^2    screw acceleration dw2/dt
    in force            N          axial force the nut must deliver to the slide
    out slide_speed     m/s        slide speed v = w2 lead / 2 pi
    out torque_inertia  N*m        T_BSi = J_BS dw2/dt (eq. 7; the print swaps names)
    out torque_drag     N*m        T_BSd = T_pre tanh(w2/ws) + c w2 (no formula in paper)
    out torque_force    N*m        torque for the axial force, (lead / 2 pi) F / eta
    ==================  =========  ===============================================
    """

    def __init__(self, params: BallscrewParams):
        self.p = params
        self.metres_per_rad = params.lead / (2.0 * math.pi)

    def torque_inertia(self, accel: float) -> float:
        """Eq. 7: screw inertia torque (N*m)."""
        return self.p.inertia * accel

    def torque_drag(self, speed: float) -> tuple[float, float]:
        """Drag torque and its derivative with respect to screw speed."""
        p = self.p
        th = math.tanh(speed / p.smoothing_speed)
        torque = p.preload_drag * th + p.viscous_drag * speed
        slope = p.preload_drag * (1.0 - th * th) / p.smoothing_speed + p.viscous_drag
        return torque, slope

    def torque_for_force(self, force: float) -> float:
        """Eq. 9 with the lead factor: screw torque for an axial force (N*m)."""
        return self.metres_per_rad * force / self.p.efficiency
