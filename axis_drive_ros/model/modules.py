# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Controller, drive and load modules: the units that run as separate nodes.

Sign convention (Modelica flange style): motion (angle, speed, acceleration) flows
downstream from the drive to the load, positive in the positive slide direction; torque
flows back upstream, and a positive reaction torque opposes positive motion.

Exchange schedule (Jacobi): at step ``k`` every module publishes ``y[k] = output(k, x[k])``
from its own state only, then advances ``x[k+1] = update(k, x[k], u[k])`` where ``u[k]``
is wired from the other modules' ``y[k]``.  No output depends on the same step's inputs,
so the modules can run in parallel processes and the result does not depend on the
order in which messages arrive.

The stable split (MODEL.md, "The coupling problem"): the load is rigidly coupled, so it
publishes its reflected inertia ``J_L`` and its non-inertial torque ``T(w_ref)`` with the
slope ``dT/dw`` at the speed ``w_ref`` it was evaluated at.  The drive integrates
``J_m + J_L`` itself and applies ``T(w_ref) + max(dT/dw, 0) (w[k+1] - w_ref)``
(linearly implicit in the end-of-step speed).  The load receives the motion of step
``k - 1`` and its torque is applied over ``[t_k, t_{k+1}]``, so it linearises about the
predicted end-of-step speed ``w_ref = w + 2 dt dw/dt``, which leaves the implicit
correction only the prediction error to absorb.  The load reports its inertial torques
from the acceleration it is sent.  No root at ``z = -J_L/J_m`` arises, whatever the
inertia ratio, and stiff friction near zero speed cannot chatter.

Stamps: an output describes the instant of its step.  Those a module computes from the
step's inputs (:attr:`Module.FROM_INPUTS`: the load's torque breakdown and slide motion,
from the motor motion of step ``k``) are recorded with step ``k`` although the update of
step ``k`` makes them; nothing is wired from them, so they feed nothing through.

