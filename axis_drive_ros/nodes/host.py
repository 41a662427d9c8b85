# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""One generic rclpy host for any core module on the lockstep clock.

At step ``k`` the host holds the module state ``x[k]`` and has published ``y[k]``.  When
the clock allows step ``k + 1`` and the inputs stamped ``k`` have all arrived (in any
order), it computes ``x[k+1] = update(k, x[k], u[k])`` and publishes ``y[k+1]`` stamped
``t_{k+1}``; its last topic (:data:`~.topics.LAST_TOPIC`) tells the clock the step is done.  That
is exactly the pure scheduler's schedule, so a ROS run is bit-identical to
``axis-sim run --mode pure``.

No host computes step 1 before the clock's grant of step 1 (the start barrier: every
participant and observer is up and has published step 0).  After that the clock allows
step ``k + 1`` once it has granted step ``k + 2 - lockstep_window`` on ``lockstep/clock``:
with window 1 a host waits for the grant of ``k + 1``; with a window of 2 or more it
computes as soon as its inputs are in, the data dependencies alone keeping the hosts
together (one message hop per step instead of two), and the clock grants only every
``window - 1`` steps (:func:`~.lockstep.grant_interval`).

Messages travel serialized (``raw=True``), packed and unpacked by :mod:`.wire`.
"""

from __future__ import annotations

import functools
import math
import time

from rcl_interfaces.msg import SetParametersResult
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from ..interface.stamps import stamp_of, step_nanoseconds, step_of
from ..interface.topics import (
    LAST_TOPIC,
    STEP_TOPIC,
    codec_by_topic,
    codecs,
    host_readers,
    input_sources,
)
from ..interface.wire import JointStateWire, clock_stamp, picker
from ..model.machine import Machine
from ..model.params import ParameterError
from . import end_with_parent
from .declarations import HOST_PARAMETERS, START_ALLOWANCE
from .diagnostics import DiagnosticsReporter
from .lockstep import (
    CLOCK_QOS,
    LOCKSTEP_QOS,
    ProgressWatch,
    StopSignal,
    another_run,
    exit_guard,
    guard_interruption,
    on_clock_stop,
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

BUILDERS = {'controller': Machine.build_controller, 'drive': Machine.build_drive,
            'load': Machine.build_load}
READERS_TIMEOUT = 5.0
"""Wall time [s] a finished host waits for its readers to be matched (see spin_until_finished)."""


class ModuleHost(Node):
    """Hosts the core module ``module`` ('controller', 'drive' or 'load')."""

    HISTORY = 10000
    """Applied steps remembered, each with its inputs (10 s at 1 kHz, a few MB), to recognise
    an exact repeat; an older repeat cannot be checked and is rejected as stale."""

    def __init__(self, module: str, **kwargs):
        super().__init__(module, **kwargs)
        declare_section(self, module)
        declare_node_parameters(self, HOST_PARAMETERS)
        machine = machine_from_node(self, module)
        self.machine = machine
        self.module = BUILDERS[module](machine)
        self.dt_ns = step_nanoseconds(machine.run.exchange_period)
        self.final_step = machine.run.steps
        names = self.module.output_names()
        # The last topic's arrival means the whole step is published.
        order = sorted(codecs(module), key=lambda c: c.topic == LAST_TOPIC[module])
        self.outputs = [(JointStateWire(c), picker([names.index(s) for s in c.signals]),
                         self.create_publisher(JointState, c.topic, LOCKSTEP_QOS))
                        for c in order]
        self.window = machine.run.lockstep_window
        self.wires = {t: JointStateWire(c) for t, c in codec_by_topic().items()}
        self.sources = input_sources(module)
        self.input_topics = sorted({t for t, _ in self.sources})
        # Serialized messages in and out (raw): see wire.py.
        self.subs = [subscribe(self, JointState, topic, functools.partial(self.on_input, topic),
                               LOCKSTEP_QOS) for topic in self.input_topics]
        self.clock_sub = subscribe(self, Clock, STEP_TOPIC, self.on_clock, CLOCK_QOS)
        self.finished = Future()
        self.running = True   # until finished is done: the cheap test, every message
        self.section = module
        self.pending: list[tuple[str, object]] = []
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.diagnostics = DiagnosticsReporter(
            self, self.get_namespace().strip('/') or 'axis',
            int(self.get_parameter('diagnostics_period').value),
            lambda k: stamp_of(k, self.dt_ns), self.module.levels, self.module.diagnose)
        self.inbox: dict[int, dict[str, tuple]] = {}
        # A ring of the last HISTORY applied (step, {topic: values}).
        self.applied: list[tuple | None] = [None] * self.HISTORY
        self.error: str | None = None
        self.k = 0
        self.requested = 0
        self.x = self.module.initial_state()
        self.peer_timeout = float(self.get_parameter('peer_timeout').value)
        self.watch = ProgressWatch(0.5)
        on_clock_stop(self, self.stop)
        self.watchdog = self.create_timer(0.5, self.check_progress)
        self.publish_outputs()

    def finish(self, ok: bool) -> None:
        """End the run (``ok``: it completed); only the first call counts."""
        self.running = False
        if not self.finished.done():
            self.finished.set_result(ok)

    def awaited_readers(self) -> dict:
        """Publishers -> the host readers they must have reached before a finished host exits."""
        if not (self.finished.done() and self.finished.result()):
            return {}
        readers = host_readers()
        return {pub: len(readers.get(wire.codec.topic, ())) for wire, _, pub in self.outputs}

    def check_progress(self) -> None:
        """Give up (exit 1) when no step has been taken for too long.

        A host must not wait for ever on a clock or a peer that has gone.
        """
        limit = self.peer_timeout + (START_ALLOWANCE if self.k == 0 else 0.0)
        if self.finished.done() or not self.watch.expired(limit):
            return
        box = self.inbox.get(self.k, {})
        missing = [(t, sub) for t, sub in zip(self.input_topics, self.subs) if t not in box]
        waits = '; '.join(silent_peer(t, sub, f'{t} of step {self.k}') for t, sub in missing) \
            or silent_peer(STEP_TOPIC, self.clock_sub, f'the grant of step {self.k + 1}')
        self.stop(f'no step for {limit:g} s of wall time at step {self.k}: waiting for {waits}')

    def stop(self, error: str) -> None:
        """End the run unfinished, ``error`` saying why (the first reason counts)."""
        if not self.finished.done():
            self.error = error
            self.get_logger().error(error)
        self.finish(False)

    def publish_outputs(self) -> None:
        y = self.module.output(self.k, self.x)
        sec, nanosec = stamp_of(self.k, self.dt_ns)
        for wire, pick, pub in self.outputs:
            pub.publish(wire.encode(sec, nanosec, pick(y)))
        self.diagnostics.observe(self.k, y)
        if self.k >= self.final_step:
            self.finish(True)

    def on_clock(self, data: bytes) -> None:
        try:
            step = step_of(*clock_stamp(data), self.dt_ns)
        except ValueError as err:
            return self.reject(f'{STEP_TOPIC}: {err}')
        if step > self.k + 1 and self.running:
            # This run's clock grants k + 1 only once every host has done k.
            return self.reject(f'{STEP_TOPIC}: grant of step {step} while at step {self.k}: '
                               f'{another_run(self)}')
        if step > self.requested:
            self.requested = step
            self.advance()

    def on_input(self, topic: str, data: bytes) -> None:
        if not self.running:
            return
        wire = self.wires[topic]
        try:
            sec, nanosec, values = wire.decode(data)
            step = step_of(sec, nanosec, self.dt_ns)
        except ValueError as err:
            return self.reject(f'{topic}: {err}')
        if not all(map(math.isfinite, values)):
            name, value = next((n, v) for n, v in zip(wire.codec.signals, values)
                               if not math.isfinite(v))
            return self.reject(f'{topic} step {step}: non-finite {name} = {value!r}')
        if step < self.k:
            # A valid repeat of a recently applied step is ignored; anything else is not.
            applied = self.applied[step % self.HISTORY]
            if applied is not None and applied[0] == step and applied[1].get(topic) == values:
                return
            return self.reject(f'{topic}: stale step {step} (at step {self.k}) that does not '
                               f'repeat what was applied (probably {another_run(self)})')
        if step > self.k + 2:
            return self.reject(f'{topic}: future step {step} while at step {self.k} '
                               f'(probably {another_run(self)})')
        box = self.inbox.setdefault(step, {})
        if topic in box:
            if box[topic] == values:
                return
            return self.reject(f'{topic}: two different messages for step {step} '
                               f'(probably {another_run(self)})')
        box[topic] = values
        self.advance()

    def reject(self, problem: str) -> None:
        """A bad input message: report it, ERROR on /diagnostics, stop this node."""
        self.error = f'rejected input: {problem}'
        self.get_logger().error(self.error)
        self.diagnostics.publish_now(self.k, [('input messages', 2, self.error, {})])
        self.finish(False)

    def on_set_parameters(self, params) -> SetParametersResult:
        """Validate a change of the tunable gains; it is applied at the next step boundary."""
        module_params = self.machine.values[self.section]
        staged = {}
        for p in params:
            component, _, name = p.name.rpartition('.')
            if component not in self.module.TUNABLE:
                continue  # read-only parameters are refused by rclpy itself
            current = staged.get(component, module_params[component])
            try:
                staged[component] = current.replace(**{name: p.value})
            except (ParameterError, TypeError) as err:
                return SetParametersResult(successful=False, reason=str(err))
        for component, new in staged.items():
            self.pending.append((component, new))
        return SetParametersResult(successful=True)

    def apply_pending(self) -> None:
        """Retune the module between two steps (before its update of step ``self.k``)."""
        for component, params in self.pending:
            self.module.retune(component, params)
            self.machine.values[self.section][component] = params
            self.get_logger().info(f'{self.section}.{component} retuned before the update of '
                                   f'step {self.k}: {params.as_dict()}')
        self.pending.clear()

    def advance(self) -> None:
        # Nothing before the start barrier (the clock's grant of step 1), then up to
        # window - 1 steps past the latest grant.
        limit = min(self.requested + self.window - 1 if self.requested else 0, self.final_step)
        inputs = len(self.input_topics)
        while self.k < limit:
            box = self.inbox.get(self.k)
            if box is None or len(box) < inputs:
                return
            del self.inbox[self.k]
            if self.pending:
                self.apply_pending()
            self.applied[self.k % self.HISTORY] = (self.k, box)
            u = [box[topic][i] for topic, i in self.sources]
            self.x = self.module.update(self.k, self.x, u)
            self.k += 1
            self.watch.progress()
            self.publish_outputs()


def spin_until_finished(nodes, futures, executor=None):
    """Spin ``nodes`` on one executor until every future is done, then flush publishers.

    A stop signal ends the spin at once, leaving the futures pending.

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
    for node in nodes:
        for pub, count in getattr(node, 'awaited_readers', dict)().items():
            while pub.get_subscription_count() < count and time.monotonic() < deadline:
                time.sleep(0.01)
    for node in nodes:
        for pub in delivered(node):
            pub.wait_for_all_acked(timeout=Duration(seconds=2.0))
    return executor


