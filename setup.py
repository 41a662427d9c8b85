# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
from glob import glob

from setuptools import find_packages, setup

package_name = 'axis_drive_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    # The recorded message types' .msg and .json files (bag schemas and type hashes).
    package_data={'axis_drive_ros.interface': ['share/*/msg/*']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
        ('share/' + package_name + '/urdf', glob('urdf/*.urdf')),
        ('share/' + package_name + '/foxglove', glob('foxglove/*.json')),
    ],
    # requirements.txt lists the same names, pinned (test_package checks they agree).
    install_requires=['numpy', 'mcap', 'lz4', 'zstandard', 'scipy', 'control', 'matplotlib',
                      'tqdm', 'PyYAML', 'pyarrow', 'dask', 'distributed'],
    # Without the ROS wheels: the pure run, analyze, sweep, params, tune and the bags
    # (docs/architecture.md); the nodes and the ROS modes need this extra.
    extras_require={'ros': ['ros-jazzy-rclpy[fastrtps]', 'ros-jazzy-common-interfaces']},
    zip_safe=False,   # interface/share is read as files
    maintainer='axis_drive_ros developers',
    maintainer_email='axis_drive_ros@example.com',
    description=(
        'Modular CNC machine-tool feed-axis simulation (Pislaru, Ford, Freeman) '
        'as rclpy nodes on a lockstep clock, recorded to MCAP'
    ),
    license='Apache-2.0',
    python_requires='>=3.11',   # Popen(process_group=)
    tests_require=['pytest'],
    # The node executables are plain scripts (see scripts/drive), installed beside
    # axis-sim and, by setup.cfg, to lib/axis_drive_ros for ros2 run.
    scripts=sorted(glob('scripts/*')),
    entry_points={
        'console_scripts': [
            'axis-sim = axis_drive_ros.console:main',
        ],
    },
)
