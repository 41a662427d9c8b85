# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Lockstep throughput: processes / in-process / pure modes against a bare rclpy floor.

Everything is measured in this one run, on the default machine, for ``--duration``
simulated seconds at the 1 ms exchange period.  Steps/s count the stepping phase only
(after the start barrier).  The floor is a bare rclpy ping-pong among the same number
of processes (clock, controller, drive, load, recorder) sending the same message types
and sizes in the same dependency pattern, with no physics and no bookkeeping.

Targets (issue 3): processes >= 1x real time (1000 steps/s) and within 1.25x of the
floor; in-process >= 3x real time.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

ROLES = {
    # role: (topics published in order (last = step done), topics it waits for)
    'controller': (('demand', 'setpoint'), ('velocity', 'reaction_torque')),
    'drive': (('velocity',), ('setpoint', 'reaction_torque')),
    'load': (('load/torques', 'reaction_torque'), ('velocity',)),
}


def floor_role(role: str, steps: int, window: int) -> None:
    """One process of the bare ping-pong: publish on clock + inputs, nothing else."""
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Header

    from axis_drive_ros.nodes.lockstep import CLOCK_QOS, LOCKSTEP_QOS
    from axis_drive_ros.nodes.topics import codec_by_topic

    codecs = codec_by_topic()
    rclpy.init(args=['--ros-args', '-r', '__ns:=/bench'])
    node = Node(role)
    state = {'k': 0, 'clock': 0, 'inbox': {}, 'done': False}

    def message(topic, k):
        msg = JointState()
        codecs[topic].fill(msg, [float(k)] * len(codecs[topic].signals))
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * 1_000_000, 10 ** 9)
        return msg

    if role == 'clock':
        pub = node.create_publisher(Clock, 'lockstep/clock', CLOCK_QOS)
        ros_clock = node.create_publisher(Clock, '/clock', CLOCK_QOS)
        latest = {'controller': -1, 'drive': -1, 'load': -1, 'recorder': -1}

        def tick():
            while not state['done']:
                k = state['k']
                lag = 0 if k in (0, steps) else 8
                if any(v < k for n, v in latest.items() if n != 'recorder') or \
                        latest['recorder'] < k - lag:
                    return
                if k >= steps:
                    state['done'] = True
                    return
                state['k'] = k + 1
                msg = Clock()
                msg.clock.sec, msg.clock.nanosec = divmod((k + 1) * 1_000_000, 10 ** 9)
                pub.publish(msg)
                ros_clock.publish(msg)

        def seen(name, stamp):
            latest[name] = (stamp.sec * 10 ** 9 + stamp.nanosec) // 1_000_000
            tick()
        for name, (topics, _) in ROLES.items():
            node.create_subscription(JointState, topics[-1],
                                     lambda m, n=name: seen(n, m.header.stamp), LOCKSTEP_QOS)
        node.create_subscription(Header, 'lockstep/done',
                                 lambda m: seen(m.frame_id, m.stamp), LOCKSTEP_QOS)
    else:
        outs, ins = ROLES[role]
        pubs = [(t, node.create_publisher(JointState, t, LOCKSTEP_QOS)) for t in outs]

        def advance():
            while state['k'] < state['clock'] + window - 1 and state['k'] < steps:
                box = state['inbox'].get(state['k'], set())
                if len(box) < len(ins):
                    return
                del state['inbox'][state['k']]
                state['k'] += 1
                for t, p in pubs:
                    p.publish(message(t, state['k']))
            if state['k'] >= steps:
                state['done'] = True

        def on_input(topic, msg):
            k = (msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec) // 1_000_000
            state['inbox'].setdefault(k, set()).add(topic)
            advance()

        def on_clock(msg):
            state['clock'] = (msg.clock.sec * 10 ** 9 + msg.clock.nanosec) // 1_000_000
            advance()
        for t in ins:
            node.create_subscription(JointState, t, lambda m, t=t: on_input(t, m), LOCKSTEP_QOS)
        node.create_subscription(Clock, 'lockstep/clock', on_clock, CLOCK_QOS)
        for t, p in pubs:
            p.publish(message(t, 0))
    executor = EventsExecutor()
    executor.add_node(node)
    while not state['done']:
        executor.spin_once(timeout_sec=0.1)
    for p in node.publishers:
        p.wait_for_all_acked()
    node.destroy_node()
    rclpy.try_shutdown()


