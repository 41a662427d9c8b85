# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""colcon builds the package into a workspace that ROS tools can use.

The test builds a copy of this repository in a scratch workspace, checks the install
space (ament index marker, share/, every node in lib/axis_drive_ros), resolves the
package through ament_index_python after sourcing install/setup.bash, and runs every
installed node executable for a few lockstep steps.
"""

import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
EXECUTABLES = ('axis-sim', 'controller', 'drive', 'load', 'lockstep_clock')


def tracked_files():
    out = subprocess.run(['git', 'ls-files', '-co', '--exclude-standard'], cwd=REPO,
                         capture_output=True, text=True, check=True).stdout.split()
    return [f for f in out if (REPO / f).is_file()]


@pytest.fixture(scope='module')
def workspace(tmp_path_factory):
    if shutil.which('colcon', path=str(BIN)) is None:
        pytest.fail('colcon is not installed in the test environment (requirements.lock)')
    ws = tmp_path_factory.mktemp('ws')
    src = ws / 'src' / 'axis_drive_ros'
    for f in tracked_files():
        (src / f).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(REPO / f, src / f)
    env = dict(os.environ, PATH=f'{BIN}:{os.environ["PATH"]}')
    r = subprocess.run([str(BIN / 'colcon'), 'build'], cwd=ws, env=env, capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    return ws


def in_workspace(ws, command, timeout=60, wait=True):
    """Run ``command`` in bash after sourcing the workspace, chained with the venv."""
    script = (f'source install/setup.bash && export AMENT_PREFIX_PATH='
              f'"$AMENT_PREFIX_PATH:{BIN.parent}" && {command}')
    env = {k: v for k, v in os.environ.items() if k not in ('PYTHONPATH', 'AMENT_PREFIX_PATH')}
    env['PATH'] = f'{BIN}:{os.environ["PATH"]}'
    if not wait:
        return subprocess.Popen(['bash', '-c', script], cwd=ws, env=env, text=True,
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    return subprocess.run(['bash', '-c', script], cwd=ws, env=env, capture_output=True,
                          text=True, timeout=timeout)


def test_install_space_layout(workspace):
    prefix = workspace / 'install' / 'axis_drive_ros'
    assert (prefix / 'share/ament_index/resource_index/packages/axis_drive_ros').is_file()
    for f in ('package.xml', 'config/axis.yaml', 'launch/axis.launch.py', 'urdf/machine.urdf',
              'foxglove/axis_layout.json'):
        assert (prefix / 'share/axis_drive_ros' / f).is_file(), f
    for exe in EXECUTABLES:
        path = prefix / 'lib/axis_drive_ros' / exe
        assert path.is_file() and os.access(path, os.X_OK), exe


def test_ament_index_resolves_the_package(workspace):
    r = in_workspace(workspace, 'python -c "from ament_index_python.packages import '
                                'get_package_share_directory as g; print(g(\'axis_drive_ros\'))"')
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == str(workspace / 'install/axis_drive_ros/share/axis_drive_ros')


def test_every_installed_node_runs_lockstep_steps(workspace):
    lib = workspace / 'install/axis_drive_ros/lib/axis_drive_ros'
    share = workspace / 'install/axis_drive_ros/share/axis_drive_ros'
    # Four nodes, no recorder: the clock is told not to wait for one.
    args = (f'--ros-args --params-file {share}/config/axis.yaml -r __ns:=/ws_axis '
            '-p run.duration:=0.005 -p "observers:=[\'\']"')
    procs = [in_workspace(workspace, f'ulimit -c 0 && exec {lib}/{n} {args}', wait=False)
             for n in ('controller', 'drive', 'load', 'lockstep_clock')]
    codes = []
    try:
        codes = [p.wait(timeout=60) for p in procs]
    except subprocess.TimeoutExpired:
        pass
    finally:
        for p in procs:
            if p.poll() is None:   # the EventsExecutor enables faulthandler: SIGABRT
                p.send_signal(signal.SIGABRT)   # prints where the node is stuck
                try:
                    p.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
    assert codes == [0, 0, 0, 0], [(p.returncode, p.stderr.read()) for p in procs]
    r = in_workspace(workspace, f'{lib}/axis-sim run --mode pure --duration 0.01 --quiet '
                                f'--out {workspace}/run')
    assert r.returncode == 0, r.stderr
    assert (workspace / 'run/metrics.json').is_file()
