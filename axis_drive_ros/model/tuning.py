# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Loop tuning on the linear model: how the default gains in config/axis.yaml are found.

1. Velocity loop (preamplifier, eq. 2) by the symmetric optimum (Leonhard, *Control of
   Electric Drives*, the paper's ref. 2): with ``T3 = 0`` the preamplifier is
   ``K (1 + s T1) / (s (s + T2))``; put its zero at ``wc / a`` (``T1 = a / wc``) and its
   filter pole at ``a wc`` (``T2 = a wc``), which centres the phase maximum on the
   crossover ``wc``, then choose ``K`` so that ``|L(j wc)| = 1`` on the full linear
   drive (current loop, back-EMF, viscous loss, reflected load inertia).  Phase margin
   is ``atan((a^2 - 1) / (2 a))``: 53 deg for a = 3.
2. Position loop (eq. 1): the smallest gain ``Kv`` whose linear slide-speed response to
   the configured trapezoid rises 10-90 % within ``target_rise_time`` (bisection on the
   sampled model with its one-step computation delay).  The smallest gain that meets the
   paper's requirement excites resonances least; the design is accepted only if the
   dominant closed-loop pole is real (critically damped or over-damped, no overshoot).
   ``Kv = G2 G3 A N / (2 pi K_tach)`` then gives the potentiometer setting ``A``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .linalg import zoh


def _gain_per_pot_setting(machine) -> float:
    """``G2 G3 N / (2 pi K_tach)`` (1/s per unit of A): Kv = this times A (eq. 1)."""
    pc = machine['controller.position_controller']
    return (pc.dac_gain * pc.dac_scaling * machine['drive.encoder'].counts_per_rev
            / (2.0 * math.pi * machine['drive.tachometer'].gain))


def position_gain(machine) -> float:
    """Kv (1/s) of an axis's position loop from its parameters (eq. 1 with the tacho loop).

    ``Kv = G2 G3 A N / (2 pi K_tach)`` (N encoder counts per revolution): the slide speed
    per metre of following error in steady state.  :func:`pot_setting_for` inverts it.
    """
    return machine['controller.position_controller'].pot_setting * _gain_per_pot_setting(
        machine)


def pot_setting_for(machine, kv: float) -> float:
    """The potentiometer setting A giving ``machine`` the position gain ``kv`` (1/s)."""
    return kv / _gain_per_pot_setting(machine)

@dataclass(frozen=True)
class TuningTargets:
    velocity_crossover_hz: float = 50.0   # MODEL.md: velocity loop 30-100 Hz
    symmetric_optimum_a: float = 3.0      # phase margin 53 deg
    target_rise_time: float = 0.08        # s, paper Fig. 6 (< 0.1 s) with 20 % margin


@dataclass(frozen=True)
class TuningResult:
    preamp_gain: float
    preamp_t1: float
    preamp_t2: float
    position_gain: float          # Kv, 1/s
    pot_setting: float            # A
    phase_margin_deg: float
    rise_time: float              # s, linear model
    dominant_pole: complex        # 1/s

    def overrides(self) -> list[str]:
        return [f'drive.preamplifier.gain={self.preamp_gain!r}',
                f'drive.preamplifier.t1={self.preamp_t1!r}',
                f'drive.preamplifier.t2={self.preamp_t2!r}',
                'drive.preamplifier.t3=0.0',
                f'controller.position_controller.pot_setting={self.pot_setting!r}']


def velocity_open_loop(drive, load_inertia: float, w: float) -> complex:
    """Velocity-loop return ratio ``K_tach w(jw) / e(jw)`` with the loop cut at the tacho."""
    a, b = drive.linear_system(load_inertia)
    a = a.copy()
    a[0:2, 3] += drive.preamp.state_space()[1][:, 0] * drive.tacho.p.gain
    c = np.zeros(5)
    c[3] = drive.tacho.p.gain
    return complex(c @ np.linalg.solve(1j * w * np.eye(5) - a, b[:, 0]))


def position_loop(drive, load_inertia: float, dt: float, kv: float) -> np.ndarray:
    """Closed sampled position loop ``[z; u_c][k+1] = M [z; u_c][k] + n x*[k]`` (6 x 7)."""
    a, b = drive.linear_system(load_inertia)
    phi, gamma = zoh(a, b, dt)
    m = np.zeros((6, 7))
    m[:5, :5] = phi
    m[:5, 5] = gamma[:, 0]
    # u_c[k+1] = Kv K_tach (theta* - theta) with theta* = x* (rad per metre).
    m[5, 4] = -kv * drive.tacho.p.gain
    m[5, 6] = kv * drive.tacho.p.gain
    return m


def linear_slide_speed(drive, load, dt: float, kv: float, demand, steps: int) -> np.ndarray:
    """Slide speed of the linear sampled loop (no friction, quantisation, saturation)."""
    m = position_loop(drive, load.reflected_inertia, dt, kv)
    theta_star = demand.sample(np.arange(steps + 1) * dt)[0] / load.metres_per_rad
    x = np.zeros(6)
    speed = np.empty(steps + 1)
    for k in range(steps + 1):
        speed[k] = x[3] * load.metres_per_rad
        x = m @ np.append(x, theta_star[k])
    return speed


def rise_time(t: np.ndarray, v: np.ndarray, peak: float) -> float:
    """10-90 % rise time of ``v`` towards ``peak`` (first crossings, linear interpolation)."""
    def crossing(level):
        i = int(np.argmax(v >= level))
        if v[i] < level:
            return math.inf
        if i == 0:
            return t[0]
        return t[i - 1] + (level - v[i - 1]) * (t[i] - t[i - 1]) / (v[i] - v[i - 1])
    return crossing(0.9 * peak) - crossing(0.1 * peak)


def rise_horizon(demand, target_rise_time: float, dt: float) -> int:
    """Steps the rise is looked for over: the trapezoid's acceleration, then 10 targets.

    A gain that meets the target has risen by then; one that has not fails it either
    way.  So the tuned gains do not depend on ``run.duration`` (a long run only made the
    bisection slow, and a short one cut the rise off).
    """
    end = demand.start_time + demand.peak_velocity / demand.acceleration
    return int(math.ceil((end + 10 * target_rise_time) / dt))


def tune(machine, targets: TuningTargets = TuningTargets()) -> TuningResult:
    """Velocity loop by symmetric optimum, then the position gain for the rise target.

    On the paper's rigid axis only: a module beyond it (a compliant transmission) is
    refused (ValueError, naming what is beyond it).
    """
    for module in machine.build_modules():
        if beyond := module.beyond_the_paper():
            raise ValueError(f'the tuning model is the paper\'s rigid axis, without {beyond}: '
                             'tune without it, then check it with axis-sim sweep')
    wc = 2 * math.pi * targets.velocity_crossover_hz
    a = targets.symmetric_optimum_a
    t1, t2 = a / wc, a * wc
    m = machine.with_overrides(['drive.preamplifier.gain=1.0', f'drive.preamplifier.t1={t1!r}',
                                f'drive.preamplifier.t2={t2!r}', 'drive.preamplifier.t3=0.0',
                                'controller.demand.profile=trapezoid'])
    controller, drive, load = m.build_modules()
    jl = load.reflected_inertia
    l1 = velocity_open_loop(drive, jl, wc)
    gain = 1.0 / abs(l1)
    m = m.with_overrides([f'drive.preamplifier.gain={gain!r}'])
    controller, drive, load = m.build_modules()
    pm = 180.0 + math.degrees(np.angle(velocity_open_loop(drive, jl, wc)))

    dt, demand = m.run.exchange_period, controller.demand
    peak = demand.p.peak_velocity
    steps = rise_horizon(demand.p, targets.target_rise_time, dt)
    t = np.arange(steps + 1) * dt

    def rise(kv):
        return rise_time(t, linear_slide_speed(drive, load, dt, kv, demand, steps), peak)

    lo, hi = 0.1, 1000.0
    if rise(hi) > targets.target_rise_time:
        raise ValueError(f'no position gain up to Kv = {hi:g} 1/s rises 10-90 % within '
                         f'{targets.target_rise_time:g} s (Kv = {hi:g} 1/s: {rise(hi):.3g} s)')
    for _ in range(60):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if rise(mid) > targets.target_rise_time else (lo, mid)
    kv = hi
    poles = np.linalg.eigvals(position_loop(drive, jl, dt, kv)[:, :6]).astype(complex)
    s = np.log(poles[np.argmax(np.abs(poles))]) / dt
    if abs(s.imag) > 1e-9 * abs(s):
        raise ValueError(f'tuned position loop is under-damped (dominant pole {s:.4g} 1/s '
                         f'with a = {a:g})')
    return TuningResult(gain, t1, t2, kv, pot_setting_for(m, kv), pm, rise(kv), complex(s))
