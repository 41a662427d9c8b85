# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""axis-sim import (analysis/measurement.py): a measured CSV as a run's bag, replayed.

Independent truth: a pure run exported to the measured CSV of ``compare`` at full
precision (``repr`` of every float), imported, and replayed ``--as drive`` in pure mode:
the load model re-run against the imported motion gives the original run's speed-driven
torques bit for bit, and its inertial torques within what the acceleration, the
derivative of the measured speed (the drive's own is not measured), allows.  The bag is
read back by the mcap library's own reader, not this package's.
"""

import json

import numpy as np
import pytest
from test_compare import write_csv

from axis_drive_ros import cli
from axis_drive_ros.analysis import compare as cmp
from axis_drive_ros.bag.reader import read_run

SPEED_DRIVEN = ('torque_ballscrew_drag', 'torque_slideway_friction', 'torque_bearings')
INERTIAL = ('torque_driving_pulley', 'torque_driven_pulley', 'torque_ballscrew_inertia',
            'torque_slide_inertia')
ACCELERATION_RMS = 0.03
"""Central differences of 1 ms speed samples against the drive's instantaneous
acceleration: 1.4 % RMS on this run (docs/compare.md)."""


@pytest.fixture(scope='module')
def replayed(tmp_path_factory):
    """(original run, imported run, replayed run, the CSV) of a 0.5 s sine."""
    where = tmp_path_factory.mktemp('import')
    run, csv = where / 'run', where / 'machine.csv'
    assert cli.main(['run', '--mode', 'pure', '--out', str(run), '--quiet', '--set',
                     'controller.demand.profile=sine', '--set', 'run.duration=0.5']) == 0
    sim = cmp.read_bag_series(str(run))
    write_csv(csv, {'time_s': sim.time, **sim.signals})
    assert cli.main(['import', str(csv), '--out', str(where / 'imported'), '--config',
                     str(run / 'config.yaml')]) == 0
    assert cli.main(['replay', str(where / 'imported'), '--as', 'drive', '--mode', 'pure',
                     '--out', str(where / 'replayed'), '--quiet', '--no-plots']) == 0
    return run, where / 'imported', where / 'replayed', csv


def test_the_load_rerun_on_the_imported_motion_gives_the_runs_torques(replayed):
    run, _, again, _ = replayed
    original, rerun = read_run(str(run)).trace, read_run(str(again)).trace
    assert len(rerun) == len(original)
    for name in SPEED_DRIVEN:
        assert np.array_equal(rerun['load.' + name], original['load.' + name]), name
    assert np.any(original['load.torque_slideway_friction'])
    for name in INERTIAL:
        x, y = original['load.' + name], rerun['load.' + name]
        assert np.sqrt(np.mean((y - x) ** 2)) < ACCELERATION_RMS * np.sqrt(np.mean(x ** 2))
    assert np.array_equal(rerun['drive.speed'], original['drive.speed'])


def test_the_imported_bag_has_the_runs_layout_and_nan_where_nothing_was_measured(replayed):
    from mcap.reader import make_reader
    run, imported, _, _ = replayed
    topics = []
    for bag in (run, imported):
        (mcap,) = (bag / 'bag').glob('*.mcap')
        with open(mcap, 'rb') as f:
            summary = make_reader(f).get_summary()
        topics.append(sorted(c.topic for c in summary.channels.values()))
        counts = {summary.channels[i].topic: n
                  for i, n in summary.statistics.channel_message_counts.items()}
    # One message a step on every topic, the URDF's alone once.
    assert topics[0] == topics[1] and counts.pop('/robot_description') == 1
    assert set(counts.values()) == {501}
    trace = read_run(str(imported)).trace
    assert np.all(np.isnan(trace['drive.voltage'])) and np.all(np.isnan(trace['load.load_torque']))
    assert np.all(np.isnan(trace['controller.command']))


def test_compare_and_identify_read_the_imported_run(replayed, tmp_path):
    _, imported, again, csv = replayed
    assert cli.main(['compare', str(again), str(csv), '--out', str(tmp_path / 'c')]) == 0
    result = json.loads((tmp_path / 'c' / 'compare.json').read_text())
    assert result['signals']['current_a']['rms_error'] < 1e-9
    assert cli.main(['identify', str(imported), '--kt', '0.6', '--out',
                     str(tmp_path / 'i')]) == 0
    assert 'Ke' not in json.loads((tmp_path / 'i' / 'identify.json').read_text())['parameters']


@pytest.mark.parametrize('text, message', [
    ('time_s,current_a\n0,1\n0.001,x\n0.002,1\n', "line 3, column current_a: 'x' is not"),
    ('time_s,current_a\n0,1\n0.001,1\n0.002,1\n', 'no motion to import'),
])
def test_a_bad_csv_is_one_line_and_nothing_is_written(tmp_path, capsys, text, message):
    bad, out = tmp_path / 'bad.csv', tmp_path / 'out'
    bad.write_text(text)
    assert cli.main(['import', str(bad), '--out', str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and message in err and 'Traceback' not in err
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ['bad.csv']
