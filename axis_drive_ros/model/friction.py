# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Stribeck variable friction (paper Fig. 3, built there from several Simulink blocks)."""

from __future__ import annotations

import math

SQRT_2E = math.sqrt(2.0 * math.e)


def stribeck(v: float, breakaway: float, coulomb: float, stribeck_velocity: float,
             coulomb_velocity: float, viscous: float) -> tuple[float, float]:
    """Friction force and its slope dF/dv at speed ``v``.

    ``F = sqrt(2e) (F_brk - F_C) exp(-(v/v_St)^2) v/v_St + F_C tanh(v/v_C) + f_v v``
    (Armstrong-Helouvry's curve in the form used by Simscape's translational friction;
    the hump peaks at exactly ``F_brk - F_C`` above ``F_C tanh`` at ``v = v_St / sqrt 2``).

    Parameters
    ----------
    v : float
        Sliding speed (m/s).
    breakaway, coulomb : float
        Breakaway force F_brk and Coulomb force F_C (N).
    stribeck_velocity, coulomb_velocity : float
        v_St and v_C (m/s).
    viscous : float
        Viscous coefficient f_v (N*s/m).

    Returns
    -------
    (force, slope) : tuple of float
        Force (N) and its derivative (N*s/m).
    """
    r = v / stribeck_velocity
    hump = SQRT_2E * (breakaway - coulomb)
    e = math.exp(-r * r)
    th = math.tanh(v / coulomb_velocity)
    force = hump * e * r + coulomb * th + viscous * v
    slope = (hump * e * (1.0 - 2.0 * r * r) / stribeck_velocity
             + coulomb * (1.0 - th * th) / coulomb_velocity + viscous)
    return force, slope
