# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Start a machine's nodes as ``axis-sim run --machine FILE --mode processes`` does.

Usage: ``ros2 launch axis_drive_ros machine.launch.py [machine:=PATH] [bag:=DIR]``: one
lockstep clock and one recorder (writing DIR; by default a new
``axis_bag_YYYY_MM_DD-HH_MM_SS``) in ``/``, and each axis's nodes (its controller, drive,
load and optional modules' nodes) in ``/<axis>``, their grant and stop topics remapped to
the clock's (docs/axes.md).  Each axis's nodes get their axis resolved into a parameters
file of one ``/**`` section (so a ``-p`` beats it), written with the clock's into a new
temporary directory (``axis_machine_*``).  A node that ends with an error shuts the whole
launch down, and ``ros2 launch`` exits with status 1.
"""

import os
import tempfile

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from axis_drive_ros import runner
from axis_drive_ros.model.axes import Axes
from axis_drive_ros.model.system import CLOCK, OBSERVERS
from axis_drive_ros.nodes.recorder import default_output

PACKAGE = 'axis_drive_ros'


def machine_nodes(context) -> list:
    """Every node of the machine the ``machine`` argument names, each with its exit handler."""
    axes = Axes.load(LaunchConfiguration('machine').perform(context))
    bag = LaunchConfiguration('bag').perform(context)
    workdir = tempfile.mkdtemp(prefix='axis_machine_')
    params, per_axis = runner.write_axes_params(axes, workdir, {'recorder': {'output': bag}})
    nodes = [Node(package=PACKAGE, executable=module, name=module, namespace=f'/{axis}',
                  parameters=[per_axis[axis]], remappings=runner.axis_remappings(),
                  output='screen')
             for axis, module in runner.axes_participants(axes).values()]
    nodes += [Node(package=PACKAGE, executable=name, name=name,
                   namespace=runner.MACHINE_NAMESPACE, parameters=[params], output='screen')
              for name in (CLOCK, *OBSERVERS)]
    return [*nodes, *(RegisterEventHandler(OnProcessExit(
        target_action=n, on_exit=runner.stop_on_failure)) for n in nodes)]


def generate_launch_description():
    default_machine = os.path.join(get_package_share_directory(PACKAGE), 'config', 'xyz.yaml')
    return LaunchDescription([
        DeclareLaunchArgument('machine', default_value=default_machine,
                              description='machine file: the axes and their parameters'),
        DeclareLaunchArgument('bag', default_value=default_output(),
                              description='directory of the rosbag2 MCAP bag the run writes '
                                          '(default: a new axis_bag_YYYY_MM_DD-HH_MM_SS)'),
        OpaqueFunction(function=machine_nodes),
    ])
