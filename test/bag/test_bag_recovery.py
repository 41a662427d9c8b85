# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Temporary name, early close and a bag cut short: read_run says what it recovered."""

import os
import shutil

import numpy as np
import pytest
import yaml
from mcap.writer import Writer
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from axis_drive_ros.bag.definitions import bag_topics
from axis_drive_ros.bag.messages import TraceBag, TraceMessages
from axis_drive_ros.bag.reader import BagError, build_trace, inspect_run, read_run, run_length
from axis_drive_ros.bag.steps import StepWriter
from axis_drive_ros.bag.writer import INFO_RECORD, MAX_CHUNK_STEPS, BagExists, BagWriter
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate


@pytest.fixture(scope='module')
def messages():
    trace = simulate(Machine.default().with_overrides(['run.duration=0.2']))
    return trace, TraceMessages(trace)


def record_offsets(data):
    """(opcode, offset) of every top-level MCAP record."""
    out, pos = [], 8
    while pos + 9 <= len(data):
        out.append((data[pos], pos))
        pos += 9 + int.from_bytes(data[pos + 1:pos + 9], 'little')
    return out


def start(path, messages, steps, chunk_steps=40):
    trace, msgs = messages
    writer = BagWriter(str(path), bag_topics('/x_axis'), msgs.dt_ns, msgs.steps - 1,
                       chunk_steps=chunk_steps)
    for k in range(steps):
        writer.write_step(k, msgs.step(k))
    return writer


def assert_prefix(run, trace, steps):
    assert run.steps == steps - 1
    for module, signals in trace.outputs.items():
        for name, x in signals.items():
            y = run.trace.outputs[module][name]
            assert y.shape == (steps,)
            assert (y.view(np.uint64) == x[:steps].view(np.uint64)).all(), f'{module}.{name}'


def test_written_under_a_temporary_name_and_renamed_when_closed(tmp_path, messages):
    bag = tmp_path / 'bag'
    writer = start(bag, messages, 201)
    assert (tmp_path / 'bag.partial' / 'bag_0.mcap').exists() and not bag.exists()
    assert not (tmp_path / 'bag.partial' / 'metadata.yaml').exists()
    with pytest.raises(BagExists):
        start(bag, messages, 0)   # not even over a bag still being written
    assert writer.close() == str(bag)
    assert sorted(os.listdir(bag)) == ['bag_0.mcap', 'metadata.yaml']
    assert not (tmp_path / 'bag.partial').exists()
    assert read_run(str(tmp_path)).complete
    with pytest.raises(BagExists):
        start(bag, messages, 0)


def test_a_bag_cut_short_gives_every_chunk_written_before(tmp_path, messages):
    trace, _ = messages
    writer = start(tmp_path / 'bag', messages, 130)     # chunks of 40: steps 0..119 on disk
    try:
        killed = tmp_path / 'killed'           # the files as a SIGKILL would leave them
        shutil.copytree(tmp_path / 'bag.partial', killed / 'bag.partial')
        run = read_run(str(killed))
        assert not run.complete
        assert 'temporary name' in run.problem and 'cut short' in run.problem
        assert 'recovered steps 0..119 of 0..200' in run.problem
        assert '\n' not in run.problem
        assert_prefix(run, trace, 120)
        # Half of the last chunk lost as well: the chunks before it still read.
        mcap = killed / 'bag.partial' / 'bag_0.mcap'
        data = mcap.read_bytes()
        last_chunk = [pos for op, pos in record_offsets(data) if op == 0x06][-1]
        mcap.write_bytes(data[:last_chunk + 100])
        run = read_run(str(killed / 'bag'))
        assert 'recovered steps 0..79 of 0..200' in run.problem
        assert_prefix(run, trace, 80)
        # Nothing but the header and the run's grid: no step, no traceback.
        mcap.write_bytes(data[:300])
        run = read_run(str(mcap))
        assert run.steps == -1 and 'no complete step' in run.problem
        assert run.trace['drive.speed'].shape == (0,)
    finally:
        writer.close()


