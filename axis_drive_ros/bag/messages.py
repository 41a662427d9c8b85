# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The messages of a step built from values, exactly as the nodes build them.

Pure mode has no nodes, so its bag is written from the Trace with the hosts' and the
clock's own serialization (:mod:`axis_drive_ros.nodes.wire`): the payloads are the bytes
the nodes publish.
"""

from __future__ import annotations

from ..model.scheduler import Trace
from ..nodes.lockstep import step_nanoseconds
from ..nodes.topics import MODULES, codecs, stamp_of
from ..nodes.wire import JointStateWire, clock_bytes
from .definitions import bag_topics
from .writer import DEFAULT_CHUNK_STEPS, BagWriter


def clock_message(k: int, dt_ns: int) -> bytes:
    """The serialized /clock message announcing step ``k`` (what the lockstep clock sends)."""
    return clock_bytes(*stamp_of(k, dt_ns))


class TraceMessages:
    """Serialized messages of every step of a Trace, in :func:`bag_topics` order."""

    def __init__(self, trace: Trace):
        self.dt_ns = step_nanoseconds(trace.dt)
        self.steps = len(trace.time)
        self.encoders = []
        for module in MODULES:
            for codec in codecs(module):
                columns = [trace.outputs[module][s].tolist() for s in codec.signals]
                self.encoders.append((JointStateWire(codec), list(zip(*columns))))

    def step(self, k: int) -> list[bytes]:
        sec, nanosec = stamp_of(k, self.dt_ns)
        return [clock_message(k, self.dt_ns)] + [wire.encode(sec, nanosec, rows[k])
                                                 for wire, rows in self.encoders]


def write_trace(trace: Trace, path: str, namespace: str = '/x_axis', compression: str = 'zstd',
                chunk_steps: int = DEFAULT_CHUNK_STEPS) -> str:
    """Write ``trace`` as the bag a recorder would have written; return the bag directory."""
    messages = TraceMessages(trace)
    writer = BagWriter(path, bag_topics(namespace), messages.dt_ns, messages.steps - 1,
                       compression, chunk_steps)
    try:
        for k in range(messages.steps):
            writer.write_step(k, messages.step(k))
    except BaseException:
        writer.close('writing failed')
        raise
    return writer.close()
