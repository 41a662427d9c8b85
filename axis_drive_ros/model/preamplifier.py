# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Velocity-loop preamplifier, eq. 2: H = K (1 + s T1) / (s^2 + s T2 + T3)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .params import Params, param


@dataclass(frozen=True)
class PreamplifierParams(Params):
    gain: float = param(1.177e6, 'V/(V*s)', 0.0, 1e12, lo_open=True,
                        desc='K, preamplifier gain', tunable=True,
                        source='axis-sim tune: symmetric optimum at 50 Hz, a = 3')
    t1: float = param(9.549e-3, 's', 0.0, 10.0, desc='T1, lead time constant of the zero',
                      tunable=True,
                      source='axis-sim tune: T1 = a / wc')
    t2: float = param(942.5, '1/s', 0.0, 1e7, desc='T2, first-order denominator coefficient',
                      tunable=True,
                      source='axis-sim tune: filter pole T2 = a wc')
    t3: float = param(0.0, '1/s^2', 0.0, 1e12,
                      desc='T3, zeroth-order denominator coefficient (0: integral action)',
                      tunable=True)


class Preamplifier:
    """Velocity error amplifier, eq. 2, in controllable canonical form.

    ==========  ====  ==============================================
    port        unit  meaning
    ==========  ====  ==============================================
    in error    V     velocity command minus tachometer voltage
    out output  V     current demand voltage to the amplifier
    state p1    V*s^2 integral state of the canonical form
    state p2    V*s   derivative of p1
    ==========  ====  ==============================================

    ``p1' = p2``, ``p2' = -T3 p1 - T2 p2 + e``, ``y = K (p1 + T1 p2)``; with T3 = 0 the
    transfer function is a PI-type lag with a filter pole, the usual analogue velocity
    amplifier.
    """

    def __init__(self, params: PreamplifierParams):
        self.p = params

    def state_space(self):
        """Eq. 2 as ``(A, B, C, D)``."""
        p = self.p
        a = np.array([[0.0, 1.0], [-p.t3, -p.t2]])
        b = np.array([[0.0], [1.0]])
        c = np.array([[p.gain, p.gain * p.t1]])
        return a, b, c, np.zeros((1, 1))

    def derivatives(self, x: np.ndarray, error: float) -> np.ndarray:
        """State derivative for the velocity error ``error`` (V)."""
        p = self.p
        return np.array([x[1], -p.t3 * x[0] - p.t2 * x[1] + error])

    def output(self, x: np.ndarray) -> float:
        """Preamplifier output voltage (V)."""
        return self.p.gain * (x[0] + self.p.t1 * x[1])
