# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A machine of three axes in every mode: one clock, one bag, processes == in-process == pure.

Its Y axis has a cut: an optional module's node in an axis's namespace.
"""

import sys
from pathlib import Path

import numpy as np

from axis_drive_ros import runner
from axis_drive_ros.model.axes import Axes, simulate_axes

sys.path.insert(0, str(Path(__file__).parents[1] / 'data'))
from signals_of import signals  # noqa: E402

XYZ = str(Path(__file__).parents[2] / 'config' / 'xyz.yaml')


CUT_ON_Y = ['y_axis.cutting_force.cutting.profile=step', 'y_axis.cutting_force.cutting.force=200',
            'y_axis.cutting_force.cutting.start_time=0.01']
"""An optional module on one axis: its node a participant in that axis's namespace."""


def test_three_axes_give_the_same_bits_in_every_mode(tmp_path, assert_bit_identical):
    axes = Axes.load(XYZ).with_overrides(['run.duration=0.05', *CUT_ON_Y])
    pure = simulate_axes(axes)
    assert np.count_nonzero(pure['y_axis/load.force_cutting']) > 30
    (tmp_path / 'p').mkdir()
    (tmp_path / 'i').mkdir()
    procs = runner.run_axes_processes(axes, str(tmp_path / 'p'))
    inproc = runner.run_axes_in_process(axes, str(tmp_path / 'i'))
    assert_bit_identical(pure, procs)
    assert_bit_identical(pure, inproc)
    # One bag per run, read with rosbags: every axis's topics in its namespace, the same
    # values in both ROS modes, and they are the pure run's.
    bags = [signals(tmp_path / mode / 'bag') for mode in ('p', 'i')]
    assert bags[0].keys() == bags[1].keys()
    assert {key.split('/')[1] for key in bags[0]} == {'x_axis', 'y_axis', 'z_axis'}
    for key, (stamps, values) in bags[0].items():
        assert np.array_equal(stamps, bags[1][key][0])
        assert np.array_equal(values.view(np.uint64), bags[1][key][1].view(np.uint64)), key
    drive_speed = bags[0]['/z_axis/velocity:speed'][1]
    assert np.array_equal(drive_speed, pure['z_axis/drive.speed'])
    # The machine's topics (docs/machine3d.md) of the three axes: the processes run's bag is
    # the pure run's, byte for byte, and /joint_states names the URDF's joints.
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    from urdf_parser_py.urdf import URDF

    from axis_drive_ros.bag.messages import write_trace
    bag = Path(write_trace(pure, str(tmp_path / 'pure' / 'bag'),
                           machines={axis: axes[axis] for axis in axes.names}))
    for name in ('bag_0.mcap', 'metadata.yaml'):
        assert (tmp_path / 'p' / 'bag' / name).read_bytes() == (bag / name).read_bytes(), name
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bag) as reader:
        machine = {c.topic: [store.deserialize_cdr(raw, c.msgtype) for _, _, raw in
                             reader.messages(connections=[c])]
                   for c in reader.connections
                   if c.topic in ('/joint_states', '/robot_description')}
    robot = URDF.from_xml_string(machine['/robot_description'][0].data.encode())
    assert [j.name for j in robot.joints] == ['x_axis', 'y_axis', 'z_axis']
    assert all(list(m.name) == ['x_axis', 'y_axis', 'z_axis'] for m in machine['/joint_states'])
    assert np.array_equal([m.position[1] for m in machine['/joint_states']],
                          pure['y_axis/load.slide_position'])