def floor(steps: int, window: int) -> float:
    """Steps/s of the bare ping-pong; this process plays the recorder."""
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Header

    from axis_drive_ros.nodes.lockstep import LOCKSTEP_QOS
    from axis_drive_ros.nodes.topics import codec_by_topic

    procs = [subprocess.Popen([sys.executable, __file__, '--floor-role', role,
                               '--steps', str(steps), '--window', str(window)])
             for role in ('clock', *ROLES)]
    rclpy.init(args=['--ros-args', '-r', '__ns:=/bench'])
    node = Node('recorder')
    topics = list(codec_by_topic())
    done = node.create_publisher(Header, 'lockstep/done', LOCKSTEP_QOS)
    state = {'k': 0, 'inbox': {}, 't0': None, 't1': None}

    def on_msg(topic, msg):
        k = (msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec) // 1_000_000
        state['inbox'].setdefault(k, {})[topic] = tuple(msg.position)
        while len(state['inbox'].get(state['k'], ())) == len(topics):
            del state['inbox'][state['k']]
            h = Header()
            h.frame_id = 'recorder'
            h.stamp.sec, h.stamp.nanosec = divmod(state['k'] * 1_000_000, 10 ** 9)
            done.publish(h)
            if state['k'] == 0:
                state['t0'] = time.perf_counter()
            if state['k'] == steps:
                state['t1'] = time.perf_counter()
                return
            state['k'] += 1
    for t in topics:
        node.create_subscription(JointState, t, lambda m, t=t: on_msg(t, m), LOCKSTEP_QOS)
    executor = EventsExecutor()
    executor.add_node(node)
    while state['t1'] is None:
        executor.spin_once(timeout_sec=0.1)
    for p in procs:
        p.wait(timeout=30)
    node.destroy_node()
    rclpy.try_shutdown()
    return steps / (state['t1'] - state['t0'])


def axis_modes(duration: float, window: int) -> dict[str, float]:
    from axis_drive_ros import runner
    from axis_drive_ros.model.machine import Machine
    from axis_drive_ros.model.scheduler import simulate
    machine = Machine.default().with_overrides([f'run.duration={duration}',
                                                f'run.lockstep_window={window}'])
    steps = machine.run.steps
    out = {}
    for mode, run in (('processes', runner.run_processes), ('in-process', runner.run_in_process)):
        with tempfile.TemporaryDirectory() as d:
            out[mode] = steps / run(machine, d).stepping_wall_time
    start = time.perf_counter()
    simulate(machine)
    out['pure'] = steps / (time.perf_counter() - start)
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=3.0)
    parser.add_argument('--windows', type=int, nargs='+', default=[1, 2])
    parser.add_argument('--floor-role')
    parser.add_argument('--steps', type=int)
    parser.add_argument('--window', type=int, default=1)
    args = parser.parse_args()
    if args.floor_role:
        return floor_role(args.floor_role, args.steps, args.window)
    os.environ.setdefault('ROS_DOMAIN_ID', '42')
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    steps = int(round(args.duration / 1e-3))
    print(f'{steps} steps of 1 ms; steps/s of the stepping phase (1000 = real time)')
    for window in args.windows:
        bare = floor(steps, window)
        modes = axis_modes(args.duration, window)
        print(f'lockstep_window={window}:')
        print(f'  bare rclpy floor (5 processes) {bare:8.0f} steps/s  {bare / 1000:5.2f}x RT')
        for mode, rate in modes.items():
            ratio = f'floor/{mode} = {bare / rate:4.2f}' if mode == 'processes' else ''
            print(f'  {mode:<30} {rate:8.0f} steps/s  {rate / 1000:5.2f}x RT  {ratio}')


if __name__ == '__main__':
    main()
