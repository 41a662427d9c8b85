# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Start the axis nodes as ``axis-sim run --mode processes`` does, for a real ROS 2 install.

Usage: ``ros2 launch axis_drive_ros axis.launch.py [namespace:=x_axis] [params_file:=PATH]
[bag:=DIR]``: controller, drive, load, the recorder (writing DIR) and the lockstep clock.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

NODES = ('controller', 'drive', 'load')


def generate_launch_description():
    default_params = os.path.join(get_package_share_directory('axis_drive_ros'),
                                  'config', 'axis.yaml')
    namespace = LaunchConfiguration('namespace')
    params_file = LaunchConfiguration('params_file')
    return LaunchDescription([
        DeclareLaunchArgument('namespace', default_value='x_axis',
                              description='axis namespace of every node and topic'),
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='ROS 2 parameters file of the machine'),
        DeclareLaunchArgument('bag', default_value='axis_bag',
                              description='directory of the rosbag2 MCAP bag the run writes'),
        *[Node(package='axis_drive_ros', executable=name, name=name, namespace=namespace,
               parameters=[params_file], output='screen')
          for name in NODES],
        Node(package='axis_drive_ros', executable='recorder', name='recorder',
             namespace=namespace, output='screen',
             parameters=[params_file, {'output': LaunchConfiguration('bag')}]),
        Node(package='axis_drive_ros', executable='lockstep_clock', name='lockstep_clock',
             namespace=namespace, output='screen',
             parameters=[params_file, {'observers': ['recorder']}]),
    ])
