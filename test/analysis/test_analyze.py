# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""axis-sim analyze (analysis/analyze.py): metrics and energy split from a run's bag.

Bags are written and read with the package's own writer and reader.  Independent truths:
the metrics ``axis-sim run`` wrote for the same machine, and closed-form energy integrals
of a synthetic trace.
"""

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from axis_drive_ros import cli
from axis_drive_ros.analysis.analyze import analyze_trace, energy_split
from axis_drive_ros.analysis.metrics import compute_metrics
from axis_drive_ros.bag.messages import write_trace
from axis_drive_ros.bag.reader import read_run
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import Trace, simulate

PNG = b'\x89PNG\r\n\x1a\n'
NOT_FROM_THE_BAG = {'wall_time_s', 'real_time_factor', 'total_wall_time_s', 'mode'}


@pytest.fixture
def main():
    """The axis-sim entry point (analyze and sweep are registered by cli.build_parser)."""
    return cli.main


# Bags ----------------------------------------------------------------------------------

class Bags:
    """Write complete, cut-short and corrupt bags with the package's own writer."""

    read_run = staticmethod(read_run)

    def write(self, trace, path):
        write_trace(trace, str(path))

    def cut(self, trace, path, fraction):
        """A bag whose recorder died ``fraction`` of the way through: (steps, problem)."""
        write_trace(trace, str(path))
        mcap = path / 'bag_0.mcap'
        data = mcap.read_bytes()
        mcap.write_bytes(data[:int(len(data) * fraction)])
        run = read_run(str(path))
        return run.steps, run.problem

    def corrupt(self, path):
        os.makedirs(path)
        (path / 'bag_0.mcap').write_bytes(b'not a bag at all')


@pytest.fixture
def bags():
    return Bags()


@pytest.fixture(scope='module')
def default_run():
    m = Machine.default()
    return m, simulate(m)


def head(trace, steps):
    return Trace(trace.dt, {mod: {n: a[:steps + 1] for n, a in outs.items()}
                            for mod, outs in trace.outputs.items()})


# Metrics -------------------------------------------------------------------------------

def test_analyze_gives_the_metrics_of_the_run(tmp_path, main, bags, capsys):
    # `axis-sim run` writes metrics.json from its in-memory trace; analyze must give the
    # same numbers from the bag, with the demand parameters from the run's config.yaml.
    run = tmp_path / 'run'
    assert main(['run', '--mode', 'pure', '--quiet', '--out', str(run), '--profile', 'trapezoid',
                 '--set', 'controller.demand.cruise_time=0.2', '--duration', '0.5']) == 0
    expected = json.loads((run / 'metrics.json').read_text())
    if not (run / 'bag').exists():                 # until `run` records one itself
        bags.write(simulate(Machine.load(str(run / 'config.yaml'))), run / 'bag')
    capsys.readouterr()
    assert main(['analyze', str(run), '--json']) == 0
    captured = capsys.readouterr()
    got = json.loads(captured.out)
    assert captured.err == ''
    assert {k: got[k] for k in expected if k not in NOT_FROM_THE_BAG} == {
        k: v for k, v in expected.items() if k not in NOT_FROM_THE_BAG}
    assert got['complete'] is True and got['rise_time_s'] < 0.1
    assert got['settling_time_s'] is not None and got['duration_s'] == pytest.approx(0.5)
    for name in ('response.png', 'torques.png', 'electrical.png'):
        assert (run / name).read_bytes()[:8] == PNG


def test_analyze_trace_is_compute_metrics_plus_energy(default_run):
    m, trace = default_run
    got = analyze_trace(trace, m)
    energy = got.pop('energy')
    assert got == compute_metrics(trace, m['controller.demand'])
    assert energy == energy_split(trace, m)


def test_text_summary_and_out_dir(tmp_path, main, bags, capsys, default_run):
    m, trace = default_run
    run = tmp_path / 'run'
    bags.write(trace, run / 'bag')
    (run / 'config.yaml').write_text(m.to_yaml())
    out = tmp_path / 'plots' / 'here'
    assert main(['analyze', str(run / 'bag'), '--out', str(out)]) == 0   # the bag itself
    text = capsys.readouterr().out
    assert 'rise_time_s' in text and 'shaft_residual_rel' in text and str(out) in text
    assert sorted(p.name for p in out.iterdir()) == ['.axis-sim-output', 'electrical.png',
                                                     'response.png', 'torques.png']
    assert sorted(p.name for p in run.iterdir()) == ['bag', 'config.yaml']


