# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""What a bag says about its topics, from one table: names, types, schemas, QoS, hashes.

Both the MCAP channels (schema text, ``offered_qos_profiles``, ``topic_type_hash``) and
``metadata.yaml`` are generated from the :class:`TopicSpec` list of :func:`bag_topics`, so
the two can never disagree (rosbags, reading a bag directory, silently drops a topic whose
QoS or type differs between them).

The conventions are rosbag2's (Jazzy, ``rosbag2_storage_mcap``):

- schema name ``pkg/msg/Type``, encoding ``ros2msg``, data the complete definition: the
  type's ``.msg`` file, then every dependency once (depth first, in sorted order), each
  after a line of 80 ``=`` and ``MSG: pkg/msg/Type`` (``docs/message_definition_encoding.md``);
- ``topic_type_hash`` / ``type_description_hash``: the RIHS01 hash from the type's
  ``.json`` type description;
- ``offered_qos_profiles``: the publishers' QoS as the middleware reports it for a
  matched endpoint (what ``ros2 bag record`` stores): history ``unknown`` and depth 0
  (not reported), unspecified durations as infinite, liveliness ``automatic``.
"""

from __future__ import annotations

import functools
import json
import os
import re
from dataclasses import dataclass

import yaml

from ..interface import qos
from ..interface.cdr import (  # noqa: F401 - JOINT_STATE re-exported
    CLOCK,
    JOINT_STATE,
    SHARE,
    STRING,
    TF_MESSAGE,
)
from ..interface.topics import CLOCK_TOPIC, codec_by_topic, codecs, message_type
from ..interface.urdf import JOINT_STATES_TOPIC, ROBOT_DESCRIPTION_TOPIC, TF_TOPIC

DELIMITER = '=' * 80 + '\n'
INFINITE = {'sec': 9223372036, 'nsec': 854775807}   # RMW_DURATION_INFINITE
PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
              'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}
FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
"""rosbag2's ``MSG_FIELD_TYPE_REGEX``: the type at the start of each field line."""


@dataclass(frozen=True)
class TopicSpec:
    """One recorded topic, as both the MCAP channel and ``metadata.yaml`` describe it."""

    name: str
    type: str
    offered_qos_profiles: tuple[dict, ...]

    @property
    def type_description_hash(self) -> str:
        return type_hash(self.type)

    @property
    def qos_yaml(self) -> str:
        """``offered_qos_profiles`` as YAML text: the MCAP channel metadata value."""
        return yaml.safe_dump(list(self.offered_qos_profiles), sort_keys=False,
                              default_flow_style=False).strip()

    def channel_metadata(self) -> dict[str, str]:
        return {'offered_qos_profiles': self.qos_yaml,
                'topic_type_hash': self.type_description_hash}

    def topic_metadata(self) -> dict:
        """The ``topic_metadata`` entry of ``metadata.yaml`` (rosbag2 version 9)."""
        return {'name': self.name, 'type': self.type, 'serialization_format': 'cdr',
                'offered_qos_profiles': [dict(q) for q in self.offered_qos_profiles],
                'type_description_hash': self.type_description_hash}