def delivered(node) -> list:
    """The publishers whose last messages a finished node waits to see acknowledged.

    All of them after a complete run; after a failed one only those that say why
    (``failure_publishers``, the clock's ``lockstep/stop``): the other messages are of no
    use any more, and a dead reader would hold each for the whole acknowledgement timeout.
    """
    if node.finished.result():
        return node.publishers
    return list(getattr(node, 'failure_publishers', ()))


def main_for(module: str, args=None) -> int:
    """Entry point body shared by the controller, drive and load executables."""
    import sys

    from rclpy.executors import ExternalShutdownException
    end_with_parent(module)
    try:
        with ros_session(args), guard_interruption():
            try:
                node = ModuleHost(module)
            except BAD_PARAMETER as err:
                print(f'{module}: error: {one_line(err)}', file=sys.stderr)
                return 2
            return serve(node, module)
    except (KeyboardInterrupt, ExternalShutdownException):
        return stopped(module)


def serve(node, name: str) -> int:
    """Run a lockstep node to its end, then tear it down under the exit guard: its status.

    The node has ``finished`` (a Future: True on success) and ``error``.
    """
    import sys
    use_batch_scheduling(node.get_parameter('run.batch_scheduling').value)
    executor = spin_until_finished([node], [node.finished])
    if not node.finished.done():
        return stopped(name)   # the signal's handler has armed the exit guard
    ok = node.finished.result()
    exit_guard(0 if ok else 1)
    if not ok:
        print(f'{name}: error: {node.error}', file=sys.stderr, flush=True)
    del executor
    node.destroy_node()
    return 0 if ok else 1


def one_line(err: Exception) -> str:
    """A parameter error as one line (rclpy's own messages carry the range already)."""
    return ' '.join(str(err).split())

