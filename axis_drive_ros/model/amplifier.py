# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Current loop and power amplifier, eq. 3: V = Kbr Kia (u_p - K_cs i), saturated."""

from __future__ import annotations

from dataclasses import dataclass

from .params import Params, param


@dataclass(frozen=True)
class AmplifierParams(Params):
    bridge_voltage: float = param(150.0, 'V', 0.0, 1000.0, lo_open=True,
                                  desc='Kbr, bridge (DC bus) voltage; also the voltage limit',
                                  source='typical DC servo amplifier 100-200 V')
    current_loop_scaling: float = param(0.25, '1/V', 0.0, 100.0, lo_open=True,
                                        desc='Kia, duty cycle per volt of current error',
                                        source='current loop bandwidth ~1 kHz with La, R')
    current_sense_gain: float = param(0.5, 'V/A', 0.0, 100.0, lo_open=True,
                                      desc='K_cs, current feedback (10 V = 20 A)')
    current_limit: float = param(30.0, 'A', 0.0, 1000.0, lo_open=True,
                                 desc='peak current limit (clamps the current demand)',
                                 source='typical peak current of a 5 N*m DC servo')


class Amplifier:
    """PWM bridge with an inner proportional current loop, eq. 3.

    ===============  ====  ==================================================
    port             unit  meaning
    ===============  ====  ==================================================
    in demand        V     preamplifier output u_p (current demand * K_cs)
    in current       A     armature current i (current-sense feedback)
    out voltage      V     armature voltage
    ===============  ====  ==================================================

    The current demand is clamped to ``+-current_limit`` and the duty cycle
    ``Kia (u_p - K_cs i)`` to ``+-1``, so ``|V| <= Kbr``.
    """

    def __init__(self, params: AmplifierParams):
        self.p = params
        self.demand_limit = params.current_sense_gain * params.current_limit
        self.gain = params.bridge_voltage * params.current_loop_scaling

    def clamped_demand(self, demand: float) -> float:
        """Current demand after the current limit (V)."""
        lim = self.demand_limit
        return lim if demand > lim else -lim if demand < -lim else demand

    def voltage(self, demand: float, current: float) -> float:
        """Eq. 3 with current and voltage saturation: armature voltage (V)."""
        v = self.gain * (self.clamped_demand(demand) - self.p.current_sense_gain * current)
        lim = self.p.bridge_voltage
        return lim if v > lim else -lim if v < -lim else v
