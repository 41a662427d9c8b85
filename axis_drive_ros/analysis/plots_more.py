# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""More plots of a run: stacked reaction torques, the electrical side, the Bode diagram."""

from __future__ import annotations

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .view import shown_terms  # noqa: E402


def _save(fig, ax, path: str) -> None:
    for a in np.atleast_1d(ax):
        a.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_torques(view, path: str, title: str = '') -> None:
    """Write ``torques.png``: the eq. 5 reaction terms at the motor shaft, stacked.

    Positive and negative parts are stacked separately (above and below zero) so that
    opposing terms do not hide each other; the black line is their sum, the total
    reaction torque, and the grey one the motor torque ``Kt i``.  ``view`` is the run's
    :class:`~axis_drive_ros.analysis.view.PlotView`.
    """
    t = view.time
    shown = shown_terms(view)
    terms = np.array([view['torque_' + term] for term in shown])
    labels = [term.replace('_', ' ') for term in shown]
    colors = plt.rcParams['axes.prop_cycle'].by_key()['color']
    colors = [colors[i % len(colors)] for i in range(len(shown))]
    fig, ax = plt.subplots(figsize=(9, 5))
    ax.stackplot(t, np.clip(terms, 0.0, None), labels=labels, colors=colors, alpha=0.8)
    ax.stackplot(t, np.clip(terms, None, 0.0), colors=colors, alpha=0.8)
    ax.plot(t, view['reaction_torque'], 'k-', lw=1, label='total (eq. 5)')
    ax.plot(t, view['motor_torque'], '-', color='0.5', lw=0.8, label='motor Kt i')
    ax.set_xlabel('time (s)')
    ax.set_ylabel('reaction torque at motor (N·m)')
    ax.set_title(title or 'reaction torque by component')
    ax.legend(loc='best', fontsize=7, ncol=2)
    _save(fig, ax, path)


def plot_electrical(view, path: str, title: str = '') -> None:
    """Write ``electrical.png``: armature voltage and current against time (a PlotView)."""
    t = view.time
    fig, ax = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    ax[0].plot(t, view['voltage'], lw=1)
    ax[0].set_ylabel('armature voltage (V)')
    ax[0].set_title(title or 'electrical side')
    ax[1].plot(t, view['current'], lw=1)
    ax[1].set_ylabel('armature current (A)')
    ax[1].set_xlabel('time (s)')
    _save(fig, ax, path)


def plot_bode(sweep, path: str, model_freqs=None, model_gain=None, model_phase_deg=None,
              bandwidth=None, title: str = '') -> None:
    """Write ``bode.png``: measured gain and phase with the linear prediction overlaid.

    Parameters
    ----------
    sweep : axis_drive_ros.analysis.frequency.Sweep
        Measured points (markers).
    path : str
        Output file.
    model_freqs, model_gain, model_phase_deg : array_like, optional
        The linear model on a dense grid (line): frequencies (Hz), gain (ratio) and
        phase (deg).
    bandwidth : float, optional
        Measured -3 dB bandwidth (Hz), marked by a vertical line.
    title : str
        Figure title.
    """
    fig, ax = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    if model_freqs is not None:
        ax[0].semilogx(model_freqs, 20 * np.log10(model_gain), '-', label='linear model')
        ax[1].semilogx(model_freqs, model_phase_deg, '-', label='linear model')
    ax[0].semilogx(sweep.freqs, sweep.gain_db, 'o', label='measured')
    ax[1].semilogx(sweep.freqs, sweep.phase_deg, 'o', label='measured')
    ax[0].axhline(-3.0, color='0.6', ls=':', lw=1)
    if bandwidth is not None:
        for a in ax:
            a.axvline(bandwidth, color='0.6', ls='--', lw=1)
        ax[0].annotate(f'-3 dB: {bandwidth:.3g} Hz', (bandwidth, -3.0),
                       textcoords='offset points', xytext=(6, 6), fontsize=8)
    ax[0].set_ylabel('gain |v / v*| (dB)')
    ax[0].set_title(title or 'closed-loop response, slide speed / demand velocity')
    ax[0].legend(loc='best')
    ax[1].set_ylabel('phase (deg)')
    ax[1].set_xlabel('frequency (Hz)')
    _save(fig, ax, path)
