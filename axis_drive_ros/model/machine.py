# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The whole axis: every component's parameters, grouped by the node that hosts them.

The configuration file is a ROS 2 parameters file with a single ``/**`` section: ``run``
holds the settings every node shares, then one mapping per component (``slide``,
``motor``, ...), each declared only by the node that hosts it (component names are unique
across nodes).  A single wildcard section is what lets ``-p`` win: rcl files ``-p NAME:=V``
under ``/**`` too, the later value replacing the earlier, whereas a ``/**/<node>`` section
would be applied after ``/**`` and beat it.  The same file feeds ``--ros-args --params-file``
and ``axis-sim``; the older form (run settings flat under ``/**``, one ``/**/<node>``
section per node) is still read.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any

import yaml

from . import yamlfile
from .modules import ControllerModule, DriveModule, LoadModule, Module
from .params import ParameterError, Params, param, unknown_key_hint
from .system import CLOCK, MODULES, OBSERVERS, OPTIONAL, SPECS, TOOLS


@dataclass(frozen=True)
class RunParams(Params):
    exchange_period: float = param(1e-3, 's', 0.0, 1.0, lo_open=True,
                                   desc='lockstep exchange period between the nodes (read-only)')
    internal_step: float = param(1e-4, 's', 0.0, 1.0, lo_open=True,
                                 desc='drive sub-step while the amplifier saturates; '
                                      'exchange_period must be a whole multiple of it')
    duration: float = param(0.6, 's', 0.0, 1e6, lo_open=True, desc='simulated time')
    lockstep_window: int = param(5, 'step', 1, 8, integer=True,
                                 desc='ROS nodes: a node may compute step k once the clock has '
                                      'granted k + 1 - window (1: wait for every grant; 2 or '
                                      'more: one message hop per step, a grant every window - 1 '
                                      'steps; results identical for any value)',
                                 source='bench/lockstep.py: 2 is ~1.4x faster than 1, '
                                        '5 ~1.1x faster than 2')
    batch_scheduling: bool = param(True, desc='ROS node processes run under the SCHED_BATCH '
                                              'policy (Linux, no privilege needed): a node '
                                              'woken by a message does not preempt the one '
                                              'that published it (false: the default policy)',
                                   source='bench/lockstep.py: ~1.3-1.5x the steps/s of the '
                                          'default policy on 2 cores')

    def validate(self):
        ratio = self.exchange_period / self.internal_step
        if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise ParameterError('exchange_period', self.exchange_period,
                                 f'must be a whole multiple of internal_step = '
                                 f'{self.internal_step:g} s')
        if self.duration / self.exchange_period <= 1e-9:   # steps < 1 (as ``steps`` rounds)
            raise ParameterError('duration', self.duration,
                                 f'fewer than one step of exchange_period = '
                                 f'{self.exchange_period:g} s')

    @property
    def substeps(self) -> int:
        return int(round(self.exchange_period / self.internal_step))

    @property
    def steps(self) -> int:
        """Number of exchange steps in the run (t = k * exchange_period, k = 0..steps)."""
        return int(math.ceil(self.duration / self.exchange_period - 1e-9))


SECTIONS: dict[str, dict[str, type[Params]]] = {
    'run': {'': RunParams}, **{spec.name: spec.parameters for spec in (*MODULES, *OPTIONAL)}}
"""Node -> component -> parameter class.  ``run`` is the ``/**`` block all nodes share."""


def _unknown_section_hint(key: str) -> str:
    """Text for a ``--set`` key whose first part names no node.

    A component's parameter without its node (``slide.mass``, as ``ros2 param`` names it)
    gets the node added; anything else the closest node name.
    """
    comp = key.rpartition('.')[0]
    for node, comps in SECTIONS.items():
        if comp and comp in comps:
            return f"unknown section; did you mean '{node}.{key}'?"
    return unknown_key_hint(key.partition('.')[0], SECTIONS).replace('parameter', 'section')


class ConfigError(ValueError):
    """A configuration problem, reported as one line."""


RUN = 'run'
"""ROS name prefix of the run settings every node declares (``run.duration``)."""
RUN_NODES = 'run settings: every node'


