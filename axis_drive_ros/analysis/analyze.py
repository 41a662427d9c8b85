# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Analysis of a recorded run: metrics, energy split and plots from its bag.

The bag is read with :func:`axis_drive_ros.bag.reader.read_run` (imported when used), a
chunk of steps at a time into a :class:`RunDigest` (metrics, energy split, plot view), so
a bag of any length is analysed in bounded memory.
A run directory written by ``axis-sim run`` holds ``bag/``, ``config.yaml`` (the
machine, which gives the demand parameters of the metrics and the motor constants of the
energy split), ``metrics.json`` and ``response.png``; a bag given on its own is looked up
with a ``config.yaml`` in its parent directory.

Energy split (:func:`energy_split`), on the 1 ms samples by the trapezoidal rule, with
``J = J_m + J_L`` the model inertia (the constant-efficiency form, docs/model.md) and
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

from .. import output
from ..model.axes import Axes, axis_trace, is_machine_file
from ..model.machine import Machine
from .metrics import RunMetrics, following_warning, ordered_sum
from .view import PlotView

NON_INERTIAL_TERMS = ('ballscrew_drag', 'slideway_friction', 'bearings')


class _Trapezoid:
    """``int y dt`` by the trapezoidal rule over every sample, fed a chunk at a time."""

    def __init__(self):
        self.total, self.first, self.last, self.n = 0.0, 0.0, 0.0, 0

    def add(self, y: np.ndarray) -> None:
        if len(y):
            if self.n == 0:
                self.first = float(y[0])
            self.total = ordered_sum(self.total, y)
            self.last = float(y[-1])
            self.n += len(y)

    def integral(self, dt: float) -> float:
        return dt * (self.total - 0.5 * (self.first + self.last)) if self.n >= 2 else 0.0


class EnergySplit:
    """Energy flows of a run (J), SI, accumulated a chunk at a time; see the module docstring.

    Parameters
    ----------
    machine : axis_drive_ros.model.machine.Machine
        The run's machine, for ``R``, ``La``, ``Kt``, ``Ke``, ``b`` and ``J_m``.
    dt : float
        Exchange period (s).

    The chunks need ``drive.voltage``, ``drive.current``, ``drive.speed``,
    ``drive.load_torque_applied``, ``load.reflected_inertia`` and ``load.torque_*``.
    """

    def __init__(self, machine, dt: float):
        self.motor, self.dt = machine['drive.motor'], dt
        self.integrals = {name: _Trapezoid() for name in (
            'electrical_input_j', 'copper_loss_j', 'motor_viscous_loss_j', 'shaft_work_j',
            'back_emf_work_j', *(f'load_work_{t}_j' for t in NON_INERTIAL_TERMS))}
        self.load_work = 0.0
        self.first = self.last = None          # (w, i) of the first and last step
        self.reflected_inertia = 0.0

    def add(self, chunk) -> None:
        if not len(chunk):
            return
        mot = self.motor
        v, i, w = chunk['drive.voltage'], chunk['drive.current'], chunk['drive.speed']
        applied = chunk['drive.load_torque_applied']
        terms = {t: chunk['load.torque_' + t] for t in NON_INERTIAL_TERMS}
        for name, y in (('electrical_input_j', v * i), ('copper_loss_j', mot.resistance * i * i),
                        ('motor_viscous_loss_j', mot.viscous_friction * w * w),
                        ('shaft_work_j', mot.torque_constant * i * w),
                        ('back_emf_work_j', mot.back_emf_constant * i * w)):
            self.integrals[name].add(y)
        w_before = w if self.last is None else np.concatenate(([self.last['w']], w))
        self.load_work = ordered_sum(self.load_work, applied[len(applied) + 1 - len(w_before):]
                                     * 0.5 * (w_before[1:] + w_before[:-1]))
        for t, tt in terms.items():
            self.integrals[f'load_work_{t}_j'].add(tt * w)   # T(w_k) is stamped t_k
        row = {'w': float(w[-1]), 'i': float(i[-1])}
        if self.first is None:
            self.first = {'w': float(w[0]), 'i': float(i[0])}
        self.last = row
        self.reflected_inertia = float(chunk['load.reflected_inertia'][-1])

    def result(self) -> dict:
        """The energy flows and balances (see :func:`energy_split`)."""
        mot, dt, first, last = self.motor, self.dt, self.first, self.last
        e = {name: self.integrals[name].integral(dt) for name in (
            'electrical_input_j', 'copper_loss_j', 'motor_viscous_loss_j')}
        e['load_work_j'] = self.load_work * dt
        j_total = mot.rotor_inertia + self.reflected_inertia
        e['kinetic_energy_change_j'] = 0.5 * j_total * (last['w'] ** 2 - first['w'] ** 2)
        e['magnetic_energy_change_j'] = 0.5 * mot.inductance * (last['i'] ** 2 - first['i'] ** 2)
        for name in ('shaft_work_j', 'back_emf_work_j'):
            e[name] = self.integrals[name].integral(dt)
        for term in NON_INERTIAL_TERMS:
            e[f'load_work_{term}_j'] = self.integrals[f'load_work_{term}_j'].integral(dt)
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


