# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A measured CSV as a run's bag: a real machine's motion fed to the load model.

``axis-sim import MEASURED.csv --out DIR`` reads the CSV of ``axis-sim compare``
(:func:`~.compare.read_csv`, docs/compare.md: the same columns, the same refusals naming
line and column) and writes DIR as a run directory: ``bag/`` with every topic a run
records and ``config.yaml``, the machine the signals are read with.  The drive's topics
carry the measurement, so ``axis-sim replay DIR --as drive`` plays it to the load model
(and the controller), and ``compare``, ``identify`` read it as they read a run.

What the drive's outputs are made of (``rad_per_m``: the machine's motor angle per metre
of slide, eq. 6-8):

* speed: ``motor_speed_rad_per_s``, else ``speed_m_per_s x rad_per_m``, else the
  derivative of the angle; angle: ``position_m x rad_per_m``, else the integral of the
  speed (trapezoidal, from 0); acceleration: the speed's derivative (second-order
  central differences, one-sided at the ends);
* the encoder count, the tacho voltage and the motor torque ``Kt i``: the machine's
  encoder, tacho and ``Kt`` applied to the measured angle, speed and current; the
  preamplifier's parameters: the machine's; the motion beyond a spring the motor's own
  (a rigid axis: ``DriveModule.RIGID_SAME``).

Everything else (the voltage, the current demand, the controller's outputs, the load's
torques) was not measured: NaN, so nothing downstream mistakes it for a value.  The
load's slide position, speed and acceleration are the measured ones (or the motor's over
``rad_per_m``).  The bag's time grid is the machine's ``run.exchange_period`` from the
CSV's first time stamp; a CSV on that grid is taken as it is, any other is resampled
(linear interpolation) onto it.
"""

from __future__ import annotations

import math

import numpy as np

from ..interface.topics import MODULES
from ..model.scheduler import Trace
from .compare import CompareError, Series

ON_GRID = 1e-6
"""A CSV whose time stamps are within this fraction of a step of the grid is on it."""


def _grid(series: Series, dt: float) -> np.ndarray:
    """The step times from the CSV's first time stamp to its last (relative to the first)."""
    t = series.time - series.time[0]
    steps = int(math.floor(t[-1] / dt + ON_GRID)) + 1
    return np.arange(steps) * dt


def resampled(series: Series, dt: float) -> tuple[dict[str, np.ndarray], bool]:
    """The signals on the grid of step ``dt``; whether they had to be interpolated."""
    grid = _grid(series, dt)
    t = series.time - series.time[0]
    exact = len(t) == len(grid) and bool(np.all(np.abs(t - grid) <= ON_GRID * dt))
    if exact:
        return dict(series.signals), False
    return {n: np.interp(grid, t, v) for n, v in series.signals.items()}, True


def motion(signals: dict[str, np.ndarray], dt: float, rad_per_m: float):
    """``(angle, speed, acceleration)`` at the motor from what the CSV has."""
    if 'motor_speed_rad_per_s' in signals:
        speed = signals['motor_speed_rad_per_s']
    elif 'speed_m_per_s' in signals:
        speed = signals['speed_m_per_s'] * rad_per_m
    elif 'position_m' in signals:
        speed = np.gradient(signals['position_m'] * rad_per_m, dt)
    else:
        raise CompareError('no motion to import: the CSV needs position_m, speed_m_per_s or '
                           'motor_speed_rad_per_s')
    if 'position_m' in signals:
        angle = signals['position_m'] * rad_per_m
    else:
        angle = np.concatenate(([0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * dt)))
    return angle, speed, np.gradient(speed, dt)


def trace_of(series: Series, machine) -> tuple[Trace, bool]:
    """Every module's outputs as a run records them: measured, derived, or NaN.

    Returns the trace and whether the CSV was resampled onto the machine's step.
    """
    dt = machine.run.exchange_period
    signals, interpolated = resampled(series, dt)
    drive, load = machine.build('drive'), machine.build('load')
    rad_per_m = 1.0 / load.metres_per_rad
    angle, speed, accel = motion(signals, dt, rad_per_m)
    n = len(speed)
    current = signals.get('current_a', np.full(n, np.nan))
    pre = drive.preamp.p
    known = {'drive': {
        'angle': angle, 'speed': speed, 'acceleration': accel,
        'encoder_count': np.array([drive.encoder.count(a) for a in angle]),
        'encoder_counts_per_rad': drive.encoder.counts_per_rad,
        'tacho_voltage': drive.tacho.voltage(speed), 'current': current,
        'motor_torque': drive.motor.p.torque_constant * current,
        'preamp_gain': pre.gain, 'preamp_t1': pre.t1, 'preamp_t2': pre.t2, 'preamp_t3': pre.t3},
        'load': {'motor_angle_per_metre': rad_per_m,
                 'slide_position': signals.get('position_m', angle / rad_per_m),
                 'slide_speed': signals.get('speed_m_per_s', speed / rad_per_m),
                 'slide_acceleration': accel / rad_per_m}}
    known['drive'].update({alias: known['drive'][same]
                           for alias, same in drive.RIGID_SAME.items()})   # a rigid axis
    outputs = {}
    for name, module in MODULES.items():
        given = known.get(name, {})
        outputs[name] = {o: np.broadcast_to(np.asarray(given.get(o, np.nan), float), (n,)).copy()
                         for o in module.output_names()}
    return Trace(dt, outputs), interpolated
