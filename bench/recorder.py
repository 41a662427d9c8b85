# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Recorder throughput against a bare mcap writer, and its margin over a 1 kHz run.

Everything is measured in this one run, on the same serialized messages: the default
machine's pure run for ``--duration`` simulated seconds (6 messages per 1 ms step), as the
nodes publish them.

- bare mcap writer: ``mcap.writer.Writer.add_message`` of every payload, nothing else
  (same chunking and compression), the reference;
- BagWriter: the recorder's writer (canonical CDR, chunk flushes, metadata), whose
  StepWriter (bag/steps.py) writes the same bytes as mcap's Writer a step at a time;
- Recorder callbacks: the recorder node's raw-subscription callback fed directly (stamp
  from the CDR, step inbox, BagWriter, ``lockstep/done`` published per step);
- Recorder via DDS: a publisher node sends the same bytes, each step once the recorder
  has reported the step 8 before done (the clock's rule), both on one executor: the
  transport, the take and the dispatch included.

A 1 kHz run at real time asks for 6000 messages/s; the margin is how many times faster
the recorder goes.  The recorder is never the bottleneck if that margin exceeds the
steps/s the lockstep modes reach (bench/lockstep.py) over 1000.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time


def payloads(duration: float):
    from axis_drive_ros.bag.messages import TraceMessages
    from axis_drive_ros.model.machine import Machine
    from axis_drive_ros.model.scheduler import simulate
    machine = Machine.default().with_overrides([f'run.duration={duration}'])
    messages = TraceMessages(simulate(machine))
    return machine, [messages.step(k) for k in range(messages.steps)]


def bare_writer(steps, path) -> float:
    from mcap.writer import CompressionType, Writer

    from axis_drive_ros.bag.definitions import bag_topics, message_definition
    start = time.perf_counter()
    with open(path, 'wb') as f:
        w = Writer(f, chunk_size=8 * 2 ** 20, compression=CompressionType.ZSTD)
        w.start('ros2', 'bench')
        schemas = {t: w.register_schema(t, 'ros2msg', message_definition(t).encode())
                   for t in {s.type for s in bag_topics('/x_axis')}}
        channels = [w.register_channel(s.name, 'cdr', schemas[s.type], s.channel_metadata())
                    for s in bag_topics('/x_axis')]
        for k, step in enumerate(steps):
            for c, data in zip(channels, step):
                w.add_message(c, log_time=k * 1_000_000, data=data, publish_time=k * 1_000_000)
            if (k + 1) % 200 == 0:
                w.flush()
        w.finish()
    return time.perf_counter() - start


def bag_writer(steps, path) -> float:
    from axis_drive_ros.bag.definitions import bag_topics
    from axis_drive_ros.bag.writer import BagWriter
    start = time.perf_counter()
    writer = BagWriter(path, bag_topics('/x_axis'), 1_000_000, len(steps) - 1)
    for k, step in enumerate(steps):
        writer.write_step(k, step)
    writer.close()
    return time.perf_counter() - start


def recorder_node(machine, path):
    from rclpy.parameter import Parameter

    from axis_drive_ros.nodes.recorder import Recorder
    return Recorder(namespace='/x_axis', parameter_overrides=[
        Parameter('output', value=path), Parameter('run.duration', value=machine.run.duration)])


def recorder_callbacks(machine, steps, path) -> float:
    node = recorder_node(machine, path)
    start = time.perf_counter()
    for step in steps:
        for i, data in enumerate(step):
            node.on_message(i, data)
    elapsed = time.perf_counter() - start
    assert node.finished.done()
    node.destroy_node()
    return elapsed


def recorder_dds(machine, steps, path) -> float:
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Header

    from axis_drive_ros.interface.topics import DONE_TOPIC
    from axis_drive_ros.nodes.declarations import RECORDER_LAG
    from axis_drive_ros.nodes.lockstep import CLOCK_QOS, LOCKSTEP_QOS
    node = recorder_node(machine, path)
    feeder = Node('feeder', namespace='/x_axis')
    pubs = [feeder.create_publisher(Clock if s.type.endswith('Clock') else JointState, s.name,
                                    CLOCK_QOS if s.name == '/clock' else LOCKSTEP_QOS)
            for s in node.specs]
    state = {'sent': -1}

    def send_up_to(k):
        while state['sent'] < min(k, len(steps) - 1):
            state['sent'] += 1
            for pub, data in zip(pubs, steps[state['sent']]):
                pub.publish(data)

    def on_done(msg: Header):
        if msg.frame_id == 'recorder':
            done = (msg.stamp.sec * 10 ** 9 + msg.stamp.nanosec) // 1_000_000
            send_up_to(done + RECORDER_LAG + 1)

    feeder.create_subscription(Header, DONE_TOPIC, on_done, LOCKSTEP_QOS)
    executor = EventsExecutor()
    executor.add_node(node)
    executor.add_node(feeder)
    while not all(p.get_subscription_count() for p in pubs):
        executor.spin_once(timeout_sec=0.05)
    start = time.perf_counter()
    send_up_to(RECORDER_LAG)
    while not node.finished.done():
        executor.spin_once(timeout_sec=0.5)
    elapsed = time.perf_counter() - start
    for n in (node, feeder):
        executor.remove_node(n)
        n.destroy_node()
    return elapsed


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=5.0)
    parser.add_argument('--repeat', type=int, default=3, help='best of N (default 3)')
    args = parser.parse_args()
    os.environ.setdefault('ROS_DOMAIN_ID', '43')
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    from axis_drive_ros.nodes.lockstep import ros_session

    machine, steps = payloads(args.duration)
    n = sum(len(s) for s in steps)
    size = sum(len(d) for s in steps for d in s)
    rate_1khz = len(steps[0]) * 1000
    print(f'{len(steps)} steps, {n} messages, {size / 1e6:.2f} MB serialized '
          f'({size / len(steps):.0f} B/step); a 1 kHz run needs {rate_1khz} msg/s, '
          f'{size / len(steps) * 1000 / 1e6:.2f} MB/s')
    results = {}
    with ros_session(['--ros-args'], signal_handlers=False):
        for _ in range(args.repeat):   # interleaved, so a busy moment hits every variant
            with tempfile.TemporaryDirectory() as d:
                for name, t in (
                        ('bare mcap writer', bare_writer(steps, os.path.join(d, 'bare.mcap'))),
                        ('BagWriter', bag_writer(steps, os.path.join(d, 'writer'))),
                        ('Recorder callbacks',
                         recorder_callbacks(machine, steps, os.path.join(d, 'cb'))),
                        ('Recorder via DDS', recorder_dds(machine, steps, os.path.join(d, 'dds')))):
                    results[name] = min(t, results.get(name, t))
    floor = results['bare mcap writer']
    for name, t in results.items():
        print(f'  {name:<20} {n / t:9.0f} msg/s {size / t / 1e6:7.2f} MB/s  '
              f'{t / floor:5.2f}x the bare writer  margin {n / t / rate_1khz:6.1f}x over 1 kHz')


if __name__ == '__main__':
    main()
