# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Analysis of a recorded run: metrics, energy split and plots from its bag.

The bag is read with :func:`axis_drive_ros.bag.reader.read_run` (imported when used).
A run directory written by ``axis-sim run`` holds ``bag/``, ``config.yaml`` (the
machine, which gives the demand parameters of the metrics and the motor constants of the
energy split), ``metrics.json`` and ``response.png``; a bag given on its own is looked up
with a ``config.yaml`` in its parent directory.

Energy split (:func:`energy_split`), on the 1 ms samples by the trapezoidal rule, with
``J = J_m + J_L`` the model inertia (the constant-efficiency form, README) and
``T_load`` the non-inertial load torque the drive applied over each step:

* armature: ``int V i dt = dE_mag + int R i^2 dt + int Ke i w dt``;
* shaft: ``int Kt i w dt = dE_kin + int b w^2 dt + int T_load w dt``.

The shaft balance closes to 2e-4 of the electrical input on the default trapezoid: the
applied torque is what the drive integrated, and only the trapezoidal rule on ``w`` and
``i w`` is left.  ``int V i dt`` on the samples does not close: the D/A holds the
command over each sample and the fast current loop answers each step of that staircase
within ~0.2 ms, so ``V`` carries a ripple at exactly the sample rate, which the samples
alias to a bias (7.2 % of the input on the default trapezoid, 5.8 % on the default 2 Hz
sine; ``test/model/test_energy.py`` shows that the stiff reference, sampled the same
way, misses the same amount).  Both sides are reported, with their residuals.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from ..model.machine import Machine
from .metrics import compute_metrics

NON_INERTIAL_TERMS = ('ballscrew_drag', 'slideway_friction', 'bearings')


def _integral(y: np.ndarray, dt: float) -> float:
    """Trapezoidal rule over all samples."""
    if len(y) < 2:
        return 0.0
    return float(dt * (np.sum(y) - 0.5 * (y[0] + y[-1])))


def energy_split(trace, machine) -> dict:
    """Energy flows of a run (J), SI; see the module docstring.

    Parameters
    ----------
    trace : axis_drive_ros.model.scheduler.Trace
        The run (``drive.voltage``, ``drive.current``, ``drive.speed``,
        ``drive.load_torque_applied``, ``load.reflected_inertia``, ``load.torque_*``).
    machine : axis_drive_ros.model.machine.Machine
        Its machine, for ``R``, ``La``, ``Kt``, ``Ke``, ``b`` and ``J_m``.

    Returns
    -------
    dict
        ``electrical_input_j`` (``int V i``), ``copper_loss_j``, ``motor_viscous_loss_j``,
        ``load_work_j`` (applied torque, held over each step, times the step's mean
        speed), ``load_work_<term>_j`` for the non-inertial eq. 5 terms (each reported
        one step after the speed it belongs to), ``kinetic_energy_change_j``,
        ``magnetic_energy_change_j``, ``shaft_work_j`` (``int Kt i w``),
        ``back_emf_work_j`` (``int Ke i w``), and for the armature, shaft and whole
        balances ``*_residual_j`` and ``*_residual_rel`` (residual over the electrical
        input; NaN if that is not positive).
    """
    mot, dt = machine['drive.motor'], trace.dt
    v, i, w = trace['drive.voltage'], trace['drive.current'], trace['drive.speed']
    applied = trace['drive.load_torque_applied']
    j_total = mot.rotor_inertia + float(trace['load.reflected_inertia'][-1])
    e = {
        'electrical_input_j': _integral(v * i, dt),
        'copper_loss_j': _integral(mot.resistance * i * i, dt),
        'motor_viscous_loss_j': _integral(mot.viscous_friction * w * w, dt),
        'load_work_j': float(np.sum(applied[1:] * 0.5 * (w[1:] + w[:-1])) * dt),
        'kinetic_energy_change_j': 0.5 * j_total * float(w[-1] ** 2 - w[0] ** 2),
        'magnetic_energy_change_j': 0.5 * mot.inductance * float(i[-1] ** 2 - i[0] ** 2),
        'shaft_work_j': _integral(mot.torque_constant * i * w, dt),
        'back_emf_work_j': _integral(mot.back_emf_constant * i * w, dt),
    }
    for term in NON_INERTIAL_TERMS:
        tt = trace['load.torque_' + term]
        at_w = np.append(tt[1:], tt[-1])            # T(w_k) is reported at step k + 1
        e[f'load_work_{term}_j'] = _integral(at_w * w, dt)
    mech = e['kinetic_energy_change_j'] + e['motor_viscous_loss_j'] + e['load_work_j']
    arm = e['magnetic_energy_change_j'] + e['copper_loss_j']
    residuals = {
        'armature': e['electrical_input_j'] - arm - e['back_emf_work_j'],
        'shaft': e['shaft_work_j'] - mech,
        'balance': e['electrical_input_j'] - arm - mech,
    }
    scale = e['electrical_input_j']
    for name, r in residuals.items():
        e[f'{name}_residual_j'] = r
        e[f'{name}_residual_rel'] = r / scale if scale > 0 else math.nan
    return e


