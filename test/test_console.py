# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A Ctrl-C while ``axis-sim`` is still loading: one line and exit status 130, no traceback.

The import of the commands and the building of the parser take a few tenths of a second
(numpy among them); an interruption there was a KeyboardInterrupt traceback.
"""

import importlib.abc
import subprocess
import sys

from axis_drive_ros import cli, console


class _InterruptedImport(importlib.abc.MetaPathFinder):
    """A Ctrl-C arriving while ``name`` is imported."""

    def __init__(self, name: str):
        self.name = name

    def find_spec(self, fullname, path=None, target=None):
        if fullname == self.name:
            raise KeyboardInterrupt


def test_a_ctrl_c_while_the_commands_load_is_one_line_and_status_130(monkeypatch, capsys):
    monkeypatch.delitem(sys.modules, 'axis_drive_ros.cli')
    monkeypatch.setattr(sys, 'meta_path', [_InterruptedImport('axis_drive_ros.cli'),
                                           *sys.meta_path])
    assert console.main() == 130
    assert capsys.readouterr().err == 'axis-sim: interrupted\n'


def test_a_ctrl_c_while_the_parser_is_built_is_one_line_and_status_130(monkeypatch, capsys):
    def interrupted():
        raise KeyboardInterrupt
    monkeypatch.setattr(cli, 'build_parser', interrupted)
    monkeypatch.setattr(sys, 'argv', ['axis-sim', 'params'])
    assert console.main() == 130
    assert capsys.readouterr().err == 'axis-sim: interrupted\n'


def test_the_installed_executable_is_the_console_entry():
    # The console_scripts wrapper imports this module's main, not cli's.
    from importlib.metadata import entry_points
    (entry,) = [e for e in entry_points(group='console_scripts') if e.name == 'axis-sim']
    assert entry.value == 'axis_drive_ros.console:main'
    done = subprocess.run([sys.executable, '-c', 'import sys; from axis_drive_ros.console '
                           'import main; sys.exit(main())', 'params', '--help'],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and 'usage: ' in done.stdout


def test_the_entry_module_imports_nothing_heavy_before_its_guard():
    # Everything the program needs is imported inside main's guard.
    code = 'import sys, axis_drive_ros.console; print(sorted(m for m in sys.modules if ' \
        'm.startswith(("numpy", "axis_drive_ros.cli"))))'
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=60)
    assert done.stdout.strip() == '[]'
