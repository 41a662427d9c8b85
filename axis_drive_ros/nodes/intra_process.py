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
  intra-process publisher does: such a reader first gets what the sender kept, as from a
  transient-local writer, then every message;
- a subscription (:func:`subscribe`) to a topic that a sender of this process publishes
  takes it from them only and is not made on DDS; any other is a DDS subscription as
  usual (an external input, a participant in another process), and so is one to a topic
  other processes publish on too (``shared``: ``lockstep/done``, where an observer node of
  the user's reports, and the clock's grants, where another run's would come).

The subscriptions of the nodes being made are settled by :meth:`Delivery.start`, once
every node exists, so the order in which the nodes are made does not matter; a
subscription settled locally first gets the messages its senders kept (their QoS
history: transient local, keep last), as a DDS reader matched late would.  Messages are
handed over in the order they were published, from the runner's spin loop
(:meth:`Delivery.deliver`), a bounded number between two turns of the executor so that
timers, parameter services and DDS messages keep being served.  A publisher on another
process's participant on a topic of this process is not heard here (but on the shared
ones): another run in the domain and namespace is told by its grants, which the clock
takes from DDS too (:meth:`~.lockstep_clock.LockstepClock.on_grant`).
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
        return len(self.delivery.kept.get(self.name, ()))


class Delivery:
    """The senders and local subscriptions of one process, by resolved topic name."""

    def __init__(self, context=None):
        self.context = context   # the rclpy Context whose nodes it serves (None: any)
        self.kept: dict[str, list[deque]] = {}   # topic -> each sender's kept messages
        self.readers: dict[str, list] = {}
        self.own_dds_readers: dict[str, int] = {}   # the shared subscriptions made on DDS
        self.unsettled: list[tuple[LocalSubscription, object]] = []
        self.pending: deque = deque()   # (callback, message), in publishing order
        self.outbound: list[tuple] = []   # per sender: what check_outside needs
        self.started = False

    def serves(self, node) -> bool:
        return self.context is None or node.context is self.context

    def sender(self, publisher, depth: int):
        """``send(data)``: publish serialized ``data`` here, and on DDS while matched there.

        As rclcpp's intra-process publisher does: the DDS write is a sixth of a 3-axis
        step's cost, for no one when no tool listens.  A sender keeps its last ``depth``
        messages (its QoS history) for the subscriptions settled later and for the first
        reader matched on DDS, as a transient-local writer would.
        """
        name = publisher.topic_name
        publish = publisher.handle.publish_raw
        kept = deque(maxlen=depth)
        self.kept.setdefault(name, []).append(kept)
        readers = self.readers.setdefault(name, [])
        queue = self.pending.append
        outside = [False]
        self.outbound.append((name, publisher.handle.get_subscription_count, publish, kept,
                              outside))
        self.check_outside(self.outbound[-1:])

        def send(data: bytes) -> None:
            if outside[0]:
                publish(data)
            kept.append(data)
            for callback in readers:
                queue((callback, data))
        return send

    def check_outside(self, outbound=None) -> None:
        """Learn whether each sender has a DDS reader other than this process's own.

        This process's own are its shared subscriptions.  A reader matched anew first
        gets the messages kept.
        """
        for name, count, publish, kept, outside in (
                self.outbound if outbound is None else outbound):
            now = count() > self.own_dds_readers.get(name, 0)
            if now and not outside[0]:
                for data in kept:
                    publish(data)
            outside[0] = now

    def subscribe(self, node, topic: str, callback, make, shared=False) -> LocalSubscription:
        """``callback(data)`` for every message on ``topic``; ``make()``: its DDS one.

        ``shared``: a topic other processes publish on as well (``lockstep/done``, an
        observer's reports): its DDS subscription is made anyway (this process's senders
        do not write on DDS for it), and ``callback`` may get a message of another
        process's more than once, so it must take a repeat as such.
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
            local = name in self.kept
            if local:
                self.readers[name].append(callback)
                for kept in self.kept[name]:
                    self.pending.extend((callback, data) for data in kept)
            if subscription.shared or not local:
                subscription.dds = subscription.make()
                if subscription.shared:
                    self.own_dds_readers[name] = self.own_dds_readers.get(name, 0) + 1
        self.unsettled.clear()

    def deliver(self, most: int) -> bool:
        """Hand over up to ``most`` pending messages; whether any is still pending.

        First each sender learns whether a DDS reader is matched now.
        """
        self.check_outside()
        pending = self.pending
        for _ in range(most):
            if not pending:
                return False
            callback, data = pending.popleft()
            callback(data)
        return bool(pending)


@contextlib.contextmanager
def delivery(context=None):
    """Make the senders and lockstep subscriptions of ``context``'s nodes deliver here."""
    global _active
    if _active is not None:
        raise RuntimeError('intra-process delivery is already active in this process')
    _active = Delivery(context)
    try:
        yield _active
    finally:
        _active = None


def active(node) -> Delivery | None:
    """The delivery serving ``node`` (its rclpy Context's), if any."""
    return _active if _active is not None and _active.serves(node) else None
