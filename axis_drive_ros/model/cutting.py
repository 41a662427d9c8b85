# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Cutting load: the force of the cut along the axis at the slide, played as a profile.

Port table (:class:`CuttingForce`):

    out cutting_force   N   force the slide works against along the axis (positive
                            against positive slide motion, as the eq. 5 forces)

The load applies it at the slide, through the ballscrew and the coupling: at the motor it
is ``T = F lead / (2 pi eta_screw i eta_coupling)`` (the paper's constant-efficiency form).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass

import numpy as np

from .params import ParameterError, Params, param

PROFILES = ('none', 'step', 'pulses', 'csv')


@dataclass(frozen=True)
class CuttingForceParams(Params):
    profile: str = param('none', choices=PROFILES,
                         desc='cutting force profile, played by the cutting_force node (none: '
                              'no such node; any node may publish the force, else it is zero)')
    force: float = param(200.0, 'N', -1e6, 1e6,
                         desc='step: the force from start_time on; pulses: a tooth\'s peak force',
                         source='feed force of a light face-milling cut, 0.1-1 kN')
    start_time: float = param(0.2, 's', 0.0, 1e6, desc='time at which the cut starts')
    tooth_frequency: float = param(100.0, 'Hz', 0.0, 1e5, lo_open=True,
                                   desc='pulses: tooth-passing frequency (spindle speed times '
                                        'teeth)', source='3000 rpm, 2 teeth')
    engagement: float = param(0.5, '1', 0.0, 1.0, lo_open=True,
                              desc='pulses: fraction of a tooth period in the cut (a half-sine '
                                   'pulse)')
    csv_file: str = param('', desc='csv: a file of "time, force" rows (s, N), times increasing; '
                                   'linear between rows, the first and last force held beyond')

    def validate(self):
        if self.profile == 'csv':
            read_profile(self.csv_file)


def read_profile(path: str) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) and forces (N) of a CSV profile; ParameterError (one line) if unusable.

    Blank lines, ``#`` comments and a header (the first other line, if not numbers) are
    skipped; any other line that is not two numbers is refused, naming the line (skipped,
    a mistyped row would silently change the profile).
    """
    times, forces, header = [], [], True
    try:
        with open(path, encoding='utf-8', newline='') as f:
            for number, row in enumerate(csv.reader(f), 1):
                if not ''.join(row).strip() or row[0].lstrip().startswith('#'):
                    continue
                try:
                    t, force = (float(v) for v in row)
                except ValueError:
                    if header:
                        header = False
                        continue
                    raise ParameterError('csv_file', path, f'line {number} is not a '
                                                           f'"time, force" row of numbers') \
                        from None
                header = False
                times.append(t)
                forces.append(force)
    except OSError as err:
        raise ParameterError('csv_file', path, f'must be a readable file ({err.strerror})') \
            from None
    except (UnicodeDecodeError, csv.Error):
        raise ParameterError('csv_file', path, 'must be a UTF-8 text file of "time, force" '
                                               'rows') from None
    values = np.array(times), np.array(forces)
    if not times or not all(map(math.isfinite, times + forces)) \
            or np.any(np.diff(values[0]) <= 0):
        raise ParameterError('csv_file', path, 'must hold "time, force" rows of finite '
                                               'numbers, times increasing')
    return values


class CuttingForce:
    """The cutting force against time: a step, tooth pulses or a CSV table."""

    def __init__(self, params: CuttingForceParams):
        self.p = params
        self.table = read_profile(params.csv_file) if params.profile == 'csv' else None

    def force(self, t: float) -> float:
        """The force at time ``t`` (s), N."""
        p = self.p
        if p.profile == 'csv':
            return float(np.interp(t, *self.table))
        if p.profile == 'none' or t < p.start_time:
            return 0.0
        if p.profile == 'step':
            return p.force
        # A tooth cuts for the first ``engagement`` of each tooth period: a half-sine pulse.
        phase = math.fmod((t - p.start_time) * p.tooth_frequency, 1.0)
        return p.force * math.sin(math.pi * phase / p.engagement) if phase < p.engagement \
            else 0.0


def check_sampling(machine) -> None:
    """Tooth pulses below the Nyquist frequency of ``machine``'s exchange.

    The load takes the force once a step: at or above ``1 / (2 exchange_period)`` the
    pulse train aliases (at a whole multiple of the exchange rate every sample falls at
    a pulse's start, and the cut is zero throughout).
    """
    cutting, run = machine['cutting_force.cutting'], machine.run
    nyquist = 0.5 / run.exchange_period
    if cutting.profile == 'pulses' and cutting.tooth_frequency >= nyquist:
        raise ParameterError('cutting_force.cutting.tooth_frequency', cutting.tooth_frequency,
                             f'must be below {nyquist:g} Hz, the Nyquist frequency of '
                             f'run.exchange_period = {run.exchange_period:g} s (pulses profile)')
