# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A machine of several axes: each axis an instance of the system table, on one clock.

The machine file (``config/xyz.yaml``) is a ROS 2 parameters file: its ``/**`` section is
the default every axis shares (the run settings, and any component's parameters: the
single-axis file's form, :mod:`~axis_drive_ros.model.machine`), and one ``/<axis>/**``
section per axis (``/x_axis/**``, ``/y_axis/**``, ...), in the order the axes are built,
stepped and recorded, holds what that axis has of its own: components (``slide``,
``position_controller``, ...) in the same form as under ``/**``.  The run settings are
the machine's (one clock): an axis section has none.  ``--set KEY=VALUE`` sets
``KEY`` on every axis, ``--set AXIS.KEY=VALUE`` on one (after those); either beats the file.

Why not hand the file to the nodes as it is: rcl applies a ``/x_axis/**`` section after
``/**`` and after every ``-p NAME:=VALUE`` (``-p`` is filed under ``/**``), so a value of
the axis section would beat the user's ``-p`` (checked on Jazzy's rclpy).  Each axis's
nodes get their axis resolved into one ``/**`` file instead (``runner.write_axes_params``),
as a single-axis run's do, and ``-p`` wins there.

Public API (what the interpolator, the URDF's ``/joint_states`` and the plots build on):

- :class:`Axes`: ``Axes.load(path)``, ``axes.names`` (``('x_axis', 'y_axis', 'z_axis')``,
  also the joint names), ``axes[name]`` the axis's own
  :class:`~axis_drive_ros.model.machine.Machine`, ``axes.run`` the shared run settings,
  :meth:`Axes.modules` (module name -> built module, every axis's),
  :meth:`Axes.wiring` (every axis's copy of :data:`~.system.WIRING`).
- Module names: ``module_name('y_axis', 'drive')`` is ``'y_axis/drive'``, the axis's
  namespace and the node's name (its topics are ``/y_axis/<topic>``);
  :func:`split_name` inverts it.  A Trace of several axes is keyed by these names
  (``trace['y_axis/drive.speed']``); :func:`axis_trace` gives one axis's Trace keyed as a
  single axis's run (``'drive'``), :func:`trace_axes` the axes a Trace holds.  A machine
  of one axis is the single-axis run: plain names, the default bag.
- :func:`simulate_axes`: the pure scheduler on every axis's modules and wiring;
  ``runner.run_axes_processes`` / ``run_axes_in_process`` the ROS modes (nodes
  ``/<axis>/<module>``, ``runner.axes_participants``), the same bits.
- Reading a machine's bag: ``bag.reader.read_run(path).trace`` is the machine's Trace
  (``axis_trace`` per axis); ``analysis.analyze.AxesDigest`` each axis's metrics.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

from .machine import (
    COMPONENT_SECTION,
    RUN,
    SECTIONS,
    ConfigError,
    Machine,
    RunParams,
    component_lines,
    parse_parameter_file,
    read_document,
)
from .modules import Module
from .params import ParameterError, unknown_key_hint
from .scheduler import LockstepScheduler, Trace
from .system import WIRING

AXIS_SECTION = re.compile(r'/([a-z][a-z0-9_]*)/\*\*')
"""An axis's section in the machine file: ``/<axis>/**``, the axis a ROS name token."""
AXIS_NAME = re.compile(r'[a-z][a-z0-9_]*')
PROGRAM_AXIS = re.compile(r'([xyz])_axis')
"""An axis a part program drives: ``x_axis`` follows the program's X."""
SEPARATOR = '/'


def module_name(axis: str, module: str) -> str:
    """The name of an axis's module: ``'x_axis/controller'`` (its node's full name, no '/')."""
    return f'{axis}{SEPARATOR}{module}'


def split_name(name: str) -> tuple[str | None, str]:
    """``(axis, module)`` of a module name; ``(None, name)`` for a single axis's."""
    axis, sep, module = name.rpartition(SEPARATOR)
    return (axis, module) if sep else (None, name)


def axis_wiring(axis: str, wiring=WIRING) -> tuple[tuple[str, str], ...]:
    """The system table's wiring between the modules of one axis."""
    return tuple((module_name(axis, src), module_name(axis, dst)) for src, dst in wiring)


def trace_axes(trace: Trace) -> tuple[str, ...]:
    """The axes whose modules ``trace`` holds, in order; () for a single axis's run."""
    return tuple(dict.fromkeys(a for a, _ in map(split_name, trace.outputs) if a is not None))


def axis_trace(trace: Trace, axis: str) -> Trace:
    """One axis's outputs of a machine's Trace, keyed as a single axis's run (``'drive'``).

    A single axis's Trace (plain names) is its own only axis's.
    """
    if not trace_axes(trace):
        return trace
    outputs = {module: values for (a, module), values in
               ((split_name(name), values) for name, values in trace.outputs.items())
               if a == axis}
    if not outputs:
        raise KeyError(f'no axis {axis!r} in the run (its axes: {", ".join(trace_axes(trace))})')
    return Trace(trace.dt, outputs, trace.stepping_wall_time, trace.first_step)


def is_machine_file(path: str) -> bool:
    """Whether the parameters file at ``path`` lists axes (``/<axis>/**`` sections).

    ConfigError, one line, if it cannot be read.
    """
    doc = read_document(path)
    return isinstance(doc, dict) and any(AXIS_SECTION.fullmatch(str(k)) for k in doc)


def _merge(shared: dict, own: dict) -> dict:
    """``{section: {component: {name: value}}}``: ``own``'s values over ``shared``'s."""
    out = {s: {c: dict(v) for c, v in comps.items()} for s, comps in shared.items()}
    for section, comps in own.items():
        for comp, values in comps.items():
            out.setdefault(section, {}).setdefault(comp, {}).update(values)
    return out


def names_a_program(shared: dict, own: dict[str, dict]) -> bool:
    """Whether the machine file names a part program (``interpolator.program.file``)."""
    return any(values.get('interpolator', {}).get('program', {}).get('file')
               for values in (shared, *own.values()))


def program_letter_defaults(names) -> dict:
    """``{section: {component: {name: value}}}`` each axis's interpolator follows by default.

    Axes named ``x_axis``, ``y_axis``, ``z_axis``: the program's axes are the machine's
    (``machine_axes: xy``), each axis follows its own letter; per axis.  Other names: none.
    """
    letters = [match.group(1) for match in map(PROGRAM_AXIS.fullmatch, names) if match]
    if len(letters) < len(names):
        return {name: {} for name in names}
    return {name: {'interpolator': {'program': {'machine_axes': ''.join(letters),
                                                'axis': letter}}}
            for name, letter in zip(names, letters)}


def sets_a_program(assignments: list[str]) -> bool:
    """Whether ``--set`` names a part program (``[AXIS.]interpolator.program.file=...``)."""
    return any(text.partition('=')[0].strip().split('.')[-3:] ==
               ['interpolator', 'program', 'file'] for text in assignments)


def letter_assignments(defaults: dict) -> list[str]:
    """:func:`program_letter_defaults`' values of one axis as ``--set`` assignments."""
    program = defaults.get('interpolator', {}).get('program', {})
    return [f'interpolator.program.{name}={value}' for name, value in program.items()]


@dataclass(frozen=True)
class Axes:
    """The axes of one machine, each validated as an axis, sharing one run.

    ``shared``: the ``/**`` values as given, ``own``: each axis's values as given
    (``{section: {component: {name: value}}}``); :attr:`machines` the result.
    """

    shared: dict
    own: dict[str, dict]
    machines: dict[str, Machine]

    @classmethod
    def from_nested(cls, shared: dict, own: dict[str, dict]) -> 'Axes':
        if not own:
            raise ConfigError('no axis section (/x_axis/**: ...): a machine file lists its '
                              'axes')
        machines = {}
        defaults = program_letter_defaults(own) if names_a_program(shared, own) else {}
        for axis, values in own.items():
            if RUN in values:
                raise ConfigError(f'/{axis}/**: run: the run settings are the machine\'s '
                                  '(one clock): put them under /**')
            try:
                machines[axis] = Machine.from_nested(
                    _merge(_merge(defaults.get(axis, {}), shared), values))
            except ParameterError as err:
                raise err.prefixed(axis) from None
            except ConfigError as err:
                raise ConfigError(f'{axis}: {err}') from None
        return cls(shared, own, machines)

    @classmethod
    def load(cls, path: str, node_parameters=None) -> 'Axes':
        """Read a machine file; every error is one line naming the file."""
        doc = read_document(path)
        try:
            return cls.from_document(doc, node_parameters)
        except (ParameterError, ConfigError) as err:
            raise ConfigError(f'{path}: {err}') from None

    @classmethod
    def from_document(cls, doc: Any, node_parameters=None) -> 'Axes':
        if not isinstance(doc, dict):
            raise ConfigError('top level must be a mapping of node names')
        own = {}
        for key, block in doc.items():
            match = AXIS_SECTION.fullmatch(str(key))
            if match:
                try:
                    own[match.group(1)] = parse_parameter_file({'/**': block}, node_parameters)
                except ParameterError as err:
                    raise err.prefixed(match.group(1)) from None
                except ConfigError as err:
                    raise ConfigError(f'{key}: {err}') from None
            elif str(key).endswith('/**') and str(key).count('/') == 2:
                raise ConfigError(f'{key}: not an axis section: an axis is named by lower-case '
                                  'letters, digits and _, starting with a letter (/x_axis/**)')
        shared = parse_parameter_file({k: v for k, v in doc.items()
                                       if not AXIS_SECTION.fullmatch(str(k))}, node_parameters)
        return cls.from_nested(shared, own)

    @property
    def names(self) -> tuple[str, ...]:
        """The axes (``x_axis``, ...): their namespaces without the ``/``, and joint names."""
        return tuple(self.machines)

    def __getitem__(self, axis: str) -> Machine:
        return self.machines[axis]

    def __len__(self) -> int:
        return len(self.machines)

    @property
    def run(self) -> RunParams:
        return next(iter(self.machines.values())).run

    def with_overrides(self, assignments: list[str]) -> 'Axes':
        """``--set``: ``KEY=VALUE`` on every axis, ``AXIS.KEY=VALUE`` on that one (after).

        A refused value of one axis's is named with its axis (``y_axis.load.slide.mass``).
        """
        every, own = [], {axis: [] for axis in self.names}
        for text in assignments:
            first, dot, rest = text.partition('.')
            if first in self.machines and dot:
                own[first].append(rest)
            elif first in (*SECTIONS, *COMPONENT_SECTION):
                every.append(text)
            else:
                raise ParameterError(text.partition('=')[0], text.partition('=')[2],
                                     unknown_key_hint(first, (*self.names, *SECTIONS)).replace(
                                         'parameter', f'axis or section {first!r}'))
        letters = program_letter_defaults(self.names) if sets_a_program(assignments) else {}
        machines = {}
        for axis, machine in self.machines.items():
            first = [*letter_assignments(letters.get(axis, {})), *every]
            machine = machine.with_overrides(first) if first else machine
            try:
                machines[axis] = machine.with_overrides(own[axis]) if own[axis] else machine
            except ParameterError as err:
                raise err.prefixed(axis) from None
        if len({m.run for m in machines.values()}) > 1:
            raise ConfigError("--set: the run settings are the machine's (one clock); "
                              'set them without an axis: --set run.NAME=VALUE')
        return Axes(self.shared, self.own, machines)

    def modules(self) -> dict[str, Module]:
        """Every axis's modules (the optional ones it has), by module name, in run order."""
        out = {}
        for axis, machine in self.machines.items():
            for module in (*machine.build_modules(), *machine.build_optional()):
                out[self.module_key(axis, module.NAME)] = module
        return out

    def module_key(self, axis: str, module: str) -> str:
        """The module's name in this machine's runs: plain for a machine of one axis."""
        return module if len(self) == 1 else module_name(axis, module)

    def wiring(self) -> tuple[tuple[str, str], ...]:
        """Every axis's copy of the system table's wiring, between its own modules."""
        if len(self) == 1:
            return WIRING
        return tuple(pair for axis in self.names for pair in axis_wiring(axis))

    def optional_modules(self) -> dict[str, tuple[str, ...]]:
        """Axis -> the optional modules it has (``Machine.optional_modules``)."""
        return {axis: m.optional_modules() for axis, m in self.machines.items()}

    def to_yaml(self) -> str:
        """The machine file of these axes, every axis's parameters in full (a run's config)."""
        lines = ['# axis_drive_ros machine of several axes (docs/axes.md): /** holds the run',
                 "# settings, each /<axis>/** section one axis's parameters (all of them).",
                 '/**:', '  ros__parameters:', *component_lines(RUN, self.run)]
        for axis, machine in self.machines.items():
            lines += [f'/{axis}/**:', '  ros__parameters:']
            for section, comps in machine.values.items():
                if section != RUN:
                    lines += [line for comp, p in comps.items()
                              for line in component_lines(comp, p)]
        return '\n'.join(lines) + '\n'


def simulate_axes(axes: Axes, steps: int | None = None, progress=None, sink=None) -> Trace | None:
    """Run every axis's modules with the pure scheduler, on one clock.

    As :func:`~axis_drive_ros.model.scheduler.simulate` for one machine: the whole run's
    Trace (keyed by :func:`module_name` for several axes), or with ``sink`` the run a chunk
    at a time.
    """
    modules = axes.modules()
    sched = LockstepScheduler(list(modules.values()), axes.run.exchange_period,
                              axes.wiring(), names=list(modules))
    return sched.run(axes.run.steps if steps is None else steps, progress, sink=sink)
