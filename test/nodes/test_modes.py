# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""ROS modes against the pure scheduler: same bits, whatever the message arrival order."""

import os

import pytest

from axis_drive_ros import runner
from axis_drive_ros.model.machine import Machine
from axis_drive_ros.model.scheduler import simulate
from axis_drive_ros.nodes.lockstep import ros_session


@pytest.mark.parametrize('window', [1, 3, 8])
def test_delayed_and_reordered_deliveries_give_the_same_bits(tmp_path, window,
                                                             assert_bit_identical,
                                                             faulty_nodes):
    machine = Machine.default().with_overrides(['run.duration=0.15',
                                                f'run.lockstep_window={window}'])
    pure = simulate(machine)
    extra = {'drive': {'inject_max_delay': 0.003}, 'load': {'inject_max_delay': 0.002}}
    trace = runner.run_processes(machine, str(tmp_path), extra_params=extra)
    assert_bit_identical(pure, trace)


def test_stalled_node_is_named_and_nothing_is_left_running(tmp_path, faulty_nodes):
    machine = Machine.default().with_overrides(['run.duration=0.2'])
    extra = {'load': {'inject_stall_at_step': 50},
             'lockstep_clock': {'participant_timeout': 1.0}}
    with pytest.raises(runner.RunFailed, match=r"participant 'load' did not complete step 50"):
        runner.run_processes(machine, str(tmp_path), extra_params=extra)
    # The isolated_dds fixture then checks that no process of this domain is left.


@pytest.mark.parametrize('window', [2, 8])
def test_no_host_passes_the_start_barrier_while_an_observer_is_missing(tmp_path, window):
    from rclpy.experimental import EventsExecutor

    from axis_drive_ros.nodes.host import ModuleHost
    from axis_drive_ros.nodes.lockstep_clock import LockstepClock
    machine = Machine.default().with_overrides([f'run.lockstep_window={window}'])
    params = runner.write_params(machine, str(tmp_path / 'params.yaml'),
                                 {'lockstep_clock': {'startup_timeout': 1.0}})
    with ros_session(runner.ros_args(params, '/barrier'), signal_handlers=False):
        hosts = [ModuleHost(m) for m in ('controller', 'drive', 'load')]
        clock = LockstepClock()   # waits for the recorder, which never comes
        executor = EventsExecutor()
        for node in hosts + [clock]:
            executor.add_node(node)
        executor.spin_until_future_complete(clock.finished, timeout_sec=10.0)
        assert clock.finished.done() and not clock.finished.result()
        assert "'recorder' did not start" in clock.error
        # Each has its step-0 inputs, yet waits; the load has made its update of step 0
        # alone, for its outputs of step 0's motion (load/torques stamped 0).
        assert [h.k for h in hosts] == [0, 0, 1]
        assert all(len(h.lockstep.inbox.get(0, {})) == len(h.lockstep.input_topics)
                   for h in hosts[:2])
        load = hosts[2].lockstep
        assert load.inbox.get(1, {}).keys() <= {'velocity'} and 0 not in load.inbox
        for node in hosts + [clock]:
            executor.remove_node(node)
            node.destroy_node()


def test_hosts_give_up_naming_what_they_wait_for_when_the_clock_is_gone(tmp_path):
    from rclpy.experimental import EventsExecutor

    from axis_drive_ros.nodes.host import ModuleHost
    from axis_drive_ros.nodes.lockstep_clock import LockstepClock
    hosts_ = ('controller', 'drive', 'load')
    params = runner.write_params(
        Machine.default(), str(tmp_path / 'params.yaml'),
        {'lockstep_clock': {'observers': ['']}, **{h: {'peer_timeout': 0.5} for h in hosts_}})
    with ros_session(runner.ros_args(params, '/orphans'), signal_handlers=False):
        hosts = [ModuleHost(m) for m in hosts_]
        clock = LockstepClock()
        executor = EventsExecutor()
        for node in hosts + [clock]:
            executor.add_node(node)
        while clock.k < 20:
            executor.spin_once(timeout_sec=1.0)
        executor.remove_node(clock)   # the clock goes silent mid-run
        for host in hosts:
            executor.spin_until_future_complete(host.finished, timeout_sec=10.0)
        assert all(h.finished.done() and not h.finished.result() for h in hosts)
        assert all(20 <= h.k < 30 for h in hosts)
        for host in hosts:
            assert (f'waiting for lockstep_clock (the grant of step {host.k + 1}): stopped '
                    'answering') in host.error, host.error
        for node in hosts + [clock]:
            node.destroy_node()


