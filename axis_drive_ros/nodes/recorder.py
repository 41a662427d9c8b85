# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The recorder: a lockstep observer writing every axis topic and /clock to a rosbag2 bag.

With each step it writes the machine's topics (``/joint_states``, ``/tf``, and at step 0
``/robot_description``: :class:`~axis_drive_ros.bag.messages.MachineMessages`) and
publishes ``/joint_states`` and the latched ``/robot_description`` live, for
robot_state_publisher, RViz or Foxglove (docs/machine3d.md).

It subscribes to the serialized messages (``raw=True``: nothing is deserialized), reads
the step from the stamp (bytes 4..12 of the CDR), and once it holds every topic of step k
writes them in the fixed topic order (see :mod:`axis_drive_ros.bag.writer`) and reports
``lockstep/done`` for k; the clock lets it trail by ``RECORDER_LAG`` steps, never more, so
no step is lost.  Should ``/clock``'s history (the lockstep depth) ever have dropped step
k's message before it reached the recorder, the recorder writes the message the clock
sends for step k (a function of k alone) and counts it.

The bag is ``output`` (a directory), written as ``output.partial`` and renamed when
closed: after the last step, or on a stop signal (then its metadata names it).  Parameters:
``output``, ``compression`` (none, lz4, zstd), ``chunk_steps`` (steps per MCAP chunk: what a
killed recorder can lose at most), ``stats_file`` (JSON: steps written, rewritten at
every chunk, and the stepping wall time at the end) and ``peer_timeout``.

Like the hosts, the recorder gives up when no step completes for ``peer_timeout`` (30 s more
at the start), naming the nodes whose messages it waits for, and when a step is lost to it
(it joined after the run had started without waiting for it): the bag is closed with every
step completed, marked as ended early, and the recorder exits with status 1.
"""

from __future__ import annotations

import functools
import json
import os
import signal
import sys
import time

from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.task import Future
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from ..bag.definitions import (
    bag_topics,
    machine_state_topics,
    machine_topics,
    parse_axes_parameter,
)
from ..bag.messages import MachineMessages, clock_message
from ..bag.writer import (
    COMPLETE,
    COMPRESSION,
    BagExists,
    BagWriter,
)
from ..interface import qos
from ..interface.cdr import CLOCK, stamp_nanoseconds
from ..interface.stamps import step_nanoseconds
from ..interface.topics import CLOCK_TOPIC, codec_by_topic, codecs
from ..interface.urdf import JOINT_STATES_TOPIC, ROBOT_DESCRIPTION_TOPIC, machine_urdf
from ..model.machine import Machine
from ..model.params import ParameterError
from ..model.system import OPTIONAL_NODES
from . import end_with_parent, stop_with_parent
from .declarations import RECORDER_PARAMETERS, START_ALLOWANCE
from .lockstep import (
    CLOCK_QOS,
    LOCKSTEP_QOS,
    STOP_SIGNALS,
    DoneReporter,
    ProgressWatch,
    StopSignal,
    another_run,
    exit_guard,
    message_class,
    on_clock_stop,
    qos_profile,
    ros_session,
    silent_peer,
    stopped,
    subscribe,
    use_batch_scheduling,
)
from .parameters import (
    BAD_PARAMETER,
    declare_node_parameters,
    declare_section,
    machine_from_node,
)


def default_output() -> str:
    """A bag name new every second, of the form ``ros2 bag record`` gives its bags."""
    return time.strftime('axis_bag_%Y_%m_%d-%H_%M_%S')


SUBSCRIPTION_DEPTH = 1000
"""Reader-side queue depth: far more than the steps the recorder may trail in a run, and
as deep as a replay's history (nodes/replay.py), which runs ahead of its readers."""


def _deep(profile: QoSProfile) -> QoSProfile:
    return QoSProfile(history=profile.history, depth=SUBSCRIPTION_DEPTH,
                      reliability=profile.reliability, durability=profile.durability)


