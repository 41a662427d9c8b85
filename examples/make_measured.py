# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Write examples/measured.csv: a stand-in measurement for ``compare`` and ``import``.

    .venv/bin/python examples/make_measured.py

Not a measurement: the default machine's trapezoid with a 20 % heavier slide (360 kg),
its slide position and speed, motor speed and current sampled at 1 kHz, each rounded
to a sensor's resolution.  ``compare runs/c examples/measured.csv`` then shows the
difference the mass makes; a real machine's CSV has the same columns (docs/compare.md).
"""

import sys
from pathlib import Path

from axis_drive_ros.analysis.compare import BAG_SIGNALS
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate

DIGITS = {'position_m': 7, 'speed_m_per_s': 6, 'motor_speed_rad_per_s': 3, 'current_a': 3}


def main(out: str = str(Path(__file__).with_name('measured.csv'))) -> None:
    trace = simulate(Machine.default().with_overrides(['load.slide.mass=360']))
    columns = {name: trace[where] for name, where in BAG_SIGNALS.items()}
    lines = ['time_s,' + ','.join(columns)]
    for k in range(len(trace)):
        lines.append(f'{trace.steps[k] * trace.dt:.3f},' + ','.join(
            f'{columns[name][k]:.{DIGITS[name]}f}' for name in columns))
    Path(out).write_text('\n'.join(lines) + '\n', encoding='utf-8')


if __name__ == '__main__':
    main(*sys.argv[1:])
