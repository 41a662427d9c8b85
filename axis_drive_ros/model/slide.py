# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Slide (table + workpiece) on its slideway, eq. 9."""

from __future__ import annotations

from dataclasses import dataclass

from .friction import stribeck
from .params import ParameterError, Params, param

GRAVITY = 9.80665


@dataclass(frozen=True)
class SlideParams(Params):
    mass: float = param(300.0, 'kg', 0.0, 1e5, lo_open=True, desc='M, slide + table + workpiece',
                        source='MODEL.md 200-500 kg')
    normal_load: float = param(0.0, 'N', 0.0, 1e6,
                               desc='normal load on the guideways beyond the weight M g')
    friction_coefficient: float = param(0.003, '1', 0.0, 1.0,
                                        desc='mu, guideway friction coefficient',
                                        source='MODEL.md rolling 0.002-0.004, plain 0.05-0.1')
    seal_drag: float = param(500.0, 'N', 0.0, 1e5, desc='wiper and seal drag force',
                             source='MODEL.md ~500 N')
    breakaway_ratio: float = param(1.2, '1', 1.0, 10.0,
                                   desc='breakaway force / Coulomb force (Stribeck hump)',
                                   source='typical 1.1-1.5')
    stribeck_velocity: float = param(2e-3, 'm/s', 0.0, 1.0, lo_open=True,
                                     desc='v_St, Stribeck velocity', source='typical 1e-3-1e-2')
    coulomb_velocity: float = param(2e-4, 'm/s', 0.0, 1.0, lo_open=True,
                                    desc='v_C, speed scale of tanh(v/v_C) standing in for sign(v)',
                                    source='v_St / 10')
    viscous_friction: float = param(50.0, 'N*s/m', 0.0, 1e6, desc='f_v, guideway viscous friction',
                                    source='estimate')
    variable_friction: bool = param(True, desc='false: the slideway has no friction at all')
    gravity: str = param('none', choices=('none', 'negative', 'positive'),
                         desc='gravity along the axis: none (a horizontal axis), negative (a '
                              'vertical axis whose positive motion raises the slide: a Z axis, '
                              'REP 103), positive (its positive motion lowers it)')
    counterweight_mass: float = param(0.0, 'kg', 0.0, 1e5,
                                      desc='m_c, counterweight of a vertical axis: its weight '
                                           'offsets the slide\'s, its mass moves with it')

    def validate(self):
        if self.coulomb_velocity > self.stribeck_velocity:
            raise ParameterError('coulomb_velocity', self.coulomb_velocity,
                                 f'must not exceed stribeck_velocity = {self.stribeck_velocity}')
        if self.counterweight_mass and self.gravity == 'none':
            raise ParameterError('counterweight_mass', self.counterweight_mass,
                                 "needs a vertical axis (gravity 'negative' or 'positive'): "
                                 'must be 0 with gravity none')

    @property
    def vertical(self) -> bool:
        return self.gravity != 'none'


class Slide:
    """The slide: inertia M a and slideway friction, eq. 9.

    ================  =====  ===========================================
    port              unit   meaning
    ================  =====  ===========================================
    in speed          m/s    slide speed v
    in accel          m/s^2  slide acceleration a
    out force_inertia N      M a
    out force_friction N     Stribeck friction with F_C = mu W + seal drag
    ================  =====  ===========================================

    The load on the guideways ``W = M g + normal_load`` sets the Coulomb level
    ``F_C = mu W + F_seal``; on a vertical axis (``gravity`` not none) the weight acts along
    the axis instead, ``W = normal_load``, and the slide's weight less the counterweight's,
    ``F_w = +-(M - m_c) g``, is a force of its own (:meth:`force_weight`); the counterweight's
    mass moves with the slide: ``M + m_c`` in the inertial force.
    """

    def __init__(self, params: SlideParams):
        self.p = params
        self.weight = (0.0 if params.vertical else params.mass * GRAVITY) + params.normal_load
        self.coulomb = params.friction_coefficient * self.weight + params.seal_drag
        self.breakaway = params.breakaway_ratio * self.coulomb
        self.moving_mass = params.mass + params.counterweight_mass

    def force_inertia(self, accel: float) -> float:
        """Inertial force (M + m_c) a (N)."""
        return self.moving_mass * accel

    def force_weight(self) -> float:
        """The weight's force along the axis, against positive motion (N): 0 if horizontal.

        ``(M - m_c) g`` with gravity negative (positive motion lifts the slide), its
        opposite with gravity positive.
        """
        sign = {'none': 0.0, 'negative': 1.0, 'positive': -1.0}[self.p.gravity]
        return sign * (self.p.mass - self.p.counterweight_mass) * GRAVITY if sign else 0.0

    def force_friction(self, speed: float) -> tuple[float, float]:
        """Slideway friction force (N) and its slope dF/dv (N*s/m)."""
        p = self.p
        if not p.variable_friction:
            return 0.0, 0.0
        return stribeck(speed, self.breakaway, self.coulomb, p.stribeck_velocity,
                        p.coulomb_velocity, p.viscous_friction)
