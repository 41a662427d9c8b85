# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The nodes are separate OS processes talking over DDS: check the ROS graph."""

import contextlib
import os
import signal
import subprocess
import sys
import time

import rclpy
from rclpy.node import Node

from axis_drive_ros import runner
from axis_drive_ros.model.machine import Machine

NS = '/x_axis'
EXPECTED = {
    # topic: (publishers, subscribers among the axis nodes)
    f'{NS}/setpoint': ({'controller'}, {'drive'}),
    f'{NS}/velocity': ({'drive'}, {'controller', 'load'}),
    f'{NS}/reaction_torque': ({'load'}, {'controller', 'drive'}),
    f'{NS}/demand': ({'controller'}, set()),
    f'{NS}/load/torques': ({'load'}, set()),
}


def graph(node):
    names = {n for n, ns in node.get_node_names_and_namespaces() if ns == NS}
    topics = {}
    for topic in EXPECTED:
        pubs = {i.node_name for i in node.get_publishers_info_by_topic(topic)
                if i.node_namespace == NS}
        subs = {i.node_name for i in node.get_subscriptions_info_by_topic(topic)
                if i.node_namespace == NS}
        topics[topic] = (pubs, subs)
    return names, topics


def test_three_node_processes_with_the_expected_publishers_and_subscribers(tmp_path):
    params = runner.write_params(Machine.default(), str(tmp_path / 'params.yaml'))
    procs = [subprocess.Popen([sys.executable, '-m', f'axis_drive_ros.nodes.{name}',
                               *runner.ros_args(params, NS)], start_new_session=True)
             for name in ('controller', 'drive', 'load')]
    try:
        rclpy.init()
        node = Node('graph_probe')
        deadline = time.monotonic() + 30
        seen = None
        while time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.2)
            seen = graph(node)
            if {'controller', 'drive', 'load'} <= seen[0] and seen[1] == EXPECTED:
                break
        assert {'controller', 'drive', 'load'} <= seen[0]
        assert seen[1] == EXPECTED
        assert len({p.pid for p in procs}) == 3 and all(p.poll() is None for p in procs)
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
        for p in procs:
            p.send_signal(signal.SIGINT)
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def thread_policies(pid: int) -> set[int]:
    policies = set()
    for tid in os.listdir(f'/proc/{pid}/task'):
        with contextlib.suppress(OSError):
            policies.add(os.sched_getscheduler(int(tid)))
    return policies


def batch_parent():
    os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))


def test_node_processes_run_under_the_configured_scheduling_policy(tmp_path):
    # batch_scheduling (default true) puts every thread of a node, DDS threads included,
    # under SCHED_BATCH; false sets the default policy, even when the parent's was batch
    # (all three start under SCHED_BATCH here).
    params = runner.write_params(Machine.default(), str(tmp_path / 'params.yaml'))
    settings = {'controller': ('true', os.SCHED_BATCH), 'drive': ('false', os.SCHED_OTHER),
                'load': (None, os.SCHED_BATCH)}
    procs = {}
    for name, (value, _) in settings.items():
        extra = ['-p', f'run.batch_scheduling:={value}'] if value else []
        procs[name] = subprocess.Popen([sys.executable, '-m', f'axis_drive_ros.nodes.{name}',
                                        *runner.ros_args(params, NS), *extra],
                                       start_new_session=True, preexec_fn=batch_parent)
    try:
        deadline = time.monotonic() + 30
        seen = {}
        while time.monotonic() < deadline:
            # the hosts wait for a clock that never comes: they stay at step 0
            seen = {name: thread_policies(p.pid) for name, p in procs.items()}
            if all(s == {settings[n][1]} and len(os.listdir(f'/proc/{procs[n].pid}/task')) > 4
                   for n, s in seen.items()):
                break
            time.sleep(0.2)
        assert seen == {name: {policy} for name, (_, policy) in settings.items()}
    finally:
        for p in procs.values():
            p.send_signal(signal.SIGINT)
        for p in procs.values():
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
