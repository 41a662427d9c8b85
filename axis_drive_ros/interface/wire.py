# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The lockstep topics' messages as serialized bytes, packed and unpacked with one struct call.

A topic's JointState always has the same shape (the same names, arrays of ``len(name)``),
so from one step to the next its CDR bytes differ only in the stamp and the float64
values.  The hosts, the clock and the recorder publish and take those bytes (``raw=True``)
instead of building Python messages for rclpy to convert: that conversion was the largest
cost of a lockstep step (bench/lockstep.py measures both).  The bytes are rclpy's own
serialization with the padding zeroed (see :mod:`axis_drive_ros.interface.cdr`), which is
what the bag stores.  A message in any other form (another publisher's padding, other
names, big-endian) is read by the general CDR reader, so nothing a standard publisher sends
is lost.  Pure Python: the pure run and the bag use the same bytes without ROS installed.
"""

from __future__ import annotations

import operator
import struct

from .cdr import (
    CLOCK,
    HEADER,
    JOINT_STATE,
    LITTLE_ENDIAN,
    STRING,
    WRENCH_STAMPED,
    deserialize,
    layout,
    serialize,
)
from .topics import CUTTING_FRAME, FIELDS, NAN, TopicCodec, message_type

STAMP = slice(4, 12)
"""Bytes of ``header.stamp`` (or ``clock``) in a serialized message: int32 sec, uint32 ns."""


_NAN_BYTES = struct.pack('<d', NAN)
"""A NaN slot of a JointState's array as encoded (what packing the NaN gives)."""


class JointStateWire:
    """Serialized JointState of one topic: ``encode`` values, ``decode`` bytes.

    ``encode(sec, nanosec, values)``: the serialized message stamped (sec, nanosec),
    ``values`` in ``signals`` order (a compiled function, see :meth:`encoder`).
    """

    def __init__(self, codec: TopicCodec):
        self.codec = codec
        n = len(codec.signals)
        arrays = codec.arrays([0.0] * n)
        template = serialize(JOINT_STATE, [(0, 0), '', codec.signals,
                                           *(arrays[f] for f in FIELDS)])
        _, arrays = layout(JOINT_STATE, template)
        # The message as constant chunks around the stamp and the three value arrays.
        cuts = [(STAMP.start, STAMP.stop)] + arrays
        edges = [0] + [x for cut in cuts for x in cut] + [len(template)]
        chunks = [template[a:b] for a, b in zip(edges[::2], edges[1::2])]
        # The message as struct arguments: chunk 0, sec, nanosec, then for each value array
        # its leading chunk and its n values, then the last chunk.
        constants = [0] + [3 + j * (n + 1) for j in range(len(chunks) - 1)]
        slots = [constants[1] + 1 + FIELDS.index(f) * (n + 1) + i
                 for i, f in enumerate(codec.fields)]
        self.expected = tuple(chunks)
        # The same message with the values skipped: the stamp and the constant chunks alone.
        self.frame = struct.Struct(f'<{len(chunks[0])}siI' + ''.join(
            f'{len(c)}s{8 * n}x' for c in chunks[1:-1]) + f'{len(chunks[-1])}s')
        # decode() reads the constant chunks, the stamp and each signal's own slot: the
        # other slots (NaN as sent) are skipped, never made into floats.
        own = {FIELDS.index(f) * n + i for i, f in enumerate(codec.fields)}
        self.reader = struct.Struct(f'<{len(chunks[0])}siI' + ''.join(
            f'{len(c)}s' + ''.join('d' if j * n + i in own else '8x' for i in range(n))
            for j, c in enumerate(chunks[1:-1])) + f'{len(chunks[-1])}s')
        read = [j * n + i for j in range(len(FIELDS)) for i in range(n) if j * n + i in own]
        read_constants = [0] + [3 + j + sum(1 for r in read if r < j * n)
                                for j in range(len(chunks) - 1)]
        self.read_constants_of = picker(read_constants)
        self.read_values_of = picker([
            read_constants[1 + FIELDS.index(f)] + 1 + sum(
                1 for r in read if FIELDS.index(f) * n <= r < FIELDS.index(f) * n + i)
            for i, f in enumerate(codec.fields)])
        # The message as pieces in order: constant bytes (the chunks, and the NaN of the
        # other signals' slots of each array), 'sec', 'nanosec', or a signal's value (an
        # int: its index in signals).  Adjacent constants make one piece.
        pieces: list = [chunks[0], 'sec', 'nanosec']
        slot_of = dict(zip(slots, range(n)))
        for j, chunk in enumerate(chunks[1:-1]):
            pieces.append(chunk)
            pieces += [slot_of.get(constants[1 + j] + 1 + i, _NAN_BYTES) for i in range(n)]
        pieces.append(chunks[-1])
        self.pieces = []
        for piece in pieces:
            if isinstance(piece, bytes) and self.pieces and isinstance(self.pieces[-1], bytes):
                self.pieces[-1] += piece
            else:
                self.pieces.append(piece)
        self.writer = struct.Struct('<' + ''.join(
            f'{len(p)}s' if isinstance(p, bytes) else {'sec': 'i', 'nanosec': 'I'}.get(p, 'd')
            for p in self.pieces))
        self.encode = self.encoder(range(n))

    def encoder(self, indices):
        """``encode`` of ``values[indices[i]]`` as signal i: (sec, nanosec, values) -> bytes.

        Compiled once into one struct call on constant subscripts (no list of the
        arguments, no gathering call): a host encodes each topic straight from all its
        outputs.  :meth:`encode` is ``encoder(range(len(signals)))``.
        """
        indices = [int(i) for i in indices]
        scope, terms = {'pack': self.writer.pack}, []
        for j, piece in enumerate(self.pieces):
            if isinstance(piece, bytes):
                scope[f'constant{j}'] = piece
                terms.append(f'constant{j}')
            else:
                terms.append(piece if isinstance(piece, str) else f'values[{indices[piece]}]')
        return eval(f'lambda sec, nanosec, values: pack({", ".join(terms)})', scope)

    def stamp(self, data: bytes) -> tuple[int, int]:
        """(sec, nanosec) alone; ValueError if it is not this topic's message.

        What :meth:`decode` accepts, without making the values (the clock reads a stamp
        from every host's last topic at every step).
        """
        if len(data) == self.frame.size:
            head, sec, nanosec, *rest = self.frame.unpack(data)
            if head == self.expected[0] and tuple(rest) == self.expected[1:]:
                return sec, nanosec
        return self.decode(data)[:2]

    def decode(self, data: bytes) -> tuple[int, int, tuple[float, ...]]:
        """(sec, nanosec, values in ``signals`` order); ValueError if it is not this topic's."""
        if len(data) == self.reader.size:
            fields = self.reader.unpack(data)
            if self.read_constants_of(fields) == self.expected:
                return fields[1], fields[2], self.read_values_of(fields)
        (sec, nanosec), _, names, *arrays = deserialize(JOINT_STATE, data)
        return sec, nanosec, self.codec.values(names, dict(zip(FIELDS, arrays)))