def analyze_trace(trace, machine) -> dict:
    """Metrics of ``metrics.json`` (:func:`compute_metrics`) with the energy split added."""
    metrics = compute_metrics(trace, machine['controller.demand'],
                              getattr(trace, 'stepping_wall_time', None))
    energy = energy_split(trace, machine)
    metrics['energy'] = {k: (v if math.isfinite(v) else None) for k, v in energy.items()}
    return metrics


class AnalysisError(ValueError):
    """The input cannot be analysed (one line)."""


@dataclass(frozen=True)
class Located:
    """Where a run's pieces are: what to read, the machine file (or None), the output dir."""

    bag: str               # handed to read_run as given: a run directory, bag or .mcap
    config: str | None
    out: str
    name: str              # the run directory's name, or the bag's


RUN_DIR_MARKERS = ('bag', 'bag.partial', 'config.yaml', 'metrics.json')


def locate(path: str, out: str | None = None, config: str | None = None) -> Located:
    """Resolve ``BAG_OR_RUN_DIR``: a run directory, a bag directory or a bag's ``.mcap``.

    A directory holding ``bag/`` (or a killed recorder's ``bag.partial/``),
    ``config.yaml`` or ``metrics.json`` is a run directory; anything else is a bag, whose
    run directory is its parent (an ``.mcap`` file's bag directory's parent).  A bag
    path that exists only as ``<path>.partial`` (never closed) is left to the reader.
    """
    path = os.path.abspath(path)
    if not os.path.exists(path) and not os.path.isdir(path + '.partial'):
        raise AnalysisError(f'{path}: no such bag or run directory')
    if os.path.isdir(path) and any(os.path.exists(os.path.join(path, m))
                                   for m in RUN_DIR_MARKERS):
        run_dir = path
    elif os.path.isfile(path):
        run_dir = os.path.dirname(os.path.dirname(path))
    else:
        run_dir = os.path.dirname(path)
    if config is None and os.path.isfile(os.path.join(run_dir, 'config.yaml')):
        config = os.path.join(run_dir, 'config.yaml')
    name = os.path.basename(path if run_dir == path else os.path.splitext(path)[0])
    return Located(path, config, os.path.abspath(out) if out else run_dir, name)


def read_bag(path: str):
    """``read_run(path)``; any failure to read becomes one :class:`AnalysisError` line."""
    try:
        from ..bag.reader import read_run
    except ImportError as err:
        raise AnalysisError(f'cannot read bags: {err}') from None
    try:
        run = read_run(path)
    except Exception as err:  # noqa: BLE001 - a reader's every failure is one line here
        text = str(err).strip().splitlines()
        reason = text[0] if text else type(err).__name__
        raise AnalysisError(reason if path in reason else f'{path}: cannot read bag: {reason}'
                            ) from None
    if run.trace is None or len(run.trace.time) < 2:
        raise AnalysisError(f'{path}: fewer than two steps recovered'
                            + (f' ({run.problem})' if run.problem else ''))
    return run


@dataclass(frozen=True)
class Analysis:
    """Result of :func:`analyze`: metrics (with ``energy``), bag state, files written."""

    metrics: dict
    complete: bool
    problem: str | None
    out: str
    plots: tuple[str, ...]
    config: str | None


PLOTS = ('response.png', 'torques.png', 'electrical.png')


def write_plots(trace, out: str, title: str) -> tuple[str, ...]:
    """``response.png`` (as ``axis-sim run`` writes it), ``torques.png``, ``electrical.png``."""
    from .plots import plot_response
    from .plots_more import plot_electrical, plot_torques
    paths = tuple(os.path.join(out, name) for name in PLOTS)
    for plot, p in zip((plot_response, plot_torques, plot_electrical), paths):
        plot(trace, p, title)
    return paths


def analyze(path: str, out: str | None = None, config: str | None = None) -> Analysis:
    """Read the bag of ``path`` (a bag or a run directory), compute and plot.

    The machine is ``config`` if given, else the run's ``config.yaml``, else the default
    machine (``Analysis.config`` is then None).  An incomplete bag is analysed as far
    as it was recovered (``Analysis.complete`` False, ``problem`` says why).

    Raises
    ------
    AnalysisError
        Missing or unreadable input, or nothing recovered.
    axis_drive_ros.model.machine.ConfigError
        An unreadable machine file.
    """
    where = locate(path, out, config)
    machine = Machine.load(where.config) if where.config else Machine.default()
    run = read_bag(where.bag)
    metrics = analyze_trace(run.trace, machine)
    metrics['complete'] = bool(run.complete)
    try:
        os.makedirs(where.out, exist_ok=True)
    except OSError as err:
        raise AnalysisError(f'--out {where.out}: cannot write: {err.strerror}') from None
    title = f'{machine["controller.demand"].profile} demand, {where.name}'
    try:
        plots = write_plots(run.trace, where.out, title)
    except OSError as err:
        raise AnalysisError(f'--out {where.out}: cannot write: {err.strerror or err}') from None
    return Analysis(metrics, bool(run.complete), run.problem, where.out, plots, where.config)
