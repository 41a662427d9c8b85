# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Without the ROS wheels: pure run, analyze, compare, identify, sweep, study, params, tune.

A venv made in tmp_path sees every distribution of the project's environment except those
of the ROS wheels (the ``ros-*`` distributions: rclpy, rcl*, rosidl*, *_msgs, ament*, ...,
each by the files its RECORD lists) and this package's source tree, as a ``pip install``
without the ``[ros]`` extra would leave it.  Each command run there is compared with the
same command run here, with ROS: same bag bytes, same metrics, same sweep, same tables.
The commands and node executables that need ROS say in one line what to install.
"""

import importlib.metadata
import json
import os
import site
import subprocess
import sys
from pathlib import Path

import pytest

from axis_drive_ros.cli import main

REPO = Path(__file__).resolve().parents[1]
ROS_HIDDEN = ('PYTHONPATH', 'AMENT_PREFIX_PATH', 'LD_LIBRARY_PATH')


def ros_free_venv(where: Path) -> Path:
    """A venv at ``where`` with this environment's distributions but the ROS wheels."""
    subprocess.run([sys.executable, '-m', 'venv', '--without-pip', str(where)], check=True)
    python = where / 'bin' / 'python'
    ask = 'import site; print(site.getsitepackages()[0])'
    target = Path(subprocess.run([str(python), '-c', ask], capture_output=True, text=True,
                                 check=True).stdout.strip())
    hidden = set()
    for dist in importlib.metadata.distributions():
        name = dist.metadata['Name'].lower().replace('_', '-')
        if name.startswith('ros-') or name == 'axis-drive-ros':
            hidden |= {f.parts[0] for f in dist.files or () if f.parts[0] != '..'}
    assert {'rclpy', 'sensor_msgs', 'rosidl_parser', 'ament_index_python'} <= hidden
    (source,) = [p for p in site.getsitepackages() if os.path.isdir(p)]
    for entry in os.listdir(source):
        if entry not in hidden and entry != '__pycache__':
            (target / entry).symlink_to(os.path.join(source, entry))
    (target / 'axis_drive_ros_source.pth').write_text(f'{REPO}\n')   # the source tree
    return python


@pytest.fixture(scope='module')
def python(tmp_path_factory):
    return ros_free_venv(tmp_path_factory.mktemp('no_ros') / 'venv')


