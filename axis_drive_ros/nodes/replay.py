# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The replay node: publishes a bag's messages back on their topics, as recorded.

What ``ros2 bag play --clock`` does, for users without rosbag2: every message goes out
on its recorded topic, as the recorded bytes, in the order recorded (log-time order, for
a recorder's bag), paced at ``rate`` times real time; ``/clock`` comes from the bag's own
/clock messages or, for a bag without them, from the log times.  Of a bag cut short (its
recorder killed) the readable part is replayed, with a warning.  The machine's topics
(``/joint_states``, ``/tf``, ``/robot_description``) are not, unless ``--topics`` names them:
a recorder listening makes them again.  Other ROS tools and our
own nodes can then consume a recorded run (e.g. a controller node re-run against a
recorded drive).
"""

from __future__ import annotations

import contextlib
import sys
import time
from dataclasses import dataclass

import yaml
from mcap.records import Channel, Header, Message, Schema
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from ..bag.definitions import MACHINE_STATE_TOPICS
from ..bag.reader import BagError, Records, inspect_run
from ..bag.writer import PARTIAL
from ..interface.topics import CLOCK_TOPIC
from ..model.params import ParameterError, check_option
from . import stop_with_parent
from .lockstep import exit_guard, guard_interruption, message_class, ros_session, stopped

REPLAY_DEPTH = 1000
"""History kept by each replay publisher: a reliable reader may trail the replay by this
many messages (1 s of a 1 kHz run) before the oldest is overwritten and lost to it.  The
recorded depth (the lockstep's 20) was for peers in lockstep; a replay runs ahead of its
readers, and a loaded machine's recorder fell 20 behind."""


def recorded_qos(channel) -> QoSProfile:
    """The QoS a channel's publisher offered (rosbag2's ``offered_qos_profiles``).

    Its history is at least :data:`REPLAY_DEPTH`.
    """
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=REPLAY_DEPTH)
    try:
        profiles = yaml.safe_load(channel.metadata.get('offered_qos_profiles', '')) or []
    except yaml.YAMLError:
        profiles = []
    if profiles:
        p = profiles[0]
        qos.reliability = (ReliabilityPolicy.BEST_EFFORT if p.get('reliability') in
                           (2, 'best_effort') else ReliabilityPolicy.RELIABLE)
        qos.durability = (DurabilityPolicy.TRANSIENT_LOCAL if p.get('durability') in
                          (1, 'transient_local') else DurabilityPolicy.VOLATILE)
        qos.depth = max(int(p.get('depth', 0) or 0), REPLAY_DEPTH)
    return qos


DERIVED_TOPICS = tuple(name for name, _, _ in MACHINE_STATE_TOPICS)
"""Not replayed unless named in ``--topics``: a recorder makes them again from the axes'
topics (and /tf's tf2_msgs has no Python package here)."""


class Replay(Node):
    """Publishes the messages of one MCAP file."""

    def __init__(self, bag: str, rate: float = 1.0, topics=None, wait_subscribers=0.0,
                 **kwargs):
        super().__init__('replay', **kwargs)
        self.mcap = locate_mcap(bag)
        self.rate = rate
        self.wait_subscribers = wait_subscribers
        self.topics = set(topics) if topics else None
        self.publishers_by_channel: dict[int, object] = {}
        # Reliable and transient-local: heard by every /clock reader, ours (the recorder's
        # transient-local one) as well as a default volatile one.
        self.clock = self.create_publisher(Clock, CLOCK_TOPIC, QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=REPLAY_DEPTH,
            reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.count = 0

    def publisher_for(self, schema, channel):
        pub = self.publishers_by_channel.get(channel.id)
        if pub is None:
            pub = self.create_publisher(message_class(schema.name), channel.topic,
                                        recorded_qos(channel))
            self.publishers_by_channel[channel.id] = pub
        return pub

    def await_subscribers(self) -> None:
        """Up to ``wait_subscribers`` s for every topic to have a subscriber (polling)."""
        if self.wait_subscribers > 0 and not _await(list(self.publishers_by_channel.values()),
                                                    self.wait_subscribers):
            self.get_logger().warning('not every topic has a subscriber; replaying anyway')

    def play(self, survey: 'Survey') -> int:
        """Publish the readable messages (paced), in file order; return how many."""
        has_clock = CLOCK_TOPIC in (c.topic for c in survey.channels.values())
        for channel in survey.channels.values():
            if self.topics is None or channel.topic in self.topics:
                self.publisher_for(survey.schemas[channel.schema_id], channel)
        self.await_subscribers()
        start_wall = start_log = None
        last_clock = None
        for message in Records(self.mcap):
            if not isinstance(message, Message):
                continue
            channel = survey.channels[message.channel_id]
            if self.topics is not None and channel.topic not in self.topics:
                continue
            if start_wall is None:
                start_wall, start_log = time.monotonic(), message.log_time
            if self.rate > 0:
                due = start_wall + (message.log_time - start_log) / 1e9 / self.rate
                delay = due - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
            if not has_clock and message.log_time != last_clock:
                clock = Clock()
                clock.clock.sec, clock.clock.nanosec = divmod(message.log_time, 10 ** 9)
                self.clock.publish(clock)
                last_clock = message.log_time
            self.publisher_for(survey.schemas[channel.schema_id], channel).publish(message.data)
            self.count += 1
        for pub in self.publishers:
            pub.wait_for_all_acked(timeout=Duration(seconds=5.0))
        return self.count


@dataclass
class Survey:
    """What a bag holds before it is played: its channels, and what is wrong with it."""

    mcap: str
    schemas: dict[int, Schema]
    channels: dict[int, Channel]
    messages: int
    problem: str | None       # None: whole; else the warning ``axis-sim analyze`` gives
    topics: list[str] | None = None   # without --topics, those played: all but the derived


class BadBag(Exception):
    """Nothing to replay: not an MCAP file, or unreadable (one-line message)."""


def unplayable(schema, channel) -> str | None:
    """Why ``channel`` (of ``schema``, None if it has none) cannot be published; None if it can."""
    if channel.message_encoding != 'cdr':
        return f'message encoding {channel.message_encoding!r}, not cdr'
    if schema is None:
        return 'no message schema'
    try:
        message_class(schema.name)
    except (ImportError, AttributeError, ValueError):
        return f'message type {schema.name!r} is not installed'
    return None


def survey(path: str, topics=None) -> Survey:
    """Read the bag at ``path`` once through, before any ROS node starts.

    Every one of ``topics`` (default: all but :data:`DERIVED_TOPICS`) must be in the bag,
    and publishable (:func:`unplayable`).

    Raises
    ------
    BadBag
        No MCAP file there, or none that can be read, or a channel that cannot be played.
    """
    try:
        mcap = locate_mcap(path)
        records = Records(mcap)
        out = Survey(mcap, {}, {}, 0, None)
        header = False
        for record in records:
            header = header or isinstance(record, Header)
            if isinstance(record, Schema):
                out.schemas[record.id] = record
            elif isinstance(record, Channel):
                out.channels[record.id] = record
            elif isinstance(record, Message):
                if record.channel_id not in out.channels:
                    raise BadBag(f'{mcap}: a message on channel {record.channel_id}, '
                                 'which the file never registers')
                out.messages += 1
    except (FileNotFoundError, IsADirectoryError) as err:
        raise BadBag(str(err)) from None
    except OSError as err:
        raise BadBag(f'{path}: cannot read: {err.strerror}') from None
    if not header:
        raise BadBag(f'{mcap}: not an MCAP file ({records.error or "no header"})')
    recorded = sorted({c.topic for c in out.channels.values()})
    if topics is None:
        topics = [t for t in recorded if t not in DERIVED_TOPICS] or recorded
        out.topics = topics
    missing = [t for t in topics or () if t not in recorded]
    if missing:
        raise BadBag(f'{mcap}: --topics {missing[0]}: not in the bag (it has '
                     f'{", ".join(recorded) or "no topics"})')
    for channel in out.channels.values():
        if channel.topic in topics:
            problem = unplayable(out.schemas.get(channel.schema_id), channel)
            if problem:
                raise BadBag(f'{mcap}: topic {channel.topic}: {problem}; replay plays ROS 2 '
                             'messages of installed types (choose others with --topics)')
    if records.error:
        out.problem = damage(mcap, records.error)
    return out


def damage(mcap: str, error: str) -> str:
    """The problem line of a damaged bag: ``read_run``'s for a run's bag (as analyze says)."""
    try:
        return inspect_run(mcap).problem or f'bag cut short ({error})'
    except BagError:                     # not one of our runs: the MCAP damage alone
        return f'bag cut short ({error})'


def _await(pubs, seconds):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if all(p.get_subscription_count() > 0 for p in pubs):
            return True
        time.sleep(0.02)
    return False


def locate_mcap(path: str) -> str:
    """The .mcap file of a run directory, bag directory or file.

    As ``analyze`` does, a bag whose recorder was killed is found under its temporary
    name: ``RUN/bag.partial``, or ``BAG.partial`` for ``BAG``.
    """
    import glob
    import os
    if os.path.isfile(path):
        return path
    path = os.path.normpath(path)
    for pattern in (f'{path}/*.mcap', f'{path}/bag/*.mcap', f'{path}/bag{PARTIAL}/*.mcap',
                    f'{path}{PARTIAL}/*.mcap'):
        found = sorted(glob.glob(pattern))
        if found:
            return found[0]
    raise FileNotFoundError(f'{path}: no .mcap file (expected a run or bag directory)')


def check_pacing(rate: float, wait_subscribers: float) -> None:
    """``--rate`` and ``--wait-subscribers`` as parameters are checked (ParameterError)."""
    if rate != 0:
        check_option('--rate', rate, 'x real time (0: as fast as possible)', 1e-3, 1e6)
    check_option('--wait-subscribers', wait_subscribers, 's', 0.0, 3600.0)


def main(args=None, exit_guarded: bool = True) -> int:
    """``replay BAG [--rate R] [--topics T ...]``, or ``replay BAG --as MODULE``.

    ROS arguments after ``--ros-args``; ``--as``: :func:`.recorded.play`.  Exit status 0:
    replayed; 1: the bag is incomplete (its problem is printed as one warning line and
    what is readable is replayed, as ``axis-sim analyze`` does); 2: no readable bag, or a
    bad option.  ``exit_guarded``: arm :func:`~.lockstep.exit_guard` before the teardown,
    as a process of its own does; ``axis-sim replay`` runs this in its process and passes
    False (and its own name first in ``args``).
    """
    import argparse

    from rclpy.utilities import remove_ros_args
    argv = remove_ros_args(sys.argv if args is None else args)
    prog = 'replay' if args is None else argv[0]
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.splitlines()[0])
    parser.add_argument('bag')
    parser.add_argument('--rate', type=float, default=1.0,
                        help='times real time (0: as fast as possible)')
    parser.add_argument('--topics', nargs='+', help='only these topics')
    parser.add_argument('--wait-subscribers', type=float, default=0.0, metavar='S',
                        help='wait up to S seconds for a subscriber on every topic')
    parser.add_argument('--as', dest='as_module', metavar='MODULE',
                        help="a lockstep participant playing MODULE's recorded outputs, in its "
                             'place (nodes/recorded.py); the other options do not apply')
    parser.add_argument('--axis', metavar='NAME',
                        help="with --as: the axis of a machine's bag whose recording plays")
    opts = parser.parse_args(argv[1:])
    if opts.as_module:
        from .recorded import play
        return play(opts.as_module, opts.bag, args, opts.axis)
    try:
        check_pacing(opts.rate, opts.wait_subscribers)
        bag = survey(opts.bag, opts.topics)
    except (ParameterError, BadBag) as err:
        print(f'{prog}: error: {err}', file=sys.stderr)
        return 2
    if bag.problem:
        print(f'{prog}: warning: {bag.problem}', file=sys.stderr)
    try:
        interrupted = guard_interruption() if exit_guarded else contextlib.nullcontext()
        with ros_session(args), interrupted:
            node = Replay(bag.mcap, opts.rate, opts.topics or bag.topics, opts.wait_subscribers)
            stop_with_parent()
            n = node.play(bag)
            node.get_logger().info(f'replayed {n} messages from {node.mcap}')
            status = 1 if bag.problem else 0
            if exit_guarded:
                exit_guard(status)
            node.destroy_node()
    except KeyboardInterrupt:
        return stopped('replay')
    return status


if __name__ == '__main__':
    sys.exit(main())
