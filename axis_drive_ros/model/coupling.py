# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Motor-to-ballscrew coupling: direct, toothed belt or gear stage."""

from __future__ import annotations

from dataclasses import dataclass

from .params import ParameterError, Params, param


@dataclass(frozen=True)
class CouplingParams(Params):
    kind: str = param('belt', choices=('direct', 'belt', 'gear'),
                      desc='coupling type; direct requires ratio 1',
                      source='paper: coupling can be direct, with belts or gears')
    ratio: float = param(1.5, '1', 0.0, 100.0, lo_open=True,
                         desc='i = motor speed / ballscrew speed', source='MODEL.md belt 1:1-2:1')
    efficiency: float = param(0.96, '1', 0.0, 1.0, lo_open=True,
                              desc='transmission efficiency (torques reflect as T / (i eta))',
                              source='toothed belt 0.95-0.98')
    driving_inertia: float = param(1.4e-4, 'kg*m^2', 0.0, 10.0,
                                   desc='J_p1, driving pulley / gear / coupling half on the motor',
                                   source='MODEL.md pulleys 1.4e-4-6.6e-4')
    driven_inertia: float = param(6.6e-4, 'kg*m^2', 0.0, 10.0,
                                  desc='J_p2, driven pulley / gear / coupling half on the screw',
                                  source='MODEL.md pulleys 1.4e-4-6.6e-4')

    def validate(self):
        if self.kind == 'direct' and self.ratio != 1.0:
            raise ParameterError('ratio', self.ratio, 'must be 1 for a direct coupling')


class Coupling:
    """Ideal speed ratio with efficiency and the inertia of its two halves.

    Flange a is the motor side, flange b the ballscrew side:
    ``ratio = w_a / w_b``; a torque ``T_b`` needed on the screw side is felt on the
    motor as ``T_b / (ratio * efficiency)`` (the paper's constant-efficiency form).

    ===================  =========  ==========================================
    port                 unit       meaning
    ===================  =========  ==========================================
    in speed_a           rad/s      motor shaft speed
    in accel_a           rad/s^2    motor shaft acceleration (accel_b = accel_a / i)
    in torque_b          N*m        torque needed on the screw side
    out speed_b          rad/s      ballscrew speed w2 = w / i
    out torque_p1        N*m        driving-half inertia torque J_p1 dw/dt
    out torque_p2        N*m        driven-half inertia torque, eq. 6, at flange b
    out torque_at_a      N*m        torque_b felt at the motor, T_b / (i eta)
    ===================  =========  ==========================================
    """

    def __init__(self, params: CouplingParams):
        self.p = params
        self.reflect = 1.0 / (params.ratio * params.efficiency)

    def speed_b(self, speed_a: float) -> float:
        """Screw-side speed for a motor-side speed (rad/s)."""
        return speed_a / self.p.ratio

    def torque_at_a(self, torque_b: float) -> float:
        """Motor-side torque needed for a screw-side torque (N*m)."""
        return torque_b * self.reflect

    def torque_p2(self, accel_b: float) -> float:
        """Eq. 6: driven pulley inertia torque at flange b (N*m)."""
        return self.p.driven_inertia * accel_b

    def torque_p1(self, accel_a: float) -> float:
        """Driving pulley inertia torque at the motor (N*m)."""
        return self.p.driving_inertia * accel_a
