# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Join a lockstep run from any rclpy node: the participant's side of the protocol.

A participant declares its inputs and its outputs by topic and signal name
(``'velocity/encoder_count'``) and hosts a *law*: any object with the core modules'
three methods (:class:`~axis_drive_ros.model.modules.Module`), which the pure scheduler
can run as well::

    initial_state() -> x[0]
    output(k, x[k]) -> y[k]            the outputs, in the order declared
    update(k, x[k], u[k]) -> x[k+1]    u[k]: the inputs stamped t_k, in the order declared

:class:`Participant` publishes ``y[0]`` at once; then, once the clock has granted the
step and every input stamped ``t_k`` has arrived (in any order), it calls ``update`` and
publishes ``y[k+1]`` stamped ``t_{k+1}``, until the run's last step.  Outputs that
describe the step's inputs (``of_inputs``, a module's ``FROM_INPUTS``: the load's
``load/torques``) are stamped with the step they describe: their values of step ``k``
are those ``output(k + 1, update(k, x[k], u[k]))`` returns, published with ``y[k+1]``;
after the last step one more update is made for them.  Its last topic
(:data:`~axis_drive_ros.interface.topics.LAST_TOPIC`, for a module host's name) or its report on
``lockstep/done`` tells the clock the step is done.

No participant computes step 1 before the clock's grant of step 1 (the start barrier:
every participant and observer is up and has published step 0), but one with
``of_inputs`` makes its update of step 0, without which its step 0 is not complete.
After that the clock
allows step ``k + 1`` once it has granted step ``k + 2 - lockstep_window`` on
``lockstep/clock``: with window 1 a participant waits for the grant of ``k + 1``; with a
window of 2 or more it computes as soon as its inputs are in, the data dependencies alone
keeping the participants together (one message hop per step instead of two), and the
clock grants only every ``window - 1`` steps (:func:`~.lockstep.grant_interval`).

The module hosts (:class:`~.host.ModuleHost`) are participants of this kind; a user's
node replaces one of them with ``axis-sim run --participant NAME=COMMAND``.  The protocol,
step by step: ``docs/participant.md``; an example: ``examples/p_controller.py``.

