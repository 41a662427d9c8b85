# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A Foxglove layout for a run's bag (or a live run), written from the machine's axes.

Four panels: the 3D view (the URDF from ``/robot_description``, moved by ``/tf``), the
path (the slides' positions on ``/joint_states``: X against Y when the machine has both,
else each slide and its demand against time), the following errors, and each axis's
torque breakdown (the motor's torque and the load's terms at the motor shaft).  Every
series is a message path ``/topic.array[index]`` into a JointState, labelled with the
signal its index carries (the topic table, :mod:`.topics`); test/interface/test_foxglove.py
resolves each in a recorded bag.  The format is Foxglove's layout JSON (``configById``
keyed ``PanelType!id``, the ``layout`` split tree); ``share/axis_drive_ros/foxglove/
axis_layout.json`` is the layout of the default axis.
"""

from __future__ import annotations

import json

from .topics import codec_by_topic
from .urdf import (
    BASE_LINK,
    JOINT_STATES_TOPIC,
    ROBOT_DESCRIPTION_TOPIC,
    directions,
    joint_name,
)

TORQUE_SIGNALS = (('velocity', 'motor_torque'), *(
    ('load/torques', s) for s in codec_by_topic()['load/torques'].signals
    if s.startswith('torque_')))
"""(topic, signal) of the torque breakdown: the motor's torque, then the load's terms."""


def signal_path(namespace: str, topic: str, signal: str) -> str:
    """The message path of an axis signal: its JointState array and index."""
    codec = codec_by_topic()[topic]
    i = codec.signals.index(signal)
    return f'{namespace.rstrip("/")}/{topic}.{codec.fields[i]}[{i}]'


def series(path: str, label: str) -> dict:
    return {'value': path, 'enabled': True, 'label': label, 'timestampMethod': 'receiveTime'}


def plot(title: str, paths, x_path: str | None = None) -> dict:
    """A Plot panel's config: against time, or against ``x_path`` (paired by message)."""
    config = {'foxglovePanelTitle': title, 'paths': list(paths), 'showLegend': True,
              'legendDisplay': 'top', 'showPlotValuesInLegend': True,
              'showXAxisLabels': True, 'showYAxisLabels': True, 'isSynced': True,
              'xAxisVal': 'timestamp', 'sidebarDimension': 240}
    if x_path:
        config.update(xAxisVal='custom', xAxisPath={'value': x_path, 'enabled': True})
    return config


def machine_view() -> dict:
    """The 3D panel: the machine from ``/robot_description`` in the base link's frame."""
    return {'cameraState': {'distance': 3.0, 'perspective': True, 'phi': 60.0,
                            'thetaOffset': 45.0, 'targetOffset': [0.0, 0.0, 0.2],
                            'target': [0.0, 0.0, 0.0], 'targetOrientation': [0, 0, 0, 1],
                            'fovy': 45.0, 'near': 0.01, 'far': 100.0},
            'followMode': 'follow-none', 'followTf': BASE_LINK,
            'scene': {}, 'transforms': {}, 'topics': {},
            'layers': {
                'grid': {'layerId': 'foxglove.Grid', 'instanceId': 'grid', 'label': 'Grid',
                         'visible': True, 'frameLocked': True, 'size': 2, 'divisions': 20,
                         'lineWidth': 1, 'color': '#248eff', 'position': [0, 0, 0],
                         'rotation': [0, 0, 0], 'order': 1},
                'machine': {'layerId': 'foxglove.Urdf', 'instanceId': 'machine',
                            'label': 'Machine', 'visible': True, 'frameLocked': True,
                            'sourceType': 'topic', 'topic': ROBOT_DESCRIPTION_TOPIC,
                            'framePrefix': '', 'displayMode': 'visual', 'order': 2}}}


def path_plot(namespaces) -> dict:
    """X against Y from /joint_states if the machine has both; else each slide against time."""
    joints = [joint_name(ns) for ns in namespaces]
    index = {d: i for i, d in enumerate(directions(joints))}
    if 'x' in index and 'y' in index:
        x, y = index['x'], index['y']
        return plot('Path: Y slide against X slide (m)',
                    [series(f'{JOINT_STATES_TOPIC}.position[{y}]', f'{joints[y]} position')],
                    f'{JOINT_STATES_TOPIC}.position[{x}]')
    paths = []
    for i, ns in enumerate(namespaces):
        paths += [series(f'{JOINT_STATES_TOPIC}.position[{i}]', f'{joints[i]} position'),
                  series(signal_path(ns, 'demand', 'demand_position'),
                         f'{joints[i]} demand_position')]
    return plot('Slide positions and demands (m)', paths)


def layout(namespaces) -> dict:
    """The layout of a machine of the axes in ``namespaces`` (in the joints' order)."""
    config = {
        '3D!machine': machine_view(),
        'Plot!path': path_plot(namespaces),
        'Plot!following_errors': plot('Following errors (m)', [
            series(signal_path(ns, 'demand', 'following_error'),
                   f'{joint_name(ns)} following_error') for ns in namespaces]),
    }
    torque_panels = []
    for ns in namespaces:
        panel = f'Plot!torques_{joint_name(ns).replace("/", "_")}'
        torque_panels.append(panel)
        config[panel] = plot(f'{joint_name(ns)}: torques at the motor shaft (N*m)', [
            series(signal_path(ns, topic, signal), f'{joint_name(ns)} {signal}')
            for topic, signal in TORQUE_SIGNALS])
    plots = ['Plot!path', 'Plot!following_errors', *torque_panels]
    return {'configById': config, 'globalVariables': {}, 'userNodes': {},
            'playbackConfig': {'speed': 1},
            'layout': {'first': '3D!machine', 'second': _column(plots), 'direction': 'row',
                       'splitPercentage': 50}}


def _column(panels):
    """The panels one above the other, equally tall (a split tree of column splits)."""
    if len(panels) == 1:
        return panels[0]
    return {'first': panels[0], 'second': _column(panels[1:]), 'direction': 'column',
            'splitPercentage': 100 / len(panels)}


def layout_json(namespaces) -> str:
    """:func:`layout` as the text of a layout file (what Foxglove's "Import" reads)."""
    return json.dumps(layout(namespaces), indent=2) + '\n'
