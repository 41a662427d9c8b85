# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Pure lockstep scheduler: the module graph in one process, on the nodes' schedule."""

from __future__ import annotations

import array
from dataclasses import dataclass

import numpy as np

from .modules import Module
from .system import WIRING


def resolve_wiring(modules: list[Module], wiring=WIRING,
                   names=None) -> list[list[tuple[int, int]]]:
    """For each module, where each of its inputs comes from: ``(module index, output index)``.

    ``names``: the modules' names in ``wiring`` (default: each one's ``NAME``; a machine
    of several axes names them per axis, :mod:`~axis_drive_ros.model.axes`).

    Every input must be fed exactly once, from an existing output; an input with a
    default (``Module.DEFAULTS``) whose source module is not in the run gets
    ``(None, default)``, and one fed by a constant output (``Module.constant_outputs``)
    ``(None, value)``.
    """
    names = [m.NAME for m in modules] if names is None else list(names)
    index = {name: i for i, name in enumerate(names)}
    sources: dict[tuple[str, str], tuple[int | None, float]] = {}
    fed = set()
    for name, m in zip(names, modules):
        sources.update({(name, n): (None, v) for n, v in m.DEFAULTS.items()})
    for src, dst in wiring:
        sm, so = src.split('.')
        dm, di = dst.split('.')
        if sm not in index and dm in index and di in modules[index[dm]].DEFAULTS:
            continue
        if sm not in index or so not in modules[index[sm]].output_names():
            raise ValueError(f'wiring: no output {src}')
        if so in modules[index[sm]].FROM_INPUTS:
            raise ValueError(f'wiring: {src} describes its module\'s inputs, it can feed nothing')
        if dm not in index or di not in modules[index[dm]].input_names():
            raise ValueError(f'wiring: no input {dst}')
        if (dm, di) in fed:
            raise ValueError(f'wiring: {dst} fed twice')
        fed.add((dm, di))
        constants = modules[index[sm]].constant_outputs()
        sources[(dm, di)] = ((None, constants[so]) if so in constants else
                             (index[sm], modules[index[sm]].output_names().index(so)))
    plan = []
    for name, m in zip(names, modules):
        missing = [n for n in m.input_names() if (name, n) not in sources]
        if missing:
            raise ValueError(f'wiring: {name}.{missing[0]} is not fed')
        plan.append([sources[(name, n)] for n in m.input_names()])
    return plan


def gather(ys, sources) -> tuple:
    """A module's inputs from the outputs ``ys`` of every module (see resolve_wiring)."""
    return tuple(ys[i][j] if i is not None else j for i, j in sources)


@dataclass
class Trace:
    """Module outputs of consecutive steps: ``outputs[module][name][i]`` is step first_step + i.

    Every value describes the instant of its step, ``t = k dt``: the outputs a module
    computes from the step's inputs (``Module.FROM_INPUTS``) included.

    A whole run has ``first_step`` 0 and rows for k = 0..steps; a chunk of a run streamed
    in pieces (:meth:`LockstepScheduler.run` with ``sink``) starts at its first step.
    """

    dt: float
    outputs: dict[str, dict[str, np.ndarray]]
    stepping_wall_time: float | None = None  # wall time of the stepping phase, if measured
    first_step: int = 0

    def __len__(self) -> int:
        return len(next(iter(next(iter(self.outputs.values())).values())))

    @property
    def steps(self) -> np.ndarray:
        """The step number of every row."""
        return self.first_step + np.arange(len(self))

    @property
    def time(self) -> np.ndarray:
        return self.steps * self.dt

    def __getitem__(self, dotted: str) -> np.ndarray:
        module, name = dotted.split('.', 1)
        return self.outputs[module][name]


