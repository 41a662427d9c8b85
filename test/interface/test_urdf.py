# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The machine's URDF, read by ROS's own URDF parser (urdf_parser_py, urdfdom-py on PyPI).

Its joints are the axes (named as /joint_states names them), its limits the closed forms
of the axis's parameters, and the file in share/ is what the generator writes.
"""

import math
from pathlib import Path

import pytest
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore
from urdf_parser_py.urdf import URDF

from axis_drive_ros.bag.messages import write_trace
from axis_drive_ros.cli import main
from axis_drive_ros.interface.urdf import machine_urdf
from axis_drive_ros.model.axes import Axes
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate

REPO = Path(__file__).resolve().parents[2]
SHIPPED = REPO / 'urdf' / 'machine.urdf'


def parse(text):
    return URDF.from_xml_string(text.encode())


def test_the_shipped_urdf_is_the_default_axis_generated(capsys):
    assert main(['params', '--urdf']) == 0
    assert capsys.readouterr().out == SHIPPED.read_text() == machine_urdf(
        [('/x_axis', Machine.default())])


def test_the_shipped_xyz_urdf_is_the_machine_files_generated(capsys):
    axes = Axes.load(str(REPO / 'config' / 'xyz.yaml'))
    assert main(['params', '--urdf', '--machine', str(REPO / 'config' / 'xyz.yaml')]) == 0
    assert capsys.readouterr().out == (REPO / 'urdf' / 'xyz.urdf').read_text() == machine_urdf(
        [(f'/{axis}', axes[axis]) for axis in axes.names])
    robot = parse((REPO / 'urdf' / 'xyz.urdf').read_text())
    assert [j.name for j in robot.joints] == list(axes.names) == ['x_axis', 'y_axis', 'z_axis']


def test_one_prismatic_joint_along_x_with_the_axis_limits():
    robot = parse(SHIPPED.read_text())
    assert robot.get_root() == 'base_link'
    (joint,) = robot.joints
    assert (joint.name, joint.type, joint.parent, joint.child) == (
        'x_axis', 'prismatic', 'base_link', 'x_slide')
    assert list(joint.axis) == [1, 0, 0]
    # The default axis: 150 V bus, Ke = Kt = 0.6, 30 A peak, belt 1.5:1 (eta 0.96), 10 mm
    # lead (eta 0.9).  Slide speed at which the back-EMF takes the whole bus; slide force
    # of the peak torque through both efficiencies.
    rad_per_m = 2 * math.pi * 1.5 / 0.01
    assert joint.limit.velocity == pytest.approx(150 / 0.6 / rad_per_m, rel=1e-5)
    assert joint.limit.effort == pytest.approx(0.6 * 30 * rad_per_m * 0.96 * 0.9, rel=1e-5)
    assert (joint.limit.lower, joint.limit.upper) == (-0.5, 0.5)
    assert {link.name for link in robot.links} == {'base_link', 'x_slide'}
    assert all(link.visual.geometry.size for link in robot.links)


def test_three_axes_a_cross_slide_table_and_a_ram_on_the_column():
    machine = Machine.default()
    slower = machine.with_overrides(['drive.amplifier.bridge_voltage=75'])
    robot = parse(machine_urdf([('/x_axis', machine), ('/y_axis', slower),
                                ('/z_axis', machine)]))
    joints = {j.name: j for j in robot.joints}
    assert list(joints) == ['x_axis', 'y_axis', 'z_axis']
    assert [(j.parent, j.child, list(j.axis)) for j in joints.values()] == [
        ('y_saddle', 'x_slide', [1, 0, 0]), ('base_link', 'y_saddle', [0, 1, 0]),
        ('base_link', 'z_ram', [0, 0, 1])]
    assert robot.get_root() == 'base_link'
    assert joints['y_axis'].limit.velocity == pytest.approx(joints['x_axis'].limit.velocity / 2)
    two = parse(machine_urdf([('/x_axis', machine), ('/z_axis', machine)]))
    assert [j.parent for j in two.joints] == ['base_link', 'base_link']


def test_an_axis_named_otherwise_moves_along_the_first_free_direction():
    machine = Machine.default()
    robot = parse(machine_urdf([('/', machine)]))
    assert [(j.name, list(j.axis)) for j in robot.joints] == [('axis', [1, 0, 0])]
    robot = parse(machine_urdf([('/spindle/head', machine), ('/x_axis', machine)]))
    assert [(j.name, j.child, list(j.axis)) for j in robot.joints] == [
        ('spindle/head', 'y_saddle', [0, 1, 0]), ('x_axis', 'x_slide', [1, 0, 0])]


@pytest.mark.parametrize('axes', [['/x_axis', '/x2'], ['/a', '/b', '/c', '/d']])
def test_axes_that_cannot_each_have_a_direction_are_refused_by_name(axes):
    with pytest.raises(ValueError, match=f'axes {", ".join(a[1:] for a in axes)}: at most '
                                         'one moves along each of x, y, z'):
        machine_urdf([(ns, Machine.default()) for ns in axes])


def test_the_bag_describes_the_machine_whose_joints_it_records(tmp_path):
    # A bag's /robot_description is its run's machine; its joints are /joint_states' names.
    machine = Machine.default().with_overrides(['run.duration=0.01',
                                                'drive.amplifier.current_limit=20'])
    bag = write_trace(simulate(machine), str(tmp_path / 'bag'), machine=machine)
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bag) as reader:
        messages = {}
        for connection, _, raw in reader.messages():
            messages.setdefault(connection.topic, []).append(
                store.deserialize_cdr(raw, connection.msgtype))
    (description,) = messages['/robot_description']
    robot = parse(description.data)
    assert description.data == machine_urdf([('/x_axis', machine)]) != SHIPPED.read_text()
    movable = [j.name for j in robot.joints if j.type != 'fixed']
    assert all(list(m.name) == movable for m in messages['/joint_states'])
    # One transform per joint, parent link to child link: the tree robot_state_publisher
    # would publish for these joint states.
    tree = [(j.parent, j.child) for j in robot.joints]
    assert all([(t.header.frame_id, t.child_frame_id) for t in m.transforms] == tree
               for m in messages['/tf'])
