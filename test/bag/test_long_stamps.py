# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Stamps and step numbers of runs longer than a second, against literal values.

The other bag tests run 0.2 s, where every stamp has ``sec = 0``, and derive the stamps
they expect with the function under test, so seconds that never carry would pass them.
Here the expected ``(sec, nanosec)`` and log times are written out, and a 3 s pure run's
bag is read back by rosbags and by the mcap library.
"""

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from axis_drive_ros import cli
from axis_drive_ros.bag.definitions import bag_topics
from axis_drive_ros.bag.messages import write_trace
from axis_drive_ros.bag.reader import read_run
from axis_drive_ros.bag.writer import bag_metadata
from axis_drive_ros.interface.stamps import stamp_of, step_of
from axis_drive_ros.model.scheduler import Trace

MS = 1_000_000
# (step, dt_ns, (sec, nanosec)), worked out by hand.
STAMPS = [
    (0, MS, (0, 0)),
    (1, MS, (0, 1_000_000)),
    (999, MS, (0, 999_000_000)),
    (1000, MS, (1, 0)),
    (1001, MS, (1, 1_000_000)),
    (2500, MS, (2, 500_000_000)),
    (3000, MS, (3, 0)),
    (3_600_000, MS, (3600, 0)),
    (3_600_001, MS, (3600, 1_000_000)),
    (4001, 250_000, (1, 250_000)),
    (334, 3_000_000, (1, 2_000_000)),
    (1500, 2_000_000, (3, 0)),
    (25, 100_000_000, (2, 500_000_000)),
    (7, 1_000_000_000, (7, 0)),
    (3, 1_500_000_000, (4, 500_000_000)),
]


@pytest.mark.parametrize('k, dt_ns, stamp', STAMPS)
def test_stamp_of_literal(k, dt_ns, stamp):
    assert stamp_of(k, dt_ns) == stamp


@pytest.mark.parametrize('k, dt_ns, stamp', STAMPS)
def test_step_of_literal(k, dt_ns, stamp):
    assert step_of(*stamp, dt_ns) == k


@pytest.mark.parametrize('sec, nanosec, dt_ns, message', [
    (2, 500_000_001, MS, 'stamp 2500000001 ns is not a whole step of 1000000 ns'),
    (0, 1, MS, 'stamp 1 ns is not a whole step of 1000000 ns'),
    (1, 999_999_999, MS, 'stamp 1999999999 ns is not a whole step of 1000000 ns'),
    # 1.001 s is not a whole number of 3 ms steps
    (1, 1_000_000, 3_000_000, 'stamp 1001000000 ns is not a whole step of 3000000 ns'),
    (3, 250_000_000, 10**9, 'stamp 3250000000 ns is not a whole step of 1000000000 ns'),
])
def test_step_of_refuses_a_stamp_off_the_grid(sec, nanosec, dt_ns, message):
    with pytest.raises(ValueError) as refused:
        step_of(sec, nanosec, dt_ns)
    assert str(refused.value) == message


def literal_stamp(k):
    """(sec, nanosec) of step ``k`` at 1 ms, by hand: 1000 steps a second."""
    return k // 1000, (k % 1000) * 1_000_000


@pytest.fixture(scope='module')
def long_run(tmp_path_factory):
    out = tmp_path_factory.mktemp('long') / 'run'
    assert cli.main(['run', '--mode', 'pure', '--duration', '3', '--out', str(out),
                     '--quiet', '--no-plots']) == 0
    return out


def test_rosbags_reads_the_stamps_of_a_3_s_run(long_run):
    store = get_typestore(Stores.ROS2_JAZZY)
    seen = {}
    with Reader(long_run / 'bag') as reader:
        for conn, log_time, raw in reader.messages():
            msg = store.deserialize_cdr(raw, conn.msgtype)
            if conn.topic == '/robot_description':   # once, at step 0, no stamp
                assert log_time == 0 and 'robot_description' not in seen
                seen['robot_description'] = True
                continue
            stamp = msg.clock if conn.topic == '/clock' else msg.transforms[0].header.stamp \
                if conn.topic == '/tf' else msg.header.stamp
            seen.setdefault(conn.topic, []).append((log_time, (stamp.sec, stamp.nanosec)))
    assert seen.pop('robot_description') and len(seen) == 8
    for topic, messages in seen.items():
        assert len(messages) == 3001, topic
        assert [t for t, _ in messages] == [k * 1_000_000 for k in range(3001)], topic
        assert [s for _, s in messages] == [literal_stamp(k) for k in range(3001)], topic
        assert messages[2500] == (2_500_000_000, (2, 500_000_000))
        assert messages[3000] == (3_000_000_000, (3, 0))
        assert messages[999][1] == (0, 999_000_000) and messages[1000][1] == (1, 0)


def test_metadata_of_a_3_s_run(long_run):
    with open(long_run / 'bag' / 'metadata.yaml', encoding='utf-8') as f:
        meta = yaml.safe_load(f)['rosbag2_bagfile_information']
    assert meta['duration'] == {'nanoseconds': 3_000_000_000}
    assert meta['message_count'] == 8 * 3001 + 1
    assert meta['custom_data']['axis_drive_ros.final_step'] == '3000'
    assert meta['custom_data']['axis_drive_ros.steps_recorded'] == '3001'
    assert meta['files'] == [{'path': 'bag_0.mcap',
                              'starting_time': {'nanoseconds_since_epoch': 0},
                              'duration': {'nanoseconds': 3_000_000_000},
                              'message_count': 8 * 3001 + 1}]
    with open(long_run / 'bag' / 'bag_0.mcap', 'rb') as f:
        records = {m.name: dict(m.metadata) for m in make_reader(f).iter_metadata()}
    assert records['axis_drive_ros'] == {'format': '1', 'exchange_period_ns': '1000000',
                                         'final_step': '3000', 'chunk_steps': '200'}


def test_read_run_of_a_3_s_run(long_run):
    run = read_run(str(long_run))
    assert run.complete and run.steps == run.final_step == 3000
    assert run.trace.time[2500] == 2.5 and run.trace.time[-1] == 3.0


def test_writer_log_times_past_one_second(long_run, tmp_path):
    # The same values re-timed at 2.5 ms a step: step 1000 is at 2.5 s, step 3000 at 7.5 s.
    trace = read_run(str(long_run)).trace
    bag = write_trace(Trace(0.0025, trace.outputs), str(tmp_path / 'bag'))
    with open(f'{bag}/bag_0.mcap', 'rb') as f:
        times = {}
        for _, channel, message in make_reader(f).iter_messages(log_time_order=False):
            assert message.log_time == message.publish_time
            times.setdefault(channel.topic, []).append(message.log_time)
    assert times.pop('/robot_description') == [0]
    for topic, log_times in times.items():
        assert log_times[1000] == 2_500_000_000 and log_times[3000] == 7_500_000_000, topic
        assert log_times == list(range(0, 7_500_000_001, 2_500_000)), topic
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bag) as reader:
        conn = next(c for c in reader.connections if c.topic == '/x_axis/velocity')
        stamps = [store.deserialize_cdr(raw, conn.msgtype).header.stamp
                  for _, _, raw in reader.messages(connections=[conn])]
    assert (stamps[1000].sec, stamps[1000].nanosec) == (2, 500_000_000)
    assert (stamps[1001].sec, stamps[1001].nanosec) == (2, 502_500_000)
    assert (stamps[3000].sec, stamps[3000].nanosec) == (7, 500_000_000)
    assert np.diff([s.sec * 10**9 + s.nanosec for s in stamps]).tolist() == [2_500_000] * 3000


def test_metadata_of_a_bag_with_no_step():
    topics = bag_topics('/x_axis')
    meta = bag_metadata(topics, [0] * len(topics), MS, 0, 3000, 'stopped after step -1')
    assert meta['duration'] == {'nanoseconds': 0} and meta['message_count'] == 0
    assert meta['files'][0]['duration'] == {'nanoseconds': 0}