class LockstepScheduler:
    """Advance modules together: each sees the others' outputs of the previous step."""

    def __init__(self, modules: list[Module], dt: float, wiring=WIRING, names=None):
        """``names``: the modules' names in ``wiring`` and the Trace (default: their NAME)."""
        self.modules = list(modules)
        self.dt = dt
        self.names = [m.NAME for m in self.modules] if names is None else list(names)
        self.plan = resolve_wiring(self.modules, wiring, self.names)

    def run(self, steps: int, progress=None, progress_every: int = 1000,
            changes=(), sink=None) -> Trace | None:
        """Run steps 0..steps; records y[k] of every module for k = 0..steps.

        ``progress(k)`` is called every ``progress_every`` steps.  ``changes`` is a
        sequence of ``(step, module, component, params)``: the module is retuned after
        publishing ``y[step]`` and before its update of ``step``, so ``y[step + 1]`` is
        the first output affected (what a ROS node does with a parameter set between
        two steps).  Without ``sink`` the whole run is returned as one Trace; with it,
        ``sink(chunk)`` gets the run as consecutive Traces of at most ``progress_every``
        steps (and of the steps around each change), and nothing is kept or returned.
        """
        modules = self.modules
        by_name = dict(zip(self.names, modules))
        states = [m.initial_state() for m in modules]
        record = array.array('d')  # every output of every step, row after row
        loop = self._compiled_loop()
        # Each change splits the loop: outputs of its step, retune, then that step's update.
        at = {}
        for step, module, component, params in changes:
            if 0 <= step < steps:
                at.setdefault(step, []).append((by_name[module], component, params))
        cuts = sorted(set(at) | set(range(0, steps, progress_every)) | {steps})
        start = first = 0              # record holds the steps first..start-1
        for stop in cuts:
            states = loop(start, stop, states, record.extend)
            start = stop
            if stop in at:
                states = self._step_with_changes(stop, states, record.extend, at[stop])
                start = stop + 1
            if sink is not None and start > first:
                sink(self._trace(record, first, states))
                del record[:]
                first = start
            if progress is not None:
                progress(start)
        ys = [m.output(steps, x) for m, x in zip(modules, states)]
        for y in ys:
            record.extend(y)
        # The last step's outputs of its inputs: its update, whose state is not used.
        states = [m.update(steps, x, gather(ys, src)) if m.FROM_INPUTS else x
                  for m, x, src in zip(modules, states, self.plan)]
        if sink is None:
            return self._trace(record, 0, states)
        sink(self._trace(record, first, states))
        return None

    def _trace(self, record: array.array, first_step: int, states) -> Trace:
        """The Trace of ``record``'s rows (every output of a step, row after row).

        ``states`` are the modules' states after the last row's update: the outputs of
        its inputs (``Module.FROM_INPUTS``) of each row are read from the row after it.
        """
        widths = [len(m.OUTPUTS) for m in self.modules]
        table = np.frombuffer(record, dtype=float).reshape(-1, sum(widths))
        edges = np.cumsum([0] + widths)
        outputs = {key: dict(zip(m.output_names(), table[:, edges[i]:edges[i + 1]].T.copy()))
                   for i, (key, m) in enumerate(zip(self.names, self.modules))}
        for key, m, x in zip(self.names, self.modules, states):
            if m.FROM_INPUTS:
                after_last = m.output(first_step + len(table), x)
                for name in m.FROM_INPUTS:
                    column = outputs[key][name]
                    column[:-1] = column[1:]
                    column[-1] = after_last[m.output_index(name)]
        return Trace(self.dt, outputs, first_step=first_step)

    def _step_with_changes(self, k, states, keep, changes):
        """Step ``k`` with the generic gather: outputs, retune, update."""
        ys = [m.output(k, x) for m, x in zip(self.modules, states)]
        for y in ys:
            keep(y)
        for module, component, params in changes:
            module.retune(component, params)
        return [m.update(k, x, gather(ys, src))
                for m, x, src in zip(self.modules, states, self.plan)]

    def _compiled_loop(self):
        """The step loop with the wiring written out, generated from the wiring plan.

        A generic loop spends more time gathering inputs than the physics takes; the
        generated one indexes each wired output directly.  Same arithmetic, same order.
        Loops without ``exec`` (the outputs joined into one row, each module's inputs
        picked by an ``operator.itemgetter``; by index or ``zip`` over the modules) took
        5-11 % more CPU time per default-run step (December 2026, best of 25 interleaved
        rounds), so the loop stays generated.
        """
        n = len(self.modules)
        lines = ['def loop(start, stop, states, keep):',
                 '    ' + ', '.join(f'x{i}' for i in range(n)) + (',' if n == 1 else '')
                 + ' = states',
                 '    for k in range(start, stop):']
        lines += [f'        y{i} = out{i}(k, x{i})' for i in range(n)]
        lines += [f'        keep(y{i})' for i in range(n)]
        for i, src in enumerate(self.plan):
            args = ', '.join(f'y{a}[{b}]' if a is not None else repr(float(b))
                             for a, b in src)
            lines.append(f'        x{i} = upd{i}(k, x{i}, ({args}{"," if args else ""}))')
        lines.append('    return [' + ', '.join(f'x{i}' for i in range(n)) + ']')
        env = {f'out{i}': m.output for i, m in enumerate(self.modules)}
        env.update({f'upd{i}': m.update for i, m in enumerate(self.modules)})
        exec('\n'.join(lines), env)  # noqa: S102 - code generated from our own wiring plan
        return env['loop']


def simulate(machine, steps: int | None = None, progress=None, changes=(),
             sink=None, replaced=()) -> Trace | None:
    """Run a :class:`~axis_drive_ros.model.machine.Machine` with the pure scheduler.

    ``changes``: ``(step, 'section.component.name', value)`` parameter changes, each
    applied between steps ``step`` and ``step + 1`` (see :meth:`LockstepScheduler.run`).
    Returns the whole run's Trace; with ``sink``, hands it over a chunk at a time
    instead (bounded memory for a run of any length) and returns None.  ``replaced``:
    modules run in place of the machine's of the same name (a recording played back).
    """
    instead = {m.NAME: m for m in replaced}
    modules = [instead.get(m.NAME, m)
               for m in (*machine.build_modules(), *machine.build_optional())]
    sched = LockstepScheduler(modules, machine.run.exchange_period)
    resolved = []
    current = {}
    for step, key, value in sorted(changes, key=lambda c: c[0]):
        section, component, name = key.split('.')
        params = current.get((section, component), machine[f'{section}.{component}'])
        params = params.replace(**{name: value})
        current[(section, component)] = params
        resolved.append((step, section, component, params))
    return sched.run(machine.run.steps if steps is None else steps, progress,
                     changes=resolved, sink=sink)
