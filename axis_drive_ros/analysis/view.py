# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""What the plots of a run draw, kept in bounded memory for a run of any length.

A run is taken a chunk at a time (:meth:`PlotView.add`).  Up to ``2 * bins`` rows every
sample is kept; a longer run is cut into ``bins`` bins of equal length and each signal
keeps its minimum and maximum in each bin (in the order they occur), drawn at the bin's
first and middle sample: at a few thousand points across a figure, the line covers the
pixels the full signal would.
"""

from __future__ import annotations

import math

import numpy as np

from ..model.modules import LOAD_TERMS
from .metrics import slide_motion

TORQUE_TERMS = (*LOAD_TERMS, 'cutting', 'weight')
"""The torque breakdown's terms: eq. 5's, the cutting force's and a vertical slide's weight."""

PLOT_BINS = 4000


def plot_signals(chunk) -> dict[str, np.ndarray]:
    """The signals of the plots, at each step of ``chunk`` (SI units)."""
    x, v = slide_motion(chunk)
    signals = {'demand_speed': chunk['controller.demand_velocity'], 'slide_speed': v,
               'following_error': chunk['controller.demand_position'] - x,
               'reaction_torque': chunk['load.reaction_torque'],
               'motor_torque': chunk['drive.motor_torque'],
               'voltage': chunk['drive.voltage'], 'current': chunk['drive.current']}
    signals.update({'torque_' + t: chunk['load.torque_' + t] for t in TORQUE_TERMS})
    return signals


def _append(parts: list[np.ndarray], values: np.ndarray, most: int = 64) -> None:
    """``parts.append(values)``, joined into one array when they become many.

    A long run gives a bin or two a chunk: thousands of tiny arrays otherwise.
    """
    parts.append(values)
    if len(parts) > most:
        parts[:] = [np.concatenate(parts)]


class PlotView:
    """The plotted signals of a run of ``rows`` steps: ``view.time``, ``view[name]``.

    Parameters
    ----------
    dt : float
        Exchange period (s).
    rows : int
        Steps the run is expected to hold (its length decides the bin size).
    bins : int
        Bins of a long run.
    """

    def __init__(self, dt: float, rows: int, bins: int = PLOT_BINS):
        self.dt = dt
        self.per_bin = 1 if rows <= 2 * bins else math.ceil(rows / bins)
        self.steps: list[np.ndarray] = []
        self.parts: dict[str, list[np.ndarray]] = {}
        self.carry: tuple[np.ndarray, dict[str, np.ndarray]] | None = None

    @classmethod
    def of(cls, trace, bins: int = PLOT_BINS) -> 'PlotView':
        """The view of a whole Trace."""
        view = cls(trace.dt, len(trace), bins)
        view.add(trace)
        return view

    def add(self, chunk) -> None:
        steps, signals = chunk.steps, plot_signals(chunk)
        if self.carry is not None:
            steps = np.concatenate((self.carry[0], steps))
            signals = {n: np.concatenate((self.carry[1][n], s)) for n, s in signals.items()}
            self.carry = None
        whole = len(steps) - len(steps) % self.per_bin
        if whole < len(steps):
            self.carry = (steps[whole:], {n: s[whole:] for n, s in signals.items()})
        if whole:
            self._keep(steps[:whole], {n: s[:whole] for n, s in signals.items()})

    def _keep(self, steps: np.ndarray, signals: dict[str, np.ndarray]) -> None:
        n = self.per_bin
        if n == 1:
            _append(self.steps, steps)
            for name, s in signals.items():
                _append(self.parts.setdefault(name, []), s)
            return
        starts = steps[::n]
        _append(self.steps, np.column_stack((starts, starts + n // 2)).ravel())
        for name, s in signals.items():
            b = s.reshape(-1, n)
            lo, hi = np.argmin(b, axis=1), np.argmax(b, axis=1)
            rows = np.arange(len(b))
            first, second = np.minimum(lo, hi), np.maximum(lo, hi)
            _append(self.parts.setdefault(name, []),
                    np.column_stack((b[rows, first], b[rows, second])).ravel())

    def _close(self) -> None:
        """Keep a last, shorter bin."""
        if self.carry is not None:
            steps, signals = self.carry
            self.carry = None
            per_bin, self.per_bin = self.per_bin, len(steps)
            self._keep(steps, signals)
            self.per_bin = per_bin

    @property
    def time(self) -> np.ndarray:
        self._close()
        return np.concatenate(self.steps) * self.dt

    def __getitem__(self, name: str) -> np.ndarray:
        self._close()
        return np.concatenate(self.parts[name])


def shown_terms(view) -> list[str]:
    """The breakdown's terms to plot: the cutting force's, the weight's only in a run with it."""
    return [t for t in TORQUE_TERMS if t not in ('cutting', 'weight')
            or np.any(view['torque_' + t])]