class Recorder(Node):
    """Writes every axis topic and /clock of every step to a bag, in step order."""

    def __init__(self, **kwargs):
        super().__init__('recorder', **kwargs)
        # The optional modules' parameters say which of their topics the run has.
        declare_section(self, 'run', *OPTIONAL_NODES)
        declare_node_parameters(self, RECORDER_PARAMETERS)
        self.peer_timeout = float(self.get_parameter('peer_timeout').value)
        machine: Machine = machine_from_node(self, 'run', *OPTIONAL_NODES)
        self.dt_ns = step_nanoseconds(machine.run.exchange_period)
        self.final_step = machine.run.steps
        compression = str(self.get_parameter('compression').value)
        if compression not in COMPRESSION:
            raise ParameterError('compression', compression, 'one of none, lz4, zstd')
        chunk_steps = int(self.get_parameter('chunk_steps').value)
        output = str(self.get_parameter('output').value) or default_output()
        self.stats_file = str(self.get_parameter('stats_file').value)
        axes = parse_axes_parameter(self.get_parameter('axes').value)
        self.specs = (machine_topics(axes) if axes else
                      bag_topics(self.get_namespace(), machine.optional_modules()))
        namespaces = [f'/{axis}' for axis in axes] or [self.get_namespace()]
        description = str(self.get_parameter('robot_description').value) or machine_urdf(
            [(ns, machine) for ns in namespaces])
        self.machine = MachineMessages([spec.name for spec in self.specs], namespaces,
                                       description)
        self.bag = BagWriter(output, self.specs + machine_state_topics(), self.dt_ns,
                             self.final_step, compression, chunk_steps)
        self.joint_states = self.create_publisher(
            JointState, JOINT_STATES_TOPIC, qos_profile(qos.MACHINE_STATE))
        # Asked every step: the handle's own call (the Publisher's enters the handle).
        self.joint_states_readers = self.joint_states.handle.get_subscription_count
        self.description = self.create_publisher(
            String, ROBOT_DESCRIPTION_TOPIC, qos_profile(qos.ROBOT_DESCRIPTION))
        self.k = 0
        self.latest_clock = -1
        self.clocks_filled = 0
        self.inbox: dict[int, list] = {}
        self.missing = len(self.specs)   # messages step k lacks (inbox[k]'s None)
        self.stepping_started: list[float] = []   # when steps 0 and 1 were written
        self.stepping_wall_time: float | None = None
        self.finished = Future()
        self.error: str | None = None
        self.topic_names = [CLOCK_TOPIC, *codec_by_topic(), *(   # as in bag_topics, relative
            c.topic for m in machine.optional_modules() for c in codecs(m))] if not axes else [
            spec.name for spec in self.specs]
        self.done = DoneReporter(self, self.dt_ns, self.final_step)
        self.history = LOCKSTEP_QOS.depth   # read once: a QoS attribute costs a C call
        self.subs = [subscribe(
            self, message_class(spec.type), spec.name, functools.partial(self.on_message, i),
            _deep(CLOCK_QOS if spec.type == CLOCK else LOCKSTEP_QOS))
            for i, spec in enumerate(self.specs)]
        self.watch = ProgressWatch(0.5)
        on_clock_stop(self, self.fail)
        self.watchdog = self.create_timer(0.5, self.check_progress)

    def fail(self, error: str) -> None:
        """Stop recording: the bag keeps every step completed, ``error`` says why."""
        if not self.finished.done():
            self.error = error
            self.get_logger().error(error)
            self.finished.set_result(False)

    def check_progress(self) -> None:
        """Give up when no step has been completed for too long (a node has gone)."""
        # Steps 1 and 2 may take the clock its startup_timeout: it names whoever is late.
        limit = self.peer_timeout + (START_ALLOWANCE if self.k <= 2 else 0.0)
        if self.finished.done() or not self.watch.expired(limit):
            return
        box = self.inbox.get(self.k, [None] * len(self.specs))
        waits = '; '.join(silent_peer(topic, sub, f'{topic} of step {self.k}')
                          for topic, sub, data in zip(self.topic_names, self.subs, box)
                          if data is None)
        self.fail(f'no step for {limit:g} s of wall time at step {self.k}: waiting for {waits}')

    def on_message(self, i: int, data: bytes) -> None:
        if len(data) < 12:
            return  # not even a stamp: nothing any publisher of the axis sends
        k, rest = divmod(stamp_nanoseconds(data), self.dt_ns)
        if rest or k < self.k:
            return  # off the step grid, or a duplicate of a step already written
        if i == 0:
            self.latest_clock = max(self.latest_clock, k)
        elif k >= self.k + self.history and self.inbox.get(self.k, [None] * (i + 1))[i] \
                is None:
            return self.lost(i, k)
        box = self.inbox.get(k)
        if box is None:
            box = self.inbox[k] = [None] * len(self.specs)
        if box[i] is not None:
            return   # a repeat of a message already held is not recorded twice
        box[i] = data
        # Only a message of the step awaited can complete it, or a later /clock (which lets
        # it be filled in: see drain); the steps after it are written with it.
        if k == self.k:
            self.missing -= 1
            if self.missing <= 1:
                self.drain()
        elif i == 0 and self.missing == 1:
            self.drain()

    def lost(self, i: int, k: int) -> None:
        """Fail: step ``k`` of topic ``i`` came before step ``self.k``, which will never come.

        A publisher delivers in order, and its history (the lockstep depth) no longer holds
        a step this far back.  In a run whose clock waits for the recorder (the default)
        that cannot happen: the step then comes from another run.
        """
        self.fail(f'step {self.k} of {self.topic_names[i]} is lost (step {k} came first): '
                  f'probably {another_run(self)}; or the recorder started after the run had '
                  'passed it: start the recorder before the run starts, and keep '
                  "'recorder' in lockstep_clock's observers (the default) so that the clock "
                  'waits for it')

    def drain(self) -> None:
        """Write every step now complete, in order, and report each one done."""
        while not self.finished.done():
            box = self.inbox.get(self.k)
            if box is None:
                return
            if self.missing == 1 and box[0] is None and self.latest_clock > self.k:
                box[0] = clock_message(self.k, self.dt_ns)  # superseded on /clock
                self.clocks_filled += 1
                self.missing = 0
            if self.missing:
                return
            del self.inbox[self.k]
            box += self.machine.step(self.k, box)   # /joint_states, /tf, /robot_description
            self.bag.write_step(self.k, box)
            joint_states, description = box[-3], box[-1]
            # Volatile: a reader matched later would not get it anyway (~20 us a step saved).
            if self.joint_states_readers():
                self.joint_states.publish(joint_states)
            if description is not None:
                self.description.publish(description)
            self.watch.progress()
            if self.stats_file and self.bag.steps % self.bag.chunk_steps == 0:
                self.write_stats(None)  # progress, for whoever watches
            if self.k <= 1:
                self.stepping_started.append(time.perf_counter())
            if self.k >= self.final_step:
                self.stepping_wall_time = self.stepping_time(time.perf_counter())
                self.close(COMPLETE)
                self.done.report(self.k)
                self.finished.set_result(True)
                return
            self.done.report(self.k)
            self.k += 1
            box = self.inbox.get(self.k)
            self.missing = len(self.specs) if box is None else box.count(None)

    def stepping_time(self, now: float) -> float:
        """Wall time of the stepping phase, ``now`` being when the last step was written.

        Measured from step 1, the first after the start barrier (step 0 is written before
        the barrier is complete, which can take a discovery round more), and scaled to all
        ``final_step`` steps; a run of one step is timed from step 0.
        """
        if len(self.stepping_started) < 2 or self.final_step < 2:
            return now - self.stepping_started[0]
        return (now - self.stepping_started[1]) * self.final_step / (self.final_step - 1)

    def close(self, end: str = COMPLETE) -> str:
        """Close the bag (idempotent): footer, metadata.yaml, final name; return its path."""
        if self.bag.closed:
            return self.bag.path
        path = self.bag.close(end)
        if self.clocks_filled:
            self.get_logger().info(f'{self.clocks_filled} /clock messages were superseded '
                                   'before delivery and written from their step')
        if self.stats_file:
            self.write_stats(self.bag.metadata(end)['custom_data']['axis_drive_ros.end'])
        return path

    def write_stats(self, end: str | None) -> None:
        """``stats_file``: steps and bytes written so far, the stepping wall time at the end."""
        tmp = self.stats_file + '.tmp'
        with open(tmp, 'w', encoding='utf-8') as f:
            json.dump({'steps': self.bag.steps, 'messages': sum(self.bag.counts),
                       'bytes': self.bag.bytes, 'clocks_filled': self.clocks_filled,
                       'stepping_wall_time': self.stepping_wall_time, 'end': end,
                       'bag': self.bag.path}, f)
        os.replace(tmp, self.stats_file)


