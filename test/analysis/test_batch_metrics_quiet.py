# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""BatchMetrics on rows that sit still: the crossing interpolation divides by a zero speed
change for rows that have not crossed, and masks the result; it must not warn (a study's
output would carry numpy's RuntimeWarning)."""

import warnings

from axis_drive_ros.analysis.metrics import SIGNALS, BatchMetrics, RunMetrics
from axis_drive_ros.model.batch import BatchScheduler
from axis_drive_ros.model.machine import Machine


def test_rows_at_rest_before_the_demand_starts_give_no_runtime_warning():
    machine = Machine.default().with_overrides(['run.duration=0.1',
                                                'controller.demand.start_time=0.05'])
    batch = BatchMetrics([RunMetrics(machine['controller.demand'], machine.run.exchange_period)])
    with warnings.catch_warnings():
        warnings.simplefilter('error', RuntimeWarning)
        BatchScheduler([machine]).run(batch.add, record=SIGNALS, chunk=16)
    assert batch.results()[0]['rise_time_s'] is None