def energy_split(trace, machine) -> dict:
    """Energy flows of a whole run (J), SI; see the module docstring.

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
        speed), ``load_work_<term>_j`` for the non-inertial eq. 5 terms,
        ``kinetic_energy_change_j``,
        ``magnetic_energy_change_j``, ``shaft_work_j`` (``int Kt i w``),
        ``back_emf_work_j`` (``int Ke i w``), and for the armature, shaft and whole
        balances ``*_residual_j`` and ``*_residual_rel`` (residual over the electrical
        input; NaN if that is not positive).
    """
    split = EnergySplit(machine, trace.dt)
    split.add(trace)
    return split.result()


class RunDigest:
    """What ``metrics.json``, the energy split and the plots need of a run, a chunk at a time.

    Parameters
    ----------
    machine : axis_drive_ros.model.machine.Machine
        The run's machine (demand parameters, motor constants).
    rows : int
        Steps the run is expected to hold (for the plots' bins).
    energy : bool
        Also accumulate the energy split.
    """

    def __init__(self, machine, rows: int, energy: bool = True):
        self.machine, self.rows, self.energy = machine, rows, energy
        self.metrics = self.split = self.view = None

    def add(self, chunk) -> None:
        if self.metrics is None:
            self.metrics = RunMetrics(self.machine['controller.demand'], chunk.dt,
                                      program_name(self.machine))
            self.split = EnergySplit(self.machine, chunk.dt) if self.energy else None
            self.view = PlotView(chunk.dt, self.rows)
        self.metrics.add(chunk)
        if self.split is not None:
            self.split.add(chunk)
        self.view.add(chunk)

    def result(self, wall_time: float | None = None) -> dict:
        """The metrics, with ``energy`` when it was accumulated."""
        metrics = self.metrics.result(wall_time)
        if self.split is not None:
            metrics['energy'] = {k: (v if math.isfinite(v) else None)
                                 for k, v in self.split.result().items()}
        return metrics


def program_name(machine) -> str | None:
    """The file name of the run's part program, None when no interpolator made the demand."""
    if 'interpolator' not in machine.optional_modules():
        return None
    return os.path.basename(machine['interpolator.program'].file)


class AxesDigest:
    """Per-axis :class:`RunDigest`s of a machine's run (:mod:`~..model.axes`), a chunk at a time.

    Each axis's part of a chunk (:func:`~..model.axes.axis_trace`) goes to a digest of its
    own: ``result()`` is axis -> the metrics a single axis's run has, ``views()`` axis -> its
    :class:`~.view.PlotView`.
    """

    def __init__(self, axes, rows: int, energy: bool = True):
        self.digests = {axis: RunDigest(axes[axis], rows, energy) for axis in axes.names}

    def add(self, chunk) -> None:
        for axis, digest in self.digests.items():
            digest.add(axis_trace(chunk, axis))

    def result(self, wall_time: float | None = None) -> dict[str, dict]:
        return {axis: digest.result(wall_time) for axis, digest in self.digests.items()}

    def views(self) -> dict:
        return {axis: digest.view for axis, digest in self.digests.items()}