def test_bag_without_config_uses_default_machine_and_says_so(tmp_path, main, bags, capsys,
                                                              default_run):
    m, trace = default_run
    bags.write(trace, tmp_path / 'some_bag')
    assert main(['analyze', str(tmp_path / 'some_bag'), '--json']) == 0
    captured = capsys.readouterr()
    assert captured.err.count('\n') == 1 and 'default machine' in captured.err
    assert json.loads(captured.out)['rise_time_s'] == compute_metrics(
        trace, m['controller.demand'])['rise_time_s']
    assert (tmp_path / 'torques.png').exists()                     # the bag's parent


# Incomplete and unreadable input --------------------------------------------------------

def test_incomplete_bag_warns_analyzes_what_was_recovered_exit_1(tmp_path, main, bags,
                                                                 capsys, default_run):
    m, trace = default_run
    run = tmp_path / 'run'
    steps, problem = bags.cut(trace, run / 'bag', 0.5)
    assert 100 < steps < 500 and problem
    (run / 'config.yaml').write_text(m.to_yaml())
    assert main(['analyze', str(run), '--json']) == 1
    captured = capsys.readouterr()
    assert captured.err.splitlines() == [f'axis-sim: warning: {problem}']
    got = json.loads(captured.out)
    assert got['complete'] is False and got['steps'] == steps
    recovered = head(trace, steps)
    expected = compute_metrics(recovered, m['controller.demand'])
    assert {k: got[k] for k in expected} == expected
    assert got['energy'] == pytest.approx(energy_split(recovered, m), rel=1e-12, abs=1e-15)
    assert (run / 'response.png').exists()


@pytest.mark.parametrize('kind', ['missing', 'corrupt', 'nothing recovered'])
def test_unreadable_input_one_line_exit_2(tmp_path, main, bags, capsys, default_run, kind):
    path = tmp_path / 'bag'
    expected = {'missing': 'no such bag or run directory', 'corrupt': 'not'}.get(kind)
    if kind == 'corrupt':
        bags.corrupt(path)
    elif kind == 'nothing recovered':
        bags.cut(default_run[1], path, 0.01)        # the reader recovers no step at all
        expected = 'fewer than two steps recovered'
    assert main(['analyze', str(path)]) == 2
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith('axis-sim: error: ') and expected in lines[0]
    assert 'Traceback' not in captured.err and captured.out == ''


