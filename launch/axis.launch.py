# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Start the axis nodes as ``axis-sim run --mode processes`` does, for a real ROS 2 install.

Usage: ``ros2 launch axis_drive_ros axis.launch.py [namespace:=x_axis] [params_file:=PATH]
[bag:=DIR]``: every node of the runner's table (controller, drive, load, the lockstep
clock and the recorder, writing DIR; by default ``axis_bag_YYYY_MM_DD-HH_MM_SS``, a new
name each launch as ``ros2 bag record`` gives), and the cutting_force node, which plays
the file's ``cutting.profile`` or, with ``none``, exits at once with status 0.  A node that ends with an error shuts the
whole launch down, and ``ros2 launch`` exits with status 1.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from axis_drive_ros.nodes.recorder import default_output
from axis_drive_ros.model.system import OPTIONAL_NODES
from axis_drive_ros.runner import NodeFailed, run_nodes, stop_on_failure  # noqa: F401

PACKAGE = 'axis_drive_ros'


def axis_node(name: str, params_file, namespace, bag) -> Node:
    parameters = [params_file] + ([{'output': bag}] if name == 'recorder' else [])
    return Node(package=PACKAGE, executable=name, name=name, namespace=namespace,
                parameters=parameters, output='screen')


def generate_launch_description():
    default_params = os.path.join(get_package_share_directory(PACKAGE), 'config', 'axis.yaml')
    namespace = LaunchConfiguration('namespace')
    params_file = LaunchConfiguration('params_file')
    bag = LaunchConfiguration('bag')
    nodes = [axis_node(name, params_file, namespace, bag) for name in run_nodes(OPTIONAL_NODES)]
    return LaunchDescription([
        DeclareLaunchArgument('namespace', default_value='x_axis',
                              description='axis namespace of every node and topic'),
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='ROS 2 parameters file of the machine'),
        DeclareLaunchArgument('bag', default_value=default_output(),
                              description='directory of the rosbag2 MCAP bag the run writes '
                                          '(default: a new axis_bag_YYYY_MM_DD-HH_MM_SS)'),
        *nodes,
        *[RegisterEventHandler(OnProcessExit(target_action=n, on_exit=stop_on_failure))
          for n in nodes],
    ])
