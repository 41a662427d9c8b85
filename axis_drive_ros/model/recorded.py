# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A module played back from a recording: the other modules re-run against its outputs.

:func:`recorded_module` makes, for any module of the system table, a module with the same
name and ports whose outputs are the recorded ones (``axis-sim replay BAG --as MODULE``).
It takes its inputs, as the module would, and ignores them: the schedule (and in the ROS
modes the lockstep's data dependencies) stays the module's.  Its outputs follow the
module's stamps: a value of an output that describes the step's inputs
(``Module.FROM_INPUTS``) recorded with step ``k`` is what ``output(k + 1, ...)`` returns,
as the live module's would be.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from .modules import Module


class RecordedModule(Module):
    """The outputs of a module, played back a chunk at a time; no state.

    ``chunks`` gives the recorded outputs of consecutive steps from step 0, each chunk a
    ``{name: values}`` of every output, as :class:`~.scheduler.Trace` holds them (row
    ``k``: the value recorded with step ``k``).  ``output(k)`` is asked for ``k`` in
    order, any ``k`` more than once (the last chunk's rows are kept); so a recording of any
    length is held a chunk at a time.
    """

    def __init__(self, chunks: Iterable[dict[str, np.ndarray]]):
        self.chunks = iter(chunks)
        names = self.output_names()
        self.late = np.array([n in self.FROM_INPUTS for n in names])
        self.first, self.rows = 0, []   # output(first + i) is rows[i]
        self.before = None              # the values of the step before the chunk's first
        self.after = None               # the row after the recording's last, once read

    def _next_chunk(self) -> None:
        chunk = next(self.chunks, None)
        self.first += len(self.rows)
        if chunk is None:   # past the last step: its outputs of its inputs come late
            if self.after is None:
                raise IndexError(f'{self.NAME}: no recorded step {self.first}')
            self.rows, self.after = [self.after], None
            return
        names = self.output_names()
        missing = [n for n in names if n not in chunk]
        if missing:
            raise ValueError(f'{self.NAME}.{missing[0]}: not recorded')
        table = np.column_stack([np.asarray(chunk[n], dtype=np.float64) for n in names])
        before = table[0] if self.before is None else self.before
        # Row k holds the recorded step k, and step k - 1 of the outputs of the inputs.
        shifted = np.vstack((before, table[:-1]))
        rows = np.where(self.late, shifted, table)
        self.before = table[-1]
        self.after = tuple(table[-1].tolist())
        self.rows = [tuple(r) for r in rows.tolist()]

    def initial_state(self):
        return ()

    def output(self, k, x):
        while k >= self.first + len(self.rows):
            self._next_chunk()
        return self.rows[k - self.first]

    def update(self, k, x, u):
        return x


def recorded_module(module: type[Module],
                    chunks: Iterable[dict[str, np.ndarray]]) -> RecordedModule:
    """``module``'s recorded outputs (``chunks`` of ``{name: values}``, from step 0) as a module.

    ValueError naming the first output a chunk lacks, once that chunk is read.
    """
    klass = type(f'Recorded{module.__name__}', (RecordedModule,), {
        'NAME': module.NAME, 'INPUTS': module.INPUTS, 'OUTPUTS': module.OUTPUTS,
        'FROM_INPUTS': module.FROM_INPUTS, 'DEFAULTS': module.DEFAULTS})
    return klass(chunks)
