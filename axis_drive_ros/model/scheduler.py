"""Pure lockstep scheduler: the module graph in one process, on the nodes' schedule."""

from __future__ import annotations

import itertools
import operator
from dataclasses import dataclass

import numpy as np

from .modules import WIRING, Module


def resolve_wiring(modules: list[Module], wiring=WIRING) -> list[list[tuple[int, int]]]:
    """For each module, where each of its inputs comes from: ``(module index, output index)``.

    Every input must be fed exactly once, from an existing output.
    """
    index = {m.NAME: i for i, m in enumerate(modules)}
    sources: dict[tuple[str, str], tuple[int, int]] = {}
    for src, dst in wiring:
        sm, so = src.split('.')
        dm, di = dst.split('.')
        if sm not in index or so not in modules[index[sm]].output_names():
            raise ValueError(f'wiring: no output {src}')
        if dm not in index or di not in modules[index[dm]].input_names():
            raise ValueError(f'wiring: no input {dst}')
        if (dm, di) in sources:
            raise ValueError(f'wiring: {dst} fed twice')
        sources[(dm, di)] = (index[sm], modules[index[sm]].output_names().index(so))
    plan = []
    for m in modules:
        missing = [n for n in m.input_names() if (m.NAME, n) not in sources]
        if missing:
            raise ValueError(f'wiring: {m.NAME}.{missing[0]} is not fed')
        plan.append([sources[(m.NAME, n)] for n in m.input_names()])
    return plan


@dataclass
class Trace:
    """Every module output at every step: ``outputs[module][name][k]`` for k = 0..steps."""

    dt: float
    outputs: dict[str, dict[str, np.ndarray]]
    stepping_wall_time: float | None = None  # wall time of the stepping phase, if measured

    @property
    def time(self) -> np.ndarray:
        n = len(next(iter(next(iter(self.outputs.values())).values())))
        return np.arange(n) * self.dt

    def __getitem__(self, dotted: str) -> np.ndarray:
        module, name = dotted.split('.', 1)
        return self.outputs[module][name]


class LockstepScheduler:
    """Advance modules together: each sees the others' outputs of the previous step."""

    def __init__(self, modules: list[Module], dt: float, wiring=WIRING):
        self.modules = list(modules)
        self.dt = dt
        self.plan = resolve_wiring(self.modules, wiring)

    def run(self, steps: int, progress=None, progress_every: int = 1000) -> Trace:
        """Run steps 0..steps; records y[k] of every module for k = 0..steps.

        ``progress(k)`` is called every ``progress_every`` steps.
        """
        modules = self.modules
        outputs = [m.output for m in modules]
        updates = [m.update for m in modules]
        # Inputs are gathered from the concatenation of all outputs of the step.
        offsets = np.cumsum([0] + [len(m.OUTPUTS) for m in modules])
        getters = [operator.itemgetter(*[int(offsets[i] + j) for i, j in src]) if len(src) > 1
                   else (lambda flat, ix=int(offsets[src[0][0]] + src[0][1]): (flat[ix],))
                   for src in self.plan]
        states = [m.initial_state() for m in modules]
        record = []
        keep = record.append
        for k in range(steps + 1):
            ys = [output(k, x) for output, x in zip(outputs, states)]
            keep(ys)
            if k == steps:
                break
            flat = tuple(itertools.chain.from_iterable(ys))
            states = [update(k, x, get(flat)) for update, x, get in zip(updates, states, getters)]
            if progress is not None and (k + 1) % progress_every == 0:
                progress(k + 1)
        if progress is not None:
            progress(steps)
        return Trace(self.dt, {m.NAME: dict(zip(m.output_names(),
                                                np.array([r[i] for r in record], dtype=float).T))
                               for i, m in enumerate(modules)})


def simulate(machine, steps: int | None = None, progress=None) -> Trace:
    """Run a :class:`~axis_drive_ros.model.machine.Machine` with the pure scheduler."""
    modules = machine.build_modules()
    sched = LockstepScheduler(list(modules), machine.run.exchange_period)
    return sched.run(machine.run.steps if steps is None else steps, progress)