def test_a_bag_closed_early_says_how_the_recording_ended(tmp_path, messages):
    trace, _ = messages
    writer = start(tmp_path / 'bag', messages, 57)
    writer.close('interrupted by SIGTERM')
    assert writer.bytes == sum(len(p) for k in range(57) for p in messages[1].step(k))
    before = (tmp_path / 'bag' / 'metadata.yaml').read_bytes()
    writer.close('closed again')   # closing twice does nothing
    assert (tmp_path / 'bag' / 'metadata.yaml').read_bytes() == before
    run = read_run(str(tmp_path))
    assert not run.complete
    assert run.problem == ('recording ended early: interrupted by SIGTERM; '
                           'recovered steps 0..56 of 0..200 (sim time 0.056 s of 0.2 s)')
    assert_prefix(run, trace, 57)
    with open(tmp_path / 'bag' / 'metadata.yaml', encoding='utf-8') as f:
        info = yaml.safe_load(f)['rosbag2_bagfile_information']
    assert info['message_count'] == 6 * 57
    assert info['duration']['nanoseconds'] == 56 * 1_000_000
    assert info['custom_data'] == {
        'axis_drive_ros.exchange_period_ns': '1000000', 'axis_drive_ros.final_step': '200',
        'axis_drive_ros.steps_recorded': '57', 'axis_drive_ros.end': 'interrupted by SIGTERM'}
    with Reader(tmp_path / 'bag') as reader:
        assert [c.msgcount for c in reader.connections] == [57] * 6
        assert sum(1 for _ in reader.messages()) == 6 * 57


def test_metadata_that_does_not_match_the_mcap_is_reported(tmp_path, messages):
    start(tmp_path / 'bag', messages, 201).close()
    meta = tmp_path / 'bag' / 'metadata.yaml'
    meta.write_text(meta.read_text().replace('message_count: 201', 'message_count: 200', 1))
    run = read_run(str(tmp_path))
    assert not run.complete and 'does not match' in run.problem
    meta.unlink()
    assert 'no metadata.yaml' in read_run(str(tmp_path)).problem


def test_no_bag_is_a_one_line_error(tmp_path):
    with pytest.raises(BagError, match='no bag here'):
        read_run(str(tmp_path))
    (tmp_path / 'x.mcap').write_bytes(b'not an mcap file')
    with pytest.raises(BagError, match='not an MCAP file'):
        read_run(str(tmp_path / 'x.mcap'))


def test_metadata_without_counts_or_bag_information_is_reported(tmp_path, messages):
    start(tmp_path / 'bag', messages, 201).close()
    meta = tmp_path / 'bag' / 'metadata.yaml'
    info = yaml.safe_load(meta.read_text())
    del info['rosbag2_bagfile_information']['topics_with_message_count']
    meta.write_text(yaml.safe_dump(info))
    assert read_run(str(tmp_path)).problem == 'metadata.yaml does not match the MCAP message counts'
    del info['rosbag2_bagfile_information']['custom_data']
    meta.write_text(yaml.safe_dump(info))
    assert read_run(str(tmp_path)).problem == ('metadata.yaml does not match the MCAP message '
                                               'counts; recording ended early: None')
    meta.write_text(yaml.safe_dump({'other': 1}))
    assert read_run(str(tmp_path)).problem == 'unreadable metadata.yaml (KeyError)'


def foreign_mcap(path, info: bool, late_channel: bool, message: bool = True, others=()):
    """An MCAP written by mcap's own Writer: a clock message, maybe no info record before
    it, maybe a second channel registered after it."""
    with open(path, 'wb') as f:
        writer = Writer(f)
        writer.start('ros2', 'test')
        schema = writer.register_schema('rosgraph_msgs/msg/Clock', 'ros2msg', b'')
        clock = writer.register_channel('/clock', 'cdr', schema)
        if info:
            writer.add_metadata(INFO_RECORD, {'exchange_period_ns': '1000000', 'final_step': '3'})
        for name, data in others:
            writer.add_metadata(name, data)
        if message:
            writer.add_message(clock, log_time=0, data=bytes(12), publish_time=0)
        if late_channel:
            other = writer.register_channel('/x', 'cdr', schema)
            writer.add_message(other, log_time=0, data=bytes(12), publish_time=0)
        writer.finish()
    return str(path)


