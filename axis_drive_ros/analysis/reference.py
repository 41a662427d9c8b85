# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Monolithic reference: the whole axis as one continuous ODE with the sampled CNC controller.

This is the "physical truth" the modular split is checked against (MODEL.md, "The coupling
problem").  It is a *hybrid* system:

* the plant -- preamplifier (eq. 2), current loop and bridge (eq. 3), DC motor (eq. 4),
  tachometer, and the rigidly coupled load (eq. 5-10) -- is one continuous ODE in
  ``x = [p1, p2, i, w, theta]`` with the load's non-inertial torque ``T(w(t))`` evaluated
  continuously and its inertia ``J_L`` added to the rotor's, so there is no drive/load
  split and no exchange delay inside the plant;
* the CNC position loop (eq. 1) is digital in the real machine, so it stays sampled
  here too: over ``[t_k, t_k+1]`` the D/A holds
  ``u_c = clip(G2 G3 A (N_dem(t_k-1) - n_enc(theta(t_k-1))), +-dac_limit)`` (zero for
  ``k = 0``).  The one-sample computation delay and the zero-order hold belong to the
  controller, not to the modular split, so a reference without them would measure the
  wrong thing.

Each sample interval is integrated with :func:`scipy.integrate.solve_ivp` (stiff method,
Radau by default, analytic Jacobian, tight tolerances).  The equations are the
components' own methods (:meth:`Preamplifier.derivatives`, :meth:`Amplifier.voltage`,
:meth:`DCMotor.derivatives`, :meth:`LoadModule.non_inertial_torque`), so the reference and
the modules integrate the same physics.  Four energy integrals ride along as extra states:
``int V i dt``, ``int R i^2 dt``, ``int b_m w^2 dt`` and ``int T w dt``.

With a compliant transmission (a load with a second inertia) the spring and that inertia
are two more states of the one ODE (:class:`_CompliantPlant`): the reference keeps its
own model of the split the drive and the load make at the spring, integrated
continuously; without one it is the rigid plant.  It takes the load's inputs and the
drive's outputs by name (the system table's wiring), never by position.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from ..model.scheduler import Trace
from ..model.system import WIRING

ENERGY_STATES = ('electrical_input', 'resistive_loss', 'motor_viscous_loss', 'load_work')
"""The integrals carried as states 5..8 (J)."""


class _Plant:
    """Right-hand side and Jacobian of the monolithic ODE (5 physical + 4 energy states)."""

    def __init__(self, drive, load):
        self.preamp, self.amp, self.motor, self.tacho = (
            drive.preamp, drive.amp, drive.motor, drive.tacho)
        self.load = load
        self.j_load = load.reflected_inertia
        a_p, b_p, c_p, _ = self.preamp.state_space()
        self.a_p, self.b_p, self.c_p = a_p, b_p[:, 0], c_p[0]
        self.a_m, self.b_m = self.motor.state_space(self.j_load)

    def voltage(self, x) -> float:
        return self.amp.voltage(self.preamp.output(x[0:2]), x[2])

    def rhs(self, t, x, command):
        m = self.motor.p
        i, w = x[2], x[3]
        error = command - self.tacho.voltage(w)
        dp = self.preamp.derivatives(x[0:2], error)           # eq. 2
        v = self.voltage(x)                                   # eq. 3
        torque = self.load.non_inertial_torque(w)[0]          # eq. 5-10, non-inertial
        dm = self.motor.derivatives(x[2:5], v, torque, self.j_load)   # eq. 4
        return np.array([dp[0], dp[1], dm[0], dm[1], dm[2], v * i,
                         m.resistance * i * i, m.viscous_friction * w * w, torque * w])

    def jac(self, t, x, command):
        m, amp = self.motor.p, self.amp
        i, w = x[2], x[3]
        jac = np.zeros((9, 9))
        jac[0:2, 0:2] = self.a_p
        jac[0:2, 3] = -self.b_p * self.tacho.p.gain
        # dV/dx in the amplifier's present saturation mode (eq. 3).
        demand = self.preamp.output(x[0:2])
        clamped = amp.clamped_demand(demand)
        dv = np.zeros(9)
        v_free = amp.gain * (clamped - amp.p.current_sense_gain * i)
        if abs(v_free) <= amp.p.bridge_voltage:
            dv[2] = -amp.gain * amp.p.current_sense_gain
            if clamped == demand:
                dv[0:2] = amp.gain * self.c_p
        v = self.voltage(x)
        torque, slope = self.motor_side_torque(w)
        jac[2:5, 2:5] = self.a_m
        jac[2:5, :] += np.outer(self.b_m[:, 0], dv)
        jac[2:5, 3] += self.b_m[:, 1] * slope
        jac[5] = i * dv
        jac[5, 2] += v
        jac[6, 2] = 2.0 * m.resistance * i
        jac[7, 3] = 2.0 * m.viscous_friction * w
        jac[8, 3] = torque + slope * w
        return jac

    def motor_side_torque(self, w: float) -> tuple[float, float]:
        """Non-inertial torque on the motor's inertia and its slope at speed ``w``."""
        return self.load.non_inertial_torque(w)[:2]

    def acceleration(self, x) -> float:
        """True shaft acceleration dw/dt at the state ``x`` (rad/s^2)."""
        torque = self.load.non_inertial_torque(x[3])[0]
        return float(self.motor.derivatives(x[2:5], self.voltage(x), torque, self.j_load)[1])


