# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Topic table: which module outputs travel on which topic, and in which message field.

Every axis topic is a ``sensor_msgs/JointState`` stamped with the sim time of its step.
``name`` lists the signals; a signal's value sits in ``velocity`` if it is a speed, in
``effort`` if it is a torque, force, voltage or current, and in ``position`` otherwise
(angle, length, count, acceleration, inertia, ratio).  The two other arrays carry NaN
at that index, so every array has ``len(name)`` entries as JointState requires.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..model.modules import Module
from ..model.system import CLOCK, OBSERVERS, PARTICIPANTS, WIRING  # noqa: F401 - re-exported
from ..model.system import MODULES as SYSTEM
from ..model.system import OPTIONAL as OPTIONAL_SYSTEM
from .cdr import JOINT_STATE, WRENCH_STAMPED

FIELDS = ('position', 'velocity', 'effort')
NAN = float('nan')
VELOCITY_UNITS = ('rad/s', 'm/s')
EFFORT_UNITS = ('N*m', 'N', 'V', 'A')


def field_of(unit: str) -> str:
    """The JointState array a signal of ``unit`` travels in (see the module docstring)."""
    return 'velocity' if unit in VELOCITY_UNITS else 'effort' if unit in EFFORT_UNITS \
        else 'position'


MODULES: dict[str, type[Module]] = {spec.name: spec.module for spec in SYSTEM}
"""Module name -> its class, from the system table (:mod:`axis_drive_ros.model.system`)."""

TOPICS: dict[str, dict[str, tuple[tuple[str, str], ...]]] = {
    spec.name: {topic: tuple((s, field_of(dict(spec.module.OUTPUTS)[s])) for s in signals)
                for topic, signals in spec.topics.items()}
    for spec in SYSTEM}
"""module -> topic (relative to the axis namespace) -> ((signal, field), ...)."""

OPTIONAL_MODULES: dict[str, type[Module]] = {spec.name: spec.module for spec in OPTIONAL_SYSTEM}
"""The modules a run has only when configured (``system.OPTIONAL``): the cut's profile."""

OPTIONAL_TOPICS: dict[str, dict[str, tuple[tuple[str, str], ...]]] = {
    spec.name: {topic: tuple((s, 'force.x' if topic == 'cutting_force'
                              else field_of(dict(spec.module.OUTPUTS)[s])) for s in signals)
                for topic, signals in spec.topics.items()}
    for spec in OPTIONAL_SYSTEM}
"""As :data:`TOPICS`, for the optional modules: recorded in the runs that have them, after
the core's topics (never in a run without them: the default bag is unchanged).  The cut's
force is a WrenchStamped's ``force.x`` (:data:`CUTTING_TOPIC`), the others JointStates."""

LAST_TOPIC = {spec.name: spec.done_topic for spec in SYSTEM}
"""The topic each module publishes last in a step: the clock takes it as "step done".

The topics other modules read (setpoint) go out first, so a host's recorder-only topic
never delays the next module's step.  The topics of outputs that describe a module's
inputs (``Module.FROM_INPUTS``: load/torques) are published after its update, stamped with
the step updated, so they go out with the next step's: never a module's last topic."""



def host_last_topic(participant: str) -> str | None:
    """The topic a module host ``participant`` reports its steps on; None for another node.

    ``drive``: ``velocity`` (relative: the axis's namespace is the clock's); the host of an
    axis of a machine, ``y_axis/drive`` (:mod:`~axis_drive_ros.model.axes`):
    ``/y_axis/velocity``.
    """
    axis, _, module = participant.rpartition('/')
    if module not in LAST_TOPIC:
        return None
    return f'/{axis}/{LAST_TOPIC[module]}' if axis else LAST_TOPIC[module]


CUTTING_TOPIC = 'cutting_force'
"""geometry_msgs/WrenchStamped, ``wrench.force.x``: the cutting force at the slide (N, positive
against positive slide motion; ``header.frame_id`` :data:`CUTTING_FRAME`).  With a profile
the ``cutting_force`` node publishes it in lockstep (stamped t_k: the force of step k);
without one any node may, and the load applies the latest at each step."""
CUTTING_FRAME = 'slide'
"""The frame the force acts in: the slide's, x along the axis (REP 103)."""

