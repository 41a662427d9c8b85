# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Parameter declaration: every field carries its unit, valid range, meaning and source.

Each component has one frozen dataclass of parameters built from :func:`param` fields.
Construction validates every field, so an out-of-range value never reaches the physics.
The YAML defaults, ROS parameter descriptors and the parameter table of
docs/parameters.md are generated from these declarations.
"""

from __future__ import annotations

import dataclasses
import math
import reprlib
from dataclasses import dataclass, field
from typing import Any


class ParameterError(ValueError):
    """A parameter value outside its declared type or range; the message is one line."""

    def __init__(self, key: str, value: Any, allowed: str):
        self.key, self.value, self.allowed = key, value, allowed
        super().__init__(f'{key} = {shown(value)}: {allowed}')

    def prefixed(self, prefix: str) -> 'ParameterError':
        """Return the same error with the key qualified by ``prefix``."""
        return ParameterError(f'{prefix}.{self.key}', self.value, self.allowed)


_SHORT = reprlib.Repr()
_SHORT.maxlevel, _SHORT.maxlist, _SHORT.maxdict, _SHORT.maxtuple, _SHORT.maxset = 3, 4, 4, 4, 4
_SHORT.maxstring = _SHORT.maxother = _SHORT.maxlong = 60


def shown(value: Any, limit: int = 40) -> str:
    """``repr(value)`` cut to ``limit`` characters (a 400-digit number stays one short line).

    A container's repr is bounded (:mod:`reprlib`): YAML aliases can make a 1 kB file a
    list of 2**40 items, whose full repr would never end.
    """
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10 ** limit:
        digits = str(abs(value))
        return f'{"-" if value < 0 else ""}{digits[:12]}... ({len(digits)} digits)'
    text = _SHORT.repr(value) if isinstance(value, (list, tuple, dict, set)) else repr(value)
    return text if len(text) <= limit else text[:limit - 3] + '...'


@dataclass(frozen=True)
class Spec:
    """Declaration of one parameter."""

    unit: str
    lo: float | None
    hi: float | None
    description: str
    source: str
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[str, ...] = ()
    integer: bool = False
    boolean: bool = False
    tunable: bool = False
    text: bool = False

    def range_text(self) -> str:
        """Allowed values in interval notation, with the unit."""
        if self.boolean:
            return 'true or false'
        if self.text:
            return 'text'
        if self.choices:
            return 'one of ' + ', '.join(self.choices)
        lo = '-inf' if self.lo is None else f'{self.lo:g}'
        hi = 'inf' if self.hi is None else f'{self.hi:g}'
        text = ('(' if self.lo_open or self.lo is None else '[') + f'{lo}, {hi}'
        text += ')' if self.hi_open or self.hi is None else ']'
        unit = '' if self.unit in ('', '1') else self.unit
        return f'{text} {unit}'.rstrip()

    def check(self, name: str, value: Any) -> Any:
        """Return ``value`` converted to the declared type, or raise ParameterError."""
        if self.boolean:
            if not isinstance(value, bool):
                raise ParameterError(name, value, 'must be true or false')
            return value
        if self.choices:
            if value not in self.choices:
                raise ParameterError(name, value, f'must be {self.range_text()}')
            return value
        if self.text:
            if not isinstance(value, str):
                raise ParameterError(name, value, 'must be text')
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            kind = 'an integer' if self.integer else 'a number'
            raise ParameterError(name, value, f'must be {kind} in {self.range_text()}')
        if isinstance(value, float) and not math.isfinite(value):
            raise ParameterError(name, value, f'must be finite, in {self.range_text()}')
        if self.integer:
            if isinstance(value, float) and not value.is_integer():
                raise ParameterError(name, value, f'must be an integer in {self.range_text()}')
            value = int(value)
        else:
            original = value
            try:
                value = float(value)
            except OverflowError:  # an int too large for a float
                raise ParameterError(name, original,
                                     f'must be finite, in {self.range_text()}') from None
        below = self.lo is not None and (value <= self.lo if self.lo_open else value < self.lo)
        above = self.hi is not None and (value >= self.hi if self.hi_open else value > self.hi)
        if below or above:
            raise ParameterError(name, value, f'out of range {self.range_text()}')
        return value


def param(default, unit='', lo=None, hi=None, *, desc, source='', lo_open=False,
          hi_open=False, choices=(), integer=False, tunable=False):
    """Declare a dataclass field with its unit, range, description and source.

    A boolean default declares a boolean parameter; ``choices`` a string enumeration, a
    string default without them free text (a file name);
    ``tunable`` a parameter that may change during a run (a loop gain), applied at a
    step boundary.
    """
    boolean = isinstance(default, bool)
    spec = Spec(unit, lo, hi, desc, source, lo_open, hi_open, tuple(choices), integer, boolean,
                tunable, isinstance(default, str) and not choices)
    return field(default=default, metadata={'spec': spec})


class Params:
    """Mixin for frozen parameter dataclasses: validation and introspection."""

    def __post_init__(self):
        for f in dataclasses.fields(self):
            value = f.metadata['spec'].check(f.name, getattr(self, f.name))
            object.__setattr__(self, f.name, value)
        self.validate()

    def validate(self) -> None:
        """Cross-field checks; override where fields constrain each other."""

    @classmethod
    def specs(cls) -> dict[str, Spec]:
        """Declared parameters by name, in declaration order."""
        return {f.name: f.metadata['spec'] for f in dataclasses.fields(cls)}

    @classmethod
    def from_dict(cls, values: dict[str, Any]):
        """Build from a mapping, refusing unknown names with a closest-name suggestion."""
        known = cls.specs()
        for name in values:
            if name not in known:
                raise ParameterError(name, values[name], unknown_key_hint(name, known))
        return cls(**values)

    def as_dict(self) -> dict[str, Any]:
        """Field values by name."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def replace(self, **changes):
        """Copy with some fields changed (validated)."""
        return dataclasses.replace(self, **changes)


def unknown_key_hint(name: str, known) -> str:
    """Text for an unknown key, suggesting the closest known one."""
    import difflib
    close = difflib.get_close_matches(name, list(known), n=1, cutoff=0.5)
    hint = f"; did you mean '{close[0]}'?" if close else ''
    return 'unknown parameter' + hint


def check_option(name: str, value: Any, unit: str = '', lo=None, hi=None, **bounds) -> Any:
    """``value`` of a command-line option, checked as a parameter's.

    Raises ParameterError naming ``name``, the value and ``[lo, hi] unit``; ``bounds``
    are ``lo_open``, ``hi_open`` and ``integer``, as for :func:`param`.
    """
    return Spec(unit, lo, hi, '', '', **bounds).check(name, value)
