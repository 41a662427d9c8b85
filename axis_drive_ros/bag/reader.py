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

import contextlib
import os
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np
import yaml
from mcap.exceptions import EndOfFile
from mcap.records import Channel, Footer, Header, Message, Metadata
from mcap.stream_reader import StreamReader

from ..interface.cdr import JOINT_STATE, deserialize
from ..interface.topics import CLOCK_TOPIC, MODULES, OPTIONAL_MODULES, codecs, module_class
from ..interface.wire import wire_for
from ..model.axes import module_name
from ..model.scheduler import Trace
from .definitions import ONCE_TOPICS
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


def scan(mcap: str, on_message) -> _Scan:
    """Every record the file holds, front to back, stopping at the first damage.

    Messages are not kept: ``on_message(scan, channel_id, log_time, data)`` gets each.
    """
    out = _Scan()
    for _ in scanning(mcap, out, on_message):
        pass
    return out


def scanning(mcap: str, out: _Scan, on_message):
    """:func:`scan` into ``out``, pausing (a ``yield``) after each message."""
    records = Records(mcap)
    for record in records:
        if isinstance(record, Message):
            on_message(out, record.channel_id, record.log_time, record.data)
            yield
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


class _Steps:
    """Payloads grouped by step; the run's steps, 0, 1, ..., are those with every topic.

    Complete steps go to ``emit`` as Traces of ``chunk_steps`` steps (all at the end when
    ``chunk_steps`` is None), so only a chunk and the steps still incomplete are held.
    The Traces hold the outputs of ``modules`` (default: every module).
    """

    def __init__(self, emit, chunk_steps: int | None, modules=None):
        self.emit, self.chunk_steps, self.modules = emit, chunk_steps, modules
        self.topics: list[str] | None = None
        self.index: dict[int, int] = {}
        self.counts: dict[str, int] = {}
        self.dt_ns = 0
        self.pending: dict[int, list] = {}
        self.rows: list[list[bytes]] = []
        self.next = 0              # steps 0..next-1 are complete

    def start(self, scan: _Scan) -> None:
        """The time grid and the topics, from the records before the first message."""
        if 'exchange_period_ns' not in scan.info:
            raise BagError(f'not an axis_drive_ros bag (no {INFO_RECORD!r} record '
                           'before the first message)')
        self.dt_ns = int(scan.info['exchange_period_ns'])
        self.topics = list(dict.fromkeys(scan.channels.values()))
        self.index = {cid: self.topics.index(name) for cid, name in scan.channels.items()}
        self.counts = dict.fromkeys(self.topics, 0)
        # A topic of step 0 alone never holds a step back: its slot is always filled.
        self.blank = [b'' if name in ONCE_TOPICS else None for name in self.topics]

    def message(self, scan: _Scan, cid: int, t: int, payload: bytes) -> None:
        if self.topics is None:
            self.start(scan)
        if cid not in self.index:
            raise BagError(f'channel {cid} registered after the first message')
        k = t // self.dt_ns
        i = self.index[cid]
        self.counts[self.topics[i]] += 1
        if self.blank[i] is not None:
            return
        self.pending.setdefault(k, list(self.blank))[i] = payload
        while all(p is not None for p in self.pending.get(self.next, (None,))):
            self.rows.append(self.pending.pop(self.next))
            self.next += 1
            if len(self.rows) == self.chunk_steps:
                self.flush()

    def flush(self) -> None:
        first = self.next - len(self.rows)
        if self.rows or first == 0:
            self.emit(build_trace(self.topics or [], self.rows, self.dt_ns * 1e-9, first,
                                  self.modules))
        self.rows = []


def _counts(meta: dict) -> dict[str, int]:
    return {t['topic_metadata']['name']: t['message_count']
            for t in meta.get('topics_with_message_count', [])}


READ_CHUNK_STEPS = 1000


