# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""What every lockstep participant shares: QoS, time grid, and the done handshake."""

from __future__ import annotations

import contextlib
import functools
import importlib
import os
import signal
import sys
import time

from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from std_msgs.msg import Header

from ..interface import qos as plain_qos
from ..interface.qos import Qos
from ..interface.stamps import stamp_of
from ..interface.topics import ANOTHER_RUN, CLOCK_STOPPED, DONE_TOPIC, STOP_TOPIC, publisher_of
from . import intra_process, stop_with_parent
from .entry import STOP_SIGNALS, STOPPED


def qos_profile(qos: Qos) -> QoSProfile:
    """The rclpy profile of the interface's plain-data QoS (what the bag records)."""
    return QoSProfile(
        history=HistoryPolicy[qos.history.upper()], depth=qos.depth,
        reliability=ReliabilityPolicy[qos.reliability.upper()],
        durability=DurabilityPolicy[qos.durability.upper()],
        deadline=Duration(nanoseconds=qos.deadline_ns),
        lifespan=Duration(nanoseconds=qos.lifespan_ns),
        liveliness=LivelinessPolicy[qos.liveliness.upper()],
        liveliness_lease_duration=Duration(nanoseconds=qos.liveliness_lease_duration_ns),
        avoid_ros_namespace_conventions=qos.avoid_ros_namespace_conventions)


LOCKSTEP_QOS = qos_profile(plain_qos.LOCKSTEP)
CLOCK_QOS = qos_profile(plain_qos.CLOCK)


def message_class(type_name: str):
    """``pkg/msg/Type`` -> the generated Python message class."""
    package, _, name = type_name.replace('/msg/', '/').partition('/')
    return getattr(importlib.import_module(f'{package}.msg'), name)


def subscribe(node, msg_type, topic: str, callback, qos: QoSProfile, shared=False):
    """A raw subscription whose node says once when a publisher cannot reach it.

    A publisher with an incompatible QoS (a plain ``ros2 topic pub`` is VOLATILE) is never
    heard; the warning names the topic and the QoS a publisher needs.  In-process
    (:mod:`.intra_process`), a topic a node of this process publishes is taken from it,
    and from DDS as well if ``shared`` (see :meth:`.intra_process.Delivery.subscribe`).
    """
    delivery = intra_process.active(node)
    if delivery is not None:
        return delivery.subscribe(node, topic, callback, functools.partial(
            dds_subscription, node, msg_type, topic, callback, qos), shared)
    return dds_subscription(node, msg_type, topic, callback, qos)


def sender(node, publisher, qos: QoSProfile):
    """``send(data)``: publish serialized ``data``; in-process to this process's nodes too."""
    delivery = intra_process.active(node)
    if delivery is None:
        return publisher.handle.publish_raw
    return delivery.sender(publisher, qos.depth)


def dds_subscription(node, msg_type, topic: str, callback, qos: QoSProfile):
    from rclpy.event_handler import SubscriptionEventCallbacks
    from rclpy.qos import qos_policy_name_from_kind
    reported = []

    def incompatible(info) -> None:
        if not reported:
            reported.append(info)
            node.get_logger().warning(
                f'{node.resolve_topic_name(topic)}: a publisher offers an incompatible QoS '
                f'({qos_policy_name_from_kind(info.last_policy_kind)}) and is not heard; '
                f'this topic needs reliability {qos.reliability.name.lower()} and durability '
                f'{qos.durability.name.lower()} (ros2 topic pub --qos-reliability '
                f'{qos.reliability.name.lower()} --qos-durability '
                f'{qos.durability.name.lower()})')
    return node.create_subscription(
        msg_type, topic, callback, qos, raw=True,
        event_callbacks=SubscriptionEventCallbacks(incompatible_qos=incompatible))


def grant_interval(window: int) -> int:
    """Steps between two step grants on ``lockstep/clock`` for a lockstep window.

    A host may compute step ``k + 1`` once the clock has granted step ``k + 2 - window``.
    When its inputs of step ``k`` are in, the clock can have granted ``k`` at most, so a
    grant every ``window - 1`` steps never holds a host back that its data would let go;
    the grants in between would only cost deliveries.  The clock still announces every
    step on ``/clock``.
    """
    return max(1, window - 1)


OBSERVER_REPORT_EVERY = 4
"""An observer (the recorder) reports ``lockstep/done`` every this many steps, and at the
first and the last step: the clock lets it trail by RECORDER_LAG steps anyway."""


