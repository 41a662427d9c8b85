# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Plots of a run: demand vs slide speed, following error, per-component torque."""

from __future__ import annotations

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

from .view import shown_terms  # noqa: E402


def plot_response(view, path: str, title: str = '') -> None:
    """Write ``response.png``: speed, following error and reaction torque terms.

    ``view`` is the run's :class:`~axis_drive_ros.analysis.view.PlotView`.
    """
    t = view.time
    fig, ax = plt.subplots(3, 1, figsize=(9, 9), sharex=True)
    ax[0].plot(t, view['demand_speed'] * 60e3, label='demand v*')
    ax[0].plot(t, view['slide_speed'] * 60e3, label='slide speed v')
    ax[0].set_ylabel('speed (mm/min)')
    ax[0].legend(loc='best')
    ax[0].set_title(title or 'axis response')
    ax[1].plot(t, view['following_error'] * 1e6)
    ax[1].set_ylabel('following error (µm)')
    for term in shown_terms(view):
        ax[2].plot(t, view['torque_' + term], label=term.replace('_', ' '))
    ax[2].plot(t, view['reaction_torque'], 'k--', lw=1, label='total (eq. 5)')
    ax[2].set_ylabel('reaction torque at motor (N·m)')
    ax[2].set_xlabel('time (s)')
    ax[2].legend(loc='best', fontsize=7, ncol=2)
    for a in ax:
        a.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
