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
RESTAMPED = {key: key for key in REFERENCE if key.startswith('/x_axis/load/torques:')}
RESTAMPED['/x_axis/load/torques:reaction_torque'] = '/x_axis/reaction_torque:reaction_torque'
"""Issue 13 item 5: the load's outputs of the motion it is sent, now key -> reference key.

They are stamped with that motion's step, one step earlier than in the reference (whose
first value described no motion; the last step's value is new), and ``reaction_torque``
travels with the terms it sums."""


def test_every_signal_of_the_default_run_is_unchanged_bit_for_bit(tmp_path):
    subprocess.run([sys.executable, '-m', 'axis_drive_ros.cli', 'run', '--mode', 'pure',
                    '--out', str(tmp_path / 'run'), '--quiet', '--no-plots'], check=True,
                   timeout=120)
    now = summary(tmp_path / 'run' / 'bag')
    expected = {key: REFERENCE[key] for key in REFERENCE.keys() - set(RESTAMPED.values())}
    missing = sorted((set(expected) | set(RESTAMPED)) - set(now))
    assert not missing, f'signals gone: {missing}'
    changed = sorted(key for key, ref in expected.items() if now[key] != ref)
    assert not changed, f'signals changed: {changed}'
    moved = sorted(key for key, old in RESTAMPED.items() if not restamped(now[key], REFERENCE[old]))
    assert not moved, f're-stamped signals changed: {moved}'


def restamped(now: dict, ref: dict) -> bool:
    """``now`` is ``ref`` one stamp earlier: the same stamps, now[k] == ref[k + 1] for k < N."""
    same_stamps = all(now[f] == ref[f] for f in ('count', 'first_stamp_ns', 'last_stamp_ns'))
    return same_stamps and now['sha256_without_last'] == ref['sha256_without_first']