class _CompliantPlant(_Plant):
    """:class:`_Plant` with the spring and the second inertia as states 9 and 10.

    ``x[9] = w2`` and ``x[10] = phi = theta - theta2`` (:mod:`..model.compliance`): the
    motor side carries ``J1`` and its own terms plus the spring torque
    ``T_s = k phi + c (w - w2)``, the second inertia ``J2 w2' = T_s - T2(w2)``;
    ``int T w dt`` is the work of ``T1 + T_s`` on the motor shaft.
    """

    def __init__(self, drive, load):
        self.j1, self.j2 = load.first_inertia, load.second_inertia
        self.k, self.c = load.compliance.stiffness, load.compliance.damping
        super().__init__(drive, load)
        self.j_load = self.j1
        self.a_m, self.b_m = self.motor.state_space(self.j1)

    def motor_side_torque(self, w: float) -> tuple[float, float]:
        return self.load._side_sum(self.load.non_inertial_terms(w), False)

    def torques(self, x):
        """``(T1, dT1/dw, T_s, T2, dT2/dw2)`` at the state ``x`` (N*m, N*m*s/rad)."""
        load = self.load
        t1, d1 = self.motor_side_torque(x[3])
        t2, d2 = load._side_sum(load.non_inertial_terms(x[9]), True)
        return t1, d1, self.k * x[10] + self.c * (x[3] - x[9]), t2, d2

    def rhs(self, t, x, command):
        m = self.motor.p
        i, w, w2 = x[2], x[3], x[9]
        dp = self.preamp.derivatives(x[0:2], command - self.tacho.voltage(w))   # eq. 2
        v = self.voltage(x)                                                      # eq. 3
        t1, _, spring, t2, _ = self.torques(x)
        dm = self.motor.derivatives(x[2:5], v, t1 + spring, self.j1)             # eq. 4
        return np.array([dp[0], dp[1], dm[0], dm[1], dm[2], v * i, m.resistance * i * i,
                         m.viscous_friction * w * w, (t1 + spring) * w,
                         (spring - t2) / self.j2, w - w2])

    def jac(self, t, x, command):
        jac = np.zeros((11, 11))
        jac[:9, :9] = super().jac(t, x, command)   # with the motor side's T1 and slope
        t1, d1, spring, t2, d2 = self.torques(x)
        w = x[3]
        spring_row = np.zeros(11)
        spring_row[[3, 9, 10]] = self.c, -self.c, self.k    # dT_s/dx
        jac[2:5, :] += np.outer(self.b_m[:, 1], spring_row)
        jac[8] += w * spring_row
        jac[8, 3] = t1 + spring + (d1 + self.c) * w
        jac[9] = spring_row / self.j2
        jac[9, 9] -= d2 / self.j2
        jac[10, 3], jac[10, 9] = 1.0, -1.0
        return jac

    def second_acceleration(self, x) -> float:
        """True acceleration dw2/dt of the second inertia at the state ``x`` (rad/s^2)."""
        _, _, spring, t2, _ = self.torques(x)
        return float((spring - t2) / self.j2)

    def acceleration(self, x) -> float:
        t1, _, spring, _, _ = self.torques(x)
        return float(self.motor.derivatives(x[2:5], self.voltage(x), t1 + spring,
                                            self.j1)[1])


