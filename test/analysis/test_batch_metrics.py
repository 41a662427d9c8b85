# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""BatchMetrics (analysis/metrics.py): every row's metrics, accumulated for all rows at once,
against a RunMetrics fed that row alone, chunk by chunk: the same, bit for bit."""

import pytest

from axis_drive_ros.analysis.metrics import SIGNALS, BatchMetrics, RunMetrics
from axis_drive_ros.model.batch import BatchScheduler
from axis_drive_ros.model.machine import Machine

SETS = [[], ['drive.amplifier.current_limit=4.0'], ['controller.demand.peak_velocity=0.001'],
        ['load.slide.mass=550.0', 'controller.position_controller.pot_setting=9.0'],
        ['controller.demand.peak_velocity=0.3', 'drive.amplifier.bridge_voltage=40.0'],
        ['controller.demand.start_time=0.05', 'controller.demand.cruise_time=0.02']]


@pytest.mark.parametrize('profile, chunk', [('trapezoid', 37), ('trapezoid', 1000),
                                            ('sine', 64)])
def test_every_rows_metrics_are_its_runmetrics_bit_for_bit(profile, chunk):
    base = Machine.default().with_overrides(['run.duration=0.35',
                                             f'controller.demand.profile={profile}'])
    machines = [base.with_overrides(s) for s in SETS]
    batch = BatchMetrics([RunMetrics(m['controller.demand'], m.run.exchange_period)
                          for m in machines])
    alone = [RunMetrics(m['controller.demand'], m.run.exchange_period) for m in machines]

    def both(trace):
        batch.add(trace)
        for r, run in enumerate(alone):
            run.add(trace.row(r))
    BatchScheduler(machines).run(both, record=SIGNALS, chunk=chunk)
    results = batch.results()
    assert results == [run.result() for run in alone]
    if profile == 'trapezoid':   # rows that rise, settle and cross in different chunks
        assert len({r['rise_time_s'] for r in results}) >= 4
        assert any(r['settling_time_s'] is None for r in results)


def test_a_batch_of_one_row_is_that_rows_runmetrics():
    # The one row's exchange period and peaks are its own (there is no second row).
    machine = Machine.default().with_overrides(['run.duration=0.2'])
    batch = BatchMetrics([RunMetrics(machine['controller.demand'], machine.run.exchange_period)])
    alone = RunMetrics(machine['controller.demand'], machine.run.exchange_period)

    def both(trace):
        batch.add(trace)
        alone.add(trace.row(0))
    BatchScheduler([machine]).run(both, record=SIGNALS, chunk=64)
    assert batch.results() == [alone.result()]
    assert alone.result()['rise_time_s'] is not None
