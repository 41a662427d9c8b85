# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""One generic rclpy host for any core module on the lockstep clock.

The host is a :class:`~.participant.Participant` (the lockstep protocol, shared with any
user's node) hosting the module: at step ``k`` it holds the module state ``x[k]`` and has
published ``y[k]``; once the clock allows it and the inputs stamped ``k`` are in, it
computes ``x[k+1] = update(k, x[k], u[k])`` and publishes ``y[k+1]`` stamped ``t_{k+1}``.
That is exactly the pure scheduler's schedule, so a ROS run is bit-identical to
``axis-sim run --mode pure``.  The host adds the module's parameters, their changes
during a run (applied between two steps) and /diagnostics.
"""

from __future__ import annotations

import time

from rcl_interfaces.msg import SetParametersResult
from rclpy.duration import Duration
from rclpy.node import Node

from ..interface.stamps import stamp_of, step_nanoseconds
from ..interface.topics import codec_by_topic, input_sources, topic_of
from ..model.machine import Machine
from ..model.params import ParameterError
from . import end_with_parent
from .declarations import HOST_PARAMETERS
from .diagnostics import DiagnosticsReporter
from .lockstep import (
    StopSignal,
    exit_guard,
    guard_interruption,
    ros_session,
    stopped,
    use_batch_scheduling,
)
from .parameters import (
    BAD_PARAMETER,
    declare_node_parameters,
    declare_section,
    machine_from_node,
)
from .participant import Participant

BUILDERS = {'controller': Machine.build_controller, 'drive': Machine.build_drive,
            'load': Machine.build_load}
READERS_TIMEOUT = 5.0
"""Wall time [s] a finished host waits for its readers to be matched (see spin_until_finished)."""


class ModuleHost(Node):
    """Hosts the core module ``module`` ('controller', 'drive' or 'load').

    The lockstep protocol is its :class:`~.participant.Participant`'s (``lockstep``); the
    host adds the module's parameters, their changes during a run and /diagnostics.
    """

    def __init__(self, module: str, **kwargs):
        super().__init__(module, **kwargs)
        declare_section(self, module)
        declare_node_parameters(self, HOST_PARAMETERS)
        machine = machine_from_node(self, module)
        self.machine = machine
        self.module = BUILDERS[module](machine)
        dt_ns = step_nanoseconds(machine.run.exchange_period)
        self.section = module
        self.pending: list[tuple[str, object]] = []
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.diagnostics = DiagnosticsReporter(
            self, self.get_namespace().strip('/') or 'axis',
            int(self.get_parameter('diagnostics_period').value),
            lambda k: stamp_of(k, dt_ns), self.module.levels, self.module.diagnose)
        outputs = [f'{topic_of(module, name)[0]}/{name}' for name in self.module.output_names()]
        inputs = [f'{topic}/{codec_by_topic()[topic].signals[i]}'
                  for topic, i in input_sources(module)]
        self.lockstep = Participant(self, self, inputs, outputs, self.on_reject)
        self.finished = self.lockstep.finished

    @property
    def k(self) -> int:
        """The step whose outputs are published."""
        return self.lockstep.k

    @property
    def error(self) -> str | None:
        return self.lockstep.error

    def awaited_readers(self) -> dict:
        return self.lockstep.awaited_readers()

    # The law the participant hosts: the module, retuned and diagnosed between steps.
    def initial_state(self):
        return self.module.initial_state()

    def output(self, k: int, x):
        y = self.module.output(k, x)
        self.diagnostics.observe(k, y)
        return y

    def update(self, k: int, x, u):
        if self.pending:
            self.apply_pending(k)
        return self.module.update(k, x, u)

    def on_reject(self, error: str) -> None:
        """A bad input message: ERROR on /diagnostics (the participant stops the node)."""
        self.diagnostics.publish_now(self.k, [('input messages', 2, error, {})])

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

    def apply_pending(self, k: int) -> None:
        """Retune the module between two steps (before its update of step ``k``)."""
        for component, params in self.pending:
            self.module.retune(component, params)
            self.machine.values[self.section][component] = params
            self.get_logger().info(f'{self.section}.{component} retuned before the update of '
                                   f'step {k}: {params.as_dict()}')
        self.pending.clear()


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


def serve(node, name: str, state=None) -> int:
    """Run a lockstep node to its end, then tear it down under the exit guard: its status.

    ``state`` (default: the node) has ``finished`` (a Future: True on success) and ``error``.
    """
    import sys
    state = state or node
    use_batch_scheduling(node.get_parameter('run.batch_scheduling').value)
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