def yaml_key(section: str) -> str:
    """The section's key in the older form of the file (``/**/<node>``)."""
    return '/**' if section == 'run' else f'/**/{section}'


RCL_BOOLEANS = frozenset(('y', 'yes', 'true', 'on', 'n', 'no', 'false', 'off'))
"""Words rcl's parameters file parser reads as a boolean (in any case), unless quoted."""


def yaml_scalar(value) -> str:
    """``value`` as one YAML scalar; a double always with a point or exponent.

    A text rcl would read as a boolean is quoted (PyYAML leaves ``y`` and ``n`` bare: the
    choice ``y`` of ``interpolator.program.axis`` reached the nodes as True).
    """
    if isinstance(value, str) and value.lower() in RCL_BOOLEANS:
        return "'" + value + "'"
    text = yaml.safe_dump(value, default_flow_style=True).strip()
    return text.removesuffix('\n...').removesuffix('...').strip()


def component_lines(name: str, params: Params) -> list[str]:
    """A component's mapping under ``ros__parameters``, each value with its unit and range."""
    return [f'    {name}:', *(f'      {key}: {yaml_scalar(getattr(params, key))}  '
                              f'# {spec_note(spec)}' for key, spec in params.specs().items())]


def spec_note(spec) -> str:
    note = f'{spec.range_text()}; {spec.description}'
    return note + (f' [{spec.source}]' if spec.source else '')


COMPONENT_SECTION = {comp: section for section, comps in SECTIONS.items()
                     for comp in comps if comp}
"""Component -> the node (section) hosting it; each component name is used once."""


OTHER_NODES = (CLOCK, *OBSERVERS, *TOOLS)
AXIS_KEY = re.compile(r'/[a-z][a-z0-9_]*/\*\*')
"""A machine file's axis section (:data:`.axes.AXIS_SECTION`), refused in one axis's file."""
"""Nodes whose parameters a run's file may carry but the physics does not use."""


def section_of(key: str) -> str | None:
    key = str(key)
    if key == '/**':
        return 'run'
    name = key.rsplit('/', 1)[-1]
    return name if name in SECTIONS and name != 'run' else None


def override_value(raw: str) -> Any:
    """The value of ``--set KEY=RAW``: ``RAW`` read as a YAML scalar.

    A number YAML leaves as text (``1e3``, ``nan``, ``inf``) is read by ``float``: the
    range check then names it.
    """
    try:
        value = yaml.safe_load(raw)
    except (yaml.YAMLError, ValueError):  # ValueError: an int of > 4300 digits
        value = raw
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            pass
    return value


