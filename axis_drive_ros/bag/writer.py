# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Write a run as a rosbag2 bag directory: ``bag_0.mcap`` and ``metadata.yaml``.

The bag is written as ``<path>.partial`` and renamed to ``<path>`` by :meth:`BagWriter.close`
once the MCAP has its summary and footer and ``metadata.yaml`` describes exactly what it
holds; a directory named ``<path>`` is therefore always a closed bag.  A bag closed
before the last step (the recorder was stopped) says so in its metadata.

Messages are written a whole step at a time, in the fixed order of
:func:`~axis_drive_ros.bag.definitions.bag_topics`, with log time = publish time = the
step's sim time ``k * dt`` (integer ns).  Chunks end every ``chunk_steps`` steps and are
flushed to the file, so a recorder killed mid-run leaves every chunk before the last one
readable (see :mod:`axis_drive_ros.bag.reader`).  Nothing in the file depends on wall
time: two recordings of one run are byte-identical.
"""

from __future__ import annotations

import os
import struct

import yaml
from mcap.writer import LIBRARY_IDENTIFIER

from .. import __version__
from ..interface.cdr import LAYOUTS, canonical, structure
from .definitions import TopicSpec, message_definition
from .steps import MAX_FORMS, StepWriter, picker, step_sizes

MCAP_FILE = 'bag_0.mcap'
METADATA_FILE = 'metadata.yaml'
PARTIAL = '.partial'
INFO_RECORD = 'axis_drive_ros'
"""Name of the MCAP metadata record, written first, that holds the run's time grid."""
ROS_DISTRO = 'jazzy'
LIBRARY = f'axis_drive_ros {__version__} ({LIBRARY_IDENTIFIER})'
COMPRESSION = {'none': '', 'lz4': 'lz4', 'zstd': 'zstd'}
"""The recorder's compression parameter -> the MCAP chunk compression."""
COMPLETE = 'complete'
DEFAULT_CHUNK_STEPS = 200
MAX_CHUNK_STEPS = 10000
"""A chunk is held in memory until it is written: at most ~25 MB for the axis's topics."""


class BagExists(FileExistsError):
    """The output (or its temporary name) is already there."""


def info_record(dt_ns: int, final_step: int, chunk_steps: int) -> dict[str, str]:
    return {'format': '1', 'exchange_period_ns': str(dt_ns), 'final_step': str(final_step),
            'chunk_steps': str(chunk_steps)}


def bag_metadata(topics: list[TopicSpec], counts: list[int], dt_ns: int, steps: int,
                 final_step: int, end: str) -> dict:
    """The rosbag2 (version 9) bag metadata: ``metadata.yaml`` and the MCAP's copy of it.

    ``steps`` steps (0..steps-1) were written, ``counts`` messages per topic.
    """
    total = sum(counts)
    duration = (steps - 1) * dt_ns if total else 0
    files = [{'path': MCAP_FILE, 'starting_time': {'nanoseconds_since_epoch': 0},
              'duration': {'nanoseconds': duration}, 'message_count': total}]
    return {
        'version': 9,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': 0},
        'message_count': total,
        'topics_with_message_count': [{'topic_metadata': t.topic_metadata(), 'message_count': n}
                                      for t, n in zip(topics, counts)],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [MCAP_FILE],
        'files': files,
        'custom_data': {'axis_drive_ros.exchange_period_ns': str(dt_ns),
                        'axis_drive_ros.final_step': str(final_step),
                        'axis_drive_ros.steps_recorded': str(steps),
                        'axis_drive_ros.end': end},
        'ros_distro': ROS_DISTRO,
    }


class CanonicalStep:
    """Tells at once whether a step's messages, of given sizes, are all canonical.

    Built from a step in canonical form: one struct reads the bytes :func:`structure`
    names of every message from the messages joined, and they must be that step's.  The
    step is canonical message by message then, as :func:`canonical` decides it.
    """

    def __init__(self, types, payloads):
        present = [i for i, data in enumerate(payloads) if data is not None]
        self.present = picker(present)
        self.bytes = sum(len(payloads[i]) for i in present)
        joined = b''.join(self.present(payloads))
        ranges, at = [], 0
        for i in present:
            data = payloads[i]
            found = structure(types[i], data) if types[i] in LAYOUTS else []
            if found is None:   # not a form canonical() knows at a glance: never take it so
                self.struct, self.expected = None, None
                return
            for a, b in found:
                if ranges and ranges[-1][1] == at + a:
                    ranges[-1] = (ranges[-1][0], at + b)   # contiguous: one field
                else:
                    ranges.append((at + a, at + b))
            at += len(data)
        fmt, at = ['<'], 0
        for a, b in ranges:
            fmt.append(f'{a - at}x{b - a}s' if a > at else f'{b - a}s')
            at = b
        fmt.append(f'{len(joined) - at}x' if len(joined) > at else '')
        self.struct = struct.Struct(''.join(fmt))
        self.expected = tuple(joined[a:b] for a, b in ranges)

    def holds(self, payloads) -> bool:
        """``payloads`` (of this form's sizes) are canonical as they are."""
        return self.struct is not None and \
            self.struct.unpack(b''.join(self.present(payloads))) == self.expected