@pytest.mark.wall_clock   # waits within 0.4-1.5 s
@pytest.mark.parametrize('late_readers, waits', [(2, True), (0, False)])
def test_a_finished_host_waits_for_its_readers_to_be_matched(tmp_path, monkeypatch,
                                                             late_readers, waits):
    # In a run of a few steps a host can finish before a peer has matched its topics; it
    # must not leave before every host that reads them is matched (the drive's velocity:
    # controller and load), and it gives up after READERS_TIMEOUT.
    import threading
    import time

    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    from axis_drive_ros.nodes import lockstep as lockstep_module
    from axis_drive_ros.nodes.host import ModuleHost
    from axis_drive_ros.nodes.lockstep import LOCKSTEP_QOS, spin_until_finished
    monkeypatch.setattr(lockstep_module, 'READERS_TIMEOUT', 1.5)
    params = runner.write_params(Machine.default(), str(tmp_path / 'params.yaml'))
    with ros_session(runner.ros_args(params, '/late'), signal_handlers=False):
        drive = ModuleHost('drive')
        readers = Node('late_readers', namespace='/late')
        assert drive.awaited_readers() == {}   # not finished yet
        drive.lockstep.finish(True)   # as if its last step were done
        velocity = next(p for p in drive.publishers if p.topic_name == '/late/velocity')
        assert drive.awaited_readers()[velocity] == 2

        def subscribe():
            for _ in range(late_readers):
                readers.create_subscription(JointState, 'velocity', lambda m: None,
                                            LOCKSTEP_QOS)
        threading.Timer(0.5, subscribe).start()
        start = time.monotonic()
        spin_until_finished([drive], [drive.finished])
        waited = time.monotonic() - start
        if waits:
            assert 0.4 < waited < 1.5 and velocity.get_subscription_count() == 2
        else:
            assert waited >= 1.5 and velocity.get_subscription_count() == 0
        readers.destroy_node()
        drive.destroy_node()


CUTS = {'step': ['cutting_force.cutting.profile=step', 'cutting_force.cutting.force=300.0',
                 'cutting_force.cutting.start_time=0.05'],
        'pulses': ['cutting_force.cutting.profile=pulses', 'cutting_force.cutting.force=400.0',
                   'cutting_force.cutting.start_time=0.02',
                   'cutting_force.cutting.tooth_frequency=90.0',
                   'cutting_force.cutting.engagement=0.3']}


@pytest.mark.parametrize('cut', CUTS)
def test_a_cut_played_by_its_node_gives_the_pure_bag_in_every_mode(tmp_path, cut,
                                                                   assert_bit_identical):
    # The cutting_force node is a lockstep participant: the load applies its force of
    # step k in the update of step k, as the pure scheduler does.  The bag (the node's
    # WrenchStamped recorded beside the rest) is the same file; rosbags reads the force.
    import numpy as np
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    from axis_drive_ros.bag.messages import write_trace
    machine = Machine.default().with_overrides(['run.duration=0.25', *CUTS[cut]])
    pure = simulate(machine)
    assert np.count_nonzero(pure['load.force_cutting']) > 50   # a cut, not a zero
    assert np.array_equal(pure['load.force_cutting'], pure['cutting_force.cutting_force'])
    bags = {'pure': write_trace(pure, str(tmp_path / 'pure'))}
    for mode, run in (('processes', runner.run_processes), ('in-process', runner.run_in_process)):
        (tmp_path / mode).mkdir()
        assert_bit_identical(pure, run(machine, str(tmp_path / mode)))
        bags[mode] = str(tmp_path / mode / runner.BAG)
    files = {mode: open(os.path.join(bag, 'bag_0.mcap'), 'rb').read()
             for mode, bag in bags.items()}
    assert files['processes'] == files['pure'] == files['in-process']
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bags['processes']) as reader:
        wrenches = [store.deserialize_cdr(raw, c.msgtype) for c, _, raw in reader.messages()
                    if c.topic == '/x_axis/cutting_force']
    assert [w.header.frame_id for w in wrenches] == ['slide'] * len(pure)
    assert [w.header.stamp.sec * 10 ** 9 + w.header.stamp.nanosec for w in wrenches] == [
        k * 1_000_000 for k in range(len(pure))]
    np.testing.assert_array_equal([w.wrench.force.x for w in wrenches],
                                  pure['cutting_force.cutting_force'])