@dataclass(frozen=True)
class Machine:
    """All parameters of one axis, validated."""

    values: dict[str, dict[str, Params]] = field(default_factory=dict)

    @classmethod
    def default(cls) -> 'Machine':
        return cls.from_nested({})

    @classmethod
    def from_nested(cls, nested: dict[str, dict[str, dict[str, Any]]]) -> 'Machine':
        """Build from ``{section: {component: {name: value}}}`` (missing = default)."""
        values = {}
        for section, components in SECTIONS.items():
            given = nested.get(section, {})
            values[section] = {}
            for comp, klass in components.items():
                prefix = f'{section}.{comp}' if comp else section
                try:
                    values[section][comp] = klass.from_dict(given.get(comp, {}))
                except ParameterError as err:
                    raise err.prefixed(prefix) from None
                except TypeError as err:
                    raise ConfigError(f'{prefix}: {err}') from None
        machine = cls(values)
        for spec in (*MODULES, *OPTIONAL):
            for check in spec.checks:
                check(machine)
        return machine

    def nested(self) -> dict[str, dict[str, dict[str, Any]]]:
        return {s: {c: p.as_dict() for c, p in comps.items()} for s, comps in self.values.items()}

    def __getitem__(self, dotted: str) -> Params:
        section, _, comp = dotted.partition('.')
        return self.values[section][comp]

    def get(self, dotted: str) -> Params | None:
        """The parameters of ``section.component``, None if the system has no such one."""
        section, _, comp = dotted.partition('.')
        return self.values.get(section, {}).get(comp)

    @property
    def run(self) -> RunParams:
        return self.values['run']['']

    def with_overrides(self, assignments: list[str]) -> 'Machine':
        """Apply ``section.component.name=value`` strings (value parsed as YAML)."""
        nested = self.nested()
        for text in assignments:
            key, sep, raw = text.partition('=')
            if not sep:
                raise ConfigError(f"--set {text!r}: expected section.key=value")
            parts = key.strip().split('.')
            section = parts[0]
            if section not in SECTIONS:
                raise ParameterError(key, raw, _unknown_section_hint(key.strip()))
            comps = SECTIONS[section]
            comp, name = ('', parts[1]) if section == 'run' and len(parts) == 2 else (
                '.'.join(parts[1:-1]), parts[-1])
            if comp not in comps:
                raise ParameterError(key, raw, unknown_key_hint(comp, comps)
                                     .replace('parameter', 'component'))
            nested[section][comp][name] = override_value(raw)
        return Machine.from_nested(nested)

    # Files ---------------------------------------------------------------------------
    @classmethod
    def load(cls, path: str, node_parameters=None) -> 'Machine':
        """Read a ROS 2 parameters file; every error is one line naming the file.

        ``node_parameters(node)``, if given, names the parameters a node declares besides
        the machine's (a run's ``config.yaml`` holds those given with ``--ros-param``):
        they are skipped in that node's section.
        """
        doc = read_document(path)
        try:
            return cls.from_nested(parse_parameter_file(doc, node_parameters))
        except (ParameterError, ConfigError) as err:
            raise ConfigError(f'{path}: {err}') from None

    def to_yaml(self) -> str:
        """The parameters file, with unit, range and source as a comment on each line.

        Everything sits in one ``/**`` section (see the module docstring: ``-p`` then wins).
        """
        lines = ['# axis_drive_ros default machine: a Beaver-VC35-class X axis, belt-coupled.',
                 '# Generated by `axis-sim params --yaml`; every value is SI (REP 103).',
                 '# Comments give unit, allowed range and source of each value.',
                 '# One /** section: a -p NAME:=VALUE after --params-file overrides it.',
                 '/**:', '  ros__parameters:']
        for section, comps in self.values.items():
            lines.append(f'    # {RUN_NODES if section == "run" else "node " + section}')
            for comp, p in comps.items():
                lines += component_lines(comp or RUN, p)
        return '\n'.join(lines) + '\n'

    # Building ------------------------------------------------------------------------
    def build_modules(self, made: dict | None = None) -> tuple[Module, ...]:
        """The modules, in the system table's order (controller, drive, load).

        ``made``: shared by many machines' builds, a module or component of the same
        parameter objects as one built before is that one (``ModuleSpec.build``).
        """
        return tuple(self.build(name, made) for name in SPECS)

    def build(self, module: str, made: dict | None = None) -> Module:
        """Module ``module`` (an optional one too), built from its section's parameters."""
        spec = SPECS.get(module) or next(s for s in OPTIONAL if s.name == module)
        return spec.build(self.values[module], self.run, self.optional_modules(), made)

    def build_controller(self) -> ControllerModule:
        return self.build('controller')

    def build_drive(self) -> DriveModule:
        return self.build('drive')

    def optional_modules(self) -> tuple[str, ...]:
        """The optional modules (``system.OPTIONAL``) the run has, in the table's order.

        The cut's with a profile, the interpolator with a program.
        """
        present = {'cutting_force': self.values['cutting_force']['cutting'].profile != 'none',
                   'interpolator': bool(self.values['interpolator']['program'].file)}
        return tuple(spec.name for spec in OPTIONAL if present[spec.name])

    def build_optional(self) -> tuple[Module, ...]:
        """The optional modules the run has (:meth:`optional_modules`), built."""
        return tuple(self.build(name) for name in self.optional_modules())

    def build_load(self) -> LoadModule:
        return self.build('load')