def default_atol(machine, rtol: float) -> np.ndarray:
    """Absolute tolerances scaled to each state's typical size, ``rtol * scale``.

    The scales come from the demand: motor speed ``w_s`` at peak slide speed, the current
    that accelerates the whole inertia to ``w_s`` in 50 ms, the preamplifier states that
    produce that current demand, and the kinetic energy at ``w_s``.

    Parameters
    ----------
    machine : Machine
        The axis.
    rtol : float
        Relative tolerance.

    Returns
    -------
    numpy.ndarray
        Nine absolute tolerances, one per state (eleven with a compliant transmission).
    """
    _, drive, load = machine.build_modules()
    pre, mot = drive.preamp.p, drive.motor.p
    j = mot.rotor_inertia + load.reflected_inertia
    w_s = machine['controller.demand'].peak_velocity / load.metres_per_rad
    i_s = j * w_s / 0.05 / mot.torque_constant + mot.viscous_friction * w_s
    u_s = drive.amp.p.current_sense_gain * i_s
    p1 = u_s / pre.gain
    p2 = u_s / (pre.gain * max(pre.t1, machine.run.exchange_period))
    e_s = 0.5 * j * w_s ** 2
    scales = [p1, p2, i_s, w_s, w_s, e_s, e_s, e_s, e_s]
    if compliant(load):   # w2, and the twist of the torque that accelerates J2
        scales += [w_s, load.second_inertia * w_s / 0.05 / load.compliance.stiffness]
    return rtol * np.array(scales)


def simulate_reference(machine, steps: int | None = None, rtol: float = 1e-10,
                       atol=None, method: str = 'Radau') -> Trace:
    """Integrate the monolithic hybrid reference; outputs named as the pure scheduler's.

    Parameters
    ----------
    machine : Machine
        The axis to simulate.
    steps : int, optional
        Number of controller samples (default: the run's duration).
    rtol : float
        Relative tolerance of the stiff solver.
    atol : float or array_like, optional
        Absolute tolerance (scalar or nine values); default :func:`default_atol`.
    method : str
        A stiff :func:`scipy.integrate.solve_ivp` method, ``'Radau'`` or ``'BDF'``.

    Returns
    -------
    Trace
        ``controller.*``, ``drive.*`` and ``load.*`` at ``t = k dt``, ``k = 0..steps``,
        with the names of the modules' outputs, plus ``energy.*``: the integrals
        :data:`ENERGY_STATES` and ``magnetic`` (``La i^2 / 2``) and ``kinetic``
        (``(J_m + J_L) w^2 / 2``).  As the scheduler's, the ``load.*`` values at
        index ``k`` are the load at ``t_k``, computed with
        :meth:`LoadModule.update` from the reference state and its true acceleration;
        ``drive.load_torque_applied`` is ``T(w(t_k))``.  ``controller.*`` follows the
        controller's own timing: ``command[k]`` is the value held over ``[t_k, t_k+1]``.
    """
    controller, drive, load = machine.build_modules()
    plant = (_CompliantPlant if compliant(load) else _Plant)(drive, load)
    dt = machine.run.exchange_period
    steps = machine.run.steps if steps is None else steps
    atol = default_atol(machine, rtol) if atol is None else atol
    counts_per_metre = drive.encoder.counts_per_rad / load.metres_per_rad
    x = np.zeros(11 if compliant(load) else 9)
    states = np.empty((steps + 1, len(x)))
    commands = np.empty(steps + 1)
    errors = np.empty(steps + 1)
    command, error, first_step = 0.0, 0.0, None
    for k in range(steps + 1):
        states[k] = x
        commands[k], errors[k] = command, error
        if k == steps:
            break
        # Eq. 1: this sample's command is held from t_k+1 (one-sample computation delay).
        counts = controller.demand_at(k)[0] * counts_per_metre - drive.encoder.count(x[4])
        next_command = controller.controller.command(counts)
        sol = solve_ivp(plant.rhs, (k * dt, (k + 1) * dt), x, method=method, rtol=rtol,
                        atol=atol, jac=plant.jac, args=(command,), first_step=first_step)
        if not sol.success:
            raise RuntimeError(f'reference solver failed at step {k}: {sol.message}')
        x = sol.y[:, -1]
        first_step = min(dt, float(sol.t[-1] - sol.t[-2])) if len(sol.t) > 1 else None
        command, error = next_command, counts / counts_per_metre
    return _trace(machine, controller, drive, load, plant, states, commands, errors, dt)


