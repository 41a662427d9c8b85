# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""YAML as the configuration files are read: safe, and a repeated key is an error.

PyYAML's ``safe_load`` keeps the last of two equal keys in one mapping without a word,
so a parameter set twice in a file silently takes the second value.  ROS's own
parameter-file parser (rcl_yaml_param_parser) is no guide either, so the rule here is
the YAML 1.2 one: mapping keys are unique.
"""

from __future__ import annotations

from typing import IO, Any

import yaml

MAX_CHARS = 1 << 20
"""Longest configuration file read (the full parameters file is ~10 kB)."""


class TooLarge(Exception):
    """A configuration file longer than :data:`MAX_CHARS` (or endless: ``/dev/zero``)."""


def read_text(f: IO[str]) -> str:
    """The text of ``f``, at most :data:`MAX_CHARS`; TooLarge beyond.

    A pipe (``--config <(...)``) reads as well as a file; a device that never ends is
    refused once the limit is passed instead of read until memory runs out.
    """
    text = f.read(MAX_CHARS + 1)
    if len(text) > MAX_CHARS:
        raise TooLarge(f'more than {MAX_CHARS} characters: too large for a parameters file')
    return text


class UniqueKeyLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that refuses a key repeated within one mapping, naming both lines."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            self.refuse_repeated_keys(node)
        return super().construct_mapping(node, deep)

    def refuse_repeated_keys(self, node: yaml.MappingNode) -> None:
        """A key written twice in this mapping (a merged ``<<`` key may be overridden)."""
        first: dict[Any, yaml.Mark] = {}
        for key_node, _ in node.value:
            if key_node.tag == 'tag:yaml.org,2002:merge':
                continue
            key = self.construct_object(key_node, deep=True)
            try:
                mark = first.setdefault(key, key_node.start_mark)
            except TypeError:                   # unhashable: SafeLoader says so itself
                continue
            if mark is not key_node.start_mark:
                raise yaml.constructor.ConstructorError(
                    None, None, f'duplicate key {key!r} (first at line {mark.line + 1}, '
                    f'column {mark.column + 1})', key_node.start_mark)


def load(stream: str | IO) -> Any:
    """The document in ``stream``, as ``yaml.safe_load`` but refusing repeated keys.

    Raises
    ------
    yaml.YAMLError
        Malformed YAML or a repeated key (``problem_mark`` says where).
    ValueError
        A value PyYAML cannot convert (an integer of more than 4300 digits).
    """
    return yaml.load(stream, Loader=UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass
