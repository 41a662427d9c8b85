# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""package.xml is a valid format-3 manifest whose dependencies match the imports."""

import ast
import xml.etree.ElementTree as ET
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
# Format 3 (REP 149): the order and multiplicity of the leading elements.
HEAD = ('name', 'version', 'description', 'maintainer', 'license')
DEPENDS = {'buildtool_depend', 'build_depend', 'build_export_depend', 'exec_depend',
           'depend', 'doc_depend', 'test_depend', 'buildtool_export_depend', 'conflict',
           'replace', 'group_depend', 'member_of_group'}
ALLOWED = set(HEAD) | {'url', 'author'} | DEPENDS | {'export'}
PYTHON_KEYS = {'numpy': 'python3-numpy', 'yaml': 'python3-yaml', 'scipy': 'python3-scipy',
               'matplotlib': 'python3-matplotlib', 'tqdm': 'python3-tqdm'}
PIP_ONLY = {'mcap', 'lz4', 'zstandard', 'mcap_ros2', 'rosbags', 'control',  # requirements.lock
            'pyarrow', 'dask', 'distributed'}


def manifest():
    return ET.parse(REPO / 'package.xml').getroot()


def imported_modules():
    found = set()
    for path in [*REPO.glob('axis_drive_ros/**/*.py'), *REPO.glob('launch/*.py')]:
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                found |= {a.name.split('.')[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                found.add(node.module.split('.')[0])
    return found


def test_format3_structure():
    root = manifest()
    assert root.tag == 'package' and root.get('format') == '3'
    tags = [child.tag for child in root]
    assert set(tags) <= ALLOWED, set(tags) - ALLOWED
    head = [t for t in tags if t in HEAD]
    assert head[:3] == ['name', 'version', 'description']
    assert tags.index('license') < min(tags.index(t) for t in tags if t in DEPENDS)
    assert root.findtext('name') == 'axis_drive_ros'
    assert all(m.get('email') for m in root.findall('maintainer'))
    assert root.find('export/build_type').text == 'ament_python'
    import re
    assert re.fullmatch(r'\d+\.\d+\.\d+', root.findtext('version'))
    setup = (REPO / 'setup.py').read_text()
    assert f"version='{root.findtext('version')}'" in setup


def test_dependencies_match_imports():
    declared = {e.text for e in manifest() if e.tag in ('exec_depend', 'depend')}
    imports = imported_modules()
    ros = {m for m in imports if m.endswith(('_msgs', '_interfaces')) or m in (
        'rclpy', 'ament_index_python', 'launch', 'launch_ros')}
    needed = ros | {PYTHON_KEYS[m] for m in imports if m in PYTHON_KEYS}
    assert needed <= declared, f'imported but not declared: {needed - declared}'
    assert declared <= needed, f'declared but never imported: {declared - needed}'
    third_party = {m for m in imports if m not in ros and m not in PYTHON_KEYS
                   and m != 'axis_drive_ros' and not _stdlib(m)}
    assert third_party <= PIP_ONLY, third_party - PIP_ONLY


def _stdlib(module):
    import sys
    return module in sys.stdlib_module_names or module == '__future__'


def setup_keywords():
    """install_requires and extras_require, read from setup.py's call (ast)."""
    tree = ast.parse((REPO / 'setup.py').read_text())
    call = next(n for n in ast.walk(tree) if isinstance(n, ast.Call)
                and getattr(n.func, 'id', '') == 'setup')
    return {k.arg: ast.literal_eval(k.value) for k in call.keywords
            if k.arg in ('install_requires', 'extras_require')}


def requirement_names(lines):
    import re
    return [re.split(r'[\[=<>]', line)[0] for line in lines
            if line.strip() and not line.startswith('#')]


def test_install_requires_and_the_ros_extra_are_what_the_package_imports():
    from importlib.metadata import packages_distributions
    keywords = setup_keywords()
    requires, ros = keywords['install_requires'], keywords['extras_require']['ros']
    # Every third-party module outside the ROS wheels that the package imports, by the
    # distribution that installs it here; the ROS ones come with the extra alone.
    owners = packages_distributions()
    imports = imported_modules() - {'axis_drive_ros', 'launch', 'launch_ros'}
    third_party = {m for m in imports if not _stdlib(m)}
    ros_wheels = {m for m in third_party if any(d.startswith('ros-') for d in owners[m])}
    found = {owners[m][0] for m in third_party - ros_wheels}
    assert {'rclpy', 'sensor_msgs'} <= ros_wheels
    assert sorted(found, key=str.lower) == sorted(requires, key=str.lower)
    listed = (REPO / 'requirements.txt').read_text().splitlines()
    names = requirement_names(listed)
    assert names[:len(requires)] == requires   # the first section, in order
    assert names[len(requires):len(requires) + len(ros)] == requirement_names(ros)
    assert all(n.startswith('ros-') for n in requirement_names(ros))
