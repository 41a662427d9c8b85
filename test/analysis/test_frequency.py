# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Sine fits, the sine sweep and the chirp estimate (analysis/frequency.py).

Independent truths: closed-form sinusoids for the fit, the python-control model of
analysis/linear.py for the closed-loop response of the linear machine, and closed-form
first- and second-order magnitudes for the bandwidth and resonance finders.
"""

import csv
import json
import math
import os
import sys
import types

import numpy as np
import pytest

from axis_drive_ros import cli
from axis_drive_ros.analysis import frequency, linear
from axis_drive_ros.commands import analysis as commands
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate


def pure(machine, index):
    return simulate(machine)


@pytest.fixture
def main():
    """The axis-sim entry point (analyze and sweep are registered by cli.build_parser)."""
    return cli.main


def linear_machine(extra=()):
    m = Machine.default()
    return m.with_overrides(linear.linear_overrides(m) + list(extra))


# The fit -------------------------------------------------------------------------------

@pytest.mark.parametrize('amp, phase, offset, freq', [
    (1.0, 0.0, 0.0, 2.0), (0.083, -1.3, 0.5, 7.3), (2e-3, 2.9, -40.0, 0.37),
    (5.0, -3.1, 1e3, 111.0)])
def test_fit_recovers_sinusoid_exactly(amp, phase, offset, freq):
    t = 0.123 + np.arange(1777) * 1e-3          # not a whole number of cycles
    y = amp * np.sin(2 * np.pi * freq * t + phase) + offset
    fit = frequency.fit_sine(t, y, freq)
    assert fit.amplitude == pytest.approx(amp, rel=1e-10)
    assert math.remainder(fit.phase - phase, 2 * math.pi) == pytest.approx(0.0, abs=1e-10)
    assert fit.offset == pytest.approx(offset, rel=1e-10, abs=1e-10)
    assert fit.phasor == pytest.approx(amp * np.exp(1j * phase), rel=1e-10)


def test_fit_rejects_harmonics_over_whole_cycles():
    # 50 samples per cycle, 6 cycles: sin(3wt), cos(5wt) are orthogonal to the basis,
    # where a peak reading would be off by their amplitude.
    freq, dt = 2.0, 0.01
    t = np.arange(300) * dt
    wt = 2 * np.pi * freq * t
    y = 0.7 * np.sin(wt + 0.4) + 0.3 * np.sin(3 * wt) - 0.2 * np.cos(5 * wt) + 0.1
    fit = frequency.fit_sine(t, y, freq)
    assert fit.amplitude == pytest.approx(0.7, rel=1e-12)
    assert fit.phase == pytest.approx(0.4, abs=1e-12)
    assert fit.offset == pytest.approx(0.1, rel=1e-12)
    assert abs(np.max(y) - 0.1 - 0.7) > 0.1


def test_fit_with_noise_within_its_standard_error():
    # Least squares with white noise sigma over N samples: the standard error of each
    # quadrature coefficient is sigma sqrt(2 / N); 5 of them bound amplitude and phase.
    rng = np.random.default_rng(7)
    freq, sigma, n = 3.0, 0.05, 4000
    t = np.arange(n) * 1e-3
    bound = 5 * sigma * math.sqrt(2 / n)
    for amp, phase in [(1.0, 0.3), (0.2, -2.0), (0.5, 3.0)]:
        y = amp * np.sin(2 * np.pi * freq * t + phase) + 2.0 + rng.normal(0, sigma, n)
        fit = frequency.fit_sine(t, y, freq)
        assert abs(fit.amplitude - amp) < bound                       # measured < 1.7e-3
        assert abs(math.remainder(fit.phase - phase, 2 * math.pi)) < bound / amp
        assert abs(fit.offset - 2.0) < 5 * sigma / math.sqrt(n)
        assert fit.residual_rms == pytest.approx(sigma, rel=0.05)


# Closed loop against the python-control model -----------------------------------------

FREQS = [0.7, 3.0, 8.0, 20.0, 60.0]


def test_sine_sweep_matches_linear_model():
    m = linear_machine()
    sweep = frequency.sine_sweep(m, FREQS, pure)
    gain, phase = linear.frequency_response(m, FREQS)
    np.testing.assert_allclose(sweep.gain, gain, rtol=0.01)          # measured 1e-7
    np.testing.assert_allclose(sweep.phase_deg, phase, rtol=0, atol=1.0)   # 5e-6 deg
    # Far inside the 1 % / 1 deg asked for: only the exp(-12) transient is left.
    np.testing.assert_allclose(sweep.gain, gain, rtol=1e-5)
    np.testing.assert_allclose(sweep.phase_deg, phase, rtol=0, atol=1e-3)


def test_phase_branch_follows_the_model_for_sparse_frequencies():
    # 1 Hz and 100 Hz are 250 deg apart: unwrapping the two points alone would say +99 deg.
    m = linear_machine()
    sweep = frequency.sine_sweep(m, [1.0, 100.0], pure)
    grid = np.union1d(np.geomspace(1e-3, 100.0, 2000), [1.0])     # unwrapped densely
    _, phase = linear.frequency_response(m, grid)
    np.testing.assert_allclose(sweep.phase_deg, phase[np.searchsorted(grid, [1.0, 100.0])],
                               atol=1e-3)
    assert sweep.phase_deg[1] == pytest.approx(-261.6, abs=0.1)


def test_sine_sweep_fits_whole_cycles_after_the_transient():
    m = linear_machine()
    settle = frequency.settle_time(m)
    # Slowest closed-loop pole of the tuned loop: -29 1/s (docs/model.md), 12 time constants.
    assert settle == pytest.approx(12 / 29.2, rel=0.01)
    for f in FREQS:
        plan = frequency.plan_sine(m, f, settle)
        d = plan.machine['controller.demand']
        assert d.profile == 'sine' and d.frequency == f
        assert d.peak_velocity == m['controller.demand'].peak_velocity   # paper Fig. 7
        cycles_skipped = (plan.t0 - d.start_time) * f
        assert cycles_skipped == pytest.approx(round(cycles_skipped), abs=1e-9)
        assert plan.t0 - d.start_time >= max(settle, 1 / f) - 1e-12
        assert plan.cycles >= 2 and plan.cycles / f >= 0.2 - 1e-12
        assert plan.machine.run.duration >= plan.t0 + plan.cycles / f


def test_chirp_matches_linear_model():
    m = linear_machine()
    sweep = frequency.chirp_sweep(m, 0.5, 50.0, pure, points=9)
    assert sweep.freqs[0] == pytest.approx(0.5) and sweep.freqs[-1] == pytest.approx(50.0)
    gain, phase = linear.frequency_response(m, sweep.freqs)
    np.testing.assert_allclose(sweep.gain, gain, rtol=0.01)          # measured 2e-7
    np.testing.assert_allclose(sweep.phase_deg, phase, rtol=0, atol=1.0)   # 2e-5 deg


def test_default_machine_bandwidth_consistent_with_linear_model():
    m = Machine.default()
    sweep = frequency.sine_sweep(m, frequency.default_frequencies(m), pure)
    assert len(sweep.freqs) == 12 and sweep.freqs[0] == 0.5 and sweep.freqs[-1] == 100.0
    bw, bw_model = frequency.bandwidth(sweep.freqs, sweep.gain), frequency.predicted_bandwidth(m)
    # The predicted bandwidth is where python-control's gain is -3 dB.
    g, _ = linear.frequency_response(m, [bw_model])
    assert 20 * math.log10(g[0]) == pytest.approx(-3.0, abs=1e-9)
    assert 4.0 < bw_model < 6.0                                      # 4.976 Hz
    # Friction and quantisation change the gain by < 0.2 % up to 9 Hz: same bandwidth.
    assert bw == pytest.approx(bw_model, rel=0.02)                   # measured +3e-3 (4.991 Hz)
    assert frequency.resonance(sweep.freqs, sweep.gain) is None      # no overshoot (Fig. 6)
    low = sweep.freqs < 10
    np.testing.assert_allclose(sweep.gain[low], np.abs(sweep.predicted[low]), rtol=0.01)   # 1.6e-3


# Bandwidth and resonance finders -------------------------------------------------------

def test_bandwidth_of_first_order_closed_form():
    fc = 7.0
    f = np.geomspace(0.5, 100.0, 12)
    gain = 1 / np.abs(1 + 1j * f / fc)
    exact = fc * math.sqrt(10 ** 0.3 - 1)        # |G| = -3 dB exactly
    assert frequency.bandwidth(f, gain) == pytest.approx(exact, rel=2e-3)
    assert frequency.bandwidth(f, gain, level_db=-20) == pytest.approx(
        fc * math.sqrt(10 ** 2 - 1), rel=2e-3)
    assert frequency.bandwidth(f[f < 5], gain[f < 5]) is None        # not reached
    assert frequency.bandwidth(f[f > 10], gain[f > 10]) is None      # below from the start
    assert frequency.resonance(f, gain) is None


def test_resonance_of_second_order_closed_form():
    fn, zeta = 12.0, 0.2
    f = np.geomspace(1.0, 100.0, 4001)
    gain = 1 / np.abs(1 - (f / fn) ** 2 + 2j * zeta * f / fn)
    f_peak, db_peak = frequency.resonance(f, gain)
    assert f_peak == pytest.approx(fn * math.sqrt(1 - 2 * zeta ** 2), rel=2e-3)
    assert db_peak == pytest.approx(-20 * math.log10(2 * zeta * math.sqrt(1 - zeta ** 2)),
                                    abs=1e-4)
    # Above 0 dB until sqrt(2) f_peak, then the first -3 dB crossing.
    w = np.sqrt(1 - 2 * zeta ** 2 + np.sqrt((1 - 2 * zeta ** 2) ** 2 - 1 + 10 ** 0.3))
    assert frequency.bandwidth(f, gain) == pytest.approx(fn * w, rel=1e-6)


def test_frequencies_must_be_below_nyquist():
    m = Machine.default()
    for bad in ([0.0], [-1.0], [500.0], [1.0, 800.0], [float('nan')], []):
        with pytest.raises(ValueError, match='out of range'):
            frequency.check_frequencies(m, bad)
    np.testing.assert_array_equal(frequency.check_frequencies(m, [5, 1, 5]), [1.0, 5.0])


# The command ---------------------------------------------------------------------------

def linear_sets():
    return [x for s in linear.linear_overrides(Machine.default()) for x in ('--set', s)]


def test_sweep_command_writes_csv_plot_and_summary(tmp_path, main, capsys):
    out = tmp_path / 'sweep'
    assert main(['sweep', '--freqs', '1', '4', '16', '--out', str(out), *linear_sets()]) == 0
    rows = list(csv.DictReader((out / 'sweep.csv').open()))
    assert list(rows[0]) == list(frequency.CSV_COLUMNS)
    f = np.array([float(r['freq_hz']) for r in rows])
    gain, phase = linear.frequency_response(linear_machine(), f)
    np.testing.assert_allclose(f, [1, 4, 16])
    np.testing.assert_allclose([float(r['gain']) for r in rows], gain, rtol=1e-5)
    np.testing.assert_allclose([float(r['phase_deg']) for r in rows], phase, atol=1e-3)
    np.testing.assert_allclose([float(r['predicted_gain']) for r in rows], gain, rtol=1e-9)
    np.testing.assert_allclose([float(r['gain_db']) for r in rows], 20 * np.log10(gain),
                               atol=1e-4)
    assert (out / 'bode.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    summary = json.loads((out / 'sweep.json').read_text())
    assert summary['bandwidth_hz'] == pytest.approx(summary['predicted_bandwidth_hz'], rel=0.05)
    assert summary['resonance_hz'] is None and summary['method'] == 'sine'
    text = capsys.readouterr().out
    assert '-3 dB bandwidth' in text and 'resonance peak: none' in text


def test_sweep_chirp_command(tmp_path, main):
    out = tmp_path / 'chirp'
    assert main(['sweep', '--chirp', '1', '40', '--points', '6', '--out', str(out), '--quiet',
                 *linear_sets()]) == 0
    rows = list(csv.DictReader((out / 'sweep.csv').open()))
    f = np.array([float(r['freq_hz']) for r in rows])
    np.testing.assert_allclose(f, np.geomspace(1, 40, 6))
    gain, _ = linear.frequency_response(linear_machine(), f)
    np.testing.assert_allclose([float(r['gain']) for r in rows], gain, rtol=1e-3)


@pytest.mark.parametrize('args, expected', [
    (['--freqs', '1', '600'], 'out of range (0, 500) Hz'),
    (['--chirp', '5', '5'], 'must differ'),
    (['--points', '1'], '--points = 1: out of range [2, 1000]'),
    (['--set', 'load.slide.mas=3'], "did you mean 'mass'"),
])
def test_sweep_bad_input_one_line_exit_2_nothing_written(tmp_path, main, capsys, args,
                                                           expected):
    out = tmp_path / 'sweep'
    assert main(['sweep', '--out', str(out), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and expected in err[0]
    assert list(tmp_path.iterdir()) == []


def test_sweep_refuses_existing_output(tmp_path, main, capsys):
    (tmp_path / 'sweep').mkdir()
    assert main(['sweep', '--freqs', '2', '--out', str(tmp_path / 'sweep')]) == 2
    assert '--force' in capsys.readouterr().err


def test_ros_modes_run_each_frequency_and_read_its_bag(tmp_path, main, monkeypatch):
    # simulate_in_mode stands in for the nodes (it leaves a bag/ in the run's workdir);
    # the fit must take each run's trace from read_run, not from the in-memory result.
    m = linear_machine()
    config = tmp_path / 'machine.yaml'
    config.write_text(m.to_yaml())
    runs = {}

    def fake_simulate_in_mode(machine, mode, workdir, *args, **kwargs):
        assert mode == 'in-process'
        os.makedirs(os.path.join(workdir, 'bag'))
        runs[os.path.join(workdir, 'bag')] = machine
        return None

    def read_run(path):
        trace = simulate(runs[path])
        return types.SimpleNamespace(trace=trace, complete=True, problem=None,
                                     steps=len(trace.time) - 1)
    monkeypatch.setattr(commands, 'simulate_in_mode', fake_simulate_in_mode)
    monkeypatch.setitem(sys.modules, 'axis_drive_ros.bag.reader',
                        types.SimpleNamespace(read_run=read_run))
    out = tmp_path / 'sweep'
    assert main(['sweep', '--freqs', '2', '9', '--mode', 'in-process', '--config', str(config),
                 '--out', str(out), '--quiet']) == 0
    assert [r['controller.demand'].frequency for r in runs.values()] == [2.0, 9.0]
    assert sorted(p.name for p in (out / 'runs').iterdir()) == ['00', '01']
    rows = list(csv.DictReader((out / 'sweep.csv').open()))
    gain, _ = linear.frequency_response(m, [2.0, 9.0])
    np.testing.assert_allclose([float(r['gain']) for r in rows], gain, rtol=1e-5)


def test_a_mode_below_0_db_is_a_resonance_and_ripple_is_not():
    """A second-order peak scaled below 0 dB after a roll-off (a transmission mode in the
    slide's response) is found, refined between coarse points; a bump under 1 dB is not."""
    fn, zeta = 97.0, 0.05
    f = np.arange(60.0, 130.0, 2.0)
    gain = 0.02 / np.abs(1 - (f / fn) ** 2 + 2j * zeta * f / fn) + 0.5 * 60.0 / f
    dense = np.linspace(60.0, 130.0, 700001)
    exact = 0.02 / np.abs(1 - (dense / fn) ** 2 + 2j * zeta * dense / fn) + 0.5 * 60.0 / dense
    mode = dense > 80.0                          # the local maximum, not the roll-off's start
    f_peak, db_peak = frequency.resonance(f, gain)
    assert db_peak < 0
    assert f_peak == pytest.approx(dense[mode][np.argmax(exact[mode])], rel=2e-3)
    assert db_peak == pytest.approx(20 * math.log10(exact[mode].max()), abs=0.05)
    ripple = 0.5 * 60.0 / f * (1 + 0.05 * np.exp(-((f - 97.0) / 3.0) ** 2))
    assert frequency.resonance(f, ripple) is None
