# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Linear model of the axis with python-control, built from the paper's transfer functions.

Built independently of the model's state-space assembly (``DriveModule.linear_system``):
each block is the paper's transfer function, wired with :func:`control.interconnect`.

* eq. 1, controller: ``u_c[k] = G2 G3 A z^-1 (N_dem[k] - n_enc[k])``, a discrete gain with
  the one-sample computation delay; the D/A holds ``u_c`` over the sample (zero-order hold);
* eq. 2, preamplifier: ``K (1 + s T1) / (s^2 + s T2 + T3)`` on ``u_c - K_tach w``;
* eq. 3, current loop: ``V = Kbr Kia (u_p - K_cs i)``;
* eq. 4, motor: ``i = (V - Ke w) / (s La + R)``, ``T_m = Kt i``, and the mechanics
  ``w = (T_m - T_load) / (s (J_m + J_L) + b)`` with ``theta = w / s``.

``J_L`` is the load inertia reflected through the coupling and ballscrew with the paper's
constant-efficiency form (``1 / eta`` on every reflected term, eq. 6-9) and ``b`` is the
motor's viscous loss plus the ballscrew's linear viscous drag reflected to the motor,
``c = c_BS / (i^2 eta_c)``.  Friction (Coulomb, Stribeck, bearings, preload drag),
encoder quantisation and the current, voltage and D/A limits are left out: the model is
exact only for a machine configured without them.

A compliant transmission (``load.compliance``, when the system has it) is this model's
own too: the two inertias, the spring and its damping from the parameters alone
(:func:`_two_inertias`), not from ``model/compliance.py`` or the modules, so that it stays
an independent truth for them (docs/compliance.md, "What else knows about it").

Accuracy of the drive/load split for a linear load torque
---------------------------------------------------------
With ``T = c w`` the load publishes ``T(w_k-1) = c w_k-1`` and the slope ``c``; the drive
applies over ``[t_k, t_k+1]`` the constant ``c w_k-1 + c (w_k+1 - w_k-1) = c w_k+1``
(linearly implicit), where the continuous plant has ``c w(t)``.  Everything else is the
exact zero-order hold, so the one-step defect is the response to the torque error
``dT(t) = c (w_k+1 - w(t)) = c alpha (t_k+1 - t) + O(h^2)``:
``dz = int_0^h e^(A (h - s)) b_T dT ds = b_T c alpha h^2 / 2 + O(h^3)``,
``b_T = -e_w / J``.  That is the local error of an extra inertial torque
``(c h / 2) dw/dt``: to first order in ``h`` the split integrates the plant with the
inertia ``J + c h / 2``, so the global error of the slide speed is

    ``dv(t) = (c h / 2) dv/dJ (t) + O(h^2)``,