def read_run(path: str, sink=None, chunk_steps: int = READ_CHUNK_STEPS,
             modules=None) -> BagRun:
    """Read the run recorded at ``path`` (run directory, bag directory or .mcap file).

    Without ``sink``, :attr:`BagRun.trace` holds every recovered step.  With it,
    ``sink(chunk)`` gets them as consecutive Traces of ``chunk_steps`` steps, in bounded
    memory for a bag of any length, and :attr:`BagRun.trace` is None.  ``modules``: the
    Traces hold these modules' outputs only (default: every module's), and the bag needs
    only their topics.
    """
    mcap, problems = locate(path)
    chunks = []
    steps = _Steps(sink or chunks.append, chunk_steps if sink else None, modules)
    try:
        data = scan(mcap, steps.message)
    except BagError as err:
        raise BagError(f'{mcap}: {err}') from None
    if data.profile is None:
        raise BagError(f'{mcap}: not an MCAP file ({data.error})')
    if 'exchange_period_ns' not in data.info:
        raise BagError(f'{mcap}: not an axis_drive_ros bag (no {INFO_RECORD!r} record)')
    if steps.topics is None:
        steps.start(data)
    steps.flush()
    dt_ns = steps.dt_ns
    final_step = int(data.info['final_step'])
    recovered = steps.next - 1

    if not data.footer:
        problems.append(f'bag cut short ({data.error})')
    meta = read_metadata(os.path.dirname(mcap), problems) if data.footer else None
    end = None
    if meta is not None:
        end = meta.get('custom_data', {}).get('axis_drive_ros.end')
        if _counts(meta) != steps.counts:
            problems.append(f'{METADATA_FILE} does not match the MCAP message counts')
        if end != COMPLETE:
            problems.append(f'recording ended early: {end}')
    if recovered < final_step:
        done = f'steps 0..{recovered}' if recovered >= 0 else 'no complete step'
        problems.append(f'recovered {done} of 0..{final_step} (sim time '
                        f'{max(recovered, 0) * dt_ns * 1e-9:g} s of '
                        f'{final_step * dt_ns * 1e-9:g} s)')
    complete = not problems and end == COMPLETE and recovered == final_step
    return BagRun(path=os.path.dirname(mcap), trace=chunks[0] if chunks else None,
                  complete=complete, problem='; '.join(problems) if problems else None,
                  steps=recovered, final_step=final_step, dt=dt_ns * 1e-9, topics=steps.topics,
                  info=data.info)


def inspect_run(path: str) -> BagRun:
    """:func:`read_run` keeping none of the steps: what the bag holds, in bounded memory."""
    return read_run(path, sink=lambda chunk: None)


def run_length(path: str) -> int:
    """The run's final step, from the info record at the start of its bag (read no further)."""
    return int(info_record(path)['final_step'])


def info_record(path: str) -> dict:
    """The run's time grid: the info record at the start of its bag (read no further)."""
    mcap, _ = locate(path)
    with open(mcap, 'rb') as f:
        try:
            for record in StreamReader(f, validate_crcs=True).records:
                if isinstance(record, Metadata) and record.name == INFO_RECORD:
                    return dict(record.metadata)
                if isinstance(record, Message):
                    break
        except Exception as err:  # noqa: BLE001 - any damage: no length to tell
            raise BagError(f'{mcap}: unreadable ({type(err).__name__})') from None
    raise BagError(f'{mcap}: no {INFO_RECORD!r} record before the first message')


def channel_topics(path: str) -> list[str]:
    """The topics of the bag at ``path``: its channels before the first message."""
    mcap, _ = locate(path)
    topics = []
    with contextlib.closing(iter(Records(mcap))) as records:
        for record in records:
            if isinstance(record, Channel):
                topics.append(record.topic)
            elif isinstance(record, Message):
                break
    return topics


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


def topic_namespaces(topics: list[str]) -> list[str]:
    """The axis namespaces of a bag's topics, in order (``['/x_axis']`` for one axis's run).

    A namespace is an axis's if the controller's first topic is in it.
    """
    first = codecs(next(iter(MODULES)))[0].topic
    return list(dict.fromkeys(name[:-len(first) - 1] for name in topics
                              if name != CLOCK_TOPIC and name.endswith('/' + first)))


def build_trace(topics: list[str], rows: list[list[bytes]], dt: float,
                first_step: int = 0, modules=None) -> Trace:
    """The Trace of the axis topics in ``rows`` (one list of payloads per step).

    An optional module's (the cut's) is in it when the bag has its topics.  ``modules``:
    of these modules only (default: every module).  A bag of several axes (topics in
    several axis namespaces) gives a machine's Trace, its modules named per axis
    (``x_axis/controller``, :mod:`~axis_drive_ros.model.axes`).
    """
    namespaces = topic_namespaces(topics)
    if len(namespaces) < 2:
        return Trace(dt, _axis_outputs(topics, rows, modules, None), first_step=first_step)
    outputs = {}
    for namespace in namespaces:
        axis = namespace.rsplit('/', 1)[-1]
        for module, values in _axis_outputs(topics, rows, modules, namespace).items():
            outputs[module_name(axis, module)] = values
    return Trace(dt, outputs, first_step=first_step)


def _axis_outputs(topics, rows, modules, namespace) -> dict:
    """Module -> its outputs from the topics in ``namespace`` (None: any namespace)."""
    def where(codec):
        return next((j for j, name in enumerate(topics) if name != CLOCK_TOPIC and (
            name == f'{namespace}/{codec.topic}' if namespace
            else name.endswith('/' + codec.topic))), None)

    recorded = [m for m in OPTIONAL_MODULES
                if all(where(c) is not None for c in codecs(m))]
    outputs = {}
    for module in modules or [*MODULES, *recorded]:
        values = {}
        for codec in codecs(module):
            i = where(codec)
            if i is None and rows:
                raise BagError(f'no topic {namespace or "..."}/{codec.topic} in the bag')
            decode = wire_for(codec).decode
            try:
                data = np.array([decode(r[i])[2] for r in rows],
                                dtype=np.float64).reshape(len(rows), len(codec.signals))
            except ValueError as err:
                raise BagError(f'{namespace or "..."}/{codec.topic}: {err}') from None
            for j, name in enumerate(codec.signals):
                values[name] = data[:, j].copy()
        outputs[module] = {n: values[n] for n in module_class(module).output_names()}
    return outputs


