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
