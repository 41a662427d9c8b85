# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Tachometer and quantised incremental encoder on the motor shaft."""

from __future__ import annotations

import math
from dataclasses import dataclass

from .params import Params, param


@dataclass(frozen=True)
class TachometerParams(Params):
    gain: float = param(0.095, 'V*s/rad', 0.0, 10.0, lo_open=True, desc='K_tach, tacho constant',
                        source='MODEL.md: 10 V per 1000 rpm')


class Tachometer:
    """DC tachogenerator: ``u_t = K_tach w`` (V from rad/s)."""

    def __init__(self, params: TachometerParams):
        self.p = params

    def voltage(self, speed: float) -> float:
        """Tachometer voltage (V)."""
        return self.p.gain * speed


@dataclass(frozen=True)
class EncoderParams(Params):
    counts_per_rev: int = param(10000, 'count/rev', 1, 1e9, integer=True,
                                desc='encoder counts per motor revolution after quadrature',
                                source='MODEL.md typical 10 000')
    quantised: bool = param(True, desc='quantise to whole counts (false: ideal continuous encoder)')


class Encoder:
    """Incremental encoder: ``counts = floor(theta N / 2 pi)`` (feedback pulse train)."""

    def __init__(self, params: EncoderParams):
        self.p = params
        self.counts_per_rad = params.counts_per_rev / (2.0 * math.pi)

    def count(self, angle: float) -> float:
        """Encoder count for the shaft angle (rad)."""
        c = angle * self.counts_per_rad
        return float(math.floor(c)) if self.p.quantised else c
