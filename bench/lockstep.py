# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Lockstep throughput: processes / in-process / pure modes against a bare rclpy floor.

Everything is measured in this one run, on the default machine (``--axes N``: a machine of
N default axes, docs/axes.md, each axis's nodes in its namespace on one clock), for
``--duration`` simulated seconds at the 1 ms exchange period.  Steps/s count the stepping
phase only: from step 1, the first after the start barrier, to the last, in the floor as
in the ROS modes (their recorder's ``stepping_wall_time``).  The floor is a bare rclpy
ping-pong among the same number of processes (clock, recorder, and a controller, drive and
load per axis: 3 N + 2) sending the same message types and sizes in the same dependency
pattern (grants, done reports, the recorder on every topic), serialized the same way
(interface/wire.py), with no physics, no bookkeeping and no bag.  Each scheduling policy
(``run.batch_scheduling``) is measured for the floor and the processes mode alike: the
floor's processes run under the policy the nodes use.

``--cpu`` adds each process's CPU time per step (user + system, every thread, from
/proc) over the middle of the stepping phase (from 10 % to 90 % of the steps), for the
floor and the processes mode role by role: unlike steps/s, it hardly changes with the
machine's load, and it says which process pays for the difference.

Targets (issue 3): processes >= 1x real time (1000 steps/s) and within 1.25x of the
floor; in-process >= 3x real time.  Issue 14: a 3-axis machine at >= 1x real time
in-process and within 1.25x of the floor (11 processes) in processes mode.
"""

from __future__ import annotations

import argparse
import os
import statistics
import struct
import subprocess
import sys
import tempfile
import time

from axis_drive_ros.interface.topics import MODULES, input_topics, publishing_order

ROLES = {module: (tuple(c.topic for c in publishing_order(module)), input_topics(module))
         for module in MODULES}
"""role: (topics published in order (last = step done), topics it waits for)."""
AXIS_NAMES = ('x_axis', 'y_axis', 'z_axis')
BENCH = '/bench'
"""The floor's clock and recorder namespace; its hosts' too for one axis."""


def host_namespaces(axes: int) -> list[str]:
    """The floor's hosts' namespaces: /bench for one axis, /bench/<axis> for several."""
    return [BENCH] if axes == 1 else [f'{BENCH}/{a}' for a in AXIS_NAMES[:axes]]


def floor_role(role: str, steps: int, window: int, batch: bool, namespace: str = BENCH,
               axes: int = 1) -> None:
    """One process of the bare ping-pong: publish on clock + inputs, nothing else.

    A host runs in ``namespace`` and takes the grants of the one clock (in /bench); the
    clock waits for the hosts of every one of the ``axes``.
    """
    import rclpy
    from rclpy.duration import Duration
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Header

    from axis_drive_ros.interface.topics import codec_by_topic
    from axis_drive_ros.interface.wire import JointStateWire, clock_bytes
    from axis_drive_ros.nodes.lockstep import (
        CLOCK_QOS,
        LOCKSTEP_QOS,
        exit_guard,
        grant_interval,
        use_batch_scheduling,
    )

    wires = {t: JointStateWire(c) for t, c in codec_by_topic().items()}
    rclpy.init(args=['--ros-args', '-r', f'__ns:={namespace}'])
    node = Node(role)
    use_batch_scheduling(batch)
    grants = f'{BENCH}/lockstep/clock'

    state = {'k': 0, 'clock': 0, 'inbox': {}, 'done': False}

    def message(topic, k):
        return wires[topic].encode(*stamp(k), [float(k)] * len(wires[topic].codec.signals))

    if role == 'clock':
        pub = node.create_publisher(Clock, grants, CLOCK_QOS)
        ros_clock = node.create_publisher(Clock, '/clock', CLOCK_QOS)
        latest = {(ns, name): -1 for ns in host_namespaces(axes) for name in ROLES}
        latest['recorder'] = -1
        every = grant_interval(window)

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
                state['k'] = k = k + 1
                data = clock_bytes(*stamp(k))
                if k <= 1 or k % every == 0 or k >= steps:
                    pub.publish(data)
                ros_clock.publish(data)

        def seen(name, data):
            latest[name] = step_of(data)
            tick()
        for ns in host_namespaces(axes):
            for name, (topics, _) in ROLES.items():
                node.create_subscription(JointState, f'{ns}/{topics[-1]}',
                                         lambda m, n=(ns, name): seen(n, m), LOCKSTEP_QOS,
                                         raw=True)
        node.create_subscription(Header, 'lockstep/done', lambda m: seen('recorder', m),
                                 LOCKSTEP_QOS, raw=True)
        pub.publish(clock_bytes(*stamp(0)))
        ros_clock.publish(clock_bytes(*stamp(0)))
    else:
        outs, ins = ROLES[role]
        pubs = [(t, node.create_publisher(JointState, t, LOCKSTEP_QOS)) for t in outs]

        def advance():
            limit = min(state['clock'] + window - 1 if state['clock'] else 0, steps)
            while state['k'] < limit:
                box = state['inbox'].get(state['k'], set())
                if len(box) < len(ins):
                    return
                del state['inbox'][state['k']]
                state['k'] += 1
                for t, p in pubs:
                    p.publish(message(t, state['k']))
            if state['k'] >= steps:
                state['done'] = True

        def on_input(topic, data):
            state['inbox'].setdefault(step_of(data), set()).add(topic)
            advance()

        def on_clock(data):
            state['clock'] = max(state['clock'], step_of(data))
            advance()
        for t in ins:
            node.create_subscription(JointState, t, lambda m, t=t: on_input(t, m), LOCKSTEP_QOS,
                                     raw=True)
        node.create_subscription(Clock, grants, on_clock, CLOCK_QOS, raw=True)
        for t, p in pubs:
            p.publish(message(t, 0))
    executor = EventsExecutor()
    executor.add_node(node)
    while not state['done']:
        executor.spin_once(timeout_sec=0.1)
    for p in node.publishers:   # bounded: a reader that has stopped spinning may not ack
        p.wait_for_all_acked(Duration(seconds=2))
    exit_guard(0)
    del executor
    node.destroy_node()
    rclpy.try_shutdown()


def stamp(k: int) -> tuple[int, int]:
    return divmod(k * 1_000_000, 10 ** 9)


def step_of(data: bytes) -> int:
    """The 1 ms step of a serialized JointState, Clock or Header (the stamp comes first)."""
    sec, nanosec = struct.unpack_from('<iI', data, 4)
    return (sec * 10 ** 9 + nanosec) // 1_000_000


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of process ``pid`` (all its threads) so far; 0 once gone."""
    try:
        with open(f'/proc/{pid}/stat', encoding='ascii') as f:
            fields = f.read().rpartition(')')[2].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def role_of(pid: int) -> str | None:
    """'clock', 'recorder' or 'AXIS/module' for a floor or node process; None otherwise."""
    try:
        with open(f'/proc/{pid}/cmdline', 'rb') as f:
            args = f.read().decode().split('\0')
    except OSError:
        return None
    if '--floor-role' in args:
        role, ns = args[args.index('--floor-role') + 1], args[args.index('--namespace') + 1]
    elif 'axis_drive_ros.nodes.entry' in args:
        role = args[args.index('axis_drive_ros.nodes.entry') + 1]
        ns = next((a[len('__ns:='):] for a in args if a.startswith('__ns:=')), '')
    else:
        return None
    role = {'lockstep_clock': 'clock'}.get(role, role)
    axis = ns.rpartition('/')[2]
    return role if role in ('clock', 'recorder') or axis not in AXIS_NAMES else f'{axis}/{role}'


class CpuMeter:
    """CPU seconds per role of this process's children (and this one as ``own``) at two steps."""

    def __init__(self, steps: int, axes: int, own: str | None = None):
        self.steps, self.axes = steps, axes
        self.first, self.last = steps // 10, steps - steps // 10
        self.own = own
        self.marks: list[tuple[int, dict[str, float]]] = []

    def sample(self) -> dict[str, float]:
        me = os.getpid()
        out = {self.own: cpu_seconds(me)} if self.own else {}
        for entry in os.listdir('/proc'):
            if entry.isdigit() and parent_of(int(entry)) == me:
                role = role_of(int(entry))
                if role and self.axes == 1:   # the floor's one axis is in /bench
                    role = role.rpartition('/')[2]
                if role:
                    out[role] = out.get(role, 0.0) + cpu_seconds(int(entry))
        return out

    def at(self, k: int) -> None:
        """Step ``k`` is done: sample at the first step past each mark."""
        marks = (self.first, self.last)
        if len(self.marks) < 2 and marks[len(self.marks)] <= k < self.steps:
            self.marks.append((k, self.sample()))

    def per_step(self) -> dict[str, float]:
        """Role -> CPU seconds per step between the two marks (empty if not both taken)."""
        if len(self.marks) < 2:
            return {}
        (k0, c0), (k1, c1) = self.marks
        return {r: (c1[r] - c0.get(r, 0.0)) / (k1 - k0) for r in c1 if k1 > k0}


def parent_of(pid: int) -> int | None:
    try:
        with open(f'/proc/{pid}/stat', encoding='ascii') as f:
            return int(f.read().rpartition(')')[2].split()[1])
    except (OSError, ValueError, IndexError):
        return None


def floor(steps: int, window: int, batch: bool, axes: int = 1,
          meter: CpuMeter | None = None) -> float:
    """Steps/s of the bare ping-pong of ``axes`` axes; this process plays the recorder."""
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Header

    from axis_drive_ros.interface.topics import codec_by_topic
    from axis_drive_ros.interface.wire import HeaderWire
    from axis_drive_ros.nodes.lockstep import (
        CLOCK_QOS,
        LOCKSTEP_QOS,
        OBSERVER_REPORT_EVERY,
        use_batch_scheduling,
    )

    roles = [('clock', BENCH)] + [(role, ns) for ns in host_namespaces(axes) for role in ROLES]
    procs = [subprocess.Popen([sys.executable, __file__, '--floor-role', role,
                               '--namespace', ns, '--axes', str(axes),
                               '--steps', str(steps), '--window', str(window),
                               *(['--batch'] if batch else [])])
             for role, ns in roles]
    rclpy.init(args=['--ros-args', '-r', f'__ns:={BENCH}'])
    node = Node('recorder')
    use_batch_scheduling(batch)   # this process plays the recorder; reset below
    topics = [(Clock, '/clock', CLOCK_QOS)] + [(JointState, f'{ns}/{t}', LOCKSTEP_QOS)
                                               for ns in host_namespaces(axes)
                                               for t in codec_by_topic()]
    done = node.create_publisher(Header, 'lockstep/done', LOCKSTEP_QOS)
    report = HeaderWire('recorder')
    state = {'k': 0, 'inbox': {}, 't0': None, 't1': None}

    def on_msg(topic, data):
        state['inbox'].setdefault(step_of(data), {})[topic] = data
        while len(state['inbox'].get(state['k'], ())) == len(topics):
            del state['inbox'][state['k']]
            if state['k'] % OBSERVER_REPORT_EVERY == 0 or state['k'] == steps:
                done.publish(report.encode(*stamp(state['k'])))
            if meter is not None:
                meter.at(state['k'])
            if state['k'] == 1:   # the recorder's rule: from the first step after the barrier
                state['t0'] = time.perf_counter()
            if state['k'] == steps:
                state['t1'] = time.perf_counter()
                return
            state['k'] += 1
    for msg_type, t, qos in topics:
        node.create_subscription(msg_type, t, lambda m, t=t: on_msg(t, m), qos, raw=True)
    executor = EventsExecutor()
    executor.add_node(node)
    deadline = time.monotonic() + 30 + steps / 100
    try:
        while state['t1'] is None:
            if time.monotonic() > deadline:
                raise SystemExit(f'floor: stuck at step {state["k"]}')
            executor.spin_once(timeout_sec=0.1)
        for p in procs:
            p.wait(timeout=30)
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
    node.destroy_node()
    rclpy.try_shutdown()
    use_batch_scheduling(False)   # in-process and pure run in this process too
    return (steps - 1) / (state['t1'] - state['t0'])


MODES = ('floor', 'processes', 'in-process', 'pure')


def measure(mode: str, duration: float, window: int, batch: bool, axes: int = 1,
            meter: CpuMeter | None = None) -> float:
    """Steps/s of one run of ``mode`` (``batch``: the node processes' scheduling).

    ``axes``: 1, the default machine; more, a machine of that many default axes.
    ``meter``: samples the processes' CPU time (floor and processes modes).
    """
    from axis_drive_ros import runner
    from axis_drive_ros.model.axes import Axes, simulate_axes
    run_settings = {'duration': duration, 'lockstep_window': window, 'batch_scheduling': batch}
    machine = Axes.from_nested({'run': {'': run_settings}}, dict.fromkeys(AXIS_NAMES[:axes], {}))
    steps = machine.run.steps
    if mode == 'floor':
        return floor(steps, window, batch, axes, meter)
    if mode == 'pure':
        start = time.perf_counter()
        simulate_axes(machine)
        return steps / (time.perf_counter() - start)
    run = runner.run_axes_processes if mode == 'processes' else runner.run_axes_in_process
    progress = meter.at if meter is not None and mode == 'processes' else None
    with tempfile.TemporaryDirectory() as d:
        return steps / run(machine, d, progress).stepping_wall_time


POLICIES = {'batch': True, 'default': False}
POLICY_MODES = ('floor', 'processes')   # the others run in this one process


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=3.0)
    parser.add_argument('--windows', type=int, nargs='+', default=[5])
    parser.add_argument('--modes', nargs='+', choices=MODES, default=list(MODES))
    parser.add_argument('--policies', nargs='+', choices=POLICIES, default=list(POLICIES),
                        help='scheduling of the floor and node processes '
                             '(run.batch_scheduling true / false)')
    parser.add_argument('--repeat', type=int, default=3,
                        help='runs of each mode, interleaved; the median is reported')
    parser.add_argument('--axes', type=int, nargs='+', default=[1], choices=(1, 2, 3),
                        help='machines of this many axes (each a row set; 1: the default '
                             'machine)')
    parser.add_argument('--cpu', action='store_true',
                        help="each process's CPU time per step, floor and processes mode")
    parser.add_argument('--floor-role')
    parser.add_argument('--namespace', default=BENCH)
    parser.add_argument('--steps', type=int)
    parser.add_argument('--window', type=int, default=1)
    parser.add_argument('--batch', action='store_true')
    args = parser.parse_args()
    if args.floor_role:
        return floor_role(args.floor_role, args.steps, args.window, args.batch, args.namespace,
                          args.axes[0])
    os.environ.setdefault('ROS_DOMAIN_ID', '42')
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    steps = int(round(args.duration / 1e-3))
    print(f'{steps} steps of 1 ms; steps/s of the stepping phase (1000 = real time); '
          f'median of {args.repeat} interleaved runs')
    runs = [(p, m) for p in args.policies for m in args.modes if m in POLICY_MODES]
    runs += [(None, m) for m in args.modes if m not in POLICY_MODES]
    for window, axes in ((w, n) for w in args.windows for n in args.axes):
        rates: dict[tuple, list[float]] = {r: [] for r in runs}
        cpu: dict[tuple, list[dict]] = {r: [] for r in runs}
        for _ in range(args.repeat):
            for policy, mode in runs:
                batch = POLICIES[policy] if policy else True
                meter = CpuMeter(steps, axes, 'recorder' if mode == 'floor' else None) \
                    if args.cpu and mode in POLICY_MODES else None
                rates[policy, mode].append(measure(mode, args.duration, window, batch, axes,
                                                   meter))
                if meter is not None:
                    cpu[policy, mode].append(meter.per_step())
        median = {r: statistics.median(v) for r, v in rates.items()}
        print(f'lockstep_window={window}, {axes} ax{"es" if axes > 1 else "is"}:')
        for (policy, mode), rate in median.items():
            label = (f'bare rclpy floor ({3 * axes + 2} processes)' if mode == 'floor'
                     else mode)
            if policy:
                label = f'{label}, {"SCHED_BATCH" if POLICIES[policy] else "default policy"}'
            spread = f'[{min(rates[policy, mode]):.0f}..{max(rates[policy, mode]):.0f}]'
            floor_rate = median.get((policy, 'floor'))
            ratio = (f'floor/processes = {floor_rate / rate:4.2f}'
                     if mode == 'processes' and floor_rate else '')
            print(f'  {label:<46} {rate:8.0f} steps/s {spread:>13}  {rate / 1000:6.2f}x RT  '
                  f'{ratio}')
        for policy in (p for p in args.policies if args.cpu):
            print_cpu(cpu[policy, 'floor'], cpu[policy, 'processes'], policy)


def print_cpu(floor_runs: list[dict], process_runs: list[dict], policy: str) -> None:
    """Median CPU time per step of each role, floor against processes mode."""
    def median(runs, role):
        values = [r[role] for r in runs if role in r]
        return statistics.median(values) * 1e6 if values else float('nan')
    roles = sorted({r for run in floor_runs + process_runs for r in run},
                   key=lambda r: (r not in ('clock', 'recorder'), r))
    print(f'  CPU time per step [us], {policy} policy: floor, processes, processes/floor')
    total = [0.0, 0.0]
    for role in roles:
        f, p = median(floor_runs, role), median(process_runs, role)
        total = [total[0] + f, total[1] + p]
        print(f'    {role:<22} {f:8.0f} {p:8.0f}   {p / f:5.2f}')
    print(f'    {"all processes":<22} {total[0]:8.0f} {total[1]:8.0f}   '
          f'{total[1] / total[0]:5.2f}')


if __name__ == '__main__':
    main()
