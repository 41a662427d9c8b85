# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A run taken a chunk at a time gives what the whole run gives, bit for bit.

The pure scheduler's chunks against its whole Trace, a bag written chunk by chunk against
``write_trace`` of the whole Trace (byte for byte), the bag read back in chunks against
``read_run``'s whole Trace, the energy split and the metrics of chunks against the whole
run's, and the plots' decimated view against the minimum and maximum of every bin.
"""

import numpy as np
import pytest

from axis_drive_ros.analysis.analyze import EnergySplit, RunDigest, analyze_trace, energy_split
from axis_drive_ros.analysis.view import PlotView, plot_signals
from axis_drive_ros.bag.messages import TraceBag, write_trace
from axis_drive_ros.bag.reader import read_run, run_length
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import Trace, simulate

CUTS = [0, 1, 2, 57, 200, 311, 312, 1000, 1001, 1234]


@pytest.fixture(scope='module')
def run():
    machine = Machine.default().with_overrides(['run.duration=1.5'])
    return machine, simulate(machine)


def pieces(trace, cuts=CUTS):
    """``trace`` cut at the given rows, as chunks with their first step."""
    cuts = [c for c in cuts if c < len(trace)] + [len(trace)]
    return [Trace(trace.dt, {m: {n: a[lo:hi] for n, a in outs.items()}
                             for m, outs in trace.outputs.items()}, first_step=lo)
            for lo, hi in zip(cuts, cuts[1:])]


def joined(chunks) -> Trace:
    first = chunks[0]
    return Trace(first.dt, {m: {n: np.concatenate([c.outputs[m][n] for c in chunks])
                                for n in outs} for m, outs in first.outputs.items()},
                 first_step=first.first_step)


def assert_same_trace(a: Trace, b: Trace) -> None:
    assert a.dt == b.dt and a.first_step == b.first_step
    assert a.outputs.keys() == b.outputs.keys()
    for m in a.outputs:
        assert a.outputs[m].keys() == b.outputs[m].keys()
        for n in a.outputs[m]:
            np.testing.assert_array_equal(a.outputs[m][n], b.outputs[m][n], err_msg=f'{m}.{n}')


@pytest.mark.parametrize('changes', [(), ((700, 'controller.position_controller.pot_setting',
                                           6.0),)])
def test_scheduler_chunks_are_the_whole_run(run, changes):
    machine, whole = run
    if changes:
        whole = simulate(machine, changes=changes)
    chunks = []
    assert simulate(machine, changes=changes, sink=chunks.append) is None
    # Chunks end every 1000 steps and after a change's step; the last step comes alone.
    assert [c.first_step for c in chunks] == ([0, 701, 1000, 1500] if changes
                                              else [0, 1000, 1500])
    assert_same_trace(joined(chunks), whole)


def test_bag_written_in_chunks_is_byte_identical(run, tmp_path):
    machine, trace = run
    whole = write_trace(trace, str(tmp_path / 'whole'))
    bag = TraceBag(str(tmp_path / 'chunks'), trace.dt, len(trace) - 1)
    for chunk in pieces(trace):
        bag.add(chunk)
    chunked = bag.close()
    for name in ('bag_0.mcap', 'metadata.yaml'):
        assert (tmp_path / 'chunks' / name).read_bytes() == (tmp_path / 'whole' / name
                                                             ).read_bytes()
    assert whole != chunked


def test_bag_read_in_chunks_is_the_whole_trace(run, tmp_path):
    machine, trace = run
    path = write_trace(trace, str(tmp_path / 'bag'))
    whole = read_run(path)
    chunks = []
    streamed = read_run(path, chunks.append, chunk_steps=400)
    assert streamed.trace is None and streamed.complete and whole.complete
    assert streamed.steps == whole.steps == len(trace) - 1 == run_length(path)
    assert [c.first_step for c in chunks] == [0, 400, 800, 1200]
    assert_same_trace(joined(chunks), whole.trace)
    assert_same_trace(whole.trace, trace)


def test_cut_bag_read_in_chunks_stops_at_the_same_step(run, tmp_path):
    machine, trace = run
    path = write_trace(trace, str(tmp_path / 'bag'))
    mcap = tmp_path / 'bag' / 'bag_0.mcap'
    mcap.write_bytes(mcap.read_bytes()[:len(mcap.read_bytes()) * 2 // 3])
    whole = read_run(path)
    chunks = []
    streamed = read_run(path, chunks.append, chunk_steps=300)
    assert 0 < streamed.steps == whole.steps < len(trace) - 1
    assert streamed.problem == whole.problem and not streamed.complete
    assert_same_trace(joined(chunks), whole.trace)


def test_energy_split_and_metrics_of_chunks_are_the_whole_runs(run):
    machine, trace = run
    split = EnergySplit(machine, trace.dt)
    digest = RunDigest(machine, len(trace))
    for chunk in pieces(trace):
        split.add(chunk)
        digest.add(chunk)
    assert split.result() == energy_split(trace, machine)
    assert digest.result() == analyze_trace(trace, machine)


def test_view_of_a_short_run_is_every_sample(run):
    machine, trace = run
    view = PlotView(trace.dt, len(trace), bins=1000)
    for chunk in pieces(trace):
        view.add(chunk)
    np.testing.assert_array_equal(view.time, trace.time)
    for name, signal in plot_signals(trace).items():
        np.testing.assert_array_equal(view[name], signal)


def test_view_of_a_long_run_keeps_every_bins_extremes(run):
    machine, trace = run
    bins = 100                                   # 1501 rows: 16 a bin, the last one 13
    view = PlotView(trace.dt, len(trace), bins=bins)
    for chunk in pieces(trace):
        view.add(chunk)
    whole = PlotView.of(trace, bins=bins)
    for name, signal in plot_signals(trace).items():
        got = view[name]
        np.testing.assert_array_equal(got, whole[name])
        edges = list(range(0, len(signal), 16)) + [len(signal)]
        assert len(got) == 2 * (len(edges) - 1) == len(view.time)
        for b, (lo, hi) in enumerate(zip(edges, edges[1:])):
            part = signal[lo:hi]
            assert sorted(got[2 * b:2 * b + 2]) == [part.min(), part.max()], name
            first_is_min = np.argmin(part) <= np.argmax(part)
            assert got[2 * b] == (part.min() if first_is_min else part.max())
    t = view.time
    assert t[0] == 0.0 and np.all(np.diff(t) >= 0) and t[-1] <= trace.time[-1]


def test_view_of_a_bag_cut_short_is_sized_for_what_it_holds(run, tmp_path):
    """A 100 s run cut after 1.5 s: plotted with every sample, not bins for 100 s."""
    from axis_drive_ros.analysis.analyze import digest_bag
    machine, trace = run
    bag = TraceBag(str(tmp_path / 'bag'), trace.dt, 100_000)
    bag.add(trace)
    bag.abort('interrupted')
    digest, bag_run = digest_bag(str(tmp_path / 'bag'), machine)
    assert not bag_run.complete and bag_run.steps == len(trace) - 1
    np.testing.assert_array_equal(digest.view.time, trace.time)
    for name, signal in plot_signals(trace).items():
        np.testing.assert_array_equal(digest.view[name], signal)