class WrenchWire:
    """Serialized geometry_msgs/WrenchStamped of one topic: its one signal in ``force.x``.

    Frame :data:`~.topics.CUTTING_FRAME`, every other component zero.  Any publisher's
    form is read (the general CDR reader: one message a step).
    """

    def __init__(self, codec: TopicCodec):
        if len(codec.signals) != 1:
            raise ValueError(f'{codec.topic}: a WrenchStamped carries one signal')
        self.codec = codec

    def encode(self, sec: int, nanosec: int, values) -> bytes:
        (force,) = values
        return serialize(WRENCH_STAMPED, [(sec, nanosec), CUTTING_FRAME, force, *(0.0,) * 5])

    def encoder(self, indices):
        """``encode`` of ``values[indices[0]]``, as :meth:`JointStateWire.encoder`."""
        pick = picker(indices)
        return lambda sec, nanosec, values: self.encode(sec, nanosec, pick(values))

    def stamp(self, data: bytes) -> tuple[int, int]:
        return self.decode(data)[:2]

    def decode(self, data: bytes) -> tuple[int, int, tuple[float, ...]]:
        """(sec, nanosec, (force.x,)); ValueError if it is not a WrenchStamped."""
        (sec, nanosec), _, force, *_ = deserialize(WRENCH_STAMPED, data)
        return sec, nanosec, (force,)


class JointStatesWire:
    """Serialized JointState of named joints, each with a position, a velocity and an effort.

    The standard use of the message (``/joint_states``), where a topic's JointState
    (:class:`JointStateWire`) carries one signal per name in one of the arrays.
    """

    def __init__(self, joints):
        n = len(joints)
        if not n:
            raise ValueError('a JointState of no joints')
        template = serialize(JOINT_STATE, [(0, 0), '', list(joints), *([0.0] * n,) * 3])
        _, arrays = layout(JOINT_STATE, template)
        edges = [0, *STAMP.indices(len(template))[:2]] + [x for a in arrays for x in a]
        edges.append(len(template))
        self.chunks = [template[a:b] for a, b in zip(edges[::2], edges[1::2])]
        c = [len(chunk) for chunk in self.chunks]
        self.struct = struct.Struct(f'<{c[0]}siI{c[1]}s{n}d{c[2]}s{n}d{c[3]}s{n}d{c[4]}s')

    def encode(self, sec: int, nanosec: int, positions, velocities, efforts) -> bytes:
        """The serialized message stamped (sec, nanosec): one value per joint in each array."""
        head, *gaps, tail = self.chunks
        return self.struct.pack(head, sec, nanosec, gaps[0], *positions, gaps[1], *velocities,
                                gaps[2], *efforts, tail)


