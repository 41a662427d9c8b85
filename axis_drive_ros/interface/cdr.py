# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The CDR of the lockstep message types, in pure Python: layout, canonical form, codec.

A serialized message is a 4-byte encapsulation header (``00 01 00 00`` for little-endian
CDR) and the body, each field aligned to its size *relative to the body*.  Both recorded
types start with a ``builtin_interfaces/Time`` (``JointState.header.stamp``,
``Clock.clock``), so the stamp is always bytes 4..12: int32 ``sec``, uint32 ``nanosec``.

The serializer leaves alignment padding uninitialised (two serializations of one message
can differ in those bytes), so the bag stores every message in its canonical form, padding
zeroed.  The values, and what any CDR reader decodes, are unchanged; the bytes of a step
are then the same in every mode and every run.

:func:`serialize` writes that canonical form and :func:`deserialize` reads any form
(either byte order, any padding), so neither a node nor a bag needs rclpy to encode or
decode these messages; test/interface/test_wire.py holds both against rclpy's serializer
and rosbags' reader.
"""

from __future__ import annotations

import os
import struct

JOINT_STATE = 'sensor_msgs/msg/JointState'
CLOCK = 'rosgraph_msgs/msg/Clock'
HEADER = 'std_msgs/msg/Header'
"""Not recorded; the lockstep done report (see :mod:`axis_drive_ros.interface.wire`)."""
WRENCH_STAMPED = 'geometry_msgs/msg/WrenchStamped'
"""Not recorded; the cutting force (see :data:`~axis_drive_ros.interface.topics.CUTTING_TOPIC`)."""
STRING = 'std_msgs/msg/String'
"""The machine's URDF on ``/robot_description`` (:mod:`axis_drive_ros.interface.urdf`)."""
TF_MESSAGE = 'tf2_msgs/msg/TFMessage'
"""The joints' transforms on ``/tf``: a sequence of structures, which :data:`LAYOUTS` does not
describe; written by :class:`~axis_drive_ros.interface.wire.TransformsWire` alone, in the
canonical form (:func:`canonical` leaves a type it has no layout of as it is)."""
SHARE = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'share')
"""The ``.msg`` and ``.json`` files of these types as ROS installs them (a copy)."""
LITTLE_ENDIAN = b'\x00\x01\x00\x00'
"""The encapsulation header of little-endian (plain) CDR."""

LAYOUTS = {
    CLOCK: ('time',),
    HEADER: ('time', 'string'),
    JOINT_STATE: ('time', 'string', 'string[]', 'float64[]', 'float64[]', 'float64[]'),
    WRENCH_STAMPED: ('time', 'string', *('float64',) * 6),   # force x y z, torque x y z
    STRING: ('string',),
}


_STAMPS = (struct.Struct('>iI'), struct.Struct('<iI'))   # by the encapsulation's byte order


def stamp_nanoseconds(data: bytes) -> int:
    """The stamp (header.stamp or clock) of a serialized JointState or Clock, in ns."""
    sec, nanosec = _STAMPS[data[1] == 1].unpack_from(data, 4)
    return sec * 1_000_000_000 + nanosec