class _Stop:
    signum: int | None = None

    @classmethod
    def handler(cls, signum, frame) -> None:
        cls.signum = signum


def main(args=None) -> int:
    """Run the recorder until the last step or a stop signal; the bag is closed either way.

    Signals (STOP_SIGNALS) only set a flag, acted on between spins (never inside an rclpy
    call or in the middle of writing a step); the bag's metadata names the signal.  Exit
    status 0 when every step was recorded and when stopped by a signal (then the last line
    says ``recorder: stopped by SIGNAL``), 2 for a bad parameter or an existing output.
    """
    from rclpy.duration import Duration
    from rclpy.experimental import EventsExecutor

    from .lockstep import one_line
    _Stop.signum = None
    previous = {s: signal.signal(s, _Stop.handler) for s in STOP_SIGNALS}
    end_with_parent('recorder')
    try:
        with ros_session(args, signal_handlers=False):
            try:
                node = Recorder()
            except (*BAD_PARAMETER, BagExists, ValueError) as err:
                print(f'recorder: error: {one_line(err)}', file=sys.stderr)
                return 2
            use_batch_scheduling(node.get_parameter('run.batch_scheduling').value)
            executor = EventsExecutor()
            executor.add_node(node)
            stop_with_parent()
            end = 'recorder failed'
            try:
                while not node.finished.done() and _Stop.signum is None:
                    executor.spin_until_future_complete(node.finished, timeout_sec=0.1)
                if _Stop.signum is not None and not node.finished.done():
                    end = f'interrupted by {signal.Signals(_Stop.signum).name}'
                elif not node.finished.result():
                    end = f'recorder gave up: {node.error}'
                else:
                    end = COMPLETE
            finally:
                path = node.close(end)
            print(f'recorder: {path}: {node.bag.steps} steps, {end}', file=sys.stderr)
            if not node.finished.done():
                StopSignal.signum = _Stop.signum
                code = stopped('recorder')
            elif node.finished.result():
                node.done.pub.wait_for_all_acked(timeout=Duration(seconds=2.0))
                code = 0
            else:
                print(f'recorder: error: {node.error}', file=sys.stderr, flush=True)
                code = 1
            # The bag is closed: never hang in rclpy's teardown (stopped by a signal, as the
            # hosts, within a second: it may be its parent's death, see end_with_parent).
            exit_guard(code, seconds=5.0 if node.finished.done() else 1.0)
            executor.remove_node(node)
            node.destroy_node()
            return code
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


if __name__ == '__main__':
    sys.exit(main())