def analyze_trace(trace, machine) -> dict:
    """Metrics of ``metrics.json`` (:func:`compute_metrics`) with the energy split added."""
    digest = RunDigest(machine, len(trace))
    digest.add(trace)
    return digest.result(getattr(trace, 'stepping_wall_time', None))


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


def read_bag(path: str, sink=None):
    """``read_run(path, sink)``; any failure to read becomes one :class:`AnalysisError` line."""
    try:
        from ..bag.reader import read_run
    except ImportError as err:
        raise AnalysisError(f'cannot read bags: {err}') from None
    try:
        run = read_run(path, sink) if sink else read_run(path)
    except Exception as err:  # noqa: BLE001 - a reader's every failure is one line here
        text = str(err).strip().splitlines()
        reason = text[0] if text else type(err).__name__
        raise AnalysisError(reason if path in reason else f'{path}: cannot read bag: {reason}'
                            ) from None
    if run.steps < 1:
        raise AnalysisError(f'{path}: fewer than two steps recovered'
                            + (f' ({run.problem})' if run.problem else ''))
    return run


def bag_axes(path: str) -> list[str]:
    """The axes of a machine's bag at ``path`` (``['x_axis', ...]``); [] for one axis's.

    Read from its channels, before the first message; [] too if it cannot be read
    (:func:`read_bag` says why).
    """
    names = bag_namespaces(path)
    return names if len(names) > 1 else []


def bag_axis(path: str, axis: str | None) -> str | None:
    """The axis ``--axis`` chooses in the bag at ``path``: None for one axis's bag.

    A machine's bag needs one of its axes; one axis's bag takes no ``--axis`` but its own
    (the last name of its namespace, ``x_axis``), or none.

    Raises
    ------
    AnalysisError
        A machine's bag without ``--axis``: one line naming its axes; with ``--axis``, an
        unreadable bag: why, as :func:`read_bag` says it.
    ParameterError
        ``--axis`` naming no axis of the bag: one line naming the allowed ones.
    """
    from ..model.params import ParameterError
    axes = bag_axes(path)
    if axes and axis is None:
        raise AnalysisError(f'{path}: the bag of a machine of several axes ({", ".join(axes)})'
                            '; choose one: --axis NAME')
    allowed = axes or bag_namespaces(path)
    if axis is not None and not allowed:
        read_bag(path)   # an unreadable bag: its own error, not the --axis value's
    if axis is not None and axis not in allowed:
        raise ParameterError('--axis', axis, f'not an axis of {path} (its axes: '
                             f'{", ".join(allowed)})')
    return axis if axes else None


def bag_namespaces(path: str) -> list[str]:
    """The last names of the axis namespaces of the bag at ``path`` ([] if unreadable)."""
    try:
        from ..bag.reader import BagError, channel_topics, topic_namespaces
    except ImportError:
        return []
    try:
        return [ns.rsplit('/', 1)[-1] for ns in topic_namespaces(channel_topics(path))]
    except (BagError, OSError):
        return []


def bag_rows(path: str) -> int:
    """The steps the bag at ``path`` was meant to hold (1 if that cannot be read)."""
    try:
        from ..bag.reader import BagError, run_length
    except ImportError:
        return 1                                  # read_bag says why
    try:
        return run_length(path) + 1
    except (BagError, OSError, ValueError):
        return 1


@dataclass(frozen=True)
class Analysis:
    """Result of :func:`analyze`: metrics (with ``energy``), bag state, files written."""

    metrics: dict
    complete: bool
    problem: str | None
    out: str
    plots: tuple[str, ...]
    config: str | None
    warning: str | None = None   # the axis did not follow its demand (following_warning)