def test_a_bag_not_written_by_the_recorder_is_a_one_line_error(tmp_path):
    path = foreign_mcap(tmp_path / 'a.mcap', info=False, late_channel=False)
    with pytest.raises(BagError) as err:
        read_run(path)
    assert str(err.value) == (f"{path}: not an axis_drive_ros bag (no 'axis_drive_ros' record "
                              'before the first message)')
    with pytest.raises(BagError) as err:
        run_length(path)
    assert str(err.value) == f"{path}: no 'axis_drive_ros' record before the first message"
    path = foreign_mcap(tmp_path / 'empty.mcap', info=False, late_channel=False, message=False)
    with pytest.raises(BagError) as err:
        read_run(path)
    assert str(err.value) == f"{path}: not an axis_drive_ros bag (no 'axis_drive_ros' record)"
    path = foreign_mcap(tmp_path / 'b.mcap', info=True, late_channel=True)
    assert run_length(path) == 3
    with pytest.raises(BagError) as err:
        read_run(path)
    assert str(err.value) == f'{path}: channel 2 registered after the first message'
    damaged = tmp_path / 'c.mcap'
    damaged.write_bytes(b'\x89MCAP0\r\n' + b'garbage!' * 4)
    with pytest.raises(BagError) as err:
        run_length(str(damaged))
    assert str(err.value) == f'{damaged}: unreadable (RecordLengthLimitExceeded)'


def test_inspect_run_reads_the_whole_bag_and_keeps_no_step(tmp_path, messages):
    start(tmp_path / 'bag', messages, 201).close()
    run = inspect_run(str(tmp_path))
    assert (run.trace, run.steps, run.final_step, run.complete) == (None, 200, 200, True)


def test_a_bag_and_a_temporary_one_beside_it(tmp_path, messages, monkeypatch):
    start(tmp_path / 'bag', messages, 201).close()
    (tmp_path / 'bag.partial').mkdir()   # an empty leftover: the closed bag is the one
    assert read_run(str(tmp_path / 'bag')).complete
    elsewhere = tmp_path / 'cwd'
    elsewhere.mkdir()
    (elsewhere / 'bag_0.mcap').write_bytes(b'')   # found only relative to the run
    monkeypatch.chdir(elsewhere)
    assert read_run(str(tmp_path)).complete


NEVER_CLOSED = ("bag still under its temporary name 'bag.partial' (never closed: recorder "
                'killed?); bag cut short (no footer); recovered ')


@pytest.mark.parametrize('steps, recovered', [
    (0, 'no complete step of 0..200 (sim time 0 s of 0.2 s)'),
    (1, 'steps 0..0 of 0..200 (sim time 0 s of 0.2 s)'),
    (80, 'steps 0..79 of 0..200 (sim time 0.079 s of 0.2 s)')])
def test_a_bag_never_closed_says_so(tmp_path, messages, steps, recovered):
    start(tmp_path / 'bag', messages, steps, chunk_steps=1)
    run = read_run(str(tmp_path))
    assert run.problem == NEVER_CLOSED + recovered
    assert (run.path, run.steps, run.complete) == (str(tmp_path / 'bag.partial'), steps - 1, False)
    assert run.info == {'format': '1', 'exchange_period_ns': '1000000', 'final_step': '200',
                        'chunk_steps': '1'}
    if steps:
        assert run.topics == [t.name for t in bag_topics('/x_axis')] == [
            '/clock', '/x_axis/setpoint', '/x_axis/demand', '/x_axis/velocity',
            '/x_axis/reaction_torque', '/x_axis/load/torques']


def test_a_damaged_chunk_fails_its_crc(tmp_path, messages):
    _, msgs = messages
    writer = BagWriter(str(tmp_path / 'bag'), bag_topics('/x_axis'), msgs.dt_ns, msgs.steps - 1,
                       compression='none', chunk_steps=40)
    for k in range(msgs.steps):
        writer.write_step(k, msgs.step(k))
    writer.close()
    mcap = tmp_path / 'bag' / 'bag_0.mcap'
    data = bytearray(mcap.read_bytes())
    third = [pos for op, pos in record_offsets(data) if op == 0x06][2]
    end = third + 9 + int.from_bytes(data[third + 1:third + 9], 'little')
    data[end - 3] ^= 0x01   # a value of the chunk's last message: only the CRC tells
    mcap.write_bytes(bytes(data))
    run = read_run(str(tmp_path))
    assert run.steps == 79
    assert 'bag cut short (no footer, last record incomplete: CRCValidationError)' in run.problem


def test_a_trace_needs_every_axis_topic():
    with pytest.raises(BagError) as err:
        build_trace(['/clock'], [[bytes(12)]], 0.001)
    assert str(err.value).startswith('no topic .../') and str(err.value).endswith(' in the bag')


