"""The recorder: a lockstep participant that receives every axis topic of every step.

Because it reports done only once it holds all topics of a step, the clock cannot run
ahead of it and no step is lost.  Here it keeps the run in memory (for metrics and
plots); the values are exactly those the modules published.
"""

from __future__ import annotations

import time

import numpy as np
from rclpy.node import Node
from rclpy.task import Future
from sensor_msgs.msg import JointState

from ..model.machine import Machine
from ..model.scheduler import Trace
from .lockstep import LOCKSTEP_QOS, DoneReporter, step_nanoseconds
from .parameters import declare_section, machine_from_node
from .topics import MODULES, codec_by_topic, codecs, step_of


class Recorder(Node):
    """Collects every axis topic of every step, in step order."""

    def __init__(self, **kwargs):
        super().__init__('recorder', **kwargs)
        declare_section(self, 'run')
        machine: Machine = machine_from_node(self, 'run')
        self.dt = machine.run.exchange_period
        self.dt_ns = step_nanoseconds(self.dt)
        self.final_step = machine.run.steps
        self.codecs = codec_by_topic()
        self.topics = list(self.codecs)
        self.rows: dict[str, list[tuple]] = {t: [] for t in self.topics}
        self.inbox: dict[int, dict[str, tuple]] = {}
        self.k = 0
        self.stepping_started: float | None = None  # wall time when step 0 was complete
        self.stepping_wall_time: float | None = None
        self.finished = Future()
        self.done = DoneReporter(self, self.dt_ns)
        self.subs = [self.create_subscription(
            JointState, t, lambda msg, t=t: self.on_message(t, msg), LOCKSTEP_QOS)
            for t in self.topics]

    def on_message(self, topic: str, msg: JointState) -> None:
        step = step_of(msg.header.stamp.sec, msg.header.stamp.nanosec, self.dt_ns)
        if step < self.k:
            return
        self.inbox.setdefault(step, {})[topic] = self.codecs[topic].values(msg)
        while len(self.inbox.get(self.k, ())) == len(self.topics):
            box = self.inbox.pop(self.k)
            for t in self.topics:
                self.rows[t].append(box[t])
            self.done.report(self.k)
            if self.k == 0:
                self.stepping_started = time.perf_counter()
            if self.k >= self.final_step:
                self.stepping_wall_time = time.perf_counter() - self.stepping_started
                if not self.finished.done():
                    self.finished.set_result(True)
                return
            self.k += 1

    def trace(self) -> Trace:
        """The recorded run, shaped like the pure scheduler's Trace."""
        outputs = {}
        for module in MODULES:
            outputs[module] = {}
            for codec in codecs(module):
                data = np.array(self.rows[codec.topic], dtype=float).reshape(-1, len(codec.signals))
                for i, name in enumerate(codec.signals):
                    outputs[module][name] = data[:, i]
            order = MODULES[module].output_names()
            outputs[module] = {n: outputs[module][n] for n in order}
        return Trace(self.dt, outputs)
