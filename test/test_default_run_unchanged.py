# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Today's default run, signal by signal, against the reference recorded before the
restructuring of issue 13 (test/data/default_run.json, read with rosbags)."""

import json
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent / 'data'))
from signals_of import summary  # noqa: E402

REFERENCE = json.loads((Path(__file__).parent / 'data' / 'default_run.json').read_text())


def test_every_signal_of_the_default_run_is_unchanged_bit_for_bit(tmp_path):
    subprocess.run([sys.executable, '-m', 'axis_drive_ros.cli', 'run', '--mode', 'pure',
                    '--out', str(tmp_path / 'run'), '--quiet'], check=True, timeout=120)
    now = summary(tmp_path / 'run' / 'bag')
    missing = sorted(set(REFERENCE) - set(now))
    assert not missing, f'signals gone: {missing}'
    changed = sorted(key for key, ref in REFERENCE.items() if now[key] != ref)
    assert not changed, f'signals changed: {changed}'
