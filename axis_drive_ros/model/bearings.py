# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Ballscrew support bearings: Palmgren/Eschmann friction torque, eq. 10."""

from __future__ import annotations

import math
from dataclasses import dataclass

from .params import Params, param

RPM_PER_RAD_S = 60.0 / (2.0 * math.pi)


@dataclass(frozen=True)
class BearingParams(Params):
    f0: float = param(4.0, '1', 0.0, 100.0,
                      desc='f0, bearing design and lubrication factor',
                      source='MODEL.md: angular-contact pair, grease 4 (single 2)')
    viscosity: float = param(100.0, 'mm^2/s', 0.0, 1e5, lo_open=True,
                             desc='nu, operating viscosity of the (base) oil',
                             source='grease base oil ISO VG 100 at 40 C')
    pitch_diameter: float = param(45.0, 'mm', 0.0, 1e3, lo_open=True,
                                  desc='dm (T in eq. 10), pitch circle diameter',
                                  source='bearing for a 32 mm screw end')
    mu1: float = param(1.0, '1', 0.0, 10.0,
                       desc='mu1, load-dependent friction coefficient (multiplies f1)')
    f1: float = param(4.6e-4, '1', 0.0, 1.0, desc='f1, load direction coefficient',
                      source='MODEL.md 4.6e-4')
    axial_load: float = param(3000.0, 'N', 0.0, 1e6, desc='F, resulting bearing load (preload)',
                              source='typical preload of a 32 mm screw support')
    smoothing_speed: float = param(0.5, 'rad/s', 0.0, 1e3, lo_open=True,
                                   desc='speed scale of tanh(w/ws) standing in for sign(w)')
    enabled: bool = param(True, desc='false: frictionless bearings')


class SupportBearings:
    """Eq. 10: ``M = M0 + M1`` (Eschmann), acting against the screw rotation.

    ``M0 = f0 1e-7 (nu n)^(2/3) dm^3`` for ``nu n >= 2000``, else ``160e-7 f0 dm^3``;
    ``M1 = mu1 f1 F dm / 2``; n in rev/min, nu in mm^2/s, dm in mm give N*mm.
    The direction is ``tanh(w/ws)`` so the torque is smooth through zero speed.

    ==============  =====  ===========================
    port            unit   meaning
    ==============  =====  ===========================
    in speed        rad/s  screw speed w2
    out torque      N*m    bearing friction torque
    ==============  =====  ===========================
    """

    def __init__(self, params: BearingParams):
        self.p = params
        dm3 = params.pitch_diameter ** 3
        self.m0_low = 160e-7 * params.f0 * dm3 * 1e-3
        self.m0_coeff = params.f0 * 1e-7 * dm3 * 1e-3
        self.m1 = params.mu1 * params.f1 * params.axial_load * params.pitch_diameter / 2 * 1e-3

    def magnitude(self, speed: float) -> tuple[float, float]:
        """Eq. 10 torque magnitude (N*m) and its derivative in |w| (N*m*s/rad)."""
        nu_n = self.p.viscosity * abs(speed) * RPM_PER_RAD_S
        if nu_n < 2000.0:
            return self.m0_low + self.m1, 0.0
        m0 = self.m0_coeff * nu_n ** (2.0 / 3.0)
        return m0 + self.m1, (2.0 / 3.0) * m0 / abs(speed)

    def torque(self, speed: float) -> tuple[float, float]:
        """Signed friction torque (N*m) and its slope dT/dw (N*m*s/rad)."""
        if not self.p.enabled:
            return 0.0, 0.0
        mag, dmag = self.magnitude(speed)
        th = math.tanh(speed / self.p.smoothing_speed)
        return mag * th, mag * (1.0 - th * th) / self.p.smoothing_speed + dmag * abs(th)
