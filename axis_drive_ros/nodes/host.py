# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""One generic rclpy host for any core module on the lockstep clock.

The host is a :class:`~.participant.Participant` (the lockstep protocol, shared with any
user's node) hosting the module: at step ``k`` it holds the module state ``x[k]`` and has
published ``y[k]``; once the clock allows it and the inputs stamped ``k`` are in, it
computes ``x[k+1] = update(k, x[k], u[k])`` and publishes ``y[k+1]`` stamped ``t_{k+1}``.
The outputs that describe the module's inputs (``Module.FROM_INPUTS``: the load's
``load/torques``) are stamped with the step they describe (see the participant).  That is
exactly the pure scheduler's schedule, so a ROS run is bit-identical to
``axis-sim run --mode pure``.  The host adds the module's parameters, their changes
during a run (applied between two steps) and /diagnostics.
"""

from __future__ import annotations

import math

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node

from ..interface.stamps import stamp_of, step_nanoseconds
from ..interface.topics import (
    every_codec,
    external_inputs,
    input_sources,
    module_class,
    optional_sources,
    publisher_of,
    topic_of,
    unfed_inputs,
)
from ..interface.wire import picker
from ..model.params import ParameterError
from ..model.system import OPTIONAL_NODES
from . import end_with_parent
from .declarations import HOST_PARAMETERS
from .diagnostics import DiagnosticsReporter
from .lockstep import (
    guard_interruption,
    one_line,
    ros_session,
    serve,
    stopped,
)
from .parameters import (
    BAD_PARAMETER,
    declare_node_parameters,
    declare_section,
    machine_from_node,
)
from .participant import Participant

NOT_IN_RUN = {'cutting_force': 'cutting_force.cutting.profile is none',
              'interpolator': 'interpolator.program.file is empty'}
"""Why an optional module's node has nothing to do: the parameter that leaves it out."""


SOLE_PUBLISHER = {
    'cutting_force': ('plays the configured profile (cutting_force.cutting.profile)',
                      'set the profile to none to take its force'),
    'interpolator': ('plays the program (interpolator.program.file)',
                     "leave the file empty for the controller's own demand")}
"""What an optional module's node does, and how to leave it out, for the refusal of a
second publisher on its topic."""


class NotInRun(Exception):
    """An optional module's node started for a run without that module: nothing to do."""


def lockstep_ports(module: str, present=()) -> tuple[list[str], list[str], set[str]]:
    """``module``'s participant's ports, from the system table.

    The ``topic/signal`` inputs (``present``: the optional modules in the run) and
    outputs, and the topics of the outputs of its inputs (``Module.FROM_INPUTS``).
    """
    klass = module_class(module)
    outputs = [f'{topic_of(module, name)[0]}/{name}' for name in klass.output_names()]
    inputs = [input_name(topic, i) for topic, i in input_sources(module, present)]
    return inputs, outputs, {topic_of(module, name)[0] for name in klass.FROM_INPUTS}


