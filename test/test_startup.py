# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Building the axis-sim parser imports no heavy analysis library (start-up time).

The times themselves are measured by bench/startup.py; this checks the behaviour behind
them, in a fresh interpreter (this test session has imported everything already).
"""

import subprocess
import sys

import pytest

HEAVY = ('control', 'scipy', 'matplotlib', 'rclpy', 'mcap')


def modules_after(code: str) -> set[str]:
    probe = f'import sys\n{code}\nprint(" ".join(sorted(sys.modules)))'
    r = subprocess.run([sys.executable, '-c', probe], capture_output=True, text=True,
                       timeout=60, check=True)
    return set(r.stdout.split())


@pytest.mark.parametrize('code', [
    'import axis_drive_ros.cli as c; c.build_parser()',
    'import axis_drive_ros.cli as c, contextlib, io\n'
    'with contextlib.redirect_stdout(io.StringIO()): c.main(["params"])',
])
def test_parser_and_params_import_no_analysis_library(code):
    loaded = modules_after(code)
    assert not {m for m in HEAVY if m in loaded}
