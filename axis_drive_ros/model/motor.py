# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Permanent-magnet DC motor, eq. 4: i = (V - Ke w) / (s La + R), T_m = Kt i."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .params import Params, param


@dataclass(frozen=True)
class MotorParams(Params):
    resistance: float = param(0.5, 'ohm', 0.0, 100.0, lo_open=True, desc='R, armature resistance',
                              source='MODEL.md typical 0.5 (0.2-2)')
    inductance: float = param(3e-3, 'H', 0.0, 1.0, lo_open=True, desc='La, armature inductance',
                              source='MODEL.md typical 3 mH (1-10)')
    torque_constant: float = param(0.6, 'N*m/A', 0.0, 10.0, lo_open=True,
                                   desc='Kt, torque constant', source='MODEL.md 0.6 (0.3-1.2)')
    back_emf_constant: float = param(0.6, 'V*s/rad', 0.0, 10.0, lo_open=True,
                                     desc='Ke, back-EMF constant (= Kt in SI for a DC motor)',
                                     source='MODEL.md, equal to Kt')
    rotor_inertia: float = param(3e-3, 'kg*m^2', 0.0, 10.0, lo_open=True,
                                 desc='J_m, rotor + motor shaft inertia',
                                 source='MODEL.md 3e-3 (1e-3-1e-2)')
    viscous_friction: float = param(1e-3, 'N*m*s/rad', 0.0, 10.0,
                                    desc='b_m, motor viscous loss', source='typical 1e-4-1e-2')


class DCMotor:
    """DC servo motor with armature circuit and rotor, eq. 4 plus back-EMF and Kt.

    ===================  =========  ============================================
    port                 unit       meaning
    ===================  =========  ============================================
    in voltage           V          armature voltage
    in load_torque       N*m        non-inertial reaction torque at the shaft
    in load_inertia      kg*m^2     load inertia reflected to the shaft
    out torque           N*m        electromagnetic torque Kt i
    state current        A          armature current i
    state speed          rad/s      shaft speed w
    state angle          rad        shaft angle theta
    ===================  =========  ============================================

    ``La i' = V - R i - Ke w`` (eq. 4); ``(J_m + J_L) w' = Kt i - b_m w - T_load``.
    The rigidly coupled load inertia is integrated here, which keeps the
    drive/load split stable for any inertia ratio (see modules.py).
    """

    def __init__(self, params: MotorParams):
        self.p = params

    def derivatives(self, x: np.ndarray, voltage: float, load_torque: float,
                    load_inertia: float) -> np.ndarray:
        """Eq. 4 and the rotor balance: ``[di/dt, dw/dt, dtheta/dt]``."""
        p = self.p
        i, w = x[0], x[1]
        di = (voltage - p.resistance * i - p.back_emf_constant * w) / p.inductance
        dw = (p.torque_constant * i - p.viscous_friction * w - load_torque) / (
            p.rotor_inertia + load_inertia)
        return np.array([di, dw, w])

    def torque(self, x: np.ndarray) -> float:
        """Electromagnetic torque Kt i (N*m)."""
        return self.p.torque_constant * x[0]

    def state_space(self, load_inertia: float):
        """Linear form: ``x' = A x + B [voltage, load_torque]``."""
        p = self.p
        j = p.rotor_inertia + load_inertia
        a = np.array([[-p.resistance / p.inductance, -p.back_emf_constant / p.inductance, 0.0],
                      [p.torque_constant / j, -p.viscous_friction / j, 0.0],
                      [0.0, 1.0, 0.0]])
        b = np.array([[1.0 / p.inductance, 0.0], [0.0, -1.0 / j], [0.0, 0.0]])
        return a, b