A compliant transmission (``load.compliance``, docs/compliance.md) is not split either:
the drive integrates the spring and the inertia beyond it (``second_*``) exactly with its
own states, and the load supplies that inertia, the reflected stiffness and damping and
its friction linearised the same way.
"""

from __future__ import annotations

import functools
import math
import operator
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .amplifier import Amplifier
from .ballscrew import Ballscrew
from .bearings import SupportBearings
from .compliance import Compliance, ComplianceParams
from .controller import PositionController
from .coupling import Coupling
from .cutting import CuttingForce
from .demand import DemandGenerator
from .interpolator import AXES, AxisLimits, Interpolator, ProgramParams, program_segments
from .linalg import zoh
from .motor import DCMotor
from .preamplifier import Preamplifier
from .sensors import Encoder, Tachometer
from .slide import Slide


@dataclass(frozen=True)
class Stepping:
    """A module's step functions for one pure run (:meth:`Module.stepping`).

    ``initial_state()``, ``output(k, x)`` and ``update(k, x, u)`` as the module's, except
    that ``update`` takes the first ``inputs`` of its ``INPUTS`` only (the others are not
    passed), and the outputs (what ``output`` returns, and ``update`` for a module whose
    state is its outputs) leave out the last ``len(constants) + len(copies)`` of its
    ``OUTPUTS``: those in ``constants`` have that value at every step, each in
    ``copies`` is at every step the output it names.
    """

    initial_state: Callable
    output: Callable
    update: Callable
    inputs: int
    constants: dict[str, float]
    copies: dict[str, str] = field(default_factory=dict)


class Module:
    """A group of components advanced together on the lockstep clock.

    Subclasses declare ``NAME``, ``INPUTS`` and ``OUTPUTS`` (tuples of ``(name, unit)``)
    and implement :meth:`initial_state`, :meth:`output` and :meth:`update`.
    """

    NAME = ''
    INPUTS: tuple[tuple[str, str], ...] = ()
    OUTPUTS: tuple[tuple[str, str], ...] = ()
    FROM_INPUTS: tuple[str, ...] = ()
    """Outputs that describe the step's inputs ``u[k]``: their value of step ``k`` is the
    one ``output(k + 1, update(k, x[k], u[k]))`` returns, recorded (and stamped) with
    step ``k``.  Recorded only: a module wired from them would feed through."""
    DEFAULTS: dict[str, float] = {}
    """Inputs that may go unfed (their source module is not in the run): their value."""

    @classmethod
    @functools.cache
    def input_names(cls) -> tuple[str, ...]:
        return tuple(n for n, _ in cls.INPUTS)

    @classmethod
    @functools.cache
    def output_names(cls) -> tuple[str, ...]:
        return tuple(n for n, _ in cls.OUTPUTS)

    @classmethod
    @functools.cache
    def output_index(cls, name: str) -> int:
        return cls.output_names().index(name)

    def stepping(self, fixed: dict[str, float]) -> Stepping:
        """How the pure scheduler steps this module in a run (its :class:`Stepping`).

        ``fixed``: the inputs that keep one value throughout the run (defaults of unfed
        inputs, other modules' constants), and that value.  A module may then leave out
        what its configuration lacks (a rigid load's spring), so that the paper's axis
        steps as it did before the compliance and the cut existed.  The default: this
        module's own methods, every port.
        """
        return Stepping(self.initial_state, self.output, self.update, len(self.INPUTS), {})

    def initial_state(self):
        raise NotImplementedError

    def output(self, k: int, x) -> tuple[float, ...]:
        raise NotImplementedError

    def update(self, k: int, x, u):
        raise NotImplementedError

    TUNABLE: tuple[str, ...] = ()
    """Components whose parameters may change during a run (loop gains)."""

    def diagnose(self, y) -> list[tuple[str, int, str, dict]]:
        """Condition-monitoring statuses of the outputs ``y``.

        Each is ``(name, level, message, values)`` with level 0 OK, 1 WARN, 2 ERROR
        (the diagnostic_msgs levels); ``levels(y)`` are their levels.
        """
        return []

    def levels(self, y) -> tuple[int, ...]:
        """The levels of ``diagnose(y)``'s statuses, cheaply: checked every step."""
        return ()

    def retune(self, component: str, params) -> None:
        """Replace a tunable component's parameters; the state carries over."""
        raise ValueError(f'{self.NAME}.{component} cannot change during a run')

    def beyond_the_paper(self) -> str:
        """What of this module the paper's rigid axis does not have ('' if nothing).

        One phrase naming the parameter: the analyses written on the paper's model refuse
        (the tuning) or warn about (the identification) a module that names any.
        """
        return ''


DEMAND_PORTS = (('demand_position', 'm'), ('demand_velocity', 'm/s'),
                ('demand_acceleration', 'm/s^2'))
"""The demand the controller follows, as its outputs record it and its inputs take it."""


class ControllerModule(Module):
    """CNC block: demand generator and the eq. 1 position controller.

    With the ``interpolator`` in the run (``interpolated``), the demand is its input
    instead: the interpolator's output of step k is the demand of step k + 1, which the
    controller keeps in its state for step k + 1 (its update of step k + 1 takes the error
    from it, and its output of step k + 1 records it), so the schedule and the arithmetic
    are those of its own demand generator.  Without it the demand inputs are unfed (their
    defaults, unused).
    """

    NAME = 'controller'
    INPUTS = (('encoder_count', 'count'), ('encoder_counts_per_rad', 'count/rad'),
              ('motor_angle_per_metre', 'rad/m'), *DEMAND_PORTS)
    DEFAULTS = {name: 0.0 for name, _ in DEMAND_PORTS}
    OUTPUTS = (('command', 'V'), *DEMAND_PORTS, ('following_error', 'm'),
               ('command_gain', 'V/count'), ('following_error_limit', 'm'))
    """The tunable gains are outputs too, so a bag records when a change took effect."""
    CHUNK = 1024

    def __init__(self, demand: DemandGenerator, controller: PositionController, dt: float,
                 interpolated: bool = False):
        self.demand, self.controller, self.dt = demand, controller, dt
        self._gains = (controller.gain, controller.p.following_error_limit)
        self._error_and_limit = operator.itemgetter(
            self.output_index('following_error'), self.output_index('following_error_limit'))
        self._chunk = -1
        self._table = None
        self.interpolated = interpolated
        if interpolated:
            self.initial_state, self.output, self.update = (
                self._initial_interpolated, self._output_interpolated,
                self._update_interpolated)

    def demand_at(self, k: int) -> tuple[float, float, float]:
        """Demand (position, velocity, acceleration) at step ``k``, t = k dt exactly."""
        chunk, i = divmod(k, self.CHUNK)
        if chunk != self._chunk:
            steps = np.arange(chunk * self.CHUNK, (chunk + 1) * self.CHUNK)
            self._table = np.array(self.demand.sample(steps * self.dt)).T.tolist()
            self._chunk = chunk
        return self._table[i]

    TUNABLE = ('position_controller',)

    def levels(self, y):
        error, limit = self._error_and_limit(y)
        return (2 if abs(error) > limit else 0,)

    def diagnose(self, y):
        error = abs(y[self.output_index('following_error')])
        limit = y[self.output_index('following_error_limit')]
        level = 2 if error > limit else 0
        text = f'following error {error * 1e3:.3f} mm (limit {limit * 1e3:g} mm)'
        return [('following error', level, ('exceeded: ' if level else '') + text,
                 {'following_error_m': error, 'limit_m': limit})]

    def retune(self, component, params):
        if component != 'position_controller':
            super().retune(component, params)
        self.controller = PositionController(params)
        self._gains = (self.controller.gain, params.following_error_limit)

    def initial_state(self):
        return (0.0, 0.0)

    def output(self, k, x):
        chunk, i = divmod(k, self.CHUNK)
        demand = self._table[i] if chunk == self._chunk else self.demand_at(k)
        return (x[0], *demand, x[1], *self._gains)

    def update(self, k, x, u):
        return self._update_own(k, x, u[:3])

    def _update_own(self, k, x, u):
        """:meth:`update` with its own demand generator: the first three inputs only."""
        encoder, counts_per_rad, rad_per_metre = u
        counts_per_metre = counts_per_rad * rad_per_metre
        chunk, i = divmod(k, self.CHUNK)
        position = (self._table[i] if chunk == self._chunk else self.demand_at(k))[0]
        error = position * counts_per_metre - encoder
        return (self.controller.command(error), error / counts_per_metre)

    def stepping(self, fixed):
        # Its own demand generator: the demand inputs (unfed) are not passed.
        if self.interpolated:
            return super().stepping(fixed)
        return Stepping(self.initial_state, self.output, self._update_own, 3, {})

    # With the interpolator: the state is (command, error, the demand of its step).
    def _initial_interpolated(self):
        return (0.0, 0.0, 0.0, 0.0, 0.0)   # a program starts at rest at 0

    def _output_interpolated(self, k, x):
        return (x[0], x[2], x[3], x[4], x[1], *self._gains)

    def _update_interpolated(self, k, x, u):
        encoder, counts_per_rad, rad_per_metre = u[0], u[1], u[2]
        counts_per_metre = counts_per_rad * rad_per_metre
        error = x[2] * counts_per_metre - encoder
        return (self.controller.command(error), error / counts_per_metre, u[3], u[4], u[5])


SECOND_INERTIA_PORTS = (('stiffness', 'N*m/rad'), ('damping', 'N*m*s/rad'),
                        ('second_inertia', 'kg*m^2'), ('second_torque', 'N*m'),
                        ('second_torque_slope', 'N*m*s/rad'),
                        ('second_reference_speed', 'rad/s'))
"""A compliant transmission's spring and second inertia, at the motor shaft (all 0: rigid)."""


class DriveModule(Module):
    """Axis actuator: preamplifier (eq. 2), current loop (eq. 3), motor (eq. 4), sensors.

    The linear part (preamplifier, current loop, armature, rotor) is discretised exactly
    with a zero-order hold over the exchange period, so the current loop's 0.15 ms time
    constant needs no small step.  Near or at the current or voltage limit the step is
    split into ``substeps`` pieces, each exact in the saturation mode found at its start;
    a piece that ends in another mode is halved until the change is located to
    ``dt / substeps / 2**MAX_HALVINGS``.
    """

    NAME = 'drive'
    INPUTS = ((('command', 'V'), ('load_torque', 'N*m'), ('load_torque_slope', 'N*m*s/rad'),
               ('load_reference_speed', 'rad/s'), ('load_inertia', 'kg*m^2'),
               ('load_stiffness', 'N*m/rad'), ('load_damping', 'N*m*s/rad'))
              + SECOND_INERTIA_PORTS[2:])
    OUTPUTS = (('angle', 'rad'), ('speed', 'rad/s'), ('acceleration', 'rad/s^2'),
               ('encoder_count', 'count'), ('encoder_counts_per_rad', 'count/rad'),
               ('tacho_voltage', 'V'), ('current', 'A'), ('voltage', 'V'),
               ('motor_torque', 'N*m'), ('current_demand', 'V'), ('load_torque_applied', 'N*m'),
               ('preamp_gain', 'V/(V*s)'), ('preamp_t1', 's'), ('preamp_t2', '1/s'),
               ('preamp_t3', '1/s^2'), ('second_angle', 'rad'), ('second_speed', 'rad/s'),
               ('second_acceleration', 'rad/s^2'))
    """The preamplifier's (tunable) parameters are outputs, so a bag records changes.
    ``second_*``: the motion beyond a compliant transmission's spring, at the motor shaft
    (the motor's own for a rigid one)."""
    RIGID_SAME = {'second_angle': 'angle', 'second_speed': 'speed',
                  'second_acceleration': 'acceleration'}
    """Outputs that are another output on a rigid axis (analysis/measurement.py reads it)."""
    STATES = (('p1', 'V*s^2'), ('p2', 'V*s'), ('current', 'A'), ('speed', 'rad/s'),
              ('angle', 'rad'), ('load_torque_applied', 'N*m'), ('load_inertia', 'kg*m^2'))

    def __init__(self, preamp: Preamplifier, amplifier: Amplifier, motor: DCMotor,
                 tacho: Tachometer, encoder: Encoder, dt: float, substeps: int = 10):
        self.preamp, self.amp, self.motor = preamp, amplifier, motor
        self.tacho, self.encoder = tacho, encoder
        self.dt, self.substeps = dt, substeps
        self._preamp_gain, self._t1 = preamp.p.gain, preamp.p.t1
        self._preamp_params = (preamp.p.gain, preamp.p.t1, preamp.p.t2, preamp.p.t3)
        self._current_sense_gain = amplifier.p.current_sense_gain
        self._v_max = amplifier.p.bridge_voltage
        self._amp_gain = amplifier.gain
        self._demand_and_voltage = operator.itemgetter(
            self.output_index('current_demand'), self.output_index('voltage'))
        self._margins = (self.LINEAR_MARGIN * amplifier.demand_limit,
                         self.LINEAR_MARGIN * amplifier.p.bridge_voltage)
        self._cache: dict = {}

    # Linear system in each saturation mode ------------------------------------------
    def linear_system(self, load_inertia: float, mode=(0, 0)):
        """``z' = A z + B w`` with ``z = [p1, p2, i, w, theta]``, ``w = [u_c, T, 1]``.

        ``mode = (current_limit, voltage_limit)``, each -1, 0 or +1 for clamped low,
        linear, clamped high.  Assembled from the components' own state-space forms.
        """
        ap, bp, cp, _ = self.preamp.state_space()
        am, bm = self.motor.state_space(load_inertia)
        a = np.zeros((5, 5))
        b = np.zeros((5, 3))
        a[0:2, 0:2] = ap
        a[0:2, 3] -= bp[:, 0] * self.tacho.p.gain
        b[0:2, 0] = bp[:, 0]
        a[2:5, 2:5] = am
        b[2:5, 1] = bm[:, 1]
        k_cs = self.amp.p.current_sense_gain
        cv = np.zeros(5)
        dv = 0.0
        if mode[1]:
            dv = mode[1] * self.amp.p.bridge_voltage
        else:
            cv[2] = -self.amp.gain * k_cs
            if mode[0]:
                dv = mode[0] * self.amp.gain * self.amp.demand_limit
            else:
                cv[0:2] += self.amp.gain * cp[0]
        a[2:5, :] += np.outer(bm[:, 0], cv)
        b[2:5, 2] += bm[:, 0] * dv
        return a, b

    def compliant_system(self, structure, mode=(0, 0)):
        """``z' = A z + B w``, ``z = [p1, p2, i, w, theta, w2, phi]``, ``w = [u_c, T, 1, T2]``.

        :meth:`linear_system` with a second inertia ``J2`` on a spring: ``structure =
        (J1_load, k, c, J2)`` at the motor shaft, ``phi = theta - theta2`` the spring's
        twist, ``T2`` the second inertia's non-inertial torque:
        ``J1 w' = ... - T - k phi - c (w - w2)``, ``J2 w2' = k phi + c (w - w2) - T2``.
        """
        load_inertia, stiffness, damping, second_inertia = structure
        a5, b5 = self.linear_system(load_inertia, mode)
        a, b = np.zeros((7, 7)), np.zeros((7, 4))
        a[:5, :5], b[:5, :3] = a5, b5
        j1 = self.motor.p.rotor_inertia + load_inertia
        a[3, 3] -= damping / j1
        a[3, 5] += damping / j1
        a[3, 6] -= stiffness / j1
        a[5, 3], a[5, 5], a[5, 6] = (damping / second_inertia, -damping / second_inertia,
                                     stiffness / second_inertia)
        a[6, 3], a[6, 5] = 1.0, -1.0
        b[5, 3] = -1.0 / second_inertia
        return a, b

    def _discrete_compliant(self, structure, mode, h: float):
        key = (structure, mode, h)
        hit = self._cache.get(key)
        if hit is None:
            phi, gamma = zoh(*self.compliant_system(structure, mode), h)
            hit = (np.hstack([phi, gamma]), gamma[:, 1], gamma[:, 3])
            self._cache[key] = hit
        return hit

    @staticmethod
    def _advance_compliant(z, inputs, slopes, system):
        # As _advance, implicit in both end-of-step speeds w1 = z1[3] and w21 = z1[5].
        matrix, g1, g2 = system
        d1, d2 = slopes
        pred = matrix @ np.concatenate((z, inputs))
        a, b = 1.0 - g1[3] * d1, -g2[3] * d2
        c, d = -g1[5] * d1, 1.0 - g2[5] * d2
        det = a * d - b * c
        w1 = (d * pred[3] - b * pred[5]) / det
        w21 = (a * pred[5] - c * pred[3]) / det
        return pred + g1 * (d1 * w1) + g2 * (d2 * w21), (w1, w21)

    def _discrete(self, load_inertia: float, mode, h: float):
        key = (load_inertia, mode, h)
        hit = self._cache.get(key)
        if hit is None:
            phi, gamma = zoh(*self.linear_system(load_inertia, mode), h)
            rows = tuple(tuple(r) for r in np.hstack([phi, gamma]).tolist())
            hit = (rows, gamma[:, 1].tolist(), float(gamma[3, 1]))
            self._cache[key] = hit
        return hit

    def mode(self, p1: float, p2: float, i: float) -> tuple[int, int]:
        """Saturation mode ``(current, voltage)`` of the amplifier at this state."""
        amp = self.amp
        demand = self._preamp_gain * (p1 + self._t1 * p2)
        lim = amp.demand_limit
        m_i = 1 if demand > lim else -1 if demand < -lim else 0
        v = amp.gain * (amp.clamped_demand(demand) - self._current_sense_gain * i)
        lim_v = self._v_max
        return m_i, (1 if v > lim_v else -1 if v < -lim_v else 0)

    @staticmethod
    def _advance(z, command, t_const, slope, system):
        # z1 = Phi z + Gamma [u_c, T0 - D w_ref + D w1, 1], implicit in w1 = z1[3].
        rows, gamma_t, g = system
        p1, p2, i, w, theta = z
        # Plain floats: for a 5 x 8 product this beats a numpy call's overhead.
        pred = [r0 * p1 + r1 * p2 + r2 * i + r3 * w + r4 * theta + r5 * command + r6 * t_const + r7
                for r0, r1, r2, r3, r4, r5, r6, r7 in rows]
        w1 = pred[3] / (1.0 - g * slope)
        d = slope * w1
        return [p + gt * d for p, gt in zip(pred, gamma_t)], w1

    # Module interface ---------------------------------------------------------------
    TUNABLE = ('preamplifier',)

    def levels(self, y):
        demand, voltage = self._demand_and_voltage(y)
        return (1 if abs(demand) >= self.amp.demand_limit or abs(voltage) >= self._v_max else 0,)

    def diagnose(self, y):
        i = self.output_index
        current, voltage = y[i('current')], y[i('voltage')]
        current_limited = abs(y[i('current_demand')]) >= self.amp.demand_limit
        voltage_limited = abs(voltage) >= self.amp.p.bridge_voltage
        limits = [n for n, on in (('current', current_limited), ('voltage', voltage_limited))
                  if on]
        return [('amplifier saturation', 1 if limits else 0,
                 (' and '.join(limits) + ' limit active') if limits else 'linear',
                 {'current_a': current, 'voltage_v': voltage})]

    def retune(self, component, params):
        if component != 'preamplifier':
            super().retune(component, params)
        self.preamp = Preamplifier(params)
        self._preamp_gain, self._t1 = params.gain, params.t1
        self._preamp_params = (params.gain, params.t1, params.t2, params.t3)
        self._cache.clear()

    def initial_state(self):
        return (0.0,) * 7

    def stepping(self, fixed):
        # A load without a spring (stiffness 0 throughout): the rigid step, 5 inputs.
        if fixed.get('load_stiffness') == 0.0:
            return Stepping(self.initial_state, self._output_rigid, self._update_rigid, 5, {},
                            self.RIGID_SAME)
        return super().stepping(fixed)

    def output(self, k, x):
        if len(x) > 7:
            return self._output_compliant(x)
        y = self._output_rigid(k, x)
        return (*y, y[0], y[1], y[2])   # second_*: the motor's own motion

    def _output_rigid(self, k, x):
        """The outputs but ``second_*`` (:attr:`RIGID_SAME`) of a rigid state."""
        p1, p2, i, w, theta, t_applied, load_inertia = x
        motor, amp = self.motor.p, self.amp
        demand = self._preamp_gain * (p1 + self._t1 * p2)
        torque = motor.torque_constant * i
        accel = (torque - motor.viscous_friction * w - t_applied) / (
            motor.rotor_inertia + load_inertia)
        return (theta, w, accel, self.encoder.count(theta), self.encoder.counts_per_rad,
                self.tacho.voltage(w), i, amp.voltage(demand, i), torque,
                amp.clamped_demand(demand), t_applied, *self._preamp_params)

    def _output_compliant(self, x):
        """``load_torque_applied`` is the motor side's: held ``T`` plus the spring's now."""
        (p1, p2, i, w, theta, t_applied, load_inertia, w2, twist, t2_applied, stiffness,
         damping, second_inertia) = x
        spring = stiffness * twist + damping * (w - w2)
        y = self._output_rigid(0, (p1, p2, i, w, theta, t_applied + spring, load_inertia))
        return (*y, theta - twist, w2, (spring - t2_applied) / second_inertia)

    LINEAR_MARGIN = 0.8
    """A whole step is taken in one piece only while both its ends stay within this
    fraction of the current and voltage limits, so a limit reached inside a step is
    still resolved by the sub-steps."""

    def _linear(self, p1: float, p2: float, i: float) -> bool:
        # Both limits with margin: the per-step hot path.
        demand = self._preamp_gain * (p1 + self._t1 * p2)
        lim, v_lim = self._margins
        return -lim <= demand <= lim and -v_lim <= self._amp_gain * (
            demand - self._current_sense_gain * i) <= v_lim

    MAX_HALVINGS = 8
    """A sub-step whose end is in another saturation mode than its start is halved, down
    to ``internal_step / 2**8``, so a mode change is located to within that."""

    def _substep(self, z, advance, h, depth=0):
        # advance(z, mode, h) -> (z1, end-of-step speeds), exact in the mode at z.
        mode = self.mode(z[0], z[1], z[2])
        z1, w1 = advance(z, mode, h)
        if depth < self.MAX_HALVINGS and self.mode(z1[0], z1[1], z1[2]) != mode:
            z_half, _ = self._substep(z, advance, h / 2, depth + 1)
            return self._substep(z_half, advance, h / 2, depth + 1)
        return z1, w1

    def _update_compliant(self, x, u):
        (command, torque, slope, w_ref, load_inertia, stiffness, damping, second_inertia,
         second_torque, second_slope, second_ref) = u
        structure = (load_inertia, stiffness, damping, second_inertia)
        slopes = (max(slope, 0.0), max(second_slope, 0.0))
        inputs = (command, torque - slopes[0] * w_ref, 1.0, second_torque - slopes[1] * second_ref)
        # A rigid state (step 0) is a compliant one without twist.
        z = np.array(x[:5] + (x[7:9] if len(x) > 7 else (x[3], 0.0)))

        def advance(z, mode, h):
            return self._advance_compliant(z, inputs, slopes,
                                           self._discrete_compliant(structure, mode, h))
        z1, ws = None, None
        if self._linear(z[0], z[1], z[2]):
            z1, ws = advance(z, (0, 0), self.dt)
        if z1 is None or not self._linear(z1[0], z1[1], z1[2]):
            h = self.dt / self.substeps
            z1 = z
            for _ in range(self.substeps):
                z1, ws = self._substep(z1, advance, h)
        applied = [inputs[i] + d * w for i, d, w in zip((1, 3), slopes, ws)]
        return (*z1[:5].tolist(), applied[0], load_inertia, *z1[5:].tolist(), applied[1],
                *structure[1:])

    def update(self, k, x, u):
        if len(u) > 5:
            if u[5]:
                return self._update_compliant(x, u)
            u = u[:5]
        return self._update_rigid(k, x, u)

    def _update_rigid(self, k, x, u):
        command, torque, slope, w_ref, load_inertia = u
        if slope < 0.0:
            slope = 0.0
        t_const = torque - slope * w_ref
        p1, p2, i, w, theta = x[0], x[1], x[2], x[3], x[4]
        if self._linear(p1, p2, i):
            system = self._cache.get((load_inertia, (0, 0), self.dt))
            if system is None:
                system = self._discrete(load_inertia, (0, 0), self.dt)
            (r0, r1, r2, r3, r4), gamma_t, g = system
            # _advance written out for the one-piece step, the per-step hot path.
            z = [a * p1 + b * p2 + c * i + d * w + e * theta + f * command + h * t_const + o
                 for a, b, c, d, e, f, h, o in (r0, r1, r2, r3, r4)]
            w1 = z[3] / (1.0 - g * slope)
            dw = slope * w1
            z1 = [zj + gj * dw for zj, gj in zip(z, gamma_t)]
            if self._linear(z1[0], z1[1], z1[2]):
                return (*z1, t_const + dw, load_inertia)
        h = self.dt / self.substeps
        z1 = x[:5]

        def advance(z, mode, h):
            return self._advance(z, command, t_const, slope,
                                 self._discrete(load_inertia, mode, h))
        for _ in range(self.substeps):
            z1, w1 = self._substep(z1, advance, h)
        return (*z1, t_const + slope * w1, load_inertia)


LOAD_TERMS = ('driving_pulley', 'driven_pulley', 'ballscrew_inertia', 'ballscrew_drag',
              'slide_inertia', 'slideway_friction', 'bearings')
"""The eq. 5 reaction torque terms, in the order the load reports them."""
NON_INERTIAL = ('ballscrew_drag', 'slideway_friction', 'bearings')
"""The non-inertial terms among them, in the order :meth:`LoadModule.non_inertial_terms`
gives them."""


_NOT_RIGID = (0.0,) * (len(SECOND_INERTIA_PORTS) + 4)
"""A rigid load's last outputs: the spring's ports, the cut's and the weight's torque and
force, all 0 (a cut and a weight added by :meth:`LoadModule._with_slide_forces`)."""


class LoadModule(Module):
    """Mechanical system: coupling, ballscrew, support bearings, slide (eq. 5-10).

    Every reaction term is reported as a torque at the motor shaft and as the equivalent
    force at the slide (the force that, applied at the slide, loads the motor the same).

    With a compliant transmission (:mod:`.compliance`) the terms beyond the spring act on
    a second inertia ``J2`` that the drive integrates with the spring: the load
    publishes ``J2``, the reflected stiffness and damping, and the second inertia's
    non-inertial torque with its slope at ``second_reference_speed``, as it does for the
    motor side; it reports each term from the motion (``second_angle``,
    ``second_speed``) of the body it acts on, and ``J2``'s acceleration from the spring's
    torque.
    """

    NAME = 'load'
    INPUTS = (('motor_angle', 'rad'), ('motor_speed', 'rad/s'),
              ('motor_acceleration', 'rad/s^2'), ('second_angle', 'rad'),
              ('second_speed', 'rad/s'), ('second_acceleration', 'rad/s^2'),
              ('cutting_force', 'N'))
    DEFAULTS = {'cutting_force': 0.0}
    _CUT = tuple(zip(*INPUTS))[0].index('cutting_force')
    OUTPUTS = ((('reflected_inertia', 'kg*m^2'), ('load_torque', 'N*m'),
                ('load_torque_slope', 'N*m*s/rad'), ('reference_speed', 'rad/s'),
                ('motor_angle_per_metre', 'rad/m'), ('reaction_torque', 'N*m'),
                ('slide_position', 'm'), ('slide_speed', 'm/s'),
                ('slide_acceleration', 'm/s^2'), ('slide_force', 'N'))
               + tuple(('torque_' + t, 'N*m') for t in LOAD_TERMS)
               + tuple(('force_' + t, 'N') for t in LOAD_TERMS)
               + SECOND_INERTIA_PORTS
               + (('torque_cutting', 'N*m'), ('force_cutting', 'N'))
               + (('torque_weight', 'N*m'), ('force_weight', 'N')))
    FROM_INPUTS = ('reaction_torque', 'slide_position', 'slide_speed', 'slide_acceleration',
                   'slide_force', *('torque_' + t for t in LOAD_TERMS),
                   *('force_' + t for t in LOAD_TERMS), 'torque_cutting', 'force_cutting',
                   'torque_weight', 'force_weight')
    """The reaction torque, its breakdown and the slide's motion: of the motion it is sent."""

    def __init__(self, coupling: Coupling, ballscrew: Ballscrew, bearings: SupportBearings,
                 slide: Slide, dt: float, compliance: ComplianceParams = ComplianceParams()):
        self.coupling, self.ballscrew, self.bearings, self.slide = (
            coupling, ballscrew, bearings, slide)
        self.compliance = Compliance(compliance, coupling, ballscrew)
        self.lookahead = 2.0 * dt  # from the motion sample to the end of the step it loads
        cp, bs = coupling, ballscrew
        self.metres_per_rad = cp.speed_b(bs.metres_per_rad)

        def at_motor(screw_torque):
            return cp.torque_at_a(screw_torque)
        # The inertial terms are linear in the motor acceleration: their torque per
        # rad/s^2, each from its component's own equation.
        unit_a2 = cp.speed_b(1.0)
        self._inertial = (cp.torque_p1(1.0),
                          at_motor(cp.torque_p2(unit_a2)),
                          at_motor(bs.torque_inertia(unit_a2)),
                          at_motor(bs.torque_for_force(slide.force_inertia(
                              unit_a2 * bs.metres_per_rad))))
        self.reflected_inertia = sum(self._inertial)
        self._screw_to_motor = at_motor(1.0)
        self._force_to_motor = at_motor(bs.torque_for_force(1.0))
        # Force at the slide equivalent to one N*m at the motor.
        self.force_per_torque = 1.0 / self._force_to_motor
        # For the per-step path: the components' methods and the chain-rule factors.
        self._friction, self._drag = slide.force_friction, bs.torque_drag
        self._bearing = bearings.torque
        self._screw_per_motor = cp.speed_b(1.0)
        self._screw_slope = self._screw_to_motor * self._screw_per_motor
        self._slide_slope = self._force_to_motor * self.metres_per_rad
        self.weight = slide.force_weight()
        # The test is on the structure, not the weight's value: a batch stacks the weights.
        self.vertical = slide.p.gravity != 'none'
        self._split_at_spring()
        if not self.second_inertia:   # the per-step path without the compliance's test
            self.update = self._update_rigid

    def stepping(self, fixed):
        # Rigid, horizontal, no cut in the run: the paper's load, 24 outputs from 3 inputs.
        if self.second_inertia or self.vertical or fixed.get('cutting_force') != 0.0:
            return super().stepping(fixed)
        return Stepping(functools.partial(self._rigid, 0, None, (0.0, 0.0, 0.0)), self.output,
                        self._rigid, 3, dict.fromkeys(self.output_names()[-len(_NOT_RIGID):], 0.0))

    def _split_at_spring(self) -> None:
        """Which inertial and non-inertial terms act beyond the spring, and ``J1``, ``J2``."""
        beyond = self.compliance.second_side
        inertial = ('driving_pulley', 'driven_pulley', 'ballscrew_inertia', 'slide_inertia')
        self._second_inertial = tuple(t in beyond for t in inertial)
        self._second_terms = tuple(t in beyond for t in NON_INERTIAL)
        self.second_inertia = sum(c for c, far in zip(self._inertial, self._second_inertial)
                                  if far)
        self.first_inertia = self.reflected_inertia - self.second_inertia
        # Stick: the spring below the far side's friction at the Stribeck peak, the slide
        # slower than the Stribeck velocity.  A stuck slide's friction is linearised at its
        # own speed: extrapolated, the stiff Coulomb slope pins it to the extrapolation
        # (docs/compliance.md, "Accuracy with friction").
        self._far_stribeck = self.slide.p.stribeck_velocity / self.metres_per_rad
        self._far_breakaway = abs(self._side_sum(self.non_inertial_terms(
            self._far_stribeck / math.sqrt(2.0)), True)[0]) if self.second_inertia else 0.0

    def levels(self, y):
        return (0,)   # stick or slip: information only

    def beyond_the_paper(self):
        kind = self.compliance.p.kind
        return '' if self.compliance.p.rigid else (
            f'load.compliance.kind = {kind!r} (a spring between the motor and the slide)')

    def diagnose(self, y):
        speed = abs(y[self.output_index('slide_speed')])
        friction = y[self.output_index('force_slideway_friction')]
        stick = speed < self.slide.p.stribeck_velocity
        return [('slideway friction', 0, 'stick (below the Stribeck velocity)' if stick
                 else 'slip', {'slide_speed_m_per_s': speed, 'friction_force_n': friction})]

    def initial_state(self):
        return self.update(0, None, (0.0,) * len(self.INPUTS))

    def output(self, k, x):
        return x

    def non_inertial_torque(self, w: float) -> tuple[float, float, tuple[float, float, float]]:
        """Non-inertial reaction torque at the motor for motor speed ``w``.

        Returns ``(torque, slope, (drag, slideway, bearings))``: the total (N*m), its
        derivative dT/dw (N*m*s/rad) and the three terms it is made of (N*m).
        """
        w2 = w * self._screw_per_motor
        friction, dfriction = self._friction(w * self.metres_per_rad)
        drag, ddrag = self._drag(w2)
        bearing, dbearing = self._bearing(w2)
        to_motor, force_to_motor = self._screw_to_motor, self._force_to_motor
        t3, t5, t6 = drag * to_motor, friction * force_to_motor, bearing * to_motor
        # Screw-side slopes scale by to_motor / ratio, slide-side by the lead as well.
        slope = (ddrag + dbearing) * self._screw_slope + dfriction * self._slide_slope
        return t3 + t5 + t6, slope, (t3, t5, t6)

    def non_inertial_terms(self, w: float) -> tuple[tuple[float, float], ...]:
        """``(torque, dT/dw)`` at the motor of the drag, slideway and bearing terms."""
        w2 = w * self._screw_per_motor
        friction, dfriction = self._friction(w * self.metres_per_rad)
        drag, ddrag = self._drag(w2)
        bearing, dbearing = self._bearing(w2)
        return ((drag * self._screw_to_motor, ddrag * self._screw_slope),
                (friction * self._force_to_motor, dfriction * self._slide_slope),
                (bearing * self._screw_to_motor, dbearing * self._screw_slope))

    def _side_sum(self, terms, far: bool) -> tuple[float, float]:
        """Torque and slope of the ``terms`` on one side of the spring."""
        torque = slope = 0.0
        for (t, d), beyond in zip(terms, self._second_terms):
            if beyond == far:
                torque, slope = torque + t, slope + d
        return torque, slope

    def _update_compliant(self, u):
        theta, w, alpha, theta2, w2, alpha2 = u[:6]
        cp, far_terms = self.compliance, self._second_terms
        near_now, far_now = self.non_inertial_terms(w), self.non_inertial_terms(w2)
        t3, t5, t6 = (f[0] if beyond else n[0]
                      for n, f, beyond in zip(near_now, far_now, far_terms))
        t0, t1, t2, t4 = (c * (alpha2 if beyond else alpha)
                          for c, beyond in zip(self._inertial, self._second_inertial))
        w_ref = w + self.lookahead * alpha
        spring = cp.stiffness * (theta - theta2) + cp.damping * (w - w2)
        stuck = abs(spring) < self._far_breakaway and abs(w2) < self._far_stribeck
        w2_ref = w2 if stuck else w2 + self.lookahead * alpha2
        near, near_slope = self._side_sum(self.non_inertial_terms(w_ref), False)
        far, far_slope = self._side_sum(self.non_inertial_terms(w2_ref), True)
        f, mpr = self.force_per_torque, self.metres_per_rad
        return (self.first_inertia, near, near_slope, w_ref, 1.0 / mpr,
                t0 + t1 + t2 + t4 + t3 + t5 + t6, theta2 * mpr, w2 * mpr, alpha2 * mpr,
                (t4 + t5) * f,
                t0, t1, t2, t3, t4, t5, t6,
                t0 * f, t1 * f, t2 * f, t3 * f, t4 * f, t5 * f, t6 * f,
                cp.stiffness, cp.damping, self.second_inertia, far, far_slope, w2_ref,
                0.0, 0.0, 0.0, 0.0)

    def update(self, k, x, u):
        if self.second_inertia:
            y = self._update_compliant(u)
            return self._with_slide_forces(y, u[self._CUT]) if u[self._CUT] or self.vertical \
                else y
        return self._update_rigid(k, x, u)

    def _update_rigid(self, k, x, u):
        y = self._rigid(k, x, u[:3]) + _NOT_RIGID
        cutting = u[self._CUT]
        # Without a cut or a weight the arithmetic is as before they existed (no + 0.0).
        return self._with_slide_forces(y, cutting) if cutting or self.vertical else y

    def _rigid(self, k, x, u):
        """The rigid load's outputs but the last ``len(_NOT_RIGID)``, from the motor's motion."""
        theta, w, alpha = u
        _, _, (t3, t5, t6) = self.non_inertial_torque(w)
        w_ref = w + self.lookahead * alpha
        non_inertial, slope, _ = self.non_inertial_torque(w_ref)
        c0, c1, c2, c4 = self._inertial
        t0, t1, t2, t4 = c0 * alpha, c1 * alpha, c2 * alpha, c4 * alpha
        f = self.force_per_torque
        mpr = self.metres_per_rad
        return (self.reflected_inertia, non_inertial, slope, w_ref, 1.0 / mpr,
                t0 + t1 + t2 + t4 + t3 + t5 + t6, theta * mpr, w * mpr, alpha * mpr,
                (t4 + t5) * f,
                t0, t1, t2, t3, t4, t5, t6,
                t0 * f, t1 * f, t2 * f, t3 * f, t4 * f, t5 * f, t6 * f)

    def _with_slide_forces(self, y, cutting: float) -> tuple:
        """``y`` with the cutting force ``cutting`` and the slide's weight (N) added.

        Each is a force at the slide, ``T = F lead / (2 pi eta_screw i eta_coupling)`` at
        the motor (eq. 5's slide forces' path), speed-independent: no slope.  Beyond a
        compliant transmission's spring, as the slide is, it loads the second inertia.
        The weight (:meth:`.Slide.force_weight`, 0 on a horizontal axis) is constant.
        """
        beyond = self.second_inertia and 'slideway_friction' in self.compliance.second_side
        y = list(y)
        for force, own, present in ((cutting, 'cutting', cutting),
                                    (self.weight, 'weight', self.vertical)):
            if not present:
                continue
            torque = force * self._force_to_motor
            for name, extra in (('second_torque' if beyond else 'load_torque', torque),
                                ('reaction_torque', torque), ('slide_force', force),
                                ('torque_' + own, torque), ('force_' + own, force)):
                y[self.output_index(name)] += extra
        return tuple(y)


class CuttingForceModule(Module):
    """The cut: plays the cutting force profile (:mod:`.cutting`), no inputs, no state."""

    NAME = 'cutting_force'
    OUTPUTS = (('cutting_force', 'N'),)

    def __init__(self, cutting: CuttingForce, dt: float):
        self.cutting, self.dt = cutting, dt

    def initial_state(self):
        return ()

    def output(self, k, x):
        return (self.cutting.force(k * self.dt),)

    def update(self, k, x, u):
        return ()



class InterpolatorModule(Module):
    """The part program's interpolator (:mod:`.interpolator`): one axis's demand.

    No inputs, no state.  Its output of step k is the demand of step k + 1 (position,
    velocity, acceleration of the program's axis ``program.axis``), a position-loop cycle
    ahead as a CNC's interpolator computes it: the controller takes it in its update of
    step k for step k + 1 (:class:`ControllerModule`).  The demand is sampled at
    t = k dt from the plan of the whole program, made once (look-ahead over every
    segment) within the limits of every axis of the machine (``program.machine_axes``):
    each axis's interpolator plans the same path.  From the program's end on, the axis
    holds its last point.
    """

    NAME = 'interpolator'
    OUTPUTS = tuple((name.removeprefix('demand_'), unit) for name, unit in DEMAND_PORTS)
    CHUNK = 1024

    def __init__(self, program: ProgramParams, x_limits: AxisLimits, y_limits: AxisLimits,
                 z_limits: AxisLimits, dt: float):
        limits = dict(zip(AXES, (x_limits, y_limits, z_limits)))
        self.plan = Interpolator(program_segments(program.file) if program.file else [],
                                 {a: limits[a] for a in program.machine_axes}, dt,
                                 program.rapid)
        self.column = AXES.index(program.axis)
        self._chunk, self._table = -1, None

    @property
    def duration(self) -> float:
        """The program's duration (s)."""
        return self.plan.duration

    def initial_state(self):
        return ()

    def output(self, k, x):
        chunk, i = divmod(k + 1, self.CHUNK)
        if chunk != self._chunk:
            demand = self.plan.sample(np.arange(chunk * self.CHUNK, (chunk + 1) * self.CHUNK))
            self._table = np.column_stack([demand.position[:, self.column],
                                           demand.velocity[:, self.column],
                                           demand.acceleration[:, self.column]]).tolist()
            self._chunk = chunk
        return tuple(self._table[i])

    def update(self, k, x, u):
        return ()