def test_other_metadata_records_are_ignored(tmp_path):
    # A rosbag2 record without the serialized metadata, another record with text that is
    # no YAML: neither matters; the bag still lacks the axis topics.
    others = [('rosbag2', {}), ('other', {'serialized_metadata': '{'})]
    path = foreign_mcap(tmp_path / 'a.mcap', info=True, late_channel=False, others=others)
    with pytest.raises(BagError) as err:
        read_run(path)
    assert str(err.value) == 'no topic .../setpoint in the bag'


def test_run_length_checks_the_crc_of_what_it_reads(tmp_path):
    path = tmp_path / 'a.mcap'
    with open(path, 'wb') as f:   # no info record: run_length reads on into the chunk
        writer = StepWriter(f, '')
        writer.start('ros2', 'test')
        writer.register_channel('/clock', 'cdr', writer.register_schema('c', 'ros2msg', b''), {})
        writer.add_step(0, [bytes(12)])
        writer.flush()
        writer.finish()
    data = bytearray(path.read_bytes())
    chunk = next(pos for op, pos in record_offsets(data) if op == 0x06)
    end = chunk + 9 + int.from_bytes(data[chunk + 1:chunk + 9], 'little')
    data[end - 1] ^= 0x01   # the message's last byte: only the CRC tells
    path.write_bytes(bytes(data))
    with pytest.raises(BagError) as err:
        run_length(str(path))
    assert str(err.value) == f'{path}: unreadable (CRCValidationError)'


def test_a_message_of_other_joints_is_a_one_line_error(messages):
    _, msgs = messages
    row = list(msgs.step(0))
    store = get_typestore(Stores.ROS2_JAZZY)   # a setpoint naming a joint of its own
    types = store.types
    stamp = types['builtin_interfaces/msg/Time'](sec=0, nanosec=0)
    msg = types['sensor_msgs/msg/JointState'](
        header=types['std_msgs/msg/Header'](stamp=stamp, frame_id=''),
        name=['a'], position=np.zeros(1), velocity=np.zeros(1), effort=np.zeros(1))
    row[1] = bytes(store.serialize_cdr(msg, 'sensor_msgs/msg/JointState'))
    with pytest.raises(BagError) as err:
        build_trace([t.name for t in bag_topics('/x_axis')], [row], 0.001)
    assert str(err.value) == ".../setpoint: unexpected names ['a'] (expected ['command'])"


def test_a_bag_closed_before_its_last_step_says_where_it_stopped(tmp_path, messages):
    start(tmp_path / 'bag', messages, 57).close()
    run = read_run(str(tmp_path))
    assert run.problem == ('recording ended early: stopped after step 56; '
                           'recovered steps 0..56 of 0..200 (sim time 0.056 s of 0.2 s)')


def test_bad_writer_arguments_are_one_line_errors(tmp_path, messages):
    _, msgs = messages
    topics = bag_topics('/x_axis')
    with pytest.raises(ValueError) as err:
        BagWriter(str(tmp_path / 'a'), topics, msgs.dt_ns, 10, compression='bz2')
    assert str(err.value) == "compression 'bz2': expected one of none, lz4, zstd"
    with pytest.raises(ValueError) as err:
        BagWriter(str(tmp_path / 'a'), topics, msgs.dt_ns, 10, chunk_steps=0)
    assert str(err.value) == f'chunk_steps 0: must be 1..{MAX_CHUNK_STEPS}'
    BagWriter(str(tmp_path / 'b'), topics, msgs.dt_ns, 10, chunk_steps=MAX_CHUNK_STEPS).close()
    with pytest.raises(BagExists) as err:
        BagWriter(str(tmp_path / 'b'), topics, msgs.dt_ns, 10)
    assert str(err.value) == f'{tmp_path / "b"}: already exists'


def test_a_failed_write_closes_the_bag_as_writing_failed(tmp_path, messages):
    trace, _ = messages
    bag = TraceBag(str(tmp_path / 'bag'), trace.dt, len(trace) - 1)
    bag.add(trace)
    with pytest.raises(ValueError) as err:
        bag.add(trace)   # the same steps again
    assert str(err.value) == f'step 0 written after step {len(trace) - 1}'
    assert 'recording ended early: writing failed' in read_run(str(tmp_path)).problem
