# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The Foxglove layout in share/: every panel it shows is in a recorded bag.

Each message path ``/topic.array[index]`` is resolved in a bag decoded by rosbags: the
topic is there, the array has the index, and the JointState name at that index is the
signal (or joint) the series' label names; the 3D panel's URDF topic and frame are the
bag's.
"""

import json
import re
from pathlib import Path

import pytest
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from axis_drive_ros.bag.messages import write_trace
from axis_drive_ros.cli import main
from axis_drive_ros.interface.foxglove import layout, layout_json
from axis_drive_ros.interface.topics import codec_by_topic
from axis_drive_ros.model.axes import Axes, simulate_axes
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate

REPO = Path(__file__).resolve().parents[2]
SHIPPED = REPO / 'foxglove' / 'axis_layout.json'
MESSAGE_PATH = re.compile(r'(/[^.]+)\.(position|velocity|effort)\[(\d+)\]')


@pytest.fixture(scope='module')
def last_messages(tmp_path_factory):
    """topic -> (type, the last message) of a short run's bag."""
    machine = Machine.default().with_overrides(['run.duration=0.02'])
    bag = write_trace(simulate(machine), str(tmp_path_factory.mktemp('fox') / 'bag'),
                      machine=machine)
    store = get_typestore(Stores.ROS2_JAZZY)
    out = {}
    with Reader(bag) as reader:
        for connection, _, raw in reader.messages():
            out[connection.topic] = (connection.msgtype,
                                     store.deserialize_cdr(raw, connection.msgtype))
    return out


def panels(tree):
    """The panel ids of a layout's split tree."""
    if isinstance(tree, str):
        return [tree]
    assert tree['direction'] in ('row', 'column') and 0 < tree['splitPercentage'] < 100
    return panels(tree['first']) + panels(tree['second'])


def series_of(config):
    """(message path, label) of every series of a layout, the x-axis paths included."""
    out = []
    for panel, settings in config['configById'].items():
        if panel.startswith('Plot!'):
            out += [(s['value'], s['label']) for s in settings['paths']]
            if settings['xAxisVal'] == 'custom':
                out.append((settings['xAxisPath']['value'], None))
    return out


def test_the_shipped_layout_is_the_default_axis_generated(capsys):
    assert main(['params', '--foxglove']) == 0
    assert capsys.readouterr().out == SHIPPED.read_text() == layout_json(['/x_axis'])


def test_every_panel_is_laid_out_once_and_of_a_known_type():
    config = json.loads(SHIPPED.read_text())
    assert set(config) == {'configById', 'globalVariables', 'userNodes', 'playbackConfig',
                           'layout'}
    shown = panels(config['layout'])
    assert sorted(shown) == sorted(config['configById']) and len(set(shown)) == len(shown)
    assert {p.split('!')[0] for p in shown} == {'3D', 'Plot'}
    # The path, the following errors and the torque breakdown of the one axis.
    assert len(shown) == 4


def test_every_series_is_a_signal_of_the_recorded_bag(last_messages):
    config = json.loads(SHIPPED.read_text())
    found = series_of(config)
    # The path and the demand, the following error, the motor torque and every load term.
    terms = [s for s in codec_by_topic()['load/torques'].signals if s.startswith('torque_')]
    assert len(found) == 2 + 1 + 1 + len(terms) and len(terms) >= 8
    for path, label in found:
        topic, array, index = MESSAGE_PATH.fullmatch(path).groups()
        kind, msg = last_messages[topic]
        assert kind == 'sensor_msgs/msg/JointState'
        name = msg.name[int(index)]
        values = getattr(msg, array)
        # The array the signal travels in: a value there, not the NaN of the other arrays.
        assert len(values) == len(msg.name) and values[int(index)] == values[int(index)], path
        if topic == '/joint_states':
            assert label == f'{name} position'   # the joint's slide position
        else:
            assert label == f'x_axis {name}', path   # the signal the index carries


def test_the_3d_panel_shows_the_bags_urdf_in_a_frame_of_its_tf(last_messages):
    view = json.loads(SHIPPED.read_text())['configById']['3D!machine']
    urdf = next(layer for layer in view['layers'].values() if layer['layerId'] == 'foxglove.Urdf')
    assert urdf['sourceType'] == 'topic'
    assert last_messages[urdf['topic']][0] == 'std_msgs/msg/String'
    assert '<robot' in last_messages[urdf['topic']][1].data
    kind, tf = last_messages['/tf']
    assert kind == 'tf2_msgs/msg/TFMessage'
    assert view['followTf'] in {t.header.frame_id for t in tf.transforms}


def test_the_xyz_layout_is_the_machine_files_and_its_series_are_in_its_bag(capsys, tmp_path):
    # The three axes' layout resolved in a three-axis run's bag, as the default's above.
    xyz = str(REPO / 'config' / 'xyz.yaml')
    assert main(['params', '--foxglove', '--machine', xyz]) == 0
    shipped = (REPO / 'foxglove' / 'xyz_layout.json').read_text()
    assert capsys.readouterr().out == shipped
    axes = Axes.load(xyz).with_overrides(['run.duration=0.01'])
    bag = write_trace(simulate_axes(axes), str(tmp_path / 'bag'),
                      machines={axis: axes[axis] for axis in axes.names})
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bag) as reader:
        last = {c.topic: store.deserialize_cdr(raw, c.msgtype) for c, _, raw in reader.messages()}
    for path, label in series_of(json.loads(shipped)):
        topic, array, index = MESSAGE_PATH.fullmatch(path).groups()
        name = last[topic].name[int(index)]
        if label is None:   # the path's x axis: the X slide
            assert (topic, name) == ('/joint_states', 'x_axis')
        elif topic == '/joint_states':
            assert label == f'{name} position'
        else:
            assert label == f'{topic.split("/")[1]} {name}', path


def test_a_machine_with_x_and_y_plots_its_path_y_against_x():
    config = layout(['/x_axis', '/y_axis', '/z_axis'])
    path = config['configById']['Plot!path']
    assert path['xAxisVal'] == 'custom'
    assert path['xAxisPath']['value'] == '/joint_states.position[0]'
    assert [s['value'] for s in path['paths']] == ['/joint_states.position[1]']
    assert [s['label'] for s in config['configById']['Plot!following_errors']['paths']] == [
        'x_axis following_error', 'y_axis following_error', 'z_axis following_error']
    assert {'Plot!torques_x_axis', 'Plot!torques_y_axis', 'Plot!torques_z_axis'} <= set(
        panels(config['layout']))
    assert {topic for topic, _, _ in (MESSAGE_PATH.fullmatch(p).groups()
                                      for p, _ in series_of(config))} == {
        '/joint_states', *(f'/{a}_axis/{t}' for a in 'xyz'
                           for t in ('demand', 'velocity', 'load/torques'))}
