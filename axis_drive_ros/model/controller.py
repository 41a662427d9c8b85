# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""CNC position controller, eq. 1: H = G2 G3 A / s on the velocity (count-rate) error."""

from __future__ import annotations

from dataclasses import dataclass

from .params import Params, param


@dataclass(frozen=True)
class PositionControllerParams(Params):
    dac_gain: float = param(10.0 / 32768, 'V/count', 0.0, 1.0, lo_open=True,
                            desc='G2, D/A conversion scaling',
                            source='16-bit DAC, +-10 V full scale')
    dac_scaling: float = param(1.0, '1', 0.0, 1e3, lo_open=True,
                               desc='G3, D/A interface scaling', tunable=True)
    pot_setting: float = param(5.629, '1', 0.0, 1e4, lo_open=True,
                               desc='A, potentiometer setting (sets the position loop gain Kv)',
                               tunable=True,
                               source='axis-sim tune: smallest Kv meeting the rise target')
    following_error_limit: float = param(0.005, 'm', 0.0, 1.0, lo_open=True, tunable=True,
                                         desc='following error that raises an ERROR '
                                              '(condition monitoring)',
                                         source='about 1.7 x the 2.9 mm at rapid traverse')
    dac_limit: float = param(10.0, 'V', 0.0, 100.0, lo_open=True,
                             desc='D/A output saturation (velocity command range)',
                             source='standard +-10 V analogue velocity command')


class PositionController:
    """Digital position loop of the CNC, eq. 1 sampled at the exchange period.

    ============  ======  ==============================================
    port          unit    meaning
    ============  ======  ==============================================
    in demand     count   demanded position in encoder counts
    in encoder    count   encoder count sampled from the drive
    out command   V       velocity command u_c to the drive (D/A output)
    ============  ======  ==============================================

    Eq. 1 integrates the count-rate error (demand rate minus feedback pulse rate); the
    integral of that difference is exactly ``demand - encoder`` in counts, so no numerical
    integration is needed.  The output is the held D/A value, ``u_c = G2 G3 A e`` clipped
    to ``+-dac_limit``.
    """

    def __init__(self, params: PositionControllerParams):
        self.p = params
        self.gain = params.dac_gain * params.dac_scaling * params.pot_setting

    def command(self, error_counts: float) -> float:
        """Eq. 1: D/A output for the position error ``demand - encoder`` in counts (V)."""
        u = self.gain * error_counts
        lim = self.p.dac_limit
        return lim if u > lim else -lim if u < -lim else u