class DoneReporter:
    """Publishes ``lockstep/done``: "participant ``name`` has published step k"."""

    def __init__(self, node, dt_ns: int, final_step: int):
        from ..interface.wire import HeaderWire
        self.pub = node.create_publisher(Header, DONE_TOPIC, LOCKSTEP_QOS)
        self.send = sender(node, self.pub, LOCKSTEP_QOS)
        self.wire = HeaderWire(node.get_name())
        self.dt_ns = dt_ns
        self.final_step = final_step

    def report(self, k: int) -> None:
        if k % OBSERVER_REPORT_EVERY == 0 or k >= self.final_step:
            self.send(self.wire.encode(*stamp_of(k, self.dt_ns)))


def use_batch_scheduling(enabled: bool) -> None:
    """Put every thread of this process under SCHED_BATCH (Linux), or SCHED_OTHER.

    SCHED_OTHER when not ``enabled``, whatever the parent's policy.  The axis's five
    processes keep two cores busy.  Under the default policy each publish wakes a reader
    that preempts the publisher at once, a context switch per delivery; SCHED_BATCH
    threads wait for the running one to block instead.  Called once the node (and so the
    DDS participant's threads) exists; threads started later inherit it.
    """
    if not hasattr(os, 'SCHED_BATCH'):
        return
    policy = os.SCHED_BATCH if enabled else os.SCHED_OTHER
    done: set[str] = set()
    while True:   # again until no thread is new: one started meanwhile may not inherit it
        new = set(os.listdir('/proc/self/task')) - done
        if not new:
            return
        for tid in new:
            with contextlib.suppress(OSError):   # a thread that has just ended
                os.sched_setscheduler(int(tid), policy, os.sched_param(0))
        done |= new


RESUME_GRACE = 3.0
"""Wall time [s] added to the allowance restarted after a late tick.  A clock SIGSTOPped
for 5 s blamed a host 2 s after it resumed without it (3 s stops did not): most likely a
message the stopped reader missed, which a reliable writer resends only after its next
heartbeat (every 3 s, Fast DDS's default)."""


class ProgressWatch:
    """A wall-time allowance for progress that counts only the time this process ran.

    A node that was not scheduled (SIGSTOP, a paused VM, a suspended laptop, a starved
    machine) finds its watchdog timer overdue when it runs again, with the messages that
    arrived meanwhile still queued behind it; judging then would blame a peer for the
    node's own absence, so a late tick restarts the allowance.  A deadline passed on a
    timely tick is only a suspicion: it is confirmed on the next tick, once the executor has
    processed what had arrived.  Call :meth:`progress` at every step and :meth:`expired` from
    a timer of ``period`` seconds.
    """

    def __init__(self, period: float):
        self.late_after = max(1.0, 4 * period)   # a tick this overdue: we were not running
        self.since = self.tick_at = time.monotonic()
        self.resumed = -RESUME_GRACE   # when a late tick was last seen
        self.suspect = False

    def progress(self) -> None:
        self.since = time.monotonic()

    def expired(self, limit: float) -> bool:
        """True once ``limit`` seconds of counted time have passed without progress."""
        now = time.monotonic()
        late, self.tick_at = now - self.tick_at > self.late_after, now
        if late:
            self.resumed = now
        # After a resume, steps that completed from what was queued do not end the grace:
        # what peers sent meanwhile may still need a resend (see RESUME_GRACE).
        start = max(self.since, self.resumed + RESUME_GRACE)
        if late or now - start <= limit:
            self.suspect = False
            return False
        confirmed, self.suspect = self.suspect, True
        return confirmed


def stop_publisher(node):
    """The clock's ``lockstep/stop``: it publishes there why it gives up on the run."""
    from std_msgs.msg import String
    return node.create_publisher(String, STOP_TOPIC, LOCKSTEP_QOS)


def on_clock_stop(node, stop) -> None:
    """Subscribe ``node`` to ``lockstep/stop``: ``stop(error)`` once the clock gives up.

    The clock is the first to see a participant go silent (``participant_timeout``), so
    the others end then, naming that node, instead of after their own ``peer_timeout``.
    """
    from std_msgs.msg import String
    node.create_subscription(String, STOP_TOPIC, lambda msg: stop(CLOCK_STOPPED + msg.data),
                             LOCKSTEP_QOS)


def silent_peer(topic: str, subscription, what: str) -> str:
    """'NODE (WHAT): STATE' for a message on ``topic`` that has not come.

    The state says whether its publisher stopped answering or was never seen: a killed
    node stays matched until its DDS lease expires, so a count of matched publishers would
    not tell a dead one from a live one.
    """
    state = ('stopped answering' if subscription.get_publisher_count() else
             'not running (no publisher matched)')
    return f'{peer_of(topic)} ({what}): {state}'