def _duration(ns: int) -> dict:
    return dict(INFINITE) if ns == 0 else {'sec': ns // 1_000_000_000, 'nsec': ns % 1_000_000_000}


def offered_qos(profile: qos.Qos) -> dict:
    """A publisher's QoS as the rmw reports it for the endpoint (version 9)."""
    liveliness = profile.liveliness
    return {'history': 'unknown', 'depth': 0,
            'reliability': profile.reliability,
            'durability': profile.durability,
            'deadline': _duration(profile.deadline_ns),
            'lifespan': _duration(profile.lifespan_ns),
            'liveliness': 'automatic' if liveliness == 'system_default' else liveliness,
            'liveliness_lease_duration': _duration(profile.liveliness_lease_duration_ns),
            'avoid_ros_namespace_conventions': bool(profile.avoid_ros_namespace_conventions)}


def full_name(namespace: str, topic: str) -> str:
    """``topic`` resolved in ``namespace`` (absolute names stay as they are)."""
    if topic.startswith('/'):
        return topic
    return namespace.rstrip('/') + '/' + topic


def bag_topics(namespace: str, optional=()) -> list[TopicSpec]:
    """Every recorded topic in the order a step's messages are written: /clock first.

    ``optional``: the optional modules in the run (``Machine.optional_modules()``); their
    topics come last (the cut's WrenchStamped).
    """
    specs = [TopicSpec(CLOCK_TOPIC, CLOCK, (offered_qos(qos.CLOCK),))]
    specs += [TopicSpec(full_name(namespace, topic), message_type(topic),
                        (offered_qos(qos.LOCKSTEP),))
              for topic in [*codec_by_topic(), *(c.topic for m in optional for c in codecs(m))]]
    return specs


def machine_topics(axes: dict[str, tuple[str, ...]]) -> list[TopicSpec]:
    """:func:`bag_topics` of a machine of several axes: /clock, then axis after axis.

    ``axes``: axis (``x_axis``) -> its optional modules; each axis's topics are
    :func:`bag_topics`'s in its namespace ``/<axis>``.
    """
    return [bag_topics('/')[0]] + [spec for axis, optional in axes.items()
                                   for spec in bag_topics(f'/{axis}', optional)[1:]]


def axes_parameter(axes: dict[str, tuple[str, ...]]) -> list[str]:
    """The recorder's ``axes`` parameter for :func:`machine_topics`'s ``axes``.

    One string per axis: its name, then its optional modules, space-separated.
    """
    return [' '.join((axis, *optional)) for axis, optional in axes.items()]


def parse_axes_parameter(entries) -> dict[str, tuple[str, ...]]:
    """:func:`axes_parameter` read back ('' entries: none)."""
    return {words[0]: tuple(words[1:]) for words in (e.split() for e in entries) if words}


MACHINE_STATE_TOPICS = (
    (JOINT_STATES_TOPIC, JOINT_STATE, qos.MACHINE_STATE),
    (TF_TOPIC, TF_MESSAGE, qos.MACHINE_STATE),
    (ROBOT_DESCRIPTION_TOPIC, STRING, qos.ROBOT_DESCRIPTION),
)
"""The machine's topics (:mod:`axis_drive_ros.interface.urdf`), recorded after the axes':
made by the recorder from each step's messages (by the pure run from the same)."""
ONCE_TOPICS = (ROBOT_DESCRIPTION_TOPIC,)
"""Topics with one message, at step 0; every other topic has one at every step."""


def machine_state_topics() -> list[TopicSpec]:
    """The :data:`MACHINE_STATE_TOPICS`' entries, after :func:`bag_topics`'s in a bag."""
    return [TopicSpec(name, kind, (offered_qos(profile),)) for name, kind, profile in
            MACHINE_STATE_TOPICS]


def normalize(type_name: str, package: str | None = None) -> str:
    """``pkg/Type``, ``pkg/msg/Type`` or (inside ``package``) ``Type`` -> ``pkg/msg/Type``."""
    parts = type_name.split('/')
    if len(parts) == 1:
        parts = [package, 'msg', parts[0]]
    elif len(parts) == 2:
        parts = [parts[0], 'msg', parts[1]]
    return '/'.join(parts)


def _interface_file(type_name: str, suffix: str) -> str:
    package, kind, name = normalize(type_name).split('/')
    return os.path.join(SHARE, package, kind, name + suffix)


@functools.lru_cache(maxsize=None)
def msg_text(type_name: str) -> str:
    with open(_interface_file(type_name, '.msg'), encoding='utf-8') as f:
        return f.read()


def dependencies(type_name: str) -> list[str]:
    """The non-primitive field types of ``type_name``'s .msg, normalised, sorted."""
    package = type_name.split('/')[0]
    found = {normalize(t, package) for t in FIELD_TYPE.findall(msg_text(type_name))
             if t not in PRIMITIVES}
    return sorted(found)


@functools.lru_cache(maxsize=None)
def message_definition(type_name: str) -> str:
    """The complete ``ros2msg`` definition of ``type_name`` (rosbag2's schema data)."""
    seen: set[str] = set()

    def append(name: str) -> str:
        text = msg_text(name)
        for dep in dependencies(name):
            if dep not in seen:
                seen.add(dep)
                text += '\n' + DELIMITER + f'MSG: {dep}\n' + append(dep)
        return text

    return append(normalize(type_name))


@functools.lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """The RIHS01 type hash of ``type_name`` from its installed type description."""
    with open(_interface_file(type_name, '.json'), encoding='utf-8') as f:
        hashes = json.load(f)['type_hashes']
    name = normalize(type_name)
    return next(h['hash_string'] for h in hashes if h['type_name'] == name)
