# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""ROS parameters declared from the core's parameter dataclasses (one source of truth)."""

from __future__ import annotations

import math

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException

from ..model.machine import RUN, SECTIONS, Machine
from ..model.params import ParameterError, Spec
from .declarations import NodeParameter

BAD_PARAMETER = (ParameterError, InvalidParameterTypeException, InvalidParameterValueException)
"""What a node's constructor raises for a parameter of the wrong type or out of range."""


def own_descriptor(p: NodeParameter) -> ParameterDescriptor:
    """The read-only descriptor of a node's own parameter, with its range."""
    d = ParameterDescriptor(name=p.name, description=p.description, read_only=True,
                            additional_constraints=p.constraints)
    if p.lo is not None and isinstance(p.default, int):
        d.integer_range = [IntegerRange(from_value=int(p.lo), to_value=int(p.hi),
                                        step=1)]
    elif p.lo is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(p.lo),
                                                     to_value=float(p.hi), step=0.0)]
    return d


def declare_node_parameters(node, table) -> None:
    """Declare every :class:`NodeParameter` of ``table`` on ``node``."""
    for p in table:
        node.declare_parameter(p.name, p.default, own_descriptor(p))


def ros_name(component: str, name: str) -> str:
    """The ROS parameter name: ``slide.mass``; ``run.duration`` for the shared run settings."""
    return f'{component or RUN}.{name}'


def descriptor(name: str, spec: Spec, default) -> ParameterDescriptor:
    """Descriptor with type, range and a description carrying the unit and source."""
    text = f'{spec.description} [{spec.range_text()}]'
    if spec.source:
        text += f' (source: {spec.source})'
    # Only the loop gains may change during a run; everything else builds the module once.
    d = ParameterDescriptor(name=name, description=text, read_only=not spec.tunable)
    if spec.boolean:
        d.type = ParameterType.PARAMETER_BOOL
    elif spec.choices or spec.text:
        d.type = ParameterType.PARAMETER_STRING
        d.additional_constraints = spec.range_text()
    elif spec.integer:
        d.type = ParameterType.PARAMETER_INTEGER
        lo = int(spec.lo) if spec.lo is not None else -2 ** 62
        hi = int(spec.hi) if spec.hi is not None else 2 ** 62
        d.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=1)]
    else:
        d.type = ParameterType.PARAMETER_DOUBLE
        lo = spec.lo if spec.lo is not None else -math.inf
        hi = spec.hi if spec.hi is not None else math.inf
        if math.isfinite(lo) and math.isfinite(hi):
            d.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                         to_value=float(hi), step=0.0)]
        if spec.lo_open or spec.hi_open:
            d.additional_constraints = f'allowed {spec.range_text()}'
    return d


def declare_section(node, section: str, *more: str) -> None:
    """Declare the shared run parameters and every parameter of ``section`` (and ``more``)."""
    default = Machine.default()
    for sec in dict.fromkeys(('run', section, *more)):
        for comp, p in default.values[sec].items():
            for name, spec in p.specs().items():
                full = ros_name(comp, name)
                node.declare_parameter(full, getattr(p, name), descriptor(full, spec, None))


def machine_from_node(node, section: str, *more: str) -> Machine:
    """The Machine of the node's values of ``run``, ``section`` and ``more`` (others default)."""
    nested = {}
    for sec in dict.fromkeys(('run', section, *more)):
        nested[sec] = {}
        for comp, klass in SECTIONS[sec].items():
            nested[sec][comp] = {name: node.get_parameter(ros_name(comp, name)).value
                                 for name in klass.specs()}
    try:
        return Machine.from_nested(nested)
    except ParameterError as err:
        raise ParameterError(err.key, err.value, err.allowed) from None