Messages travel serialized (``raw=True``), packed and unpacked by
:mod:`~axis_drive_ros.interface.wire`.
"""

from __future__ import annotations

import functools
import itertools
import sys
from math import isfinite

from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header

from ..interface.stamps import stamp_of, step_nanoseconds, step_of
from ..interface.topics import (
    DONE_TOPIC,
    LAST_TOPIC,
    STEP_TOPIC,
    every_codec,
    host_readers,
    message_type,
    signal_of,
)
from ..interface.wire import HeaderWire, clock_stamp, picker, wire_for
from ..model.machine import Machine
from . import end_with_parent
from .declarations import PEER_TIMEOUT, START_ALLOWANCE
from .lockstep import (
    CLOCK_QOS,
    LOCKSTEP_QOS,
    ProgressWatch,
    another_run,
    guard_interruption,
    message_class,
    on_clock_stop,
    one_line,
    ros_session,
    sender,
    serve,
    silent_peer,
    stopped,
    subscribe,
)
from .parameters import (
    BAD_PARAMETER,
    declare_node_parameters,
    declare_section,
    machine_from_node,
)


class Participant:
    """Takes part in the lockstep run on ``node``, hosting ``law``.

    Parameters
    ----------
    node : rclpy.node.Node
        The participant's node, in the run's namespace; its name is the participant's
        name, the one the clock waits for (``lockstep_clock.participants``).  Its
        parameters give the run settings (``run.exchange_period``, ``run.steps`` from
        ``run.duration``, ``run.lockstep_window``): start it with the run's parameters
        file.  The participant declares them, and ``peer_timeout``, unless declared.
    law : object
        ``initial_state()``, ``output(k, x)`` and ``update(k, x, u)`` as in the module
        docstring.  ``output`` must not depend on the same step's inputs.
    inputs : sequence of str
        ``'topic/signal'`` for each value of ``u``, in order; the topic relative to the
        axis namespace (``'reaction_torque/motor_angle_per_metre'``).
    outputs : sequence of str
        ``'topic/signal'`` for each value ``output`` returns, in order.  A topic is
        published whole: every signal the topic table gives it, once.
    on_reject : callable, optional
        ``on_reject(problem)``, called with a bad input's description before the run
        ends because of it.
    of_inputs : collection of str, optional
        The topics among ``outputs`` whose signals describe the step's inputs (see the
        module docstring); never the topic that ends a module host's step.

    Raises
    ------
    ValueError
        An input or output that is not a signal of an axis topic, a topic not given
        whole, or a module host's name without the topic that ends its step.
    """

    HISTORY = 10000
    """Applied steps remembered, each with its inputs (10 s at 1 kHz, a few MB), to recognise
    an exact repeat; an older repeat cannot be checked and is rejected as stale."""

    def __init__(self, node: Node, law, inputs, outputs, on_reject=None, of_inputs=()):
        self.node, self.law, self.on_reject = node, law, on_reject
        run = run_settings(node)
        self.dt_ns = step_nanoseconds(run.exchange_period)
        self.final_step = run.steps
        self.window = run.lockstep_window
        # How far ahead of this participant a publisher of its inputs can be: one fed by
        # the data, 2; one without inputs (the cut's profile) runs up to window - 1 steps
        # past the latest grant, which is at most the step after this one's.
        self.lead = max(2, self.window)
        self.peer_timeout = float(node.get_parameter(PEER_TIMEOUT.name).value)
        self.sources = [signal_of(name) for name in inputs]
        self.width = len(outputs)
        self.input_topics = sorted({t for t, _ in self.sources})
        outputs = [(wire_for(codec), indices,
                    node.create_publisher(message_class(message_type(codec.topic)), codec.topic,
                                          LOCKSTEP_QOS))
                   for codec, indices in output_plan(node.get_name(), outputs, of_inputs)]
        self.outputs = [o for o in outputs if o[0].codec.topic not in of_inputs]
        self.outputs_of_inputs = [o for o in outputs if o[0].codec.topic in of_inputs]
        # What a step calls to send each topic: its encoder from y, and the send of the
        # serialized bytes (lockstep.sender: rclpy's publish_raw, as Publisher.publish
        # checks the type and enters the handle for every message; in-process, the
        # intra-process delivery).
        self.sends = [(wire.encoder(indices), sender(node, pub, LOCKSTEP_QOS))
                      for wire, indices, pub in self.outputs]
        self.sends_of_inputs = [(wire.encoder(indices), sender(node, pub, LOCKSTEP_QOS))
                                for wire, indices, pub in self.outputs_of_inputs]
        self.last_update = self.final_step - (1 if not of_inputs else 0)
        self.updates_before_start = 1 if of_inputs else 0
        # A participant the clock does not know by its last topic reports each step.
        self.done = None if node.get_name() in LAST_TOPIC else (
            HeaderWire(node.get_name()),
            sender(node, node.create_publisher(Header, DONE_TOPIC, LOCKSTEP_QOS), LOCKSTEP_QOS))
        self.wires = {t: wire_for(every_codec()[t]) for t in self.input_topics}
        self.decoders = {t: wire.decode for t, wire in self.wires.items()}
        # u picked at once from the input topics' values joined in input_topics order.
        starts = dict(zip(self.input_topics, itertools.accumulate(
            (len(self.wires[t].codec.signals) for t in self.input_topics), initial=0)))
        self.slices = {t: slice(starts[t], starts[t] + len(self.wires[t].codec.signals))
                       for t in self.input_topics}
        self.pick_inputs = picker([starts[t] + i for t, i in self.sources]) \
            if self.sources else (lambda values: ())
        # Serialized messages in and out (raw): see wire.py.
        self.subs = [subscribe(node, message_class(message_type(topic)), topic,
                               functools.partial(self.on_input, topic), LOCKSTEP_QOS)
                     for topic in self.input_topics]
        self.clock_sub = subscribe(node, Clock, STEP_TOPIC, self.on_clock, CLOCK_QOS)
        self.finished = Future()
        self.running = True   # until finished is done: the cheap test, every message
        self.inbox: dict[int, dict[str, tuple]] = {}
        # A ring of the last HISTORY applied (step, the inputs' values in input_topics
        # order): a tuple of numbers, which the garbage collector stops tracking, where a
        # dict per step would pile up as survivors and set off full collections (tens of
        # ms each) during the run.
        self.applied: list[tuple | None] = [None] * self.HISTORY
        self.error: str | None = None
        self.k = 0
        self.requested = 0
        self.limit = self.allowed()
        self.x = law.initial_state()
        self.watch = ProgressWatch(0.5)
        on_clock_stop(node, self.stop)
        self.watchdog = node.create_timer(0.5, self.check_progress)
        self.publish_outputs()

    def finish(self, ok: bool) -> None:
        """End the run (``ok``: it completed); only the first call counts."""
        self.running = False
        if not self.finished.done():
            self.finished.set_result(ok)

    def awaited_readers(self) -> dict:
        """Publishers -> the host readers they must have reached before a finished run exits."""
        if not (self.finished.done() and self.finished.result()):
            return {}
        readers = host_readers()
        return {pub: len(readers.get(wire.codec.topic, ()))
                for wire, _, pub in self.outputs + self.outputs_of_inputs}

    def check_progress(self) -> None:
        """Give up (exit 1) when no step has been taken for too long.

        A participant must not wait for ever on a clock or a peer that has gone.  Until
        the clock has granted step 2 it waits ``START_ALLOWANCE`` longer, as the clock
        waits ``startup_timeout`` for steps 1 and 2: whoever is late at the start, the
        clock names it first.
        """
        limit = self.peer_timeout + (START_ALLOWANCE if self.requested <= 1 else 0.0)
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
            self.node.get_logger().error(error)
        self.finish(False)

    def publish_outputs(self) -> None:
        """Publish ``y[k]``, and the outputs of step ``k - 1``'s inputs that came with it."""
        k = self.k
        y = self.law.output(k, self.x)
        if len(y) != self.width:
            raise ValueError(f'{type(self.law).__name__}.output gives {len(y)} values at step '
                             f'{k} for the {self.width} outputs declared')
        if k <= self.final_step:
            sec, nanosec = stamp_of(k, self.dt_ns)
            for encode, publish in self.sends:
                publish(encode(sec, nanosec, y))
            if self.done is not None:
                self.done[1](self.done[0].encode(sec, nanosec))
        if k and self.sends_of_inputs:
            sec, nanosec = stamp_of(k - 1, self.dt_ns)
            for encode, publish in self.sends_of_inputs:
                publish(encode(sec, nanosec, y))
        if k > self.last_update:
            self.finish(True)

    def on_clock(self, data: bytes) -> None:
        try:
            step = step_of(*clock_stamp(data), self.dt_ns)
        except ValueError as err:
            return self.reject(f'{STEP_TOPIC}: {err}')
        if step > self.k + 1 and self.running:
            # This run's clock grants k + 1 only once every participant has done k.
            return self.reject(f'{STEP_TOPIC}: grant of step {step} while at step {self.k}: '
                               f'{another_run(self.node)}')
        if step > self.requested:
            self.requested = step
            self.limit = self.allowed()
            self.advance()

    def on_input(self, topic: str, data: bytes) -> None:
        if not self.running:
            return
        try:
            sec, nanosec, values = self.decoders[topic](data)
            step = step_of(sec, nanosec, self.dt_ns)
        except ValueError as err:
            return self.reject(f'{topic}: {err}')
        # A sum is finite only if every term is (an infinity or a NaN stays in it), and a
        # sum of floats costs a fraction of a test per value; a sum that overflows is
        # checked value by value.
        if not isfinite(sum(values)) and not all(map(isfinite, values)):
            name, value = next((n, v) for n, v in zip(self.wires[topic].codec.signals, values)
                               if not isfinite(v))
            return self.reject(f'{topic} step {step}: non-finite {name} = {value!r}')
        k = self.k
        if k <= step <= k + self.lead:
            box = self.inbox.get(step)
            if box is None:
                self.inbox[step] = {topic: values}
            elif topic not in box:
                box[topic] = values
            elif box[topic] == values:
                return
            else:
                return self.reject(f'{topic}: two different messages for step {step} '
                                   f'(probably {another_run(self.node)})')
            # Only the step at hand can let this participant advance.
            if step == k:
                self.advance()
            return
        if step < self.k:
            # A valid repeat of a recently applied step is ignored; anything else is not.
            applied = self.applied[step % self.HISTORY]
            if applied is not None and applied[0] == step \
                    and applied[1][self.slices[topic]] == values:
                return
            return self.reject(f'{topic}: stale step {step} (at step {self.k}) that does not '
                               f'repeat what was applied (probably {another_run(self.node)})')
        return self.reject(f'{topic}: future step {step} while at step {self.k} '
                           f'(probably {another_run(self.node)})')

    def reject(self, problem: str) -> None:
        """A bad input message: report it, stop this participant."""
        self.error = f'rejected input: {problem}'
        self.node.get_logger().error(self.error)
        if self.on_reject is not None:
            self.on_reject(self.error)
        self.finish(False)

    def allowed(self) -> int:
        """The step this participant may advance to (its updates stop short of it).

        Nothing before the start barrier (the clock's grant of step 1) but what completes
        step 0, then up to window - 1 steps past the latest grant.
        """
        limit = min(self.requested + self.window - 1 if self.requested
                    else self.updates_before_start, self.final_step)
        if limit == self.final_step:
            limit = self.last_update + 1   # with the update made for the last step's outputs
        return limit

    def advance(self) -> None:
        inputs = len(self.input_topics)
        while self.k < self.limit:
            box = self.inbox.get(self.k)
            if box is None:
                if inputs:
                    return
                box = {}   # a participant without inputs waits for the grant alone
            elif len(box) < inputs:
                return
            else:
                del self.inbox[self.k]
            values = ()
            for topic in self.input_topics:
                values += box[topic]
            self.applied[self.k % self.HISTORY] = (self.k, values)
            u = self.pick_inputs(values)
            self.x = self.law.update(self.k, self.x, u)
            self.k += 1
            self.watch.progress()
            self.publish_outputs()