PLOTS = ('response.png', 'torques.png', 'electrical.png')


def write_plots(view, out: str, title: str, names=PLOTS) -> tuple[str, ...]:
    """``response.png`` (as ``axis-sim run`` writes it), ``torques.png``, ``electrical.png``.

    ``view`` is the run's :class:`~axis_drive_ros.analysis.view.PlotView`; ``names`` the
    three files' names, in that order.
    """
    from .plots import plot_response
    from .plots_more import plot_electrical, plot_torques
    paths = tuple(os.path.join(out, name) for name in names)
    for plot, p in zip((plot_response, plot_torques, plot_electrical), paths):
        plot(view, p, title)
    return paths


def run_document(config: str):
    """The document of a run's ``config``, its program the run's copy beside it.

    None if there is no copy (or the file is not YAML: its loader then says why).

    The copy (``program.nc``, :data:`~..model.interpolator.RUN_PROGRAM`) is what ran; the
    file the config names may have changed or gone since.
    """
    from ..model import yamlfile
    from ..model.interpolator import RUN_PROGRAM
    copy = os.path.join(os.path.dirname(config), RUN_PROGRAM)
    if not os.path.isfile(copy):
        return None
    try:
        with open(config, encoding='utf-8') as f:
            doc = yamlfile.load(yamlfile.read_text(f))
    except Exception:  # noqa: BLE001 - the loader names whatever is wrong with the file
        return None
    for block in doc.values() if isinstance(doc, dict) else ():
        params = block.get('ros__parameters') if isinstance(block, dict) else None
        program = params.get('program') if isinstance(params, dict) else None
        if isinstance(program, dict):
            program['file'] = copy
    return doc


def run_machine(config: str) -> Machine:
    """The machine of a run's ``config`` (:func:`run_document`)."""
    from ..model.machine import parse_parameter_file
    doc = run_document(config)
    try:
        return Machine.from_nested(parse_parameter_file(doc)) if doc else Machine.load(config)
    except Exception:  # noqa: BLE001 - Machine.load names whatever is wrong with the file
        return Machine.load(config)


def run_axes(config: str) -> Axes:
    """The machine of several axes of a run's ``config`` (:func:`run_document`)."""
    doc = run_document(config)
    try:
        return Axes.from_document(doc) if doc else Axes.load(config)
    except Exception:  # noqa: BLE001 - Axes.load names whatever is wrong with the file
        return Axes.load(config)


def program_contour(where: Located, program, axis_paths) -> tuple[dict, str]:
    """Contour metrics of a program's run and its ``path.png`` (:mod:`.contour_run`).

    ``program``: the run's ``interpolator.program`` parameters; ``axis_paths(trace)``:
    program letter -> (demand, actual position) of each axis of the run's Trace.
    """
    from .contour_run import (
        ProgramMissing,
        axis_columns,
        contour_metrics,
        plot_path,
        run_program,
    )
    try:
        name, segments = run_program(os.path.dirname(where.config), program.file)
    except ProgramMissing as err:
        raise AnalysisError(str(err)) from None
    paths = axis_paths(read_bag(where.bag).trace)
    letters = ''.join(a for a in program.machine_axes if a in paths)
    demand, actual = axis_columns(letters, paths)
    path = os.path.join(where.out, 'path.png')
    metrics = contour_metrics(segments, demand, actual, letters)
    metrics['magnification'] = plot_path(segments, actual, path,
                                         f'{os.path.basename(name)}, {where.name}')
    return metrics, path


def demand_and_slide(trace) -> tuple:
    """An axis's demand and slide positions in its run's Trace (m)."""
    return trace['controller.demand_position'], trace['load.slide_position']


