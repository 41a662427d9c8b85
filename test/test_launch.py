# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""launch/axis.launch.py against the runner's node table.

``launch`` and ``launch_ros`` are not on the package index, so this runs the file against
small stand-ins that record what it asks for.  What that covers: the nodes it starts (the
runner's table, in order), their package, executable, namespace and parameters, the
launch arguments and their defaults, that every node has an exit handler, and what that
handler does with an exit status.  What it does not: launch itself (that a raised error
shuts the system down and makes ``ros2 launch`` return 1 is launch_service's behaviour,
checked by hand with the real tools, see docs/ros.md).
"""

import configparser
import os
import re
import sys
import types

import pytest

from axis_drive_ros import runner
from axis_drive_ros.model.system import OPTIONAL_NODES


class Action:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


@pytest.fixture
def launch_file(monkeypatch):
    """The launch file's namespace, run against the stand-ins."""
    import axis_drive_ros.nodes.recorder  # noqa: F401  (imported with the real ament index)
    modules = {
        'launch': types.SimpleNamespace(LaunchDescription=lambda actions: list(actions)),
        'launch.actions': types.SimpleNamespace(DeclareLaunchArgument=Action,
                                                RegisterEventHandler=Action),
        'launch.event_handlers': types.SimpleNamespace(OnProcessExit=Action),
        'launch.substitutions': types.SimpleNamespace(LaunchConfiguration=lambda n: f'${n}'),
        'launch_ros.actions': types.SimpleNamespace(Node=Action),
        'ament_index_python.packages': types.SimpleNamespace(
            get_package_share_directory=lambda p: f'/opt/share/{p}'),
    }
    for name, module in modules.items():
        monkeypatch.setitem(sys.modules, name, module)
    namespace = {}
    with open('launch/axis.launch.py', encoding='utf-8') as f:
        exec(compile(f.read(), 'axis.launch.py', 'exec'), namespace)
    return namespace


def test_launch_file_starts_the_runners_nodes_with_the_config(launch_file):
    actions = launch_file['generate_launch_description']()
    nodes = [a.kwargs for a in actions if 'executable' in a.kwargs]
    # Every optional module's node too: it exits at once when the file has not its module.
    assert tuple(n['executable'] for n in nodes) == runner.run_nodes(OPTIONAL_NODES)
    assert all(n['package'] == 'axis_drive_ros' and n['name'] == n['executable']
               and n['namespace'] == '$namespace' for n in nodes)
    by_name = {n['executable']: n for n in nodes}
    for name, n in by_name.items():   # the runner's file, with the bag for the recorder
        assert n['parameters'] == ['$params_file'] + (
            [{'output': '$bag'}] if name == 'recorder' else []), name
    args = {a.args[0]: a.kwargs['default_value'] for a in actions if 'default_value' in a.kwargs}
    assert set(args) == {'namespace', 'bag', 'params_file'}
    assert args['namespace'] == runner.DEFAULT_NAMESPACE.strip('/')
    assert args['params_file'] == '/opt/share/axis_drive_ros/config/axis.yaml'
    # A new bag name each launch, of the form ros2 bag record gives (never the last one's).
    assert re.fullmatch(r'axis_bag_\d{4}_\d\d_\d\d-\d\d_\d\d_\d\d', args['bag'])
    # Every launched executable is one of the package's installed node scripts.
    for n in nodes:
        assert os.access(os.path.join('scripts', n['executable']), os.X_OK), n['executable']
    cfg = configparser.ConfigParser()
    cfg.read('setup.cfg')
    assert cfg['install']['install_scripts'] == '$base/lib/axis_drive_ros'


def test_every_node_has_the_shutdown_handler(launch_file):
    actions = launch_file['generate_launch_description']()
    nodes = [a for a in actions if 'executable' in a.kwargs]
    handlers = [a.args[0].kwargs for a in actions if not a.kwargs and a.args]
    assert [h['target_action'] for h in handlers] == nodes
    assert all(h['on_exit'] is launch_file['stop_on_failure'] for h in handlers)


@pytest.mark.parametrize('returncode, shutting_down, fails', [
    (2, False, True), (-9, False, True), (1, False, True),
    (0, False, False), (130, True, False), (1, True, False)])
def test_a_node_ending_with_an_error_ends_the_launch(launch_file, returncode, shutting_down,
                                                    fails):
    event = types.SimpleNamespace(returncode=returncode, process_name='recorder-5')
    context = types.SimpleNamespace(is_shutdown=shutting_down)
    stop = launch_file['stop_on_failure']
    if fails:
        with pytest.raises(launch_file['NodeFailed'],
                           match=f'recorder-5 exited with status {returncode}'):
            stop(event, context)
    else:
        assert stop(event, context) is None


class Configuration:
    """LaunchConfiguration's stand-in for an OpaqueFunction: its value from the context."""

    def __init__(self, name):
        self.name = name

    def perform(self, context):
        return context[self.name]


def test_machine_launch_starts_every_axis_nodes_in_its_namespace_on_one_clock(monkeypatch,
                                                                              tmp_path):
    import yaml

    import axis_drive_ros.nodes.recorder  # noqa: F401  (imported with the real ament index)
    from axis_drive_ros.model.axes import Axes
    modules = {
        'launch': types.SimpleNamespace(LaunchDescription=lambda actions: list(actions)),
        'launch.actions': types.SimpleNamespace(DeclareLaunchArgument=Action,
                                                RegisterEventHandler=Action,
                                                OpaqueFunction=Action),
        'launch.event_handlers': types.SimpleNamespace(OnProcessExit=Action),
        'launch.substitutions': types.SimpleNamespace(LaunchConfiguration=Configuration),
        'launch_ros.actions': types.SimpleNamespace(Node=Action),
        'ament_index_python.packages': types.SimpleNamespace(
            get_package_share_directory=lambda p: f'/opt/share/{p}'),
    }
    for name, module in modules.items():
        monkeypatch.setitem(sys.modules, name, module)
    monkeypatch.setenv('TMPDIR', str(tmp_path))   # where it writes the parameters files
    namespace = {}
    with open('launch/machine.launch.py', encoding='utf-8') as f:
        exec(compile(f.read(), 'machine.launch.py', 'exec'), namespace)
    actions = namespace['generate_launch_description']()
    args = {a.args[0]: a.kwargs['default_value'] for a in actions if a.args}
    assert args['machine'] == '/opt/share/axis_drive_ros/config/xyz.yaml'
    opaque = next(a for a in actions if 'function' in a.kwargs)
    launched = opaque.kwargs['function']({'machine': 'config/xyz.yaml',
                                          'bag': str(tmp_path / 'bag')})
    nodes = [a.kwargs for a in launched if 'executable' in a.kwargs]
    axes = Axes.load('config/xyz.yaml')
    hosts = [(n['namespace'], n['executable']) for n in nodes if n['namespace'] != '/']
    assert hosts == [(f'/{a}', m) for a in axes.names for m in runner.PARTICIPANTS]
    assert [n['executable'] for n in nodes if n['namespace'] == '/'] == [
        'lockstep_clock', 'recorder']
    for node in nodes:
        params = yaml.safe_load(open(node['parameters'][0], encoding='utf-8'))
        if node['namespace'] == '/':
            assert params['/**/recorder']['ros__parameters']['output'] == str(tmp_path / 'bag')
            continue
        assert list(params) == ['/**']   # the axis resolved: a -p beats it
        assert node['remappings'] == [('lockstep/clock', '/lockstep/clock'),
                                      ('lockstep/stop', '/lockstep/stop')]
    handlers = [a.args[0].kwargs for a in launched if not a.kwargs and a.args]
    assert [h['target_action'].kwargs for h in handlers] == nodes
    assert all(h['on_exit'] is runner.stop_on_failure for h in handlers)
