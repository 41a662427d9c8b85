# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Read a recorded run back: the Trace, and whether the bag is whole.

:func:`read_run` takes a run directory (holding ``bag/``), a bag directory or an ``.mcap``
file.  It reads the MCAP front to back without seeking (mcap's ``StreamReader``), so a bag
whose recorder was killed (no summary, no footer, maybe half a chunk at the end, still
under its temporary name) gives every step up to the last complete one, and
:attr:`BagRun.problem` says what is missing.  The Trace is rebuilt with the topic codecs,
shaped like the pure scheduler's.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np
import yaml
from mcap.exceptions import EndOfFile
from mcap.records import Channel, Footer, Header, Message, Metadata
from mcap.stream_reader import StreamReader

from ..model.scheduler import Trace
from ..nodes.topics import CLOCK_TOPIC, MODULES, codecs
from ..nodes.wire import JointStateWire
from .writer import COMPLETE, INFO_RECORD, MCAP_FILE, METADATA_FILE, PARTIAL


class BagError(Exception):
    """No readable bag at the given path (one-line message)."""


@dataclass
class BagRun:
    """A run read from its bag.

    ``steps`` has the meaning of ``machine.run.steps``: the trace holds steps 0..steps
    (``steps + 1`` rows; -1 when not even step 0 was recovered).  ``complete`` is True only
    for a bag closed after the last step of its run, whose ``metadata.yaml`` matches the
    MCAP; otherwise ``problem`` says, in one line, what is wrong and what was recovered.
    """

    path: str
    trace: Trace
    complete: bool
    problem: str | None
    steps: int
    final_step: int | None
    dt: float
    topics: list[str] = field(default_factory=list)
    info: dict = field(default_factory=dict)


def locate(path: str) -> tuple[str, list[str]]:
    """The MCAP file for ``path`` and remarks about where it was found."""
    path = os.path.abspath(path)
    notes = []
    if os.path.isfile(path):
        mcap = path
    else:
        if os.path.isdir(path) and not os.path.exists(os.path.join(path, MCAP_FILE)):
            for name in ('bag', 'bag' + PARTIAL):
                if os.path.isdir(os.path.join(path, name)):
                    path = os.path.join(path, name)
                    break
        elif not os.path.exists(path) and os.path.isdir(path + PARTIAL):
            path += PARTIAL
        mcap = os.path.join(path, MCAP_FILE)
        if not os.path.isfile(mcap):
            raise BagError(f'{path}: no bag here (no {MCAP_FILE})')
    bag_dir = os.path.dirname(mcap)
    if bag_dir.endswith(PARTIAL):
        notes.append(f'bag still under its temporary name {os.path.basename(bag_dir)!r} '
                     '(never closed: recorder killed?)')
    return mcap, notes


@dataclass
class _Scan:
    profile: str | None = None
    channels: dict[int, str] = field(default_factory=dict)
    info: dict = field(default_factory=dict)
    rosbag2: dict | None = None
    messages: list[tuple[int, int, bytes]] = field(default_factory=list)  # channel, time, data
    footer: bool = False
    error: str | None = None


class Records:
    """The records of an MCAP file front to back, ending at the first damage.

    Iterate once; afterwards ``error`` says why the records ended early (None: they
    ended with the footer, or where the file does without one).
    """

    def __init__(self, mcap: str):
        self.mcap = mcap
        self.error: str | None = None

    def __iter__(self):
        with open(self.mcap, 'rb') as f:
            try:
                yield from StreamReader(f, validate_crcs=True).records
            except EndOfFile:
                self.error = 'no footer'
            except Exception as err:  # noqa: BLE001 - any damage ends the readable part
                self.error = f'no footer, last record incomplete: {type(err).__name__}'


def scan(mcap: str) -> _Scan:
    """Every record the file holds, front to back, stopping at the first damage."""
    out = _Scan()
    records = Records(mcap)
    for record in records:
        if isinstance(record, Message):
            out.messages.append((record.channel_id, record.log_time, record.data))
        elif isinstance(record, Channel):
            out.channels[record.id] = record.topic
        elif isinstance(record, Metadata):
            if record.name == INFO_RECORD:
                out.info = dict(record.metadata)
            elif record.name == 'rosbag2' and 'serialized_metadata' in record.metadata:
                out.rosbag2 = yaml.safe_load(record.metadata['serialized_metadata'])
        elif isinstance(record, Header):
            out.profile = record.profile
        elif isinstance(record, Footer):
            out.footer = True
    out.error = records.error
    return out


def _counts(meta: dict) -> dict[str, int]:
    return {t['topic_metadata']['name']: t['message_count']
            for t in meta.get('topics_with_message_count', [])}


def read_run(path: str) -> BagRun:
    """Read the run recorded at ``path`` (run directory, bag directory or .mcap file)."""
    mcap, problems = locate(path)
    data = scan(mcap)
    if data.profile is None:
        raise BagError(f'{mcap}: not an MCAP file ({data.error})')
    if 'exchange_period_ns' not in data.info:
        raise BagError(f'{mcap}: not an axis_drive_ros bag (no {INFO_RECORD!r} record)')
    dt_ns = int(data.info['exchange_period_ns'])
    final_step = int(data.info['final_step'])
    topics = list(dict.fromkeys(data.channels.values()))
    index = {cid: topics.index(name) for cid, name in data.channels.items()}

    # Group payloads by step; the run's steps are those with every topic present.
    rows: dict[int, list] = {}
    counts = dict.fromkeys(topics, 0)
    for cid, t, payload in data.messages:
        k = t // dt_ns
        rows.setdefault(k, [None] * len(topics))[index[cid]] = payload
        counts[topics[index[cid]]] += 1
    steps = -1
    while all(p is not None for p in rows.get(steps + 1, (None,))):
        steps += 1
    trace = build_trace(topics, [rows[k] for k in range(steps + 1)], dt_ns * 1e-9)

    if not data.footer:
        problems.append(f'bag cut short ({data.error})')
    meta = read_metadata(os.path.dirname(mcap), problems) if data.footer else None
    end = None
    if meta is not None:
        end = meta.get('custom_data', {}).get('axis_drive_ros.end')
        if _counts(meta) != counts:
            problems.append(f'{METADATA_FILE} does not match the MCAP message counts')
        if end != COMPLETE:
            problems.append(f'recording ended early: {end}')
    if steps < final_step:
        done = f'steps 0..{steps}' if steps >= 0 else 'no complete step'
        problems.append(f'recovered {done} of 0..{final_step} (sim time '
                        f'{max(steps, 0) * dt_ns * 1e-9:g} s of {final_step * dt_ns * 1e-9:g} s)')
    complete = not problems and end == COMPLETE and steps == final_step
    return BagRun(path=os.path.dirname(mcap), trace=trace, complete=complete,
                  problem='; '.join(problems) if problems else None, steps=steps,
                  final_step=final_step, dt=dt_ns * 1e-9, topics=topics, info=data.info)


def read_metadata(bag_dir: str, problems: list[str]) -> dict | None:
    """``metadata.yaml``'s bag information, or None (with the reason in ``problems``)."""
    path = os.path.join(bag_dir, METADATA_FILE)
    try:
        with open(path, encoding='utf-8') as f:
            return yaml.safe_load(f)['rosbag2_bagfile_information']
    except FileNotFoundError:
        problems.append(f'no {METADATA_FILE}')
    except (yaml.YAMLError, KeyError, TypeError) as err:
        problems.append(f'unreadable {METADATA_FILE} ({type(err).__name__})')
    return None


def build_trace(topics: list[str], rows: list[list[bytes]], dt: float) -> Trace:
    """The Trace of the axis topics in ``rows`` (one list of payloads per step)."""
    outputs = {}
    for module in MODULES:
        values = {}
        for codec in codecs(module):
            i = next((j for j, name in enumerate(topics) if name != CLOCK_TOPIC
                      and name.endswith('/' + codec.topic)), None)
            if i is None and rows:
                raise BagError(f'no topic .../{codec.topic} in the bag')
            decode = JointStateWire(codec).decode
            try:
                data = np.array([decode(r[i])[2] for r in rows],
                                dtype=np.float64).reshape(len(rows), len(codec.signals))
            except ValueError as err:
                raise BagError(f'.../{codec.topic}: {err}') from None
            for j, name in enumerate(codec.signals):
                values[name] = data[:, j].copy()
        outputs[module] = {n: values[n] for n in MODULES[module].output_names()}
    return Trace(dt, outputs)