def test_bad_config_of_the_run_exit_2(tmp_path, main, bags, capsys, default_run):
    run = tmp_path / 'run'
    bags.write(default_run[1], run / 'bag')
    (run / 'config.yaml').write_text('/**/load:\n  ros__parameters: {slide: {mas: 3}}\n')
    assert main(['analyze', str(run)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and 'config.yaml' in err[0] and "did you mean 'mass'" in err[0]


def test_reader_missing_is_one_line(tmp_path, main, monkeypatch, capsys, default_run):
    write_trace(default_run[1], str(tmp_path / 'bag'))
    monkeypatch.setitem(sys.modules, 'axis_drive_ros.bag.reader', None)   # import fails
    assert main(['analyze', str(tmp_path / 'bag')]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and 'cannot read bags' in err[0]


# Energy split --------------------------------------------------------------------------

def synthetic(machine, dt=1e-5, duration=0.37, W=40.0, freq=3.3, c=0.02, C=0.8, beta=0.3,
              j_load=0.01):
    """A trace obeying eq. 4 and the shaft balance exactly, with closed-form energies.

    ``w = W sin(om t)``; load torque ``c w`` (drag) + ``C`` (slideway) + ``beta cos(om t)``
    (bearings); ``Kt i = J w' + b w + T_load``; ``V = R i + La i' + Ke w``.  The drive's
    applied torque is held over each step (midpoint value), the load's terms are
    stamped with the instant they describe, as in the modules.
    """
    mot = machine['drive.motor']
    R, La, Kt, Ke, b = (mot.resistance, mot.inductance, mot.torque_constant,
                        mot.back_emf_constant, mot.viscous_friction)
    J = mot.rotor_inertia + j_load
    om = 2 * np.pi * freq
    n = int(round(duration / dt))
    t = np.arange(n + 1) * dt
    T = t[-1]
    A, B, D = (b + c) * W / Kt, (J * W * om + beta) / Kt, C / Kt

    def w(t):
        return W * np.sin(om * t)

    def i(t):
        return A * np.sin(om * t) + B * np.cos(om * t) + D

    def terms(t):
        return c * w(t), C + 0 * t, beta * np.cos(om * t)

    di = A * om * np.cos(om * t) - B * om * np.sin(om * t)
    drag, slideway, bearings = terms(t)
    mid = np.concatenate([[0.0], t[1:] - dt / 2])
    applied = sum(terms(mid))
    zeros = np.zeros_like(t)
    trace = Trace(dt, {
        'drive': {'voltage': R * i(t) + La * di + Ke * w(t), 'current': i(t), 'speed': w(t),
                  'load_torque_applied': applied},
        'load': {'reflected_inertia': zeros + j_load, 'torque_ballscrew_drag': drag,
                 'torque_slideway_friction': slideway, 'torque_bearings': bearings}})
    # Closed forms over [0, T].
    s1, c1 = (1 - math.cos(om * T)) / om, math.sin(om * T) / om
    s2 = T / 2 - math.sin(2 * om * T) / (4 * om)
    c2 = T / 2 + math.sin(2 * om * T) / (4 * om)
    sc = math.sin(om * T) ** 2 / (2 * om)
    ii = A * A * s2 + B * B * c2 + D * D * T + 2 * A * B * sc + 2 * A * D * s1 + 2 * B * D * c1
    iw = W * (A * s2 + B * sc + D * s1)
    d_mag = 0.5 * La * (i(T) ** 2 - i(0.0) ** 2)
    exact = {
        'copper_loss_j': R * ii, 'motor_viscous_loss_j': b * W * W * s2,
        'load_work_ballscrew_drag_j': c * W * W * s2, 'load_work_slideway_friction_j': C * W * s1,
        'load_work_bearings_j': beta * W * sc,
        'load_work_j': c * W * W * s2 + C * W * s1 + beta * W * sc,
        'kinetic_energy_change_j': 0.5 * J * (W * math.sin(om * T)) ** 2,
        'magnetic_energy_change_j': d_mag, 'shaft_work_j': Kt * iw, 'back_emf_work_j': Ke * iw,
        'electrical_input_j': R * ii + d_mag + Ke * iw,
    }
    return trace, exact


@pytest.mark.parametrize('sets', [[], ['drive.motor.back_emf_constant=0.45',
                                       'drive.motor.viscous_friction=0.02']])
def test_energy_split_closed_form(sets):
    m = Machine.default().with_overrides(sets)
    trace, exact = synthetic(m)
    e = energy_split(trace, m)
    for key, value in exact.items():                        # measured 3e-8 (dt = 1e-5 s)
        assert e[key] == pytest.approx(value, rel=1e-6, abs=1e-9 * e['electrical_input_j']), key
    scale = e['electrical_input_j']
    assert abs(e['armature_residual_j']) < 1e-6 * scale     # measured 1e-10
    assert abs(e['shaft_residual_j']) < 1e-6 * scale        # measured 2e-9
    assert e['shaft_residual_rel'] == e['shaft_residual_j'] / scale
    kt, ke = m['drive.motor'].torque_constant, m['drive.motor'].back_emf_constant
    # The whole balance closes only when Kt = Ke (power conversion of eq. 4).
    assert e['balance_residual_j'] == pytest.approx(
        e['armature_residual_j'] + e['shaft_residual_j'] + (ke - kt) / kt * e['shaft_work_j'],
        abs=1e-9 * scale)


def test_energy_split_of_default_run(default_run):
    # The shaft side closes; the sampled int V i misses the D/A ripple (test_energy.py).
    m, trace = default_run
    e = energy_split(trace, m)
    assert 20 < e['electrical_input_j'] < 30                        # 25.2 J
    assert abs(e['shaft_residual_rel']) < 0.01                      # measured 1.6e-4
    assert -0.10 < e['balance_residual_rel'] < -0.05                # measured -7.2 %
    parts = sum(e[f'load_work_{t}_j'] for t in ('ballscrew_drag', 'slideway_friction',
                                                  'bearings'))
    assert parts == pytest.approx(e['load_work_j'], rel=1e-3)       # measured 2e-6
    assert e['copper_loss_j'] > 0 and e['motor_viscous_loss_j'] > 0
    assert abs(e['kinetic_energy_change_j']) < 1e-3                 # starts and ends at rest


# With the real recorder ----------------------------------------------------------------

def test_analyze_real_bag_of_a_ros_run(tmp_path):
    run = tmp_path / 'run'
    r = subprocess.run([sys.executable, '-m', 'axis_drive_ros.cli', 'run', '--mode',
                        'in-process', '--quiet', '--duration', '0.2', '--out', str(run)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert (run / 'bag').is_dir()
    r = subprocess.run([sys.executable, '-m', 'axis_drive_ros.cli', 'analyze', str(run),
                        '--json'], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    got, expected = json.loads(r.stdout), json.loads((run / 'metrics.json').read_text())
    assert {k: got[k] for k in expected if k not in NOT_FROM_THE_BAG} == {
        k: v for k, v in expected.items() if k not in NOT_FROM_THE_BAG}
