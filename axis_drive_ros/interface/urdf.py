# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The machine in 3D: its URDF, written from the configured axes, and its joints' names.

Each axis is a prismatic joint named after its namespace without the slash (``/x_axis``:
joint ``x_axis``), moving the link of its slide by the slide position (m) that the load
reports (``load.slide_position``), along its direction (REP 103: x forward, y left, z up):
the first letter of its name, or the first direction left (:func:`directions`).  The
kinematic tree is a cross-slide machine's: the Y saddle rides on the bed, the X table on
the saddle (on the bed when there is no Y axis), the Z ram on the column.
The geometry is boxes (the bed and its column, the saddle, the table, the ram) of
illustrative sizes; there are no fixed joints, so every transform is a joint's (``/tf``,
no ``/tf_static``).

Joint limits come from each axis's parameters: ``velocity`` the slide speed at which the
motor's back-EMF equals the bridge voltage (``amplifier.bridge_voltage`` /
``motor.back_emf_constant``), ``effort`` the slide force of the motor's peak torque
(``motor.torque_constant`` x ``amplifier.current_limit``, through the transmission's
ratios and efficiencies), ``lower``/``upper`` the travel :data:`TRAVEL` (the parameters
have no travel: the simulated slide is not stopped at either end).

``share/axis_drive_ros/urdf/machine.urdf`` is :func:`machine_urdf` of the default axis
(test/interface/test_urdf.py keeps the two equal).
"""

from __future__ import annotations

from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

from ..model.machine import Machine
from .wire import JointStatesWire, TransformsWire

ROBOT_NAME = 'axis_drive_ros_machine'
BASE_LINK = 'base_link'
TRAVEL = (-0.5, 0.5)
"""Lower and upper joint limit (m): a 1 m ballscrew's travel either side of the start."""
JOINT_STATES_TOPIC = '/joint_states'
TF_TOPIC = '/tf'
ROBOT_DESCRIPTION_TOPIC = '/robot_description'


@dataclass(frozen=True)
class AxisGeometry:
    """How one axis sits on the machine: its slide's link, direction, parent, box, colour."""

    link: str
    direction: tuple[float, float, float]
    parent: str
    origin: tuple[float, float, float]
    size: tuple[float, float, float]
    rgba: str


BED = ((1.2, 0.8, 0.2), (0.0, 0.0, 0.1))
"""The bed's box: size and centre (m); its top is at z = 0.2."""
BASE_RGBA = '0.25 0.25 0.28 1'
COLUMN = ((0.3, 0.3, 1.0), (0.0, 0.55, 0.5))
"""The column's box behind the bed: it carries the Z ram."""
GEOMETRY = {
    'y': AxisGeometry('y_saddle', (0.0, 1.0, 0.0), BASE_LINK, (0.0, 0.0, 0.24),
                      (0.6, 0.5, 0.08), '0.3 0.45 0.7 1'),
    'x': AxisGeometry('x_slide', (1.0, 0.0, 0.0), BASE_LINK, (0.0, 0.0, 0.23),
                      (0.9, 0.4, 0.06), '0.75 0.75 0.75 1'),
    'z': AxisGeometry('z_ram', (0.0, 0.0, 1.0), BASE_LINK, (0.0, 0.3, 0.75),
                      (0.15, 0.15, 0.5), '0.8 0.5 0.2 1'),
}
"""By direction (:func:`directions`).  X on a Y saddle: see :func:`axis_geometries`."""
X_ON_SADDLE = (0.0, 0.0, 0.07)
"""The table's origin on the saddle (the saddle's top, half the table's height above)."""


def joint_name(namespace: str) -> str:
    """The joint of the axis in ``namespace``: the namespace without its outer slashes.

    ``axis`` for the root namespace.
    """
    return namespace.strip('/') or 'axis'


def directions(names) -> list[str]:
    """Each joint's direction, ``x``, ``y`` or ``z``, from its name's first letter.

    A joint whose name starts otherwise takes the first direction no other joint takes (in
    the order x, y, z).  ValueError naming the joints when two take one direction or none is left.
    """
    taken = [n[:1].lower() if n[:1].lower() in GEOMETRY else None for n in names]
    explicit = [t for t in taken if t]
    if len(set(explicit)) != len(explicit) or len(names) > len(GEOMETRY):
        raise ValueError(f'axes {", ".join(names)}: at most one moves along each of x, y, z '
                         '(an axis moves along the first letter of its name when that is '
                         'x, y or z)')
    free = iter(d for d in 'xyz' if d not in explicit)
    return [t or next(free) for t in taken]