def compliant(load) -> bool:
    """Whether the load has a compliant transmission (a second inertia beyond a spring)."""
    return bool(getattr(load, 'second_inertia', 0.0))


def in_declared_order(module, rows: list[dict[str, float]]) -> dict[str, np.ndarray]:
    """``rows`` (one ``{output name: value}`` per step) as columns in ``module``'s order.

    Every row must name every declared output of the module.  It may name more: the
    reference keeps its own model of what the modules may leave out (the motion beyond a
    compliant transmission, the motor's own on a rigid axis).
    """
    names = module.output_names()
    for row in rows[:1]:
        if not set(names) <= set(row):
            raise AssertionError(f'{module.NAME}: the reference does not compute its declared '
                                 f'outputs {sorted(set(names) - set(row))}')
    return {name: np.array([row[name] for row in rows], dtype=float) for name in names}


def load_inputs(load, drive_row: dict[str, float]) -> tuple[float, ...]:
    """The load's inputs from the drive's outputs, by name, as the system table wires them.

    An input no drive output feeds (the cutting force) takes its default.
    """
    fed = {dst.split('.')[1]: drive_row[src.split('.')[1]] for src, dst in WIRING
           if src.startswith('drive.') and dst.startswith('load.')}
    return tuple(fed[n] if n in fed else load.DEFAULTS[n] for n in load.input_names())


def _trace(machine, controller, drive, load, plant, states, commands, errors, dt) -> Trace:
    mot, amp = drive.motor.p, drive.amp
    pre = drive.preamp.p
    gain, limit = controller.controller.gain, controller.controller.p.following_error_limit
    controller_rows, drive_rows, load_rows = [], [], []
    for k, x in enumerate(states):
        p1, p2, i, w, theta = x[:5]
        u_p = drive.preamp.output(x[0:2])
        alpha = plant.acceleration(x)
        applied = plant.motor_side_torque(w)[0]
        w2, theta2, alpha2 = w, theta, alpha
        if len(x) > 9:
            applied += plant.torques(x)[2]
            w2, theta2, alpha2 = x[9], theta - x[10], plant.second_acceleration(x)
        position, velocity, acceleration = controller.demand_at(k)
        controller_rows.append({
            'command': commands[k], 'demand_position': position,
            'demand_velocity': velocity, 'demand_acceleration': acceleration,
            'following_error': errors[k], 'command_gain': gain,
            'following_error_limit': limit})
        drive_rows.append({
            'angle': theta, 'speed': w, 'acceleration': alpha,
            'encoder_count': drive.encoder.count(theta),
            'encoder_counts_per_rad': drive.encoder.counts_per_rad,
            'tacho_voltage': drive.tacho.voltage(w), 'current': i,
            'voltage': amp.voltage(u_p, i), 'motor_torque': drive.motor.torque(x[2:5]),
            'current_demand': amp.clamped_demand(u_p), 'load_torque_applied': applied,
            'preamp_gain': pre.gain, 'preamp_t1': pre.t1, 'preamp_t2': pre.t2,
            'preamp_t3': pre.t3, 'second_angle': theta2, 'second_speed': w2,
            'second_acceleration': alpha2})
        load_rows.append(load.update(k, None, load_inputs(load, drive_rows[-1])))  # no cut
    energy = dict(zip(ENERGY_STATES, states[:, 5:9].T))
    energy['magnetic'] = 0.5 * mot.inductance * states[:, 2] ** 2
    if states.shape[1] > 9:
        energy['kinetic'] = 0.5 * ((mot.rotor_inertia + load.first_inertia) * states[:, 3] ** 2
                                   + load.second_inertia * states[:, 9] ** 2)
        energy['spring'] = 0.5 * load.compliance.stiffness * states[:, 10] ** 2
    else:
        j = mot.rotor_inertia + load.reflected_inertia
        energy['kinetic'] = 0.5 * j * states[:, 3] ** 2
    outputs = {
        'controller': in_declared_order(controller, controller_rows),
        'drive': in_declared_order(drive, drive_rows),
        'load': dict(zip(load.output_names(), np.array(load_rows, dtype=float).T)),
        'energy': energy,
    }
    return Trace(dt, outputs)
