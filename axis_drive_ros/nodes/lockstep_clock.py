# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The lockstep clock: publishes step k on /clock once every participant has done k - 1.

The module hosts' last topics (demand, velocity, load/torques: ``LAST_TOPIC``) tell the
clock that a host has published step k; observers such as the
recorder report ``lockstep/done`` (std_msgs/Header: ``frame_id`` = participant name,
``stamp`` = the step completed) every few steps.  The clock starts (grants step 1) only
when every configured participant and observer has reported step 0 — the start barrier,
which needs no sleep: every lockstep topic is transient-local, so nothing is lost to
discovery.  It announces every step on ``/clock`` and grants steps to the hosts on the
namespaced ``lockstep/clock`` as often as the lockstep window needs
(:func:`~.lockstep.grant_interval`).  A participant that does not report within
``participant_timeout`` of wall time (counted while the clock runs: see
:class:`~.lockstep.ProgressWatch`) is an error naming it and the step; the clock publishes
it on ``lockstep/stop``, so that every other node ends then, naming it too, and exits with
status 1.  The participants and observers default to the node table
(:data:`~.topics.PARTICIPANTS`, :data:`~.topics.OBSERVERS`): started by hand, the clock
waits for the recorder.  The nodes of the optional modules the run has (the
``cutting_force`` node, with a ``cutting_force.cutting.profile``) are participants too,
whatever ``participants`` says.
"""

from __future__ import annotations

import functools
import sys

from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Header, String

from ..interface.stamps import step_nanoseconds, step_of
from ..interface.topics import (
    CLOCK_TOPIC,
    DONE_TOPIC,
    LAST_TOPIC,
    STEP_TOPIC,
    codec_by_topic,
    host_last_topic,
)
from ..interface.wire import HeaderWire, JointStateWire, clock_bytes, clock_stamp, header_fields
from ..model.machine import Machine
from ..model.params import ParameterError
from ..model.system import OPTIONAL_NODES
from . import end_with_parent, intra_process
from .declarations import CLOCK_PARAMETERS, RECORDER_LAG
from .lockstep import (
    CLOCK_QOS,
    LOCKSTEP_QOS,
    ProgressWatch,
    another_run,
    grant_interval,
    guard_interruption,
    ros_session,
    sender,
    stop_publisher,
    stopped,
    subscribe,
)
from .parameters import (
    BAD_PARAMETER,
    declare_node_parameters,
    declare_section,
    machine_from_node,
)


class LockstepClock(Node):
    """Advances sim time in whole exchange periods as the participants complete steps."""

    def __init__(self, **kwargs):
        super().__init__('lockstep_clock', **kwargs)
        # The optional modules' parameters say which of their nodes the run has.
        declare_section(self, 'run', *OPTIONAL_NODES)
        declare_node_parameters(self, CLOCK_PARAMETERS)
        machine: Machine = machine_from_node(self, 'run', *OPTIONAL_NODES)
        self.dt_ns = step_nanoseconds(machine.run.exchange_period)
        self.final_step = machine.run.steps
        self.participants = list(dict.fromkeys([*self.get_parameter('participants').value,
                                                *machine.optional_modules()]))
        self.observers = list(dict.fromkeys(o for o in self.get_parameter('observers').value if o))
        self.latest = {p: -1 for p in self.participants + self.observers}
        self.timeout = float(self.get_parameter('participant_timeout').value)
        self.startup_timeout = float(self.get_parameter('startup_timeout').value)
        if self.timeout <= 0 or self.startup_timeout <= 0:
            raise ParameterError('participant_timeout', self.timeout, 'must be > 0 s')
        # The step grant is namespaced, so two axes in one domain cannot drive each other;
        # /clock carries the same time for ROS tools.
        self.grant = sender(self, self.create_publisher(Clock, STEP_TOPIC, CLOCK_QOS), CLOCK_QOS)
        self.ros_clock = sender(self, self.create_publisher(Clock, CLOCK_TOPIC, CLOCK_QOS),
                                CLOCK_QOS)
        # In-process the hosts do not hear another run's grants (nodes/intra_process.py):
        # the clock listens for them on DDS, as a host refuses them in processes mode.
        self.rival_sub = subscribe(self, Clock, STEP_TOPIC, self.on_grant, CLOCK_QOS,
                                   shared=True) if intra_process.active(self) else None
        self.stop = stop_publisher(self)
        self.failure_publishers = [self.stop]
        # Observers and participants of other processes report here: shared in-process.
        self.sub = subscribe(self, Header, DONE_TOPIC, self.on_done, LOCKSTEP_QOS, shared=True)
        self.done_forms = tuple(HeaderWire(o) for o in self.observers)
        self.window = machine.run.lockstep_window
        self.grant_every = grant_interval(self.window)
        # Serialized messages (raw): see wire.py.
        wires = {t: JointStateWire(c) for t, c in codec_by_topic().items()}
        # A host of a machine's axis (y_axis/drive) reports on its axis's topic.
        self.hosts = {p: host_last_topic(p) for p in self.participants if host_last_topic(p)}
        self.done_subs = [subscribe(
            self, JointState, topic, functools.partial(
                self.on_last_topic, p, wires[LAST_TOPIC[p.rpartition('/')[2]]]), LOCKSTEP_QOS)
            for p, topic in self.hosts.items()]
        # Any other participant of a machine's axis (y_axis/cutting_force) reports on its
        # axis's lockstep/done, naming itself without the axis.
        self.axis_done_subs = [subscribe(
            self, Header, f'/{axis}/{DONE_TOPIC}', lambda data, a=axis: self.on_done(data, a),
            LOCKSTEP_QOS, shared=True)
            for axis in dict.fromkeys(p.rpartition('/')[0] for p in self.participants
                                      if '/' in p and p not in self.hosts)]
        self.finished = Future()
        self.error: str | None = None
        self.k = 0
        self.participant_set, self.observer_set = set(self.participants), set(self.observers)
        self.count_behind()
        self.watch = ProgressWatch(0.05)
        self.watchdog = self.create_timer(0.05, self.check_timeout)
        self.publish_step()

    def publish_step(self) -> None:
        data = clock_bytes(*divmod(self.k * self.dt_ns, 1_000_000_000))
        if self.k <= 1 or self.k % self.grant_every == 0 or self.k >= self.final_step:
            self.grant(data)
        self.ros_clock(data)

    def on_done(self, data: bytes, axis: str = '') -> None:
        try:
            participant, sec, nanosec = header_fields(data, self.done_forms)
        except ValueError:
            return
        participant = f'{axis}/{participant}' if axis else participant
        if participant not in self.hosts:
            self.on_step(participant, sec, nanosec)

    def on_last_topic(self, participant: str, wire: JointStateWire, data: bytes) -> None:
        try:
            sec, nanosec = wire.stamp(data)
        except ValueError:
            return  # the hosts reading it report a bad message
        self.on_step(participant, sec, nanosec)

    def on_step(self, participant: str, sec: int, nanosec: int) -> None:
        step, rest = divmod(sec * 1_000_000_000 + nanosec, self.dt_ns)
        if rest:
            return   # off the step grid (step_of's ValueError)
        previous = self.latest.get(participant, step)
        if previous >= step:
            return
        if step > self.k + self.window and participant in self.hosts \
                and not self.finished.done():
            # No host of this run gets further ahead than the lockstep window (an observer
            # may: one that only watches can report the last step at once).
            return self.give_up(f'{participant!r} reports step {step} while the clock is at '
                                f'step {self.k}: {another_run(self)}')
        self.latest[participant] = step
        if participant in self.participant_set and previous < self.k <= step:
            self.behind -= 1
        if participant in self.observer_set and previous < self.k - self.lag <= step:
            self.behind -= 1
        while not self.behind and not self.finished.done():
            self.watch.progress()
            if self.k >= self.final_step:
                self.finished.set_result(True)
                return
            self.k += 1
            self.publish_step()
            self.count_behind()

    def count_behind(self) -> None:
        """``behind``: how many nodes hold back the next step (:meth:`waiting_for`).

        Counted as the clock reaches a step; each report that brings its node to what it
        owes that step lowers it by one, and the clock moves on when none is left.
        """
        self.lag = 0 if self.k == 0 or self.k >= self.final_step else RECORDER_LAG
        self.behind = len(self.waiting_for())

    def waiting_for(self) -> list[str]:
        """Participants holding back the next step (at start and end observers too)."""
        return ([p for p in self.participants if self.latest[p] < self.k]
                + [o for o in self.observers if self.latest[o] < self.k - self.lag])

    def check_timeout(self) -> None:
        if self.finished.done():
            return
        # Step 1 is the first that needs every host to have discovered the others: it gets
        # the start-up allowance too (discovery can take seconds on a loaded machine); so
        # do the observers at the last, which the recorder reports once the bag is closed
        # (its last chunk, summary and metadata written: seconds too under load).
        missing = self.waiting_for()
        closing = self.k >= self.final_step and self.participant_set.isdisjoint(missing)
        limit = self.startup_timeout if self.k <= 1 or closing else self.timeout
        if not self.watch.expired(limit):
            return
        what = ('did not start' if self.k == 0 else
                f'did not complete step {min(self.latest[m] for m in missing) + 1}')
        self.give_up(f"participant {', '.join(repr(m) for m in missing)} {what} "
                     f'within {limit:g} s of wall time')

    def on_grant(self, data: bytes) -> None:
        """A grant heard on DDS as well (in-process): one beyond this clock's is another run's."""
        try:
            step = step_of(*clock_stamp(data), self.dt_ns)
        except ValueError:
            return
        if step > self.k and not self.finished.done():
            self.give_up(f'{STEP_TOPIC}: grant of step {step} while at step {self.k}: '
                         f'{another_run(self)}')

    def give_up(self, error: str) -> None:
        """End the run as failed: log ``error`` and tell every node on lockstep/stop."""
        self.error = error
        self.get_logger().error(error)
        self.stop.publish(String(data=error))
        self.finished.set_result(False)


def main(args=None) -> int:
    from rclpy.executors import ExternalShutdownException

    from .lockstep import one_line, serve
    end_with_parent('lockstep_clock')
    try:
        with ros_session(args), guard_interruption():
            try:
                node = LockstepClock()
            except BAD_PARAMETER as err:
                print(f'lockstep_clock: error: {one_line(err)}', file=sys.stderr)
                return 2
            return serve(node, 'lockstep_clock')
    except (KeyboardInterrupt, ExternalShutdownException):
        return stopped('lockstep_clock')


if __name__ == '__main__':
    sys.exit(main())