def read_outputs(path: str, module: str, axis: str | None = None
                 ) -> tuple[BagRun, Iterator[dict[str, np.ndarray]]]:
    """The outputs of ``module`` recorded at ``path``, by name: what a replay plays back.

    ``axis``: the axis of a machine's bag (needed there; one axis's bag takes its own or
    none).  Returns the bag's :class:`BagRun` (read through once, keeping nothing) and the
    iterator of :func:`stream_outputs`.  BagError, one line, for a bag that lacks one of
    the module's topics or signals, or is not whole, or no axis chosen of a machine's.
    """
    mcap = locate(path)[0]
    namespace = axis_namespace(mcap, axis)
    check_signals(mcap, module, namespace)
    run = read_run(path, lambda chunk: None, modules=(module,))
    if not run.complete:
        raise BagError(f'{run.path}: {run.problem}')
    return run, _outputs(mcap, module, namespace)


def stream_outputs(path: str, module: str, axis: str | None = None
                   ) -> tuple[float, int, Iterator[dict[str, np.ndarray]]]:
    """The exchange period and final step of the bag at ``path``, and ``module``'s outputs.

    The outputs come chunk after chunk (``{name: values}``, ``READ_CHUNK_STEPS`` rows
    each), read as the iterator goes: bounded memory for a bag of any length.  The bag is
    not read through first (:func:`read_outputs` does): damage is found where it is.
    ``axis`` as for :func:`read_outputs`.
    """
    mcap = locate(path)[0]
    namespace = axis_namespace(mcap, axis)
    check_signals(mcap, module, namespace)
    info = info_record(mcap)
    return (int(info['exchange_period_ns']) * 1e-9, int(info['final_step']),
            _outputs(mcap, module, namespace))


def axis_namespace(mcap: str, axis: str | None) -> str | None:
    """The namespace of ``axis`` in a machine's bag at ``mcap``; None for one axis's bag.

    BagError, one line naming the bag's axes, for a machine's bag without ``axis``, or an
    ``axis`` the bag does not hold (one axis's bag: its namespace's last name).
    """
    namespaces = topic_namespaces(channel_topics(mcap))
    names = [ns.rsplit('/', 1)[-1] for ns in namespaces]
    if len(names) > 1 and axis is None:
        raise BagError(f'{mcap}: the bag of a machine of several axes ({", ".join(names)}); '
                       'choose one: --axis NAME')
    if axis is not None and names and axis not in names:
        raise BagError(f'{mcap}: no axis {axis!r} in the bag (its axes: {", ".join(names)})')
    return namespaces[names.index(axis)] if len(names) > 1 else None


def check_signals(mcap: str, module: str, namespace: str | None = None) -> None:
    """BagError naming the first output of ``module`` that its topics' first messages lack.

    ``namespace``: the axis's of a machine's bag (None: one axis's, any namespace).
    Reads only until each of its topics has had a message.
    """
    needed = {c.topic: c.signals for c in codecs(module)}
    channels: dict[int, str] = {}
    with contextlib.closing(iter(Records(mcap))) as records:
        for record in records:
            if isinstance(record, Channel):
                channels[record.id] = next((t for t in needed if record.topic != CLOCK_TOPIC
                                            and (record.topic == f'{namespace}/{t}'
                                                 if namespace else
                                                 record.topic.endswith('/' + t))), '')
            elif isinstance(record, Message) and channels.get(record.channel_id) in needed:
                topic = channels[record.channel_id]
                try:
                    names = deserialize(JOINT_STATE, record.data)[2]
                except ValueError:
                    return   # not a JointState: reading the steps says so
                missing = [s for s in needed.pop(topic) if s not in names]
                if missing:
                    raise BagError(f'{mcap}: no signal {module}.{missing[0]} on .../{topic} '
                                   'in the bag')
                if not needed:
                    return


def _outputs(mcap: str, module: str, namespace: str | None = None,
             chunk_steps: int = READ_CHUNK_STEPS):
    ready: list[dict[str, np.ndarray]] = []
    key = module_name(namespace.rsplit('/', 1)[-1], module) if namespace else module
    steps = _Steps(lambda chunk: ready.append(chunk.outputs[key]), chunk_steps, (module,))
    for _ in scanning(mcap, _Scan(), steps.message):
        yield from ready
        ready.clear()
    steps.flush()
    yield from ready
