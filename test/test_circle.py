# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""``axis-sim circle`` (issue 14, item 3): the ISO 230-4 test against closed forms.

Friction off (slideway, support bearings and screw preload drag: the loops' linear regime)
and low gains (Kv = 3-4 1/s), each axis follows its sinusoid through very nearly the
first-order loop Kv / (s + Kv): the velocity loop's lag T (about 1.6 ms) shortens the
radius loss by about 2 T Kv relative (1.3 % at Kv = 4, 9 % at the default 28.8 1/s), so
the first-order closed forms hold within 2 % only at such gains (docs/gcode.md).  The Kv
the closed forms take is set here, through the potentiometer A = 2 pi K_tach Kv / (G2 G3 N)
(model.tuning.pot_setting_for; the radius loss of equal loops checks that formula).
"""

import json
import math

import numpy as np
import pytest

from axis_drive_ros.cli import main
from axis_drive_ros.commands.circle import check_feed
from axis_drive_ros.model.axes import Axes
from axis_drive_ros.model.gcode import circle_test_program, parse
from axis_drive_ros.model.interpolator import AxisLimits, Interpolator
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.tuning import pot_setting_for

RADIUS, FEED = 0.005, 0.01
FRICTION_OFF = ['load.slide.variable_friction=false', 'load.bearings.enabled=false',
                'load.ballscrew.preload_drag=0']


def pot_for(kv: float) -> float:
    """The potentiometer setting A of a position gain ``kv`` (1/s) on the default axis."""
    return pot_setting_for(Machine.default(), kv)


def first_order_path(kv_x, kv_y, clockwise, samples=7200):
    """The steady-state path of the two loops Kv / (s + Kv), evenly spaced in time."""
    w, turn = FEED / RADIUS, -1.0 if clockwise else 1.0
    t = np.arange(samples) * (2 * math.pi / w / samples)
    gain = [1 / math.sqrt(1 + (w / kv) ** 2) for kv in (kv_x, kv_y)]
    lag = [math.atan(w / kv) for kv in (kv_x, kv_y)]
    return np.column_stack([RADIUS * gain[0] * np.cos(w * t - lag[0]),
                            turn * RADIUS * gain[1] * np.sin(w * t - lag[1])])


def major_axis_deg(path):
    """The direction (deg, [0, 180)) of the largest second moment of a centred path."""
    values, vectors = np.linalg.eigh(path.T @ path)
    return math.degrees(math.atan2(vectors[1, -1], vectors[0, -1])) % 180.0


def circle(out, kv_x, kv_y, sets=FRICTION_OFF, radius=RADIUS, feed=FEED, overrun=180,
           way='ccw'):
    args = ['circle', '--radius', repr(radius), '--feed', repr(feed), f'--{way}', '--overrun',
            repr(overrun), '--out', str(out), '--quiet',
            '--set', f'x_axis.controller.position_controller.pot_setting={pot_for(kv_x)!r}',
            '--set', f'y_axis.controller.position_controller.pot_setting={pot_for(kv_y)!r}']
    for s in sets:
        args += ['--set', s]
    assert main(args) == 0
    with open(out / 'metrics.json', encoding='utf-8') as f:
        return json.load(f)['directions'][way]


@pytest.fixture(scope='module')
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp('circle')
    return root, {name: circle(root / name, *kv, way=way) for name, kv, way in
                  (('equal', (4.0, 4.0), 'ccw'), ('y_lags', (4.0, 3.0), 'ccw'),
                   ('x_lags', (3.0, 4.0), 'ccw'), ('y_lags_cw', (4.0, 3.0), 'cw'))}


def test_equal_loops_lose_the_first_order_radius(runs):
    root, metrics = runs
    m = metrics['equal']
    kv = 4.0
    expected = RADIUS * (1 - 1 / math.sqrt(1 + (FEED / (RADIUS * kv)) ** 2))   # 528 um
    assert m['radius_loss'] == pytest.approx(expected, rel=0.02)   # measured 1.2 % short
    assert m['kv_x'] == pytest.approx(kv, rel=1e-9)
    # Equal loops make a circle: G and the ellipse are small beside the loss (G: 6 um, the
    # lead-in's transient, 6.3 time constants old at 0 deg, where the measured circle starts).
    assert m['circular_deviation'] < 0.02 * expected
    assert m['ellipse']['major'] - m['ellipse']['minor'] < 0.01 * expected
    assert (root / 'equal' / 'circle.png').stat().st_size > 10_000
    assert (root / 'equal' / 'circle_ccw.nc').read_text().count('G3') == 3


@pytest.mark.parametrize('case, kv_x, kv_y, quadrant', [
    ('y_lags', 4.0, 3.0, (90.0, 180.0)), ('x_lags', 3.0, 4.0, (0.0, 90.0)),
    ('y_lags_cw', 4.0, 3.0, (0.0, 90.0))])
def test_mismatched_gains_make_the_predicted_ellipse(runs, case, kv_x, kv_y, quadrant):
    m = runs[1][case]
    predicted = m['predicted']
    path = first_order_path(kv_x, kv_y, clockwise=case.endswith('_cw'))
    # The lagging axis tilts the major axis towards 135 deg (Y lags) or 45 deg (X lags);
    # at w/Kv = 0.5-0.67 the lags themselves turn it 15 deg further (ccw): 150 and 60 deg.
    # Clockwise the path is mirrored in X: Y lagging, 180 - 150 = 30 deg.
    assert quadrant[0] < m['ellipse']['angle_deg'] < quadrant[1]
    assert predicted['angle_deg'] == pytest.approx(major_axis_deg(path), abs=0.01)
    assert m['ellipse']['angle_deg'] == pytest.approx(predicted['angle_deg'], abs=1.0)
    size = m['ellipse']['major'] - m['ellipse']['minor']               # 620 um predicted
    assert size == pytest.approx(predicted['major'] - predicted['minor'], rel=0.02)
    assert m['ellipse']['minor'] == pytest.approx(predicted['minor'], rel=0.005)
    # The radius loss predicted is the metric's statistic: R - mean |p| over time (687 um;
    # the equal-area radius would say 703).  Measured, the velocity loop's lag shortens it
    # by about 2 T Kv_x relative (1.3 %), as with equal loops: within 2.5 %.
    mean_loss = RADIUS - np.linalg.norm(path, axis=1).mean()
    assert predicted['radius_loss'] == pytest.approx(mean_loss, rel=1e-6)
    assert m['radius_loss'] == pytest.approx(mean_loss, rel=0.025)


def test_slideway_friction_makes_outward_spikes_at_the_quadrants(runs):
    root, metrics = runs
    friction = circle(root / 'friction', 4.0, 4.0, sets=(), overrun=90)
    for angle in ('0', '90', '180', '270'):
        assert friction['reversal_spikes'][angle] > 4e-6        # an axis stuck: outward, 6-7 um
    for angle in ('90', '180', '270'):   # (at 0 deg, the lead-in's transient: 0.9 um)
        assert abs(metrics['equal']['reversal_spikes'][angle]) < 0.1e-6


def test_an_earlier_output_is_not_replaced_without_force(runs, capsys):
    root, _ = runs
    before = (root / 'equal' / 'metrics.json').read_bytes()
    assert main(['circle', '--radius', '0.01', '--feed', '0.01', '--out',
                 str(root / 'equal')]) == 2
    assert (root / 'equal' / 'metrics.json').read_bytes() == before
    assert capsys.readouterr().err.count('\n') == 1


def test_a_feed_beyond_the_axes_limits_is_refused(tmp_path, capsys):
    # The speed the interpolator actually plans on the measured circle for a feed it cannot
    # run (1 m/s): the cap, sqrt(0.9 a R / 2) = 67 mm/s with the default 2 m/s^2.
    text, line = circle_test_program(RADIUS, 1.0, overrun_deg=180)
    segments = parse(text)
    plan = Interpolator(segments, {'x': AxisLimits(), 'y': AxisLimits()}, dt=1e-3)
    measured = [seg.line for seg in segments].index(line)
    profile = plan.profiles[measured]
    speed = float(profile.evaluate(np.array([profile.duration / 2]))[1][0])
    assert speed < 0.07
    out = tmp_path / 'out'
    assert main(['circle', '--radius', repr(RADIUS), '--feed', repr(speed * 1.001),
                 '--out', str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and '--feed' in err and f'{speed:.6g} m/s' in err
    assert not out.exists()
    axes = Axes.from_nested({}, {'x_axis': {}, 'y_axis': {}})
    check_feed(axes, RADIUS, speed * (1 - 1e-9))     # the planned speed itself runs
