# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""In-process mode hands the lockstep's messages from node to node (nodes/intra_process.py).

The delivery's rules against stand-ins (what DDS with the lockstep QoS does: reliable, in
publishing order, transient local with a kept-last history), then a run seen from another
DDS participant: the messages go out on DDS once a reader is matched there, while the
run's own readers of its topics are not DDS readers.
"""

import threading
import time

import pytest
from conftest import join_start_barrier, waiting_for_side_node
from mcap.reader import make_reader
from rclpy.qos import HistoryPolicy
from sensor_msgs.msg import JointState

from axis_drive_ros import runner
from axis_drive_ros.interface import qos as plain_qos
from axis_drive_ros.interface.cdr import stamp_nanoseconds
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.nodes.intra_process import Delivery, delivery
from axis_drive_ros.nodes.lockstep import qos_profile


class Publisher:
    def __init__(self, name, readers=1):
        self.topic_name, self.wire, self.readers = name, [], readers   # readers on DDS
        self.handle = self

    def publish_raw(self, data):
        self.wire.append(data)

    def get_subscription_count(self):
        return self.readers


class Node:
    def __init__(self, namespace):
        self.namespace = namespace

    def resolve_topic_name(self, topic):
        return topic if topic.startswith('/') else f'{self.namespace}/{topic}'


class DdsSubscription:
    def __init__(self, count=3):
        self.count = count

    def get_publisher_count(self):
        return self.count


def test_a_subscription_made_before_its_sender_gets_the_kept_history_in_order():
    d = Delivery()
    got = []
    made = []
    sub = d.subscribe(Node('/x'), 'velocity', got.append, lambda: made.append(1))
    pub = Publisher('/x/velocity')
    send = d.sender(pub, depth=3)
    for i in range(5):
        send(bytes([i]))
    assert got == [] and not d.deliver(100)   # nothing settled yet, nothing pending
    d.start()
    assert d.deliver(100) is False
    assert got == [b'\x02', b'\x03', b'\x04']   # the last 3: keep last, depth 3
    assert pub.wire == [bytes([i]) for i in range(5)]   # every message on DDS too
    assert made == [] and sub.get_publisher_count() == 1
    send(b'\x05')
    d.deliver(100)
    assert got[-1] == b'\x05' and len(got) == 4


def test_a_message_goes_out_on_dds_while_a_reader_is_matched_there():
    d = Delivery()
    pub = Publisher('/x/velocity', readers=0)
    send = d.sender(pub, depth=20)
    got = []
    d.subscribe(Node('/x'), 'velocity', got.append, None)
    d.start()
    send(b'a')
    d.deliver(10)
    pub.readers = 1   # ros2 topic echo matched: at the next turn it gets what is kept
    send(b'b')
    assert pub.wire == []
    d.deliver(10)
    assert pub.wire == [b'a', b'b']   # as a transient-local writer's history
    send(b'c')
    pub.readers = 0
    d.deliver(10)
    send(b'd')
    assert pub.wire == [b'a', b'b', b'c'] and got == [b'a', b'b', b'c']


def test_a_topic_no_sender_publishes_is_subscribed_on_dds_at_start():
    d = Delivery()
    d.sender(Publisher('/x/velocity'), depth=20)
    dds = DdsSubscription()
    sub = d.subscribe(Node('/x'), '/y/velocity', lambda data: None, lambda: dds)
    assert sub.dds is None
    d.start()
    assert sub.dds is dds and sub.get_publisher_count() == 3
    late = d.subscribe(Node('/y'), 'velocity', lambda data: None, lambda: DdsSubscription(7))
    assert late.get_publisher_count() == 7   # settled at once after the start


def test_a_shared_topic_is_heard_from_this_process_and_on_dds():
    d = Delivery()
    pub = Publisher('/lockstep/done', readers=1)   # its one DDS reader: the shared one
    send = d.sender(pub, depth=20)
    got, dds = [], DdsSubscription(2)
    sub = d.subscribe(Node(''), '/lockstep/done', got.append, lambda: dds, shared=True)
    d.start()
    send(b'r')
    d.deliver(10)
    send(b's')
    assert got == [b'r'] and sub.dds is dds
    assert pub.wire == [b'r']   # written before the shared reader was made, not after
    pub.readers = 2   # an observer of another process
    d.deliver(10)
    assert pub.wire == [b'r', b'r', b's']


def test_a_delivery_serves_the_nodes_of_its_context_only():
    from axis_drive_ros.nodes import intra_process
    ours, theirs = Node(''), Node('')
    ours.context, theirs.context = object(), object()
    with delivery(ours.context) as d:
        assert intra_process.active(ours) is d and intra_process.active(theirs) is None


def test_deliveries_keep_publishing_order_across_topics_and_stop_at_the_bound():
    d = Delivery()
    a, b = d.sender(Publisher('/a'), 20), d.sender(Publisher('/b'), 20)
    got = []

    def reader(name):
        def on(data):
            got.append((name, data))
            if name == 'a' and data < b'\x03':   # a reader that publishes in its callback
                b(data)
                a(bytes([data[0] + 1]))
        return on
    d.subscribe(Node(''), '/a', reader('a'), None)
    d.subscribe(Node(''), '/b', reader('b'), None)
    d.start()
    a(b'\x00')
    assert d.deliver(3) is True and len(got) == 3
    while d.deliver(1):
        pass
    assert got == [('a', b'\x00'), ('b', b'\x00'), ('a', b'\x01'), ('b', b'\x01'),
                   ('a', b'\x02'), ('b', b'\x02'), ('a', b'\x03')]


def test_one_delivery_at_a_time_and_none_after_it():
    from axis_drive_ros.nodes import intra_process
    with delivery() as d:
        assert intra_process.active(Node('')) is d
        with pytest.raises(RuntimeError, match='already active'):
            with delivery():
                pass
    assert intra_process.active(Node('')) is None


def test_an_in_process_run_is_on_dds_for_ros_tools_its_readers_are_not(tmp_path, side_node):
    """A reader of another participant, made once the run's nodes wait at the start barrier,
    gets every step of /x_axis/velocity, the first from what its writer kept (as a
    transient-local writer's history), each the bag's bytes; its report lets the run start.
    The graph shows no reader of the topic but that one (before, each of its 4 readers in
    the run's process was a DDS reader), while lockstep/stop, still on DDS, shows them."""
    machine = Machine.default().with_overrides(['run.duration=0.5'])
    steps = machine.run.steps
    heard, counts, stop = [], {}, threading.Event()

    def listen():
        with side_node('listener', clock=False) as (node, executor, _):
            # Late: once the run's hosts and recorder read /x_axis/lockstep/stop.
            while node.count_subscribers('/x_axis/lockstep/stop') < 4 and not stop.is_set():
                executor.spin_once(timeout_sec=0.05)
            qos = qos_profile(plain_qos.LOCKSTEP)
            qos.history, qos.depth = HistoryPolicy.KEEP_LAST, steps + 1
            node.create_subscription(JointState, '/x_axis/velocity', heard.append, qos,
                                     raw=True)
            join_start_barrier(node, executor, lambda: heard, machine, stop)
            counts['velocity'] = node.count_subscribers('/x_axis/velocity')
            counts['publishers'] = node.count_publishers('/x_axis/velocity')
            deadline = time.monotonic() + 20
            while len(heard) < steps + 1 and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.05)

    thread = threading.Thread(target=listen)
    thread.start()
    try:
        runner.run_in_process(machine, str(tmp_path), extra_params=waiting_for_side_node())
    finally:
        stop.set()
        thread.join(timeout=30)
    assert counts == {'velocity': 1, 'publishers': 1}
    with open(tmp_path / runner.BAG / 'bag_0.mcap', 'rb') as f:
        recorded = [bytes(m.data) for _, c, m in make_reader(f).iter_messages()
                    if c.topic == '/x_axis/velocity']
    assert len(recorded) == steps + 1
    assert [stamp_nanoseconds(h) // 1_000_000 for h in heard] == list(range(steps + 1))
    assert [h[:len(r)] for h, r in zip(heard, recorded)] == recorded


def test_another_runs_grant_stops_an_in_process_run(tmp_path, side_node, isolated_dds):
    """Its grants are not heard by the hosts in-process: the clock hears them on DDS and
    gives up, naming the clash, while the start barrier waits (the side node never
    reports)."""
    from rosgraph_msgs.msg import Clock

    from axis_drive_ros.nodes.lockstep import CLOCK_QOS
    machine = Machine.default().with_overrides(['run.duration=0.3'])
    with side_node('rival', clock=False) as (node, executor, _):
        grant = Clock()
        grant.clock.sec = 5   # step 5000
        node.create_publisher(Clock, '/x_axis/lockstep/clock', CLOCK_QOS).publish(grant)
        executor.spin_once(timeout_sec=0.05)
        with pytest.raises(runner.RunFailed) as err:
            runner.run_in_process(machine, str(tmp_path), extra_params=waiting_for_side_node())
    assert str(err.value) == (
        "node 'lockstep_clock' failed: lockstep/clock: grant of step 5000 while at step 0: "
        f'another run is publishing on /x_axis in ROS domain {isolated_dds}; give it another '
        '--namespace or ROS_DOMAIN_ID')