def dump(data) -> str:
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=False, allow_unicode=True)


class BagWriter:
    """A bag being written: open on construction, one :meth:`write_step` per step."""

    def __init__(self, path: str, topics: list[TopicSpec], dt_ns: int, final_step: int,
                 compression: str = 'zstd', chunk_steps: int = DEFAULT_CHUNK_STEPS):
        if compression not in COMPRESSION:
            raise ValueError(f'compression {compression!r}: expected one of '
                             f'{", ".join(COMPRESSION)}')
        if not 1 <= chunk_steps <= MAX_CHUNK_STEPS:
            raise ValueError(f'chunk_steps {chunk_steps}: must be 1..{MAX_CHUNK_STEPS}')
        self.path = os.path.abspath(path)
        self.partial = self.path + PARTIAL
        for p in (self.path, self.partial):
            if os.path.lexists(p):
                raise BagExists(f'{p}: already exists')
        os.makedirs(self.partial)
        self.topics = list(topics)
        self.types = [t.type for t in self.topics]
        self.forms: dict[tuple[int, ...], CanonicalStep] = {}
        self.dt_ns = dt_ns
        self.final_step = final_step
        self.chunk_steps = chunk_steps
        self.steps = 0            # steps 0..steps-1 are written
        self.bytes = 0            # message payload bytes written
        self.closed = False
        self._file = open(os.path.join(self.partial, MCAP_FILE), 'wb')
        self._mcap = StepWriter(self._file, COMPRESSION[compression])
        self._mcap.start(profile='ros2', library=LIBRARY)
        schemas = {}
        for t in self.topics:
            if t.type not in schemas:
                schemas[t.type] = self._mcap.register_schema(
                    t.type, 'ros2msg', message_definition(t.type).encode())
        for t in self.topics:   # channel ids 1, 2, ... in topic order
            self._mcap.register_channel(t.name, 'cdr', schemas[t.type], t.channel_metadata())
        self._mcap.add_metadata(INFO_RECORD, info_record(dt_ns, final_step, chunk_steps))
        self._file.flush()

    def write_step(self, k: int, payloads) -> None:
        """Write step ``k``'s serialized messages, one per topic in ``topics`` order.

        None for a topic: it has no message at this step.
        """
        if k != self.steps:
            raise ValueError(f'step {k} written after step {self.steps - 1}')
        sizes = step_sizes(payloads)
        form = self.forms.get(sizes)
        if form is None or not form.holds(payloads):
            payloads = [data if data is None else canonical(topic.type, data)
                        for topic, data in zip(self.topics, payloads)]
            if form is None:
                form = CanonicalStep(self.types, payloads)
                if len(self.forms) < MAX_FORMS:
                    self.forms[sizes] = form
        self._mcap.add_step(k * self.dt_ns, payloads, sizes)
        self.bytes += form.bytes
        self.steps = k + 1
        if self.steps % self.chunk_steps == 0:
            self._mcap.flush()

    @property
    def counts(self) -> list[int]:
        """Messages written per topic: one a step (``/robot_description``: at step 0 alone)."""
        return list(self._mcap.counts)

    def metadata(self, end: str) -> dict:
        return bag_metadata(self.topics, self.counts, self.dt_ns, self.steps, self.final_step,
                            end)

    def close(self, end: str = COMPLETE) -> str:
        """Finish the MCAP, write ``metadata.yaml``, rename to the final name; return it.

        ``end`` says how the recording ended ('complete', or why it stopped early).
        Closing twice does nothing.
        """
        if self.closed:
            return self.path
        self.closed = True
        if end == COMPLETE and self.steps != self.final_step + 1:
            end = f'stopped after step {self.steps - 1}'
        meta = self.metadata(end)
        self._mcap.flush()
        self._mcap.add_metadata('rosbag2', {'serialized_metadata': dump(meta)})
        self._mcap.finish()
        self._file.close()
        tmp = os.path.join(self.partial, METADATA_FILE + '.tmp')
        with open(tmp, 'w', encoding='utf-8') as f:
            f.write(dump({'rosbag2_bagfile_information': meta}))
        os.replace(tmp, os.path.join(self.partial, METADATA_FILE))
        os.rename(self.partial, self.path)
        return self.path