with ``dv/dJ`` the sensitivity of the sampled closed loop to its inertia (this module,
by central differences).  It is first order in ``h`` and vanishes for ``c = 0``, where
the split is exact up to rounding.
"""

from __future__ import annotations

import dataclasses
import math

import control as ct
import numpy as np


@dataclasses.dataclass(frozen=True)
class LinearAxis:
    """Coefficients of the linear axis, SI, taken from the parameters alone."""

    dt: float                 # s, controller sample = exchange period
    controller_gain: float    # V/count, G2 G3 A (eq. 1)
    counts_per_rad: float     # count/rad, N / 2 pi
    metres_per_rad: float     # m/rad, slide travel per motor radian, lead / (2 pi i)
    preamp_gain: float        # K (eq. 2)
    t1: float
    t2: float
    t3: float
    tacho_gain: float         # V*s/rad
    amp_gain: float           # V/V, Kbr Kia (eq. 3)
    current_sense_gain: float  # V/A, K_cs
    inductance: float         # H (eq. 4)
    resistance: float         # ohm
    back_emf_constant: float  # V*s/rad
    torque_constant: float    # N*m/A
    inertia: float            # kg*m^2, J_m + J_L (J_m + J1 with a compliant transmission)
    damping: float            # N*m*s/rad, b_m + reflected linear load drag on the motor side
    second_inertia: float = 0.0    # kg*m^2, J2 beyond a compliant transmission's spring
    stiffness: float = 0.0         # N*m/rad, the spring at the motor shaft (0: rigid)
    spring_damping: float = 0.0    # N*m*s/rad, its damping at the motor shaft
    second_damping: float = 0.0    # N*m*s/rad, linear drag on J2

    @property
    def compliant(self) -> bool:
        return self.stiffness > 0.0

    @classmethod
    def from_machine(cls, machine) -> 'LinearAxis':
        """Coefficients of ``machine`` (a :class:`~axis_drive_ros.model.machine.Machine`)."""
        pc, pre = machine['controller.position_controller'], machine['drive.preamplifier']
        amp, mot = machine['drive.amplifier'], machine['drive.motor']
        cp, bs, sl = machine['load.coupling'], machine['load.ballscrew'], machine['load.slide']
        screw_m_per_rad = bs.lead / (2.0 * math.pi)
        reflect2 = 1.0 / (cp.ratio ** 2 * cp.efficiency)      # screw side -> motor, eq. 6-7
        j_load = (cp.driving_inertia + (cp.driven_inertia + bs.inertia) * reflect2
                  + sl.mass * screw_m_per_rad ** 2 * reflect2 / bs.efficiency)   # eq. 9
        drag = bs.viscous_drag * reflect2
        fields = dict(inertia=mot.rotor_inertia + j_load, damping=mot.viscous_friction + drag)
        compliance = machine.get('load.compliance')   # this model's own, from parameters
        if compliance is not None and compliance.kind != 'rigid':
            fields = _two_inertias(compliance, mot, cp, bs, sl, drag)
        return cls(
            dt=machine.run.exchange_period,
            controller_gain=pc.dac_gain * pc.dac_scaling * pc.pot_setting,
            counts_per_rad=machine['drive.encoder'].counts_per_rev / (2.0 * math.pi),
            metres_per_rad=screw_m_per_rad / cp.ratio,
            preamp_gain=pre.gain, t1=pre.t1, t2=pre.t2, t3=pre.t3,
            tacho_gain=machine['drive.tachometer'].gain,
            amp_gain=amp.bridge_voltage * amp.current_loop_scaling,
            current_sense_gain=amp.current_sense_gain,
            inductance=mot.inductance, resistance=mot.resistance,
            back_emf_constant=mot.back_emf_constant, torque_constant=mot.torque_constant,
            **fields)

    def replace(self, **changes) -> 'LinearAxis':
        """A copy with some coefficients changed."""
        return dataclasses.replace(self, **changes)


def _two_inertias(compliance, mot, cp, bs, sl, drag) -> dict:
    """Motor-side and far-side inertia, the spring and the drags at the motor shaft.

    Axial: the slide ``M`` alone beyond the spring, ``k g^2 / eta`` with
    ``g = lead / (2 pi i)``, ``eta = eta_c eta_BS``.  Torsional: driven pulley, screw
    and slide beyond it, ``g = 1 / i``, ``eta = eta_c`` (docs/compliance.md).
    """
    reflect2 = 1.0 / (cp.ratio ** 2 * cp.efficiency)
    screw_m_per_rad = bs.lead / (2.0 * math.pi)
    slide = sl.mass * screw_m_per_rad ** 2 * reflect2 / bs.efficiency
    screw_side = (cp.driven_inertia + bs.inertia) * reflect2
    if compliance.kind == 'axial':
        scale = (screw_m_per_rad / cp.ratio) ** 2 / (cp.efficiency * bs.efficiency)
        return dict(inertia=mot.rotor_inertia + cp.driving_inertia + screw_side,
                    damping=mot.viscous_friction + drag, second_inertia=slide,
                    stiffness=compliance.axial_stiffness * scale,
                    spring_damping=compliance.axial_damping * scale)
    return dict(inertia=mot.rotor_inertia + cp.driving_inertia,
                damping=mot.viscous_friction, second_inertia=screw_side + slide,
                stiffness=compliance.torsional_stiffness * reflect2,
                spring_damping=compliance.torsional_damping * reflect2, second_damping=drag)


def linear_overrides(machine) -> list[str]:
    """Overrides that make ``machine`` linear, keeping its linear dynamics unchanged.

    Slideway friction, bearings and preload drag off, encoder unquantised, current,
    voltage and D/A limits out of reach.  The bridge voltage is also the gain ``Kbr`` of
    eq. 3, so ``Kia`` is rescaled to keep ``Kbr Kia``.  The ballscrew's viscous drag, a
    linear term, is set to zero as well; :class:`LinearAxis` models it when present.
    """
    amp = machine['drive.amplifier']
    bridge = 1000.0
    kia = amp.bridge_voltage * amp.current_loop_scaling / bridge
    return ['load.slide.variable_friction=false', 'load.bearings.enabled=false',
            'load.ballscrew.preload_drag=0.0', 'load.ballscrew.viscous_drag=0.0',
            'drive.encoder.quantised=false', 'drive.amplifier.current_limit=1000.0',
            f'drive.amplifier.bridge_voltage={bridge!r}',
            f'drive.amplifier.current_loop_scaling={kia!r}',
            'controller.position_controller.dac_limit=100.0']


def _axis(axis) -> LinearAxis:
    return axis if isinstance(axis, LinearAxis) else LinearAxis.from_machine(axis)


def plant(axis) -> ct.StateSpace:
    """Continuous plant, inputs ``u_c`` (V), ``T_load`` (N*m); outputs ``w``, ``theta``.

    Parameters
    ----------
    axis : LinearAxis or Machine
        The axis.

    Returns
    -------
    control.StateSpace
        Five states: preamplifier (2), armature current, speed, angle.
    """
    a = _axis(axis)
    blocks = [
        ct.summing_junction(inputs=['u_c', '-u_t'], output='e_v', name='velocity_error'),
        ct.tf([a.preamp_gain * a.t1, a.preamp_gain], [1.0, a.t2, a.t3],
              inputs='e_v', outputs='u_p', name='preamplifier'),                    # eq. 2
        ct.summing_junction(inputs=['u_p', '-u_cs'], output='e_i', name='current_error'),
        ct.tf(a.amp_gain, 1.0, inputs='e_i', outputs='V', name='amplifier'),         # eq. 3
        ct.tf(a.current_sense_gain, 1.0, inputs='i', outputs='u_cs', name='current_sense'),
        ct.summing_junction(inputs=['V', '-u_emf'], output='e_a', name='armature_voltage'),
        ct.tf(1.0, [a.inductance, a.resistance], inputs='e_a', outputs='i',
              name='armature'),                                                      # eq. 4
        ct.tf(a.back_emf_constant, 1.0, inputs='w', outputs='u_emf', name='back_emf'),
        ct.tf(a.torque_constant, 1.0, inputs='i', outputs='T_m', name='torque_constant'),
        ct.summing_junction(inputs=['T_m', '-T_load'] + (['-T_s'] if a.compliant else []),
                            output='T_net', name='shaft_torque'),
        ct.tf(1.0, [a.inertia, a.damping], inputs='T_net', outputs='w', name='mechanics'),
        ct.tf(1.0, [1.0, 0.0], inputs='w', outputs='theta', name='angle'),
        ct.tf(a.tacho_gain, 1.0, inputs='w', outputs='u_t', name='tachometer'),
    ]
    if not a.compliant:
        return ct.interconnect(blocks, inputs=['u_c', 'T_load'], outputs=['w', 'theta'],
                               name='plant')
    blocks += [   # the spring and the second inertia (docs/compliance.md)
        ct.summing_junction(inputs=['w', '-w2'], output='w_twist', name='twist_rate'),
        ct.tf([a.spring_damping, a.stiffness], [1.0, 0.0], inputs='w_twist', outputs='T_s',
              name='spring'),                                  # T_s = k twist + c twist'
        ct.tf(1.0, [a.second_inertia, a.second_damping], inputs='T_s', outputs='w2',
              name='second_inertia'),
    ]
    return ct.interconnect(blocks, inputs=['u_c', 'T_load'], outputs=['w', 'theta', 'w2'],
                           name='plant')


def discrete_plant(axis) -> ct.StateSpace:
    """Zero-order-hold discretisation of :func:`plant` at the controller sample ``dt``."""
    a = _axis(axis)
    return ct.sample_system(plant(a), a.dt, method='zoh', name='plant_zoh')


def closed_loop(axis) -> ct.StateSpace:
    """Sampled position loop: inputs ``x_dem`` (m), ``T_load``; outputs ``v``, ``w``, ...

    Eq. 1 as ``G2 G3 A z^-1`` on the count error closes the ZOH plant; outputs are the
    slide speed ``v`` (m/s), motor speed ``w``, angle ``theta`` and command ``u_c`` at the
    sample instants.
    """
    a = _axis(axis)
    counts_per_metre = a.counts_per_rad / a.metres_per_rad
    blocks = [
        discrete_plant(a),
        ct.tf(counts_per_metre, 1.0, a.dt, inputs='x_dem', outputs='n_dem', name='demand'),
        ct.tf(a.counts_per_rad, 1.0, a.dt, inputs='theta', outputs='n_enc', name='encoder'),
        ct.summing_junction(inputs=['n_dem', '-n_enc'], output='e_c', dt=a.dt,
                            name='count_error'),
        ct.tf([a.controller_gain], [1.0, 0.0], a.dt, inputs='e_c', outputs='u_c',
              name='controller'),                                                   # eq. 1
        ct.tf(a.metres_per_rad, 1.0, a.dt, inputs='w2' if a.compliant else 'w', outputs='v',
              name='slide'),
    ]
    return ct.interconnect(blocks, inputs=['x_dem', 'T_load'],
                           outputs=['v', 'w', 'theta', 'u_c'], name='position_loop')


def demand_positions(machine, steps: int | None = None) -> np.ndarray:
    """Demanded slide position ``x*(t_k)`` (m) at ``k = 0..steps`` for ``machine``."""
    from ..model.demand import DemandGenerator
    steps = machine.run.steps if steps is None else steps
    t = np.arange(steps + 1) * machine.run.exchange_period
    return DemandGenerator(machine['controller.demand']).sample(t)[0]


def slide_speed_response(axis, demand_position) -> tuple[np.ndarray, np.ndarray]:
    """Slide speed of the sampled closed loop at ``t_k`` for the demand ``x*(t_k)``.

    Parameters
    ----------
    axis : LinearAxis or Machine
        The axis.
    demand_position : array_like
        Demanded slide position at ``t_k = k dt``, ``k = 0..n`` (m).

    Returns
    -------
    (t, v) : tuple of numpy.ndarray
        Sample instants (s) and slide speed (m/s), by :func:`control.forced_response`.
    """
    a = _axis(axis)
    loop = closed_loop(a)
    u = np.asarray(demand_position, dtype=float)
    t = np.arange(len(u)) * a.dt
    resp = ct.forced_response(loop[loop.output_index['v'], loop.input_index['x_dem']],
                              timepts=t, inputs=u)
    return resp.time, np.asarray(resp.outputs, dtype=float)


def frequency_response(axis, freqs_hz) -> tuple[np.ndarray, np.ndarray]:
    """Closed-loop gain and phase of slide speed against demand velocity.

    For ``v*(t) = V sin(w t)`` the demand position is ``x* = -V cos(w t) / w`` (plus a
    constant), so the sampled slide speed is ``V |G| sin(w t_k + arg G)`` with
    ``G = H(e^(j w dt)) / (j w)``, ``H`` the loop from ``x_dem`` to ``v``.

    Parameters
    ----------
    axis : LinearAxis or Machine
        The axis.
    freqs_hz : array_like
        Frequencies (Hz), below the Nyquist frequency ``1 / (2 dt)``.

    Returns
    -------
    (gain, phase_deg) : tuple of numpy.ndarray
        ``|G|`` and ``arg G`` in degrees (unwrapped over the given frequencies).
    """
    a = _axis(axis)
    loop = closed_loop(a)
    w = 2.0 * np.pi * np.atleast_1d(np.asarray(freqs_hz, dtype=float))
    h = ct.frequency_response(loop[loop.output_index['v'], loop.input_index['x_dem']],
                              w).complex
    g = np.asarray(h).reshape(w.shape) / (1j * w)
    return np.abs(g), np.degrees(np.unwrap(np.angle(g)))
