# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The messages of a step built from values, exactly as the nodes build them.

Pure mode has no nodes, so its bag is written from the Trace (whole, or a chunk at a time
as the scheduler produces it: :class:`TraceBag`) with the hosts' and the clock's own
serialization (:mod:`axis_drive_ros.interface.wire`): the payloads are the bytes the nodes
publish.
"""

from __future__ import annotations

import struct

from ..interface.cdr import JOINT_STATE, layout, structure
from ..interface.stamps import stamp_of, step_nanoseconds
from ..interface.topics import FIELDS, MODULES, OPTIONAL_MODULES, TopicCodec, codec_by_topic, codecs
from ..interface.urdf import SLIDE_SIGNALS, SLIDE_TOPIC, MachineState, machine_urdf
from ..interface.wire import JointStateWire, clock_bytes, picker, string_bytes, wire_for
from ..model.axes import split_name, trace_axes
from ..model.machine import Machine
from ..model.scheduler import Trace
from .definitions import bag_topics, full_name, machine_state_topics, machine_topics
from .writer import DEFAULT_CHUNK_STEPS, BagWriter


def clock_message(k: int, dt_ns: int) -> bytes:
    """The serialized /clock message announcing step ``k`` (what the lockstep clock sends)."""
    return clock_bytes(*stamp_of(k, dt_ns))


def recorded_modules(trace: Trace) -> list[str]:
    """The modules whose topics the bag of ``trace`` holds (the optional ones last).

    A machine of several axes: axis after axis, each axis's modules in that order
    (``x_axis/controller``, ..., ``y_axis/controller``, ...; :mod:`~..model.axes`).
    """
    axes = trace_axes(trace)
    if not axes:
        return [*MODULES, *(m for m in OPTIONAL_MODULES if m in trace.outputs)]
    return [f'{axis}/{m}' for axis in axes for m in (*MODULES, *OPTIONAL_MODULES)
            if f'{axis}/{m}' in trace.outputs]


def recorded_axes(trace: Trace) -> dict[str, tuple[str, ...]]:
    """Axis -> its optional modules, of a Trace of several axes (:func:`machine_topics`)."""
    out: dict[str, tuple[str, ...]] = {axis: () for axis in trace_axes(trace)}
    for name in recorded_modules(trace) if out else ():
        axis, module = split_name(name)
        if module in OPTIONAL_MODULES:
            out[axis] += (module,)
    return out


class TraceMessages:
    """Serialized messages of every step of a Trace (or chunk), in :func:`bag_topics` order."""

    def __init__(self, trace: Trace):
        self.dt_ns = step_nanoseconds(trace.dt)
        self.first = trace.first_step
        self.steps = len(trace)
        self.encoders = []
        for module in recorded_modules(trace):
            for codec in codecs(split_name(module)[1]):
                columns = [trace.outputs[module][s].tolist() for s in codec.signals]
                self.encoders.append((wire_for(codec), list(zip(*columns))))

    def step(self, k: int) -> list[bytes]:
        """The messages of step ``k`` (a step of this Trace)."""
        sec, nanosec = stamp_of(k, self.dt_ns)
        i = k - self.first
        return [clock_message(k, self.dt_ns)] + [wire.encode(sec, nanosec, rows[i])
                                                 for wire, rows in self.encoders]


class SlideReader:
    """The stamp and :data:`SLIDE_SIGNALS` of an axis's ``load/torques`` message.

    A message in the form the hosts publish is read with one struct call that skips every
    other value; any other form through the general decoder, with the same result.
    """

    def __init__(self, codec: TopicCodec):
        wire = JointStateWire(codec)
        self.decode = wire.decode
        wanted = [codec.signals.index(s) for s in SLIDE_SIGNALS]
        self.slide = picker(wanted)
        template = wire.encode(0, 0, [0.0] * len(codec.signals))
        _, arrays = layout(JOINT_STATE, template)   # position, velocity, effort
        # (offset, format, what) of each field read: the structure bytes, stamp, values.
        fields = [(a, f'{b - a}s', 'constant') for a, b in structure(JOINT_STATE, template)]
        fields.append((4, 'iI', 'stamp'))
        fields += [(arrays[FIELDS.index(codec.fields[i])][0] + 8 * i, 'd', 'value')
                   for i in wanted]
        fmt, at, kinds = ['<'], 0, []
        for offset, code, kind in sorted(fields):
            fmt.append(f'{offset - at}x{code}' if offset > at else code)
            at = offset + struct.calcsize('<' + code)
            kinds += ['sec', 'nanosec'] if kind == 'stamp' else [kind]
        fmt.append(f'{len(template) - at}x' if len(template) > at else '')
        self.struct = struct.Struct(''.join(fmt))
        self.constants = picker([i for i, kind in enumerate(kinds) if kind == 'constant'])
        self.expected = self.constants(self.struct.unpack(template))
        self.stamp_and_values = picker([kinds.index('sec'), kinds.index('nanosec')] + [
            i for i, kind in enumerate(kinds) if kind == 'value'])

    def read(self, data: bytes) -> tuple[int, int, tuple[float, ...]]:
        """(sec, nanosec, the slide's values); ValueError if it is not this topic's message."""
        if len(data) == self.struct.size:
            fields = self.struct.unpack(data)
            if self.constants(fields) == self.expected:
                sec, nanosec, *values = self.stamp_and_values(fields)
                return sec, nanosec, tuple(values)
        sec, nanosec, values = self.decode(data)
        return sec, nanosec, self.slide(values)


class MachineMessages:
    """The machine's messages of a step (:data:`~.definitions.MACHINE_STATE_TOPICS`).

    ``topics``: the names of the step's messages (:func:`bag_topics`, every axis's);
    ``namespaces``: the axes', in the joints' order; ``description``: the machine's URDF
    (:func:`~axis_drive_ros.interface.urdf.machine_urdf`).  :meth:`step` reads each axis's
    slide from its ``load/torques`` message and gives ``/joint_states`` and ``/tf`` stamped
    as that message (t_k), and ``/robot_description`` at step 0.  The recorder and the
    pure run both write a step's messages followed by these: the same bytes.
    """

    def __init__(self, topics, namespaces, description: str):
        names = list(topics)
        self.sources = [names.index(full_name(ns, SLIDE_TOPIC)) for ns in namespaces]
        self.read = SlideReader(codec_by_topic()[SLIDE_TOPIC]).read
        self.state = MachineState(namespaces)
        self.description = string_bytes(description)

    def step(self, k: int, payloads) -> list[bytes | None]:
        """/joint_states, /tf and (step 0 only, else None) /robot_description of step ``k``."""
        slides = []
        for i in self.sources:
            sec, nanosec, slide = self.read(payloads[i])
            slides.append(slide)
        return [*self.state.messages(sec, nanosec, slides), None if k else self.description]


class TraceBag:
    """A bag written from a run streamed a chunk at a time, as a recorder would write it.

    ``add(chunk)`` for each consecutive Trace chunk, then :meth:`close`; any failure in
    between closes the bag as cut short and re-raises.
    """

    def __init__(self, path: str, dt: float, final_step: int, namespace: str = '/x_axis',
                 compression: str = 'zstd', chunk_steps: int = DEFAULT_CHUNK_STEPS,
                 optional=(), axes=None, machine: Machine | None = None,
                 machines: dict[str, Machine] | None = None):
        """The bag of one axis's run, or with ``axes`` of a machine's.

        ``axes``: axis -> its optional modules (``namespace`` and ``optional`` unused).
        ``machine`` (one axis) or ``machines`` (axis -> its Machine): the parameters of
        the URDF on ``/robot_description`` (default: the default axis's).
        """
        topics = machine_topics(axes) if axes else bag_topics(namespace, optional)
        described = ([(f'/{axis}', (machines or {}).get(axis) or Machine.default())
                      for axis in axes] if axes else [(namespace, machine or Machine.default())])
        self.machine = MachineMessages([t.name for t in topics], [ns for ns, _ in described],
                                       machine_urdf(described))
        self.writer = BagWriter(path, topics + machine_state_topics(), step_nanoseconds(dt),
                                final_step, compression, chunk_steps)

    def add(self, chunk: Trace) -> None:
        messages = TraceMessages(chunk)
        try:
            for k in range(messages.first, messages.first + messages.steps):
                payloads = messages.step(k)
                self.writer.write_step(k, payloads + self.machine.step(k, payloads))
        except BaseException:
            self.abort('writing failed')
            raise

    def close(self) -> str:
        return self.writer.close()

    def abort(self, reason: str) -> None:
        """Close the bag as ended early for ``reason`` (nothing if it is closed already)."""
        self.writer.close(reason)


def write_trace(trace: Trace, path: str, namespace: str = '/x_axis', compression: str = 'zstd',
                chunk_steps: int = DEFAULT_CHUNK_STEPS, machine: Machine | None = None,
                machines: dict[str, Machine] | None = None) -> str:
    """Write ``trace`` as the bag a recorder would have written; return the bag directory.

    ``machine`` (one axis) or ``machines`` (axis -> Machine, a machine's trace): the
    parameters ``trace`` was run with, for the URDF (default: the default axis's).
    """
    axes = recorded_axes(trace)
    bag = TraceBag(path, trace.dt, trace.first_step + len(trace) - 1, namespace, compression,
                   chunk_steps, () if axes else recorded_modules(trace)[len(MODULES):], axes,
                   machine, machines)
    bag.add(trace)
    return bag.close()
