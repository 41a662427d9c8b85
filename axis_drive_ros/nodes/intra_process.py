# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Intra-process delivery of the lockstep's serialized messages (in-process mode).

rclpy has no intra-process communication (rclcpp's ``use_intra_process_comms``): between
two nodes of one process a message goes through the DDS participant, the reader's
history, the executor's wake-up and a take.  In-process mode hosts every node of a run in
one process, one thread, so that path is most of a step's cost.  While a
:class:`Delivery` is active (:func:`delivery`, the runner's in-process hosting):

- a publisher made a sender (:func:`sender`) hands every message to this process's
  subscriptions of its topic, and publishes it on DDS too while a reader is matched there
  (``ros2 topic echo``, ``ros2 bag record``, a node of another process), as rclcpp's
  intra-process publisher does: such a reader gets the messages from its match on (the
  recorder's bag has them all);
- a subscription (:func:`subscribe`) to a topic that a sender of this process publishes
  takes it from them only and is not made on DDS; any other is a DDS subscription as
  usual (an external input, a participant in another process), and so is one to a topic
  other processes publish on too (``shared``: ``lockstep/done``, where an observer node of
  the user's reports).

The subscriptions of the nodes being made are settled by :meth:`Delivery.start`, once
every node exists, so the order in which the nodes are made does not matter; a
subscription settled locally first gets the messages its senders kept (their QoS
history: transient local, keep last), as a DDS reader matched late would.  Messages are
handed over in the order they were published, from the runner's spin loop
(:meth:`Delivery.deliver`), a bounded number between two turns of the executor so that
timers, parameter services and DDS messages keep being served.  A publisher on another
process's participant on a topic of this process is not heard here (but on
``lockstep/done``): another run in the domain and namespace is told by the graph instead
(:meth:`~.lockstep_clock.LockstepClock.check_rival_clock`).
"""

from __future__ import annotations

import contextlib
from collections import deque

_active: Delivery | None = None


class LocalSubscription:
    """A subscription settled by :meth:`Delivery.start`: local, or made on DDS then."""

    def __init__(self, delivery: Delivery, name: str, make, shared: bool):
        self.delivery, self.name, self.make, self.shared = delivery, name, make, shared
        self.dds = None

    def get_publisher_count(self) -> int:
        if self.dds is not None:
            return self.dds.get_publisher_count()
        return self.delivery.senders.get(self.name, 0)


class Delivery:
    """The senders and local subscriptions of one process, by resolved topic name."""

    def __init__(self):
        self.history: dict[str, deque] = {}   # topic -> the messages its senders keep
        self.senders: dict[str, int] = {}
        self.readers: dict[str, list] = {}
        self.unsettled: list[tuple[LocalSubscription, object]] = []
        self.pending: deque = deque()   # (callback, message), in publishing order
        self.outside: list[tuple] = []   # per sender: its DDS readers' count, whether any
        self.started = False

    def sender(self, publisher, depth: int):
        """``send(data)``: publish serialized ``data`` here, and on DDS while matched there.

        As rclcpp's intra-process publisher does: the DDS write is a sixth of a 3-axis
        step's cost, for no one when no tool listens.
        """
        name = publisher.topic_name
        publish = publisher.handle.publish_raw
        history = self.history.setdefault(name, deque(maxlen=depth))
        readers = self.readers.setdefault(name, [])
        self.senders[name] = self.senders.get(name, 0) + 1
        queue = self.pending.append
        count = publisher.handle.get_subscription_count
        outside = [count() > 0]   # checked again at every turn (deliver): a C call each
        self.outside.append((count, outside))

        def send(data: bytes) -> None:
            if outside[0]:
                publish(data)
            history.append(data)
            for callback in readers:
                queue((callback, data))
        return send

    def subscribe(self, node, topic: str, callback, make, shared=False) -> LocalSubscription:
        """``callback(data)`` for every message on ``topic``; ``make()``: its DDS one.

        ``shared``: a topic other processes publish on as well (``lockstep/done``, an
        observer's reports): its DDS subscription is made anyway, and ``callback`` gets
        this process's messages twice (from DDS too), so it must take a repeat as such.
        """
        subscription = LocalSubscription(self, node.resolve_topic_name(topic), make, shared)
        self.unsettled.append((subscription, callback))
        if self.started:
            self.settle()
        return subscription

    def start(self) -> None:
        """Settle every subscription made so far: local where a sender publishes its topic."""
        self.started = True
        self.settle()

    def settle(self) -> None:
        for subscription, callback in self.unsettled:
            name = subscription.name
            local = name in self.senders
            if local:
                self.readers[name].append(callback)
                self.pending.extend((callback, data) for data in self.history[name])
            if subscription.shared or not local:
                subscription.dds = subscription.make()
        self.unsettled.clear()

    def deliver(self, most: int) -> bool:
        """Hand over up to ``most`` pending messages; whether any is still pending.

        First each sender learns whether a DDS reader is matched now.
        """
        for count, outside in self.outside:
            outside[0] = count() > 0
        pending = self.pending
        for _ in range(most):
            if not pending:
                return False
            callback, data = pending.popleft()
            callback(data)
        return bool(pending)


@contextlib.contextmanager
def delivery():
    """Make this process's senders and lockstep subscriptions deliver in-process."""
    global _active
    if _active is not None:
        raise RuntimeError('intra-process delivery is already active in this process')
    _active = Delivery()
    try:
        yield _active
    finally:
        _active = None


def active() -> Delivery | None:
    return _active