class TransformsWire:
    """Serialized tf2_msgs/TFMessage of fixed frames: each (parent, child) moved by a translation.

    Every transform carries the message's stamp and no rotation (the quaternion 0 0 0 1):
    the prismatic joints of :mod:`axis_drive_ros.interface.urdf`.  Little-endian CDR,
    padding zero (the canonical form).
    """

    def __init__(self, frames):
        fmt, pos = ['<4sI'], 4   # pos: the body's length so far (alignment is relative to it)
        self.constants: list = [LITTLE_ENDIAN, len(frames)]

        def align(n):
            nonlocal pos
            if -pos % n:
                fmt.append(f'{-pos % n}x')
                pos += -pos % n

        def string(text):
            nonlocal pos
            raw = text.encode() + b'\x00'
            align(4)
            fmt.append(f'I{len(raw)}s')
            pos += 4 + len(raw)
            return [len(raw), raw]

        self.layout = []   # per transform: the constants after its stamp and after its translation
        for parent, child in frames:
            align(4)
            fmt.append('iI')
            pos += 8
            after_stamp = string(parent) + string(child)
            align(8)
            fmt.append('3d4d')
            pos += 56
            self.layout.append(after_stamp)
        self.struct = struct.Struct(''.join(fmt))

    def encode(self, sec: int, nanosec: int, translations) -> bytes:
        """The message stamped (sec, nanosec), transform i translated by ``translations[i]``."""
        args = list(self.constants)
        for names, translation in zip(self.layout, translations, strict=True):
            args += [sec, nanosec, *names, *translation, 0.0, 0.0, 0.0, 1.0]
        return self.struct.pack(*args)


def string_bytes(text: str) -> bytes:
    """A serialized std_msgs/String."""
    return serialize(STRING, [text])


def wire_for(codec: TopicCodec):
    """The serialized form of ``codec``'s topic: its :func:`~.topics.message_type`'s wire."""
    return WrenchWire(codec) if message_type(codec.topic) == WRENCH_STAMPED \
        else JointStateWire(codec)


def picker(indices):
    """A function returning the items at ``indices`` of a sequence, always as a tuple."""
    if len(indices) == 1:
        (i,) = indices
        return lambda seq: (seq[i],)
    return operator.itemgetter(*indices)


_CLOCK = struct.Struct('<4siI')


def clock_bytes(sec: int, nanosec: int) -> bytes:
    """A serialized rosgraph_msgs/Clock."""
    return _CLOCK.pack(LITTLE_ENDIAN, sec, nanosec)


def clock_stamp(data: bytes) -> tuple[int, int]:
    """(sec, nanosec) of a serialized Clock; ValueError if it is none."""
    if len(data) == _CLOCK.size and data[:4] == LITTLE_ENDIAN:
        return _CLOCK.unpack(data)[1:]
    ((sec, nanosec),) = deserialize(CLOCK, data)
    return sec, nanosec


class HeaderWire:
    """Serialized std_msgs/Header with a fixed ``frame_id`` (the done report)."""

    def __init__(self, frame_id: str):
        self.frame_id = frame_id
        self.template = bytearray(serialize(HEADER, [(0, 0), frame_id]))
        self.tail = bytes(self.template[STAMP.stop:])
        # Between processes Fast DDS pads the payload with zeros to a multiple of 4 bytes.
        n, pad = len(self.template), -len(self.template) % 4
        self.tails = {n: self.tail, n + pad: self.tail + bytes(pad)}

    def encode(self, sec: int, nanosec: int) -> bytes:
        struct.pack_into('<iI', self.template, STAMP.start, sec, nanosec)
        return bytes(self.template)

    def matches(self, data: bytes) -> bool:
        """``data`` is this report (as sent, or padded to a multiple of 4 bytes)."""
        return (data[:4] == LITTLE_ENDIAN
                and data[STAMP.stop:] == self.tails.get(len(data)))


def header_fields(data: bytes, known: tuple[HeaderWire, ...] = ()) -> tuple[str, int, int]:
    """(frame_id, sec, nanosec) of a serialized Header; ValueError if it is none.

    A message in the form of one of the ``known`` encoders is read without deserializing.
    """
    for wire in known:
        if wire.matches(data):
            return (wire.frame_id, *_CLOCK.unpack(data[:_CLOCK.size])[1:])
    (sec, nanosec), frame_id = deserialize(HEADER, data)
    return frame_id, sec, nanosec