def layout(type_name: str, data: bytes):
    """(padding, values): byte ranges of alignment padding and of the float64 values.

    None if ``data`` does not parse as ``type_name`` or the type has no layout here.
    """
    if type_name not in LAYOUTS:
        return None
    u32 = struct.Struct('<I' if data[1] == 1 else '>I')
    size = len(data) - 4
    pos = 0
    pads, values = [], []

    def align(n):
        nonlocal pos
        new = -(-pos // n) * n
        if new > pos:
            pads.append((4 + pos, 4 + new))
        pos = new

    def count():
        nonlocal pos
        align(4)
        (n,) = u32.unpack_from(data, 4 + pos)
        pos += 4
        return n

    try:
        for field in LAYOUTS[type_name]:
            if field == 'time':
                align(4)
                pos += 8
            elif field == 'string':
                n = count()   # (not ``pos += count()``: count() moves pos itself)
                pos += n
            elif field == 'string[]':
                for _ in range(count()):
                    n = count()
                    pos += n
            elif field == 'float64':
                align(8)
                values.append((4 + pos, 4 + pos + 8))
                pos += 8
            elif field == 'float64[]':
                n = count()
                if n:
                    align(8)
                    values.append((4 + pos, 4 + pos + 8 * n))
                    pos += 8 * n
    except struct.error:
        return None
    if pos > size or size - pos > 7:
        return None
    if size > pos:
        pads.append((4 + pos, 4 + size))   # trailing padding to the body's alignment
    return pads, values


def padding(type_name: str, data: bytes) -> list[tuple[int, int]] | None:
    """Byte ranges of ``data`` that are alignment padding; None if the layout does not fit."""
    found = layout(type_name, data)
    return None if found is None else found[0]


def _mask(size: int, ranges) -> int:
    """An integer (little-endian bytes) with 0xff over ``ranges`` of a ``size``-byte buffer."""
    out = bytearray(size)
    for a, b in ranges:
        out[a:b] = b'\xff' * (b - a)
    return int.from_bytes(out, 'little')


_CANONICAL_FORMS: dict[tuple[str, int], list[tuple[struct.Struct, tuple[bytes, ...]]]] = {}
"""(type, size) -> the structure (all but the stamp and the values) of canonical messages
seen, as a struct reading those bytes and their values: a message that has one is
canonical as it is."""

_LAYOUTS: dict[tuple[str, int], list[tuple[int, int, int]]] = {}
"""(type, size) -> [(check mask, expected bits, keep mask)] of the layouts seen."""


def canonical(type_name: str, data) -> bytes:
    """``data`` with every padding byte zeroed (unchanged if its layout is not recognised).

    A topic's messages share one layout (same names, same array sizes), so the layout is
    parsed once and reused for any message of the same size whose structure bytes
    (encapsulation, lengths, counts, strings: all but the stamp, values and padding) are
    identical; the masks are applied to the message as one integer.
    """
    data = bytes(data)
    size = len(data)
    for structure, expected in _CANONICAL_FORMS.get((type_name, size), ()):
        if structure.unpack(data) == expected:
            return data   # already canonical: its structure bytes, padding zero, are known
    value = int.from_bytes(data, 'little')
    known = _LAYOUTS.setdefault((type_name, size), [])
    for check, expected, keep in known:
        if value & check == expected:
            return (value & keep).to_bytes(size, 'little')
    found = layout(type_name, data)
    if found is None:
        return data
    pads, values = found
    keep = _mask(size, [(0, size)]) & ~_mask(size, pads)
    check = keep & ~_mask(size, values + [(4, 12)])
    if len(known) < 16:
        known.append((check, value & check, keep))
    out = (value & keep).to_bytes(size, 'little')
    forms = _CANONICAL_FORMS.setdefault((type_name, size), [])
    if len(forms) < 16:
        # One struct call reads the structure bytes and skips the stamp and the values.
        kept = _structure(size, values)
        fmt, at = '<', 0
        for a, b in kept:
            fmt += f'{a - at}x{b - a}s' if a > at else f'{b - a}s'
            at = b
        fmt += f'{size - at}x' if size > at else ''
        forms.append((struct.Struct(fmt), tuple(out[a:b] for a, b in kept)))
    return out


def _structure(size: int, values) -> list[tuple[int, int]]:
    """The byte ranges of a ``size``-byte message but bytes 4..12 and the ``values`` ranges."""
    edges = [0] + [x for r in sorted(values + [(4, 12)]) for x in r] + [size]
    return [(a, b) for a, b in zip(edges[::2], edges[1::2]) if b > a]


def structure(type_name: str, data: bytes) -> list[tuple[int, int]] | None:
    """The byte ranges :func:`canonical` checks to know a message canonical as it is.

    Everything but the stamp (bytes 4..12) and the float64 values: the encapsulation,
    lengths, counts, strings and the padding.  A message of ``type_name`` with the bytes of
    a canonical message there is canonical too.  None if the type has no layout here
    (:func:`canonical` returns its messages as they are) or its layout does not fit ``data``.
    """
    found = layout(type_name, data)
    return None if found is None else _structure(len(data), found[1])


def serialize(type_name: str, fields) -> bytes:
    """``fields`` (one value per :data:`LAYOUTS` entry) as canonical little-endian CDR.

    A ``time`` is (sec, nanosec), a ``string`` a str, a ``string[]`` a sequence of str,
    a ``float64`` a float, a ``float64[]`` a sequence of floats.  Padding is zero and there
    is none after the last field: rclpy's bytes for these types once :func:`canonical` has
    zeroed its padding.
    """
    body = bytearray()

    def align(n):
        body.extend(bytes(-len(body) % n))

    def string(text):
        raw = text.encode() + b'\x00'
        align(4)
        body.extend(struct.pack('<I', len(raw)) + raw)

    for kind, value in zip(LAYOUTS[type_name], fields, strict=True):
        if kind == 'time':
            align(4)
            body.extend(struct.pack('<iI', *value))
        elif kind == 'string':
            string(value)
        elif kind == 'string[]':
            align(4)
            body.extend(struct.pack('<I', len(value)))
            for text in value:
                string(text)
        elif kind == 'float64':
            align(8)
            body.extend(struct.pack('<d', value))
        else:   # float64[]
            align(4)
            body.extend(struct.pack('<I', len(value)))
            if len(value):
                align(8)
                body.extend(struct.pack(f'<{len(value)}d', *value))
    return LITTLE_ENDIAN + bytes(body)


def deserialize(type_name: str, data: bytes) -> list:
    """The fields of a serialized ``type_name`` (either byte order), as :func:`serialize` takes.

    ValueError naming the type if ``data`` is not one.
    """
    data = bytes(data)
    try:
        return _read_fields(type_name, data)
    except (struct.error, UnicodeDecodeError, ValueError):
        raise ValueError(f"not a serialized {type_name.rsplit('/', 1)[-1]} "
                         f'({len(data)} bytes)') from None


def _read_fields(type_name: str, data: bytes) -> list:
    if data[:1] != b'\x00' or data[1:2] not in (b'\x00', b'\x01'):
        raise ValueError('not plain CDR')
    order = '<' if data[1] == 1 else '>'
    pos = 0   # relative to the body, which starts after the 4-byte encapsulation header

    def take(fmt, alignment):
        nonlocal pos
        pos += -pos % alignment
        values = struct.unpack_from(order + fmt, data, 4 + pos)
        pos += struct.calcsize(order + fmt)
        return values

    def string():
        nonlocal pos
        (n,) = take('I', 4)
        raw = data[4 + pos:4 + pos + n]
        if n < 1 or len(raw) != n or raw[-1:] != b'\x00':
            raise ValueError('bad string')
        pos += n
        return raw[:-1].decode()

    fields = []
    for kind in LAYOUTS[type_name]:
        if kind == 'time':
            fields.append(take('iI', 4))
        elif kind == 'string':
            fields.append(string())
        elif kind == 'string[]':
            (n,) = take('I', 4)
            fields.append([string() for _ in range(n)])
        elif kind == 'float64':
            fields.append(take('d', 8)[0])
        else:   # float64[]
            (n,) = take('I', 4)
            fields.append(list(take(f'{n}d', 8)) if n else [])
    return fields