def digest_bag(bag: str, machine) -> tuple[RunDigest, object]:
    """The :class:`RunDigest` of the bag at ``bag``, and its ``read_run`` result.

    The plots' bins are sized for the steps the run was meant to hold; a bag cut short
    holds fewer, so it is read a second time with bins for what it holds (else an hour's
    run interrupted after 5 s would be drawn with 12 points).
    """
    digest = RunDigest(machine, bag_rows(bag))
    run = read_bag(bag, digest.add)
    view = PlotView(run.dt, run.steps + 1)
    if view.per_bin != digest.view.per_bin:
        read_bag(bag, view.add)
        digest.view = view
    return digest, run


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
    axes = bag_axes(where.bag)
    if axes or (where.config and is_machine_file(where.config)):
        return analyze_axes(where, axes)
    machine = run_machine(where.config) if where.config else Machine.default()
    digest, run = digest_bag(where.bag, machine)
    metrics = digest.result()
    metrics['complete'] = bool(run.complete)
    title = f'{machine["controller.demand"].profile} demand, {where.name}'
    program = machine['interpolator.program'].file

    def path_plot() -> tuple[str, ...]:
        letter = machine['interpolator.program'].axis
        metrics['contour'], plot = program_contour(
            where, machine['interpolator.program'],
            lambda trace: {letter: demand_and_slide(trace)})
        return (plot,)
    plots = write_plot_files(where.out, {'': (digest.view, title)},
                             ('path.png',) if program else (), path_plot if program else None)
    return Analysis(metrics, bool(run.complete), run.problem, where.out, plots, where.config,
                    following_warning(metrics, machine))


def write_plot_files(out: str, views: dict, more=(), write_more=None) -> tuple[str, ...]:
    """:data:`PLOTS` of each view into ``out``: ``views`` maps a name suffix to (view, title).

    The suffix ``''`` gives ``response.png``, ``'_x_axis'`` ``response_x_axis.png``.
    ``more``: the names of other plots, which ``write_more()`` writes, returning their
    paths.  Only files this program wrote are replaced; on a write error the new ones are
    removed.
    """
    names = {suffix: [name.replace('.png', f'{suffix}.png') for name in PLOTS]
             for suffix in views}
    every = [n for group in names.values() for n in group] + list(more)
    try:
        new = output.prepare_files(out, every, 'plots')
    except OSError as err:
        raise AnalysisError(f'--out {out}: cannot write: {err.strerror}') from None
    except output.OutputRefused as err:
        raise AnalysisError(str(err)) from None
    try:
        plots = tuple(p for suffix, (view, title) in views.items()
                      for p in write_plots(view, out, title, names[suffix]))
        if write_more is not None:
            plots += write_more()
        output.record_files(out, every)
    except OSError as err:
        output.remove_files(out, new)
        raise AnalysisError(f'--out {out}: cannot write: {err.strerror or err}') from None
    return plots


def analyze_axes(where: Located, names) -> Analysis:
    """:func:`analyze` of a machine's run: every axis's metrics (``axes``) and plots.

    The machine is the run's machine file (config.yaml), else every axis of the bag
    (``names``) the default machine.
    """
    axes = run_axes(where.config) if where.config else Axes.from_nested({}, dict.fromkeys(
        names, {}))
    digest = AxesDigest(axes, bag_rows(where.bag))
    run = read_bag(where.bag, digest.add)
    metrics = {'axes': digest.result(), 'complete': bool(run.complete)}
    views = {f'_{axis}': (view, f'{axis}: {axes[axis]["controller.demand"].profile} demand, '
                                f'{where.name}') for axis, view in digest.views().items()}
    program = axes[axes.names[0]]['interpolator.program']

    def path_plot() -> tuple[str, ...]:
        metrics['contour'], plot = program_contour(where, program, lambda trace: {
            axes[axis]['interpolator.program'].axis: demand_and_slide(axis_trace(trace, axis))
            for axis in axes.names})
        return (plot,)
    plots = write_plot_files(where.out, views, ('path.png',) if program.file else (),
                             path_plot if program.file else None)
    warnings = [f'{axis}: {w}' for axis, m in metrics['axes'].items()
                if (w := following_warning(m, axes[axis]))]
    return Analysis(metrics, bool(run.complete), run.problem, where.out, plots, where.config,
                    warnings[0] if warnings else None)
