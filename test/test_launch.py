# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""launch/axis.launch.py starts the same four node executables with the same parameters.

``launch`` and ``launch_ros`` are not on PyPI, so this test runs the file against small
stand-ins that record what it asks for; a real ROS install runs it for real.
"""

import configparser
import sys
import types

import pytest


@pytest.fixture
def fake_launch(monkeypatch):
    made = []

    class Action:
        def __init__(self, *args, **kwargs):
            self.args, self.kwargs = args, kwargs
            made.append(self)

    modules = {
        'launch': types.SimpleNamespace(LaunchDescription=lambda actions: list(actions)),
        'launch.actions': types.SimpleNamespace(DeclareLaunchArgument=Action),
        'launch.substitutions': types.SimpleNamespace(LaunchConfiguration=lambda n: f'${n}'),
        'launch_ros.actions': types.SimpleNamespace(Node=Action),
        'ament_index_python.packages': types.SimpleNamespace(
            get_package_share_directory=lambda p: f'/opt/share/{p}'),
    }
    for name, module in modules.items():
        monkeypatch.setitem(sys.modules, name, module)
    return made


def test_launch_file_starts_every_node_with_the_config(fake_launch):
    namespace = {}
    with open('launch/axis.launch.py', encoding='utf-8') as f:
        exec(compile(f.read(), 'axis.launch.py', 'exec'), namespace)
    actions = namespace['generate_launch_description']()
    nodes = [a.kwargs for a in actions if 'executable' in a.kwargs]
    assert [n['executable'] for n in nodes] == ['controller', 'drive', 'load', 'recorder',
                                                'lockstep_clock']
    assert all(n['package'] == 'axis_drive_ros' and n['namespace'] == '$namespace'
               and n['parameters'][0] == '$params_file' for n in nodes)
    by_name = {n['executable']: n for n in nodes}
    assert by_name['recorder']['parameters'][1] == {'output': '$bag'}
    # The clock waits for the recorder as the runner's clock does.
    from axis_drive_ros.runner import OBSERVERS
    assert by_name['lockstep_clock']['parameters'][1] == {'observers': OBSERVERS}
    args = {a.args[0]: a.kwargs['default_value'] for a in actions if a.args}
    assert args == {'namespace': 'x_axis', 'bag': 'axis_bag',
                    'params_file': '/opt/share/axis_drive_ros/config/axis.yaml'}
    # Every launched executable is a console script of the package.
    with open('setup.py', encoding='utf-8') as f:
        setup = f.read()
    for n in nodes:
        assert f"'{n['executable']} = axis_drive_ros.nodes." in setup
    cfg = configparser.ConfigParser()
    cfg.read('setup.cfg')
    assert cfg['install']['install_scripts'] == '$base/lib/axis_drive_ros'
