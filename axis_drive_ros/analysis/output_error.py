# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Output-error refinement of the Stribeck fit: candidate machines on the batch scheduler.

The equation-error fit (:mod:`.friction_fit`) explains the recorded current by the
recorded motion; what the 1 ms samples miss inside a step (the current ripple) biases
``J`` (identify.py).  Here each candidate ``(J, B, Tc, Ts, ws)`` is a whole machine,
the bag's own (its ``config.yaml``) with the motor's and slideway's parameters set so
that its lumped terms at the motor shaft are the candidate's, and the candidates are
simulated together by the batch scheduler (:class:`~axis_drive_ros.model.batch.
BatchScheduler`): the closed loop, its sampling and its current loop included.  The
residual is the same as the equation-error fit's: the trapezoid of the simulated
current against that of the recorded one, over the same steps.  The fit starts at the
equation-error estimate; :func:`.friction_fit.solve` with a Jacobian of one batch of
``1 + 5`` machines per iteration.

The candidate's lumped terms map onto the machine affinely (eq. 4-9): ``rotor_inertia =
J - J_L``, ``viscous_friction = B - B_L`` (``J_L``, ``B_L`` the load's, fixed),
``seal_drag`` so that the Coulomb level is ``Tc``, ``breakaway_ratio = 1 + Ts / T_C``
(``T_C`` the slideway's Coulomb torque at the motor), ``stribeck_velocity = ws`` times
the metres per motor radian.  ``Kt`` (and ``Ke = Kt``) is the armature equation's or
``--kt``: from current and motion alone it is not identifiable (identify.py).  ``T0`` has
no machine parameter: the simulation has none.  The support bearings stay as the
machine has them (their Palmgren torque is neither viscous nor Coulomb).
"""

from __future__ import annotations

import numpy as np

from .friction_fit import NAMES as EQUATION_NAMES
from .friction_fit import Solution, solve

NAMES = ('J', 'B', 'Tc', 'Ts', 'ws')
STEP = 1e-6
"""Relative step of the finite differences: the simulation's encoder counts are integers,
so a step of ``sqrt(eps)`` would see a count flip as an infinite slope."""


class SimulatedBalance:
    """The bag's machine with candidate lumped terms, simulated on the batch scheduler.

    ``target``: the recorded ``int i dt`` over the steps ``used`` (as the equation-error
    fit's); :meth:`evaluate` the simulated one for rows of :data:`NAMES`.
    """

    def __init__(self, machine, kt: float, target: np.ndarray, used: np.ndarray):
        self.machine = machine.with_overrides([f'drive.motor.torque_constant={kt!r}',
                                               f'drive.motor.back_emf_constant={kt!r}'])
        load = self.machine.build('load')
        cp, bs, slide = load.coupling, load.ballscrew, load.slide
        screw_to_motor = cp.torque_at_a(1.0)
        self.force_to_motor = 1.0 / load.force_per_torque
        self.metres_per_rad = load.metres_per_rad
        self.load_inertia = load.reflected_inertia
        self.load_viscous = (bs.p.viscous_drag * screw_to_motor * cp.speed_b(1.0)
                             + slide.p.viscous_friction * self.force_to_motor
                             * self.metres_per_rad)
        self.preload = bs.p.preload_drag * screw_to_motor
        self.weight_friction = slide.p.friction_coefficient * slide.weight
        self.min_ws = slide.p.coulomb_velocity / self.metres_per_rad
        self.target, self.used = target, used
        self.dt = self.machine.run.exchange_period

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Where every parameter of the machine stays within its range."""
        coulomb = self.preload + self.weight_friction * self.force_to_motor
        lower = np.array([self.load_inertia * (1 + 1e-9), self.load_viscous, coulomb, 0.0,
                          self.min_ws])
        upper = np.array([np.inf, np.inf, np.inf, np.inf, 1.0 / self.metres_per_rad])
        return lower, upper

    def overrides(self, row) -> list[str]:
        """The ``--set`` assignments that give the machine the lumped terms of ``row``."""
        j, b, tc, ts, ws = (float(v) for v in row)
        slide_coulomb = (tc - self.preload) / self.force_to_motor        # F_C, N
        ratio = min(1.0 + ts / (slide_coulomb * self.force_to_motor), 10.0)
        return [f'drive.motor.rotor_inertia={j - self.load_inertia!r}',
                f'drive.motor.viscous_friction={b - self.load_viscous!r}',
                f'load.slide.seal_drag={max(slide_coulomb - self.weight_friction, 0.0)!r}',
                f'load.slide.breakaway_ratio={ratio!r}',
                f'load.slide.stribeck_velocity={ws * self.metres_per_rad!r}']

    def evaluate(self, rows: np.ndarray) -> np.ndarray:
        """The simulated ``int i dt`` over the steps used, for each row (``N x steps``)."""
        from ..model.batch import BatchScheduler
        machines = [self.machine.with_overrides(self.overrides(r)) for r in np.atleast_2d(rows)]
        chunks = []
        BatchScheduler(machines).run(lambda t: chunks.append(t['drive.current']),
                                     record=['drive.current'], chunk=self.machine.run.steps + 1)
        current = np.concatenate(chunks, axis=1)
        return (0.5 * (current[:, 1:] + current[:, :-1]) * self.dt)[:, self.used]


def refine(model: SimulatedBalance, start: np.ndarray) -> Solution:
    """The output-error fit from ``start`` (a row of :data:`NAMES`, e.g. the equation fit's)."""
    lower, upper = model.bounds()
    start = np.clip(np.asarray(start, float), lower, upper)
    scale = np.abs(start)
    scale[NAMES.index('Ts')] = max(scale[NAMES.index('Ts')], 0.1 * scale[NAMES.index('Tc')])
    return solve(model.evaluate, model.target, start, lower, upper, scale, STEP)


def start_row(per_kt: np.ndarray, kt: float) -> np.ndarray:
    """The equation-error row (per unit ``Kt``, :data:`friction_fit.NAMES`) in SI, as NAMES."""
    row = dict(zip(EQUATION_NAMES, per_kt))
    return np.array([row[n] * (1.0 if n == 'ws' else kt) for n in NAMES])
