# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A module's recorded outputs as a lockstep participant: the others re-run against a bag.

``replay BAG --as MODULE`` (and ``axis-sim replay BAG --as MODULE`` in the ROS modes)
starts this node in place of the module's host, under the module's name: a
:class:`~.participant.Participant` hosting the module's recording
(:func:`~axis_drive_ros.model.recorded.recorded_module`), with the module's inputs and
outputs, so it steps on the module's schedule and every other node (a stock host or a
user's) runs against the recorded signals.  The run's settings come from its parameters
file, as for any participant; its length and exchange period must be the bag's.
"""

from __future__ import annotations

from rclpy.node import Node

from ..bag.reader import BagError, stream_outputs
from ..interface.stamps import step_nanoseconds
from ..interface.topics import MODULES
from ..model.recorded import recorded_module
from .host import lockstep_ports
from .participant import Participant, main, run_settings


def recorded_law(module: str, bag: str, run, axis: str | None = None):
    """The recording of ``module`` in ``bag`` as a law; ValueError, one line, if unusable.

    ``run``: the run's settings, whose time grid the bag's must be; ``axis``: the axis of a
    machine's bag whose recording plays.  The bag is not read
    through first (``axis-sim replay --as`` has done that): a long bag would keep the node
    from the start barrier.
    """
    if module not in MODULES:
        raise ValueError(f'--as {module}: not a module (one of {", ".join(MODULES)})')
    try:
        dt, final_step, chunks = stream_outputs(bag, module, axis)
    except BagError as err:
        raise ValueError(str(err)) from None
    dt_ns = step_nanoseconds(run.exchange_period)
    if step_nanoseconds(dt) != dt_ns or final_step != run.steps:
        raise ValueError(f'{bag}: steps 0..{final_step} of {dt:g} s, the run steps '
                         f'0..{run.steps} of {run.exchange_period:g} s')
    return recorded_module(MODULES[module], chunks)


def join(node: Node, module: str, bag: str, axis: str | None = None) -> Participant:
    """``node``'s participant playing ``module``'s outputs recorded in ``bag`` (``axis``'s)."""
    law = recorded_law(module, bag, run_settings(node), axis)
    inputs, outputs, of_inputs = lockstep_ports(module)
    return Participant(node, law, inputs, outputs, of_inputs=of_inputs)


class RecordedHost(Node):
    """The node named ``module`` playing that module's outputs recorded in ``bag``."""

    def __init__(self, module: str, bag: str, axis: str | None = None, **kwargs):
        super().__init__(module, **kwargs)
        self.lockstep = join(self, module, bag, axis)
        self.finished = self.lockstep.finished

    @property
    def error(self) -> str | None:
        return self.lockstep.error

    def awaited_readers(self) -> dict:
        return self.lockstep.awaited_readers()


def play(module: str, bag: str, args=None, axis: str | None = None) -> int:
    """Run the node to the end of the run (see :func:`.participant.main`): its status."""
    return main(module, lambda node: join(node, module, bag, axis), args)