def axis_sim(python, *args, cwd):
    env = {k: v for k, v in os.environ.items() if k not in ROS_HIDDEN}
    return subprocess.run([str(python), '-m', 'axis_drive_ros.cli', *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=300)


def here(capsys, *args) -> str:
    """``axis-sim ARGS`` in this process, with ROS: its standard output."""
    capsys.readouterr()
    assert main(list(args)) == 0
    return capsys.readouterr().out


def test_rclpy_cannot_be_imported_there_and_the_package_is_the_source_tree(python):
    env = {k: v for k, v in os.environ.items() if k not in ROS_HIDDEN}
    for module in ('rclpy', 'sensor_msgs.msg', 'rosidl_runtime_py', 'ament_index_python'):
        r = subprocess.run([str(python), '-c', f'import {module}'], env=env,
                           capture_output=True, text=True)
        assert r.returncode == 1 and 'ModuleNotFoundError' in r.stderr, module
    r = subprocess.run([str(python), '-c', 'import numpy, mcap, axis_drive_ros; '
                        'print(axis_drive_ros.__file__)'], env=env, capture_output=True,
                       text=True, check=True)
    assert r.stdout.strip() == str(REPO / 'axis_drive_ros' / '__init__.py')


def test_pure_run_writes_the_same_bag_and_analyze_reads_it_the_same(python, tmp_path, capsys):
    # The runs and the re-run without their response.png: analyze draws it below, there
    # and here, and the two plot directories are compared.
    args = ('run', '--mode', 'pure', '--duration', '0.3', '--quiet', '--no-plots', '--config',
            str(REPO / 'config' / 'axis.yaml'), '--ros-param', 'recorder.compression=lz4')
    r = axis_sim(python, *args, '--out', 'run', cwd=tmp_path)
    assert r.returncode == 0 and r.stderr == '', r.stderr
    here(capsys, *args, '--out', str(tmp_path / 'with_ros'))
    for name in ('bag_0.mcap', 'metadata.yaml'):
        assert (tmp_path / 'run' / 'bag' / name).read_bytes() == \
            (tmp_path / 'with_ros' / 'bag' / name).read_bytes(), name
    assert 'compression: lz4' in (tmp_path / 'run' / 'config.yaml').read_text()
    # The recorded run's machine and recorder.
    r = axis_sim(python, 'replay', 'run', '--as', 'drive', '--mode', 'pure', '--quiet',
                 '--no-plots', '--out', 'again', cwd=tmp_path)
    assert r.returncode == 0 and r.stderr == '', r.stderr
    assert (tmp_path / 'again' / 'bag' / 'bag_0.mcap').read_bytes() == \
        (tmp_path / 'run' / 'bag' / 'bag_0.mcap').read_bytes()
    r = axis_sim(python, 'analyze', 'run', '--json', '--out', 'plots', cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    with_ros = here(capsys, 'analyze', str(tmp_path / 'run'), '--json', '--out',
                    str(tmp_path / 'plots_with_ros'))
    assert json.loads(r.stdout) == json.loads(with_ros)
    assert sorted(os.listdir(tmp_path / 'plots')) == sorted(os.listdir(tmp_path / 'plots_with_ros'))
    r = axis_sim(python, 'compare', 'run', 'with_ros', '--json', '--out', 'cmp', cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    with_ros = json.loads(here(capsys, 'compare', str(tmp_path / 'run'), str(tmp_path / 'with_ros'),
                               '--json', '--out', str(tmp_path / 'cmp_with_ros')))
    assert {**json.loads(r.stdout), 'sim': '', 'measured': ''} == {**with_ros, 'sim': '',
                                                                  'measured': ''}
    r = axis_sim(python, 'identify', 'run', '--json', '--out', 'idf', cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    with_ros = json.loads(here(capsys, 'identify', str(tmp_path / 'with_ros'), '--json',
                               '--out', str(tmp_path / 'idf_with_ros')))
    assert {**json.loads(r.stdout), 'bag': ''} == {**with_ros, 'bag': ''}


def test_sweep_params_and_tune_are_the_same(python, tmp_path, capsys):
    r = axis_sim(python, 'sweep', '--freqs', '3', '10', '--out', 'sweep', '--quiet', cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    here(capsys, 'sweep', '--freqs', '3', '10', '--out', str(tmp_path / 'with_ros'), '--quiet')
    assert (tmp_path / 'sweep' / 'sweep.csv').read_text() == \
        (tmp_path / 'with_ros' / 'sweep.csv').read_text()
    for args in (('params',), ('params', '--yaml'), ('tune', '--crossover-hz', '40')):
        r = axis_sim(python, *args, cwd=tmp_path)
        assert r.returncode == 0 and r.stdout == here(capsys, *args), args


def test_study_is_the_same(python, tmp_path, capsys):
    args = ('study', '--vary', 'load.slide.mass=200:500:2', '--duration', '0.05', '--quiet')
    r = axis_sim(python, *args, '--out', 'study', cwd=tmp_path)
    assert r.returncode == 0 and r.stderr == '', r.stderr
    here(capsys, *args, '--out', str(tmp_path / 'with_ros'))
    for name in ('study.csv', 'study.parquet'):
        assert (tmp_path / 'study' / name).read_bytes() == \
            (tmp_path / 'with_ros' / name).read_bytes(), name


@pytest.mark.parametrize('args, what', [
    (('run', '--mode', 'processes', '--duration', '0.1', '--out', 'out'), '--mode processes'),
    (('run', '--mode', 'in-process', '--duration', '0.1', '--out', 'out'), '--mode in-process'),
    (('sweep', '--mode', 'in-process', '--freqs', '3', '--out', 'out'), '--mode in-process'),
    (('replay', 'out'), 'replay'),
])
def test_what_needs_ros_says_in_one_line_what_to_install(python, tmp_path, args, what):
    r = axis_sim(python, *args, cwd=tmp_path)
    assert r.returncode == 2 and 'Traceback' not in r.stderr
    assert r.stderr.splitlines() == [
        f"axis-sim: error: {what} needs ROS 2 (rclpy), which is not installed here: "
        "pip install 'axis_drive_ros[ros]'"]
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize('node', ['controller', 'recorder'])
def test_a_node_executable_says_in_one_line_what_to_install(python, tmp_path, node):
    env = {k: v for k, v in os.environ.items() if k not in ROS_HIDDEN}
    r = subprocess.run([str(python), str(REPO / 'scripts' / node)], cwd=tmp_path, env=env,
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and r.stderr.splitlines() == [
        f"{node} needs ROS 2 (rclpy), which is not installed here: "
        "pip install 'axis_drive_ros[ros]'"]