MESSAGE_TYPES = {CUTTING_TOPIC: WRENCH_STAMPED}
"""The topics whose message is not a JointState -> their type."""

STAMPS = {topic: text for spec in SYSTEM for topic, text in spec.stamps.items()}
"""What a message stamped ``t_k`` describes, per topic (and per signal where it differs):
the system table's ``stamps``."""

DONE_TOPIC = 'lockstep/done'   # std_msgs/Header: frame_id = participant, stamp = step time
CLOCK_TOPIC = '/clock'         # rosgraph_msgs/Clock: sim time for ROS tools
STEP_TOPIC = 'lockstep/clock'  # rosgraph_msgs/Clock in the axis namespace: the step grant
STOP_TOPIC = 'lockstep/stop'   # std_msgs/String: why the clock gave up on the run
CLOCK_STOPPED = 'the clock stopped the run: '
"""How the error of a node stopped by the clock's ``lockstep/stop`` begins."""
ANOTHER_RUN = 'another run is publishing on '
"""How an error that finds a second run in the same ROS domain and namespace goes on."""


@dataclass(frozen=True)
class TopicCodec:
    """Packs one topic's signals into a JointState and unpacks them."""

    topic: str
    signals: tuple[str, ...]
    fields: tuple[str, ...]

    def arrays(self, values) -> dict[str, list[float]]:
        """Field -> its JointState array for ``values`` (``signals`` order), NaN elsewhere."""
        arrays = {f: [NAN] * len(values) for f in FIELDS}
        for i, (field, value) in enumerate(zip(self.fields, values)):
            arrays[field][i] = value
        return arrays

    def fill(self, msg, values) -> None:
        """Write ``values`` (in ``signals`` order) into a JointState's arrays and names."""
        if len(msg.name) != len(self.signals):
            msg.name = list(self.signals)
        for field, array in self.arrays(values).items():
            setattr(msg, field, array)

    def values(self, names, arrays) -> tuple[float, ...]:
        """Signal values (``signals`` order) from a JointState's names and field arrays."""
        if list(names) != list(self.signals):
            raise ValueError(f'unexpected names {list(names)} (expected '
                             f'{list(self.signals)})')
        try:
            return tuple(float(arrays[f][i]) for i, f in enumerate(self.fields))
        except IndexError:
            raise ValueError(f'arrays shorter than the {len(self.signals)} names') from None


def codecs(module: str) -> list[TopicCodec]:
    """The output topics of ``module`` (an optional one too), with their codecs, in order."""
    table = TOPICS[module] if module in TOPICS else OPTIONAL_TOPICS[module]
    return [TopicCodec(topic, tuple(s for s, _ in entries), tuple(f for _, f in entries))
            for topic, entries in table.items()]


def message_type(topic: str) -> str:
    """The message type of an axis topic (relative to the namespace)."""
    return MESSAGE_TYPES.get(topic, JOINT_STATE)


def publishing_order(module: str) -> list[TopicCodec]:
    """The output topics of ``module`` in the order a host publishes them: its last one last."""
    return sorted(codecs(module), key=lambda c: c.topic == LAST_TOPIC[module])


def input_topics(module: str) -> tuple[str, ...]:
    """The topics ``module`` reads its inputs from, in the order of its first input on each."""
    return tuple(dict.fromkeys(topic for topic, _ in input_sources(module)))


def codec_by_topic() -> dict[str, TopicCodec]:
    """Every axis topic's codec, by topic name (the optional modules' left out)."""
    return {c.topic: c for module in MODULES for c in codecs(module)}


def every_codec() -> dict[str, TopicCodec]:
    """:func:`codec_by_topic` with the optional modules' topics."""
    return {c.topic: c for module in (*MODULES, *OPTIONAL_MODULES) for c in codecs(module)}


def topic_of(module: str, signal: str) -> tuple[str, int]:
    """(topic, index) on which ``module.signal`` is published."""
    for codec in codecs(module):
        if signal in codec.signals:
            return codec.topic, codec.signals.index(signal)
    raise KeyError(f'{module}.{signal} is on no topic')


