# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Pure lockstep scheduler: the module graph in one process, on the nodes' schedule."""

from __future__ import annotations

import array
from dataclasses import dataclass

import numpy as np

from .modules import Module, Stepping
from .system import OPTIONAL_NODES, WIRING


def resolve_wiring(modules: list[Module], wiring=WIRING,
                   names=None) -> list[list[tuple[int, int]]]:
    """For each module, where each of its inputs comes from: ``(module index, output index)``.

    ``names``: the modules' names in ``wiring`` (default: each one's ``NAME``; a machine
    of several axes names them per axis, :mod:`~axis_drive_ros.model.axes`).

    Every input must be fed exactly once, from an existing output; an input with a
    default (``Module.DEFAULTS``) whose source module is not in the run gets
    ``(None, default)``; a wire from an optional module not in the run to an input its
    module does not declare is left out.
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
        if sm not in index and dm in index and (
                di in modules[index[dm]].DEFAULTS
                or (sm.rpartition('/')[2] in OPTIONAL_NODES
                    and di not in modules[index[dm]].input_names())):
            continue  # an optional module not in the run, feeding what has a default or
            # what a module in its input's place (a user's, say) does not take
        if sm not in index or so not in modules[index[sm]].output_names():
            raise ValueError(f'wiring: no output {src}')
        if so in modules[index[sm]].FROM_INPUTS:
            raise ValueError(f'wiring: {src} describes its module\'s inputs, it can feed nothing')
        if dm not in index or di not in modules[index[dm]].input_names():
            raise ValueError(f'wiring: no input {dst}')
        if (dm, di) in fed:
            raise ValueError(f'wiring: {dst} fed twice')
        fed.add((dm, di))
        sources[(dm, di)] = (index[sm], modules[index[sm]].output_names().index(so))
    plan = []
    for name, m in zip(names, modules):
        missing = [n for n in m.input_names() if (name, n) not in sources]
        if missing:
            raise ValueError(f'wiring: {name}.{missing[0]} is not fed')
        plan.append([sources[(name, n)] for n in m.input_names()])
    return plan


def steppings(modules: list[Module], plan) -> tuple[list[Stepping], list[list[tuple]]]:
    """Each module's :class:`~.modules.Stepping` for this run, and its inputs' sources.

    A module is told the inputs that keep one value over the run: the defaults of unfed
    ones and the other modules' ``constants``, which may grow as the modules are told (a
    rigid load's spring ports make the drive's step the rigid one): repeated until they
    settle.  The sources are ``plan``'s, for the inputs each module's update takes, a
    constant as ``(None, value)``, a copy as the output it copies.
    """
    def source(i, j, found):
        f = found[i]
        if f.constants or f.copies:
            name = modules[i].output_names()[j]
            if name in f.constants:
                return None, f.constants[name]
            if name in f.copies:
                return i, modules[i].output_index(f.copies[name])
        return i, j
    found = [Stepping(None, None, None, 0, {}) for _ in modules]
    for _ in range(len(modules) + 1):
        given = [[(i, j) if i is None else source(i, j, found) for i, j in sources]
                 for sources in plan]
        told = [m.stepping({n: v for n, (i, v) in zip(m.input_names(), g) if i is None})
                for m, g in zip(modules, given)]
        settled = [(f.constants, f.copies) for f in told] == [(f.constants, f.copies)
                                                               for f in found]
        found = told
        if settled:
            break
    else:
        raise RuntimeError('the modules\' constant outputs do not settle')
    for m, f in zip(modules, found):
        left_out = m.output_names()[len(m.OUTPUTS) - len(f.constants) - len(f.copies):]
        if set(left_out) != {*f.constants, *f.copies} or any(
                (n in m.FROM_INPUTS) != (c in m.FROM_INPUTS) for n, c in f.copies.items()):
            raise ValueError(f'{m.NAME}: the outputs its stepping leaves out are not its last '
                             'ones, or a copy is not stamped as what it copies')
    return found, [g[:f.inputs] for f, g in zip(found, given)]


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
        # What each module's step takes and returns in this run (Module.stepping).
        self.steppings, self.sources = steppings(self.modules, self.plan)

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
        modules, stepping = self.modules, self.steppings
        by_name = dict(zip(self.names, modules))
        states = [s.initial_state() for s in stepping]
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
        ys = [s.output(steps, x) for s, x in zip(stepping, states)]
        for y in ys:
            record.extend(y)
        # The last step's outputs of its inputs: its update, whose state is not used.
        states = [s.update(steps, x, gather(ys, src)) if m.FROM_INPUTS else x
                  for m, s, x, src in zip(modules, stepping, states, self.sources)]
        if sink is None:
            return self._trace(record, 0, states)
        sink(self._trace(record, first, states))
        return None

    def _trace(self, record: array.array, first_step: int, states) -> Trace:
        """The Trace of ``record``'s rows (every output of a step, row after row).

        ``states`` are the modules' states after the last row's update: the outputs of
        its inputs (``Module.FROM_INPUTS``) of each row are read from the row after it.
        The outputs a module's stepping leaves out (``Stepping.constants`` and
        ``copies``) are not in the rows.
        """
        widths = [len(m.OUTPUTS) - len(s.constants) - len(s.copies)
                  for m, s in zip(self.modules, self.steppings)]
        table = np.frombuffer(record, dtype=float).reshape(-1, sum(widths))
        edges = np.cumsum([0] + widths)
        outputs = {key: dict(zip(m.output_names(), table[:, edges[i]:edges[i + 1]].T.copy()))
                   for i, (key, m) in enumerate(zip(self.names, self.modules))}
        for key, m, s, x in zip(self.names, self.modules, self.steppings, states):
            if m.FROM_INPUTS:
                after_last = s.output(first_step + len(table), x)
                for name in m.FROM_INPUTS:
                    if name not in outputs[key]:
                        continue   # left out of the rows
                    column = outputs[key][name]
                    column[:-1] = column[1:]
                    column[-1] = after_last[m.output_index(name)]
        for key, m, s in zip(self.names, self.modules, self.steppings):
            if s.constants or s.copies:   # the left-out outputs, in their declared places
                columns = outputs[key]
                columns.update({n: columns[c].copy() for n, c in s.copies.items()})
                columns.update({n: np.full(len(table), v) for n, v in s.constants.items()})
                outputs[key] = {n: columns[n] for n in m.output_names()}
        return Trace(self.dt, outputs, first_step=first_step)

    def _step_with_changes(self, k, states, keep, changes):
        """Step ``k`` with the generic gather: outputs, retune, update."""
        ys = [s.output(k, x) for s, x in zip(self.steppings, states)]
        for y in ys:
            keep(y)
        for module, component, params in changes:
            module.retune(component, params)
        return [s.update(k, x, gather(ys, src))
                for s, x, src in zip(self.steppings, states, self.sources)]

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
        for i, src in enumerate(self.sources):
            args = ', '.join(f'y{a}[{b}]' if a is not None else repr(float(b))
                             for a, b in src)
            lines.append(f'        x{i} = upd{i}(k, x{i}, ({args}{"," if args else ""}))')
        lines.append('    return [' + ', '.join(f'x{i}' for i in range(n)) + ']')
        env = {f'out{i}': s.output for i, s in enumerate(self.steppings)}
        env.update({f'upd{i}': s.update for i, s in enumerate(self.steppings)})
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
