# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Identify the drive's parameters from a recording: least squares, linear and nonlinear.

Two equations of the model, each integrated over every exchange step ``[t_k, t_k+1]``
so that no signal is differentiated (the integrals of current and voltage by the
trapezoidal rule, the rest exact differences):

* the armature, eq. 4 (``La di/dt = V - R i - Ke w``)::

      int V dt - R int i dt = La (i_k+1 - i_k) + Ke (theta_k+1 - theta_k)

  with ``R`` known (the machine's, or ``--resistance``): fitted jointly, ``R`` absorbs
  the sample-rate ripple of ``V`` that the trapezoid of 1 ms samples misses
  (analysis/analyze.py) and came out at half its value.  ``La`` is a nuisance term: the
  0.15 ms current loop is not resolved by 1 ms samples, its estimate is not reported.

* the rotor balance of eq. 4 with the load's reaction torque (eq. 5-10) lumped as
  inertia, viscous and Coulomb terms at the motor shaft::

      Kt int i dt = J (w_k+1 - w_k) + B (theta_k+1 - theta_k) + Tc sign(w) dt + T0 dt

  over the steps where the speed keeps its sign and ``|w|`` exceeds ``min_speed`` (the
  Stribeck hump and the tanh standing in for sign(w) live below it).  ``T0`` is a
  constant offset (current sensor offset, a vertical axis's weight).

The rotor balance is homogeneous in ``(Kt, J, B, Tc, T0)``: from current and motion
alone only ``J/Kt``, ``B/Kt``, ``Tc/Kt`` are identifiable.  ``Kt`` comes from ``--kt``
or, in SI, from ``Kt = Ke`` (the DC motor's power balance) with ``Ke`` from the armature
equation; without either, the ratios are reported and ``Kt`` is not.  A parameter whose
regressor is zero, collinear with another's (condition number of the column-normalised
regressor above :data:`MAX_CONDITION`) or whose standard error exceeds
:data:`MAX_RELATIVE_ERROR` of its estimate is reported as not identifiable, with the
reason, instead of a number.

Stribeck friction (the hump's height ``Ts`` and velocity ``ws``, nonlinear in ``ws``) by
the bounded nonlinear fit of analysis/friction_fit.py on the steps away from rest and
reversals, slow ones included.  When the hump shows in the data, that fit's ``J, B, Tc,
T0`` are reported (one model over more steps); else ``Ts`` and ``ws`` are not
identifiable, with the reason, and the linear fit's are.

Known bias: ``J`` comes out ~1-1.5 % low at a 1 ms exchange period (:data:`KNOWN_BIAS`):
the D/A holds the command over each step and the current loop (0.15 ms) answers within
it, so the current carries a ripple locked to the samples that their trapezoid misses;
it grows with the acceleration, so it reads as inertia.  No formulation of the samples
alone removes it (the right-end rule, a weighted trapezoid or a nuisance ``di`` column
left 0.9-1 %); at a 0.5 ms period it is 0.1 %.  The output-error fit (``machine`` given,
``--simulate``: analysis/output_error.py) simulates the samples and has none of it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

MAX_CONDITION = 1e8
MAX_RELATIVE_ERROR = 0.1
Z95 = 1.959963984540054                 # two-sided 95 % of the normal distribution
DEFAULT_MIN_SPEED_FRACTION = 0.1
J_SAMPLING_BIAS = 0.015
KNOWN_BIAS = {'J': 'about 1-1.5 % low at a 1 ms exchange period: the current ripple within '
                    'a step, locked to the samples, is missed by their trapezoid (it grows '
                    'with the acceleration); not in the interval'}
MODEL_EVALUATION = ('the rotor balance in closed form for a batch of candidate rows '
                    '(friction_fit.RotorBalance.evaluate); with --simulate, then candidate '
                    'machines on the batch scheduler (output_error.SimulatedBalance.evaluate)')
FILES = ('identify.json', 'identify.png', 'identify.yaml')

PARAMETERS = {
    'J': ('kg*m^2', 'total inertia at the motor shaft, J_m + J_L', 'eq. 4 rotor, eq. 6-9'),
    'B': ('N*m*s/rad', 'viscous coefficient at the motor shaft', 'eq. 4 rotor, eq. 9'),
    'Tc': ('N*m', 'Coulomb friction torque at the motor shaft', 'eq. 5, 9'),
    'T0': ('N*m', 'constant torque offset (sensor offset, weight)', 'nuisance'),
    'Ts': ('N*m', 'Stribeck hump height at the motor shaft (breakaway - Coulomb)',
           'Fig. 3, eq. 9'),
    'ws': ('rad/s', 'Stribeck velocity at the motor shaft', 'Fig. 3, eq. 9'),
    'Kt': ('N*m/A', 'torque constant (= Ke in SI)', 'eq. 4'),
    'Ke': ('V*s/rad', 'back-EMF constant', 'eq. 4'),
}
MECHANICAL = ('J', 'B', 'Tc', 'T0')
DROP_ORDER = ('Tc', 'J', 'B', 'T0')
"""Which of a collinear group is left out first: the offset stays to absorb the rest."""


class IdentifyError(ValueError):
    """A recording that cannot be identified from (one line)."""


@dataclass(frozen=True)
class Recording:
    """What identification reads of a run: per-step samples (SI) and the known values.

    ``angle`` is the measured angle (the encoder count over counts per radian: quantised
    if the encoder is); ``voltage`` None if not recorded (all NaN: an imported CSV's).
    """

    dt: float
    current: np.ndarray
    speed: np.ndarray
    angle: np.ndarray
    voltage: np.ndarray | None
    resistance: float | None
    load: dict = field(default_factory=dict)   # the bag's load signals, for the fragment


def recording_from_trace(trace, resistance: float | None) -> Recording:
    """A :class:`Recording` of a run's trace (drive and, if there, load outputs)."""
    drive = trace.outputs['drive']
    load = trace.outputs.get('load', {})
    angle = np.asarray(drive['encoder_count']) / np.asarray(drive['encoder_counts_per_rad'])
    keep = ('reflected_inertia', 'torque_ballscrew_drag', 'torque_slideway_friction',
            'torque_bearings', 'motor_angle_per_metre')
    voltage = np.asarray(drive['voltage'], float)
    return Recording(trace.dt, np.asarray(drive['current'], float),
                     np.asarray(drive['speed'], float), angle,
                     None if np.all(np.isnan(voltage)) else voltage, resistance,
                     {k: np.asarray(load[k], float) for k in keep if k in load})


# Least squares -------------------------------------------------------------------------

@dataclass
class Estimate:
    """One parameter: its value and 95 % half-width, or why it has none."""

    name: str
    value: float | None = None
    std: float | None = None
    reason: str | None = None
    note: str | None = None

    @property
    def identified(self) -> bool:
        return self.reason is None

    def as_dict(self) -> dict:
        unit, meaning, eq = PARAMETERS.get(self.name, ('', '', ''))
        d = {'unit': unit, 'meaning': meaning, 'equation': eq,
             'identifiable': self.identified}
        if self.identified:
            d.update(value=self.value, std=self.std, ci95=[self.value - Z95 * self.std,
                                                           self.value + Z95 * self.std])
        else:
            d['reason'] = self.reason
        if self.note:
            d['note'] = self.note
        return d


@dataclass
class Fit:
    """A least-squares fit: estimates by name, the regressor's condition and rank."""

    estimates: dict[str, Estimate]
    condition: float
    rank: int
    samples: int
    residual_rms: float
    fitted: np.ndarray
    target: np.ndarray


def _collinear_groups(columns: np.ndarray, names: list[str]) -> tuple[float, int, list]:
    """Condition number and rank of the column-normalised regressor; near-null groups."""
    scaled = columns / np.linalg.norm(columns, axis=0)
    s, vt = np.linalg.svd(scaled, full_matrices=False)[1:]
    condition = float(s[0] / s[-1]) if s[-1] > 0 else math.inf
    rank = int(np.sum(s > s[0] / MAX_CONDITION))
    groups = [[n for n, v in zip(names, vt[j]) if abs(v) > 0.2]
              for j in range(len(s)) if not s[j] > s[0] / MAX_CONDITION]
    return condition, rank, groups


def least_squares(columns: dict[str, np.ndarray], target: np.ndarray, reasons: dict) -> Fit:
    """Fit ``target`` on ``columns``, leaving out what the data cannot determine.

    ``reasons``: name -> the specific reason a parameter would not be identifiable
    (used when its column is zero or collinear), else a generic one is given.
    """
    names = list(columns)
    out: dict[str, Estimate] = {}
    for n in list(names):
        if not np.any(columns[n]):
            out[n] = Estimate(n, reason=reasons.get(n, 'its regressor is zero over the '
                                                   'samples used'))
            names.remove(n)
    condition, rank, _ = _collinear_groups(np.column_stack([columns[n] for n in names]),
                                           names) if names else (math.inf, 0, [])
    while names:
        a = np.column_stack([columns[n] for n in names])
        cond, _, groups = _collinear_groups(a, names)
        if not groups:
            break
        group = groups[0]
        drop = next(n for n in DROP_ORDER + tuple(names) if n in group)
        others = ', '.join(g for g in group if g != drop)
        out[drop] = Estimate(drop, reason=reasons.get(drop, f'its regressor is collinear '
                                                     f'with {others}') +
                             f' (condition number {cond:.3g} > {MAX_CONDITION:g})')
        for g in group:
            if g != drop and g in names:
                out.setdefault(g, Estimate(g)).note = (f'includes {drop}, which it cannot '
                                                       'be told from')
        names.remove(drop)
    if not names:
        return Fit(out, condition, rank, len(target), math.nan, np.zeros_like(target), target)
    a = np.column_stack([columns[n] for n in names])
    x, *_ = np.linalg.lstsq(a, target, rcond=None)
    fitted = a @ x
    dof = max(len(target) - len(names), 1)
    sigma2 = float(np.sum((target - fitted) ** 2)) / dof
    cov = sigma2 * np.linalg.inv(a.T @ a)
    for n, value, var in zip(names, x, np.diag(cov)):
        est = out.setdefault(n, Estimate(n))
        est.value, est.std = float(value), float(math.sqrt(max(var, 0.0)))
    return Fit(out, condition, rank, len(target), math.sqrt(sigma2), fitted, target)


def withhold_poorly_determined(estimates: dict[str, Estimate], names) -> None:
    """Mark ``names`` whose standard error exceeds :data:`MAX_RELATIVE_ERROR` of them."""
    for n in names:
        e = estimates.get(n)
        if e is None or not e.identified:
            continue
        rel = e.std / abs(e.value) if e.value else math.inf
        if rel > MAX_RELATIVE_ERROR:
            e.reason = (f'too little excitation: its standard error is {rel:.3g} of the '
                        f'estimate (more than {MAX_RELATIVE_ERROR:g})')


# The two equations ---------------------------------------------------------------------

def _trapezoid(y: np.ndarray, dt: float) -> np.ndarray:
    """``int y dt`` over each step by the trapezoidal rule."""
    return 0.5 * (y[1:] + y[:-1]) * dt


def armature_fit(rec: Recording) -> Fit | None:
    """Eq. 4's armature integrated over each step: ``Ke`` (and the nuisance ``La``)."""
    if rec.voltage is None or rec.resistance is None:
        return None
    target = _trapezoid(rec.voltage, rec.dt) - rec.resistance * _trapezoid(rec.current, rec.dt)
    fit = least_squares({'La': np.diff(rec.current), 'Ke': np.diff(rec.angle)}, target,
                        {'Ke': 'the motor does not turn over the recording'})
    withhold_poorly_determined(fit.estimates, ('Ke',))
    fit.estimates.pop('La', None)   # a nuisance: 1 ms samples do not resolve the current loop
    return fit


def moving_steps(speed: np.ndarray, min_speed: float) -> np.ndarray:
    """Steps ``k -> k+1`` whose two ends are faster than ``min_speed``, with one sign."""
    fast = np.abs(speed) > min_speed
    return fast[1:] & fast[:-1] & (np.sign(speed[1:]) == np.sign(speed[:-1]))


def rotor_fit(rec: Recording, min_speed: float) -> tuple[Fit, np.ndarray]:
    """The rotor balance over the moving steps, in units of ``Kt`` (``J/Kt``, ...)."""
    used = moving_steps(rec.speed, min_speed)
    if np.count_nonzero(used) < 2 * len(MECHANICAL):
        raise IdentifyError(f'only {np.count_nonzero(used)} steps faster than '
                            f'{min_speed:.4g} rad/s: too few to identify from (--min-speed)')
    dt = rec.dt
    sign = np.sign(rec.speed[1:])[used]
    columns = {'J': np.diff(rec.speed)[used], 'B': np.diff(rec.angle)[used],
               'Tc': sign * dt, 'T0': np.full(len(sign), dt)}
    reversal = ('the speed never reverses over the samples used: sign(w) is constant, so '
                'Coulomb friction cannot be told from a constant torque offset T0')
    reasons = {'J': 'the speed does not change over the samples used (constant speed): '
                    'the inertia has no torque to show',
               'Tc': reversal}
    fit = least_squares(columns, _trapezoid(rec.current, dt)[used], reasons)
    return fit, used


FRICTION = ('J', 'B', 'Tc', 'Ts', 'ws', 'T0')   # friction_fit.NAMES


@dataclass
class Stribeck:
    """The nonlinear fit (or why it was not run) and its estimates per unit ``Kt``."""

    estimates: dict[str, Estimate]
    fit: object | None = None           # friction_fit.NonlinearFit
    used: np.ndarray | None = None
    shown: bool = False                 # the hump is identified: this fit is reported
    simulated: dict | None = None       # the output-error fit's summary, if asked for

    def summary(self) -> dict:
        from . import friction_fit as ff
        d = {'method': 'bounded nonlinear least squares (scipy.optimize.least_squares, trf) '
                       'from a variable-projection grid over ws', 'reported': self.shown,
             'model_evaluation': MODEL_EVALUATION}
        f = self.fit
        if self.simulated is not None:
            d['simulated'] = self.simulated
        if f is None:
            return d | {'reason': self.estimates['Ts'].reason}
        return d | {
            'confidence': 'Gauss-Newton: s^2 (A^T A)^-1, A the residual Jacobian at the '
                          'solution, s^2 the residual variance (white residuals assumed)',
            'steps_used': int(np.count_nonzero(self.used)), 'residual_rms': f.residual_rms,
            'f_hump': f.f_hump, 'ws_bounds_rad_per_s': [f.lower[ff.WS], f.upper[ff.WS]],
            'reversal_guard_s': ff.REVERSAL_GUARD_S, 'evaluations': f.evaluations,
            'solver': f.status}


@dataclass
class Identification:
    """Result of :func:`identify`."""

    estimates: dict[str, Estimate]
    kt_source: str
    rotor: Fit
    armature: Fit | None
    min_speed: float
    used: np.ndarray
    time: np.ndarray
    stribeck: Stribeck | None = None

    @property
    def simulated_run(self) -> bool:
        s = self.stribeck
        return bool(s is not None and s.simulated and s.simulated['run'])

    def load_share(self, rec: Recording) -> LoadShare | None:
        """:func:`load_terms` over the steps and the model of the estimates reported."""
        if self.stribeck is not None and self.stribeck.shown:
            return load_terms(rec, self.stribeck.used, self.estimates['ws'].value)
        return load_terms(rec, self.used)

    def summary(self, source: str) -> dict:
        """What ``identify.json`` holds."""
        fits = {'rotor': self.rotor} | ({'armature': self.armature} if self.armature else {})
        return {
            'bag': source, 'kt_from': self.kt_source, 'min_speed_rad_per_s': self.min_speed,
            'steps_used': int(np.count_nonzero(self.used)),
            'parameters': {n: e.as_dict() for n, e in self.estimates.items()},
            'regressions': {k: {'condition_number': f.condition, 'rank': f.rank,
                                'samples': f.samples, 'residual_rms': f.residual_rms}
                            for k, f in fits.items()},
            'known_bias': KNOWN_BIAS if not self.simulated_run else {
                'J': 'none from the sampling: the output-error fit simulates the samples'},
            'stribeck': self.stribeck.summary()}


def _hump_not_seen(f, speed: np.ndarray) -> str | None:
    """Why the fit's hump is not an estimate (the data do not show it), or None."""
    from . import friction_fit as ff
    ws = f.x[ff.WS]
    slow = int(np.count_nonzero(np.abs(speed) < 1.5 * ws))
    fast = int(np.count_nonzero(np.abs(speed) > 3.0 * ws))
    slowest = float(np.min(np.abs(speed)))
    dwell = (f'too little excitation: the speed does not dwell below the Stribeck velocity '
             f'(ws = {ws:.3g} rad/s at the fit)')
    if slow < ff.MIN_HUMP_STEPS:
        return (f'{dwell}: {slow} of the steps used are slower than 1.5 ws, at least '
                f'{ff.MIN_HUMP_STEPS} are needed (the slowest at {slowest:.3g} rad/s; steps '
                f'within {ff.REVERSAL_GUARD_S:g} s of a reversal are not used)')
    if f.f_hump < ff.HUMP_F_CRITICAL:
        return (f'{dwell}: the hump lowers the residual by F = {f.f_hump:.3g}, at least '
                f'{ff.HUMP_F_CRITICAL:g} is needed')
    if fast < ff.MIN_HUMP_STEPS:
        return (f'too little excitation: the speed never rises well above the Stribeck '
                f'velocity ({fast} steps faster than 3 ws = {3 * ws:.3g} rad/s): the hump '
                'cannot be told from the Coulomb level')
    for name in ('ws', 'Ts'):
        if f.at_bound(name):
            return f'the fit ends at the bound {name} = {f.x[ff.NAMES.index(name)]:.4g}'
    return None


def stribeck_fit(rec: Recording, rotor: Fit, evaluator=None) -> Stribeck:
    """The nonlinear fit of :mod:`.friction_fit`, per unit ``Kt``, with its reasons.

    ``evaluator(model) -> evaluate``: what evaluates the model's ``RotorBalance`` for a
    batch of candidate rows (default its closed form, ``model.evaluate``).
    """
    from . import friction_fit as ff
    if not rotor.estimates['Tc'].identified:
        why = ('not fitted: Coulomb friction is not identifiable '
               f'({rotor.estimates["Tc"].reason}) and the hump is measured against it')
        return Stribeck({n: Estimate(n, reason=why) for n in ('Ts', 'ws')})
    used = ff.friction_steps(rec.speed, rec.dt)
    model = ff.RotorBalance(rec.dt, rec.current, rec.speed, rec.angle, used)
    if len(model.target) < 4 * len(ff.NAMES):
        why = f'too little excitation: only {len(model.target)} steps away from rest and reversals'
        return Stribeck({n: Estimate(n, reason=why) for n in ('Ts', 'ws')})
    speeds = np.abs(model.speed)
    f = ff.fit(model, (float(np.min(speeds)), float(np.max(speeds))),
               evaluator(model) if evaluator else None)
    estimates = {n: Estimate(n, float(v), float(sd))
                 for n, v, sd in zip(ff.NAMES, f.x, f.std)}
    why = _hump_not_seen(f, model.speed)
    if why is None:
        withhold_poorly_determined(estimates, ('Ts', 'ws'))
        why = estimates['Ts'].reason or estimates['ws'].reason
    if why is not None:
        for n in ('Ts', 'ws'):
            estimates[n] = Estimate(n, reason=why)
    return Stribeck(estimates, f, used, shown=why is None)


def _scaled(e: Estimate, kt: Estimate, name: str) -> Estimate:
    """``Kt * (X/Kt)``: the estimate in its own unit; both variances propagate."""
    if not e.identified:
        return Estimate(name, reason=e.reason, note=e.note)
    if not kt.identified:
        return Estimate(name, reason=f'Kt is not known ({kt.reason}); only {name}/Kt = '
                                     f'{e.value:.6g} +- {Z95 * e.std:.3g} is identified',
                        note=e.note)
    value = kt.value * e.value
    std = math.hypot(kt.value * e.std, e.value * kt.std)
    return Estimate(name, value, std, note=e.note)


def identify(rec: Recording, kt: float | None = None, min_speed: float | None = None,
             evaluator=None, machine=None) -> Identification:
    """Estimate J, B, Tc, T0, Kt (and Ke) from ``rec``; see the module docstring.

    ``kt``: a known torque constant (else ``Kt = Ke`` from the armature equation).
    ``min_speed``: rad/s; default a tenth of the largest speed recorded.
    ``evaluator``: see :func:`stribeck_fit`.
    ``machine``: the recording's machine: refine the Stribeck fit's estimates by
    simulating candidate machines on the batch scheduler (:func:`simulated_fit`).
    """
    if min_speed is None:
        min_speed = DEFAULT_MIN_SPEED_FRACTION * float(np.max(np.abs(rec.speed)))
    rotor, used = rotor_fit(rec, min_speed)
    armature = None if kt is not None else armature_fit(rec)
    if kt is not None:
        kt_est, source = Estimate('Kt', kt, 0.0, note='given (--kt)'), 'given'
    elif armature is None:
        kt_est = Estimate('Kt', reason='no voltage recorded or R unknown: the rotor balance '
                                       'alone determines J, B, Tc only up to the scale Kt')
        source = 'not known'
    else:
        ke = armature.estimates['Ke']
        kt_est = Estimate('Kt', ke.value, ke.std, ke.reason, 'Kt = Ke (SI), eq. 4 armature')
        source = 'Ke (armature equation, Kt = Ke in SI)'
    stribeck = stribeck_fit(rec, rotor, evaluator)
    per_kt = stribeck.estimates | ({} if stribeck.shown else rotor.estimates)
    estimates = {n: _scaled(per_kt[n], kt_est, n) for n in (*MECHANICAL, 'Ts')}
    estimates['ws'] = per_kt['ws']
    withhold_poorly_determined(estimates, ('J', 'B', 'Tc', 'Ts'))
    estimates['Kt'] = kt_est
    if armature is not None:
        estimates['Ke'] = armature.estimates['Ke']
    if machine is not None:
        stribeck.simulated = simulated_fit(machine, stribeck, kt_est, estimates)
    time = np.arange(len(rec.speed)) * rec.dt
    return Identification(estimates, source, rotor, armature, min_speed, used, time, stribeck)


def simulated_fit(machine, stribeck: Stribeck, kt: Estimate, estimates: dict) -> dict:
    """The output-error fit (analysis/output_error.py): its estimates replace the five.

    Returns what ``identify.json`` says of it (or why it was not run).  ``Kt``'s own
    uncertainty is added to each of ``J, B, Tc, Ts`` (they scale with it).
    """
    from . import friction_fit as ff
    from . import output_error as oe
    if not stribeck.shown or not kt.identified:
        return {'run': False, 'reason': 'needs the Stribeck fit and Kt' + (
            '' if kt.identified else f' (Kt: {kt.reason})')}
    model = oe.SimulatedBalance(machine, kt.value, stribeck.fit.target, stribeck.used)
    found = oe.refine(model, oe.start_row(stribeck.fit.x, kt.value))
    residual = math.sqrt(found.ss / found.dof)
    if not residual <= stribeck.fit.residual_rms:   # the candidates fit worse: keep them out
        return {'run': False, 'residual_rms': residual,
                'equation_error_residual_rms': stribeck.fit.residual_rms,
                'reason': f'its residual ({residual:.3g}) is worse than the equation-error '
                          f'fit\'s ({stribeck.fit.residual_rms:.3g}): the equation-error '
                          'estimates are kept'}
    std = np.sqrt(np.maximum(np.diag(found.covariance), 0.0))
    relative_kt = kt.std / kt.value
    for name, value, sd in zip(oe.NAMES, found.x, std):
        sd = sd if name == 'ws' else math.hypot(sd, value * relative_kt)
        estimates[name] = Estimate(name, float(value), float(sd),
                                   note='output error: candidate machines simulated')
    withhold_poorly_determined(estimates, oe.NAMES)
    return {'run': True, 'method': 'output error: the bag\'s machine with candidate '
                                   'lumped terms, simulated by the batch scheduler '
                                   '(model/batch.py), from the equation-error estimate',
            'evaluations': found.evaluations, 'machines_per_jacobian': 1 + len(oe.NAMES),
            'residual_rms': residual,
            'equation_error_residual_rms': stribeck.fit.residual_rms,
            'relative_step': oe.STEP, 'solver': found.status,
            'equation_error_estimates': {   # in SI, as the parameters (the fit's are per Kt)
                name: value * (1.0 if name == 'ws' else kt.value)
                for name, value in zip(ff.NAMES, stribeck.fit.x.tolist())}}


# Outputs -------------------------------------------------------------------------------

@dataclass(frozen=True)
class LoadShare:
    """The load's share of the lumped terms as the bag records it (at the motor shaft)."""

    inertia: float
    viscous: float
    coulomb: float
    slideway_coulomb: float
    angle_per_metre: float


def load_terms(rec: Recording, used: np.ndarray, ws: float | None = None) -> LoadShare | None:
    """The load's share as the bag records it, or None.

    The inertia is the recorded reflected inertia; the viscous and Coulomb shares the
    least-squares projection of the recorded non-inertial load torques onto ``w`` and
    ``sign(w)`` (and the hump at ``ws`` if given) over the steps used (the slideway's
    alone for its Coulomb share).
    """
    needed = ('reflected_inertia', 'torque_ballscrew_drag', 'torque_slideway_friction',
              'torque_bearings', 'motor_angle_per_metre')
    if not all(k in rec.load for k in needed):
        return None
    w = rec.speed[1:][used]
    from .friction_fit import hump
    basis = np.column_stack([w, np.sign(w)] + ([hump(w, ws)] if ws else []))
    total = sum(rec.load[k] for k in needed[1:4])[1:][used]
    b, tc = np.linalg.lstsq(basis, total, rcond=None)[0][:2]
    slideway = rec.load['torque_slideway_friction'][1:][used]
    tc_slide = np.linalg.lstsq(basis, slideway, rcond=None)[0][1]
    return LoadShare(float(rec.load['reflected_inertia'][-1]), float(b), float(tc),
                     float(tc_slide), float(rec.load['motor_angle_per_metre'][-1]))


def _text(e: Estimate) -> str:
    return (f'{e.value:.6g} +- {Z95 * e.std:.3g}' if e.identified
            else f'not identifiable: {e.reason}')


def config_fragment(result: Identification, load) -> str:
    """A ROS 2 parameters fragment (``/**: ros__parameters:``) with the estimates."""
    est = result.estimates
    lines = ['# axis-sim identify: estimates with 95 % confidence half-widths.',
             '# Lumped at the motor shaft (no single parameter holds them):']
    lines += [f'#   {n} = {_text(est[n])} {PARAMETERS[n][0]}' for n in (*MECHANICAL, 'Ts', 'ws')]
    lines += ['/**:', '  ros__parameters:', '    motor:']
    kt = est['Kt']
    if kt.identified:
        lines += [f'      torque_constant: {kt.value!r}  # Kt, {kt.note}',
                  f'      back_emf_constant: {kt.value!r}  # Ke = Kt in SI']
    else:
        lines.append(f'      # torque_constant: {_text(kt)}')
    for n, key in (('J', 'rotor_inertia'), ('B', 'viscous_friction')):
        e = est[n]
        if not e.identified or load is None:
            why = 'the bag records no load to subtract' if e.identified else _text(e)
            lines.append(f'      # {key}: {why}')
            continue
        share = load.inertia if n == 'J' else load.viscous
        value = e.value - share
        if value > 0:
            lines.append(f'      {key}: {value!r}  # {n} - the load\'s {share:.6g} '
                         '(as the bag records it)')
        else:
            lines.append(f'      # {key}: {n} = {e.value:.6g} is not above the load\'s '
                         f'{share:.6g}: no positive motor share')
    lines += _slide_lines(est, load)
    if load is not None and est['Tc'].identified:
        lines.append(f'# Coulomb: the load the bag records accounts for {load.coulomb:.6g} N*m '
                     f'of Tc = {est["Tc"].value:.6g} N*m.')
    return '\n'.join(lines) + '\n'


def _slide_lines(est: dict[str, Estimate], load: LoadShare | None) -> list[str]:
    """``slide.stribeck_velocity`` and ``breakaway_ratio``, the hump taken as the slideway's."""
    ts, ws = est['Ts'], est['ws']
    if not (ts.identified and ws.identified):
        return [f'    # slide.stribeck_velocity: {_text(ws) if not ws.identified else _text(ts)}']
    if load is None:
        return ['    # slide: the bag records no load (no lead, ratio or slideway share): '
                f'Ts = {ts.value:.6g} N*m, ws = {ws.value:.6g} rad/s at the motor']
    lines = ['    slide:',
             f'      stribeck_velocity: {ws.value / load.angle_per_metre!r}  # ws / '
             f'{load.angle_per_metre:.6g} rad/m (the bag\'s motor_angle_per_metre)']
    if load.slideway_coulomb > 0:
        lines.append(f'      breakaway_ratio: {1.0 + ts.value / load.slideway_coulomb!r}  # 1 + '
                     f'Ts / the slideway\'s Coulomb {load.slideway_coulomb:.6g} N*m (as the '
                     'bag records it)')
    return lines


def plot_identification(rec: Recording, result: Identification, path: str, title: str) -> None:
    """``identify.png``: measured against fitted torque-impulse per step, and residuals.

    With the Stribeck fit, a first row: the friction each step implies against speed, the
    fitted curve and the estimates with their intervals.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from .compare import save_figure
    fits = [('rotor balance: int i dt (A*s)', result.rotor)]
    if result.armature is not None:
        fits.append(('armature: int V dt - R int i dt (V*s)', result.armature))
    friction = int(result.stribeck is not None and result.stribeck.fit is not None)
    rows = len(fits) + friction
    fig, ax = plt.subplots(rows, 2, figsize=(11, 3.2 * rows + 0.6), squeeze=False,
                           gridspec_kw={'width_ratios': (3, 2)})
    if friction:
        _plot_friction(ax[0], result)
    for row, (label, fit) in zip(ax[friction:], fits):
        t = result.time[1:][result.used] if fit is result.rotor else result.time[1:]
        gaps = np.flatnonzero(np.diff(t) > 1.5 * rec.dt) + 1      # no line across a gap
        row[0].plot(t, fit.target, '.', ms=2, label='measured')
        row[0].plot(np.insert(t, gaps, np.nan), np.insert(fit.fitted, gaps, np.nan), lw=0.8,
                    label='fitted')
        row[0].set_ylabel(label, fontsize=8)
        row[0].legend(loc='best', fontsize=7)
        row[1].plot(t, fit.target - fit.fitted, '.', ms=2, color='C3')
        row[1].set_ylabel('residual', fontsize=8)
    ax[friction][0].set_title(title, fontsize=9)
    ax[friction][1].set_title(f'linear fit above {result.min_speed:.3g} rad/s', fontsize=9)
    save_figure(fig, ax, path, 'time (s)')


def _plot_friction(row, result: Identification) -> None:
    """Friction implied per step, ``Kt (int i dt - J dw - B dtheta - T0 dt) / dt``, on speed."""
    from . import friction_fit as ff
    f = result.stribeck.fit
    kt = result.estimates['Kt'].value if result.estimates['Kt'].identified else 1.0
    _, _, tc, ts, ws, _ = f.x
    dt = result.time[1] - result.time[0]
    w = f.speed
    curve = tc * np.sign(w) + ts * ff.hump(w, ws)
    implied = (f.target - f.fitted) / dt + curve
    order = np.argsort(w)
    row[0].plot(w, kt * implied, '.', ms=1.5, label='measured, per step')
    row[0].plot(w[order], kt * curve[order], lw=1,
                label='fitted Tc sign(w) + Ts g(w / ws) (equation error)')
    row[0].set_ylabel('friction (N*m)', fontsize=8)
    row[0].legend(loc='best', fontsize=7)
    est = result.estimates
    row[0].set_title('reported, 95 %: ' + '; '.join(
        f'{n} = {_text(est[n])}'[:60] for n in ('J', 'B', 'Tc', 'Ts', 'ws')), fontsize=6)
    row[1].plot(w, kt * (f.target - f.fitted) / dt, '.', ms=1.5, color='C3')
    row[1].set_ylabel('residual (N*m)', fontsize=8)
    for axis in row:
        axis.set_xlabel('motor speed (rad/s)', fontsize=8)