def read_document(path: str) -> Any:
    """The YAML document of the parameters file ``path``; ConfigError, one line, if unreadable."""
    try:
        with open(path, encoding='utf-8') as f:
            doc = yamlfile.load(yamlfile.read_text(f))
    except yamlfile.TooLarge as err:
        raise ConfigError(f'{path}: {err}') from None
    except OSError as err:
        raise ConfigError(f'{path}: cannot read: {err.strerror}') from None
    except UnicodeDecodeError as err:
        raise ConfigError(f'{path}: not a text file (byte {err.start}: not UTF-8); '
                          'expected a ROS 2 parameters file (YAML)') from None
    except yaml.YAMLError as err:
        mark = getattr(err, 'problem_mark', None)
        where = f' at line {mark.line + 1}, column {mark.column + 1}' if mark else ''
        problem = getattr(err, 'problem', None) or 'invalid YAML'
        raise ConfigError(f'{path}: malformed YAML{where}: {problem}') from None
    except ValueError as err:  # PyYAML: an integer of more than 4300 digits
        raise ConfigError(f'{path}: malformed YAML: {str(err).split(":")[0]}') from None
    return doc


def parse_parameter_file(doc: Any, node_parameters=None) -> dict[str, dict[str, dict[str, Any]]]:
    """ROS 2 parameters document -> ``{section: {component: {name: value}}}``.

    Reads the single ``/**`` form and the older one (flat run settings under ``/**``,
    ``/**/<node>`` sections); the sections of the other nodes are skipped.
    """
    if doc is None:
        return {}
    if not isinstance(doc, dict):
        raise ConfigError('top level must be a mapping of node names')
    nested: dict[str, dict[str, dict[str, Any]]] = {}
    for key, block in doc.items():
        section = section_of(key)
        if section is None and str(key).rsplit('/', 1)[-1] in OTHER_NODES:
            continue
        if section is None and AXIS_KEY.fullmatch(str(key)):
            raise ConfigError(f'{key}: an axis of a machine of several axes; this command '
                              "takes one axis's file (config/axis.yaml's form): "
                              '`axis-sim run --machine FILE` runs a machine')
        if section is None:
            known = [yaml_key(s) for s in SECTIONS]
            raise ConfigError(f'{key}: ' + unknown_key_hint(str(key), known)
                              .replace('parameter', 'node section')
                              + f" (one of {', '.join(known)}, or a node's full name)")
        if not isinstance(block, dict) or set(block) != {'ros__parameters'}:
            raise ConfigError(f'{key}: expected a single ros__parameters mapping')
        params = block['ros__parameters'] or {}
        if not isinstance(params, dict):
            raise ConfigError(f'{key}: ros__parameters must be a mapping')
        if section == 'run':
            _read_wildcard_section(params, nested)
        else:
            for comp, values in params.items():
                if comp in SECTIONS[section] or not (
                        node_parameters and comp in node_parameters(section)):
                    _read_component(section, comp, values, nested)
    return nested


def _read_wildcard_section(params: dict, nested: dict) -> None:
    """``/**``: ``run`` and every component (or, in the older form, flat run settings)."""
    run_names = SECTIONS['run'][''].specs()
    for name, value in params.items():
        if name == RUN:
            if not isinstance(value, dict):
                raise ConfigError('run: expected a mapping of parameters')
            nested.setdefault('run', {}).setdefault('', {}).update(value)
        elif name in COMPONENT_SECTION:
            _read_component(COMPONENT_SECTION[name], name, value, nested)
        elif name in run_names or not isinstance(value, dict):
            nested.setdefault('run', {}).setdefault('', {})[name] = value
        else:
            raise ParameterError(str(name), '...', unknown_key_hint(
                str(name), [RUN, *COMPONENT_SECTION]).replace('parameter', 'component'))


def _read_component(section: str, comp: Any, values: Any, nested: dict) -> None:
    comps = SECTIONS[section]
    if comp not in comps or not comp:
        raise ParameterError(f'{section}.{comp}', values, unknown_key_hint(str(comp), comps)
                             .replace('parameter', 'component'))
    if not isinstance(values, dict):
        raise ConfigError(f'{section}.{comp}: expected a mapping of parameters')
    nested.setdefault(section, {})[comp] = dict(values)