def peer_of(topic: str) -> str:
    """The node publishing ``topic``: ``drive``, ``x_axis/drive`` for a machine's axis.

    A topic of no node of the table (``/tf``) is named as such, never an error: this
    names the culprit of a failure.
    """
    parts = topic.lstrip('/').split('/')
    for i in range(len(parts)):
        try:
            node = publisher_of(topic if i == 0 else '/'.join(parts[i:]))
        except StopIteration:
            continue
        return '/'.join([*parts[:i], node])
    return f'the publisher of {topic}'


def another_run(node) -> str:
    """What a step from outside this run's lockstep means, for a message naming it."""
    return (f'{ANOTHER_RUN}{node.get_namespace()} in ROS domain '
            f'{node.context.get_domain_id()}; give it another --namespace or ROS_DOMAIN_ID')


class StopSignal:
    """The signal that stopped this process (one of STOP_SIGNALS); None before one came."""

    signum: int | None = None
    spinning: bool = False
    """True while an executor spins: the handler then only records the signal, which the
    spin loop checks (a KeyboardInterrupt raised inside a callback would be logged by the
    executor as a FATAL exception in that callback); otherwise it raises one."""

    @classmethod
    def handler(cls, signum, frame):
        # Only the first stop counts.  Under ros2 launch a Ctrl-C brings two SIGINTs (the
        # terminal's, then launch's own); raised again during the teardown, a
        # KeyboardInterrupt can land inside rclpy's C++ and abort the process.
        if cls.signum is not None:
            return
        cls.signum = signum
        # Armed here: the KeyboardInterrupt can surface anywhere, even inside the
        # guard_interruption that would arm it otherwise.
        exit_guard(STOPPED, seconds=1.0)
        if not cls.spinning:
            raise KeyboardInterrupt


def stopped(name: str) -> int:
    """Say on stderr which signal stopped node ``name``; return its exit status, STOPPED.

    The line (``NAME: stopped by SIGNAL``) is how the runner tells a stopped node from one
    that finished: both exit 0.
    """
    signame = signal.Signals(StopSignal.signum or signal.SIGINT).name
    print(f'{name}: stopped by {signame}', file=sys.stderr, flush=True)
    return STOPPED


@contextlib.contextmanager
def guard_interruption():
    """Arm :func:`exit_guard` (status STOPPED, 1 s) as a stop leaves the block.

    Used inside :func:`ros_session`, so the guard is armed before rclpy's teardown starts;
    an interrupted node has nothing left to deliver.
    """
    from rclpy.executors import ExternalShutdownException
    try:
        yield
    except (KeyboardInterrupt, ExternalShutdownException):
        exit_guard(STOPPED, seconds=1.0)
        raise


@contextlib.contextmanager
def ros_session(args=None, signal_handlers: bool = True):
    """``rclpy.init`` ... ``rclpy.try_shutdown`` (Jazzy's init is no context manager).

    rclpy's own signal handlers stay off: they shut the context down at once, from their
    own thread, so that a callback publishing at that moment fails ("publisher's context is
    invalid", logged as a FATAL exception in that callback).  With ``signal_handlers``, the
    handlers installed here take STOP_SIGNALS instead (:class:`StopSignal`): the spin loop
    ends, and the context is shut down after it.  ``signal_handlers=False`` leaves the
    signals to the caller, for a process such as the runner that must stop its children
    before it exits.
    """
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    previous = {}
    if signal_handlers:
        StopSignal.signum = None
        previous = {s: signal.signal(s, StopSignal.handler) for s in STOP_SIGNALS}
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        try:
            yield
        finally:
            rclpy.try_shutdown()
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


def exit_guard(code: int, seconds: float = 5.0) -> None:
    """Exit with ``code`` within ``seconds`` even if tearing down rclpy hangs.

    Called once a node's work is done and delivered, before any teardown.  Fast DDS 2.14
    (Jazzy's) can livelock destroying a participant while a peer leaves at the same moment:
    the main thread spins inside ``rcl_node_fini`` holding the GIL, so a Python timer thread
    never runs.  The guard is a POSIX timer whose expiry calls ``_exit(code)`` on a thread of
    the C library's own (see :func:`_native_exit_timer`); where that is unavailable it falls
    back to a Python timer thread.  A normal exit comes first.
    """
    if not _native_exit_timer(code, seconds):
        import os
        import threading
        timer = threading.Timer(seconds, os._exit, args=(code,))
        timer.daemon = True
        timer.start()