def input_sources(module: str, present=()) -> list[tuple[str, int]]:
    """For each lockstep input of ``module`` (in order), the (topic, index) that carries it.

    ``present``: the optional modules in the run.  The inputs whose source module is not in
    the run (:func:`unfed_inputs`) are left out.
    """
    feeds = {dst: src for src, dst in WIRING}
    unfed = unfed_inputs(module, present)
    out = []
    for name in module_class(module).input_names():
        if name not in unfed:
            src_module, signal = feeds[f'{module}.{name}'].split('.')
            out.append(topic_of(src_module, signal))
    return out


def unfed_inputs(module: str, present=()) -> tuple[str, ...]:
    """Inputs of ``module`` whose source is an optional module not in the run (``present``).

    Each takes its default (``Module.DEFAULTS``), or from any node (:func:`external_inputs`).
    """
    feeds = {dst: src for src, dst in WIRING}
    return tuple(name for name in module_class(module).DEFAULTS
                 if feeds[f'{module}.{name}'].split('.')[0] not in (*MODULES, *present))


def external_inputs(module: str, present=()) -> dict[str, str]:
    """Inputs of ``module`` no lockstep node feeds -> the topic any node may feed them on.

    ``present``: the optional modules in the run.  ``load.cutting_force`` without the
    ``cutting_force`` module (no profile): the load host applies the latest
    geometry_msgs/WrenchStamped on :data:`CUTTING_TOPIC` at each step boundary (zero
    until one comes).  (The controller's demand without the interpolator is its own.)
    """
    feeds = {dst: src for src, dst in WIRING}
    return {name: CUTTING_TOPIC for name in unfed_inputs(module, present)
            if topic_of(*feeds[f'{module}.{name}'].split('.'))[0] == CUTTING_TOPIC}


def module_class(module: str) -> type[Module]:
    """The class of module ``module``, a core or an optional one."""
    return MODULES[module] if module in MODULES else OPTIONAL_MODULES[module]


def optional_sources(module: str) -> tuple[str, ...]:
    """The optional modules that feed ``module`` when in the run (``load``: cutting_force)."""
    return tuple(dict.fromkeys(src.split('.')[0] for src, dst in WIRING
                               if dst.split('.')[0] == module
                               and src.split('.')[0] in OPTIONAL_MODULES))


def ports(names) -> tuple[tuple[str, str], ...]:
    """``(signal, unit)`` of each ``'topic/signal'``: a law's INPUTS or OUTPUTS.

    A participant's law (``nodes/participant.py``) named by its topics gets its ports
    this way, so that the pure scheduler wires it by these names as well.
    """
    units = {(module, name): unit for module, klass in {**MODULES, **OPTIONAL_MODULES}.items()
             for name, unit in klass.OUTPUTS}
    out = []
    for name in names:
        topic, i = signal_of(name)
        signal = every_codec()[topic].signals[i]
        out.append((signal, units[(publisher_of(topic), signal)]))
    return tuple(out)


def signal_of(name: str) -> tuple[str, int]:
    """(topic, index) of ``'topic/signal'``; ValueError naming it if there is none."""
    topic, _, signal = name.rpartition('/')
    codec = every_codec().get(topic)
    if codec is None:
        raise ValueError(f'{name!r}: {topic!r} is not an axis topic '
                         f"(one of {', '.join(every_codec())})")
    if signal not in codec.signals:
        raise ValueError(f"{name!r}: no signal {signal!r} on {topic} "
                         f"(its signals: {', '.join(codec.signals)})")
    return topic, codec.signals.index(signal)


def publisher_of(topic: str) -> str:
    """The node that publishes ``topic`` (relative to the axis namespace, or /clock)."""
    if topic in (CLOCK_TOPIC, STEP_TOPIC, STOP_TOPIC):
        return CLOCK
    if topic == DONE_TOPIC:
        return ', '.join(OBSERVERS)
    return next(module for module, outputs in {**TOPICS, **OPTIONAL_TOPICS}.items()
                if topic in outputs)


def host_readers(present=()) -> dict[str, set[str]]:
    """Topic -> the module hosts that read it (the clock and the recorder come on top).

    ``present``: the optional modules in the run.
    """
    readers: dict[str, set[str]] = {}
    for module in MODULES:
        for topic, _ in input_sources(module, present):
            readers.setdefault(topic, set()).add(module)
    return readers


