# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""BagWriter stores every message in its canonical form, whatever form the step before had.

It decides a step's messages canonical at a glance once it has seen a step of the same
sizes (BagWriter.forms); the truth it must agree with is cdr.canonical of each message
alone, and the messages read back by mcap's reader.
"""

import pytest
from mcap.reader import make_reader

from axis_drive_ros.bag.definitions import TopicSpec
from axis_drive_ros.bag.writer import MCAP_FILE, BagWriter
from axis_drive_ros.interface import cdr

TOPICS = [TopicSpec('/clock', cdr.CLOCK, ''), TopicSpec('/a', cdr.JOINT_STATE, ''),
          TopicSpec('/tf', cdr.TF_MESSAGE, ''), TopicSpec('/b', cdr.JOINT_STATE, '')]


def joint_state(k: int, names) -> bytes:
    n = len(names)
    return cdr.serialize(cdr.JOINT_STATE, [(0, k * 1000), 'f', names, [k + 0.5] * n, [], [-k] * n])


def dirty(data: bytes) -> bytes:
    """``data`` with 0xaa in every padding byte (as a serializer may leave them)."""
    out = bytearray(data)
    for a, b in cdr.padding(cdr.JOINT_STATE, data):
        out[a:b] = b'\xaa' * (b - a)
    assert bytes(out) != data
    return bytes(out)


def unparsed(data: bytes) -> bytes:
    """``data`` with its name count made absurd: no layout fits, canonical() leaves it."""
    out = bytearray(data)
    out[20:24] = (10 ** 6).to_bytes(4, 'little')   # the name count, after the frame id 'f'
    assert cdr.structure(cdr.JOINT_STATE, bytes(out)) is None
    return bytes(out)


FORMS = {'clean': lambda data: data, 'dirty': dirty, 'unparsed': unparsed}


def step(k: int, a_form: str, b_form: str = 'clean') -> list[bytes]:
    return [cdr.serialize(cdr.CLOCK, [(0, k * 1000)]), FORMS[a_form](joint_state(k, ['x', 'yz'])),
            bytes(range(k % 7, k % 7 + 40)),   # /tf: no layout here, stored as it is
            FORMS[b_form](joint_state(k, ['position']))]


@pytest.mark.parametrize('forms', [
    ['clean', 'dirty', 'clean', 'dirty', 'unparsed', 'dirty'],
    ['dirty', 'dirty', 'clean'],
    ['unparsed', 'dirty', 'clean', 'dirty'],
])
def test_each_message_stored_as_canonical_alone_makes_it(forms, tmp_path):
    steps = [step(k, form, forms[-1 - k]) for k, form in enumerate(forms)]
    writer = BagWriter(str(tmp_path / 'bag'), TOPICS, 1000, len(steps) - 1, 'none', 2)
    for k, payloads in enumerate(steps):
        writer.write_step(k, payloads)
    path = writer.close()
    with open(f'{path}/{MCAP_FILE}', 'rb') as f:
        stored = [m.data for _, _, m in make_reader(f).iter_messages()]
    expected = [cdr.canonical(t.type, data) for payloads in steps
                for t, data in zip(TOPICS, payloads)]
    assert stored == expected
    assert any(a != b for a, b in zip(stored, (d for s in steps for d in s)))  # some cleaned
    assert writer.bytes == sum(map(len, expected))