class ModuleHost(Node):
    """Hosts the module ``module``: a core one or an optional one (started only when configured).

    The lockstep protocol is its :class:`~.participant.Participant`'s (``lockstep``); the
    host adds the module's parameters, their changes during a run and /diagnostics.  A
    module that an optional module may feed (the load) declares that module's parameters
    too (read-only): they say whether the run has it, and so whether the input comes in
    lockstep from its node or from any node (:class:`ExternalInputs`).
    """

    def __init__(self, module: str, **kwargs):
        super().__init__(module, **kwargs)
        sources = optional_sources(module)
        declare_section(self, module, *sources)
        declare_node_parameters(self, HOST_PARAMETERS)
        machine = machine_from_node(self, module, *sources)
        present = tuple(m for m in machine.optional_modules() if m in sources)
        if module in OPTIONAL_NODES and module not in machine.optional_modules():
            raise NotInRun(f'not in this run ({NOT_IN_RUN[module]}): nothing to do')
        self.machine = machine
        self.module = machine.build(module)
        dt_ns = step_nanoseconds(machine.run.exchange_period)
        self.section = module
        self.pending: list[tuple[str, object]] = []
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.diagnostics = DiagnosticsReporter(
            self, self.get_namespace().strip('/') or 'axis',
            int(self.get_parameter('diagnostics_period').value),
            lambda k: stamp_of(k, dt_ns), self.module.levels, self.module.diagnose)
        inputs, outputs, of_inputs = lockstep_ports(module, present)
        # A step's outputs for its diagnostics: of its state, and of its inputs from the
        # next step's (see Module.FROM_INPUTS).
        names = self.module.output_names()
        self.step_outputs = picker([len(names) + i if n in self.module.FROM_INPUTS else i
                                    for i, n in enumerate(names)]) if of_inputs else None
        self.previous = ()
        self.lockstep = Participant(self, self, inputs, outputs, self.on_reject, of_inputs)
        self.external = ExternalInputs(self, module, present)
        self.finished = self.lockstep.finished
        # An optional module's topic has its node as the one publisher: another node's
        # force would make the run depend on when its messages come.
        self.sole = sorted({t for t, _ in input_sources(module, present)
                            if publisher_of(t) in present})
        if self.sole:
            self.sole_watch = self.create_timer(0.5, self.check_sole_publishers)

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
        if self.step_outputs is None:
            self.diagnostics.observe(k, y)
        elif k:
            self.diagnostics.observe(k - 1, self.step_outputs(self.previous + y))
        self.previous = y
        return y

    def update(self, k: int, x, u):
        if self.pending:
            self.apply_pending(k)
        return self.module.update(k, x, self.external.merged(u))

    def check_sole_publishers(self) -> None:
        """Stop the run when another node publishes on an optional module's topic."""
        for topic in self.sole:
            count = self.count_publishers(topic)
            if count > 1 and not self.finished.done():
                plays, instead = SOLE_PUBLISHER[publisher_of(topic)]
                self.lockstep.stop(
                    f'{topic}: {count} publishers, while the {publisher_of(topic)} node '
                    f'{plays}; the run would depend on when the other messages come: stop '
                    f'the other publisher, or {instead}')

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


class ExternalInputs:
    """The module's inputs that no lockstep node feeds (:func:`~.topics.external_inputs`).

    Any node may publish them (the cut's force: geometry_msgs/WrenchStamped,
    ``wrench.force.x``, RELIABLE); the latest value received is applied at each step
    boundary, its default until one comes.  Not deterministic: what a step applies depends
    on when a message arrives; the load records it (``force_cutting``).
    """

    def __init__(self, host: ModuleHost, module: str, present=()):
        from geometry_msgs.msg import WrenchStamped
        names = host.module.input_names()
        self.external = external_inputs(module, present)
        # The unfed inputs: the external ones' latest values, the others' defaults.
        self.values = {n: host.module.DEFAULTS[n] for n in unfed_inputs(module, present)}
        # Where each input comes from: the lockstep inputs in order, then these.
        lockstep = [n for n in names if n not in self.values]
        self.order = picker([lockstep.index(n) if n in lockstep
                             else len(lockstep) + list(self.values).index(n)
                             for n in names]) if self.values else None
        self.host = host
        self.subs = [host.create_subscription(
            WrenchStamped, topic, lambda msg, n=name: self.on_message(n, msg), 10)
            for name, topic in self.external.items()]

    def on_message(self, name: str, msg) -> None:
        value = float(msg.wrench.force.x)
        if not math.isfinite(value):
            return self.host.lockstep.reject(f'{self.external[name]}: non-finite '
                                             f'wrench.force.x = {value!r}')
        self.values[name] = value

    def merged(self, u):
        """The module's inputs: the lockstep ones ``u`` and the latest external ones."""
        return self.order((*u, *self.values.values())) if self.values else u


def input_name(topic: str, index: int) -> str:
    """``'topic/signal'`` of the signal at ``index`` on ``topic``."""
    return f'{topic}/{every_codec()[topic].signals[index]}'


def main_for(module: str, args=None) -> int:
    """Entry point body shared by the module hosts' executables."""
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
            except NotInRun as err:
                print(f'{module}: {err}', file=sys.stderr)
                return 0
            return serve(node, module)
    except (KeyboardInterrupt, ExternalShutdownException):
        return stopped(module)