def run_settings(node: Node):
    """The run settings (:class:`~axis_drive_ros.model.machine.RunParams`) of ``node``.

    Declares them, and ``peer_timeout``, where the node has not.
    """
    if not node.has_parameter('run.exchange_period'):
        declare_section(node, 'run')
    if not node.has_parameter(PEER_TIMEOUT.name):
        declare_node_parameters(node, (PEER_TIMEOUT,))
    return machine_from_node(node, 'run').run


def machine_of(node: Node, section: str) -> Machine:
    """The run's machine as ``node`` sees it: the run settings and ``section``'s parameters.

    ``section`` is a module ('controller', 'drive', 'load'): a law that replaces a module
    builds itself from the parameters the module would have (its demand, its gains).
    Declares them on ``node``; the other sections are the defaults.
    """
    declare_section(node, section)
    return machine_from_node(node, section)


def output_plan(participant: str, outputs, of_inputs=()) -> list:
    """(codec, the indices in ``y`` of its signals' values) per topic, in publishing order.

    The topics go out in the order first named, the one that tells the clock the step is
    done (a module host's :data:`~axis_drive_ros.interface.topics.LAST_TOPIC`) last;
    ``of_inputs``, topics of outputs that describe the step's inputs, must be among them
    and not that one.
    """
    where: dict[str, dict[int, int]] = {}
    for j, name in enumerate(outputs):
        topic, i = signal_of(name)
        if where.setdefault(topic, {}).setdefault(i, j) != j:
            raise ValueError(f'{name!r}: declared twice')
    codecs = every_codec()
    for topic, slots in where.items():
        missing = [s for i, s in enumerate(codecs[topic].signals) if i not in slots]
        if missing:
            raise ValueError(f"{topic}: published whole; missing {', '.join(missing)}")
    last = LAST_TOPIC.get(participant)
    if last is not None and last not in where:
        raise ValueError(f'participant {participant!r} must publish {last} '
                         f'(the clock takes it as the end of its step)')
    for topic in of_inputs:
        if topic not in where or topic == last:
            raise ValueError(f'of_inputs {topic!r}: not an output topic, or the one that '
                             'ends the step')
    order = sorted(where, key=lambda t: t == last)
    return [(codecs[t], [where[t][i] for i in range(len(codecs[t].signals))]) for t in order]


def main(name: str, build, args=None) -> int:
    """Run a participant node to the end of the run: its exit status.

    Starts rclpy, makes the node ``name`` (a ``-r __node:=`` remapping renames it),
    ``build(node)`` returns its :class:`Participant`; spins until the run's last step is
    published and delivered.  0: the run completed; 1: it failed (the error on stderr);
    2: a bad parameter or declaration (one line on stderr); a stop signal (SIGINT, SIGTERM,
    SIGHUP) ends it quietly with status 0 (``NAME: stopped by SIGNAL``).  The node ends
    with the process that started it.
    """
    from rclpy.executors import ExternalShutdownException

    end_with_parent(name)
    try:
        with ros_session(args), guard_interruption():
            node = Node(name)
            try:
                participant = build(node)
            except (*BAD_PARAMETER, ValueError) as err:
                print(f'{node.get_name()}: error: {one_line(err)}', file=sys.stderr)
                return 2
            return serve(node, node.get_name(), participant)
    except (KeyboardInterrupt, ExternalShutdownException):
        return stopped(name)