def axis_geometries(names) -> list[AxisGeometry]:
    """The geometry of each joint of ``names`` (:func:`directions`).

    The X table rides on the Y saddle when there is one.
    """
    letters = directions(names)
    out = []
    for letter in letters:
        geometry = GEOMETRY[letter]
        if letter == 'x' and 'y' in letters:
            geometry = AxisGeometry(geometry.link, geometry.direction, GEOMETRY['y'].link,
                                    X_ON_SADDLE, geometry.size, geometry.rgba)
        out.append(geometry)
    return out


def joint_limits(machine: Machine) -> dict[str, float]:
    """The URDF ``<limit>`` of an axis: travel (m), speed (m/s) and force (N) limits."""
    load = machine.build_load()
    motor, amplifier = machine['drive.motor'], machine['drive.amplifier']
    speed = amplifier.bridge_voltage / motor.back_emf_constant * load.metres_per_rad
    force = motor.torque_constant * amplifier.current_limit * load.force_per_torque
    return {'lower': TRAVEL[0], 'upper': TRAVEL[1], 'effort': force, 'velocity': speed}


def _vector(values) -> str:
    return ' '.join(f'{v:g}' for v in values)


def _box_link(name: str, parts) -> list[str]:
    """A link of one or more boxes ``(size, centre)`` in the link's colour (its material)."""
    lines = [f'  <link name="{name}">']
    for size, centre in parts:
        lines += ['    <visual>',
                  f'      <origin xyz="{_vector(centre)}" rpy="0 0 0"/>',
                  f'      <geometry><box size="{_vector(size)}"/></geometry>',
                  f'      <material name="{name}"/>',
                  '    </visual>']
    return lines + ['  </link>']


def _material(name: str, rgba: str) -> str:
    return f'  <material name="{name}"><color rgba="{rgba}"/></material>'


def machine_urdf(axes) -> str:
    """The URDF text of a machine of ``axes``: ``(namespace, Machine)`` pairs, in order.

    ValueError when the axes' directions clash (:func:`directions`).
    """
    names = [joint_name(ns) for ns, _ in axes]
    geometries = axis_geometries(names)
    lines = ['<?xml version="1.0"?>',
             '<!-- Generated by axis-sim params, option urdf (interface/urdf.py): do not edit. -->',
             f'<robot name={quoteattr(ROBOT_NAME)}>']
    lines += [_material(BASE_LINK, BASE_RGBA), *(_material(g.link, g.rgba) for g in geometries)]
    lines += _box_link(BASE_LINK, (BED, COLUMN) if GEOMETRY['z'] in geometries else (BED,))
    for name, g, (_, machine) in zip(names, geometries, axes):
        limits = joint_limits(machine)
        lines += _box_link(g.link, [(g.size, (0.0, 0.0, 0.0))])
        lines += [f'  <joint name={quoteattr(name)} type="prismatic">',
                  f'    <parent link="{g.parent}"/>',
                  f'    <child link="{g.link}"/>',
                  f'    <origin xyz="{_vector(g.origin)}" rpy="0 0 0"/>',
                  f'    <axis xyz="{_vector(g.direction)}"/>',
                  '    <limit ' + ' '.join(f'{k}="{v:.6g}"' for k, v in limits.items()) + '/>',
                  '  </joint>']
    return '\n'.join(lines + ['</robot>']) + '\n'


SLIDE_TOPIC = 'load/torques'
"""The axis topic whose message of step k carries the slide at t_k (system.py ``stamps``)."""
SLIDE_SIGNALS = ('slide_position', 'slide_speed', 'slide_force')
"""A joint's position (m), velocity (m/s) and effort (N), in that order."""


class MachineState:
    """``/joint_states`` and ``/tf`` of a step, serialized, from each axis's slide.

    ``namespaces``: the axes, in the order of the joints.  The JointState lists every
    joint; the TFMessage has one transform per joint, parent to child link, stamped as the
    JointState: the joint's origin moved by the position along its direction.
    """

    def __init__(self, namespaces):
        self.joints = [joint_name(ns) for ns in namespaces]
        self.geometry = axis_geometries(self.joints)
        self.joint_states = JointStatesWire(self.joints)
        self.transforms = TransformsWire([(g.parent, g.link) for g in self.geometry])
        self.moves = [(*g.origin, *g.direction) for g in self.geometry]   # origin + p * direction

    def messages(self, sec: int, nanosec: int, slides) -> tuple[bytes, bytes]:
        """(JointState, TFMessage) stamped (sec, nanosec).

        ``slides``: per joint, the values of :data:`SLIDE_SIGNALS`.
        """
        positions, speeds, forces = zip(*slides)
        translations = [(ox + p * dx, oy + p * dy, oz + p * dz)
                        for (ox, oy, oz, dx, dy, dz), p in zip(self.moves, positions)]
        return (self.joint_states.encode(sec, nanosec, positions, speeds, forces),
                self.transforms.encode(sec, nanosec, translations))