def _native_exit_timer(code: int, seconds: float) -> bool:
    """Arm ``timer_create(SIGEV_THREAD)`` with ``_exit`` as the notify function.

    glibc calls the notify function with the timer's ``union sigval`` by value, which the
    x86-64 and AArch64 calling conventions pass in the first integer register, where
    ``_exit`` reads its status.  No Python runs when it fires.
    """
    import ctypes
    import platform
    if (platform.system() != 'Linux' or platform.machine() not in ('x86_64', 'aarch64')
            or ctypes.sizeof(ctypes.c_void_p) != 8):
        return False

    class SigEvent(ctypes.Structure):  # struct sigevent (64 bytes on Linux)
        _fields_ = [('value', ctypes.c_void_p), ('signo', ctypes.c_int),
                    ('notify', ctypes.c_int), ('function', ctypes.c_void_p),
                    ('attribute', ctypes.c_void_p), ('pad', ctypes.c_int * 8)]

    class TimeSpec(ctypes.Structure):
        _fields_ = [('sec', ctypes.c_long), ('nsec', ctypes.c_long)]

    class ITimerSpec(ctypes.Structure):
        _fields_ = [('interval', TimeSpec), ('value', TimeSpec)]

    sigev_thread, clock_monotonic = 2, 1
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        event = SigEvent(value=code & 0xFF, notify=sigev_thread,
                         function=ctypes.cast(libc._exit, ctypes.c_void_p).value)
        timer = ctypes.c_void_p()
        if libc.timer_create(clock_monotonic, ctypes.byref(event), ctypes.byref(timer)) != 0:
            return False
        sec = int(seconds)
        spec = ITimerSpec(value=TimeSpec(sec, int((seconds - sec) * 1e9)))
        return libc.timer_settime(timer, 0, ctypes.byref(spec), None) == 0
    except (AttributeError, OSError):
        return False


READERS_TIMEOUT = 5.0
"""Wall time [s] a finished host waits for its readers to be matched (see spin_until_finished)."""


def spin_until_finished(nodes, futures, executor=None, states=None):
    """Spin ``nodes`` on one executor until every future is done, then flush publishers.

    A stop signal ends the spin at once, leaving the futures pending.  ``states``: for
    each node what has its ``finished`` and ``awaited_readers`` (default: the node).

    Returns the executor: the caller arms :func:`~.lockstep.exit_guard` before it lets the
    executor go, since tearing it down is already part of rclpy's teardown.
    """
    import rclpy
    from rclpy.experimental import EventsExecutor
    executor = executor or EventsExecutor()
    for node in nodes:
        executor.add_node(node)
    StopSignal.spinning = True
    try:
        for future in futures:
            while rclpy.ok() and not future.done() and StopSignal.signum is None:
                executor.spin_until_future_complete(future, timeout_sec=0.05)
    finally:
        StopSignal.spinning = False
    if StopSignal.signum is not None:
        return executor
    # In a run of a few steps a host can finish before a peer has discovered it; it waits
    # (a while) until every host that reads its topics is matched, so nothing is lost.
    deadline = time.monotonic() + READERS_TIMEOUT
    states = nodes if states is None else states
    for state in states:
        for pub, count in getattr(state, 'awaited_readers', dict)().items():
            while pub.get_subscription_count() < count and time.monotonic() < deadline:
                time.sleep(0.01)
    for node, state in zip(nodes, states):
        for pub in delivered(node, state):
            pub.wait_for_all_acked(timeout=Duration(seconds=2.0))
    return executor


def delivered(node, state=None) -> list:
    """The publishers whose last messages a finished node waits to see acknowledged.

    All of them after a complete run; after a failed one only those that say why
    (``failure_publishers``, the clock's ``lockstep/stop``): the other messages are of no
    use any more, and a dead reader would hold each for the whole acknowledgement timeout.
    ``state`` has the node's ``finished`` (default: the node).
    """
    if (state or node).finished.result():
        return node.publishers
    return list(getattr(node, 'failure_publishers', ()))


def serve(node, name: str, state=None) -> int:
    """Run a lockstep node to its end, then tear it down under the exit guard: its status.

    ``state`` (default: the node) has ``finished`` (a Future: True on success) and ``error``.
    """
    import sys
    state = state or node
    use_batch_scheduling(node.get_parameter('run.batch_scheduling').value)
    stop_with_parent()
    executor = spin_until_finished([node], [state.finished], states=[state])
    if not state.finished.done():
        return stopped(name)   # the signal's handler has armed the exit guard
    ok = state.finished.result()
    exit_guard(0 if ok else 1)
    if not ok:
        print(f'{name}: error: {state.error}', file=sys.stderr, flush=True)
    del executor
    node.destroy_node()
    return 0 if ok else 1


def one_line(err: Exception) -> str:
    """A parameter error as one line (rclpy's own messages carry the range already)."""
    return ' '.join(str(err).split())