def check_table() -> None:
    """Every module output is published exactly once, and with the stamp it describes.

    A topic carries outputs of the module's inputs (``FROM_INPUTS``) only or none; its
    last topic none; every topic says what its stamp describes.
    """
    for module, klass in MODULES.items():
        published = [s for c in codecs(module) for s in c.signals]
        if sorted(published) != sorted(klass.output_names()):
            raise AssertionError(f'{module}: topics do not cover its outputs exactly once')
        for codec in codecs(module):
            of_inputs = {s in klass.FROM_INPUTS for s in codec.signals}
            if len(of_inputs) > 1 or (True in of_inputs and codec.topic == LAST_TOPIC[module]):
                raise AssertionError(f'{codec.topic}: mixes the stamps of two steps')
            if codec.topic not in STAMPS:
                raise AssertionError(f'{codec.topic}: what its stamp describes is not said')


def markdown_table(namespace: str = '/x_axis') -> str:
    """The README's topic table, generated from this module's tables."""
    units = {(m, n): u for m, k in MODULES.items() for n, u in k.OUTPUTS}
    readers = host_readers()
    for module, topic in LAST_TOPIC.items():
        readers.setdefault(topic, set()).add(CLOCK)
    observers, participants = ', '.join(OBSERVERS), ', '.join(PARTICIPANTS)
    rows = ['| topic | type | signals: field (unit) | stamp t_k: what it describes '
            '| publisher | subscribers |',
            '|---|---|---|---|---|---|']
    for module in MODULES:
        for codec in codecs(module):
            signals = ', '.join(f'`{s}`: {f} ({units[(module, s)]})'
                                for s, f in zip(codec.signals, codec.fields))
            subs = ', '.join(sorted(readers.get(codec.topic, set()) | set(OBSERVERS)))
            rows.append(f'| `{namespace}/{codec.topic}` | sensor_msgs/JointState | {signals} '
                        f'| {STAMPS[codec.topic]} | {module} | {subs} |')
    rows.append(f'| `{namespace}/{DONE_TOPIC}` | std_msgs/Header | `frame_id`: participant, '
                f'`stamp`: step completed | the step completed | {observers} | {CLOCK} |')
    rows.append(f'| `{namespace}/{STEP_TOPIC}` | rosgraph_msgs/Clock | `clock`: step k as '
                f't = k dt | the step granted | {CLOCK} | {participants} |')
    rows.append(f'| `{namespace}/{STOP_TOPIC}` | std_msgs/String | `data`: why the clock gave '
                f'up on the run, naming the node | (no stamp) | {CLOCK} | {participants}, '
                f'{observers} |')
    rows.append(f'| `{namespace}/{CUTTING_TOPIC}` | geometry_msgs/WrenchStamped | '
                '`wrench.force.x`: cutting force at the slide (N), positive against positive '
                f'motion; `frame_id` `{CUTTING_FRAME}` | with a profile: the force of step k, '
                'applied in the load\'s update of step k; without: any node\'s, the latest at '
                'each step boundary (not deterministic); recorded with a profile only (the '
                'applied force always: `force_cutting`) | cutting_force (only with a profile), '
                'else any node | load, recorder (with a profile) |')
    interpolator = OPTIONAL_TOPICS['interpolator']
    topic = next(iter(interpolator))
    units = dict(OPTIONAL_MODULES['interpolator'].OUTPUTS)
    signals = ', '.join(f'`{s}`: {f} ({units[s]})' for s, f in interpolator[topic])
    stamp = next(spec.stamps[topic] for spec in OPTIONAL_SYSTEM if topic in spec.stamps)
    rows.append(f'| `{namespace}/{topic}` | sensor_msgs/JointState | {signals}, of the '
                f'axis\'s program letter | {stamp}; recorded with a program only | '
                'interpolator (only with a program) | controller, recorder |')
    rows.append(f'| `{CLOCK_TOPIC}` | rosgraph_msgs/Clock | `clock`: the same sim time, for ROS '
                f'tools (`use_sim_time`) | the step announced | {CLOCK} | {observers} |')
    return '\n'.join(rows)
