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

import numpy as np

from .modules import Module


class RecordedModule(Module):
    """The outputs of a module over steps 0..``steps``, played back; no state.

    ``columns`` maps every output name to its recorded values, row ``k`` the value
    recorded with step ``k`` (as a :class:`~.scheduler.Trace` holds them).
    """

    def __init__(self, columns: dict[str, np.ndarray]):
        names = self.output_names()
        missing = [n for n in names if n not in columns]
        if missing:
            raise ValueError(f'{self.NAME}.{missing[0]}: not recorded')
        lengths = {len(columns[n]) for n in names}
        if len(lengths) != 1:
            raise ValueError(f'{self.NAME}: recorded signals of different lengths')
        self.steps = lengths.pop() - 1
        # Row k of the table is what output(k, x) returns: the outputs of the step's
        # inputs come one row late (row 0 is never read for them: the next row replaces it).
        late = [n in self.FROM_INPUTS for n in names]
        table = np.column_stack([np.concatenate(([c[0]], c)) if shift else
                                 np.concatenate((c, [c[-1]]))
                                 for c, shift in zip((columns[n] for n in names), late)])
        self.table = table

    def initial_state(self):
        return ()

    def output(self, k, x):
        return tuple(self.table[k].tolist())

    def update(self, k, x, u):
        return x


def recorded_module(module: type[Module], columns: dict[str, np.ndarray]) -> RecordedModule:
    """``module``'s recorded outputs ``columns`` (name -> values of steps 0..N) as a module.

    ValueError naming the first output ``columns`` lacks.
    """
    klass = type(f'Recorded{module.__name__}', (RecordedModule,), {
        'NAME': module.NAME, 'INPUTS': module.INPUTS, 'OUTPUTS': module.OUTPUTS,
        'FROM_INPUTS': module.FROM_INPUTS, 'DEFAULTS': module.DEFAULTS})
    return klass(columns)
